#include "experiments/run/runner.hpp"

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fmt/format.h>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>
#include <unistd.h>

#include "experiments/results/output_guard.hpp"
#include "experiments/results/results_db.hpp"
#include "experiments/results/run_dir.hpp"
#include "experiments/results/tables.hpp"
#include "experiments/run/effective_experiment.hpp"
#include "experiments/run/memory_plan.hpp"
#include "experiments/run/shard_plan.hpp"
#include "experiments/run/trial.hpp"
#include "model/io/atomic_file.hpp"

namespace gradcomp {

namespace fs = std::filesystem;

namespace {

// The only state a signal handler needs: which signal asked to stop (0: none). A
// lock-free atomic, so that the handler may set it and the workers read it.
std::atomic<int> g_stop_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);
extern "C" void OnStopSignal(int sig) { g_stop_signal.store(sig); }

// Installs the stop handlers for its life and restores the previous ones after.
class StopSignals {
 public:
  StopSignals() {
    g_stop_signal.store(0);
    old_int_ = std::signal(SIGINT, OnStopSignal);
    old_term_ = std::signal(SIGTERM, OnStopSignal);
  }
  ~StopSignals() {
    std::signal(SIGINT, old_int_);
    std::signal(SIGTERM, old_term_);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  bool Requested() const { return g_stop_signal.load() != 0; }
  int Signal() const { return g_stop_signal.load(); }

 private:
  void (*old_int_)(int) = SIG_DFL;
  void (*old_term_)(int) = SIG_DFL;
};

// A TOML node as text (for comparing two nodes).
std::string NodeText(const toml::node& n) {
  std::ostringstream ss;
  n.visit([&](const auto& x) { ss << x; });
  return ss.str();
}

// The dotted keys whose values differ between two experiment tables (a key in one
// only counts as differing), in the order of `a` then of `b`'s new keys.
void ChangedKeys(const toml::table& a, const toml::table& b, const std::string& prefix, std::vector<std::string>& out) {
  const auto path = [&](std::string_view k) { return prefix.empty() ? std::string(k) : prefix + "." + std::string(k); };
  for (const auto& [k, v] : a) {
    const toml::node* w = b.get(k.str());
    if (w && v.is_table() && w->is_table()) ChangedKeys(*v.as_table(), *w->as_table(), path(k.str()), out);
    else if (!w || NodeText(v) != NodeText(*w)) out.push_back(path(k.str()));
  }
  for (const auto& [k, v] : b)
    if (!a.contains(k.str())) out.push_back(path(k.str()));
}

std::string ExperimentText(const ExperimentConfig& cfg) {
  std::ostringstream ss;
  ss << toml::toml_formatter(cfg.raw);
  return ss.str();
}

}  // namespace

PreparedExperiment PrepareExperiment(const std::string& experiment_path, const std::string& model) {
  PreparedExperiment x;
  x.cfg = model.empty() ? LoadExperiment(experiment_path) : LoadExperiment(experiment_path, model);
  const ExperimentConfig& cfg = x.cfg;
  x.points = ExpandSweep(cfg);
  for (const auto& p : x.points)
    if (p.config.calibration.samples < 4)
      throw InputError(fmt::format("{}: calibration.samples = {}: at least 4 calibration samples are needed",
                                   cfg.file, p.config.calibration.samples));
  // Every estimator setting typed and checked (Estimator::CheckOptions); nothing solved.
  for (const auto& p : x.points) x.specs.push_back(BuildEstimatorSpecs(p.config));
  std::set<std::string> seen;
  const auto add = [&](const std::vector<std::string>& warnings) {
    for (const auto& w : warnings)
      if (seen.insert(w).second) x.warnings.push_back(w);
  };
  add(cfg.warnings);
  // A point repeats the file's warnings; only those of its swept keys are its own.
  for (const auto& p : x.points)
    for (const auto& w : p.config.warnings)
      for (std::size_t k = 0; k < p.keys.size(); ++k)
        if (w.find(p.keys[k] + ":") != std::string::npos) {
          add({fmt::format("{} (sweep point {}: {} = {})", w, p.index + 1, p.keys[k], p.values[k])});
          break;
        }
  return x;
}

namespace {
MemoryPlan RunMemory(const PreparedExperiment& x, const ShardSpec& shard, int threads) {
  const long long trials = static_cast<long long>(ShardTrials(x.points, x.specs, x.cfg.repetitions, shard).size());
  return PlanMemory(x.points, x.specs, trials, threads);
}
}  // namespace

void CheckRunMemory(const PreparedExperiment& x, const ShardSpec& shard, int threads) {
  RefuseOverMemory(RunMemory(x, shard, threads), x.points, x.cfg.file);
}

std::string PlanText(const PreparedExperiment& x, const ShardSpec& shard, int threads) {
  const TrialPlan plan = PlanTrials(x.points, x.specs, x.cfg.repetitions);
  long long total_us = 0;
  for (long long c : plan.cost_us) total_us += c;
  std::string out = fmt::format("{}: {} sweep point(s) x {} repetition(s) = {} trials, planned {:.3g} s on one core\n",
                                x.cfg.name, x.points.size(), x.cfg.repetitions, plan.trials.size(),
                                static_cast<double>(total_us) * 1e-6);
  if (shard.active()) {
    const std::vector<int> assigned = AssignShards(plan.cost_us, shard.count);
    std::vector<long long> count(static_cast<std::size_t>(shard.count), 0), load = count;
    for (std::size_t i = 0; i < assigned.size(); ++i) {
      ++count[static_cast<std::size_t>(assigned[i])];
      load[static_cast<std::size_t>(assigned[i])] += plan.cost_us[i];
    }
    for (int i = 1; i <= shard.count; ++i)
      out += fmt::format("shard {}/{}: {} trials, planned {:.3g} s{}\n", i, shard.count,
                         count[static_cast<std::size_t>(i - 1)],
                         static_cast<double>(load[static_cast<std::size_t>(i - 1)]) * 1e-6,
                         i == shard.index ? "  <- this shard" : "");
  }
  out += "(planned: nominal single-core seconds from the estimators' evaluation budgets; a guide for "
         "balancing shards, not a promise)\n";
  out += MemoryText(RunMemory(x, shard, threads));
  return out;
}

RunResult RunExperiment(const std::string& experiment_path, const RunOptions& ropt) {
  const PreparedExperiment prepared = PrepareExperiment(experiment_path, ropt.model);
  const ExperimentConfig& cfg = prepared.cfg;
  const std::vector<SweepPoint>& points = prepared.points;
  const std::vector<std::vector<EstimatorSpec>>& specs = prepared.specs;

  for (const auto& w : prepared.warnings) fmt::print(stderr, "gradcomp: warning: {}\n", w);
  CheckRunMemory(prepared, ropt.shard, ropt.threads);  // before anything is written
  const std::string dir = ropt.out_dir.empty() ? DefaultRunDir(cfg.name, ropt.shard) : ropt.out_dir;
  std::vector<std::string> run_files = RunDirectoryFiles(dir);
  run_files.push_back(dir + "/report.html");  // written by --report, at the end: refused before the run
  for (const auto& f : run_files) RefuseOverwrite({"--out", f}, {{"the experiment file", experiment_path}});
  PrepareOutputDirectory(dir);
  std::error_code ec;
  DirLock lock(dir);
  const std::string db_path = dir + "/results.sqlite";
  ResultsDb db(db_path);
  const std::string text = ExperimentText(cfg);
  const std::string shard_text = ropt.shard.active() ? ropt.shard.Text() : "";
  if (auto old = db.Meta(meta::kExperiment)) {
    if (!ropt.resume)
      throw InputError(fmt::format("{}: already holds a run; use --resume to continue it, or another --out", dir));
    if (*old != text) {
      // A finished study grows by more repetitions (new trials only, the others kept);
      // any other change is named and refused.
      std::vector<std::string> changed;
      toml::table before;
      try {
        before = toml::parse(*old);
      } catch (const toml::parse_error&) {
      }
      ChangedKeys(before, cfg.raw, "", changed);
      const auto old_reps = before["repetitions"].value<long long>().value_or(1);
      const bool grows = changed == std::vector<std::string>{"repetitions"} && cfg.repetitions > old_reps &&
                         !ropt.shard.active() && !db.Meta(meta::kMergedFrom);
      if (!grows)
        throw InputError(fmt::format("{}: holds a run of a different experiment: {} changed since; --resume adds only "
                                     "repetitions (a larger `repetitions`, nothing else changed, not a shard); "
                                     "choose another --out",
                                     dir, changed.empty() ? std::string("its text") : fmt::format("{}", fmt::join(changed, ", "))));
      if (!ropt.quiet)
        fmt::print(stderr, "gradcomp run: {}: repetitions {} -> {}: the new trials are added to the {} done\n", dir,
                   old_reps, cfg.repetitions, db.DoneTrials().size());
      db.SetMeta(meta::kExperiment, text);
    }
    if (db.Meta(meta::kMergedFrom))
      throw InputError(fmt::format("{}: holds merged shards (gradcomp merge), not a run to resume; choose another --out",
                                   dir));
    const std::string old_shard = db.Meta(meta::kShard).value_or("");
    if (old_shard != shard_text)
      throw InputError(fmt::format("{}: holds {}, but this is {}; choose the matching --shard or another --out", dir,
                                   old_shard.empty() ? "an unsharded run" : "shard " + old_shard,
                                   shard_text.empty() ? "an unsharded run" : "shard " + shard_text));
  }
  // (An empty database, from a run killed before its first commit, starts afresh.)
  const long long reps = cfg.repetitions;
  // This process's trials: all of them, or its shard's in the cost-balanced plan.
  const std::vector<std::pair<long long, long long>> mine = ShardTrials(points, specs, reps, ropt.shard);
  const long long total = static_cast<long long>(mine.size());
  if (!db.Meta(meta::kExperiment)) {
    db.SetMeta(meta::kVersion, ProgramVersion());
    db.SetMeta(meta::kGitCommit, ProgramGitCommit());
    db.SetMeta(meta::kBackends, BackendVersionsJson());
    db.SetMeta(meta::kStartTime, NowIso());
    db.SetMeta(meta::kTrialsTotal, std::to_string(total));
    db.SetMeta(meta::kName, cfg.name);
    if (ropt.shard.active()) {
      db.SetMeta(meta::kShard, shard_text);
      db.SetAssigned(mine);
    }
    std::vector<PointRow> rows;
    for (const auto& p : points) rows.push_back({static_cast<long long>(p.index), p.keys, p.values});
    db.SetPoints(rows);
    db.SetMeta(meta::kExperiment, text);  // last: the mark of a started run
  } else if (!ropt.shard.active()) {
    db.SetMeta(meta::kTrialsTotal, std::to_string(total));  // more after a study grew
  } else {
    const std::set<std::pair<long long, long long>> want(mine.begin(), mine.end());
    if (db.Assigned() != want)
      throw InputError(fmt::format("{}: shard {} was started with another plan of trials (a different gradcomp "
                                   "version?); rerun every shard with one version",
                                   dir, shard_text));
  }
  db.SetMeta(meta::kExperimentFile, cfg.file);
  db.SetMeta(meta::kHost, HostName());

  // Work list: every trial of this process not yet done, in order.
  const auto done = db.DoneTrials();
  std::vector<std::pair<long long, long long>> work;
  for (const auto& t : mine)
    if (!done.count(t)) work.push_back(t);

  int threads = ropt.threads > 0 ? ropt.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::max(1, std::min<int>(threads, static_cast<int>(std::max<std::size_t>(1, work.size()))));

  const StopSignals stop;  // SIGINT/SIGTERM: finish the trials in flight, then stop
  std::atomic<bool> failed{false};

  const bool tty = isatty(STDERR_FILENO) && !ropt.quiet;
  std::atomic<std::size_t> next{0};
  std::atomic<long long> finished{static_cast<long long>(done.size())};
  std::mutex mu;  // guards db, progress output, per-point counters and the first error
  std::map<long long, long long> point_left;
  for (const auto& [p, r] : work) ++point_left[p];
  std::string worker_error;
  const auto t0 = std::chrono::steady_clock::now();
  const long long already = finished.load();
  if (!ropt.quiet)
    fmt::print(stderr, "gradcomp run {}: {} sweep point(s) x {} repetition(s) = {} trials{}, {} to do, {} thread(s) -> {}\n",
               cfg.name, points.size(), reps, static_cast<long long>(points.size()) * reps,
               ropt.shard.active() ? fmt::format(", shard {} has {}", shard_text, total) : "", work.size(), threads,
               dir);

  auto worker = [&]() {
    while (!stop.Requested() && !failed.load()) {
      const std::size_t i = next.fetch_add(1);
      if (i >= work.size()) return;
      const auto [p, r] = work[i];
      try {
        const bool first = p == 0 && r == 0;
        TrialOutput out = RunTrial(points[static_cast<std::size_t>(p)], r, specs[static_cast<std::size_t>(p)],
                                   first ? 8 : 0);
        std::lock_guard<std::mutex> g(mu);
        db.CommitTrial(p, r, out.rows, out.per_sample);
        const long long f = ++finished;
        if (tty) {
          const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          const double rate = static_cast<double>(f - already) / std::max(el, 1e-9);
          const double eta = rate > 0 ? static_cast<double>(total - f) / rate : 0;
          const int width = 30, fill = static_cast<int>(width * f / std::max<long long>(total, 1));
          fmt::print(stderr, "\r[{:#<{}}{:.<{}}] {}/{} trials, {:.2f}/s, ETA {:.0f} s   ", "", fill, "",
                     width - fill, f, total, rate, eta);
        } else if (--point_left[p] == 0 && !ropt.quiet) {
          const auto& sp = points[static_cast<std::size_t>(p)];
          std::vector<std::string> desc;
          for (std::size_t k = 0; k < sp.keys.size(); ++k) desc.push_back(sp.keys[k] + " = " + sp.values[k]);
          fmt::print(stderr, "point {}/{} done{}{}: {}/{} trials\n", p + 1, points.size(), desc.empty() ? "" : " ",
                     fmt::join(desc, ", "), f, total);
        }
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> g(mu);
        if (worker_error.empty()) worker_error = e.what();
        failed.store(true);
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t + 1 < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (tty) fmt::print(stderr, "\n");

  WriteRunOutputs(dir);
  nlohmann::json extra = nlohmann::json::object();
  extra["effective_experiment"] = EffectiveExperimentJson(cfg, BuildEstimatorSpecs(cfg));
  if (ropt.shard.active()) extra["shard"] = shard_text;
  WriteManifest(dir, db, threads, NowIso(), extra);
  if (!worker_error.empty()) throw std::runtime_error("trial failed: " + worker_error);
  const int sig = stop.Signal();
  if (sig > 0) {
    fmt::print(stderr, "gradcomp run: interrupted by signal {}: {} of {} trials kept in {}; continue with --resume\n",
               sig, finished.load(), total, dir);
    return {dir, 128 + sig};
  }
  return {dir, 0};
}

}  // namespace gradcomp
