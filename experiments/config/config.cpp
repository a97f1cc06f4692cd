#include "experiments/config/config.hpp"

#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <algorithm>
#include <charconv>

#include "estimators/estimator.hpp"
#include "estimators/sensor_model.hpp"
#include "estimators/array_model.hpp"
#include "experiments/config/array_tables.hpp"
#include "experiments/config/toml_reader.hpp"
#include "model/io/flight_import.hpp"
#include "model/plausibility.hpp"

namespace gradcomp {

const char* ToString(BoundsChoice b) { return b == BoundsChoice::kPaper ? "paper" : "none"; }

BoundsChoice BoundsChoiceFromString(const std::string& s) {
  if (s == "paper") return BoundsChoice::kPaper;
  if (s == "none") return BoundsChoice::kNone;
  throw InputError(fmt::format("bounds '{}': expected paper or none", s));
}

Bounds BoundsOf(BoundsChoice b) { return b == BoundsChoice::kPaper ? Bounds::Paper() : Bounds::None(); }

namespace {

// CheckPlausible at key of r (file, line and key in the message): a warning appended
// to `warnings`, or an InputError for an impossible value.
void CheckValue(const TomlReader& r, const std::string& key, Quantity q, double value,
                std::vector<std::string>& warnings) {
  std::string w = CheckPlausible(q, value, r.Where(key));
  if (!w.empty() && std::find(warnings.begin(), warnings.end(), w) == warnings.end()) warnings.push_back(std::move(w));
}

std::array<Vec3, 4> ArrayPositions(TomlReader& r, std::vector<std::string>* warnings = nullptr) {
  const bool has_positions = r.Has("positions_m"), has_layout = r.Has("layout");
  if (has_positions == has_layout)
    throw InputError(fmt::format("{}: [array] needs exactly one of positions_m = [[x,y,z] x4] or "
                                 "layout = \"trirectangular\" with baseline_m",
                                 r.file()));
  std::array<Vec3, 4> p;
  if (has_positions) {
    auto v = r.Vectors3("positions_m", 4);
    for (int i = 0; i < 4; ++i) p[i] = (*v)[i];
    for (const auto& q : p)
      if (q.cwiseAbs().maxCoeff() > 100) r.Fail("positions_m", "sensor positions within 100 m of the body origin");
  } else {
    const std::string layout = *r.String("layout");
    if (layout != "trirectangular")
      r.Fail("layout", "\"trirectangular\" here (four sensors; in an experiment file any other layout rides a hull "
                       "of [[source]] tables)");
    const auto d = r.Number("baseline_m");
    if (!d) throw InputError(fmt::format("{}: missing key {} (m)", r.file(), r.Path("baseline_m")));
    if (!(*d > 0) || *d > 100) r.Fail("baseline_m", "a positive number of metres, at most 100");
    p = {Vec3::Zero(), Vec3(*d, 0, 0), Vec3(0, *d, 0), Vec3(0, 0, *d)};
  }
  r.RejectUnknown();
  if (warnings) {
    const std::string key = has_positions ? "positions_m" : "baseline_m";
    for (int i = 1; i < 4; ++i) {
      const double baseline_m = (p[i] - p[0]).norm();
      // Coincident sensors are refused as a singular array (Gradiometer::FromPositions).
      if (baseline_m > 0) {
        CheckValue(r, key, Quantity::kBaseline_m, baseline_m, *warnings);
        if (has_layout) break;  // one baseline for all three
      }
    }
  }
  return p;
}

Gradiometer CheckedGradiometer(const std::array<Vec3, 4>& p, const std::string& where) {
  try {
    return Gradiometer::FromPositions(p);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", where, e.what()));
  }
}

Vehicle ParseVehicle(TomlReader& r, std::vector<std::string>& warnings) {
  Vehicle v;
  auto preset = r.String("preset");
  const bool has_k = r.Has("K"), has_bh = r.Has("Bh_nT");
  if (preset && (has_k || has_bh))
    throw InputError(fmt::format("{}: [vehicle] has both preset and K/Bh_nT; give either preset = \"lv2013\" or "
                                 "K and Bh_nT",
                                 r.Where("preset")));
  if (preset) {
    try {
      v = VehiclePreset(*preset);
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", r.Where("preset"), e.what()));
    }
  } else if (!has_k || !has_bh) {
    throw InputError(fmt::format("{}: [vehicle] needs preset = \"lv2013\" or both K (4 symmetric "
                                 "3x3 matrices) and Bh_nT (4 vectors of 3)",
                                 r.file()));
  }
  if (auto k = r.Matrices3("K", 4))
    for (int i = 0; i < 4; ++i) v.K[i] = (*k)[i];
  if (auto bh = r.Vectors3("Bh_nT", 4))
    for (int i = 0; i < 4; ++i) v.Bh_nT[i] = (*bh)[i];
  if (auto e = r.Matrices3("E_s", 4))  // eddy currents (s), off by default
    for (int i = 0; i < 4; ++i) v.E_s[i] = (*e)[i];
  try {
    v.Validate("vehicle");
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", r.Where("K"), e.what()));
  }
  // Physically plausible (model/plausibility.hpp): the largest entry of each sensor's.
  const std::string key_k = has_k ? "K" : "preset", key_bh = has_bh ? "Bh_nT" : "preset";
  for (int i = 0; i < 4; ++i) {
    CheckValue(r, key_k, Quantity::kInducedCoefficient, v.K[i].cwiseAbs().maxCoeff(), warnings);
    CheckValue(r, key_bh, Quantity::kPermanentField_nT, v.Bh_nT[i].norm(), warnings);
    CheckValue(r, "E_s", Quantity::kEddyTime_s, v.E_s[i].cwiseAbs().maxCoeff(), warnings);
  }
  return v;
}

// Which trajectory kinds a knob of [trajectory] applies to (model/trajectory.hpp).
enum KindMask : unsigned { kRandomAttitude = 1, kManeuver = 2, kSurvey = 4, kSmooth = 8, kAllKinds = 15 };
struct TrajectoryKnob {
  const char* key;
  unsigned kinds;
};
constexpr TrajectoryKnob kTrajectoryKnobs[] = {
    {"rate_hz", kAllKinds},
    {"center_m", kRandomAttitude | kManeuver | kSmooth},
    {"spread_m", kRandomAttitude},
    {"roll_amplitude_deg", kManeuver | kSmooth},
    {"pitch_amplitude_deg", kManeuver | kSmooth},
    {"yaw_amplitude_deg", kManeuver | kSmooth},
    {"period_s", kManeuver | kSmooth},
    {"cycles", kManeuver},
    {"max_rate_deg_s", kSmooth},
    {"heading_deg", kSurvey | kSmooth},
    {"speed_mps", kManeuver | kSurvey | kSmooth},
    {"line_length_m", kSurvey},
    {"line_spacing_m", kSurvey},
    {"lines", kSurvey},
    {"offset_m", kSurvey},
    {"depth_m", kSurvey},
    {"alternate", kSurvey},
};

unsigned MaskOf(TrajectoryKind k) {
  switch (k) {
    case TrajectoryKind::kRandomAttitude: return kRandomAttitude;
    case TrajectoryKind::kManeuver: return kManeuver;
    case TrajectoryKind::kSurvey: return kSurvey;
    case TrajectoryKind::kSmooth: return kSmooth;
  }
  return 0;
}

// The kinds a knob applies to, for messages: "maneuver, smooth".
std::string KindsText(unsigned kinds) {
  std::vector<std::string> names;
  for (TrajectoryKind k : {TrajectoryKind::kRandomAttitude, TrajectoryKind::kManeuver, TrajectoryKind::kSurvey,
                           TrajectoryKind::kSmooth})
    if (kinds & MaskOf(k)) names.push_back(ToString(k));
  return fmt::format("{}", fmt::join(names, ", "));
}

// [scalar_magnetometer]: the vehicle's Tolles-Lawson interference on a scalar
// magnetometer beside sensor 1 (Vehicle::ScalarMagnetometer) and its noise.
Vehicle::ScalarMagnetometer ParseScalarMagnetometer(TomlReader& r, double& sigma_nT) {
  Vehicle::ScalarMagnetometer m;
  m.design.terms = {TlTerm::kPermanent, TlTerm::kInduced5, TlTerm::kEddy8};  // Tolles and Lawson's 16
  if (auto t = r.String("terms")) {
    try {
      m.design.terms = ParseTlTerms(*t);
    } catch (const InputError& e) {
      r.Fail("terms", e.what());
    }
  }
  m.design.bt_scale_nT = r.Number("bt_scale_nT", m.design.bt_scale_nT);
  if (!(m.design.bt_scale_nT > 0) || m.design.bt_scale_nT > 1e7) r.Fail("bt_scale_nT", "a scale above 0 and at most 1e7 nT");
  const std::vector<std::string> names = TlColumnNames(m.design.terms);
  const std::string expected = fmt::format("{} coefficients (nT), one per design column of the terms: {}",
                                           names.size(), fmt::join(names, ", "));
  const auto c = r.Numbers("coefficients_nT");
  if (!c || c->size() != names.size()) r.Fail("coefficients_nT", expected);
  for (double v : *c)
    if (!(std::fabs(v) <= 1e6)) r.Fail("coefficients_nT", "coefficients within 1e6 nT");
  m.coefficients_nT = *c;
  sigma_nT = r.Number("sigma_nT", 0.0);
  if (!(sigma_nT >= 0) || sigma_nT > 1e6) r.Fail("sigma_nT", "a non-negative number of nT, at most 1e6");
  r.RejectUnknown();
  return m;
}

// [sensors]: each fluxgate's errors (model/sensor_errors.hpp), 4 x 3 per key.
SensorErrorSet ParseSensorErrors(TomlReader& r) {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  SensorErrorSet e;
  const auto read = [&](const char* key, double unit, Vec3 SensorErrors::*field) {
    if (auto v = r.Vectors3(key, 4))
      for (std::size_t i = 0; i < 4; ++i) e[i].*field = (*v)[i] * unit;
  };
  read("scale", 1.0, &SensorErrors::scale);
  read("nonorthogonality_deg", kDeg, &SensorErrors::nonorthogonality_rad);
  read("misalignment_deg", kDeg, &SensorErrors::misalignment_rad);
  read("offset_nT", 1.0, &SensorErrors::offset_nT);
  r.RejectUnknown();
  for (std::size_t i = 0; i < 4; ++i) {
    try {
      e[i].Validate(fmt::format("sensor {}", i + 1));
    } catch (const InputError& err) {
      throw InputError(fmt::format("{}: [sensors]: {}", r.file(), err.what()));
    }
  }
  return e;
}

// [calibration.model_settings]: KEY = VALUE for the model (numbers and booleans as
// their text; strings as they are).
Settings ModelSettings(const toml::table& t, const std::string& file) {
  Settings s;
  for (const auto& [k, v] : t) {
    const std::string key(k.str());
    if (auto str = v.value<std::string>(); v.is_string()) s.Set(key, *str);
    else if (v.is_integer()) s.Set(key, fmt::format("{}", *v.value<long long>()));
    else if (v.is_floating_point()) s.Set(key, fmt::format("{}", *v.value<double>()));
    else if (v.is_boolean()) s.Set(key, *v.value<bool>() ? "true" : "false");
    else
      throw InputError(fmt::format("{}:{}: calibration.model_settings.{}: expected a string, number or boolean",
                                   file, v.source().begin.line, key));
  }
  return s;
}

RecordingSourceConfig ParseRecordingSource(TomlReader& r, const std::string& experiment_file) {
  RecordingSourceConfig src;
  const auto f = r.String("file");
  if (!f || f->empty()) r.Fail("file", "the path of a flight-data file (relative to the experiment file)");
  const std::filesystem::path p(*f);
  src.file = p.is_absolute() ? p.string() : (std::filesystem::path(experiment_file).parent_path() / p).string();
  src.map = r.String("map").value_or("");
  src.train_fraction = r.Number("train_fraction", src.train_fraction);
  if (!(src.train_fraction > 0 && src.train_fraction < 1))
    r.Fail("train_fraction", "the fraction of the rows to calibrate on, between 0 and 1 (exclusive)");
  r.RejectUnknown();
  try {
    src.data = std::make_shared<const Recording>(ReadMappedRecording(src.file, src.map));
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", r.Where("file"), e.what()));
  }
  return src;
}

int PositiveCount(TomlReader& r, const char* key, int fallback, int minimum) {
  auto v = r.Integer(key);
  if (!v) return fallback;
  if (*v < minimum || *v > 100000000)
    r.Fail(key, fmt::format("an integer from {} to 100000000, got {}", minimum, *v));
  return static_cast<int>(*v);
}

// [prior] (config.hpp PriorConfig).
PriorConfig ParsePrior(TomlReader& r) {
  PriorConfig p;
  p.samples = PositiveCount(r, "samples", p.samples, 1);
  // The name is checked against the registry with the estimators' names
  // (estimator_specs.cpp), which the experiment's parser does not link.
  if (auto e = r.String("estimator")) p.estimator = *e;
  if (auto v = r.Vectors3("hard_iron_drift_nT", 4)) {
    for (std::size_t i = 0; i < 4; ++i) {
      if (!((*v)[i].cwiseAbs().maxCoeff() <= 1e6)) r.Fail("hard_iron_drift_nT", "drifts within 1e6 nT");
      p.hard_iron_drift_nT[i] = (*v)[i];
    }
  }
  r.RejectUnknown();
  return p;
}

}  // namespace

// swept_kinds: the kinds a [sweep] of trajectory.kind gives (KindMask), 0 without one:
// a knob must apply to the kind or to one of them.
TrajectoryConfig ParseTrajectory(TomlReader& r, unsigned swept_kinds) {
  TrajectoryConfig c;
  if (auto kind = r.String("kind")) {
    try {
      c.kind = TrajectoryKindFromString(*kind);
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", r.Where("kind"), e.what()));
    }
  }
  // A knob of another kind is an error, not silently ignored.
  const unsigned kinds = MaskOf(c.kind) | swept_kinds;
  for (const auto& knob : kTrajectoryKnobs)
    if (r.Has(knob.key) && !(knob.kinds & kinds))
      throw InputError(fmt::format("{}: does not apply to kind = \"{}\"{} (only to {}); remove it or change the kind",
                                   r.Where(knob.key), ToString(c.kind),
                                   swept_kinds ? fmt::format(" nor to the kinds of the sweep ({})", KindsText(swept_kinds))
                                               : "",
                                   KindsText(knob.kinds)));
  // The numeric knobs of every kind (ranges checked by TrajectoryConfig::Validate).
  static constexpr std::pair<const char*, double TrajectoryConfig::*> kNumbers[] = {
      {"rate_hz", &TrajectoryConfig::rate_hz},
      {"spread_m", &TrajectoryConfig::spread_m},
      {"roll_amplitude_deg", &TrajectoryConfig::roll_amplitude_deg},
      {"pitch_amplitude_deg", &TrajectoryConfig::pitch_amplitude_deg},
      {"yaw_amplitude_deg", &TrajectoryConfig::yaw_amplitude_deg},
      {"period_s", &TrajectoryConfig::period_s},
      {"max_rate_deg_s", &TrajectoryConfig::max_rate_deg_s},
      {"heading_deg", &TrajectoryConfig::heading_deg},
      {"speed_mps", &TrajectoryConfig::speed_mps},
      {"line_length_m", &TrajectoryConfig::line_length_m},
      {"line_spacing_m", &TrajectoryConfig::line_spacing_m},
      {"offset_m", &TrajectoryConfig::offset_m},
      {"depth_m", &TrajectoryConfig::depth_m}};
  for (const auto& [key, field] : kNumbers) c.*field = r.Number(key, c.*field);
  static constexpr std::pair<const char*, int TrajectoryConfig::*> kCounts[] = {
      {"cycles", &TrajectoryConfig::cycles}, {"lines", &TrajectoryConfig::lines}};
  for (const auto& [key, field] : kCounts) {
    if (auto v = r.Integer(key)) {
      if (*v < 1 || *v > 1000000) r.Fail(key, "an integer from 1 to 1000000");
      c.*field = static_cast<int>(*v);
    }
  }
  if (auto v = r.Vector3("center_m")) c.center_m = *v;
  if (auto b = r.Bool("alternate")) c.alternate = *b;
  r.RejectUnknown();
  try {
    c.Validate("trajectory.");
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", r.file(), e.what()));
  }
  return c;
}

EstimatorsConfig ParseEstimators(const toml::table& est, TomlReader& r) {
  EstimatorsConfig out;
  if (auto names = r.Strings("names")) out.names = *names;
  for (const auto& [k, v] : est) {
    const std::string key(k.str());
    if (key == "names") continue;
    r.MarkUsed(key);
    const toml::table* opts = v.as_table();
    if (!opts) r.Fail(key, "a table of options for estimator '" + key + "'");
    out.options[key] = *opts;
  }
  return out;
}

EarthField ParseBackground(TomlReader& r, std::vector<std::string>& warnings) {
  EarthField e;
  const std::string model = r.String("model").value_or("constant");
  if (model == "wmm") {
    // The World Magnetic Model along the track (model/geographic_field.hpp): the origin
    // and date; the constant field's keys are the model's values there.
    for (const char* k : {"intensity_nT", "inclination_deg", "declination_deg"})
      if (r.Has(k)) r.Fail(k, "no value with model = \"wmm\" (the model gives the field)");
    GeographicTrack track;
    for (const char* k : {"latitude_deg", "longitude_deg", "date"})
      if (!r.Has(k)) r.Fail(k, "a number: model = \"wmm\" needs latitude_deg, longitude_deg and date (decimal year)");
    track.origin.latitude_deg = r.Number("latitude_deg", 0.0);
    track.origin.longitude_deg = r.Number("longitude_deg", 0.0);
    track.origin.height_km = r.Number("height_km", 0.0);
    track.origin.decimal_year = r.Number("date", 0.0);
    try {
      track.Validate("background");
    } catch (const InputError& err) {
      throw InputError(fmt::format("{}: {}", r.Where("latitude_deg"), err.what()));
    }
    const FieldElements at = MagneticModel::Builtin().Evaluate(track.origin);
    e.intensity_nT = at.f_nT, e.inclination_deg = at.inclination_deg, e.declination_deg = at.declination_deg;
    e.wmm = track;
    r.RejectUnknown();
    return e;
  }
  if (model != "constant") r.Fail("model", "\"constant\" (the default) or \"wmm\" (the World Magnetic Model)");
  for (const char* k : {"latitude_deg", "longitude_deg", "height_km", "date"})
    if (r.Has(k)) r.Fail(k, "no value unless model = \"wmm\"");
  e.intensity_nT = r.Number("intensity_nT", e.intensity_nT);
  if (!(e.intensity_nT >= 0) || e.intensity_nT > 1e6) r.Fail("intensity_nT", "a field intensity from 0 to 1e6 nT");
  CheckValue(r, "intensity_nT", Quantity::kEarthField_nT, e.intensity_nT, warnings);
  e.inclination_deg = r.Number("inclination_deg", e.inclination_deg);
  if (std::fabs(e.inclination_deg) > 90) r.Fail("inclination_deg", "an angle from -90 to 90 degrees");
  e.declination_deg = r.Number("declination_deg", e.declination_deg);
  r.RejectUnknown();
  return e;
}

std::vector<Dipole> ParseTargets(const toml::array& targets, const std::string& file,
                                 std::vector<std::string>& warnings) {
  std::vector<Dipole> out;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const toml::table* t = targets[i].as_table();
    const std::string prefix = fmt::format("target[{}]", i);
    if (!t) throw InputError(fmt::format("{}: {}: expected a table [[target]]", file, prefix));
    TomlReader r(*t, file, prefix);
    Dipole d;
    auto pos = r.Vector3("position_m");
    auto mom = r.Vector3("moment_Am2");
    if (!pos || !mom) {
      r.RejectUnknown();  // a mistyped key first: "did you mean"
      throw InputError(fmt::format("{}: {}: needs position_m = [x, y, z] (m) and moment_Am2 = "
                                   "[mx, my, mz] (A m^2)",
                                   file, prefix));
    }
    if (pos->cwiseAbs().maxCoeff() > 1e6) r.Fail("position_m", "coordinates within 1e6 m");
    if (mom->cwiseAbs().maxCoeff() > 1e12) r.Fail("moment_Am2", "components within 1e12 A m^2");
    d.position_m = *pos;
    d.moment_Am2 = *mom;
    CheckValue(r, "moment_Am2", Quantity::kMoment_Am2, mom->norm(), warnings);
    r.RejectUnknown();
    out.push_back(d);
  }
  return out;
}


