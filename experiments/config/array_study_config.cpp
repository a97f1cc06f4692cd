#include "experiments/config/array_study_config.hpp"

#include <algorithm>
#include <fmt/format.h>

#include "experiments/config/config.hpp"
#include "experiments/config/toml_reader.hpp"

namespace gradcomp {

namespace {

// Count key of r within [lo, hi] (fallback when absent).
std::size_t CountOf(TomlReader& r, const char* key, std::size_t fallback, long long lo, long long hi) {
  const auto v = r.Integer(key);
  if (!v) return fallback;
  if (*v < lo || *v > hi) r.Fail(key, fmt::format("an integer from {} to {}", lo, hi));
  return static_cast<std::size_t>(*v);
}


}  // namespace

ArrayOptions ParseArrayOptions(TomlReader& r) {
  ArrayOptions o;
  const bool has_positions = r.Has("positions_m"), has_layout = r.Has("layout");
  if (has_positions == has_layout)
    throw InputError(fmt::format("{}: [{}] needs exactly one of positions_m = [[x, y, z], ...] ({} to {} sensors) or "
                                 "layout = NAME",
                                 r.file(), r.prefix(), kMinArraySensors, kMaxArraySensors));
  if (has_positions) {
    o.layout = ArrayLayout::kPositions;
    const toml::array* list = r.Array("positions_m");
    o.positions_m = *r.Vectors3("positions_m", list->size());
    if (auto d = r.Integer("dimension")) {
      if (*d < 0 || *d > 3) r.Fail("dimension", "1 (line), 2 (plane), 3 (volume) or 0 (inferred)");
      o.dimension = static_cast<int>(*d);
    }
  } else {
    try {
      o.layout = ArrayLayoutFromString(*r.String("layout"));
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", r.Where("layout"), e.what()));
    }
    o.baseline_m = r.Number("baseline_m", 1.0);
    if (auto n = r.Integer("sensors")) {
      if (*n < 0 || *n > kMaxArraySensors) r.Fail("sensors", fmt::format("{} to {}", kMinArraySensors, kMaxArraySensors));
      o.sensors = static_cast<int>(*n);
    }
    o.centre = r.Bool("centre").value_or(false);
    if (auto ax = r.String("axis")) {
      const std::optional<int> axis = ArrayAxisFromString(*ax);
      if (!axis) r.Fail("axis", "\"x\", \"y\" or \"z\"");
      o.axis = *axis;
    }
  }
  r.RejectUnknown();
  try {
    o.Validate();
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: [{}] {}", r.file(), r.prefix(), e.what()));
  }
  return o;
}

bool IsArrayStudyFile(const std::string& path) { return ParseTomlFile(path).contains("geometry"); }

ArrayStudyConfig LoadArrayStudy(const std::string& path) {
  const toml::table t = ParseTomlFile(path);
  TomlReader top(t, path, "");
  ArrayStudyConfig cfg;
  cfg.file = path;
  if (auto n = top.String("name")) {
    if (n->empty() || n->find_first_of("/\\") != std::string::npos) top.Fail("name", "a non-empty name without slashes");
    cfg.name = *n;
  }
  if (auto s = top.Integer("seed")) {
    if (*s < 0) top.Fail("seed", "an integer >= 0");
    cfg.seed = static_cast<std::uint64_t>(*s);
  }
  cfg.samples = CountOf(top, "samples", cfg.samples, 10, 1000000);
  cfg.validation_samples = CountOf(top, "validation_samples", cfg.validation_samples, 1, 1000000);
  if (auto v = top.Numbers("noise_nT")) {
    if (v->empty()) top.Fail("noise_nT", "a non-empty array of noise levels in nT");
    for (double s : *v)
      if (s < 0 || s > 1e4) top.Fail("noise_nT", "noise levels from 0 to 1e4 nT");
    cfg.noise_nT = *v;
  }
  if (auto m = top.Strings("modes")) {
    cfg.modes.clear();
    for (const std::string& s : *m) {
      Mode mode;
      try {
        mode = ModeFromString(s);
      } catch (const InputError& e) {
        throw InputError(fmt::format("{}: {}", top.Where("modes"), e.what()));
      }
      if (mode != Mode::kConstraint && mode != Mode::kReference) top.Fail("modes", "\"constraint\" and/or \"reference\"");
      if (std::find(cfg.modes.begin(), cfg.modes.end(), mode) != cfg.modes.end()) top.Fail("modes", "each mode once");
      cfg.modes.push_back(mode);
    }
    if (cfg.modes.empty()) top.Fail("modes", "\"constraint\" and/or \"reference\"");
  }
  if (auto c = top.Vector3("array_centre_m")) {
    if (c->cwiseAbs().maxCoeff() > kMaxArrayExtent_m) top.Fail("array_centre_m", "coordinates within 100 m");
    cfg.array_centre_m = *c;
  }
  const toml::array* geometries = top.Array("geometry");
  if (!geometries || geometries->empty())
    throw InputError(fmt::format("{}: no [[geometry]] tables; expected at least one array (layout = NAME or "
                                 "positions_m)",
                                 path));
  for (std::size_t i = 0; i < geometries->size(); ++i) {
    const toml::table* g = (*geometries)[i].as_table();
    if (!g) throw InputError(fmt::format("{}: geometry[{}]: expected a table [[geometry]]", path, i));
    TomlReader r(*g, path, fmt::format("geometry[{}]", i));
    cfg.geometries.push_back(ParseArrayOptions(r));
  }
  if (const toml::array* sources = top.Array("source")) {
    for (std::size_t i = 0; i < sources->size(); ++i) {
      const toml::table* s = (*sources)[i].as_table();
      if (!s) throw InputError(fmt::format("{}: source[{}]: expected a table [[source]]", path, i));
      TomlReader r(*s, path, fmt::format("source[{}]", i));
      HullSource h;
      const auto pos = r.Vector3("position_m");
      if (!pos) {
        r.RejectUnknown();
        throw InputError(fmt::format("{}: source[{}]: needs position_m = [x, y, z] (m, body frame)", path, i));
      }
      if (pos->cwiseAbs().maxCoeff() > kMaxArrayExtent_m) r.Fail("position_m", "coordinates within 100 m");
      h.position_m = *pos;
      h.polarisability_m3 = r.Number("polarisability_m3", 0.0);
      if (h.polarisability_m3 < 0 || h.polarisability_m3 > 1e3) r.Fail("polarisability_m3", "chi V from 0 to 1e3 m^3");
      if (auto m = r.Vector3("moment_Am2")) {
        if (m->cwiseAbs().maxCoeff() > 1e9) r.Fail("moment_Am2", "components within 1e9 A m^2");
        h.moment_Am2 = *m;
      }
      r.RejectUnknown();
      cfg.vehicle.sources.push_back(h);
    }
  }
  if (const toml::table* bg = top.Table("background")) {
    TomlReader r(*bg, path, "background");
    cfg.background = ParseBackground(r, cfg.warnings);
  }
  if (const toml::array* targets = top.Array("target")) cfg.targets = ParseTargets(*targets, path, cfg.warnings);
  if (const toml::table* tr = top.Table("trajectory")) {
    TomlReader r(*tr, path, "trajectory");
    cfg.trajectory = ParseTrajectory(r);
  }
  EstimatorsConfig est;
  est.names = {"lls", "ceres", "ga"};
  if (const toml::table* e = top.Table("estimators")) {
    TomlReader r(*e, path, "estimators");
    est = ParseEstimators(*e, r);
    r.RejectUnknown();
    if (est.names.empty()) est.names = {"lls", "ceres", "ga"};
  }
  // The per-baseline coefficients' default box (the seed's wide box per kind) comes
  // from the model; no bound preset applies to them.
  cfg.estimators = BuildEstimatorSpecs(est, path, Bounds::None(), 60.0);
  top.RejectUnknown();
  for (std::size_t i = 0; i < cfg.geometries.size(); ++i) {
    ArrayGeometry g;
    try {
      g = ArrayGeometry::Build(cfg.geometries[i]);
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: geometry[{}]: {}", path, i, e.what()));
    }
    cfg.vehicle.Validate(fmt::format("{}: [[source]]", path), PlaceArray(g, cfg.array_centre_m));
  }
  return cfg;
}

}  // namespace gradcomp
