// The gradcomp subcommands, one file each. Each returns the process exit status;
// InputError (bad input) propagates to main, which prints it and exits with
// kExitBadInput; any other exception is an internal failure, kExitInternal.
#pragma once

#include <CLI/CLI.hpp>
#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "estimators/estimator.hpp"
#include "model/array_geometry.hpp"
#include "model/common.hpp"
#include "model/plausibility.hpp"
#include "model/recording.hpp"
#include "model/io/recording_stream.hpp"
#include "experiments/usecase/request.hpp"

namespace gradcomp::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitInternal = 1;  // an internal failure, or an estimator that failed
inline constexpr int kExitBadInput = 2;  // bad input: a message names file, line or key; nothing written

// Registers a subcommand on app; the returned function runs it when it was chosen.
using Runner = std::function<int()>;
Runner AddSimulate(CLI::App& app);
Runner AddCalibrate(CLI::App& app);
Runner AddCompensate(CLI::App& app);
Runner AddLocate(CLI::App& app);
Runner AddEstimators(CLI::App& app);
Runner AddModels(CLI::App& app);
Runner AddArrays(CLI::App& app);
Runner AddRun(CLI::App& app);
Runner AddMerge(CLI::App& app);
Runner AddAnalyze(CLI::App& app);
Runner AddTable(CLI::App& app);
Runner AddReport(CLI::App& app);
Runner AddImport(CLI::App& app);
Runner AddRerun(CLI::App& app);
Runner AddField(CLI::App& app);

// The message of a command-line parse error: an unknown command or option is named
// with the nearest valid one ("did you mean"), otherwise CLI11's message; both with
// where to find the valid ones.
std::string ExplainParseError(const CLI::App& app, int argc, const char* const* argv, const CLI::ParseError& e);

// Warnings on stderr after "gradcomp: warning: ", notes on stdout, as they come: how
// every command reports what a use case says (experiments/usecase/request.hpp).
class ConsoleReporter final : public Reporter {
 public:
  void Warn(const std::string& message) override;
  void Note(const std::string& message) override;
};
Reporter& Console();

// What --wmm-intensity does, said by every command that takes it (calibrate, analyze).
inline constexpr const char* kWmmIntensityHelp =
    "Scalar and integrated modes: the field's magnitude per row from the World Magnetic Model at the recording's "
    "lat, lon, height_km and date columns (a survey over which the Earth's field changes), instead of one constant";

// The option group of every command that reads a recording: the positional recording,
// --map (a flight-data file's column mapping) and --skip-bad-rows.
// skip_help_tail: what the command adds to --skip-bad-rows's help.
void AddRecordingOptions(CLI::App& sub, RecordingInput& recording, const std::string& skip_help_tail = "");

// Markdown of a settings table (an estimator's or a model's: docs/estimators.md,
// docs/models.md), and a table cell with its '|' escaped.
std::string MarkdownSettingTable(const SettingTable& table);
std::string Cell(const std::string& s);

// KEY=VALUE items of --set into estimator settings.
Settings ParseSettings(const std::vector<std::string>& kv);

}  // namespace gradcomp::cli
