#include <fmt/format.h>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <vector>

#include "experiments/commands.hpp"
#include "experiments/harness.hpp"
#include "experiments/html_report.hpp"
#include "experiments/merge.hpp"
#include "experiments/plot_script.hpp"
#include "experiments/report.hpp"

namespace gradcomp::cli {

namespace {
struct RunArgs {
  std::string experiment, out, shard;
  int threads = 0;
  bool resume = false, quiet = false, plots = false, report = false, dry_run = false;
};

// Runs the plot script on dir; says plainly why not when it cannot.
void MakePlots(const std::string& dir) {
  const std::string script = FindPlotScript();
  if (script.empty()) {
    fmt::print(stderr, "gradcomp run --plots: scripts/plot.py not found; no figures drawn\n");
    return;
  }
  if (!PythonHasMatplotlib()) {
    fmt::print(stderr, "gradcomp run --plots: /usr/bin/python3 with matplotlib and numpy is not available "
                       "(scripts/install-deps.sh installs them); no figures drawn\n");
    return;
  }
  if (RunPlotScript(script, dir, dir, "png,pdf", /*quiet=*/false) != 0)
    fmt::print(stderr, "gradcomp run --plots: the plot script failed\n");
}
struct TableArgs {
  std::string dir, format = "markdown";
};
}  // namespace

Runner AddRun(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* sub = app.add_subcommand(
      "run", "Run an experiment: its sweep x repetitions, every estimator on the same data; prints the table");
  sub->add_option("experiment", a->experiment, "Experiment TOML file")->required();
  sub->add_option("--out", a->out,
                  "Output directory (default results/<name>, results/<name>-shard-I-of-N with --shard)");
  sub->add_option("--threads", a->threads, "Worker threads (default: all cores); results do not depend on it");
  sub->add_option("--shard", a->shard,
                  "I/N: run only the I-th of N slices of the trial list (balanced by planned cost); combine "
                  "the N shard directories with `gradcomp merge`");
  sub->add_flag("--resume", a->resume, "Continue the run in --out, skipping finished trials");
  sub->add_flag("--quiet", a->quiet, "No progress output and no table on stdout");
  sub->add_flag("--dry-run", a->dry_run,
                "Check the experiment and its estimator settings, print the plan (trials and planned cost, per "
                "shard with --shard) and exit without running");
  sub->add_flag("--plots", a->plots, "Draw the figures with scripts/plot.py after the run (needs python3-matplotlib)");
  sub->add_flag("--report", a->report,
                "Write the run report (one self-contained HTML page, DIR/report.html) after the run");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    if (a->threads < 0) throw InputError("--threads: expected a non-negative integer");
    RunOptions opt;
    opt.out_dir = a->out;
    opt.threads = a->threads;
    opt.resume = a->resume;
    opt.quiet = a->quiet;
    if (!a->shard.empty()) opt.shard = ParseShard(a->shard);
    if (a->dry_run) {
      fmt::print("{}", PlanText(PrepareExperiment(a->experiment), opt.shard));
      return 0;
    }
    const int rc = RunExperiment(a->experiment, opt);
    const ExperimentConfig cfg = LoadExperiment(a->experiment);
    const std::string dir = a->out.empty() ? DefaultRunDir(cfg.name, opt.shard) : a->out;
    if (a->plots) MakePlots(dir);
    if (a->report) {
      const std::string page = WriteRunReport(dir, (std::filesystem::path(dir) / "report.html").string());
      if (!a->quiet) fmt::print(stderr, "gradcomp run --report: wrote {}\n", page);
    }
    if (!a->quiet) fmt::print("{}", RunTable(dir, TableFormat::kMarkdown));
    return rc;
  };
}

Runner AddMerge(CLI::App& app) {
  struct MergeArgs {
    std::vector<std::string> dirs;
    std::string out;
    bool quiet = false;
  };
  auto a = std::make_shared<MergeArgs>();
  CLI::App* sub = app.add_subcommand(
      "merge", "Combine the shard directories of `gradcomp run --shard I/N` into one run directory; prints the table");
  sub->add_option("dirs", a->dirs, "Shard directories (all N shards of one experiment)")->required();
  sub->add_option("--out", a->out, "Output run directory")->required();
  sub->add_flag("--quiet", a->quiet, "No summary line and no table on stdout");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    const MergeReport rep = MergeShards(a->dirs, a->out);
    if (!a->quiet) {
      fmt::print(stderr, "gradcomp merge {}: {} shard(s), {} trials -> {}\n", rep.experiment, rep.shards, rep.trials,
                 a->out);
      fmt::print("{}", RunTable(a->out, TableFormat::kMarkdown));
    }
    return 0;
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