std::uint64_t ParseSeed(std::string_view text, const std::string& what) {
  std::uint64_t v = 0;
  const char* const end = text.data() + text.size();
  const bool digits = !text.empty() && std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  const auto res = digits ? std::from_chars(text.data(), end, v) : std::from_chars_result{text.data(), std::errc::invalid_argument};
  if (res.ec == std::errc::result_out_of_range)
    throw InputError(fmt::format("{} {}: out of range: a seed is an integer from 0 to 18446744073709551615 (2^64 - 1)",
                                 what, text));
  if (res.ec != std::errc() || res.ptr != end)
    throw InputError(fmt::format("{} '{}': expected a seed, an integer from 0 to 18446744073709551615 (2^64 - 1)", what,
                                 text));
  return v;
}

// A model that carries its array (array-coefficients) runs on the simulated vehicle when
// that array is the experiment's: four sensors, the same baselines p_i - p_1 (the
// trials' mode list sets its mode). InputError naming the key otherwise.
void CheckCarriedArray(TomlReader& r, const CalibrationModel& model, const std::array<Vec3, 4>& positions_m,
                       const std::vector<TrialMode>& modes) {
  const ArrayGeometry& g = dynamic_cast<const ArrayCoefficientsModel&>(model).geometry();
  for (const TrialMode& m : modes)
    if (m.prior || (m.mode != Mode::kConstraint && m.mode != Mode::kReference))
      r.Fail("mode", fmt::format("\"constraint\" or \"reference\" for model '{}' (its per-baseline modes), not \"{}\"",
                                 model.Name(), ToString(m)));
  const std::string key = r.Has("model_settings") ? "model_settings" : "model";
  if (r.Has("model_settings") && r.Table("model_settings")->contains("mode"))
    r.Fail("model_settings", "no mode here: the trials' modes come from calibration.mode (constraint, reference)");
  if (g.sensors() != 4)
    r.Fail(key, fmt::format("model '{}' of the {} array of {} sensors; the experiment simulates the four-sensor "
                            "vehicle of [vehicle] (arrays of N sensors: gradcomp arrays --experiment STUDY.toml, "
                            "experiments/arrays.toml)",
                            model.Name(), g.layout_name(), g.sensors()));
  if (const double worst = g.BaselineMismatch_m(std::vector<Vec3>(positions_m.begin(), positions_m.end()));
      worst > 1e-9)
    r.Fail(key, fmt::format("model '{}' of the {} array has its sensors at {} m, the experiment's [array] at {} m "
                            "(baselines differ by up to {:.3g} m); set its layout and baseline_m to the experiment's "
                            "array",
                            model.Name(), g.layout_name(),
                            FormatArray(g.positions_m()),
                            FormatArray(positions_m), worst));
}

