// One interface for every estimator: options in, summary out (after Ceres' Solver).
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "estimators/calibration_model.hpp"
#include "estimators/problem.hpp"
#include "estimators/setting_table.hpp"

namespace gradcomp {

enum class SolveStatus {
  kConverged,       // a tolerance was met
  kMaxIterations,   // iteration or generation limit reached
  kMaxEvaluations,  // evaluation limit reached
  kTimeBudget,      // ran out of its time budget; theta is the best found
  kAtBound,         // stopped on a bound of the default box (one it did not choose): usable, said as such
  kNumericalFailure,// NaN/Inf or a solver-reported numerical error
  kFailed,          // the back-end failed or threw
};
const char* ToString(SolveStatus s);                  // canonical name: "converged", ...
SolveStatus SolveStatusFromString(const std::string& s);  // throws InputError
// The one definition of a usable result (after Ceres' Summary::IsSolutionUsable): the
// solve stopped at a tolerance or at one of its limits (iterations, evaluations or the
// time budget; theta is then the best found, as Ceres counts NO_CONVERGENCE). Failures
// and numerical failures are not usable.
bool IsUsable(SolveStatus s);

class ModelProblem;
struct ParameterBounds;
// The box an estimator that needs one gets when given none: the model's default box,
// widened for an affine model with a factor of its rows (calibration_model.hpp) to hold
// kBoxMargin times the magnitude of each parameter's least-squares estimate. *note
// (when not null) says how many parameters were widened, else stays empty.
inline constexpr double kBoxMargin = 4.0;
ParameterBounds ProblemScaledBox(const ModelProblem& problem, std::string* note);

// Estimator-specific settings as key -> value text, from the command line or from an
// experiment's [estimators.NAME] table. Each estimator reads the keys it knows with
// the typed getters and rejects the rest.
class Settings {
 public:
  void Set(const std::string& key, const std::string& value) { values_[key] = value; }
  bool empty() const { return values_.empty(); }
  const std::map<std::string, std::string>& values() const { return values_; }

  // Throw InputError naming the key and what was expected.
  double Number(const std::string& key, double fallback) const;
  long long Integer(const std::string& key, long long fallback) const;
  std::string String(const std::string& key, const std::string& fallback) const;
  bool Bool(const std::string& key, bool fallback) const;
  // Throws InputError for the first key not in `known`, listing the known keys.
  void RejectUnknown(const std::string& estimator, std::initializer_list<const char*> known) const;
  // Checks every given key against the estimator's table: unknown keys (with the
  // nearest known one), types, ranges and choices. Throws InputError naming the
  // estimator, the key and what was expected. The typed getters above then cannot fail.
  void Check(const std::string& estimator, const SettingTable& table) const;

 private:
  std::map<std::string, std::string> values_;
};

struct EstimatorOptions {
  long long max_iterations = 0;   // 0: the estimator's default
  long long max_evaluations = 0;  // objective evaluations; 0: the estimator's default
  double time_budget_s = 60.0;    // wall-clock budget of one solve
  double function_tolerance = 1e-14;   // relative change of F
  double parameter_tolerance = 1e-12;  // relative change of x (internal scaling)
  std::uint64_t seed = 1;              // for stochastic estimators
  Bounds bounds = Bounds::Paper();     // physical units (k dimensionless, b nT)
  // Bounds on any model's parameters (its physical units); when set they replace
  // `bounds`, which applies to the coefficients model only (other models accept
  // bounds = none there).
  std::optional<ParameterBounds> parameter_bounds;
  Settings settings;                   // estimator-specific

  bool IsValid(std::string* error) const;
};

struct EstimatorSummary {
  SolveStatus status = SolveStatus::kFailed;
  Theta theta = Theta::Zero();   // physical units: the coefficients the estimate implies
  Eigen::VectorXd parameters;    // the model's parameters, its physical units (= theta for coefficients)
  double objective = -1.0;       // F(parameters), (nT/m)^2, from the sufficient statistics;
                                 // with a prior (prior.hpp) F plus its term, what was minimised
  long long iterations = 0;      // iterations or generations
  long long evaluations = 0;     // objective (or residual block) evaluations
  double solve_time_s = -1.0;    // wall clock; -1 when the solve did not run
  int rank = -1;                 // numerical rank found by the estimator; -1 if none
  std::string message;           // the back-end's own words

