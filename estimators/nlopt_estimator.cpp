// `nlopt:ALGO`: any NLopt 2.7 algorithm by its NLopt name (GN_ESCH, LN_BOBYQA, ...),
// minimising F in internal coordinates. Gradient-based algorithms (xD_*) get the exact
// gradient. F is evaluated in the cancellation-free form of qr_objective.hpp (so that
// derivative-free methods can resolve the optimum to ~1e-12 rather than ~1e-8) and
// handed to NLopt divided by F(0) (so that its Hessian is O(1) for the quasi-Newton
// methods, which start from the identity; LD_SLSQP stalls on large problems without).
//
// Defaults and behaviour (documented contract):
// - Start: x = 0 projected into the bounds for local algorithms (L*), the box centre
//   for global ones (G*, which need a finite box: needs_box, so --bounds none uses
//   Bounds::WideBox()).
// - Bounds: passed to NLopt as given (infinite sides allowed for local algorithms).
//   LN_NEWUOA ignores bounds (uses_bounds = false); LN_PRAXIS only rejects points
//   outside them. The returned point is the best evaluated point (inside the bounds
//   unless the algorithm ignores them).
// - Evaluation limit (options.max_evaluations, 0 = default):
//     local gradient-based (LD_*, AUGLAG, AUGLAG_EQ)   10 000
//     local derivative-free (LN_*)                     40 000
//     LN_NEWUOA_BOUND (~5 ms per evaluation at a bound)  2 000
//     GN_ESCH                                       3 000 000
//     GN_ISRES (population 50, not NLopt's 740)       200 000
//     GN_CRS2_LM                                      200 000
//     *MLSL* (each local search at most 2 000)         20 000
//     other global algorithms (DIRECT family)         100 000
//   (chosen so that GN_ESCH, GN_ISRES and GN_CRS2_LM reach F <= 1e-3 F(0) with margin
//   on a noise-free reference-mode problem in the wide box, in about a second each;
//   the accuracy class each algorithm promises is in its registration below).
//   NLopt exposes no iteration count: summary.iterations reports evaluations, and a
//   nonzero options.max_iterations acts as a further evaluation cap (status
//   max_iterations when it is the binding one).
// - Time: maxtime = options.time_budget_s (and a deadline check in the objective that
//   forces a stop, except for GN_ORIG_DIRECT*, which a forced stop crashes: those stop
//   at maxtime, checked between their iterations).
// - Tolerances: ftol_rel = options.function_tolerance, xtol_rel =
//   options.parameter_tolerance (also given to the local optimiser, below).
// - Local optimiser of AUGLAG / MLSL variants: LD_LBFGS for the derivative-based and
//   the generic (AUGLAG, AUGLAG_EQ, G_MLSL, G_MLSL_LDS) variants, LN_BOBYQA for the
//   derivative-free ones (LN_AUGLAG*, GN_MLSL*); its evaluation limit is 2 000 per local
//   search (MLSL) or the outer limit (AUGLAG). Setting `local` overrides it.
// - Randomness: nlopt::srand(options.seed) right before each optimize. NLopt's RNG is
//   library-global state (thread-local in some builds, not guaranteed), so the solves
//   of stochastic algorithms are serialised by a process-wide mutex: results do not
//   depend on the thread count. Deterministic algorithms run concurrently. The time
//   budget starts once the mutex is held; summary.solve_time_s includes the wait.
// - Unsupported (not listed; rejected with the reason): LD_LBFGS_NOCEDAL (not
//   implemented by NLopt 2.7) and any algorithm the installed library rejects for a
//   36-dimensional problem, found by a 2-evaluation probe at first use: with Debian's
//   libnlopt 2.7.1 that is GN_AGS (few dimensions only) and GD_STOGO / GD_STOGO_RAND
//   (StoGO not compiled in).
//
// Settings ([estimators."nlopt:ALGO"] or --setting):
//   population    integer >= 1: population of CRS2 / ISRES / ESCH / MLSL
//                 (default: ISRES 50; otherwise NLopt's own choice: CRS2 10(n+1),
//                 ESCH 40 parents + 60 offspring, MLSL 4 points per iteration)
//   local         NLopt name of the local optimiser of AUGLAG* / *MLSL* (an L* algorithm)
//   initial_step  number > 0: NLopt's initial step in internal units (default: NLopt's,
//                 from the bounds and the start point)
#include <nlopt.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cctype>
#include <climits>
#include <fmt/format.h>
#include <limits>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "estimators/qr_objective.hpp"
#include "estimators/registry.hpp"