namespace {

// What a vehicle of [[source]] tables replaces or does not simulate.
constexpr std::pair<const char*, const char*> kNotWithHull[] = {
    {"vehicle", "the hull's sources are the vehicle; remove [vehicle]"},
    {"recording", "the trials simulate the hull's array; remove one of them"},
    {"sensors", "its arrays are simulated with ideal sensors"},
    {"scalar_magnetometer", "its arrays are simulated without one"},
    {"prior", "its modes (constraint, reference) take no prior"},
    {"hard_iron_drift", "its sources' permanent moments do not change during a trial"},
};

// [array] (a layout preset or N positions) placed at array_centre_m, and the hull's
// sources clear of every sensor.
HullArrayConfig ParseHullArray(TomlReader& r, TomlReader& top, const toml::array& sources) {
  HullArrayConfig h;
  h.options = ParseArrayOptions(r);
  try {
    h.geometry = ArrayGeometry::Build(h.options);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: [array]: {}", r.file(), e.what()));
  }
  if (auto c = top.Vector3("array_centre_m")) {
    if (c->cwiseAbs().maxCoeff() > kMaxArrayExtent_m) top.Fail("array_centre_m", "coordinates within 100 m");
    h.array_centre_m = *c;
  }
  h.positions_m = PlaceArray(h.geometry, h.array_centre_m);
  h.vehicle = ParseHullSources(sources, r.file());
  h.vehicle.Validate(fmt::format("{}: [[source]]", r.file()), h.positions_m);
  return h;
}

// With [[source]] the model is array-coefficients of the experiment's [array], in each
// trial's mode: calibration.model may name it, nothing else, and it takes no settings.
void CheckHullModel(TomlReader& r, const CalibrationModel& model, const std::vector<TrialMode>& modes) {
  if (r.Has("model") && !model.CarriesArray())
    r.Fail("model", fmt::format("\"{}\" with [[source]] (the per-baseline coefficients of its [array]), not \"{}\"",
                                ArrayCoefficients().Name(), model.Name()));
  if (r.Has("model_settings"))
    r.Fail("model_settings", "no settings with [[source]]: the array is the experiment's [array], the mode each "
                             "trial's calibration.mode");
  for (const TrialMode& m : modes)
    if (m.prior || (m.mode != Mode::kConstraint && m.mode != Mode::kReference))
      r.Fail("mode", fmt::format("\"constraint\" or \"reference\" with [[source]] (the per-baseline modes), not \"{}\"",
                                 ToString(m)));
}

void UseHullModel(ExperimentConfig& cfg) {
  cfg.calibration.configured_model = std::make_shared<ArrayCoefficientsModel>(cfg.hull->geometry, Mode::kConstraint);
  cfg.calibration.model = cfg.calibration.configured_model.get();
  cfg.calibration.bounds = BoundsChoice::kNone;
}

}  // namespace

