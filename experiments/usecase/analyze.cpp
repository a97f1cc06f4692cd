#include "experiments/usecase/analyze.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <functional>

#include "experiments/run/analysis.hpp"
#include "experiments/run/model_analysis.hpp"
#include "experiments/usecase/prior_input.hpp"

namespace gradcomp {

namespace {

template <class Report>
Analysis Both(const Report& r) {
  return {ToText(r), ToJson(r)};
}

// The seed's coefficients need only sums over the rows: a recording file is read chunk
// by chunk on every core, twice with gref_* (the achievable compensation applies the fit
// of the first pass).
Analysis AnalyzeStreamed(const AnalysisRequest& q, const ReadOptions& read, const Gradiometer& grad, Mode mode,
                         double tol, Reporter& reporter) {
  std::optional<RecordingStream> opened(std::in_place, q.recording.path, read);
  const Recording header = opened->header();
  const std::size_t lo = static_cast<std::size_t>(std::max(0LL, q.first.value_or(0)));
  const std::size_t hi = q.samples && *q.samples > 0 ? lo + static_cast<std::size_t>(*q.samples) : lo;
  const RowPass pass = [&](const std::function<void(std::size_t, const Recording&)>& consume) {
    if (!opened) opened.emplace(q.recording.path, read);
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
  const auto [first, count] = SelectRows(rows, q.first, q.samples, q.names);
  WarnFieldUnits(FieldLevelsOf(sums.stats), q.recording.Name(), reporter);
  return Both(AnalyzeSums(sums, header.source, pass, static_cast<std::size_t>(first), grad, q.sigma_nT, tol));
}

}  // namespace

Analysis Analyze(const AnalysisRequest& q, Reporter& reporter) {
  const OptionNames& n = q.names;
  const ResolvedModel resolved = ResolveModel(q.model, q.mode, q.settings, q.intensity_nT, q.array.Given(), n,
                                              "analyze", reporter, /*with_estimator=*/false);
  const CalibrationModel& model = *resolved.model;
  const Mode mode = resolved.mode;
  CheckModelIntensity(q, mode);  // before a mode that streams its rows
  CheckSigma(q);
  const double tol = q.rank_tol.value_or(1e-7);
  if (!(tol > 0 && tol < 1))
    throw InputError(fmt::format("{}: expected a number in (0, 1)", n.rank_tol));
  const bool gradiometer = model.UsesGradiometer();
  const Gradiometer grad = gradiometer ? q.array.Load() : Gradiometer::Trirectangular(1.0);
  const PriorInput prior = ReadPrior(q, model, grad);
  const std::optional<double> sigma = prior.prior ? std::optional<double>(prior.sigma_nT) : q.sigma_nT;
  ReadOptions read;
  read.min_sensors = model.SensorsNeeded();
  // Besides the model's columns: gref_* and gtrue_* (the achievable compensation and
  // the model-error bias) and the attitude (its range is reported).
  read.columns = model.RecordingColumns(mode) | kColumnsGref | kColumnsGtrue | kColumnsAttitude;
  read.skip_bad_rows = q.recording.skip_bad_rows;
  const bool coefficients = model.ParametersAreTheta() && !prior.prior;
  if (coefficients && !q.recording.in_memory && q.recording.map.empty() && !q.recording.skip_bad_rows &&
      IsStreamableRecording(q.recording.path))
    return AnalyzeStreamed(q, read, grad, mode, tol, reporter);
  const OpenedRecording opened(q.recording, read, false, reporter);
  std::optional<Recording> with_intensity;  // the rows with the model's magnitude
  if (q.intensity_from_wmm) with_intensity.emplace(WithModelIntensity(q, mode, *opened.whole));
  const Recording& all = with_intensity ? *with_intensity : *opened.whole;
  CheckSensors(q, all, model);
  // The same rows calibrate's first/samples would calibrate on.
  const auto [first, count] = SelectRows(all.rows, q.first, q.samples, n);
  const Recording rec = all.Slice(static_cast<std::size_t>(first), static_cast<std::size_t>(count));
  WarnFieldUnits(FieldLevels(rec, 0, rec.rows), q.recording.Name(), reporter);
  // With a prior every model, the coefficients too, goes through the model analysis
  // (the information of its Jacobian plus the prior's).
  if (!coefficients) {
    ModelAnalysisReport r = AnalyzeModel(model, rec, grad, mode, sigma, tol, prior.prior ? &*prior.prior : nullptr);
    if (prior.prior) r.sigma_source = prior.sigma_source;
    return Both(r);
  }
  return Both(Analyze(rec, grad, mode, q.sigma_nT, tol));
}

}  // namespace gradcomp
