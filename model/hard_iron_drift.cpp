#include "model/hard_iron_drift.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

namespace gradcomp {

Vec3 HardIronDrift::At(int sensor, double t_s) const {
  const auto i = static_cast<std::size_t>(sensor);
  Vec3 d = rate_nT_per_s[i] * std::max(0.0, t_s - start_s);
  if (t_s >= step_s) d += step_nT[i];
  return d;
}

void HardIronDrift::Validate(const std::string& where) const {
  if (!std::isfinite(start_s)) throw InputError(fmt::format("{}.start_s: expected a finite time (s)", where));
  if (std::isnan(step_s) || step_s == -std::numeric_limits<double>::infinity())
    throw InputError(fmt::format("{}.step_s: expected a time (s)", where));
  for (std::size_t i = 0; i < 4; ++i) {
    if (!rate_nT_per_s[i].allFinite())
      throw InputError(fmt::format("{}.rate_nT_per_s: sensor {}: expected finite numbers", where, i + 1));
    if (!step_nT[i].allFinite())
      throw InputError(fmt::format("{}.step_nT: sensor {}: expected finite numbers", where, i + 1));
  }
}

}  // namespace gradcomp
