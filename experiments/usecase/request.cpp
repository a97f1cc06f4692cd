#include "experiments/usecase/request.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "estimators/sensor_model.hpp"
#include "experiments/config/config.hpp"
#include "experiments/usecase/field.hpp"
#include "model/array_geometry.hpp"
#include "model/io/flight_import.hpp"
#include "model/io/line_reader.hpp"

namespace gradcomp {

OptionNames OptionNames::CommandLine() {
  return {"--array", "--mode", "--first", "--samples", "--sigma", "--prior", "--intensity-nT", "--set", "--rank-tol",
          "--wmm-intensity", "a TOML file with an [array] table (an experiment file works)", "",
          "--lat", "--lon", "--height-km", "--date"};
}

OptionNames OptionNames::Python() {
  return {"array=", "mode=", "first=", "samples=", "sigma_nT", "prior=", "intensity_nT=", "settings=", "rank_tol",
          "the command line's --wmm-intensity",
          "a TOML file with an [array] table or the (4, 3) sensor positions in m (a simulated recording, or a file "
          "with an '# array positions_m' comment, brings its own)",
          "read_recording(path, min_sensors={})",
          "lat=", "lon=", "height_km=", "date="};
}

std::string OptionNames::Spell(const std::string& option, const std::string& value) {
  return option.back() == '=' ? option + value : option + " " + value;
}

std::string OptionNames::Bare(const std::string& option) {
  return option.back() == '=' ? option.substr(0, option.size() - 1) : option;
}

std::string ArrayInput::What(const OptionNames& names) const {
  return path.empty() ? names.array : OptionNames::Spell(names.array, path);
}

Gradiometer ArrayInput::Load() const {
  if (!path.empty()) return LoadArray(path);
  if (positions_m) return Gradiometer::FromPositions(*positions_m);
  throw std::logic_error("ArrayInput::Load: no array given");
}

OpenedRecording::OpenedRecording(const RecordingInput& in, const ReadOptions& ro, bool streaming,
                                 Reporter& reporter) {
  if (in.in_memory) {
    whole = in.in_memory;
  } else if (streaming) {
    stream.emplace(in.path, ro);
  } else {
    read_.emplace(ReadRecording(in.path, ro, in.map));
    whole = &*read_;
    ReportSkippedRows(*whole, in.path, reporter);
  }
}

void ReportSkippedRows(const Recording& rec, const std::string& recording, Reporter& reporter) {
  if (rec.skipped_rows == 0) return;
  const std::size_t more = rec.skipped_rows - rec.skipped.size();
  std::string text = fmt::format("{}: {} bad row(s) skipped (--skip-bad-rows), {} kept:", recording,
                                 rec.skipped_rows, rec.rows);
  for (const auto& m : rec.skipped) text += fmt::format("\n  {}", m);
  if (more > 0) text += fmt::format("\n  ... and {} more", more);
  reporter.Warn(text);
}

void WarnFieldUnits(const RecordingFieldLevels& levels, const std::string& recording, Reporter& reporter) {
  for (const auto& w : FieldLevelWarnings(levels, recording)) reporter.Warn(w);
}

void CheckSigma(const ModelRequest& q) {
  if (q.sigma_nT && !(*q.sigma_nT >= 0 && std::isfinite(*q.sigma_nT)))
    throw InputError(fmt::format("{} {}: expected a finite, non-negative number of nT", q.names.sigma, *q.sigma_nT));
}

RecordingFieldLevels FieldLevelsOf(const ProblemStatistics& st) {
  // Phi's top-left block sums B_1 B_1^T kScaleK^2.
  RecordingFieldLevels levels;
  levels.f_rms_nT = std::nan("");
  if (st.samples > 0)
    levels.sensor1_rms_nT = std::sqrt(st.phi.topLeftCorner<3, 3>().trace() / static_cast<double>(st.samples)) / kScaleK;
  return levels;
}

void CheckSensors(const ModelRequest& q, const Recording& rec, const CalibrationModel& model) {
  if (!q.recording.in_memory || rec.sensors >= model.SensorsNeeded()) return;
  const std::string more = model.SensorsNeeded() > 4 && !q.names.more_sensors.empty()
                               ? " (" + fmt::format(fmt::runtime(q.names.more_sensors), model.SensorsNeeded()) + ")"
                               : std::string();
  throw InputError(fmt::format("{}: has {} vector sensor(s); model '{}' reads {}{}", q.recording.Name(), rec.sensors,
                               model.Name(), model.SensorsNeeded(), more));
}

std::vector<std::string> SplitFields(const std::string& line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = std::min(line.find(',', start), line.size());
    fields.emplace_back(TrimBlanks(std::string_view(line).substr(start, comma - start)));
    if (comma >= line.size()) break;
    start = comma + 1;
  }
  return fields;
}

