#include <fmt/format.h>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <vector>

#include "experiments/cli/commands.hpp"
#include "experiments/results/tables.hpp"
#include "experiments/run/runner.hpp"

namespace gradcomp::cli {

namespace {
struct RunArgs {
  std::string experiment, out, shard;
  int threads = 0;
  bool resume = false, quiet = false, plots = false, dry_run = false;
};

// scripts/plot.py next to the source tree, found from the executable's location or
// the working directory; empty when not found.
std::string FindPlotScript() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  std::vector<fs::path> candidates = {fs::path("scripts/plot.py")};
  if (!ec)
    for (fs::path d = exe.parent_path(); !d.empty() && d != d.root_path(); d = d.parent_path())
      candidates.push_back(d / "scripts/plot.py");
  for (const auto& c : candidates)
    if (fs::exists(c, ec)) return c.string();
  return "";
}

// Runs the plot script on dir; says plainly why not when it cannot.
void MakePlots(const std::string& dir) {
  const std::string script = FindPlotScript();
  if (script.empty()) {
    fmt::print(stderr, "gradcomp run --plots: scripts/plot.py not found; no figures drawn\n");
    return;
  }
  if (std::system("/usr/bin/python3 -c 'import matplotlib, numpy' >/dev/null 2>&1") != 0) {
    fmt::print(stderr, "gradcomp run --plots: /usr/bin/python3 with matplotlib and numpy is not available "
                       "(scripts/install-deps.sh installs them); no figures drawn\n");
    return;
  }
  const std::string cmd = "/usr/bin/python3 '" + script + "' '" + dir + "' --format png,pdf 1>&2";
  if (std::system(cmd.c_str()) != 0) fmt::print(stderr, "gradcomp run --plots: the plot script failed\n");
}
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
    const RunResult run = RunExperiment(a->experiment, opt);
    if (a->plots) MakePlots(run.dir);
    if (!a->quiet) fmt::print("{}", RunTable(run.dir, TableFormat::kMarkdown));
    return run.exit_status;
  };
}

}  // namespace gradcomp::cli
