#include <fmt/format.h>
#include <optional>

#include "estimators/sensor_model.hpp"
#include "experiments/run/analysis.hpp"
#include "experiments/run/model_analysis.hpp"
#include "estimators/prior.hpp"
#include "model/flight_import.hpp"
#include "model/recording_stream.hpp"
#include "experiments/cli/commands.hpp"
#include "experiments/usecase/prior_input.hpp"
#include "experiments/config/config.hpp"

namespace gradcomp::cli {

namespace {
struct AnalyzeArgs {
  std::string recording, array, mode, model = "coefficients", map, prior;
  std::vector<std::string> settings;
  bool json = false, skip_bad_rows = false;
  std::optional<double> sigma, rank_tol, intensity_nT;
  std::optional<long long> first, samples;
};
}  // namespace

Runner AddAnalyze(CLI::App& app) {
  auto a = std::make_shared<AnalyzeArgs>();
  CLI::App* sub = app.add_subcommand(
      "analyze", "What a recording lets a mode identify: rank, singular values, unobservable directions, "
                 "excitation, achievable compensation, Cramer-Rao bound");
  sub->add_option("recording", a->recording, "Recording (CSV or HDF5)")->required();
  sub->add_flag("--skip-bad-rows", a->skip_bad_rows, kSkipBadRowsHelp);
  sub->add_option("--map", a->map,
                  "Column mapping of a flight-data file (a built-in name or a mapping TOML file; see import)");
  sub->add_option("--array", a->array,
                  "TOML file with an [array] table (required for the gradiometer's models; array-coefficients takes "
                  "its array as settings)");
  sub->add_option("--mode", a->mode,
                  "constraint, reference, scalar or integrated (the last two: the sensors' own models); required "
                  "as --array is");
  sub->add_option("--intensity-nT", a->intensity_nT,
                  "Scalar and integrated modes: the field's magnitude (nT) of a quiet area, for recordings without "
                  "f_nT or f1_nT..f4_nT");
  sub->add_option("--model", a->model, "Calibration model (see `gradcomp models`)")->capture_default_str();
  sub->add_option("--set", a->settings,
                  "KEY=VALUE, repeatable: a setting of the model (gradcomp models lists them), e.g. --set layout=cube "
                  "--set mode=reference for array-coefficients");
  sub->add_flag("--json", a->json, "Print JSON instead of text");
  sub->add_option("--first", a->first, "First row analysed (0-based, default 0), as calibrate --first");
  sub->add_option("--samples", a->samples, "Number of rows analysed (default: all from --first), as calibrate");
  sub->add_option("--sigma", a->sigma, "Sensor noise sigma in nT (default: estimated from the lls residuals; with --prior: the prior's sigma_nT)");
  sub->add_option("--rank-tol", a->rank_tol, "Relative singular-value tolerance of the rank (default 1e-7)");
  sub->add_option("--prior", a->prior,
                  "Coefficients JSON of an earlier calibration (same model and array, with its uncertainty): rank, "
                  "estimate (MAP) and bound with its information added (sigma: --sigma, else the prior's)");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    const OptionNames names = OptionNames::CommandLine();
    const ResolvedModel resolved = ResolveModel(a->model, a->mode, ParseSettings(a->settings), a->intensity_nT,
                                                !a->array.empty(), names, "analyze", Console(),
                                                /*with_estimator=*/false);
    const CalibrationModel& model = *resolved.model;
    const Mode mode = resolved.mode;
    if (a->sigma && !(*a->sigma >= 0)) throw InputError("--sigma: expected a non-negative number of nT");
    const double tol = a->rank_tol.value_or(1e-7);
    if (!(tol > 0 && tol < 1)) throw InputError("--rank-tol: expected a number in (0, 1)");
    const bool gradiometer = model.UsesGradiometer();
    const Gradiometer grad = gradiometer ? LoadArray(a->array) : Gradiometer::Trirectangular(1.0);
    std::optional<GaussianPrior> prior;
    std::optional<double> sigma = a->sigma;
    std::string sigma_source;
    if (!a->prior.empty()) {
      if (!gradiometer)
        throw InputError(fmt::format("--prior: model '{}' writes no uncertainty of its parameters, so it takes no "
                                     "prior; a prior is for the gradiometer's models",
                                     model.Name()));
      prior = LoadPrior(a->prior, model, "--array " + a->array, grad.positions_m(), names);
      sigma = PriorSigma(*prior, a->sigma, &sigma_source, names);
    }
    ReadOptions read;
    read.min_sensors = model.SensorsNeeded();
    // Besides the model's columns: gref_* and gtrue_* (the achievable compensation and
    // the model-error bias) and the attitude (its range is reported).
    read.columns = model.RecordingColumns(mode) | kColumnsGref | kColumnsGtrue | kColumnsAttitude;
    read.skip_bad_rows = a->skip_bad_rows;
    // The coefficients model needs only sums over the rows: the recording is then read
    // chunk by chunk on every core, twice with gref_* (the achievable compensation
    // applies the fit of the first pass); every other path reads it whole.
    const bool coefficients = model.ParametersAreTheta() && !prior;
    if (coefficients && a->map.empty() && !a->skip_bad_rows && IsStreamableRecording(a->recording)) {
      std::optional<RecordingStream> opened(std::in_place, a->recording, read);
      const Recording header = opened->header();
      const std::size_t lo = static_cast<std::size_t>(std::max(0LL, a->first.value_or(0)));
      const std::size_t hi = a->samples && *a->samples > 0 ? lo + static_cast<std::size_t>(*a->samples) : lo;
      const RowPass pass = [&](const std::function<void(std::size_t, const Recording&)>& consume) {
        if (!opened) opened.emplace(a->recording, read);
        StreamOptions so;
        so.chunk_rows = kStatisticsBlockRows;
        so.align_row = lo;
        const std::size_t n =
            opened->ForEachChunk(so, [&](std::size_t, std::size_t row0, const Recording& rows) { consume(row0, rows); });
        opened.reset();
        return n;
      };
      std::size_t rows = 0;
      const AnalysisSums sums = SumForAnalysis(pass, grad, mode, header.has_gref, header.has_attitude, lo, hi - lo, &rows);
      const auto [first, count] = SelectRows(rows, a->first, a->samples, names);
      WarnFieldUnits(FieldLevelsOf(sums.stats), a->recording, Console());
      const AnalysisReport r = AnalyzeSums(sums, header.source, pass, static_cast<std::size_t>(first), grad, a->sigma, tol);
      fmt::print("{}", a->json ? ToJson(r) : ToText(r));
      return 0;
    }
    const Recording all = ReadRecording(a->recording, read, a->map);
    ReportSkippedRows(all, a->recording, Console());
    // The same rows calibrate --first/--samples would calibrate on.
    const auto [first, count] = SelectRows(all.rows, a->first, a->samples, names);
    const Recording rec = all.Slice(static_cast<std::size_t>(first), static_cast<std::size_t>(count));
    WarnFieldUnits(FieldLevels(rec, 0, rec.rows), a->recording, Console());
    // With a prior every model, the coefficients too, goes through the model analysis
    // (the information of its Jacobian plus the prior's).
    if (!coefficients) {
      ModelAnalysisReport r = AnalyzeModel(model, rec, grad, mode, sigma, tol, prior ? &*prior : nullptr);
      if (prior) r.sigma_source = sigma_source;
      fmt::print("{}", a->json ? ToJson(r) : ToText(r));
      return 0;
    }
    const AnalysisReport r = Analyze(rec, grad, mode, a->sigma, tol);
    fmt::print("{}", a->json ? ToJson(r) : ToText(r));
    return 0;
  };
}

}  // namespace gradcomp::cli
