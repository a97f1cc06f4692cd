// `ipopt`: Ipopt 3.11 (interior point, MUMPS) on the objective F (sum over samples of
// seed eq. 20, or of |G^ - G_ref|^2 in reference mode; G^ from seed eq. 18) subject to
// the box bounds of seed eq. 21, with the exact gradient and the exact, constant
// Hessian 2 Q kron Phi (dense lower triangle, 666 entries). No constraints (m = 0).
//
// F and its gradient are the sufficient-statistics quadratic of problem.hpp, evaluated
// in long double (see PreciseObjective: in double, rounding noise in F stalls Ipopt's
// line search near the optimum). Start: x = 0 projected into the bounds (Ipopt then
// pushes it into the interior). Infinite bounds are passed as +-2e19 (beyond
// nlp_{lower,upper}_bound_inf = -+1e19). Variables with lower == upper are fixed
// (Ipopt's fixed_variable_treatment make_parameter).
//
// Options -> Ipopt:
//   max_iterations      -> max_iter (0: default 200)
//   max_evaluations     -> the intermediate callback stops the solve (status
//                          max_evaluations) once eval_f was called that many times;
//                          checked once per iteration. 0: no limit besides max_iter.
//   function_tolerance  -> tol = clamp(1e4 * function_tolerance, 1e-12, 1e-2), so the
//                          default 1e-14 gives tol = 1e-10 (Ipopt's own default is 1e-8).
//                          Ipopt's tol bounds the scaled optimality error (dual
//                          infeasibility, complementarity), not a relative change of F;
//                          the factor 1e4 is about Ipopt's gradient-based objective
//                          scaling (max |grad F(x0)| is ~1e5..1e6 (nT/m)^2 per unit x).
//                          Interior optima come out exact to ~1e-12 at any tol (the
//                          problem is a QP); tol matters when bounds are active: there
//                          the distance to the exact box optimum is ~10 tol relative
//                          (tol 1e-8: ~1e-7; the default 1e-10: ~2e-9).
//                          acceptable_tol = max(1e-8, 100 tol).
//   parameter_tolerance -> not used (Ipopt 3.11 has no step-size test).
//   time_budget_s       -> max_cpu_time (Ipopt's limit is process CPU time) and a
//                          wall-clock check in the intermediate callback (status
//                          time_budget, the current iterate is returned).
// Fixed settings: print_level 0 and no console journal (nothing on stdout), sb yes,
// print_user_options no, hessian_approximation exact, no options file is read.
// Settings ([estimators.ipopt] / --set):
//   mu_strategy = monotone | adaptive    (default monotone, Ipopt's own)
//   tol = t > 0                          overrides the tol mapping above
// Ipopt 3.11 with MUMPS is not thread-safe (MUMPS' sequential MPI stub and Ipopt's
// MUMPS instance counter are global), so solves are serialised by a process-wide
// mutex; the time budget includes any wait for it.
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <optional>
#include <string>

#include "estimators/registry.hpp"

namespace gradcomp {

namespace {

constexpr long long kDefaultMaxIterations = 200;
constexpr double kIpoptInf = 2e19;

// The settings above, one row each: checked and documented from this table.
const SettingTable& IpoptSettingTable() {
  static const SettingTable table = {
      {"mu_strategy", SettingType::kChoice, "monotone", "monotone | adaptive",
       "Ipopt's barrier parameter update (monotone is Ipopt's own default)"},
      {"tol", SettingType::kNumber, "clamp(1e4 function_tolerance, 1e-12, 1e-2)", "> 0",
       "Ipopt's tol (scaled optimality error), overriding the mapping from function_tolerance"},
  };
  return table;
}

// The settings, typed (checked by the table first). No tol: mapped from function_tolerance.
struct IpoptSettings {
  std::string mu_strategy = "monotone";
  std::optional<double> tol;

