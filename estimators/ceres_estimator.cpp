// `ceres`: Ceres Solver 2.1 Levenberg-Marquardt on the per-sample residuals of the
// calibration problem (seed eq. 20 in constraint mode, vec(G^ - G_ref) in reference
// mode; G^ from seed eq. 18), with the analytic Jacobian and box bounds (seed eq. 21).
//
// Formulation: one parameter block, the 36 internal coordinates x; one residual block
// per sample (4 or 9 residuals, CalibrationProblem::SampleResidualsInternal). Ceres
// minimises 1/2 sum_s rho(|r_s|^2), so with loss = none the minimiser is that of F.
// Start: x = 0 projected into the bounds. Bounds go to Set{Lower,Upper}Bound (infinite
// ones skipped); coordinates with lower == upper are held constant (SubsetManifold),
// since Ceres rejects an empty interval. The problem is linear, so LM converges in a
// handful of iterations; in constraint mode it is rank-deficient and LM's damping
// picks a point of the minimising affine set (not the minimum-norm one).
// Bounds: Ceres clips its steps at the bounds, which stalls short of the constrained
// optimum once bounds are active (on Bounds::Paper() F stays ~0.1% high). So, unless
// active_set = false, each solve is followed by an active-set update: coordinates on a
// bound whose cost gradient points outwards are held there (SubsetManifold), held ones
// whose gradient points inwards are released, and Ceres solves again from the current
// x, until a solve converges with the held set unchanged (a KKT point of the box
// problem; at most 50 solves). With any finite bound each solve is capped at 5
// iterations, so that a stalled solve hands over quickly (on Bounds::Paper(): 2-3
// solves, ~8 iterations instead of ~45). Without active bounds: one solve and one
// gradient pass.
//
// Options -> Ceres:
//   max_iterations       -> max_num_iterations (0: default 200), over all solves
//   max_evaluations      -> an iteration callback stops the solve (status
//                           max_evaluations) once that many full residual passes were
//                           made; checked once per iteration, so it may overshoot by 1-2.
//                           0: no limit besides max_iterations.
//   function_tolerance   -> function_tolerance (|dcost| / cost)
//   parameter_tolerance  -> parameter_tolerance (|dx| / (|x| + tol), internal x)
//   time_budget_s        -> max_solver_time_in_seconds (wall clock; the remaining
//                           budget for each solve)
// Settings ([estimators.ceres] / --set):
//   loss = none | huber | cauchy      robust loss on each sample's |r_s|^2 (default none)
//   loss_scale = a > 0                its scale in nT/m (default 1.0): samples with
//                                     |r_s| above a are down-weighted
//   gradient_tolerance = g >= 0       Ceres' max-norm projected-gradient test, in
//                                     (nT/m)^2 per unit of x (default 1e-10, Ceres' own)
//   linear_solver = dense_qr | dense_normal_cholesky   (default dense_qr)
//   active_set = true | false         the active-set refinement above (default true)
// A prior on the problem (prior.hpp) is one more residual block, U (x - x0), never
// under the robust loss.
// Always single-threaded (num_threads = 1) and silent (logging_type SILENT).
// Reported: iterations = summary.iterations.size() (iteration 0 included), summed over
// the solves (iteration 0 counted once). evaluations = num_residual_evaluations +
// num_jacobian_evaluations (every full pass over the samples: a Jacobian evaluation
// also computes the residuals), summed over the solves, plus one gradient pass per
// active-set update. message = the last solve's summary.message (plus the number of
// solves when the active set changed).
#include <ceres/ceres.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "estimators/registry.hpp"

