#include "experiments/config/config.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <charconv>

#include "experiments/config/toml_reader.hpp"

namespace gradcomp {

const char* ToString(BoundsChoice b) { return b == BoundsChoice::kPaper ? "paper" : "none"; }

BoundsChoice BoundsChoiceFromString(const std::string& s) {
  if (s == "paper") return BoundsChoice::kPaper;
  if (s == "none") return BoundsChoice::kNone;
  throw InputError(fmt::format("bounds '{}': expected paper or none", s));
}

Bounds BoundsOf(BoundsChoice b) { return b == BoundsChoice::kPaper ? Bounds::Paper() : Bounds::None(); }

namespace {

std::array<Vec3, 4> ArrayPositions(TomlReader& r) {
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
    if (layout != "trirectangular") r.Fail("layout", "\"trirectangular\"");
    const auto d = r.Number("baseline_m");
    if (!d) throw InputError(fmt::format("{}: missing key {} (m)", r.file(), r.Path("baseline_m")));
    if (!(*d > 0) || *d > 100) r.Fail("baseline_m", "a positive number of metres, at most 100");
    p = {Vec3::Zero(), Vec3(*d, 0, 0), Vec3(0, *d, 0), Vec3(0, 0, *d)};
  }
  r.RejectUnknown();
  return p;
}

Gradiometer CheckedGradiometer(const std::array<Vec3, 4>& p, const std::string& where) {
  try {
    return Gradiometer::FromPositions(p);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", where, e.what()));
  }
}

Vehicle ParseVehicle(TomlReader& r) {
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
  return v;
}

TrajectoryConfig ParseTrajectory(TomlReader& r) {
  TrajectoryConfig c;
  if (auto kind = r.String("kind")) {
    try {
      c.kind = TrajectoryKindFromString(*kind);
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", r.Where("kind"), e.what()));
    }
  }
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

int PositiveCount(TomlReader& r, const char* key, int fallback, int minimum) {
  auto v = r.Integer(key);
  if (!v) return fallback;
  if (*v < minimum || *v > 100000000)
    r.Fail(key, fmt::format("an integer from {} to 100000000, got {}", minimum, *v));
  return static_cast<int>(*v);
}

}  // namespace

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

ExperimentConfig ParseExperiment(const toml::table& table, const std::string& file) {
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

  const toml::table* array = top.Table("array");
  if (!array) throw InputError(fmt::format("{}: missing required table [array]", file));
  {
    TomlReader r(*array, file, "array");
    cfg.scenario.positions_m = ArrayPositions(r);
    CheckedGradiometer(cfg.scenario.positions_m, fmt::format("{}: [array]", file));
  }

  const toml::table* vehicle = top.Table("vehicle");
  if (!vehicle) throw InputError(fmt::format("{}: missing required table [vehicle]", file));
  {
    TomlReader r(*vehicle, file, "vehicle");
    cfg.scenario.vehicle = ParseVehicle(r);
    if (auto d = r.String("induced_driver")) {
      if (*d == "reference_total") cfg.scenario.induced_driver = InducedDriver::kReferenceTotal;
      else if (*d == "earth") cfg.scenario.induced_driver = InducedDriver::kEarthOnly;
      else r.Fail("induced_driver", "\"reference_total\" (seed eq. 13) or \"earth\"");
    }
    r.RejectUnknown();
  }

  if (const toml::table* bg = top.Table("background")) {
    TomlReader r(*bg, file, "background");
    auto& e = cfg.scenario.background;
    e.intensity_nT = r.Number("intensity_nT", e.intensity_nT);
    if (!(e.intensity_nT >= 0) || e.intensity_nT > 1e6)
      r.Fail("intensity_nT", "a field intensity from 0 to 1e6 nT");
    e.inclination_deg = r.Number("inclination_deg", e.inclination_deg);
    if (std::fabs(e.inclination_deg) > 90) r.Fail("inclination_deg", "an angle from -90 to 90 degrees");
    e.declination_deg = r.Number("declination_deg", e.declination_deg);
    r.RejectUnknown();
  }

  if (const toml::array* targets = top.Array("target")) {
    for (std::size_t i = 0; i < targets->size(); ++i) {
      const toml::table* t = (*targets)[i].as_table();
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
      r.RejectUnknown();
      cfg.scenario.targets.push_back(d);
    }
  }

  if (const toml::table* tr = top.Table("trajectory")) {
    TomlReader r(*tr, file, "trajectory");
    cfg.scenario.trajectory = ParseTrajectory(r);
  }

  if (const toml::table* nz = top.Table("noise")) {
    TomlReader r(*nz, file, "noise");
    cfg.scenario.noise.sigma_nT = r.Number("sigma_nT", 0.0);
    if (!(cfg.scenario.noise.sigma_nT >= 0) || cfg.scenario.noise.sigma_nT > 1e6)
      r.Fail("sigma_nT", "a non-negative number of nT, at most 1e6");
    if (auto b = r.Vectors3("bias_nT", 4)) {
      std::array<Vec3, 4> bias;
      for (int i = 0; i < 4; ++i) bias[i] = (*b)[i];
      for (const auto& q : bias)
        if (q.cwiseAbs().maxCoeff() > 1e6) r.Fail("bias_nT", "biases within 1e6 nT");
      cfg.scenario.noise.bias_nT = bias;
    }
    r.RejectUnknown();
  }

  if (const toml::table* cal = top.Table("calibration")) {
    TomlReader r(*cal, file, "calibration");
    if (auto m = r.Strings("mode")) {
      if (m->empty()) r.Fail("mode", "\"constraint\", \"reference\" or a list of them");
      cfg.calibration.modes.clear();
      for (const auto& s : *m) {
        if (s != "constraint" && s != "reference")
          r.Fail("mode", fmt::format("\"constraint\" or \"reference\", got \"{}\"", s));
        cfg.calibration.modes.push_back(ModeFromString(s));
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
    const CalibrationModel& model = *cfg.calibration.model;
    if (!model.UsesGradiometer())
      r.Fail("model", fmt::format("a gradiometer model (coefficients, physical, eddy): '{}' fits a scalar "
                                  "magnetometer, which the simulator does not write (calibrate it from a "
                                  "recording with gradcomp calibrate --model {})",
                                  model.Name(), model.Name()));
    const bool coefficients = model.Name() == CoefficientsModel().Name();
    if (!coefficients) cfg.calibration.bounds = BoundsChoice::kNone;  // the seed's box is for the 36 k, b
    if (auto b = r.String("bounds")) {
      if (*b != "paper" && *b != "none") r.Fail("bounds", "\"paper\" or \"none\"");
      if (!coefficients && *b == "paper")
        r.Fail("bounds", fmt::format("\"none\" for model '{}' (the seed's bounds are for the coefficients)",
                                     model.Name()));
      cfg.calibration.bounds = BoundsChoiceFromString(*b);
    }
    for (Mode m : cfg.calibration.modes)
      if (!model.Supports(m))
        r.Fail("mode", fmt::format("a mode model '{}' supports, not \"{}\"", model.Name(), ToString(m)));
    r.RejectUnknown();
  }

  if (const toml::table* loc = top.Table("localisation")) {
    TomlReader r(*loc, file, "localisation");
    cfg.localisation.enabled = r.Bool("enabled").value_or(true);
    cfg.localisation.window = PositiveCount(r, "window", cfg.localisation.window, 1);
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
    if (auto names = r.Strings("names")) cfg.estimators.names = *names;
    for (const auto& [k, v] : *est) {
      const std::string key(k.str());
      if (key == "names") continue;
      r.MarkUsed(key);
      const toml::table* opts = v.as_table();
      if (!opts) r.Fail(key, "a table of options for estimator '" + key + "'");
      cfg.estimators.options[key] = *opts;
    }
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