  static IpoptSettings Read(const std::string& name, const Settings& s) {
    s.Check(name, IpoptSettingTable());
    IpoptSettings c;
    c.mu_strategy = s.String("mu_strategy", c.mu_strategy);
    if (s.values().count("tol")) c.tol = s.Number("tol", 0);
    return c;
  }
  bool IsValid(std::string*) const { return true; }  // the table's ranges are all there is
};

const char* StatusName(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option: return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception: return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory: return "Insufficient_Memory";
    case Ipopt::Internal_Error: return "Internal_Error";
  }
  return "unknown Ipopt status";
}

// F and its gradient from the sufficient statistics (problem.hpp), evaluated in long
// double. F = Syy - 2 <X, YC> + <X, Phi X Q> cancels heavily near the optimum (F* is
// ~1e-3 of Syy or less), so in double it carries rounding noise of ~1e-16 Syy, which
// near convergence exceeds the decreases Ipopt's line search must see and makes it
// backtrack dozens of times per iteration. In long double that noise stays below
// Ipopt's relative comparison slack (10 eps |F|). Same quadratic as
// CalibrationProblem::ObjectiveAndGradientInternal, no allocation.
class PreciseObjective {
 public:
  explicit PreciseObjective(const CalibrationProblem& p) : syy_(p.ZeroObjective()) {
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) phi_[i][j] = p.Gram()(i, j);
    for (int i = 0; i < 9; ++i)
      for (int j = 0; j < 9; ++j) q_[i][j] = p.Q()(i, j);
    for (int i = 0; i < 4; ++i)
      for (int g = 0; g < 9; ++g) yc_[i][g] = p.YC()(i, g);
  }
  // x[4 g + p] = X[p][g]. grad may be null.
  double Evaluate(const double* x, double* grad) const {
    long double px[4][9];
    for (int i = 0; i < 4; ++i)
      for (int g = 0; g < 9; ++g) {
        long double acc = 0;
        for (int k = 0; k < 4; ++k) acc += phi_[i][k] * static_cast<long double>(x[4 * g + k]);
        px[i][g] = acc;
      }
    long double f = syy_;
    for (int i = 0; i < 4; ++i)
      for (int g = 0; g < 9; ++g) {
        long double acc = 0;
        for (int h = 0; h < 9; ++h) acc += px[i][h] * q_[h][g];
        const long double xv = x[4 * g + i];
        f += xv * (acc - 2 * yc_[i][g]);
        if (grad != nullptr) grad[4 * g + i] = static_cast<double>(2 * (acc - yc_[i][g]));
      }
    return static_cast<double>(f);
  }

 private:
  long double syy_;
  long double phi_[4][4], q_[9][9], yc_[4][9];
};

// The NLP min F(x) s.t. lower <= x <= upper, in internal coordinates.
class CalibrationNlp final : public Ipopt::TNLP {
 public:
  using Index = Ipopt::Index;
  using Number = Ipopt::Number;

