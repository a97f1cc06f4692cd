#include "experiments/harness.hpp"

#include <atomic>
#include <chrono>
#include <csignal>
#include <cmath>
#include <ctime>
#include <fcntl.h>
#include <filesystem>
#include <fmt/format.h>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <sys/file.h>
#include <thread>
#include <unistd.h>

#include "estimators/lls.hpp"
#include "estimators/registry.hpp"
#include "estimators/uncertainty.hpp"
#include "experiments/analysis.hpp"
#include "experiments/metrics.hpp"
#include "experiments/report.hpp"
#include "model/atomic_file.hpp"
#include "model/rng.hpp"

#ifndef GRADCOMP_VERSION
#define GRADCOMP_VERSION "unknown"
#endif
#ifndef GRADCOMP_GIT_COMMIT
#define GRADCOMP_GIT_COMMIT ""
#endif

namespace gradcomp {

namespace fs = std::filesystem;

const std::vector<std::string>& DefaultEstimatorNames() {
  static const std::vector<std::string> names = {
      "lls",           "gls",          "ga",           "ceres",           "ipopt",          "cmaes",         "nlopt:GN_ESCH",
      "nlopt:GN_ISRES", "nlopt:GN_CRS2_LM", "nlopt:LN_BOBYQA", "nlopt:LD_LBFGS", "nlopt:LD_SLSQP"};
  return names;
}

namespace {

std::uint64_t NameHash(const std::string& s) {  // FNV-1a
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

std::string NodeText(const toml::node& n) {
  if (auto i = n.as_integer()) return fmt::format("{}", i->get());
  if (auto f = n.as_floating_point()) return fmt::format("{}", f->get());
  if (auto s = n.as_string()) return s->get();
  if (auto b = n.as_boolean()) return b->get() ? "true" : "false";
  throw InputError("estimator settings must be numbers, strings or booleans");
}

}  // namespace

std::vector<EstimatorSpec> BuildEstimatorSpecs(const ExperimentConfig& cfg) {
  const EstimatorRegistry& reg = DefaultRegistry();
  const auto& names = cfg.estimators.names.empty() ? DefaultEstimatorNames() : cfg.estimators.names;
  for (const auto& entry : cfg.estimators.options)
    if (std::find(names.begin(), names.end(), entry.first) == names.end())
      throw InputError(fmt::format("{}: [estimators.\"{}\"] has options but '{}' is not in estimators.names",
                                   cfg.file, entry.first, entry.first));
  std::vector<EstimatorSpec> specs;
  for (const auto& name : names) {
    if (!reg.Contains(name))
      throw InputError(fmt::format("{}: estimators.names: unknown estimator '{}'; valid names: {}", cfg.file, name,
                                   reg.ValidNamesText()));
    reg.Create(name);  // unknown family members throw here
    for (const auto& s : specs)
      if (s.name == name) throw InputError(fmt::format("{}: estimators.names: '{}' listed twice", cfg.file, name));
    EstimatorSpec spec;
    spec.name = name;
    spec.options.bounds = Bounds::FromName(cfg.calibration.bounds);
    spec.options.time_budget_s = cfg.time_budget_s;
    auto it = cfg.estimators.options.find(name);
    if (it != cfg.estimators.options.end()) {
      for (const auto& [k, v] : it->second) {
        const std::string key(k.str());
        const std::string where = fmt::format("{}: estimators.\"{}\".{}", cfg.file, name, key);
        std::string text;
        try {
          text = NodeText(v);
        } catch (const InputError& e) {
          throw InputError(fmt::format("{}: {}", where, e.what()));
        }
        auto number = [&]() {
          auto d = v.value<double>();
          if (!d || !std::isfinite(*d)) throw InputError(where + ": expected a number");
          return *d;
        };
        if (key == "max_iterations") spec.options.max_iterations = static_cast<long long>(number());
        else if (key == "max_evaluations") spec.options.max_evaluations = static_cast<long long>(number());
        else if (key == "time_budget_s") spec.options.time_budget_s = number();
        else if (key == "function_tolerance") spec.options.function_tolerance = number();
        else if (key == "parameter_tolerance") spec.options.parameter_tolerance = number();
        else spec.options.settings.Set(key, text);
      }
    }
    std::string err;
    if (!spec.options.IsValid(&err))
      throw InputError(fmt::format("{}: estimators.\"{}\": {}", cfg.file, name, err));
    specs.push_back(std::move(spec));
  }
  return specs;
}

std::uint64_t TrialSeed(std::uint64_t experiment_seed, long long point, long long repetition) {
  return DeriveSeed({experiment_seed, static_cast<std::uint64_t>(point), static_cast<std::uint64_t>(repetition)});
}

TrialOutput RunTrial(const SweepPoint& pt, long long rep, const std::vector<EstimatorSpec>& specs,
                     std::size_t per_sample_count) {
  const ExperimentConfig& cfg = pt.config;
  const std::uint64_t seed = TrialSeed(cfg.seed, static_cast<long long>(pt.index), rep);
  const std::size_t ncal = static_cast<std::size_t>(cfg.calibration.samples);
  const std::size_t ntest = static_cast<std::size_t>(cfg.calibration.test_samples);
  const Recording all = ToRecording(Simulate(cfg.scenario, ncal + ntest, seed), cfg.name);
  const Recording test = all.Slice(ncal, ntest);
  const Gradiometer grad = Gradiometer::FromPositions(cfg.scenario.positions_m);
  const Theta truth = TrueCoefficients(cfg.scenario.vehicle).ToTheta();
  const EstimatorRegistry& reg = DefaultRegistry();

  TrialOutput out;
  for (std::size_t mi = 0; mi < cfg.calibration.modes.size(); ++mi) {
    const Mode mode = ModeFromString(cfg.calibration.modes[mi]);
    const CalibrationProblem problem(all, grad, mode, 0, ncal);
    const Identifiability id = AnalyzeIdentifiability(problem);
    const int rank = id.rank;
    // What the data allow: the bound on the identifiable coefficients (relative, as
    // theta_err_identifiable) and the best compensation this mode can reach.
    const double truth_id_norm = CalibrationProblem::ToInternal(ProjectTheta(id, truth)).norm();
    const double sigma = cfg.scenario.noise.sigma_nT;
    const double crlb_theta =
        truth_id_norm > 0 ? std::sqrt(CramerRaoBound(problem, sigma).mse_internal) / truth_id_norm : NAN;
    const double achievable = AchievableCompPercent(test, grad, id, truth);
    for (std::size_t ei = 0; ei < specs.size(); ++ei) {
      const EstimatorSpec& spec = specs[ei];
      EstimatorOptions opt = spec.options;
      opt.seed = DeriveSeed({seed, NameHash(spec.name)});
      TrialRow row;
      row.point = static_cast<long long>(pt.index);
      row.repetition = rep;
      row.mode_order = static_cast<int>(mi);
      row.estimator_order = static_cast<int>(ei);
      row.mode = ToString(mode);
      row.estimator = spec.name;
      row.seed = fmt::format("{}", seed);
      row.samples = static_cast<long long>(ncal);
      row.rank = rank;
      row.crlb_theta = crlb_theta;
      row.achievable_comp_percent = achievable;
      EstimatorSummary sum;
      try {
        sum = reg.Create(spec.name)->Solve(problem, opt);
      } catch (const std::exception& e) {  // invalid settings found late: record, go on
        sum = EstimatorSummary{};
        sum.status = SolveStatus::kFailed;
        sum.message = e.what();
      }
      row.status = ToString(sum.status);
      row.message = sum.message;
      row.iterations = sum.iterations;
      row.evaluations = sum.evaluations;
      row.solve_s = sum.solve_time_s;
      row.objective = sum.objective;
      const double nan = std::numeric_limits<double>::quiet_NaN();
      const bool usable = sum.status != SolveStatus::kFailed && sum.status != SolveStatus::kNumericalFailure &&
                          sum.theta.allFinite();
      if (usable) {
        const CompensationMetrics m =
            EvaluateCompensation(test, grad, Coefficients::FromTheta(sum.theta), per_sample_count);
        row.comp_percent = m.comp_percent;
        row.before_nT_m = m.before_nT_m;
        row.after_nT_m = m.after_nT_m;
        row.after_true_nT_m = m.after_true_nT_m;
        row.theta_err = ThetaError(sum.theta, truth);
        row.theta_err_identifiable = ThetaErrorIdentifiable(id, sum.theta, truth);
        row.efficiency = row.theta_err_identifiable > 0 && crlb_theta > 0
                             ? crlb_theta * crlb_theta / (row.theta_err_identifiable * row.theta_err_identifiable)
                             : nan;
        for (std::size_t s = 0; s < m.before_each.size(); ++s)
          out.per_sample.push_back({row.mode_order, row.estimator_order, row.mode, row.estimator, static_cast<int>(s),
                                    m.before_each[s], m.after_each[s]});
      } else {
        row.comp_percent = row.before_nT_m = row.after_nT_m = row.after_true_nT_m = nan;
        row.theta_err = row.theta_err_identifiable = row.efficiency = nan;
      }
      out.rows.push_back(std::move(row));
    }
  }
  return out;
}

namespace {

std::atomic<int> g_stop_signal{0};
extern "C" void OnStopSignal(int sig) { g_stop_signal.store(sig); }

std::string ExperimentText(const ExperimentConfig& cfg) {
  std::ostringstream ss;
  ss << toml::toml_formatter(cfg.raw);
  return ss.str();
}

}  // namespace

DirLock::DirLock(const std::string& dir) {
  const std::string path = dir + "/.lock";
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(fmt::format("{}: cannot create the lock file", path));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    throw InputError(fmt::format("{}: another gradcomp process is using this output directory; wait for it to "
                                 "finish or choose another --out",
                                 dir));
  }
}

DirLock::~DirLock() {
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
}

std::string NowIso() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string HostName() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

std::string BackendVersionsJson() {
  nlohmann::json libs = nlohmann::json::object();
  for (const auto& [k, v] : BackendVersions()) libs[k] = v;
  libs["fmt"] = fmt::format("{}.{}.{}", FMT_VERSION / 10000, FMT_VERSION / 100 % 100, FMT_VERSION % 100);
  libs["toml++"] = fmt::format("{}.{}.{}", TOML_LIB_MAJOR, TOML_LIB_MINOR, TOML_LIB_PATCH);
  libs["nlohmann_json"] = fmt::format("{}.{}.{}", NLOHMANN_JSON_VERSION_MAJOR, NLOHMANN_JSON_VERSION_MINOR,
                                      NLOHMANN_JSON_VERSION_PATCH);
  return libs.dump();
}

void WriteManifest(const std::string& dir, const ResultsDb& db, const nlohmann::json& threads,
                   const std::string& end_time, const nlohmann::json& extra) {
  nlohmann::json j;
  j["experiment"] = db.Meta("name").value_or("");
  j["experiment_file"] = db.Meta("experiment_file").value_or("");
  j["resolved_experiment"] = db.Meta("experiment").value_or("");
  j["version"] = db.Meta("version").value_or(GRADCOMP_VERSION);
  j["git_commit"] = db.Meta("git_commit").value_or(GRADCOMP_GIT_COMMIT);
  j["compiler"] = fmt::format("{} {}", "gcc-compatible", __VERSION__);
  j["libraries"] = nlohmann::json::parse(db.Meta("backends").value_or(BackendVersionsJson()));
  j["host"] = HostName();
  j["start_time"] = db.Meta("start_time").value_or("");
  j["end_time"] = end_time;
  j["threads"] = threads;
  j["trials_done"] = db.DoneTrials().size();
  j["trials_total"] = std::stoll(db.Meta("trials_total").value_or("0"));
  for (const auto& [k, v] : extra.items()) j[k] = v;
  WriteFileAtomically(dir + "/manifest.json", j.dump(2) + "\n");
}

std::string ShardSpec::Text() const { return fmt::format("{}/{}", index, count); }

ShardSpec ParseShard(const std::string& text, const std::string& what) {
  const auto bad = [&]() {
    return InputError(fmt::format("{} '{}': expected I/N with integers 1 <= I <= N (e.g. 2/8)", what, text));
  };
  const auto slash = text.find('/');
  if (slash == std::string::npos) throw bad();
  auto number = [&](const std::string& part) {
    if (part.empty() || part.size() > 9 || part.find_first_not_of("0123456789") != std::string::npos) throw bad();
    return std::stoi(part);
  };
  ShardSpec s;
  s.index = number(text.substr(0, slash));
  s.count = number(text.substr(slash + 1));
  if (s.count < 1 || s.index < 1 || s.index > s.count) throw bad();
  return s;
}

std::string DefaultRunDir(const std::string& name, const ShardSpec& shard) {
  // Any text may name an experiment (it is escaped wherever it is shown); only a name
  // that is one plain path component can name its default directory.
  if (name.find('/') != std::string::npos || name == "." || name == "..")
    throw InputError(fmt::format("experiment name '{}' cannot be a directory name under results/ (it holds '/' "
                                 "or is . or ..): give the output directory with --out DIR",
                                 name));
  if (!shard.active()) return "results/" + name;
  return fmt::format("results/{}-shard-{}-of-{}", name, shard.index, shard.count);
}

long long PlannedTrialMicros(const ExperimentConfig& cfg, const std::vector<EstimatorSpec>& specs) {
  // Nominal per-sample costs (results/bench): simulation ~0.55 us, statistics,
  // identifiability and test-set metrics ~0.2 us per sample and mode.
  const double ncal = cfg.calibration.samples, ntest = cfg.calibration.test_samples;
  double seconds = 5.5e-7 * (ncal + ntest);
  const EstimatorRegistry& reg = DefaultRegistry();
  for (std::size_t m = 0; m < cfg.calibration.modes.size(); ++m) {
    seconds += 2e-7 * (ncal + ntest) + 1e-4;
    for (const auto& spec : specs) {
      const double planned = reg.Create(spec.name)->PlannedSeconds(cfg.calibration.samples, spec.options);
      seconds += std::min(std::max(planned, 0.0), spec.options.time_budget_s) + 5e-8 * ntest;
    }
  }
  return std::max<long long>(1, std::llround(seconds * 1e6));
}

std::vector<int> AssignShards(const std::vector<long long>& cost_us, int count) {
  if (count < 1) throw std::invalid_argument("AssignShards: count must be >= 1");
  std::vector<std::size_t> order(cost_us.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cost_us[a] > cost_us[b]; });
  std::vector<long long> load(static_cast<std::size_t>(count), 0);
  std::vector<int> shard(cost_us.size(), 0);
  for (std::size_t i : order) {
    const auto least = std::min_element(load.begin(), load.end());  // first of the smallest
    shard[i] = static_cast<int>(least - load.begin());
    *least += cost_us[i];
  }
  return shard;
}

