#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>

#include "estimators/calibration_model.hpp"
#include "estimators/sensor_model.hpp"
#include "estimators/lls.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/prior.hpp"
#include "estimators/registry.hpp"
#include "estimators/uncertainty.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "experiments/results/output_guard.hpp"
#include "experiments/cli/commands.hpp"
#include "experiments/config/config.hpp"
#include "model/flight_import.hpp"
#include "model/hdf5_recording.hpp"
#include "model/recording.hpp"
#include "model/recording_stream.hpp"

namespace gradcomp::cli {

namespace {
struct CalibrateArgs {
  std::string recording, array, mode, estimator, bounds = "none", out, model = "coefficients", map, prior;
  std::optional<std::string> seed;
  std::optional<long long> max_iterations, max_evaluations, samples, first;
  std::optional<double> time_budget_s, sigma, intensity_nT, function_tolerance, parameter_tolerance;
  std::vector<std::string> settings;
  bool skip_bad_rows = false;
};

// Fewest samples that give the 4x4 Gram matrix full rank (both modes).
constexpr long long kMinSamples = 4;

}  // namespace

// calibrate for a model other than the coefficients (calibrate_model.cpp).
int RunModelCalibration(const CalibrationModel& model, Mode mode, const Recording& rec, const Gradiometer& grad,
                        const std::string& recording, const std::string& estimator, const std::string& bounds,
                        const std::string& out, std::optional<double> sigma, Estimator& est, std::size_t first,
                        std::size_t count, EstimatorOptions opt, const GaussianPrior* prior);
// calibrate for a model with its own rows, no array and no mode (tolles-lawson).
int RunScalarModelCalibration(const CalibrationModel& model, const Recording& rec, const std::string& recording,
                              const std::string& estimator, const std::string& bounds, const std::string& out,
                              Estimator& est, std::size_t first, std::size_t count, EstimatorOptions opt);

RowRange SelectRows(std::size_t rows, std::optional<long long> first_arg, std::optional<long long> samples) {
  const long long first = first_arg.value_or(0);
  if (first < 0 || static_cast<std::size_t>(first) >= rows)
    throw InputError(fmt::format("--first {}: expected a row index from 0 to {}", first, rows - 1));
  const long long available = static_cast<long long>(rows) - first;
  const long long count = samples.value_or(available);
  if (count < 1 || count > available)
    throw InputError(fmt::format("--samples {}: expected 1 to {} rows", count, available));
  return {first, count};
}

void RefuseArrayMismatch(const NamedArray& a, const NamedArray& b) {
  constexpr double kTolerance_m = 1e-6;
  const double d = ArrayDistance(a.positions_m, b.positions_m);
  if (d > kTolerance_m)
    throw InputError(fmt::format("array mismatch: {} has sensors at {} m, {} at {} m (a sensor {:.6g} m apart); "
                                 "coefficients apply only to the array they were calibrated on",
                                 a.what, FormatArray(a.positions_m), b.what, FormatArray(b.positions_m), d));
}


void RefuseRecordedArrayMismatch(const Recording& header, const std::string& recording, const NamedArray& other) {
  if (!header.has_array) return;
  const std::string what = "the recording " + recording + " ('# array positions_m' comment)";
  const std::optional<std::array<Vec3, 4>> four = FourSensorArray(header);
  if (!four)
    throw InputError(fmt::format("array mismatch: {} has {} sensors at {} m, {} the four at {} m; the seed's models "
                                 "read four sensors (an array of N: --model array-coefficients)",
                                 what, header.array_positions_m.size(), FormatArray(header.array_positions_m),
                                 other.what, FormatArray(other.positions_m)));
  RefuseArrayMismatch(other, {what, *four});
}

void WarnFieldUnits(const RecordingFieldLevels& levels, const std::string& recording) {
  for (const auto& w : FieldLevelWarnings(levels, recording)) fmt::print(stderr, "gradcomp: warning: {}\n", w);
}

RecordingFieldLevels FieldLevelsOf(const ProblemStatistics& st) {
  // The RMS of |B_1| from the statistics: Phi's top-left block sums B_1 B_1^T kScaleK^2.
  RecordingFieldLevels levels;
  levels.f_rms_nT = std::nan("");
  if (st.samples > 0)
    levels.sensor1_rms_nT = std::sqrt(st.phi.topLeftCorner<3, 3>().trace() / static_cast<double>(st.samples)) / kScaleK;
  return levels;
}

void WarnFieldUnits(const Recording& rec, std::size_t first, std::size_t count, const std::string& recording) {
  WarnFieldUnits(FieldLevels(rec, first, count), recording);
}

OpenedRecording::OpenedRecording(const std::string& path, const ReadOptions& ro, const std::string& map,
                                 bool streaming) {
  if (streaming) {
    stream.emplace(path, ro);
  } else {
    whole.emplace(ReadRecording(path, ro, map));
    ReportSkippedRows(*whole, path);
  }
}

void ReportSkippedRows(const Recording& rec, const std::string& recording) {
  if (rec.skipped_rows == 0) return;
  const std::size_t more = rec.skipped_rows - rec.skipped.size();
  fmt::print(stderr, "gradcomp: warning: {}: {} bad row(s) skipped (--skip-bad-rows), {} kept:\n", recording,
             rec.skipped_rows, rec.rows);
  for (const auto& m : rec.skipped) fmt::print(stderr, "  {}\n", m);
  if (more > 0) fmt::print(stderr, "  ... and {} more\n", more);
}

Settings ParseSettings(const std::vector<std::string>& kv) {
  Settings s;
  for (const auto& item : kv) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      throw InputError(fmt::format("--set '{}': expected KEY=VALUE", item));
    s.Set(item.substr(0, eq), item.substr(eq + 1));
  }
  return s;
}