namespace gradcomp {

namespace {

constexpr int kN = kNumTheta;
constexpr const char* kPrefix = "nlopt:";
// GN_ISRES's default population (NLopt's own, 20 (n + 1) = 740, converges far slower
// here: about 1e-3 F(0) after 400 000 evaluations against 1e-11 F(0) after 200 000).
constexpr long long kIsresPopulation = 50;

struct AlgoTraits {
  nlopt::algorithm alg = nlopt::LN_BOBYQA;
  std::string name;  // NLopt's short name, e.g. "GN_ESCH"
  bool global = false;
  bool gradient = false;
  bool stochastic = false;
  bool uses_bounds = true;
  bool population = false;  // honours set_population
  bool needs_local = false; // AUGLAG / MLSL variants: a local optimiser is configured
  // NLopt's translation of the original DIRECT (GN_ORIG_DIRECT*) reads arrays it has not
  // filled when an evaluation forces a stop (a segmentation fault in direct_direct_,
  // seen with a 20 ms budget): it is stopped by maxtime alone, between its iterations.
  bool force_stop_safe = true;
  bool supported = true;
  std::string why_not;  // when !supported
  long long default_maxeval = 0;
  EstimatorInfo info;
};

bool StartsWith(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

// The settings of one algorithm (population and local only where they apply), one row
// each: what ReadSettings checks and the docs list.
SettingTable SettingTableOf(const AlgoTraits& t) {
  SettingTable table;
  if (t.population) {
    const std::string def = t.name == "GN_ISRES"   ? "50"
                            : t.name == "GN_CRS2_LM" ? "NLopt's: 10 (n + 1)"
                            : t.name == "GN_ESCH"    ? "NLopt's: 40 parents + 60 offspring"
                                                     : "NLopt's: 4 points per iteration";
    table.push_back({"population", SettingType::kInteger, def, "[1, 10000000]", "the algorithm's population"});
  }
  if (t.needs_local)
    table.push_back({"local", SettingType::kName, t.gradient ? "LD_LBFGS" : "LN_BOBYQA", "",
                     "the NLopt name of the local optimiser (a supported L* algorithm, not AUGLAG)"});
  table.push_back({"initial_step", SettingType::kNumber, "NLopt's, from the bounds and the start", "> 0",
                   "NLopt's initial step, in internal units"});
  return table;
}
bool Contains(const std::string& s, const char* p) { return s.find(p) != std::string::npos; }

// Serialises the solves that draw from NLopt's global random-number generator.
std::mutex& RngMutex() {
  static std::mutex m;
  return m;
}

// Probe whether the library accepts the algorithm for a 36-dimensional problem (GN_AGS
// is limited to few dimensions; LD_LBFGS_NOCEDAL is not implemented; STOGO needs a C++
// build). Runs 2 evaluations of a trivial function on the unit box.
std::string ProbeUnsupported(const AlgoTraits& t) {
  if (t.alg == nlopt::LD_LBFGS_NOCEDAL) return "not implemented by NLopt 2.7";
  try {
    nlopt::opt o(t.alg, kN);
    o.set_min_objective(
        [](unsigned n, const double* x, double* g, void*) {
          double f = 0;
          for (unsigned i = 0; i < n; ++i) {
            f += x[i] * x[i];
            if (g) g[i] = 2 * x[i];
          }
          return f;
        },
        nullptr);
    o.set_lower_bounds(-1.0);
    o.set_upper_bounds(1.0);
    o.set_maxeval(2);
    if (t.needs_local) {
      nlopt::opt local(t.gradient || !StartsWith(t.name, "LN_") ? nlopt::LD_LBFGS : nlopt::LN_BOBYQA, kN);
      local.set_maxeval(2);
      o.set_local_optimizer(local);
    }
    std::vector<double> x(kN, 0.5);
    double f = 0;
    o.optimize(x, f);
  } catch (const std::invalid_argument& e) {
    return fmt::format("NLopt rejects it for {} unknowns ({})", kN, e.what());
  } catch (const std::exception&) {
    // roundoff or other run-time results on the probe are fine: the algorithm runs.
  }
  return {};
}

std::vector<AlgoTraits> BuildTable() {
  std::vector<AlgoTraits> table;
  for (int a = 0; a < NLOPT_NUM_ALGORITHMS; ++a) {
    AlgoTraits t;
    t.alg = static_cast<nlopt::algorithm>(a);
    const char* s = nlopt_algorithm_to_string(static_cast<nlopt_algorithm>(a));
    if (!s) continue;
    t.name = s;
    const std::string& n = t.name;
    t.global = n[0] == 'G';
    // xD_ algorithms use the gradient; AUGLAG / AUGLAG_EQ / G_MLSL* get it through
    // their (derivative-based) local optimiser.
    t.gradient = n.size() > 1 && n[1] == 'D';
    t.needs_local = Contains(n, "AUGLAG") || Contains(n, "MLSL");
    t.force_stop_safe = !StartsWith(n, "GN_ORIG_DIRECT");
    if (n == "AUGLAG" || n == "AUGLAG_EQ" || n == "G_MLSL" || n == "G_MLSL_LDS") t.gradient = true;
    // Algorithms that draw from NLopt's generator (checked: the seed changes their
    // result). GN_DIRECT_L_RAND_NOSCAL is not among them: NLopt 2.7 runs it as
    // GN_DIRECT_L_NOSCAL (its dispatch tests for GN_DIRECT_L_RAND only).
    t.stochastic = n == "GN_DIRECT_L_RAND" || n == "GD_STOGO_RAND" || n == "LN_PRAXIS" || n == "GN_CRS2_LM" ||
                   n == "GN_ISRES" || n == "GN_ESCH" || n == "GN_MLSL" || n == "GD_MLSL" || n == "G_MLSL";
    t.population = n == "GN_CRS2_LM" || n == "GN_ISRES" || n == "GN_ESCH" || Contains(n, "MLSL") ||
                   n == "GD_STOGO_RAND";
    t.uses_bounds = n != "LN_NEWUOA";
    if (n == "GN_ESCH")
      t.default_maxeval = 3000000;
    else if (n == "LN_NEWUOA_BOUND")
      t.default_maxeval = 2000;  // ~5 ms per evaluation once bounds are active
    else if (n == "GN_ISRES" || n == "GN_CRS2_LM")
      t.default_maxeval = 200000;
    else if (Contains(n, "MLSL"))
      t.default_maxeval = 20000;
    else if (t.global)
      t.default_maxeval = 100000;
    else if (t.gradient)
      t.default_maxeval = 10000;
    else
      t.default_maxeval = 40000;
    {
      // The probe may draw from NLopt's generator too.
      std::lock_guard<std::mutex> lock(RngMutex());
      t.why_not = ProbeUnsupported(t);
    }
    t.supported = t.why_not.empty();
    std::string desc = fmt::format("NLopt {}", nlopt_algorithm_name(static_cast<nlopt_algorithm>(a)));
    if (t.needs_local) desc += t.gradient ? " [local LD_LBFGS]" : " [local LN_BOBYQA]";
    // Accuracy classes, measured and checked by the conformance suite on a noise-free
    // trirectangular problem and on a skewed array with a target 8 m away at 1 nT
    // (test_conformance.cpp; ratios are of the excess over the optimum,
    // (F - F*) / (F(0) - F*), in the default budget inside the wide box):
    //   LN_BOBYQA, LD_LBFGS, LD_SLSQP     local optimum (to 1e-6 of the optimum)
    //   GN_ISRES, GN_CRS2_LM              global, 1e-3 (measured <= 3e-11)
    //   GN_ESCH                           global, 1e-2 (measured 1.7e-4 and, on another
    //                                     such problem, 2.5e-3: 1e-3 was not honest)
    //   DIRECT family (GN_DIRECT*, GN_ORIG_DIRECT*)
    //                                     global, 0.3 (measured 3e-3 to 0.1: DIRECT's
    //                                     hyper-rectangles do not resolve 36 dimensions
    //                                     in 100 000 evaluations)
    //   the others                        best effort (finite, in the bounds, F <= F(0))
    Accuracy accuracy = Accuracy::kBestEffort;
    double ratio = 1.0;
    const bool direct = n.rfind("GN_DIRECT", 0) == 0 || n.rfind("GN_ORIG_DIRECT", 0) == 0;
    if (n == "LN_BOBYQA" || n == "LD_LBFGS" || n == "LD_SLSQP") accuracy = Accuracy::kLocalOptimum;
    if (n == "GN_ISRES" || n == "GN_CRS2_LM") accuracy = Accuracy::kGlobalWithinBudget, ratio = 1e-3;
    if (n == "GN_ESCH") accuracy = Accuracy::kGlobalWithinBudget, ratio = 1e-2;
    if (direct) accuracy = Accuracy::kGlobalWithinBudget, ratio = 0.3;
    t.info = EstimatorInfo{kPrefix + n, desc, t.uses_bounds, /*needs_box=*/t.global, t.stochastic, accuracy, ratio,
                           SettingTableOf(t), "nlopt"};
    table.push_back(std::move(t));
  }
  return table;
}

const std::vector<AlgoTraits>& Table() {
  static const std::vector<AlgoTraits> table = BuildTable();
  return table;
}

std::string SupportedNames() {
  std::vector<std::string> names;
  for (const auto& t : Table())
    if (t.supported) names.push_back(t.name);
  return fmt::format("{}", fmt::join(names, ", "));
}

const AlgoTraits* Find(const std::string& short_name) {
  for (const auto& t : Table())
    if (t.name == short_name) return &t;
  return nullptr;
}

// F and its gradient: the cancellation-free QR form for the coefficients model, the
// model's sufficient statistics otherwise.
struct Objective {
  const QrObjective* qr = nullptr;
  const ModelProblem* model = nullptr;
  double ValueAndGradient(const double* x, double* g) const {
    return qr ? qr->ValueAndGradient(x, g) : model->ObjectiveAndGradient(x, g);
  }
};

struct CallbackData {
  const Objective* objective = nullptr;
  int n = kN;
  double scale = 1.0;  // NLopt sees F / scale (and its gradient / scale)
  const Deadline* deadline = nullptr;
  nlopt::opt* opt = nullptr;
  const double* lb = nullptr;
  const double* ub = nullptr;
  bool check_bounds = true;
  bool may_force_stop = true;  // AlgoTraits::force_stop_safe
  long long evaluations = 0;
  bool non_finite = false;
  bool time_out = false;
  double best_f = std::numeric_limits<double>::infinity();
  std::vector<double> best_x;
};

double Callback(unsigned /*n*/, const double* x, double* grad, void* data) {
  auto* d = static_cast<CallbackData*>(data);
  ++d->evaluations;
  const double f = d->objective->ValueAndGradient(x, grad) * d->scale;
  if (grad)
    for (int i = 0; i < d->n; ++i) grad[i] *= d->scale;
  if (!std::isfinite(f)) {
    d->non_finite = true;
  } else if (f < d->best_f) {
    bool inside = true;
    if (d->check_bounds)
      for (int i = 0; i < d->n && inside; ++i) inside = x[i] >= d->lb[i] && x[i] <= d->ub[i];
    if (inside) {
      d->best_f = f;
      std::copy(x, x + d->n, d->best_x.begin());
    }
  }
  if (d->may_force_stop && d->deadline->Passed()) {
    d->time_out = true;
    d->opt->force_stop();
  }
  return f;
}

// Relative reduction of the projected gradient that makes NLopt's generic FAILURE a
// convergence (see DoSolve).
constexpr double kStationaryReduction = 1e-8;

// Norm of the gradient projected on the box (components pushing out of an active
// bound dropped).
double ProjectedGradientNorm(const Objective& f, int n, const double* x, const double* lb, const double* ub) {
  std::vector<double> g(static_cast<std::size_t>(n), 0.0);
  f.ValueAndGradient(x, g.data());
  double s = 0;
  for (int i = 0; i < n; ++i) {
    if ((x[i] <= lb[i] && g[i] > 0) || (x[i] >= ub[i] && g[i] < 0)) continue;
    s += g[i] * g[i];
  }
  return std::sqrt(s);
}

class NloptEstimator final : public Estimator {
 public:
  explicit NloptEstimator(const AlgoTraits* t) : t_(t) {}
  const EstimatorInfo& Info() const override { return t_->info; }
  void CheckOptions(const EstimatorOptions& o) const override {
    CheckGenericOptions(o);
    ReadSettings(o.settings);
  }

  // Global and population-based algorithms use their evaluation cap: ~0.7 us per
  // evaluation for GN_ESCH, ~6 us for the others (QR form plus NLopt's own work;
  // results/lv2013). Local derivative-free ones typically stop well before theirs
  // (~20 000 evaluations at ~5 us); gradient-based ones cost like any local solve.
  double PlannedSeconds(long long samples, const EstimatorOptions& o) const override {
    const double cap = static_cast<double>(EvaluationCap(o));
    if (t_->global || t_->population) return cap * (t_->info.name == "nlopt:GN_ESCH" ? 7e-7 : 6e-6);
    if (!t_->gradient) return std::min(cap, 20000.0) * 5e-6;
    return Estimator::PlannedSeconds(samples, o);
  }

 protected:
  // The evaluation cap: options.max_evaluations, else the algorithm's default; a
  // smaller nonzero options.max_iterations caps it further.
  long long EvaluationCap(const EstimatorOptions& o) const {
    long long cap = o.max_evaluations > 0 ? o.max_evaluations : t_->default_maxeval;
    if (o.max_iterations > 0 && (o.max_evaluations == 0 || o.max_iterations < o.max_evaluations))
      cap = o.max_iterations;
    return std::min<long long>(cap, INT_MAX);
  }

  // The settings above, typed and checked against this algorithm's traits.
  struct NloptSettings {
    long long population = 0;         // 0: the algorithm's default
    const AlgoTraits* local = nullptr;  // AUGLAG* / *MLSL* only
    double initial_step = 0;          // 0: NLopt's
  };
  NloptSettings ReadSettings(const Settings& s) const {
    const std::string& ename = t_->info.name;
    auto fail = [&](const std::string& msg) { throw InputError(fmt::format("estimator '{}': {}", ename, msg)); };
    if (s.values().count("population") && !t_->population)
      fail("setting 'population' applies only to GN_CRS2_LM, GN_ISRES, GN_ESCH and the MLSL variants");
    if (s.values().count("local") && !t_->needs_local) fail("setting 'local' applies only to AUGLAG and MLSL variants");
    s.Check(ename, t_->info.settings);  // every key, type and range
    NloptSettings ns;
    ns.population = s.Integer("population", 0);
    if (t_->needs_local) {
      const std::string lname = s.String("local", t_->gradient ? "LD_LBFGS" : "LN_BOBYQA");
      ns.local = Find(lname);
      const AlgoTraits* local = ns.local;
      if (!local || local->global || !local->supported || local->needs_local)
        fail(fmt::format("local must be a supported local NLopt algorithm (L*, not AUGLAG), got '{}'", lname));
    }
    ns.initial_step = s.Number("initial_step", 0);
    return ns;
  }

  EstimatorSummary DoSolveModel(const ModelProblem& p, const EstimatorOptions& o, const ParameterBounds& ib) override {
    const int n = p.dimension();
    const NloptSettings ns = ReadSettings(o.settings);
    long long population = ns.population;
    const AlgoTraits* local = ns.local;
    const double initial_step = ns.initial_step;

    const long long cap = EvaluationCap(o);
    const bool cap_is_iterations =
        o.max_iterations > 0 && (o.max_evaluations == 0 || o.max_iterations < o.max_evaluations);

    // ib is already in internal coordinates (x layout).
    std::vector<double> lb(ib.lower.data(), ib.lower.data() + n);
    std::vector<double> ub(ib.upper.data(), ib.upper.data() + n);
    std::vector<double> x(static_cast<std::size_t>(n), 0.0);
    for (int i = 0; i < n; ++i) {
      if (t_->global && std::isfinite(lb[i]) && std::isfinite(ub[i]))
        x[i] = 0.5 * (lb[i] + ub[i]);
      else
        x[i] = std::clamp(0.0, lb[i], ub[i]);
    }

    const std::vector<double> start = x;
    nlopt::opt opt(t_->alg, static_cast<unsigned>(n));
    std::optional<QrObjective> qr;
    if (p.uses_linear_forms()) qr.emplace(p.linear());
    Objective objective;
    objective.qr = qr ? &*qr : nullptr;
    objective.model = &p;
    CallbackData data;
    data.objective = &objective;
    data.n = n;
    data.best_x.assign(static_cast<std::size_t>(n), 0.0);
    // NLopt minimises F / F(0): the quasi-Newton methods start from an identity
    // Hessian, and H / F(0) is O(1) in internal coordinates while H is not.
    const double f0 = p.ZeroObjective();
    data.scale = std::isfinite(f0) && f0 > 0 ? 1.0 / f0 : 1.0;
    data.opt = &opt;
    data.lb = lb.data();
    data.ub = ub.data();
    data.check_bounds = t_->uses_bounds;
    opt.set_min_objective(Callback, &data);
    if (t_->uses_bounds) {
      opt.set_lower_bounds(lb);
      opt.set_upper_bounds(ub);
    }
    opt.set_maxeval(static_cast<int>(cap));
    opt.set_ftol_rel(o.function_tolerance);
    opt.set_xtol_rel(o.parameter_tolerance);
    if (population == 0 && t_->name == "GN_ISRES") population = kIsresPopulation;
    if (population > 0) opt.set_population(static_cast<unsigned>(population));
    if (initial_step > 0) opt.set_initial_step(initial_step);
    if (local) {
      nlopt::opt lopt(local->alg, static_cast<unsigned>(n));
      lopt.set_ftol_rel(o.function_tolerance);
      lopt.set_xtol_rel(o.parameter_tolerance);
      const bool mlsl = Contains(t_->name, "MLSL");
      lopt.set_maxeval(mlsl ? static_cast<int>(std::min<long long>(2000, cap)) : static_cast<int>(cap));
      if (initial_step > 0) lopt.set_initial_step(initial_step);
      opt.set_local_optimizer(lopt);
    }

    nlopt::result res = nlopt::FAILURE;
    std::string error;
    bool threw_roundoff = false, threw_forced = false, threw_invalid = false;
    double fval = 0;
    {
      std::unique_lock<std::mutex> lock(RngMutex(), std::defer_lock);
      if (t_->stochastic) lock.lock();
      // The budget starts once the generator is ours (waiting for it is not solving;
      // it still shows in summary.solve_time_s, which Solve() measures).
      const Deadline deadline(o.time_budget_s);
      data.deadline = &deadline;
      data.may_force_stop = t_->force_stop_safe;
      opt.set_maxtime(o.time_budget_s);
      nlopt::srand(static_cast<unsigned long>(o.seed));
      try {
        res = opt.optimize(x, fval);
      } catch (const nlopt::roundoff_limited&) {
        threw_roundoff = true;
      } catch (const nlopt::forced_stop&) {
        threw_forced = true;
      } catch (const std::invalid_argument& e) {
        threw_invalid = true;
        error = e.what();
      } catch (const std::bad_alloc&) {
        error = "out of memory";
      } catch (const std::exception& e) {
        error = e.what();
      }
    }

    EstimatorSummary sum;
    sum.evaluations = data.evaluations;
    sum.iterations = data.evaluations;
    // The best evaluated point (the one NLopt returns for every algorithm that
    // completes normally; the only one available after an exception).
    Eigen::VectorXd best;
    if (std::isfinite(data.best_f)) {
      best = Eigen::Map<const Eigen::VectorXd>(data.best_x.data(), n);
    } else {
      best = Eigen::Map<const Eigen::VectorXd>(x.data(), n);
    }
    sum.parameters = p.FromInternal(best);

    auto result_text = [](nlopt::result r) {
      const char* s = nlopt_result_to_string(static_cast<nlopt_result>(r));
      return std::string(s ? s : "?");
    };
    if (threw_roundoff) {
      sum.status = SolveStatus::kConverged;
      sum.message = "ROUNDOFF_LIMITED: roundoff errors limited progress (best point returned)";
    } else if (threw_forced) {
      if (data.time_out) {
        sum.status = SolveStatus::kTimeBudget;
        sum.message = "FORCED_STOP: time budget";
      } else if (data.non_finite) {
        sum.status = SolveStatus::kNumericalFailure;
        sum.message = "FORCED_STOP: non-finite objective";
      } else {
        sum.status = SolveStatus::kFailed;
        sum.message = "FORCED_STOP";
      }
    } else if (!error.empty()) {
      sum.status = data.non_finite ? SolveStatus::kNumericalFailure : SolveStatus::kFailed;
      sum.message = fmt::format("{}: {}", threw_invalid ? "INVALID_ARGS" : "FAILURE", error);
      if (data.evaluations == 0) sum.parameters = Eigen::VectorXd::Zero(n);
      // NLopt's generic FAILURE is what the Luksan line searches (LD_LBFGS, LD_VAR*,
      // LD_TNEWTON*) return when roundoff stops them at the optimum. Accept the best
      // point as converged when it is stationary: projected gradient reduced by
      // kStationaryReduction from the start point.
      if (!threw_invalid && !data.non_finite && std::isfinite(data.best_f)) {
        const double g_best = ProjectedGradientNorm(objective, n, best.data(), lb.data(), ub.data());
        const double g_start = ProjectedGradientNorm(objective, n, start.data(), lb.data(), ub.data());
        if (g_best <= kStationaryReduction * g_start) {
          sum.status = SolveStatus::kConverged;
          sum.message += fmt::format(" at a stationary point (projected gradient {:.3g} of the start's): "
                                     "roundoff-limited, treated as converged",
                                     g_start > 0 ? g_best / g_start : 0.0);
        }
      }
    } else {
      switch (res) {
        case nlopt::SUCCESS:
        case nlopt::STOPVAL_REACHED:
        case nlopt::FTOL_REACHED:
        case nlopt::XTOL_REACHED:
          sum.status = SolveStatus::kConverged;
          break;
        case nlopt::MAXEVAL_REACHED:
          sum.status = cap_is_iterations ? SolveStatus::kMaxIterations : SolveStatus::kMaxEvaluations;
          break;
        case nlopt::MAXTIME_REACHED:
          sum.status = SolveStatus::kTimeBudget;
          break;
        default:
          sum.status = SolveStatus::kFailed;
          break;
      }
      sum.message = result_text(res);
      if (data.non_finite) {
        sum.status = SolveStatus::kNumericalFailure;
        sum.message += " (non-finite objective values seen)";
      }
    }
    if (local) sum.message += fmt::format(" [local {}]", local->name);
    return sum;
  }

 private:
  const AlgoTraits* t_;
};

}  // namespace

void RegisterNlopt(EstimatorRegistry& r) {
  r.AddFamily(
      kPrefix, "any NLopt 2.7 algorithm by its NLopt name, e.g. nlopt:GN_ESCH, nlopt:LN_BOBYQA",
      [] {
        std::vector<EstimatorInfo> out;
        for (const auto& t : Table())
          if (t.supported) out.push_back(t.info);
        return out;
      },
      [](const std::string& name) -> std::unique_ptr<Estimator> {
        const std::string algo = name.substr(std::string(kPrefix).size());
        const AlgoTraits* t = Find(algo);
        if (!t) {
          std::string upper = algo;
          for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
          const std::string hint =
              upper != algo && Find(upper) ? fmt::format(" (names are case-sensitive: {}{}?)", kPrefix, upper) : "";
          throw InputError(fmt::format("unknown NLopt algorithm '{}' in estimator '{}'{}; valid: {}", algo, name, hint,
                                       SupportedNames()));
        }
        if (!t->supported)
          throw InputError(fmt::format("estimator '{}' is not available: {}; valid NLopt algorithms: {}", name,
                                       t->why_not, SupportedNames()));
        return std::make_unique<NloptEstimator>(t);
      });
}

}  // namespace gradcomp