  CalibrationNlp(const ModelProblem& p, const ParameterBounds& ib, const Eigen::VectorXd& x0,
                 const Deadline& deadline, long long max_evaluations)
      : p_(p), n_(p.dimension()), ib_(ib), x0_(x0), deadline_(deadline), max_evaluations_(max_evaluations), x_(x0) {
    if (p.uses_linear_forms()) f_.emplace(p.linear());
  }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = n_;
    m = 0;
    nnz_jac_g = 0;
    nnz_h_lag = n_ * (n_ + 1) / 2;
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index, Number*, Number*) override {
    for (Index i = 0; i < n; ++i) {
      x_l[i] = std::isfinite(ib_.lower[i]) ? ib_.lower[i] : -kIpoptInf;
      x_u[i] = std::isfinite(ib_.upper[i]) ? ib_.upper[i] : kIpoptInf;
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index,
                          bool init_lambda, Number*) override {
    if (!init_x || init_z || init_lambda) return false;  // only a primal start is provided
    for (Index i = 0; i < n; ++i) x[i] = x0_[i];
    return true;
  }

  bool eval_f(Index, const Number* x, bool, Number& obj_value) override {
    ++evaluations_;
    obj_value = f_ ? f_->Evaluate(x, nullptr) : p_.Objective(x);
    return std::isfinite(obj_value);
  }

  bool eval_grad_f(Index, const Number* x, bool, Number* grad_f) override {
    if (f_)
      f_->Evaluate(x, grad_f);
    else
      p_.ObjectiveAndGradient(x, grad_f);
    for (int i = 0; i < n_; ++i)
      if (!std::isfinite(grad_f[i])) return false;
    return true;
  }

  bool eval_g(Index, const Number*, bool, Index, Number*) override { return true; }

  bool eval_jac_g(Index, const Number*, bool, Index, Index, Index*, Index*, Number*) override {
    return true;
  }

  // The exact Hessian for affine models (constant); the Gauss-Newton one otherwise.
  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number*, bool, Index,
              Index* iRow, Index* jCol, Number* values) override {
    Index k = 0;
    if (values == nullptr) {
      for (Index i = 0; i < n_; ++i)
        for (Index j = 0; j <= i; ++j) iRow[k] = i, jCol[k] = j, ++k;
    } else if (f_) {
      const Matrix36& h = p_.linear().HessianInternal();
      for (Index i = 0; i < kNumTheta; ++i)
        for (Index j = 0; j <= i; ++j) values[k++] = obj_factor * h(i, j);
    } else {
      const Eigen::MatrixXd h = p_.Hessian(x);
      for (Index i = 0; i < n_; ++i)
        for (Index j = 0; j <= i; ++j) values[k++] = obj_factor * h(i, j);
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*, const Number*,
                         Index, const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    for (Index i = 0; i < n; ++i) x_[i] = x[i];
    finalized_ = true;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index, Number, Number, Number, Number, Number, Number,
                             Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    if (deadline_.Passed()) {
      stopped_by_time_ = true;
      return false;
    }
    if (max_evaluations_ > 0 && evaluations_ >= max_evaluations_) {
      stopped_by_evaluations_ = true;
      return false;
    }
    return true;
  }

  const Eigen::VectorXd& x() const { return x_; }
  bool finalized() const { return finalized_; }
  long long evaluations() const { return evaluations_; }
  bool stopped_by_time() const { return stopped_by_time_; }
  bool stopped_by_evaluations() const { return stopped_by_evaluations_; }

 private:
  const ModelProblem& p_;
  const int n_;
  std::optional<PreciseObjective> f_;  // the coefficients model
  const ParameterBounds ib_;
  const Eigen::VectorXd x0_;
  const Deadline& deadline_;
  const long long max_evaluations_;
  Eigen::VectorXd x_;
  bool finalized_ = false;
  long long evaluations_ = 0;
  bool stopped_by_time_ = false, stopped_by_evaluations_ = false;
};

std::mutex& IpoptMutex() {
  static std::mutex m;
  return m;
}

class IpoptEstimator final : public Estimator {
 public:
  const EstimatorInfo& Info() const override { return info(); }
  void CheckOptions(const EstimatorOptions& o) const override {
    CheckGenericOptions(o);
    TypedSettings<IpoptSettings>("ipopt", o.settings);
  }
  // ~5 ms of interior-point iterations on the sufficient statistics (results/bench).
  double PlannedSeconds(long long samples, const EstimatorOptions&) const override {
    return 5e-3 + 1.5e-7 * static_cast<double>(samples);
  }
  static const EstimatorInfo& info() {
    static const EstimatorInfo i{"ipopt", "Ipopt interior point on F with bounds, exact gradient and Hessian",
                                 /*uses_bounds=*/true, /*needs_box=*/false, /*stochastic=*/false,
                                 Accuracy::kExact, /*objective_ratio=*/1.0, IpoptSettingTable(), "ipopt"};
    return i;
  }

