// `cmaes`: CMA-ES (Hansen 2006, "classic" version) through pagmo2's pagmo::cmaes,
// minimising F in internal coordinates within a finite box (needs_box: --bounds none
// uses Bounds::WideBox()).
//
// Defaults and behaviour (documented contract):
// - population (lambda) 16, mu = lambda / 2 (pagmo's weighted recombination); at
//   least 5 (pagmo's minimum).
// - generations: the setting, else options.max_iterations, else 4 000. A nonzero
//   options.max_evaluations caps the evaluations too (initial population included).
//   With the defaults CMA-ES reaches F <= 1e-3 F(0) on a noise-free reference-mode
//   problem (50 samples) in the wide box after ~600 generations and meets the default
//   tolerances after ~1 300 (about 21 000 evaluations, 0.35 s).
// - sigma0 0.3: pagmo scales the initial step by the box width per coordinate, so this
//   is the initial standard deviation as a fraction of each side of the box.
// - Start: a uniform random population in the box (pagmo::population with a seed) whose
//   first member is replaced by the box centre; the initial mean is the best of them.
// - Bounds are enforced by pagmo's clipping (force_bounds): F is never evaluated
//   outside the box and the result is the best evaluated point (pagmo's champion).
// - Stopping: pagmo's own tests at each generation, xtol on the step norm
//   (options.parameter_tolerance, internal units) and ftol on the population's spread
//   of F (options.function_tolerance * F(0), absolute: pagmo has no relative test),
//   status converged; generation or evaluation limit; options.time_budget_s, checked
//   between generations (status time_budget, best point so far).
// - Randomness: pagmo's generators seeded from options.seed (the population and the
//   algorithm get separate 32-bit seeds derived by DeriveSeed). The evolution runs one
//   generation per evolve call with pagmo's memory on, in this thread only: the result
//   depends on the seed alone, not on the thread count or the time taken (unless the
//   budget ends the run). pagmo draws normals with std::normal_distribution, so the
//   bits are reproducible for a given standard library, not across them.
// - F is evaluated in the cancellation-free form of qr_objective.hpp. pagmo's fitness
//   interface returns a std::vector, so each evaluation allocates one (pagmo's API).
//
// Settings: population (integer >= 5), generations (integer >= 1), sigma0 (number in
// (0, 1]).
#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "estimators/cmaes_pagmo.hpp"
#include "estimators/qr_objective.hpp"
#include "estimators/registry.hpp"
#include "model/rng.hpp"

namespace gradcomp {

namespace {

constexpr long long kDefaultPopulation = 16;
constexpr long long kDefaultGenerations = 4000;
constexpr double kDefaultSigma0 = 0.3;

// The pagmo module (cmaes_pagmo.hpp), loaded once, at the first solve: the file
// beside the program or library that holds this code (an installed Python package),
// else the one the build made.
GradcompCmaesRunFn PagmoModule() {
  static const GradcompCmaesRunFn run = [] {
    std::vector<std::string> tried;
    Dl_info self{};
    if (::dladdr(reinterpret_cast<const void*>(&PagmoModule), &self) != 0 && self.dli_fname)
      tried.push_back((std::filesystem::path(self.dli_fname).parent_path() / GRADCOMP_CMAES_MODULE_NAME).string());
    tried.emplace_back(GRADCOMP_CMAES_MODULE_PATH);
    std::string errors;
    for (const std::string& path : tried) {
      if (!std::filesystem::exists(path)) continue;
      if (void* h = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL)) {
        void* sym = ::dlsym(h, "gradcomp_cmaes_run");
        GradcompCmaesRunFn fn = nullptr;
        if (sym) std::memcpy(&fn, &sym, sizeof fn);  // (object to function pointer)
        if (fn) return fn;
        errors += fmt::format("; {} has no gradcomp_cmaes_run", path);
      } else {
        errors += fmt::format("; {}: {}", path, ::dlerror());
      }
    }
    throw std::runtime_error(fmt::format("cmaes: cannot load its pagmo module (looked for {}){}",
                                         fmt::join(tried, " and "), errors));
  }();
  return run;
}

// What the module calls back: F on the internal box, and the deadline.
struct Callbacks {
  const QrObjective* objective = nullptr;  // the coefficients model
  const ModelProblem* model = nullptr;     // any other model
  const Deadline* deadline = nullptr;
  static double Objective(void* c, const double* x) {
    const auto* self = static_cast<const Callbacks*>(c);
    return self->objective ? self->objective->Value(x) : self->model->Objective(x);
  }
  static int DeadlinePassed(void* c) { return static_cast<const Callbacks*>(c)->deadline->Passed() ? 1 : 0; }
};

unsigned Seed32(std::uint64_t seed, std::uint64_t stream) {
  return static_cast<unsigned>(DeriveSeed({seed, stream}) >> 32);
}

// The settings above, one row each: checked and documented from this table.
const SettingTable& CmaesSettingTable() {
  static const SettingTable table = {
      {"population", SettingType::kInteger, "16", "[5, 100000]",
       "lambda, the offspring per generation (mu = lambda / 2 recombine; pagmo needs at least 5)"},
      {"generations", SettingType::kInteger, "max_iterations, else 4000", ">= 1", "the generation limit"},
      {"sigma0", SettingType::kNumber, "0.3", "(0, 1]",
       "the initial step as a fraction of each side of the box"},
  };
  return table;
}

// The settings, typed (checked by the table first). generations -1: not given.
struct CmaesSettings {
  long long population = kDefaultPopulation, generations = 0;
  double sigma0 = kDefaultSigma0;