TrialPlan PlanTrials(const std::vector<SweepPoint>& points, const std::vector<std::vector<EstimatorSpec>>& specs,
                     long long repetitions) {
  TrialPlan plan;
  for (std::size_t p = 0; p < points.size(); ++p) {
    const long long c = PlannedTrialMicros(points[p].config, specs[p]);
    for (long long r = 0; r < repetitions; ++r) {
      plan.trials.emplace_back(static_cast<long long>(p), r);
      plan.cost_us.push_back(c);
    }
  }
  return plan;
}

std::vector<std::pair<long long, long long>> ShardTrials(const std::vector<SweepPoint>& points,
                                                         const std::vector<std::vector<EstimatorSpec>>& specs,
                                                         long long repetitions, const ShardSpec& shard) {
  TrialPlan plan = PlanTrials(points, specs, repetitions);
  if (!shard.active()) return std::move(plan.trials);
  const std::vector<int> assigned = AssignShards(plan.cost_us, shard.count);
  std::vector<std::pair<long long, long long>> mine;
  for (std::size_t i = 0; i < plan.trials.size(); ++i)
    if (assigned[i] == shard.index - 1) mine.push_back(plan.trials[i]);
  return mine;
}

PreparedExperiment PrepareExperiment(const std::string& experiment_path) {
  PreparedExperiment x;
  x.cfg = LoadExperiment(experiment_path);
  const ExperimentConfig& cfg = x.cfg;
  x.points = ExpandSweep(cfg);
  for (const auto& p : x.points) x.specs.push_back(BuildEstimatorSpecs(p.config));
  for (const auto& p : x.points)
    if (p.config.calibration.samples < 4)
      throw InputError(fmt::format("{}: calibration.samples = {}: at least 4 calibration samples are needed",
                                   cfg.file, p.config.calibration.samples));

  // Estimator settings are checked by the estimators themselves: try each once on a
  // tiny problem so that a bad setting is a usage error (exit 2) before the run starts.
  for (std::size_t p = 0; p < x.points.size(); ++p) {
    const ExperimentConfig& pc = x.points[p].config;
    const Recording tiny = ToRecording(Simulate(pc.scenario, 8, 1), "settings check");
    const Gradiometer grad = Gradiometer::FromPositions(pc.scenario.positions_m);
    for (const auto& spec : x.specs[p]) {
      EstimatorOptions o = spec.options;
      o.time_budget_s = std::min(o.time_budget_s, 0.05);
      for (const auto& m : pc.calibration.modes) {
        try {
          DefaultRegistry().Create(spec.name)->Solve(CalibrationProblem(tiny, grad, ModeFromString(m)), o);
        } catch (const InputError& e) {
          throw InputError(fmt::format("{}: [estimators.\"{}\"]: {}", cfg.file, spec.name, e.what()));
        }
      }
    }
  }
  return x;
}

