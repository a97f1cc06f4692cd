// [sweep]: the Cartesian product over dotted keys of the experiment file.
#pragma once

#include <string>
#include <toml++/toml.h>
#include <vector>

#include "experiments/config/config.hpp"

namespace gradcomp {

struct SweepPoint {
  std::size_t index = 0;
  std::vector<std::string> keys;    // dotted keys, in sweep order
  std::vector<std::string> values;  // each value as text (TOML literal for strings: unquoted)
  ExperimentConfig config;          // the experiment with this point's values applied
};

// Expands the sweep of cfg (keys in the order of the file's table, i.e. sorted by
// name; the last key varies fastest). No [sweep] gives one point. Throws InputError
// naming the key when it is not a key of the experiment file, or its values are not
// a non-empty array of scalars, or a value is invalid for that key.
std::vector<SweepPoint> ExpandSweep(const ExperimentConfig& cfg);

// Text of a scalar TOML value: integers and floats in shortest form, strings as is.
std::string ScalarText(const toml::node& n);

}  // namespace gradcomp