namespace gradcomp {

namespace {

// The settings above, one row each: checked and documented from this table.
const SettingTable& CeresSettingTable() {
  static const SettingTable table = {
      {"loss", SettingType::kChoice, "none", "none | huber | cauchy",
       "robust loss on each sample's |r_s|^2 (none: plain least squares)"},
      {"loss_scale", SettingType::kNumber, "1", "> 0",
       "the loss's scale in nT/m: samples with |r_s| above it are down-weighted"},
      {"gradient_tolerance", SettingType::kNumber, "1e-10", ">= 0",
       "Ceres' max-norm projected-gradient test, in (nT/m)^2 per unit of the internal parameters"},
      {"linear_solver", SettingType::kChoice, "dense_qr", "dense_qr | dense_normal_cholesky",
       "Ceres' linear solver of each Levenberg-Marquardt step"},
      {"active_set", SettingType::kBool, "true", "",
       "after the bounded solve, fix the parameters at an active bound and solve again for the rest"},
  };
  return table;
}

// The settings, typed (checked by the table first).
struct CeresSettings {
  std::string loss = "none";
  double loss_scale = 1.0;  // nT/m
  double gradient_tolerance = 1e-10;
  std::string linear_solver = "dense_qr";
  bool active_set = true;

  static CeresSettings Read(const std::string& name, const Settings& s) {
    s.Check(name, CeresSettingTable());
    CeresSettings c;
    c.loss = s.String("loss", c.loss);
    c.loss_scale = s.Number("loss_scale", c.loss_scale);
    c.gradient_tolerance = s.Number("gradient_tolerance", c.gradient_tolerance);
    c.linear_solver = s.String("linear_solver", c.linear_solver);
    c.active_set = s.Bool("active_set", c.active_set);
    return c;
  }
  bool IsValid(std::string*) const { return true; }  // the table's ranges are all there is
};

// Shared by the residual blocks and the callback; Ceres runs single-threaded here.
struct EvalState {
  long long passes = 0;      // full residual passes (counted on sample 0)
  bool non_finite = false;   // a residual or Jacobian entry was NaN/Inf
};

class SampleCost final : public ceres::CostFunction {
 public:
  SampleCost(const ModelProblem& p, std::size_t s, EvalState* state)
      : p_(p), s_(s), n_(p.residuals_per_sample()), d_(p.dimension()), state_(state) {
    set_num_residuals(n_);
    mutable_parameter_block_sizes()->push_back(d_);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    double* jac = jacobians != nullptr ? jacobians[0] : nullptr;
    p_.SampleResiduals(s_, parameters[0], residuals, jac);
    if (s_ == 0) ++state_->passes;
    for (int i = 0; i < n_; ++i)
      if (!std::isfinite(residuals[i])) return Fail();
    if (jac != nullptr)
      for (int i = 0; i < n_ * d_; ++i)
        if (!std::isfinite(jac[i])) return Fail();
    return true;
  }

 private:
  bool Fail() const {
    state_->non_finite = true;
    return false;
  }
  const ModelProblem& p_;
  std::size_t s_;
  int n_, d_;
  EvalState* state_;
};

// The prior's residual block r_p = U (x - x0) (prior.hpp): linear, its Jacobian U.
class PriorCost final : public ceres::CostFunction {
 public:
  explicit PriorCost(const PriorTerm& prior) : prior_(prior) {
    set_num_residuals(prior.rank());
    mutable_parameter_block_sizes()->push_back(prior.dimension());
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    prior_.Residuals(parameters[0], residuals, jacobians != nullptr ? jacobians[0] : nullptr);
    return true;
  }

 private:
  const PriorTerm& prior_;
};

class EvaluationLimit final : public ceres::IterationCallback {
 public:
  EvaluationLimit(const EvalState* state, long long limit) : state_(state), limit_(limit) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    if (limit_ > 0 && state_->passes >= limit_) {
      hit_ = true;
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;  // keeps the current (best) x
    }
    return ceres::SOLVER_CONTINUE;
  }
  bool hit() const { return hit_; }

