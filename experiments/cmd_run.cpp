#include <fmt/format.h>
#include <optional>

#include "experiments/commands.hpp"
#include "experiments/harness.hpp"
#include "experiments/report.hpp"

namespace gradcomp::cli {

namespace {
struct RunArgs {
  std::string experiment, out;
  int threads = 0;
  bool resume = false, quiet = false;
};
struct TableArgs {
  std::string dir, format = "markdown";
};
}  // namespace

Runner AddRun(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* sub = app.add_subcommand(
      "run", "Run an experiment: its sweep x repetitions, every estimator on the same data; prints the table");
  sub->add_option("experiment", a->experiment, "Experiment TOML file")->required();
  sub->add_option("--out", a->out, "Output directory (default results/<name>)");
  sub->add_option("--threads", a->threads, "Worker threads (default: all cores); results do not depend on it");
  sub->add_flag("--resume", a->resume, "Continue the run in --out, skipping finished trials");
  sub->add_flag("--quiet", a->quiet, "No progress output and no table on stdout");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    if (a->threads < 0) throw InputError("--threads: expected a non-negative integer");
    RunOptions opt;
    opt.out_dir = a->out;
    opt.threads = a->threads;
    opt.resume = a->resume;
    opt.quiet = a->quiet;
    const int rc = RunExperiment(a->experiment, opt);
    if (!a->quiet) {
      const ExperimentConfig cfg = LoadExperiment(a->experiment);
      const std::string dir = a->out.empty() ? "results/" + cfg.name : a->out;
      fmt::print("{}", RunTable(dir, TableFormat::kMarkdown));
    }
    return rc;
  };
}

Runner AddTable(CLI::App& app) {
  auto a = std::make_shared<TableArgs>();
  CLI::App* sub = app.add_subcommand("table", "Print the comparison table of a run directory");
  sub->add_option("dir", a->dir, "Run directory")->required();
  sub->add_option("--format", a->format, "markdown or latex")->capture_default_str();
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    TableFormat f;
    if (a->format == "markdown") f = TableFormat::kMarkdown;
    else if (a->format == "latex") f = TableFormat::kLatex;
    else throw InputError(fmt::format("--format '{}': expected markdown or latex", a->format));
    fmt::print("{}", RunTable(a->dir, f));
    return 0;
  };
}

}  // namespace gradcomp::cli
