#include "estimators/estimator.hpp"

#include "estimators/lls.hpp"

#include "model/suggest.hpp"

#include <charconv>
#include <cmath>
#include <exception>
#include <stdexcept>
#include <string>
#include <utility>
#include <fmt/format.h>
#include <vector>

namespace gradcomp {

const char* ToString(Accuracy a) {
  switch (a) {
    case Accuracy::kExact: return "exact";
    case Accuracy::kLocalOptimum: return "local optimum";
    case Accuracy::kGlobalWithinBudget: return "global within budget";
    case Accuracy::kBestEffort: return "best effort";
  }
  return "?";
}

const char* ToString(SolveStatus s) {
  switch (s) {
    case SolveStatus::kConverged: return "converged";
    case SolveStatus::kMaxIterations: return "max_iterations";
    case SolveStatus::kMaxEvaluations: return "max_evaluations";
    case SolveStatus::kTimeBudget: return "time_budget";
    case SolveStatus::kAtBound: return "at_bound";
    case SolveStatus::kNumericalFailure: return "numerical_failure";
    case SolveStatus::kFailed: return "failed";
  }
  return "?";
}

SolveStatus SolveStatusFromString(const std::string& s) {
  for (SolveStatus v : {SolveStatus::kConverged, SolveStatus::kMaxIterations, SolveStatus::kMaxEvaluations,
                        SolveStatus::kTimeBudget, SolveStatus::kAtBound, SolveStatus::kNumericalFailure,
                        SolveStatus::kFailed})
    if (s == ToString(v)) return v;
  throw InputError(fmt::format("unknown solve status '{}'", s));
}

bool IsUsable(SolveStatus s) { return s != SolveStatus::kFailed && s != SolveStatus::kNumericalFailure; }

bool EstimatorSummary::IsUsable() const { return gradcomp::IsUsable(status) && theta.allFinite(); }

double Settings::Number(const std::string& key, double fallback) const {
  auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  double v = 0;
  const std::string& s = it->second;
  auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (res.ec != std::errc() || res.ptr != s.data() + s.size() || !std::isfinite(v))
    throw InputError(fmt::format("estimator setting '{}': expected a finite number, got '{}'", key, s));
  return v;
}

long long Settings::Integer(const std::string& key, long long fallback) const {
  auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  long long v = 0;
  const std::string& s = it->second;
  auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (res.ec != std::errc() || res.ptr != s.data() + s.size())
    throw InputError(fmt::format("estimator setting '{}': expected an integer, got '{}'", key, s));
  return v;
}

std::string Settings::String(const std::string& key, const std::string& fallback) const {
  auto it = values_.find(key);
  return it == values_.end() ? fallback : it->second;
}

bool Settings::Bool(const std::string& key, bool fallback) const {
  auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  if (it->second == "true" || it->second == "1") return true;
  if (it->second == "false" || it->second == "0") return false;
  throw InputError(fmt::format("estimator setting '{}': expected true or false, got '{}'", key, it->second));
}

std::string BoundsUsed(const EstimatorInfo& info, const std::string& requested) {
  if (!info.uses_bounds) return "none";
  if (info.needs_box && requested == "none") return "box";
  return requested;
}

void Settings::RejectUnknown(const std::string& estimator,
                             std::initializer_list<const char*> known) const {
  for (const auto& [k, v] : values_) {
    bool ok = false;
    for (const char* n : known) ok = ok || k == n;
    if (!ok) {
      std::vector<std::string> names(known.begin(), known.end());
      throw InputError(fmt::format("estimator '{}': unknown setting '{}'{}; known settings: {}", estimator,
                                   k, DidYouMean(k, names), names.empty() ? std::string("none") : fmt::format("{}", fmt::join(names, ", "))));
    }
  }
}

void Settings::Check(const std::string& estimator, const SettingTable& table) const {
  std::vector<std::string> names;
  for (const auto& row : table) names.push_back(row.name);
  for (const auto& [k, v] : values_) {
    const SettingSpec* row = nullptr;
    for (const auto& r : table)
      if (r.name == k) row = &r;
    if (row == nullptr)
      throw InputError(fmt::format("estimator '{}': unknown setting '{}'{}; known settings: {} "
                                   "(`gradcomp estimators {}` lists them)",
                                   estimator, k, DidYouMean(k, names),
                                   names.empty() ? std::string("none") : fmt::format("{}", fmt::join(names, ", ")),
                                   estimator));
    const std::string err = CheckSettingValue(*row, v);
    if (!err.empty()) throw InputError(fmt::format("estimator '{}': setting '{}': {}", estimator, k, err));
  }
}

bool EstimatorOptions::IsValid(std::string* error) const {
  auto fail = [&](std::string msg) {
    if (error) *error = std::move(msg);
    return false;
  };
  if (max_iterations < 0) return fail(fmt::format("max_iterations must be >= 0, got {}", max_iterations));
  if (max_evaluations < 0) return fail(fmt::format("max_evaluations must be >= 0, got {}", max_evaluations));
  if (!(time_budget_s > 0) || !std::isfinite(time_budget_s))
    return fail(fmt::format("time_budget_s must be a positive number of seconds, got {}", time_budget_s));
  if (!(function_tolerance >= 0) || !std::isfinite(function_tolerance))
    return fail(fmt::format("function_tolerance must be >= 0, got {}", function_tolerance));
  if (!(parameter_tolerance >= 0) || !std::isfinite(parameter_tolerance))
    return fail(fmt::format("parameter_tolerance must be >= 0, got {}", parameter_tolerance));
  for (int i = 0; i < kNumTheta; ++i) {
    if (std::isnan(bounds.lower[i]) || std::isnan(bounds.upper[i]) || !(bounds.lower[i] <= bounds.upper[i]))
      return fail(fmt::format("bounds of theta[{}] are invalid: [{}, {}]", i, bounds.lower[i], bounds.upper[i]));
  }
  return true;
}

std::string EstimatorSummary::BriefReport() const {
  std::string s = fmt::format("{}: F = {:.6g}, {} iterations, {} evaluations, {:.3g} s", ToString(status),
                              objective, iterations, evaluations, solve_time_s);
  if (rank >= 0) s += fmt::format(", rank {} of 36", rank);
  if (!message.empty()) s += " (" + message + ")";
  return s;
}

void Estimator::CheckGenericOptions(const EstimatorOptions& options) const {
  std::string err;
  if (!options.IsValid(&err)) throw InputError(fmt::format("estimator '{}': {}", Info().name, err));
  // A setting that stands in for a generic limit (its default is "max_iterations, else
  // N": ga's and cmaes's generations) may not be given beside that limit with another
  // value: one limit, stated once.
  for (const SettingSpec& spec : Info().settings) {
    for (const auto& [generic, value] : {std::pair<const char*, long long>{"max_iterations", options.max_iterations},
                                         std::pair<const char*, long long>{"max_evaluations", options.max_evaluations}}) {
      if (value == 0 || spec.default_text.rfind(generic, 0) != 0) continue;
      const auto given = options.settings.values().find(spec.name);
      if (given != options.settings.values().end() && given->second != std::to_string(value))
        throw InputError(fmt::format("estimator '{}': {} = {} and {} = {} both set its {}; give one of them ({} "
                                     "is {} when not given)",
                                     Info().name, generic, value, spec.name, given->second, spec.description,
                                     spec.name, generic));
    }
  }
}

void Estimator::CheckOptions(const EstimatorOptions& options) const {
  CheckGenericOptions(options);
  options.settings.Check(Info().name, Info().settings);
}

double Estimator::PlannedSeconds(long long samples, const EstimatorOptions&) const {
  return 2e-3 + 1e-7 * static_cast<double>(samples);
}

double Estimator::PlannedBytesPerSample(int, int) const { return 0.0; }

EstimatorSummary Estimator::DoSolve(const CalibrationProblem&, const EstimatorOptions&, const Bounds&) {
  throw std::logic_error(fmt::format("estimator '{}' implements neither DoSolve nor DoSolveModel", Info().name));
}

EstimatorSummary Estimator::DoSolveModel(const ModelProblem& problem, const EstimatorOptions& options,
                                         const ParameterBounds& internal_bounds) {
  if (!problem.is_coefficients())
    throw InputError(fmt::format("estimator '{}' supports only the coefficients model, not '{}'", Info().name,
                                 problem.model().Name()));
  if (!problem.uses_linear_forms())
    throw InputError(fmt::format("estimator '{}' does not take a prior", Info().name));
  Bounds b;
  b.lower = internal_bounds.lower;
  b.upper = internal_bounds.upper;
  EstimatorSummary sum = DoSolve(problem.linear(), options, b);
  sum.parameters = sum.theta;
  return sum;
}

EstimatorSummary Estimator::Solve(const CalibrationProblem& problem, const EstimatorOptions& options) {
  return Solve(ModelProblem(problem), options);
}

EstimatorSummary Estimator::Solve(const ModelProblem& problem, const EstimatorOptions& options) {
  CheckOptions(options);  // every setting, before anything is solved
  const CalibrationModel& model = problem.model();
  const int d = problem.dimension();
  ParameterBounds bounds;
  if (options.parameter_bounds) {
    bounds = *options.parameter_bounds;
    if (bounds.lower.size() != d || bounds.upper.size() != d)
      throw InputError(fmt::format("estimator '{}': model '{}' has {} parameters, bounds given for {}", Info().name,
                                   model.Name(), d, bounds.lower.size()));
    for (int i = 0; i < d; ++i)
      if (std::isnan(bounds.lower[i]) || std::isnan(bounds.upper[i]) || !(bounds.lower[i] <= bounds.upper[i]))
        throw InputError(fmt::format("estimator '{}': bounds of {} are invalid: [{}, {}]", Info().name,
                                     model.Parameters()[i].name, bounds.lower[i], bounds.upper[i]));
  } else if (problem.is_coefficients()) {
    bounds = ParameterBounds{options.bounds.lower, options.bounds.upper};
  } else {
    if (options.bounds.lower.array().isFinite().any() || options.bounds.upper.array().isFinite().any())
      throw InputError(fmt::format("model '{}' does not accept the coefficients' bounds (paper); use bounds none "
                                   "(estimators that need a box then use the model's default box)",
                                   model.Name()));
    bounds = ParameterBounds::Unbounded(d);
  }
  // The bounds no one chose: the default box of an estimator that needs one, scaled to
  // the problem, and a solution that ends on one of them said as such (kAtBound).
  std::vector<bool> chosen_for_it(static_cast<std::size_t>(d), false);
  std::string box_note;
  if (Info().needs_box && !bounds.IsFinite()) {
    const ParameterBounds box = ProblemScaledBox(problem, &box_note);
    for (int i = 0; i < d; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      if (!std::isfinite(bounds.lower[i])) bounds.lower[i] = box.lower[i], chosen_for_it[k] = true;
      if (!std::isfinite(bounds.upper[i])) bounds.upper[i] = box.upper[i], chosen_for_it[k] = true;
    }
  }
  const ParameterBounds internal = model.ToInternal(bounds);
  const auto start = std::chrono::steady_clock::now();
  EstimatorSummary sum;
  try {
    sum = DoSolveModel(problem, options, internal);
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    sum = EstimatorSummary{};
    sum.status = SolveStatus::kFailed;
    sum.message = fmt::format("exception: {}", e.what());
  }
  sum.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (sum.parameters.size() != d) sum.parameters = Eigen::VectorXd::Zero(d);
  sum.theta = model.ImpliedTheta(sum.parameters);
  if (sum.status != SolveStatus::kFailed) {
    if (!sum.parameters.allFinite() || !sum.theta.allFinite()) {
      sum.status = SolveStatus::kNumericalFailure;
      if (sum.message.empty()) sum.message = "non-finite coefficients";
      sum.objective = std::numeric_limits<double>::quiet_NaN();
    } else {
      // F is a sum of squares; the sufficient-statistics form can round a zero optimum
      // to a tiny negative number.
      // With a prior: the objective minimised (F plus the prior's term).
      sum.objective = problem.uses_linear_forms()
                          ? std::max(0.0, problem.linear().Objective(sum.theta))
                          : std::max(0.0, problem.Objective(problem.ToInternal(sum.parameters).data()));
      if (!std::isfinite(sum.objective)) sum.status = SolveStatus::kNumericalFailure;
    }
  }
  if (!box_note.empty()) sum.message += (sum.message.empty() ? "" : "; ") + box_note;
  if (IsUsable(sum.status)) {
    // On a bound of the box it was given: within 1e-6 of the box's width.
    std::vector<std::string> on;
    for (int i = 0; i < d; ++i) {
      if (!chosen_for_it[static_cast<std::size_t>(i)]) continue;
      const double tol = 1e-6 * (bounds.upper[i] - bounds.lower[i]);
      if (sum.parameters[i] <= bounds.lower[i] + tol || sum.parameters[i] >= bounds.upper[i] - tol)
        on.push_back(model.Parameters()[static_cast<std::size_t>(i)].name);
    }
    if (!on.empty()) {
      sum.message += fmt::format("{}stopped on the default box's bound of {} ({}{}); widen it with explicit bounds",
                                 sum.message.empty() ? "" : "; ", on.size() == 1 ? "one parameter" : "parameters",
                                 fmt::join(on.begin(), on.begin() + std::min<std::ptrdiff_t>(5, std::ssize(on)), ", "),
                                 on.size() > 5 ? fmt::format(" and {} more", on.size() - 5) : "");
      sum.status = SolveStatus::kAtBound;
    }
  }
  return sum;
}

ParameterBounds ProblemScaledBox(const ModelProblem& problem, std::string* note) {
  const CalibrationModel& model = problem.model();
  ParameterBounds box = model.DefaultBox();
  // An affine model with a factor of its rows: the least-squares estimate costs one
  // small solve; the box holds it with a margin of kBoxMargin times its magnitude.
  if (!problem.affine() || problem.CoreFactor().size() == 0) return box;
  const Eigen::VectorXd p = problem.FromInternal(SolveModelLeastSquares(problem, 1e-7, 1).x);
  if (!p.allFinite()) return box;
  int widened = 0;
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    const double reach = kBoxMargin * std::fabs(p[i]);
    if (-reach < box.lower[i] || reach > box.upper[i]) ++widened;
    box.lower[i] = std::min(box.lower[i], -reach);
    box.upper[i] = std::max(box.upper[i], reach);
  }
  if (widened > 0 && note)
    *note = fmt::format("default box widened on {} of {} parameters to {:g} times the least-squares estimate", widened,
                        p.size(), kBoxMargin);
  return box;
}

}  // namespace gradcomp