  static CmaesSettings Read(const std::string& name, const Settings& s) {
    s.Check(name, CmaesSettingTable());
    CmaesSettings c;
    c.population = s.Integer("population", c.population);
    c.generations = s.values().count("generations") ? s.Integer("generations", 0) : -1;
    c.sigma0 = s.Number("sigma0", c.sigma0);
    return c;
  }
  bool IsValid(std::string*) const { return true; }  // the table's ranges are all there is
};

// The settings of one solve, checked.
struct Plan {
  long long lambda = kDefaultPopulation, generations = kDefaultGenerations;
  double sigma0 = kDefaultSigma0;
};
Plan ReadPlan(const EstimatorOptions& o) {
  const CmaesSettings c = TypedSettings<CmaesSettings>("cmaes", o.settings);
  Plan plan;
  plan.lambda = c.population;
  plan.generations = c.generations > 0 ? c.generations : o.max_iterations > 0 ? o.max_iterations : kDefaultGenerations;
  plan.sigma0 = c.sigma0;
  return plan;
}

class Cmaes final : public Estimator {
 public:
  const EstimatorInfo& Info() const override { return info(); }
  void CheckOptions(const EstimatorOptions& o) const override {
    CheckGenericOptions(o);
    ReadPlan(o);
  }
  // Budget-bound: lambda (generations + 1) evaluations at ~13 us each through pagmo
  // (0.31 s for 1500 generations in results/lv2013).
  double PlannedSeconds(long long, const EstimatorOptions& o) const override {
    const Plan plan = ReadPlan(o);
    double evals = static_cast<double>(plan.lambda) * static_cast<double>(plan.generations + 1);
    if (o.max_evaluations > 0) evals = std::min(evals, static_cast<double>(o.max_evaluations));
    return 1.3e-5 * evals;
  }
  static const EstimatorInfo& info() {
    static const EstimatorInfo i{"cmaes",
                                 "CMA-ES (pagmo2), population 16, sigma0 0.3 of the box, bounds by clipping",
                                 /*uses_bounds=*/true, /*needs_box=*/true, /*stochastic=*/true,
                                 Accuracy::kGlobalWithinBudget, /*objective_ratio=*/1e-3, CmaesSettingTable(),
                                 "pagmo"};
    return i;
  }

 protected:
  EstimatorSummary DoSolveModel(const ModelProblem& p, const EstimatorOptions& o, const ParameterBounds& ib) override {
    const int n = p.dimension();
    const Plan plan = ReadPlan(o);
    const long long lambda = plan.lambda, generations = plan.generations;
    const double sigma0 = plan.sigma0;
    if (!ib.IsFinite()) throw std::logic_error("cmaes needs a finite box");  // Solve() guarantees it

    std::optional<QrObjective> objective;
    if (p.uses_linear_forms()) objective.emplace(p.linear());
    const Deadline deadline(o.time_budget_s);
    Callbacks callbacks;
    callbacks.objective = objective ? &*objective : nullptr;
    callbacks.model = &p;
    callbacks.deadline = &deadline;
    std::vector<double> centre(static_cast<std::size_t>(n)), best(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) centre[static_cast<std::size_t>(i)] = 0.5 * (ib.lower[i] + ib.upper[i]);

    GradcompCmaesRun run;
    run.dimension = n;
    run.lower = ib.lower.data(), run.upper = ib.upper.data(), run.start = centre.data();
    run.population = static_cast<unsigned long long>(lambda);
    run.generations = generations;
    run.max_evaluations = o.max_evaluations > 0 ? static_cast<unsigned long long>(o.max_evaluations)
                                                : std::numeric_limits<unsigned long long>::max();
    run.sigma0 = sigma0;
    // ftol: pagmo compares the spread of F in the population with an absolute number.
    run.ftol = o.function_tolerance * p.ZeroObjective();
    run.xtol = o.parameter_tolerance;
    run.population_seed = Seed32(o.seed, 1), run.algorithm_seed = Seed32(o.seed, 2);
    run.context = &callbacks;
    run.objective = &Callbacks::Objective;
    run.deadline_passed = &Callbacks::DeadlinePassed;
    run.best = best.data();
    PagmoModule()(&run);

    EstimatorSummary sum;
    switch (run.stop) {
      case GradcompCmaesRun::kGenerations:
        sum.status = SolveStatus::kMaxIterations;
        sum.message = fmt::format("generation limit {}", generations);
        break;
      case GradcompCmaesRun::kEvaluations:
        sum.status = SolveStatus::kMaxEvaluations;
        sum.message = fmt::format("evaluation limit {}", o.max_evaluations);
        break;
      case GradcompCmaesRun::kDeadline:
        sum.status = SolveStatus::kTimeBudget;
        sum.message = "time budget";
        break;
      case GradcompCmaesRun::kTolerance: {
        const double spread = std::abs(run.spread);
        sum.status = SolveStatus::kConverged;
        sum.message = spread < run.ftol ? fmt::format("ftol: population spread of F {:.3g} < {:.3g}", spread, run.ftol)
                                        : fmt::format("xtol: step < {:.3g}", o.parameter_tolerance);
        break;
      }
    }
    sum.parameters = p.FromInternal(Eigen::Map<const Eigen::VectorXd>(best.data(), n));
    sum.iterations = run.generations_run;
    sum.evaluations = static_cast<long long>(run.evaluations);
    if (!std::isfinite(run.best_f)) {
      sum.status = SolveStatus::kNumericalFailure;
      sum.message += "; non-finite objective";
    }
    return sum;
  }
};

}  // namespace

void RegisterCmaes(EstimatorRegistry& r) {
  r.Add(Cmaes::info(), [](const std::string&) { return std::make_unique<Cmaes>(); });
}

}  // namespace gradcomp
