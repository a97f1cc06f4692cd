#include <fmt/format.h>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <vector>

#include "experiments/cli/commands.hpp"
#include "experiments/results/html_report.hpp"
#include "experiments/results/plot_script.hpp"
#include "experiments/results/run_dir.hpp"
#include "experiments/results/tables.hpp"
#include "experiments/run/runner.hpp"

namespace gradcomp::cli {

namespace {
struct RunArgs {
  std::string experiment, out, shard, model;
  int threads = 0;
  bool resume = false, quiet = false, plots = false, report = false, dry_run = false;
};

// The dry run's line on the output directory: new, or what a run would find there.
std::string OutputDirectoryText(const std::string& dir, bool resume) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return fmt::format("output directory {} (new)\n", dir);
  if (!fs::is_directory(dir, ec))
    return fmt::format("output directory {}: collision: it is a file, not a directory; choose another --out\n", dir);
  if (fs::exists(fs::path(dir) / "results.sqlite", ec))
    return resume ? fmt::format("output directory {} holds a run: --resume continues it (when it is this "
                                "experiment's)\n",
                                dir)
                  : fmt::format("output directory {}: collision: it already holds a run; the run would refuse it: "
                                "add --resume to continue it, or choose another --out\n",
                                dir);
  return fmt::format("output directory {} (exists, holds no run)\n", dir);
}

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
}  // namespace

Runner AddRun(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* sub = app.add_subcommand(
      "run", "Run an experiment: its sweep x repetitions, every estimator on the same data; prints the table");
  sub->add_option("experiment", a->experiment, "Experiment TOML file")->required();
  sub->add_option("--out", a->out,
                  "Output directory (default results/<name>, results/<name>-shard-I-of-N with --shard)");
  sub->add_option("--threads", a->threads, "Worker threads: 0 (default) all cores; at most one per trial to run (a larger N runs that many; "
                  "N above the core count shares the cores); results do not depend on it");
  sub->add_option("--shard", a->shard,
                  "I/N: run only the I-th of N slices of the trial list (balanced by planned cost); combine "
                  "the N shard directories with `gradcomp merge`");
  sub->add_option("--model", a->model,
                  "Calibration model of every trial (see `gradcomp models`): overrides calibration.model");
  sub->add_flag("--resume", a->resume, "Continue the run in --out, skipping finished trials");
  sub->add_flag("--quiet", a->quiet, "No progress output and no table on stdout");
  sub->add_flag("--dry-run", a->dry_run,
                "Check the experiment and its estimator settings, print the plan (trials and planned cost, per "
                "shard with --shard; the memory it needs) and the output directory (new, or a collision with a run "
                "in it), and exit without running (exit 2 when the run would not fit in memory)");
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
    opt.model = a->model;
    if (!a->shard.empty()) opt.shard = ParseShard(a->shard);
    if (a->dry_run) {
      const PreparedExperiment prepared = PrepareExperiment(a->experiment, opt.model);
      for (const auto& w : prepared.warnings) fmt::print(stderr, "gradcomp: warning: {}\n", w);
      fmt::print("{}", PlanText(prepared, opt.shard, opt.threads));
      fmt::print("{}", OutputDirectoryText(opt.out_dir.empty() ? DefaultRunDir(prepared.cfg.name, opt.shard) : opt.out_dir,
                                           opt.resume));
      CheckRunMemory(prepared, opt.shard, opt.threads);  // the run would refuse it: so does the plan
      return 0;
    }
    const RunResult run = RunExperiment(a->experiment, opt);
    if (a->plots) MakePlots(run.dir);
    if (a->report) {
      const std::string page = WriteRunReport(run.dir, (std::filesystem::path(run.dir) / "report.html").string());
      if (!a->quiet) fmt::print(stderr, "gradcomp run --report: wrote {}\n", page);
    }
    if (!a->quiet) fmt::print("{}", RunTable(run.dir, TableFormat::kMarkdown));
    return run.exit_status;
  };
}

}  // namespace gradcomp::cli
