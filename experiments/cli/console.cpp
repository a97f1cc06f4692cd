// What every command shares: how a use case's warnings and notes reach the console, and
// the recording's option group.
#include <fmt/format.h>

#include <cstdio>

#include "experiments/cli/commands.hpp"

namespace gradcomp::cli {

void ConsoleReporter::Warn(const std::string& message) { fmt::print(stderr, "gradcomp: warning: {}\n", message); }

void ConsoleReporter::Note(const std::string& message) {
  fmt::print("{}\n", message);
  std::fflush(stdout);  // a note comes before a solve that may take its whole budget
}

Reporter& Console() {
  static ConsoleReporter console;
  return console;
}

// The help text of --skip-bad-rows, the same on every command that reads a recording.
constexpr const char* kSkipBadRowsHelp =
    "Leave out data rows with a bad value (not a number, nan, out of range) or a wrong number of fields in the "
    "columns this command reads, instead of refusing the file; says how many and which (--first/--samples count "
    "the rows kept)";

void AddRecordingOptions(CLI::App& sub, RecordingInput& recording, const std::string& skip_help_tail) {
  sub.add_option("recording", recording.path, "Recording (CSV or HDF5, or a flight-data file with --map)")->required();
  sub.add_option("--map", recording.map,
                 "Column mapping of a flight-data file (a built-in name or a mapping TOML file; see import)");
  sub.add_flag("--skip-bad-rows", recording.skip_bad_rows, std::string(kSkipBadRowsHelp) + skip_help_tail);
}

}  // namespace gradcomp::cli
