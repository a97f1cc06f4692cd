// gradcomp: calibration and compensation of vehicle magnetic interference for a
// four-fluxgate gradient-tensor gradiometer.
#include <CLI/CLI.hpp>
#include <exception>
#include <fmt/format.h>
#include <vector>

#include "experiments/cli/commands.hpp"
#include "experiments/cli/input_arguments.hpp"
#include "model/common.hpp"
#include "model/io/atomic_file.hpp"

#include <cstdio>
#include <string>
#include <unistd.h>

int main(int argc, char** argv) {
  CLI::App app{
      "gradcomp: calibrate and compensate the vehicle's magnetic interference on a "
      "four-sensor gradient-tensor gradiometer (Lv et al. 2013 model, many estimators)."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "gradcomp " GRADCOMP_VERSION);
  std::vector<gradcomp::cli::Runner> runners;
  runners.push_back(gradcomp::cli::AddSimulate(app));
  runners.push_back(gradcomp::cli::AddCalibrate(app));
  runners.push_back(gradcomp::cli::AddCompensate(app));
  runners.push_back(gradcomp::cli::AddLocate(app));
  runners.push_back(gradcomp::cli::AddImport(app));
  runners.push_back(gradcomp::cli::AddAnalyze(app));
  runners.push_back(gradcomp::cli::AddField(app));
  runners.push_back(gradcomp::cli::AddRun(app));
  runners.push_back(gradcomp::cli::AddRerun(app));
  runners.push_back(gradcomp::cli::AddMerge(app));
  runners.push_back(gradcomp::cli::AddTable(app));
  runners.push_back(gradcomp::cli::AddReport(app));
  runners.push_back(gradcomp::cli::AddEstimators(app));
  runners.push_back(gradcomp::cli::AddModels(app));
  runners.push_back(gradcomp::cli::AddArrays(app));
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    fmt::print(stderr, "gradcomp: error: {}\n", gradcomp::cli::ExplainParseError(app, argc, argv, e));
    return gradcomp::cli::kExitBadInput;
  }
  // An output written to standard output (--out - or --out /dev/stdout) has it to
  // itself: what the command says goes to stderr.
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool to_stdout = (a == "--out" && i + 1 < argc && gradcomp::IsStandardOutput(argv[i + 1])) ||
                           (a.rfind("--out=", 0) == 0 && gradcomp::IsStandardOutput(a.substr(6)));
    if (!to_stdout) continue;
    std::fflush(stdout);
    gradcomp::SetStandardOutputForOutputs(::dup(1));
    ::dup2(2, 1);
    break;
  }
  // The one place where errors become exit statuses: bad input (InputError, and
  // command-line parse errors above) 2, any other failure 1; a run stopped by a signal
  // returns 128 + signal itself.
  try {
    // Every file named on the command line is an input no output may replace.
    gradcomp::InputFiles inputs;
    gradcomp::cli::NoteInputArguments(app, inputs);
    for (auto& run : runners) {
      const int rc = run();
      if (rc >= 0) return rc;
    }
    return gradcomp::cli::kExitBadInput;
  } catch (const gradcomp::InputError& e) {
    fmt::print(stderr, "gradcomp: error: {}\n", e.what());
    return gradcomp::cli::kExitBadInput;
  } catch (const std::exception& e) {
    fmt::print(stderr, "gradcomp: internal error: {}\n", e.what());
    return gradcomp::cli::kExitInternal;
  }
}
