#include "experiments/run/effective_experiment.hpp"

#include <cmath>
#include <fmt/format.h>
#include <sstream>

#include "estimators/registry.hpp"

namespace gradcomp {

namespace {

using nlohmann::json;

json Vector(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }
json Matrix(const Mat3& m) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return rows;
}
template <class T, class F>
json Each(const T& items, F f) {
  json a = json::array();
  for (const auto& x : items) a.push_back(f(x));
  return a;
}

json Trajectory(const TrajectoryConfig& t) {
  // Every knob of the model's trajectory; those of other kinds do not apply (the
  // experiment file refuses them) and are left out.
  json j;
  j["kind"] = ToString(t.kind);
  j["rate_hz"] = t.rate_hz;
  switch (t.kind) {
    case TrajectoryKind::kRandomAttitude:
      j["center_m"] = Vector(t.center_m);
      j["spread_m"] = t.spread_m;
      break;
    case TrajectoryKind::kManeuver:
      j["center_m"] = Vector(t.center_m);
      j["roll_amplitude_deg"] = t.roll_amplitude_deg;
      j["pitch_amplitude_deg"] = t.pitch_amplitude_deg;
      j["yaw_amplitude_deg"] = t.yaw_amplitude_deg;
      j["period_s"] = t.period_s;
      j["cycles"] = t.cycles;
      j["speed_mps"] = t.speed_mps;
      break;
    case TrajectoryKind::kSurvey:
      j["heading_deg"] = t.heading_deg;
      j["speed_mps"] = t.speed_mps;
      j["line_length_m"] = t.line_length_m;
      j["line_spacing_m"] = t.line_spacing_m;
      j["lines"] = t.lines;
      j["offset_m"] = t.offset_m;
      j["depth_m"] = t.depth_m;
      j["alternate"] = t.alternate;
      break;
    case TrajectoryKind::kSmooth:
      j["center_m"] = Vector(t.center_m);
      j["roll_amplitude_deg"] = t.roll_amplitude_deg;
      j["pitch_amplitude_deg"] = t.pitch_amplitude_deg;
      j["yaw_amplitude_deg"] = t.yaw_amplitude_deg;
      j["period_s"] = t.period_s;
      j["max_rate_deg_s"] = t.max_rate_deg_s;
      j["heading_deg"] = t.heading_deg;
      j["speed_mps"] = t.speed_mps;
      break;
  }
  return j;
}

json ScenarioJson(const ExperimentConfig& cfg) {
  const gradcomp::Scenario& sc = cfg.scenario;
  json j;
  if (cfg.hull) {
    // The hull's array, placed, and its sources (config.hpp HullArrayConfig).
    const HullArrayConfig& h = *cfg.hull;
    j["array"] = {{"layout", h.geometry.layout_name()},
                  {"sensors", h.geometry.sensors()},
                  {"dimension", h.geometry.dimension()},
                  {"array_centre_m", Vector(h.array_centre_m)},
                  {"positions_m", Each(h.positions_m, Vector)}};
    j["vehicle"] = {{"sources", Each(h.vehicle.sources, [](const HullSource& q) {
                       return json{{"position_m", Vector(q.position_m)},
                                   {"polarisability_m3", q.polarisability_m3},
                                   {"moment_Am2", Vector(q.moment_Am2)}};
                     })}};
  } else {
    j["array"] = {{"positions_m", Each(sc.positions_m, Vector)}};
    json v;
    v["K"] = Each(sc.vehicle.K, Matrix);
    v["Bh_nT"] = Each(sc.vehicle.Bh_nT, Vector);
    v["E_s"] = Each(sc.vehicle.E_s, Matrix);
    v["induced_driver"] = sc.induced_driver == InducedDriver::kReferenceTotal ? "reference_total" : "earth";
    j["vehicle"] = v;
    if (const auto& d = sc.vehicle.hard_iron_drift) {
      json h = {{"start_s", d->start_s}, {"rate_nT_per_s", Each(d->rate_nT_per_s, Vector)},
                {"step_nT", Each(d->step_nT, Vector)}};
      if (std::isfinite(d->step_s)) h["step_s"] = d->step_s;
      j["hard_iron_drift"] = h;
    }
  }
  j["background"] = {{"intensity_nT", sc.background.intensity_nT},
                     {"inclination_deg", sc.background.inclination_deg},
                     {"declination_deg", sc.background.declination_deg}};
  if (const auto& w = sc.background.wmm)
    j["background"].update({{"model", "wmm"},
                            {"latitude_deg", w->origin.latitude_deg},
                            {"longitude_deg", w->origin.longitude_deg},
                            {"height_km", w->origin.height_km},
                            {"date", w->origin.decimal_year}});
  j["target"] = Each(sc.targets, [](const Dipole& d) {
    return json{{"position_m", Vector(d.position_m)}, {"moment_Am2", Vector(d.moment_Am2)}};
  });
  j["trajectory"] = Trajectory(sc.trajectory);
  json noise;
  noise["sigma_nT"] = sc.noise.sigma_nT;
  noise["bias_nT"] = sc.noise.bias_nT ? Each(*sc.noise.bias_nT, Vector) : json(nullptr);
  j["noise"] = noise;
  if (sc.vehicle.sensor_errors) {
    const SensorErrorSet& e = *sc.vehicle.sensor_errors;
    j["sensors"] = {{"scale", Each(e, [](const SensorErrors& s) { return Vector(s.scale); })},
                    {"nonorthogonality_rad", Each(e, [](const SensorErrors& s) { return Vector(s.nonorthogonality_rad); })},
                    {"misalignment_rad", Each(e, [](const SensorErrors& s) { return Vector(s.misalignment_rad); })},
                    {"offset_nT", Each(e, [](const SensorErrors& s) { return Vector(s.offset_nT); })}};
  } else {
    j["sensors"] = nullptr;
  }
  if (sc.vehicle.scalar) {
    const auto& m = *sc.vehicle.scalar;
    j["scalar_magnetometer"] = {{"terms", Each(m.design.terms, TlTermName)},
                                {"bt_scale_nT", m.design.bt_scale_nT},
                                {"coefficients_nT", m.coefficients_nT},
                                {"sigma_nT", sc.noise.f_sigma_nT}};
  } else {
    j["scalar_magnetometer"] = nullptr;
  }
  return j;
}

json Estimators(const std::vector<EstimatorSpec>& specs) {
  const EstimatorRegistry& reg = DefaultRegistry();
  json out = json::array();
  for (const EstimatorSpec& s : specs) {
    const EstimatorOptions& o = s.options;
    json e;
    e["name"] = s.name;
    e["max_iterations"] = o.max_iterations;
    e["max_evaluations"] = o.max_evaluations;
    e["budget_rule"] = "0: the estimator's default";
    e["time_budget_s"] = o.time_budget_s;
    e["function_tolerance"] = o.function_tolerance;
    e["parameter_tolerance"] = o.parameter_tolerance;
    json given = json::object(), defaults = json::object();
    for (const auto& [k, v] : o.settings.values()) given[k] = v;
    const std::unique_ptr<Estimator> estimator = reg.Create(s.name);
    for (const SettingSpec& spec : estimator->Info().settings)
      if (!given.contains(spec.name)) defaults[spec.name] = spec.default_text;
    e["settings"] = given;
    e["default_settings"] = defaults;
    out.push_back(e);
  }
  return out;
}

}  // namespace