 protected:
  EstimatorSummary DoSolveModel(const ModelProblem& p, const EstimatorOptions& o,
                           const ParameterBounds& ib) override {
    const Deadline deadline(o.time_budget_s);
    const IpoptSettings is = TypedSettings<IpoptSettings>("ipopt", o.settings);
    const std::string& mu_strategy = is.mu_strategy;
    const double mapped_tol = std::clamp(1e4 * o.function_tolerance, 1e-12, 1e-2);
    const double tol = is.tol.value_or(mapped_tol);

    EstimatorSummary sum;
    const Eigen::VectorXd x0 = Eigen::VectorXd::Zero(p.dimension()).cwiseMax(ib.lower).cwiseMin(ib.upper);
    if ((ib.lower.array() == ib.upper.array()).all()) {
      sum.status = SolveStatus::kConverged;
      sum.parameters = p.FromInternal(x0);
      sum.message = "every coefficient fixed by its bounds";
      return sum;
    }
    const long long max_iter =
        std::min<long long>(o.max_iterations > 0 ? o.max_iterations : kDefaultMaxIterations,
                            std::numeric_limits<int>::max());

    std::lock_guard<std::mutex> lock(IpoptMutex());
    // No console journal: Ipopt writes nothing anywhere.
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = new Ipopt::IpoptApplication(/*create_console_out=*/false);
    Ipopt::SmartPtr<Ipopt::OptionsList> opts = app->Options();
    bool ok = true;
    ok &= opts->SetIntegerValue("print_level", 0);
    ok &= opts->SetStringValue("sb", "yes");
    ok &= opts->SetStringValue("print_user_options", "no");
    ok &= opts->SetStringValue("hessian_approximation", "exact");
    ok &= opts->SetStringValue("mu_strategy", mu_strategy);
    ok &= opts->SetNumericValue("tol", tol);
    ok &= opts->SetNumericValue("acceptable_tol", std::max(1e-8, 100.0 * tol));
    ok &= opts->SetIntegerValue("max_iter", static_cast<int>(max_iter));
    ok &= opts->SetNumericValue("max_cpu_time", std::max(1e-3, deadline.RemainingSeconds()));
    ok &= opts->SetNumericValue("nlp_lower_bound_inf", -1e19);
    ok &= opts->SetNumericValue("nlp_upper_bound_inf", 1e19);
    if (!ok) {
      sum.status = SolveStatus::kFailed;
      sum.message = "Ipopt rejected an option";
      return sum;
    }
    Ipopt::ApplicationReturnStatus st = app->Initialize(std::string());  // "": no ipopt.opt
    if (st != Ipopt::Solve_Succeeded) {
      sum.status = SolveStatus::kFailed;
      sum.message = fmt::format("Ipopt initialisation failed: {}", StatusName(st));
      return sum;
    }

    Ipopt::SmartPtr<CalibrationNlp> nlp = new CalibrationNlp(p, ib, x0, deadline, o.max_evaluations);
    st = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(Ipopt::GetRawPtr(nlp)));

    sum.parameters = p.FromInternal(nlp->x());
    sum.evaluations = nlp->evaluations();
    if (Ipopt::IsValid(app->Statistics())) sum.iterations = app->Statistics()->IterationCount();
    sum.message = StatusName(st);
    switch (st) {
      case Ipopt::Solve_Succeeded:
      case Ipopt::Solved_To_Acceptable_Level:
        sum.status = SolveStatus::kConverged;
        break;
      case Ipopt::Maximum_Iterations_Exceeded:
        sum.status = SolveStatus::kMaxIterations;
        break;
      case Ipopt::Maximum_CpuTime_Exceeded:
        sum.status = SolveStatus::kTimeBudget;
        break;
      case Ipopt::User_Requested_Stop:
        sum.status = nlp->stopped_by_evaluations() ? SolveStatus::kMaxEvaluations : SolveStatus::kTimeBudget;
        break;
      case Ipopt::Search_Direction_Becomes_Too_Small:
      case Ipopt::Diverging_Iterates:
      case Ipopt::Restoration_Failed:
      case Ipopt::Error_In_Step_Computation:
      case Ipopt::Invalid_Number_Detected:
        sum.status = SolveStatus::kNumericalFailure;
        break;
      default:
        sum.status = SolveStatus::kFailed;
        break;
    }
    if (!nlp->finalized() && sum.status != SolveStatus::kFailed) {
      sum.status = SolveStatus::kFailed;
      sum.message += " (no solution returned)";
    }
    return sum;
  }
};

}  // namespace

void RegisterIpopt(EstimatorRegistry& r) {
  r.Add(IpoptEstimator::info(), [](const std::string&) { return std::make_unique<IpoptEstimator>(); });
}

}  // namespace gradcomp
