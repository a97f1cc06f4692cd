#include "experiments/cli/input_arguments.hpp"

#include <filesystem>
#include <fmt/format.h>
#include <string>
#include <vector>

#include "experiments/results/output_guard.hpp"
#include "model/io/atomic_file.hpp"

namespace gradcomp::cli {

namespace {

// The strings of one argument value that may name a file.
std::vector<std::string> Candidates(const std::string& value) {
  std::vector<std::string> out = {value};
  const auto eq = value.find('=');
  if (eq != std::string::npos) out.push_back(value.substr(eq + 1));
  for (const std::string& v : std::vector<std::string>(out)) {
    if (v.find(',') == std::string::npos) continue;
    std::size_t start = 0;
    while (start <= v.size()) {
      const auto comma = v.find(',', start);
      out.push_back(v.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
  }
  return out;
}

// `table` reads a run directory's database alone and rewrites (--write) the tables
// derived from it: those are its outputs, never its inputs. Every other command that
// takes a run directory may read any file of it (the report reads trials.csv).
bool ReadsTheDerivedTables(const CLI::App& sub) { return sub.get_name() != "table"; }

void NoteValue(const std::string& file_label, const std::string& dir_label, const std::string& value,
               bool derived_tables, InputFiles& inputs) {
  namespace fs = std::filesystem;
  for (const std::string& path : Candidates(value)) {
    std::error_code ec;
    if (path.empty() || !fs::exists(path, ec)) continue;
    if (fs::is_directory(path, ec)) {
      const bool run_directory =
          fs::exists(fs::path(path) / "results.sqlite", ec) || fs::exists(fs::path(path) / "manifest.json", ec);
      if (!run_directory) continue;
      for (const std::string& f : derived_tables ? RunDirectoryFiles(path) : RunDirectoryStore(path))
        inputs.Add(dir_label, f);
      continue;
    }
    inputs.Add(file_label, path);
  }
}

}  // namespace

void NoteInputArguments(const CLI::App& app, InputFiles& inputs) {
  for (const CLI::App* sub : app.get_subcommands()) {
    std::string out;
    const bool derived_tables = ReadsTheDerivedTables(*sub);
    for (const CLI::Option* opt : sub->get_options()) {
      const std::string name = opt->get_name();
      if (name == "--out") {
        if (!opt->results().empty()) out = opt->results().back();
        continue;
      }
      const bool positional = !opt->nonpositional();
      const std::string file_label = positional ? "the input" : "the file given as " + name;
      const std::string dir_label =
          positional ? "a file of the run directory" : "a file of the run directory given as " + name;
      for (const std::string& value : opt->results()) NoteValue(file_label, dir_label, value, derived_tables, inputs);
    }
    if (!out.empty() && !IsStandardOutput(out)) RefuseNotedInput("--out " + out, out);
  }
}

}  // namespace gradcomp::cli
