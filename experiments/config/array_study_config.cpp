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
  if (const toml::array* sources = top.Array("source")) cfg.vehicle = ParseHullSources(*sources, path);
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