void CheckArrayAndModeFlags(const CalibrationModel& model, const std::string& array, const std::string& mode,
                            const char* command) {
  if (model.UsesGradiometer()) {
    for (const auto& [flag, value] : {std::pair<const char*, const std::string*>{"--array", &array},
                                      std::pair<const char*, const std::string*>{"--mode", &mode}})
      if (value->empty())
        throw InputError(fmt::format("{}: {} is required for model '{}' (it reads the gradiometer's four sensors); "
                                     "only models without a gradiometer (tolles-lawson, array-coefficients) need none",
                                     command, flag, model.Name()));
  } else if (model.CarriesArray() && (!array.empty() || !mode.empty())) {
    throw InputError(fmt::format("{}: model '{}' takes its array and mode as settings: --set layout=NAME (with "
                                 "baseline_m, centre, axis, sensors) and --set mode=constraint|reference",
                                 !mode.empty() ? "--mode" : "--array", model.Name()));
  } else if (!array.empty() || !mode.empty()) {
    fmt::print(stderr, "gradcomp: warning: model '{}' uses no array and no mode: {} ignored\n", model.Name(),
               !array.empty() && !mode.empty() ? "--array and --mode" : !array.empty() ? "--array" : "--mode");
  }
}

Runner AddCalibrate(CLI::App& app) {
  auto a = std::make_shared<CalibrateArgs>();
  CLI::App* sub = app.add_subcommand("calibrate", "Estimate the compensation coefficients k, b from a recording");
  sub->add_option("recording", a->recording, "Recording (CSV or HDF5)")->required();
  sub->add_option("--map", a->map,
                  "Column mapping of a flight-data file (a built-in name or a mapping TOML file; see import)");
  sub->add_option("--array", a->array,
                  "TOML file with an [array] table (an experiment file works); required unless the model uses no "
                  "array (tolles-lawson)");
  sub->add_option("--mode", a->mode,
                  "constraint (seed eq. 19-21), reference (gref_* or zero), scalar (the field's magnitude: "
                  "f1_nT..f4_nT, f_nT or --intensity-nT, and vector matching) or integrated (the magnitude and the "
                  "seed's eq. 19-20 on the corrected fields); the last two calibrate the sensors' own models; "
                  "required unless the model uses no gradiometer (tolles-lawson)");
  sub->add_option("--intensity-nT", a->intensity_nT,
                  "Scalar and integrated modes: the field's magnitude (nT) of a quiet area, for recordings without "
                  "f_nT or f1_nT..f4_nT");
  sub->add_option("--estimator", a->estimator, "Estimator name (see `gradcomp estimators`)")->required();
  sub->add_option("--bounds", a->bounds,
                  "none (default) or paper (the seed's eq. 21 box 0<=k<=0.01, 0<=b<=10 nT; coefficients model only); the "
                  "bounds used (none for estimators that ignore bounds, box for those that need one) are printed and "
                  "recorded")
      ->capture_default_str();
  sub->add_option("--model", a->model, "Calibration model (see `gradcomp models`)")->capture_default_str();
  sub->add_option("--out", a->out, "Coefficients JSON to write")->required();
  sub->add_option("--seed", a->seed, "Seed of stochastic estimators, 0 to 2^64 - 1 (default 1)");
  sub->add_option("--max-iterations", a->max_iterations, "Iteration/generation limit (0: estimator default)");
  sub->add_option("--max-evaluations", a->max_evaluations, "Evaluation limit (0: estimator default)");
  sub->add_option("--time-budget", a->time_budget_s, "Time budget of the solve in seconds (default 60)");
  sub->add_option("--function-tolerance", a->function_tolerance,
                  "Relative change of F that stops a local solve (default 1e-14; experiment key function_tolerance)");
  sub->add_option("--parameter-tolerance", a->parameter_tolerance,
                  "Relative change of the parameters that stops a local solve (default 1e-12; experiment key "
                  "parameter_tolerance)");
  sub->add_option("--first", a->first, "First row used (0-based, default 0)");
  sub->add_option("--samples", a->samples, "Number of rows used (default: all from --first)");
  sub->add_flag("--skip-bad-rows", a->skip_bad_rows, kSkipBadRowsHelp);
  sub->add_option("--set", a->settings,
                  "Estimator or model setting KEY=VALUE (repeatable; the model's keys, e.g. tolles-lawson's terms, "
                  "go to the model, the rest to the estimator)");
  sub->add_option("--sigma", a->sigma,
                  "Sensor noise sigma (nT) for the coefficient uncertainty (default: estimated from the residuals; "
                  "with --prior: the prior's sigma_nT)");
  sub->add_option("--prior", a->prior,
                  "Coefficients JSON of an earlier calibration (same model and array, with its uncertainty): the "
                  "maximum a-posteriori estimate combining it with this recording (the data's noise sigma weighs "
                  "them: --sigma, else the prior's)");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    std::vector<NamedPath> inputs = {{"the recording", a->recording}};
    if (!a->array.empty()) inputs.push_back({"--array", a->array});
    if (!a->prior.empty()) inputs.push_back({"--prior", a->prior});
    RefuseOverwrite({"--out", a->out}, inputs);
    // The scalar and integrated modes calibrate the sensors' own models (ModelForMode).
    const CalibrationModel& base_model =
        a->mode.empty() ? ModelByName(a->model) : ModelForMode(ModelByName(a->model), ModeFromString(a->mode));
    // --set: the model's own keys configure the model, the rest go to the estimator.
    Settings model_settings, estimator_settings;
    if (a->intensity_nT) {
      const std::vector<std::string> keys = base_model.SettingKeys();
      if (std::find(keys.begin(), keys.end(), "intensity_nT") == keys.end())
        throw InputError(fmt::format("--intensity-nT: model '{}' takes no field magnitude (only the scalar and "
                                     "integrated modes, --mode scalar or integrated, with their model 'sensors' do)",
                                     base_model.Name()));
      model_settings.Set("intensity_nT", fmt::format("{}", *a->intensity_nT));
    }
    base_model.SplitSettings(ParseSettings(a->settings), &model_settings, &estimator_settings);
    const std::shared_ptr<const CalibrationModel> configured = base_model.Configure(model_settings);
    const CalibrationModel& model = *configured;
    const bool gradiometer = model.UsesGradiometer();
    CheckArrayAndModeFlags(model, a->array, a->mode, "calibrate");
    const Mode mode = gradiometer ? ModeFromString(a->mode) : Mode::kReference;
    if (model.Name() != "coefficients" && sub->count("--bounds") == 0) a->bounds = "none";
    if (model.Name() != "coefficients") model.BoundsPreset(a->bounds);  // InputError for an unsupported preset
    const BoundsChoice bounds_choice = BoundsChoiceFromString(a->bounds);
    const EstimatorRegistry& reg = DefaultRegistry();
    auto est = reg.Create(a->estimator);
    const Gradiometer grad = gradiometer ? LoadArray(a->array) : Gradiometer::Trirectangular(1.0);
    // --prior: checked (model, array, its uncertainty) before the recording is read.
    std::optional<GaussianPrior> prior;
    std::string prior_sigma_source;
    double prior_sigma_nT = 0;
    if (!a->prior.empty()) {
      if (!gradiometer)
        throw InputError(fmt::format("--prior: model '{}' writes no uncertainty of its parameters, so it takes no "
                                     "prior; a prior is for the gradiometer's models",
                                     model.Name()));
      prior = LoadPrior(a->prior, model, "--array " + a->array, grad.positions_m());
      prior_sigma_nT = PriorSigma(*prior, a->sigma, &prior_sigma_source);
    }
    ReadOptions read;
    read.min_sensors = model.SensorsNeeded();
    read.columns = model.RecordingColumns(mode);  // the columns it does not read are ignored
    read.skip_bad_rows = a->skip_bad_rows;
    // The closed-form estimators of the coefficients need only the sufficient
    // statistics: the recording is then read chunk by chunk on every core (memory
    // independent of its length); every other path reads it whole.
    const bool streaming = model.Name() == "coefficients" && (a->estimator == "lls" || a->estimator == "gls") &&
                           estimator_settings.values().count("ridge") == 0 && a->map.empty() && a->prior.empty() &&
                           !a->skip_bad_rows && IsStreamableRecording(a->recording);
    OpenedRecording opened(a->recording, read, a->map, streaming);
    std::optional<RecordingStream>& stream = opened.stream;
    std::optional<Recording>& whole = opened.whole;
    const Recording& header = opened.header();
    if (gradiometer) RefuseRecordedArrayMismatch(header, a->recording, {"--array " + a->array, grad.positions_m()});
    std::optional<ProblemStatistics> streamed;
    std::size_t rows = streaming ? 0 : whole->rows;
    if (streaming) {
      // Chunks aligned to --first, summed per chunk and added in chunk order: the
      // statistics of CalibrationProblem(rec, ...) to the last bit, on any thread count.
      const std::size_t lo = static_cast<std::size_t>(std::max(0LL, a->first.value_or(0)));
      const std::size_t hi = a->samples && *a->samples > 0 ? lo + static_cast<std::size_t>(*a->samples) : lo;
      const bool use_gref = mode == Mode::kReference && header.has_gref;
      streamed = StreamStatistics(*stream, grad.a(), use_gref, lo, hi - lo, 0, kStatisticsBlockRows, &rows);
    }
    const auto [first, count] = SelectRows(rows, a->first, a->samples);
    if (gradiometer && count < kMinSamples)
      throw InputError(fmt::format("{}: {} sample(s) given; {} mode needs at least {} samples (4 unknowns per "
                                   "coefficient group: phi = [B1', 1])",
                                   a->recording, count, ToString(mode), kMinSamples));
    if (streaming) {
      WarnFieldUnits(FieldLevelsOf(*streamed), a->recording);
    } else {
      WarnFieldUnits(*whole, static_cast<std::size_t>(first), static_cast<std::size_t>(count), a->recording);
    }
    if (gradiometer && mode == Mode::kReference && !header.has_gref)
      fmt::print(stderr,
                 "gradcomp: warning: {} has no gref_* columns: reference mode assumes a zero reference "
                 "tensor (a magnetically quiet area)\n",
                 a->recording);
    EstimatorOptions opt;
    opt.bounds = BoundsOf(bounds_choice);
    opt.settings = estimator_settings;
    if (a->seed) opt.seed = ParseSeed(*a->seed, "--seed");
    if (a->max_iterations) opt.max_iterations = *a->max_iterations;
    if (a->max_evaluations) opt.max_evaluations = *a->max_evaluations;
    if (a->time_budget_s) opt.time_budget_s = *a->time_budget_s;
    if (a->function_tolerance) opt.function_tolerance = *a->function_tolerance;
    if (a->parameter_tolerance) opt.parameter_tolerance = *a->parameter_tolerance;
    try {
      est->CheckOptions(opt);  // every setting typed and checked before solving
    } catch (const InputError& e) {
      const std::vector<std::string> keys = model.SettingKeys();
      if (keys.empty()) throw;
      throw InputError(fmt::format("{} (model '{}' settings: {})", e.what(), model.Name(), fmt::join(keys, ", ")));
    }
    if (!gradiometer && a->sigma)
      fmt::print(stderr, "gradcomp: warning: model '{}' writes no coefficient uncertainty: --sigma ignored\n",
                 model.Name());
    if (!gradiometer)
      return RunScalarModelCalibration(model, *whole, a->recording, a->estimator, a->bounds, a->out, *est,
                                       static_cast<std::size_t>(first), static_cast<std::size_t>(count), opt);
    if (model.Name() != "coefficients")
      return RunModelCalibration(model, mode, *whole, grad, a->recording, a->estimator, a->bounds, a->out, a->sigma, *est,
                                 static_cast<std::size_t>(first), static_cast<std::size_t>(count), opt,
                                 prior ? &*prior : nullptr);
    const CalibrationProblem problem =
        streaming ? CalibrationProblem(*streamed, grad, mode, header.has_gref)
                  : CalibrationProblem(*whole, grad, mode, static_cast<std::size_t>(first), static_cast<std::size_t>(count));
    if (a->sigma && !(*a->sigma >= 0)) throw InputError("--sigma: expected a non-negative number of nT");
    // With a prior: the MAP estimate on the model problem with the prior attached, its
    // rank and the posterior's bound (estimators/prior.hpp, model_uncertainty.hpp).
    ModelProblem map_problem(problem);
    if (prior) AttachPrior(map_problem, *prior, prior_sigma_nT);
    const EstimatorSummary sum = prior ? est->Solve(map_problem, opt) : est->Solve(problem, opt);
    const Eigen::VectorXd map_x = map_problem.ToInternal(sum.parameters);
    const int rank = prior ? AnalyzeModelIdentifiability(map_problem, map_x).rank : SolveLeastSquaresMinNorm(problem).rank;

    CoefficientsFile c;
    c.positions_m = grad.positions_m();
    c.coefficients = Coefficients::FromTheta(sum.theta);
    c.mode = ToString(mode);
    c.estimator = a->estimator;
    c.status = ToString(sum.status);
    c.message = sum.message;
    c.bounds = BoundsUsed(est->Info(), ToString(bounds_choice));
    c.source = a->recording;
    c.first = first;
    c.samples = count;
    c.objective = sum.objective;
    c.rank = rank;
    c.iterations = sum.iterations;
    c.evaluations = sum.evaluations;
    c.solve_time_s = sum.solve_time_s;
    // Uncertainty of the identifiable combinations for white sensor noise.
    if (prior) {
      c.sigma_nT = prior_sigma_nT;
      c.sigma_source = prior_sigma_source;
      c.has_uncertainty = true;
      c.covariance = ModelCramerRaoBound(map_problem, map_x, c.sigma_nT).covariance;
      c.prior_source = a->prior;
      c.prior_rank = map_problem.prior()->rank();
    } else {
      c.sigma_nT = a->sigma ? *a->sigma : EstimateSigma(problem, sum.theta, rank);
      c.sigma_source = a->sigma ? "given (--sigma)" : "estimated from the residuals of these coefficients";
      if (std::isfinite(c.sigma_nT)) {
        c.has_uncertainty = true;
        c.covariance = CramerRaoBound(problem, c.sigma_nT).covariance_theta;
      }
    }
    if (!sum.IsUsable()) {
      fmt::print(stderr, "gradcomp: estimator {} failed: {}\n", a->estimator, sum.BriefReport());
      return 1;
    }
    WriteCoefficients(a->out, c);
    fmt::print("{} {}: {} samples, rank {} of 36{}, F = {:.6g}, {} iterations, {:.3g} s, {}, bounds {}\n", a->estimator,
               ToString(mode), count, rank,
               prior ? fmt::format(" with the prior (data alone {}; sigma {:g} nT, {})",
                                   SolveLeastSquaresMinNorm(problem).rank, c.sigma_nT, c.sigma_source)
                     : std::string(),
               sum.objective, sum.iterations, sum.solve_time_s, ToString(sum.status), c.bounds);
    return 0;
  };
}

}  // namespace gradcomp::cli