Gradiometer ParseArray(const toml::table& t, const std::string& file, const std::string& prefix) {
  TomlReader r(t, file, prefix);
  return CheckedGradiometer(ArrayPositions(r), fmt::format("{}: [{}]", file, prefix));
}

Gradiometer LoadArray(const std::string& path) {
  const toml::table t = ParseTomlFile(path);
  const toml::table* a = t["array"].as_table();
  if (!a) throw InputError(fmt::format("{}: no [array] table; expected positions_m or layout", path));
  return ParseArray(*a, path, "array");
}

ExperimentConfig ParseExperiment(const toml::table& table, const std::string& file, bool sweep_point) {
  ExperimentConfig cfg;
  cfg.file = file;
  cfg.raw = table;
  TomlReader top(table, file, "");
  if (auto v = top.String("name")) {
    if (v->empty()) top.Fail("name", "a non-empty name");
    cfg.name = *v;
  }
  // A TOML integer stops at 2^63 - 1: larger seeds are written as a string of digits.
  if (const toml::node* n = table.get("seed"); n && n->is_string()) {
    const std::string text = *top.String("seed");
    try {
      cfg.seed = ParseSeed(text, "seed");
    } catch (const InputError&) {
      top.Fail("seed", fmt::format("an integer from 0 to 2^64 - 1 (a string of decimal digits), got \"{}\"", text));
    }
  } else if (auto v = top.Integer("seed")) {
    if (*v < 0)
      top.Fail("seed", "an integer from 0 to 2^64 - 1 (above 2^63 - 1 as a string: seed = \"18446744073709551615\")");
    cfg.seed = static_cast<std::uint64_t>(*v);
  }
  cfg.repetitions = PositiveCount(top, "repetitions", cfg.repetitions, 1);
  if (auto v = top.Number("time_budget_s")) {
    if (!(*v > 0)) top.Fail("time_budget_s", "a positive number of seconds");
    cfg.time_budget_s = *v;
  }

  if (const toml::table* rt = top.Table("recording")) {
    TomlReader r(*rt, file, "recording");
    cfg.recording = ParseRecordingSource(r, file);
    // What the simulator would use does not apply to data from a file.
    for (const char* t : {"vehicle", "background", "target", "trajectory", "noise", "sensors",
                          "scalar_magnetometer", "localisation", "hard_iron_drift"})
      if (table.contains(t))
        throw InputError(fmt::format("{}: [{}] does not apply with [recording] (the data come from {}); remove it",
                                     file, t, cfg.recording->file));
  }

  const toml::array* sources = top.Array("source");
  if (sources)
    for (const auto& [t, why] : kNotWithHull)
      if (table.contains(t)) throw InputError(fmt::format("{}: [{}] does not apply with [[source]]: {}", file, t, why));
  const toml::table* array = top.Table("array");
  if (!array && !cfg.recording) throw InputError(fmt::format("{}: missing required table [array]", file));
  if (array && sources) {
    TomlReader r(*array, file, "array");
    cfg.hull = ParseHullArray(r, top, *sources);
    cfg.scenario.positions_m = Gradiometer::Trirectangular(1.0).positions_m();  // unused: cfg.hull has the array
  } else if (array) {
    TomlReader r(*array, file, "array");
    cfg.scenario.positions_m = ArrayPositions(r, &cfg.warnings);
    CheckedGradiometer(cfg.scenario.positions_m, fmt::format("{}: [array]", file));
  } else {
    cfg.scenario.positions_m = Gradiometer::Trirectangular(1.0).positions_m();  // unused: no gradiometer model
  }

  const toml::table* vehicle = top.Table("vehicle");
  if (!vehicle && !cfg.recording && !cfg.hull) throw InputError(fmt::format("{}: missing required table [vehicle]", file));
  if (vehicle) {
    TomlReader r(*vehicle, file, "vehicle");
    cfg.scenario.vehicle = ParseVehicle(r, cfg.warnings);
    if (auto d = r.String("induced_driver")) {
      if (*d == "reference_total") cfg.scenario.induced_driver = InducedDriver::kReferenceTotal;
      else if (*d == "earth") cfg.scenario.induced_driver = InducedDriver::kEarthOnly;
      else r.Fail("induced_driver", "\"reference_total\" (seed eq. 13) or \"earth\"");
    }
    r.RejectUnknown();
  }

  if (const toml::table* bg = top.Table("background")) {
    TomlReader r(*bg, file, "background");
    cfg.scenario.background = ParseBackground(r, cfg.warnings);
    if (cfg.scenario.background.wmm && cfg.hull)
      r.Fail("model", "\"constant\" with [[source]] (a hull's arrays are simulated in one constant field)");
  }
  if (const toml::array* targets = top.Array("target")) cfg.scenario.targets = ParseTargets(*targets, file, cfg.warnings);

  if (const toml::table* tr = top.Table("trajectory")) {
    TomlReader r(*tr, file, "trajectory");
    unsigned swept_kinds = 0;
    if (const toml::table* sw = top.Table("sweep"))
      if (const toml::array* kinds = (*sw)["trajectory.kind"].as_array())
        for (const auto& k : *kinds) {
          const auto name = k.value<std::string>();
          if (!name) continue;
          try {
            swept_kinds |= MaskOf(TrajectoryKindFromString(*name));
          } catch (const InputError&) {
            // An unknown kind is the sweep's error, named when its point is read.
          }
        }
    cfg.scenario.trajectory = ParseTrajectory(r, sweep_point ? kAllKinds : swept_kinds);
  }

  if (const toml::table* nz = top.Table("noise")) {
    TomlReader r(*nz, file, "noise");
    cfg.scenario.noise.sigma_nT = r.Number("sigma_nT", 0.0);
    if (!(cfg.scenario.noise.sigma_nT >= 0) || cfg.scenario.noise.sigma_nT > 1e6)
      r.Fail("sigma_nT", "a non-negative number of nT, at most 1e6");
    CheckValue(r, "sigma_nT", Quantity::kSensorNoise_nT, cfg.scenario.noise.sigma_nT, cfg.warnings);
    if (cfg.hull && r.Has("bias_nT"))
      r.Fail("bias_nT", "no biases with [[source]] (its arrays are simulated with white noise sigma_nT only)");
    if (auto b = r.Vectors3("bias_nT", 4)) {
      std::array<Vec3, 4> bias;
      for (int i = 0; i < 4; ++i) bias[i] = (*b)[i];
      for (const auto& q : bias)
        if (q.cwiseAbs().maxCoeff() > 1e6) r.Fail("bias_nT", "biases within 1e6 nT");
      cfg.scenario.noise.bias_nT = bias;
    }
    r.RejectUnknown();
  }

  if (const toml::table* se = top.Table("sensors")) {
    TomlReader r(*se, file, "sensors");
    cfg.scenario.vehicle.sensor_errors = ParseSensorErrors(r);
  }

  if (const toml::table* hd = top.Table("hard_iron_drift")) {
    TomlReader r(*hd, file, "hard_iron_drift");
    HardIronDrift d;
    d.start_s = r.Number("start_s", 0.0);
    if (auto v = r.Vectors3("rate_nT_per_s", 4)) std::copy(v->begin(), v->end(), d.rate_nT_per_s.begin());
    const bool has_step = r.Has("step_nT");
    if (auto v = r.Vectors3("step_nT", 4)) std::copy(v->begin(), v->end(), d.step_nT.begin());
    if (auto t = r.Number("step_s")) {
      if (!has_step) r.Fail("step_s", "step_nT beside it (the step of each sensor's permanent field)");
      d.step_s = *t;
    } else if (has_step) {
      r.Fail("step_nT", "step_s beside it (when the step happens, s)");
    }
    try {
      d.Validate("hard_iron_drift");
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", file, e.what()));
    }
    r.RejectUnknown();
    cfg.scenario.vehicle.hard_iron_drift = d;
  }

  if (const toml::table* sm = top.Table("scalar_magnetometer")) {
    TomlReader r(*sm, file, "scalar_magnetometer");
    cfg.scenario.vehicle.scalar = ParseScalarMagnetometer(r, cfg.scenario.noise.f_sigma_nT);
    CheckValue(r, "sigma_nT", Quantity::kSensorNoise_nT, cfg.scenario.noise.f_sigma_nT, cfg.warnings);
  }

  if (const toml::table* cal = top.Table("calibration")) {
    TomlReader r(*cal, file, "calibration");
    if (auto m = r.Strings("mode")) {
      if (m->empty())
        r.Fail("mode", "\"constraint\", \"reference\", \"scalar\", \"integrated\" (each also with \"+prior\") "
                       "or a list of them");
      cfg.calibration.modes.clear();
      for (const auto& s : *m) {
        try {
          cfg.calibration.modes.push_back(TrialModeFromString(s));
        } catch (const InputError& e) {
          r.Fail("mode", e.what());
        }
      }
    }
    cfg.calibration.samples = PositiveCount(r, "samples", cfg.calibration.samples, 1);
    cfg.calibration.test_samples = PositiveCount(r, "test_samples", cfg.calibration.test_samples, 0);
    if (auto name = r.String("model")) {
      try {
        cfg.calibration.model = &ModelByName(*name);
      } catch (const InputError& e) {
        r.Fail("model", e.what());
      }
    }
    if (const toml::table* ms = r.Table("model_settings")) {
      try {
        cfg.calibration.configured_model = cfg.calibration.model->Configure(ModelSettings(*ms, file));
      } catch (const InputError& e) {
        r.Fail("model_settings", e.what());
      }
      cfg.calibration.model = cfg.calibration.configured_model.get();
    }
    if (cfg.hull) {
      CheckHullModel(r, *cfg.calibration.model, cfg.calibration.modes);
      UseHullModel(cfg);
    }
    const CalibrationModel& model = *cfg.calibration.model;
    if (model.CarriesArray() && !cfg.hull)
      CheckCarriedArray(r, model, cfg.scenario.positions_m, cfg.calibration.modes);
    if (!model.UsesGradiometer() && !model.CarriesArray()) {
      // A scalar-magnetometer model brings its own rows: no modes (rows say reference:
      // it fits to the scalar magnetometer's reading).
      if (r.Has("mode"))
        r.Fail("mode", fmt::format("no mode for model '{}' (it fits the scalar magnetometer f_nT); remove the key",
                                   model.Name()));
      cfg.calibration.modes = {TrialMode{Mode::kReference}};
    }
    if (cfg.recording)
      for (const char* key : {"samples", "test_samples"})
        if (r.Has(key))
          r.Fail(key, "no such key with [recording]: its train_fraction splits the file's rows");
    const bool coefficients = model.ParametersAreTheta();
    if (!coefficients) cfg.calibration.bounds = BoundsChoice::kNone;  // the seed's box is for the 36 k, b
    if (auto b = r.String("bounds")) {
      if (*b != "paper" && *b != "none") r.Fail("bounds", "\"paper\" or \"none\"");
      if (!coefficients && *b == "paper")
        r.Fail("bounds", fmt::format("\"none\" for model '{}' (the seed's bounds are for the coefficients)",
                                     model.Name()));
      cfg.calibration.bounds = BoundsChoiceFromString(*b);
    }
    for (const TrialMode& m : cfg.calibration.modes)
      if (!ModelForMode(model, m.mode).Supports(m.mode))
        r.Fail("mode", fmt::format("a mode model '{}' supports, not \"{}\"", model.Name(), ToString(m)));
    r.RejectUnknown();
  }
  if (cfg.hull && !top.Has("calibration")) UseHullModel(cfg);
  {
    // The data the model needs: a scalar magnetometer's f_nT for a model of one.
    const CalibrationModel& model = *cfg.calibration.model;
    // A model of the tensor (the gradiometer's, or one that carries its array).
    const bool tensor_model = model.UsesGradiometer() || model.CarriesArray();
    if (cfg.recording && tensor_model)
      throw InputError(fmt::format("{}: [recording] needs a model of a scalar magnetometer (calibration.model = "
                                   "\"tolles-lawson\"): a gradiometer model is scored against the simulator's "
                                   "truth, which a file does not hold; model '{}' given",
                                   file, model.Name()));
    if (cfg.recording && !cfg.recording->data->has_f)
      throw InputError(fmt::format("{}: [recording]: {} has no scalar magnetometer column f_nT for model '{}' (map "
                                   "one with f_nT = \"SOURCE\" in the mapping)",
                                   file, cfg.recording->file, model.Name()));
    if (!cfg.recording && !tensor_model && !cfg.scenario.vehicle.scalar)
      throw InputError(fmt::format("{}: calibration.model = \"{}\" fits a scalar magnetometer: add a "
                                   "[scalar_magnetometer] table so that the simulator writes f_nT, or read a "
                                   "file with [recording]",
                                   file, model.Name()));
    if (cfg.recording) {
      const std::size_t rows = cfg.recording->data->rows;
      const auto ncal = static_cast<std::size_t>(std::floor(cfg.recording->train_fraction * static_cast<double>(rows)));
      if (ncal < 1 || ncal >= rows)
        throw InputError(fmt::format("{}: recording.train_fraction = {}: {} of {} rows to calibrate on leaves no "
                                     "calibration or no test rows",
                                     file, cfg.recording->train_fraction, ncal, rows));
      cfg.calibration.samples = static_cast<int>(ncal);
      cfg.calibration.test_samples = static_cast<int>(rows - ncal);
    }
  }

  {
    // [prior]: for the "+prior" modes and only for them.
    const bool wanted = std::any_of(cfg.calibration.modes.begin(), cfg.calibration.modes.end(),
                                    [](const TrialMode& m) { return m.prior; });
    const toml::table* pt = top.Table("prior");
    if (wanted && pt == nullptr)
      throw InputError(fmt::format("{}: calibration.mode has a \"+prior\" mode: add a [prior] table (the quiet-area "
                                   "calibration it updates: samples, estimator, hard_iron_drift_nT)",
                                   file));
    if (pt != nullptr) {
      if (!wanted)
        throw InputError(fmt::format("{}: [prior] is the calibration the \"+prior\" modes update, and "
                                     "calibration.mode has none: add one (e.g. \"constraint+prior\") or remove "
                                     "the table",
                                     file));
      TomlReader r(*pt, file, "prior");
      cfg.prior = ParsePrior(r);
    }
  }

  if (const toml::table* loc = top.Table("localisation")) {
    TomlReader r(*loc, file, "localisation");
    cfg.localisation.enabled = r.Bool("enabled").value_or(true);
    cfg.localisation.window = PositiveCount(r, "window", cfg.localisation.window, 1);
    if (cfg.hull && cfg.localisation.window < 2)
      r.Fail("window", "at least 2 with [[source]] (the fit over a window; 1, the closed form, needs the seed's "
                       "four-sensor tensor)");
    if (auto d = r.Number("target_distance_m")) {
      if (!(*d > 0) || *d > 1e6) r.Fail("target_distance_m", "a distance above 0 and at most 1e6 m");
      if (cfg.scenario.targets.empty()) r.Fail("target_distance_m", "a [[target]] to place (there is none)");
      Vec3& p = cfg.scenario.targets.front().position_m;
      if (p.norm() == 0) r.Fail("target_distance_m", "a first [[target]] away from the origin (its direction)");
      p *= *d / p.norm();
      cfg.localisation.target_distance_m = *d;
    }
    r.RejectUnknown();
  }

  if (const toml::table* est = top.Table("estimators")) {
    TomlReader r(*est, file, "estimators");
    cfg.estimators = ParseEstimators(*est, r);
  }

  if (const toml::table* sw = top.Table("sweep")) cfg.sweep = *sw;
  top.RejectUnknown();
  return cfg;
}

ExperimentConfig LoadExperiment(const std::string& path) {
  return ParseExperiment(ParseTomlFile(path), path);
}

ExperimentConfig LoadExperiment(const std::string& path, const std::string& model) {
  toml::table t = ParseTomlFile(path);
  if (const toml::table* sw = t["sweep"].as_table(); sw && sw->contains("calibration.model"))
    throw InputError(fmt::format("{}: --model {}: the file's [sweep] varies calibration.model; remove one of them",
                                 path, model));
  if (!t["calibration"].as_table()) t.insert_or_assign("calibration", toml::table{});
  t["calibration"].as_table()->insert_or_assign("model", model);
  return ParseExperiment(t, path);
}

}  // namespace gradcomp