std::string PlanText(const PreparedExperiment& x, const ShardSpec& shard) {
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
  return out;
}

int RunExperiment(const std::string& experiment_path, const RunOptions& ropt) {
  const PreparedExperiment prepared = PrepareExperiment(experiment_path);
  const ExperimentConfig& cfg = prepared.cfg;
  const std::vector<SweepPoint>& points = prepared.points;
  const std::vector<std::vector<EstimatorSpec>>& specs = prepared.specs;

  const std::string dir = ropt.out_dir.empty() ? DefaultRunDir(cfg.name, ropt.shard) : ropt.out_dir;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create the output directory: {}", dir, ec.message()));
  DirLock lock(dir);
  const std::string db_path = dir + "/results.sqlite";
  ResultsDb db(db_path);
  const std::string text = ExperimentText(cfg);
  const std::string shard_text = ropt.shard.active() ? ropt.shard.Text() : "";
  if (auto old = db.Meta("experiment")) {
    if (!ropt.resume)
      throw InputError(fmt::format("{}: already holds a run; use --resume to continue it, or another --out", dir));
    if (*old != text)
      throw InputError(fmt::format("{}: holds a run of a different experiment (the file changed since); "
                                   "choose another --out",
                                   dir));
    if (db.Meta("merged_from"))
      throw InputError(fmt::format("{}: holds merged shards (gradcomp merge), not a run to resume; choose another --out",
                                   dir));
    const std::string old_shard = db.Meta("shard").value_or("");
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
  if (!db.Meta("experiment")) {
    db.SetMeta("version", GRADCOMP_VERSION);
    db.SetMeta("git_commit", GRADCOMP_GIT_COMMIT);
    db.SetMeta("backends", BackendVersionsJson());
    db.SetMeta("start_time", NowIso());
    db.SetMeta("trials_total", std::to_string(total));
    db.SetMeta("name", cfg.name);
    if (ropt.shard.active()) {
      db.SetMeta("shard", shard_text);
      db.SetAssigned(mine);
    }
    std::vector<PointRow> rows;
    for (const auto& p : points) rows.push_back({static_cast<long long>(p.index), p.keys, p.values});
    db.SetPoints(rows);
    db.SetMeta("experiment", text);  // last: the mark of a started run
  } else if (ropt.shard.active()) {
    const std::set<std::pair<long long, long long>> want(mine.begin(), mine.end());
    if (db.Assigned() != want)
      throw InputError(fmt::format("{}: shard {} was started with another plan of trials (a different gradcomp "
                                   "version?); rerun every shard with one version",
                                   dir, shard_text));
  }
  db.SetMeta("experiment_file", cfg.file);
  db.SetMeta("host", HostName());

  // Work list: every trial of this process not yet done, in order.
  const auto done = db.DoneTrials();
  std::vector<std::pair<long long, long long>> work;
  for (const auto& t : mine)
    if (!done.count(t)) work.push_back(t);

  int threads = ropt.threads > 0 ? ropt.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::max(1, std::min<int>(threads, static_cast<int>(std::max<std::size_t>(1, work.size()))));

  g_stop_signal.store(0);
  auto old_int = std::signal(SIGINT, OnStopSignal);
  auto old_term = std::signal(SIGTERM, OnStopSignal);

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
    while (g_stop_signal.load() == 0) {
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
        g_stop_signal.store(-1);
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t + 1 < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (tty) fmt::print(stderr, "\n");
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);

  WriteRunOutputs(dir);
  nlohmann::json extra = nlohmann::json::object();
  if (ropt.shard.active()) extra["shard"] = shard_text;
  WriteManifest(dir, db, threads, NowIso(), extra);
  if (!worker_error.empty()) throw std::runtime_error("trial failed: " + worker_error);
  const int sig = g_stop_signal.load();
  if (sig > 0) {
    fmt::print(stderr, "gradcomp run: interrupted by signal {}: {} of {} trials kept in {}; continue with --resume\n",
               sig, finished.load(), total, dir);
    return 128 + sig;
  }
  return 0;
}

}  // namespace gradcomp