  // IsUsable(status) and a finite theta.
  bool IsUsable() const;
  std::string BriefReport() const;
};

// What an estimator promises, checked by the conformance suite against the truth.
enum class Accuracy {
  kExact,               // the least-squares optimum to ~1e-8 (affine models); a local
                        // optimum of the same accuracy on nonlinear ones
  kLocalOptimum,        // a local optimum to ~1e-6 from its start
  kGlobalWithinBudget,  // inside the box, within its default budget: F - F* <= objective_ratio
                        // (F(0) - F*), F* the optimum (F <= ratio F(0) when F* = 0)
  kBestEffort,          // no accuracy promise: finite, within the bounds, F <= F(0)
};
const char* ToString(Accuracy a);

struct EstimatorInfo {
  std::string name;
  std::string description;
  bool uses_bounds = true;  // false: bounds are ignored (said in `gradcomp estimators`)
  bool needs_box = false;   // true: under --bounds none uses the model's default box
                            // (Bounds::WideBox() for the coefficients)
  bool stochastic = false;  // true: the seed matters
  Accuracy accuracy = Accuracy::kBestEffort;
  double objective_ratio = 1.0;  // kGlobalWithinBudget: the excess ratio it reaches
  SettingTable settings;         // what --set accepts: checked and documented from here
  std::string backend;           // the library that solves: a key of BackendVersions(), or "gradcomp"
  // Solves the seed's coefficients from their sufficient statistics alone (lls, gls):
  // a recording can then be summed chunk by chunk and never held whole.
  bool statistics_only = false;
};

// The bounds an estimator actually applies when asked for `requested` ("paper", "none"
// or a model's preset): "none" when it ignores bounds (lls, gls), "box" (the model's
// default finite box, Bounds::WideBox() for the coefficients) when it needs a box and
// none was asked for, else `requested`. What calibrate records and prints.
std::string BoundsUsed(const EstimatorInfo& info, const std::string& requested);

class Estimator {
 public:
  virtual ~Estimator() = default;
  virtual const EstimatorInfo& Info() const = 0;
  // Solves the problem. Never throws for numerical trouble: reports it in the status.
  // Throws InputError for invalid options or settings.
  EstimatorSummary Solve(const ModelProblem& problem, const EstimatorOptions& options);
  // The coefficients model on `problem` (what every caller used before models).
  EstimatorSummary Solve(const CalibrationProblem& problem, const EstimatorOptions& options);

  // Checks the options and every estimator setting without solving anything: throws
  // InputError naming the first invalid one. The default accepts no settings; an
  // estimator with settings checks them through its typed settings struct.
  virtual void CheckOptions(const EstimatorOptions& options) const;

  // Planning estimate of one solve on `samples` calibration samples, in seconds of a
  // nominal core (measured on the benchmark machine, see results/bench): what the
  // harness balances shards by. Where the estimator is budget-bound it is the cost of
  // its evaluation budget. Not capped by options.time_budget_s (the caller does that)
  // and never used to stop a solve. Throws InputError for invalid settings.
  // Default: a local gradient-based solve on the sufficient statistics.
  virtual double PlannedSeconds(long long samples, const EstimatorOptions& options) const;
  // Bytes the solve holds per calibration sample beyond the problem itself (a run's
  // memory estimate, `run --dry-run`), for a model with `residuals_per_sample`
  // residuals and `dimension` parameters. Default 0: the estimators that work on the
  // sufficient statistics or evaluate F sample by sample hold nothing per sample.
  virtual double PlannedBytesPerSample(int residuals_per_sample, int dimension) const;

 protected:
  // The options common to every estimator (EstimatorOptions::IsValid).
  void CheckGenericOptions(const EstimatorOptions& options) const;
  // internal_bounds: the model's internal coordinates (problem.dimension() entries).
  // Implementations set summary.parameters (physical units); Solve() derives theta.
  // Default: the coefficients model through DoSolve below; other models are rejected.
  virtual EstimatorSummary DoSolveModel(const ModelProblem& problem, const EstimatorOptions& options,
                                        const ParameterBounds& internal_bounds);
  // An estimator of the coefficients model only (sets summary.theta): what estimators
  // implemented before models existed. Default: throws std::logic_error.
  virtual EstimatorSummary DoSolve(const CalibrationProblem& problem, const EstimatorOptions& options,
                                   const Bounds& internal_bounds);
};

// An estimator's typed settings, built once from the settings map: T::Read(name,
// settings) reads every key it knows (RejectUnknown for the rest, typed getters), then
// T::IsValid(std::string*) checks the values. Throws InputError naming the estimator.
template <class T>
T TypedSettings(const std::string& estimator, const Settings& settings) {
  T t = T::Read(estimator, settings);
  std::string err;
  if (!t.IsValid(&err)) throw InputError("estimator '" + estimator + "': " + err);
  return t;
}

// Wall-clock deadline helper for the time budget.
class Deadline {
 public:
  explicit Deadline(double seconds)
      : end_(std::chrono::steady_clock::now() +
             std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                 std::chrono::duration<double>(seconds))) {}
  bool Passed() const { return std::chrono::steady_clock::now() >= end_; }
  double RemainingSeconds() const {
    return std::chrono::duration<double>(end_ - std::chrono::steady_clock::now()).count();
  }

 private:
  std::chrono::steady_clock::time_point end_;
};

}  // namespace gradcomp