json EffectiveExperimentJson(const ExperimentConfig& cfg, const std::vector<EstimatorSpec>& specs) {
  json j;
  j["name"] = cfg.name;
  j["seed"] = fmt::format("{}", cfg.seed);  // all 64 bits, as text
  j["repetitions"] = cfg.repetitions;
  j["time_budget_s"] = cfg.time_budget_s;
  if (cfg.recording) {
    j["recording"] = {{"file", cfg.recording->file},
                      {"map", cfg.recording->map},
                      {"train_fraction", cfg.recording->train_fraction}};
  } else {
    j.update(ScenarioJson(cfg));
  }
  const CalibrationConfig& c = cfg.calibration;
  json cal;
  cal["mode"] = Each(c.modes, [](const TrialMode& m) { return ToString(m); });
  cal["samples"] = c.samples;
  cal["test_samples"] = c.test_samples;
  cal["bounds"] = ToString(c.bounds);
  cal["model"] = c.model->Name();
  json settings = json::object();
  for (const auto& [k, v] : c.model->SettingValues()) settings[k] = v;
  cal["model_settings"] = settings;
  j["calibration"] = cal;
  if (cfg.prior) {
    json drift = json::array();
    for (const Vec3& d : cfg.prior->hard_iron_drift_nT) drift.push_back({d.x(), d.y(), d.z()});
    j["prior"] = {{"samples", cfg.prior->samples},
                  {"estimator", cfg.prior->estimator},
                  {"hard_iron_drift_nT", drift}};
  }
  j["localisation"] = {{"enabled", cfg.localisation.enabled},
                       {"window", cfg.localisation.window},
                       {"target_distance_m", cfg.localisation.target_distance_m ? json(*cfg.localisation.target_distance_m)
                                                                               : json(nullptr)}};
  j["estimators"] = Estimators(specs);
  std::ostringstream sweep;
  sweep << toml::toml_formatter(cfg.sweep);
  j["sweep"] = sweep.str();
  return j;
}

}  // namespace gradcomp
