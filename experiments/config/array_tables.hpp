// The TOML tables that describe an array and the hull that carries it (issue 19), shared
// by the arrays study (array_study_config.hpp) and experiment files (config.hpp).
#pragma once

#include <string>
#include <toml++/toml.h>

#include "model/array_geometry.hpp"
#include "model/array_simulator.hpp"

namespace gradcomp {

class TomlReader;

// An [array]-like table: layout = NAME with baseline_m, sensors, centre, axis, or
// positions_m = [[x, y, z], ...] with dimension. Validated (ArrayOptions::Validate);
// InputError names file, line and key.
ArrayOptions ParseArrayOptions(TomlReader& r);
// The [array] table of a TOML file (an experiment file works) as an N-sensor array;
// InputError naming file and key.
ArrayOptions ReadArrayFile(const std::string& path);

// The [[source]] tables: the hull's point sources (model/array_simulator.hpp), each
// position_m with polarisability_m3 (induced, chi V) and/or moment_Am2 (permanent).
// InputError names file, line and key; an empty list is one.
HullVehicle ParseHullSources(const toml::array& sources, const std::string& file);

}  // namespace gradcomp
