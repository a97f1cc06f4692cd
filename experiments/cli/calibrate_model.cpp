// `calibrate --model NAME` for the models other than the coefficients: the model's
// problem, the estimator through the model interface, the rank of the model's
// parameters at the estimate (model_uncertainty.hpp) and a coefficients file that
// records the model and its parameters (k, b: the coefficients they imply). Models with
// their own rows (tolles-lawson): no array, no mode; the file records the model's
// settings, its parameters in the model's order and the condition number of its design.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "estimators/model_uncertainty.hpp"
#include "estimators/prior.hpp"
#include "estimators/uncertainty.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "experiments/cli/commands.hpp"

namespace gradcomp::cli {

namespace {
// What every model's coefficients file says of its solve.
CoefficientsFile SolvedFile(const CalibrationModel& model, const Estimator& est, const std::string& estimator,
                            const EstimatorSummary& sum,
                            const std::string& bounds, const std::string& recording, std::size_t first, std::size_t count, int rank) {
  CoefficientsFile c;
  c.model = model.Name();
  c.parameters = sum.parameters;
  c.estimator = estimator;
  c.status = ToString(sum.status);
  c.message = sum.message;
  c.bounds = BoundsUsed(est.Info(), bounds);
  c.source = recording;
  c.first = static_cast<long long>(first);
  c.samples = static_cast<long long>(count);
  c.objective = sum.objective;
  c.rank = rank;
  c.iterations = sum.iterations;
  c.evaluations = sum.evaluations;
  c.solve_time_s = sum.solve_time_s;
  return c;
}
}  // namespace

int RunModelCalibration(const CalibrationModel& model, Mode mode, const Recording& rec, const Gradiometer& grad,
                        const std::string& recording, const std::string& estimator, const std::string& bounds,
                        const std::string& out, std::optional<double> sigma, Estimator& est, std::size_t first,
                        std::size_t count, EstimatorOptions opt, const GaussianPrior* prior) {
  ModelProblem problem(model, rec, grad, mode, first, count);
  if (sigma && !(*sigma >= 0)) throw InputError("--sigma: expected a non-negative number of nT");
  std::string sigma_source;
  double sigma_nT = std::nan("");
  if (prior) {
    sigma_nT = PriorSigma(*prior, sigma, &sigma_source);
    AttachPrior(problem, *prior, sigma_nT);
  }
  opt.parameter_bounds = model.BoundsPreset(bounds);
  const EstimatorSummary sum = est.Solve(problem, opt);
  const bool usable = sum.status != SolveStatus::kFailed && sum.status != SolveStatus::kNumericalFailure;
  if (!usable) {
    fmt::print(stderr, "gradcomp: estimator {} failed: {}\n", estimator, sum.BriefReport());
    return 1;
  }
  const Eigen::VectorXd x = problem.ToInternal(sum.parameters);
  const ModelIdentifiability id = AnalyzeModelIdentifiability(problem, x);

  CoefficientsFile c = SolvedFile(model, est, estimator, sum, bounds, recording, first, count, id.rank);
  c.positions_m = grad.positions_m();
  c.coefficients = Coefficients::FromTheta(sum.theta);
  c.mode = ToString(mode);
  // The uncertainty of the model's parameters (Cramer-Rao bound at the estimate; with a
  // prior the posterior's): given sigma, or estimated as analyze does, E F = sigma^2
  // (sum tr Sigma_s - rank) for white noise.
  if (!prior) {
    if (sigma) {
      sigma_nT = *sigma;
      sigma_source = "given (--sigma)";
    } else {
      const double dof = ResidualNoiseTrace(problem, x) - id.data_rank;
      sigma_nT = dof > 0 ? std::sqrt(std::max(0.0, problem.DataObjective(x.data())) / dof) : std::nan("");
      sigma_source = "estimated from the residuals of these parameters";
    }
  }
  if (std::isfinite(sigma_nT)) {
    c.has_uncertainty = true;
    c.sigma_nT = sigma_nT;
    c.sigma_source = sigma_source;
    c.parameter_covariance = ModelCramerRaoBound(problem, x, sigma_nT).covariance;
    if (prior) {
      c.prior_source = prior->source;
      c.prior_rank = problem.prior()->rank();
    }
  }
  WriteCoefficients(out, c);
  fmt::print("{} {} {}: {} samples, rank {} of {}{}, F = {:.6g}, {} iterations, {:.3g} s, {}, bounds {}\n", estimator,
             model.Name(), ToString(mode), count, id.rank, model.Dimension(),
             prior ? fmt::format(" with the prior (data alone {}; sigma {:g} nT, {})", id.data_rank, sigma_nT,
                                 sigma_source)
                   : std::string(),
             sum.objective, sum.iterations, sum.solve_time_s, ToString(sum.status), c.bounds);
  return 0;
}

int RunScalarModelCalibration(const CalibrationModel& model, const Recording& rec, const std::string& recording,
                              const std::string& estimator, const std::string& bounds, const std::string& out,
                              Estimator& est, std::size_t first, std::size_t count, EstimatorOptions opt) {
  const ModelProblem problem(model, rec, first, count);
  const AffineRows& rows = problem.rows();
  // Said with every calibration, before the solve (which may take its whole budget).
  fmt::print("{} {}: condition number of the design {:.4g} ({})\n", estimator, model.Name(), rows.condition_number,
             rows.note);
  if (!rows.warning.empty()) fmt::print(stderr, "gradcomp: warning: {}: {}\n", recording, rows.warning);
  opt.parameter_bounds = model.BoundsPreset(bounds);
  const EstimatorSummary sum = est.Solve(problem, opt);
  if (!IsUsable(sum.status)) {
    fmt::print(stderr, "gradcomp: estimator {} failed: {}\n", estimator, sum.BriefReport());
    return 1;
  }
  const ModelIdentifiability id = AnalyzeModelIdentifiability(problem, problem.ToInternal(sum.parameters));
  CoefficientsFile c = SolvedFile(model, est, estimator, sum, bounds, recording, first, count, id.rank);
  c.model_settings = model.SettingValues();
  c.has_condition_number = true;
  c.condition_number = rows.condition_number;
  c.warning = rows.warning;
  c.rows_fitted = static_cast<long long>(problem.samples());
  WriteCoefficients(out, c);
  const double rms = std::sqrt(sum.objective / static_cast<double>(std::max<std::size_t>(1, problem.samples())));
  fmt::print("{} {}: {} rows fitted, rank {} of {}, F = {:.6g} nT^2 (rms {:.4g} nT), condition number {:.4g}, {} "
             "iterations, {:.3g} s, {}\n",
             estimator, model.Name(), problem.samples(), id.rank, model.Dimension(), sum.objective, rms,
             rows.condition_number, sum.iterations, sum.solve_time_s, ToString(sum.status));
  return 0;
}

}  // namespace gradcomp::cli