 private:
  const EvalState* state_;
  long long limit_;
  bool hit_ = false;
};

constexpr long long kDefaultMaxIterations = 200;
constexpr int kMaxActiveSetRounds = 50;
// Iterations per solve when bounds are present: LM needs 3-4 on this linear problem
// when no bound interferes; beyond that it is crawling along clipped steps.
constexpr long long kRoundIterations = 5;

// Gradient of Ceres' cost 1/2 sum_s rho(|r_s|^2) at x (rho = identity without a loss):
// sum_s rho'(|r_s|^2) J_s^T r_s. One pass over the samples, no allocation.
Eigen::VectorXd CostGradient(const ModelProblem& p, const ceres::LossFunction* loss, const Eigen::VectorXd& x) {
  const int n = p.residuals_per_sample(), d = p.dimension();
  double r[9];
  std::vector<double> jac(static_cast<std::size_t>(9 * d));
  Eigen::VectorXd g = Eigen::VectorXd::Zero(d);
  for (std::size_t s = 0; s < p.samples(); ++s) {
    p.SampleResiduals(s, x.data(), r, jac.data());
    double w = 1.0;
    if (loss != nullptr) {
      double sq = 0.0;
      for (int i = 0; i < n; ++i) sq += r[i] * r[i];
      double rho[3];
      loss->Evaluate(sq, rho);
      w = rho[1];
    }
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < d; ++j) g[j] += w * jac[static_cast<std::size_t>(i * d + j)] * r[i];
  }
  // The prior's block (never under the loss): U^T U (x - x0) = Lambda (x - x0).
  if (p.prior() != nullptr) g += p.prior()->lambda() * (x - p.prior()->mean_internal());
  return g;
}

// One Ceres solve from x (updated in place) with the coordinates in `held` constant.
ceres::Solver::Summary RunCeres(const ModelProblem& p, const ParameterBounds& ib, const std::vector<int>& held,
                                ceres::LossFunction* loss, const ceres::Solver::Options& so, EvalState* state,
                                Eigen::VectorXd* x) {
  const int d = p.dimension();
  ceres::Problem::Options popt;
  popt.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // one loss shared by all blocks
  popt.manifold_ownership = ceres::TAKE_OWNERSHIP;
  popt.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  popt.enable_fast_removal = false;
  ceres::Problem problem(popt);
  double* xd = x->data();
  for (std::size_t s = 0; s < p.samples(); ++s) problem.AddResidualBlock(new SampleCost(p, s, state), loss, xd);
  if (p.prior() != nullptr && p.prior()->rank() > 0) problem.AddResidualBlock(new PriorCost(*p.prior()), nullptr, xd);
  if (!held.empty()) problem.SetManifold(xd, new ceres::SubsetManifold(d, held));
  for (int i = 0; i < d; ++i) {
    if (std::find(held.begin(), held.end(), i) != held.end()) continue;
    if (std::isfinite(ib.lower[i])) problem.SetParameterLowerBound(xd, i, ib.lower[i]);
    if (std::isfinite(ib.upper[i])) problem.SetParameterUpperBound(xd, i, ib.upper[i]);
  }
  ceres::Solver::Summary cs;
  ceres::Solve(so, &problem, &cs);
  return cs;
}

class CeresEstimator final : public Estimator {
 public:
  const EstimatorInfo& Info() const override { return info(); }
  void CheckOptions(const EstimatorOptions& o) const override {
    CheckGenericOptions(o);
    TypedSettings<CeresSettings>("ceres", o.settings);
  }
  // Per-sample residual blocks: ~75-130 us per sample (results/bench).
  double PlannedSeconds(long long samples, const EstimatorOptions&) const override {
    return 2e-3 + 1e-4 * static_cast<double>(samples);
  }
  // One residual block per sample: the Jacobian and residuals Ceres evaluates into and
  // the copy its linear solver builds (2 x n x (d + 1) doubles), plus the block's own
  // bookkeeping (about 200 bytes). Measured: 5.6 kB per sample for the coefficients'
  // reference mode (n = 9, d = 36), against 5.5 kB from this formula.
  double PlannedBytesPerSample(int residuals_per_sample, int dimension) const override {
    return 2.0 * residuals_per_sample * (dimension + 1) * sizeof(double) + 200.0;
  }
  static const EstimatorInfo& info() {
    static const EstimatorInfo i{"ceres",
                                 "Ceres Levenberg-Marquardt on per-sample residuals, analytic Jacobian, "
                                 "optional robust loss",
                                 /*uses_bounds=*/true, /*needs_box=*/false, /*stochastic=*/false,
                                 Accuracy::kExact, /*objective_ratio=*/1.0, CeresSettingTable(), "ceres"};
    return i;
  }