RowRange SelectRows(std::size_t rows, std::optional<long long> first_arg, std::optional<long long> samples,
                    const OptionNames& names) {
  const auto spelled = [](const std::string& option, long long v) { return OptionNames::Spell(option, std::to_string(v)); };
  const long long first = first_arg.value_or(0);
  if (first < 0 || static_cast<std::size_t>(first) >= rows)
    throw InputError(fmt::format("{}: expected a row index from 0 to {}", spelled(names.first, first), rows - 1));
  const long long available = static_cast<long long>(rows) - first;
  const long long count = samples.value_or(available);
  if (count < 1 || count > available)
    throw InputError(fmt::format("{}: expected 1 to {} rows", spelled(names.samples, count), available));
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

ResolvedModel ResolveModel(const std::string& name, const std::string& mode_text, const Settings& settings,
                           std::optional<double> intensity_nT, bool array_given, const OptionNames& names,
                           const char* command, Reporter& reporter, bool with_estimator) {
  // The scalar and integrated modes calibrate the sensors' own models (ModelForMode).
  const CalibrationModel& base =
      mode_text.empty() ? ModelByName(name) : ModelForMode(ModelByName(name), ModeFromString(mode_text));
  // The model's own keys configure the model, the rest go to the estimator.
  Settings model_settings;
  ResolvedModel out;
  if (intensity_nT) {
    const std::vector<std::string> keys = base.SettingKeys();
    if (std::find(keys.begin(), keys.end(), "intensity_nT") == keys.end())
      throw InputError(fmt::format("{}: model '{}' takes no field magnitude (only the scalar and integrated modes, "
                                   "{} scalar or integrated, with their model 'sensors' do)",
                                   names.intensity, base.Name(), names.mode));
    model_settings.Set("intensity_nT", fmt::format("{}", *intensity_nT));
  }
  if (with_estimator) {
    base.SplitSettings(settings, &model_settings, &out.estimator_settings);
  } else {
    for (const auto& [key, value] : settings.values()) model_settings.Set(key, value);
  }
  out.model = base.Configure(model_settings);
  const CalibrationModel& model = *out.model;
  const bool mode_given = !mode_text.empty();
  if (model.UsesGradiometer()) {
    if (!array_given)
      throw InputError(fmt::format("{}: {} is required for model '{}' (it reads the gradiometer's four sensors: {}); "
                                   "only models without a gradiometer (tolles-lawson, array-coefficients) need none",
                                   command, names.array, model.Name(), names.array_forms));
    if (!mode_given)
      throw InputError(fmt::format("{}: {} is required for model '{}' (it reads the gradiometer's four sensors); "
                                   "only models without a gradiometer (tolles-lawson, array-coefficients) need none",
                                   command, names.mode, model.Name()));
  } else if (model.CarriesArray() && (array_given || mode_given)) {
    throw InputError(fmt::format("{}: model '{}' takes its array and mode as settings: {} layout=NAME (with "
                                 "baseline_m, centre, axis, sensors) and {} mode=constraint|reference",
                                 mode_given ? names.mode : names.array, model.Name(), names.settings,
                                 names.settings));
  } else if (array_given || mode_given) {
    reporter.Warn(fmt::format("model '{}' uses no array and no mode: {} ignored", model.Name(),
                              array_given && mode_given ? names.array + " and " + names.mode
                              : array_given             ? names.array
                                                        : names.mode));
  }
  out.mode = model.UsesGradiometer() ? ModeFromString(mode_text) : Mode::kReference;
  return out;
}

void CheckModelIntensity(const ModelRequest& q, Mode mode) {
  if (!q.intensity_from_wmm) return;
  const std::string& option = q.names.wmm_intensity;
  if (mode != Mode::kScalar && mode != Mode::kIntegrated)
    throw InputError(fmt::format("{} applies to the scalar and integrated modes (their field magnitude), not {}",
                                 option, ToString(mode)));
  if (q.intensity_nT)
    throw InputError(fmt::format("{} and {}: give one magnitude (the model's per row, or a constant)", option,
                                 q.names.intensity));
  if (q.recording.in_memory || q.recording.path.empty() || !q.recording.map.empty() || q.recording.skip_bad_rows)
    throw InputError(fmt::format("{} reads the lat, lon, height_km and date columns of a recording file under "
                                 "gradcomp's names, row for row: not with a mapping, skipped rows or rows in memory",
                                 option));
}

Recording WithModelIntensity(const ModelRequest& q, Mode mode, const Recording& rec) {
  CheckModelIntensity(q, mode);
  FieldRequest f;
  f.positions = q.recording.path;
  f.names = q.names;
  const FieldTable t = FieldAlong(FieldModel(f), f);
  if (t.rows != rec.rows)
    throw InputError(fmt::format("{}: {} rows of positions for {} rows of readings", q.recording.Name(), t.rows,
                                 rec.rows));
  const auto it = std::find(t.names.begin(), t.names.end(), "f_nT");
  if (it == t.names.end()) throw std::logic_error("the field table has no f_nT");
  const std::vector<double>& f_nT = t.columns[static_cast<std::size_t>(it - t.names.begin())];
  Recording out = rec;
  SetIntensityPerRow(out, f_nT);
  return out;
}

}  // namespace gradcomp
