#include "experiments/config/array_tables.hpp"

#include <fmt/format.h>

#include "experiments/config/toml_reader.hpp"

namespace gradcomp {

ArrayOptions ReadArrayFile(const std::string& path) {
  const toml::table t = ParseTomlFile(path);
  const toml::table* a = t["array"].as_table();
  if (!a) throw InputError(fmt::format("{}: no [array] table; expected positions_m or layout", path));
  TomlReader r(*a, path, "array");
  return ParseArrayOptions(r);
}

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

HullVehicle ParseHullSources(const toml::array& sources, const std::string& file) {
  HullVehicle vehicle;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    const toml::table* s = sources[i].as_table();
    if (!s) throw InputError(fmt::format("{}: source[{}]: expected a table [[source]]", file, i));
    TomlReader r(*s, file, fmt::format("source[{}]", i));
    HullSource h;
    const auto pos = r.Vector3("position_m");
    if (!pos) {
      r.RejectUnknown();
      throw InputError(fmt::format("{}: source[{}]: needs position_m = [x, y, z] (m, body frame)", file, i));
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
    vehicle.sources.push_back(h);
  }
  if (vehicle.sources.empty())
    throw InputError(fmt::format("{}: [[source]]: expected at least one source of the hull", file));
  return vehicle;
}

}  // namespace gradcomp
