#include "experiments/usecase/calibrate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "estimators/lls.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/prior.hpp"
#include "estimators/registry.hpp"
#include "estimators/uncertainty.hpp"
#include "experiments/config/config.hpp"
#include "experiments/usecase/prior_input.hpp"

namespace gradcomp {

namespace {

// Fewest samples that give the 4x4 Gram matrix full rank (both modes).
constexpr long long kMinSamples = 4;

// What every calibration's file says of its solve.
void RecordSolve(const CalibrationRequest& q, const Estimator& est, const std::string& bounds,
                 const EstimatorSummary& sum, std::size_t first, std::size_t count, int rank, CoefficientsFile& c) {
  c.estimator = q.estimator;
  c.status = ToString(sum.status);
  c.message = sum.message;
  c.bounds = BoundsUsed(est.Info(), bounds);
  c.source = q.recording.Name();
  c.first = static_cast<long long>(first);
  c.samples = static_cast<long long>(count);
  c.objective = sum.objective;
  c.rank = rank;
  c.iterations = sum.iterations;
  c.evaluations = sum.evaluations;
  c.solve_time_s = sum.solve_time_s;
}

std::string Failure(const CalibrationRequest& q, const EstimatorSummary& sum) {
  return fmt::format("estimator {} failed: {}", q.estimator, sum.BriefReport());
}

// The solve of everything the request resolved to.
struct Plan {
  const CalibrationRequest& q;
  const CalibrationModel& model;
  Mode mode;
  Estimator& est;
  EstimatorOptions opt;
  std::string bounds;
  const GaussianPrior* prior;
  double prior_sigma_nT;
  std::string prior_sigma_source;
  Reporter& reporter;
};

// A solve that stopped on the default box's bound (status at_bound): a warning with
// the estimator's message, which names the parameters.
void WarnAtBound(const Plan& p, const EstimatorSummary& sum) {
  if (sum.status == SolveStatus::kAtBound) p.reporter.Warn(fmt::format("estimator {}: {}", p.q.estimator, sum.message));
}

// The seed's coefficients (the model's parameters are theta): their own problem, its
// closed-form rank and uncertainty (CramerRaoBound), or, with a prior, the model
// problem with the prior attached (the MAP estimate and the posterior's bound).
Calibration SolveTheta(const Plan& p, const CalibrationProblem& problem, const Gradiometer& grad) {
  ModelProblem map_problem(problem);
  if (p.prior) AttachPrior(map_problem, *p.prior, p.prior_sigma_nT);
  const EstimatorSummary sum = p.prior ? p.est.Solve(map_problem, p.opt) : p.est.Solve(problem, p.opt);
  WarnAtBound(p, sum);
  const Eigen::VectorXd map_x = map_problem.ToInternal(sum.parameters);
  const int data_rank = SolveLeastSquaresMinNorm(problem).rank;
  const int rank = p.prior ? AnalyzeModelIdentifiability(map_problem, map_x).rank : data_rank;
  Calibration out;
  CoefficientsFile& c = out.file;
  c.positions_m = grad.positions_m();
  c.coefficients = Coefficients::FromTheta(sum.theta);
  c.mode = ToString(p.mode);
  RecordSolve(p.q, p.est, p.bounds, sum, 0, problem.samples(), rank, c);
  // Uncertainty of the identifiable combinations for white sensor noise.
  if (p.prior) {
    c.sigma_nT = p.prior_sigma_nT;
    c.sigma_source = p.prior_sigma_source;
    c.has_uncertainty = true;
    c.covariance = ModelCramerRaoBound(map_problem, map_x, c.sigma_nT).covariance;
    c.prior_source = p.q.prior;
    c.prior_rank = map_problem.prior()->rank();
  } else {
    const std::optional<double>& sigma = p.q.sigma_nT;
    c.sigma_nT = sigma ? *sigma : EstimateSigma(problem, sum.theta, rank);
    c.sigma_source = sigma ? "given (" + p.q.names.sigma + ")" : "estimated from the residuals of these coefficients";
    if (std::isfinite(c.sigma_nT)) {
      c.has_uncertainty = true;
      c.covariance = CramerRaoBound(problem, c.sigma_nT).covariance_theta;
    }
  }
  out.usable = sum.IsUsable();
  out.report = sum.BriefReport();
  if (!out.usable) out.failure = Failure(p.q, sum);
  out.summary = fmt::format(
      "{} {}: {} samples, rank {} of 36{}, F = {:.6g}, {} iterations, {:.3g} s, {}, bounds {}", p.q.estimator,
      ToString(p.mode), problem.samples(), rank,
      p.prior ? fmt::format(" with the prior (data alone {}; sigma {:g} nT, {})", data_rank, c.sigma_nT, c.sigma_source)
              : std::string(),
      sum.objective, sum.iterations, sum.solve_time_s, ToString(sum.status), c.bounds);
  return out;
}

// The estimator on a model's problem, in the model's box of the requested bounds; whether
// its estimate is usable (and why not) goes to `out`.
EstimatorSummary SolveModel(const Plan& p, const ModelProblem& problem, Calibration& out) {
  EstimatorOptions opt = p.opt;
  opt.parameter_bounds = p.model.BoundsPreset(p.bounds);
  const EstimatorSummary sum = p.est.Solve(problem, opt);
  WarnAtBound(p, sum);
  out.usable = IsUsable(sum.status);
  out.report = sum.BriefReport();
  if (!out.usable) out.failure = Failure(p.q, sum);
  return sum;
}

// Any other model of the gradiometer: the model's problem, the estimator through the
// model interface, the rank of the model's parameters at the estimate and their
// uncertainty (the Cramer-Rao bound at the estimate; with a prior the posterior's).
Calibration SolveGradiometerModel(const Plan& p, const Recording& rec, const Gradiometer& grad, std::size_t first,
                                  std::size_t count) {
  ModelProblem problem(p.model, rec, grad, p.mode, first, count);
  if (p.prior) AttachPrior(problem, *p.prior, p.prior_sigma_nT);
  Calibration out;
  const EstimatorSummary sum = SolveModel(p, problem, out);
  if (!out.usable) return out;
  const Eigen::VectorXd x = problem.ToInternal(sum.parameters);
  const ModelIdentifiability id = AnalyzeModelIdentifiability(problem, x);
  CoefficientsFile& c = out.file;
  c.model = p.model.Name();
  c.parameters = sum.parameters;
  RecordSolve(p.q, p.est, p.bounds, sum, first, count, id.rank, c);
  c.positions_m = grad.positions_m();
  c.coefficients = Coefficients::FromTheta(sum.theta);
  c.mode = ToString(p.mode);
  // Given sigma, else estimated as analyze does, E F = sigma^2 (sum tr Sigma_s - rank)
  // for white noise.
  double sigma_nT = p.prior_sigma_nT;
  std::string sigma_source = p.prior_sigma_source;
  if (!p.prior) {
    if (p.q.sigma_nT) {
      sigma_nT = *p.q.sigma_nT;
      sigma_source = "given (" + p.q.names.sigma + ")";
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
    if (p.prior) {
      c.prior_source = p.prior->source;
      c.prior_rank = problem.prior()->rank();
    }
  }
  out.summary = fmt::format("{} {} {}: {} samples, rank {} of {}{}, F = {:.6g}, {} iterations, {:.3g} s, {}, bounds {}",
                            p.q.estimator, p.model.Name(), ToString(p.mode), count, id.rank, p.model.Dimension(),
                            p.prior ? fmt::format(" with the prior (data alone {}; sigma {:g} nT, {})", id.data_rank,
                                                  sigma_nT, sigma_source)
                                    : std::string(),
                            sum.objective, sum.iterations, sum.solve_time_s, ToString(sum.status), c.bounds);
  return out;
}

// A model with its own rows (UsesGradiometer() false): no array, no mode; the file
// records the model's settings, its parameters in the model's order and the condition
// number of its design.
Calibration SolveOwnRowsModel(const Plan& p, const Recording& rec, std::size_t first, std::size_t count) {
  const ModelProblem problem(p.model, rec, first, count);
  const AffineRows& rows = problem.rows();
  // Said with every calibration, before the solve (which may take its whole budget).
  p.reporter.Note(fmt::format("{} {}: condition number of the design {:.4g} ({})", p.q.estimator, p.model.Name(),
                              rows.condition_number, rows.note));
  if (!rows.warning.empty()) p.reporter.Warn(fmt::format("{}: {}", p.q.recording.Name(), rows.warning));
  Calibration out;
  const EstimatorSummary sum = SolveModel(p, problem, out);
  if (!out.usable) return out;
  const ModelIdentifiability id = AnalyzeModelIdentifiability(problem, problem.ToInternal(sum.parameters));
  CoefficientsFile& c = out.file;
  c.model = p.model.Name();
  c.parameters = sum.parameters;
  RecordSolve(p.q, p.est, p.bounds, sum, first, count, id.rank, c);
  c.model_settings = p.model.SettingValues();
  c.has_condition_number = true;
  c.condition_number = rows.condition_number;
  c.warning = rows.warning;
  c.rows_fitted = static_cast<long long>(problem.samples());
  // The parameters' least-squares covariance sigma^2 (A^T A)^-1 on the rows fitted,
  // sigma given or estimated from their residuals, sigma^2 = F / (rows - rank). It takes
  // the rows for independent: exact without a filter (band_hz=none) for white noise;
  // the band-pass filter correlates neighbouring rows, so there it is indicative.
  const Eigen::VectorXd x = problem.ToInternal(sum.parameters);
  const double dof = static_cast<double>(problem.samples()) - id.data_rank;
  c.sigma_nT = p.q.sigma_nT ? *p.q.sigma_nT
                            : (dof > 0 ? std::sqrt(std::max(0.0, problem.DataObjective(x.data())) / dof) : std::nan(""));
  c.sigma_source = p.q.sigma_nT ? "given (" + p.q.names.sigma + ")"
                                : "estimated from the residuals of the rows fitted (taken as independent)";
  if (std::isfinite(c.sigma_nT)) {
    c.has_uncertainty = true;
    c.parameter_covariance = ModelCramerRaoBound(problem, x, c.sigma_nT).covariance;
  }
  const double rms = std::sqrt(sum.objective / static_cast<double>(std::max<std::size_t>(1, problem.samples())));
  out.summary = fmt::format(
      "{} {}: {} rows fitted, rank {} of {}, F = {:.6g} nT^2 (rms {:.4g} nT), condition number {:.4g}, {} "
      "iterations, {:.3g} s, {}",
      p.q.estimator, p.model.Name(), problem.samples(), id.rank, p.model.Dimension(), sum.objective, rms,
      rows.condition_number, sum.iterations, sum.solve_time_s, ToString(sum.status));
  return out;
}

// The rows a calibration reads: the recording (whole, or its sufficient statistics
// summed chunk by chunk) and the rows chosen of it.
struct Rows {
  std::optional<OpenedRecording> opened;
  std::optional<ProblemStatistics> streamed;  // the streamed path's statistics
  std::optional<Recording> with_intensity;    // the rows with the model's magnitude (intensity_from_wmm)
  std::size_t first = 0, count = 0;
};

void ReadRows(const CalibrationRequest& q, const CalibrationModel& model, Mode mode, const Gradiometer& grad,
              bool streaming, Reporter& reporter, Rows& rows) {
  const OptionNames& n = q.names;
  const std::string recording = q.recording.Name();
  ReadOptions read;
  read.min_sensors = model.SensorsNeeded();
  read.columns = model.RecordingColumns(mode);  // the columns it does not read are ignored
  read.skip_bad_rows = q.recording.skip_bad_rows;
  const OpenedRecording& opened = rows.opened.emplace(q.recording, read, streaming, reporter);
  const Recording& header = opened.header();
  CheckSensors(q, header, model);
  if (model.UsesGradiometer()) RefuseRecordedArrayMismatch(header, recording, {q.array.What(n), grad.positions_m()});
  std::size_t total = streaming ? 0 : opened.whole->rows;
  if (streaming) {
    // Chunks aligned to the first row, summed per chunk and added in chunk order: the
    // statistics of CalibrationProblem(rec, ...) to the last bit, on any thread count.
    const std::size_t lo = static_cast<std::size_t>(std::max(0LL, q.first.value_or(0)));
    const std::size_t hi = q.samples && *q.samples > 0 ? lo + static_cast<std::size_t>(*q.samples) : lo;
    const bool use_gref = mode == Mode::kReference && header.has_gref;
    rows.streamed = StreamStatistics(*rows.opened->stream, grad.a(), use_gref, lo, hi - lo, 0, kStatisticsBlockRows,
                                     &total);
  }
  const auto [first, count] = SelectRows(total, q.first, q.samples, n);
  rows.first = static_cast<std::size_t>(first), rows.count = static_cast<std::size_t>(count);
  if (model.UsesGradiometer() && count < kMinSamples)
    throw InputError(fmt::format("{}: {} sample(s) given; {} mode needs at least {} samples (4 unknowns per "
                                 "coefficient group: phi = [B1', 1])",
                                 recording, count, ToString(mode), kMinSamples));
  WarnFieldUnits(streaming ? FieldLevelsOf(*rows.streamed) : FieldLevels(*opened.whole, rows.first, rows.count),
                 recording, reporter);
  if (model.UsesGradiometer() && mode == Mode::kReference && !header.has_gref)
    reporter.Warn(fmt::format("{} has no gref_* columns: reference mode assumes a zero reference tensor (a "
                              "magnetically quiet area)",
                              recording));
}

// The estimator's options, every setting typed and checked before solving.
EstimatorOptions CheckedOptions(const CalibrationRequest& q, const CalibrationModel& model, const Estimator& est,
                                BoundsChoice bounds, const Settings& estimator_settings) {
  EstimatorOptions opt;
  opt.bounds = BoundsOf(bounds);
  opt.settings = estimator_settings;
  if (q.seed) opt.seed = *q.seed;
  if (q.max_iterations) opt.max_iterations = *q.max_iterations;
  if (q.max_evaluations) opt.max_evaluations = *q.max_evaluations;
  if (q.time_budget_s) opt.time_budget_s = *q.time_budget_s;
  if (q.function_tolerance) opt.function_tolerance = *q.function_tolerance;
  if (q.parameter_tolerance) opt.parameter_tolerance = *q.parameter_tolerance;
  try {
    est.CheckOptions(opt);
  } catch (const InputError& e) {
    const std::vector<std::string> keys = model.SettingKeys();
    if (keys.empty()) throw;
    throw InputError(fmt::format("{} (model '{}' settings: {})", e.what(), model.Name(), fmt::join(keys, ", ")));
  }
  return opt;
}

}  // namespace

Calibration Calibrate(const CalibrationRequest& q, Reporter& reporter) {
  const ResolvedModel resolved =
      ResolveModel(q.model, q.mode, q.settings, q.intensity_nT, q.array.Given(), q.names, "calibrate", reporter);
  const CalibrationModel& model = *resolved.model;
  const bool gradiometer = model.UsesGradiometer(), theta = model.ParametersAreTheta();
  const Mode mode = resolved.mode;
  CheckModelIntensity(q, mode);  // before a mode that streams its rows
  const std::string bounds = q.bounds.empty() ? "none" : q.bounds;
  if (!theta) model.BoundsPreset(bounds);  // InputError for a preset the model lacks
  const BoundsChoice bounds_choice = BoundsChoiceFromString(bounds);
  auto est = DefaultRegistry().Create(q.estimator);
  const Gradiometer grad = gradiometer ? q.array.Load() : Gradiometer::Trirectangular(1.0);
  const PriorInput prior = ReadPrior(q, model, grad);
  // Estimators that need only the seed's sufficient statistics read a recording file
  // chunk by chunk on every core (memory independent of its length); every other path
  // reads it whole.
  const bool streaming = theta && est->Info().statistics_only && !resolved.estimator_settings.values().count("ridge") &&
                         !q.recording.in_memory && q.recording.map.empty() && !prior.prior &&
                         !q.recording.skip_bad_rows && IsStreamableRecording(q.recording.path);
  Rows rows;
  ReadRows(q, model, mode, grad, streaming, reporter, rows);
  const EstimatorOptions opt = CheckedOptions(q, model, *est, bounds_choice, resolved.estimator_settings);
  CheckSigma(q);
  const Plan plan{q,      model, mode, *est, opt, bounds, prior.prior ? &*prior.prior : nullptr, prior.sigma_nT,
                  prior.sigma_source, reporter};
  const Recording* whole = rows.opened->whole;
  if (q.intensity_from_wmm) whole = &rows.with_intensity.emplace(WithModelIntensity(q, mode, *whole));
  Calibration out;
  if (!gradiometer) {
    out = SolveOwnRowsModel(plan, *whole, rows.first, rows.count);
  } else if (!theta) {
    out = SolveGradiometerModel(plan, *whole, grad, rows.first, rows.count);
  } else {
    const CalibrationProblem problem =
        streaming ? CalibrationProblem(*rows.streamed, grad, mode, rows.opened->header().has_gref)
                  : CalibrationProblem(*whole, grad, mode, rows.first, rows.count);
    out = SolveTheta(plan, problem, grad);
    out.file.first = static_cast<long long>(rows.first);
  }
  for (const auto& p : model.Parameters()) out.parameter_names.push_back(p.name);
  return out;
}

Eigen::MatrixXd ParameterCovariance(const CoefficientsFile& c) {
  if (!c.has_uncertainty) return {};
  return ModelOf(c)->ParametersAreTheta() ? Eigen::MatrixXd(c.covariance) : c.parameter_covariance;
}

Eigen::VectorXd ParameterValues(const CoefficientsFile& c) {
  return ModelOf(c)->ParametersAreTheta() ? Eigen::VectorXd(c.coefficients.ToTheta()) : c.parameters;
}

}  // namespace gradcomp