 protected:
  EstimatorSummary DoSolveModel(const ModelProblem& p, const EstimatorOptions& o,
                           const ParameterBounds& ib) override {
    const int d = p.dimension();
    const Deadline deadline(o.time_budget_s);
    // --- Settings. ---
    const CeresSettings settings = TypedSettings<CeresSettings>("ceres", o.settings);
    const std::string& loss = settings.loss;
    const double loss_scale = settings.loss_scale;
    const double gradient_tolerance = settings.gradient_tolerance;
    const std::string& linear_solver = settings.linear_solver;
    const bool active_set = settings.active_set;

    EstimatorSummary sum;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(d).cwiseMax(ib.lower).cwiseMin(ib.upper);  // start
    std::vector<int> fixed;  // lower == upper: always constant
    for (int i = 0; i < d; ++i)
      if (ib.lower[i] == ib.upper[i]) fixed.push_back(i);
    if (fixed.size() == static_cast<std::size_t>(d) || (p.samples() == 0 && p.prior() == nullptr)) {
      sum.status = SolveStatus::kConverged;
      sum.parameters = p.FromInternal(x);
      sum.message = p.samples() == 0 ? "no samples: nothing to fit" : "every coefficient fixed by its bounds";
      return sum;
    }

    std::unique_ptr<ceres::LossFunction> loss_fn;
    if (loss == "huber") loss_fn = std::make_unique<ceres::HuberLoss>(loss_scale);
    if (loss == "cauchy") loss_fn = std::make_unique<ceres::CauchyLoss>(loss_scale);

    ceres::Solver::Options so;
    so.minimizer_type = ceres::TRUST_REGION;
    so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    so.linear_solver_type = linear_solver == "dense_qr" ? ceres::DENSE_QR : ceres::DENSE_NORMAL_CHOLESKY;
    so.num_threads = 1;
    so.function_tolerance = o.function_tolerance;
    so.parameter_tolerance = o.parameter_tolerance;
    so.gradient_tolerance = gradient_tolerance;
    so.minimizer_progress_to_stdout = false;
    so.logging_type = ceres::SILENT;
    EvalState state;
    EvaluationLimit limit(&state, o.max_evaluations);
    if (o.max_evaluations > 0) so.callbacks.push_back(&limit);
    const long long max_iterations = o.max_iterations > 0 ? o.max_iterations : kDefaultMaxIterations;

    // Ceres enforces bounds by clipping its steps, which stalls short of the optimum
    // once bounds become active. Active-set refinement: after each solve, hold the
    // coordinates that sit on a bound with the gradient pushing outwards, release held
    // ones whose gradient points inwards, and solve again, until the held set repeats
    // (then x satisfies the KKT conditions of the box-constrained problem).
    std::vector<int> held = fixed;
    bool any_bounds = false;
    for (int i = 0; i < d; ++i)
      any_bounds = any_bounds || (ib.lower[i] != ib.upper[i] &&
                                  (std::isfinite(ib.lower[i]) || std::isfinite(ib.upper[i])));
    const bool refine = active_set && any_bounds;
    ceres::Solver::Summary cs;
    bool stable = false, round_converged = false, hit_cap = false;
    int rounds = 0;
    while (true) {
      const long long left = std::max<long long>(0, max_iterations - sum.iterations);
      // With bounds, each solve is capped so that a solve stalled by clipped steps
      // hands over to the active-set update early.
      const bool capped = refine && left > kRoundIterations;
      so.max_num_iterations =
          static_cast<int>(std::min<long long>(capped ? kRoundIterations : left, std::numeric_limits<int>::max()));
      so.max_solver_time_in_seconds = std::max(0.0, deadline.RemainingSeconds());
      std::string error;
      if (!so.IsValid(&error)) {
        sum.status = SolveStatus::kFailed;
        sum.message = "invalid Ceres options: " + error;
        return sum;
      }
      cs = RunCeres(p, ib, held, loss_fn.get(), so, &state, &x);
      ++rounds;
      // Ceres counts iteration 0 (the start) in every solve; count it once.
      sum.iterations += static_cast<long long>(cs.iterations.size()) - (rounds > 1 ? 1 : 0);
      sum.evaluations += cs.num_residual_evaluations + cs.num_jacobian_evaluations;
      round_converged = cs.termination_type == ceres::CONVERGENCE;
      hit_cap = capped && cs.termination_type == ceres::NO_CONVERGENCE &&
                           cs.message.find("solver time") == std::string::npos && !deadline.Passed();
      if (!round_converged && !hit_cap) break;  // time, evaluations, failure or max_iterations
      if (!refine) break;
      const Eigen::VectorXd g = CostGradient(p, loss_fn.get(), x);
      ++sum.evaluations;
      std::vector<int> next;
      for (int i = 0; i < d; ++i)
        if (ib.lower[i] == ib.upper[i] || (x[i] == ib.lower[i] && g[i] >= 0) ||
            (x[i] == ib.upper[i] && g[i] <= 0))
          next.push_back(i);
      if (next.size() == static_cast<std::size_t>(d)) {  // a vertex satisfying KKT
        held = next;
        stable = true;
        break;
      }
      if (round_converged && next == held) {
        stable = true;
        break;
      }
      held = next;
      if (rounds >= kMaxActiveSetRounds || sum.iterations >= max_iterations || deadline.Passed()) break;
    }

    sum.parameters = p.FromInternal(x);
    sum.message = cs.message;
    const int at_bounds = static_cast<int>(held.size() - fixed.size());
    if (active_set && rounds > 1)
      sum.message += fmt::format(" [active set: {} solves, {} coefficients held at bounds]", rounds, at_bounds);
    if (stable || (!refine && round_converged)) {
      sum.status = SolveStatus::kConverged;
    } else if (round_converged || hit_cap) {  // the active set did not settle in time
      sum.status = deadline.Passed() ? SolveStatus::kTimeBudget : SolveStatus::kMaxIterations;
      if (rounds >= kMaxActiveSetRounds)
        sum.message += fmt::format(" [active set not settled after {} solves]", rounds);
    } else {
      switch (cs.termination_type) {
        case ceres::NO_CONVERGENCE:
          sum.status = cs.message.find("solver time") != std::string::npos || deadline.Passed()
                           ? SolveStatus::kTimeBudget
                           : SolveStatus::kMaxIterations;
          break;
        case ceres::USER_SUCCESS:
          sum.status = limit.hit() ? SolveStatus::kMaxEvaluations : SolveStatus::kConverged;
          break;
        case ceres::FAILURE:
        case ceres::USER_FAILURE:
        default:
          sum.status = state.non_finite ? SolveStatus::kNumericalFailure : SolveStatus::kFailed;
          break;
      }
    }
    return sum;
  }
};

}  // namespace

void RegisterCeres(EstimatorRegistry& r) {
  r.Add(CeresEstimator::info(), [](const std::string&) { return std::make_unique<CeresEstimator>(); });
}

}  // namespace gradcomp
