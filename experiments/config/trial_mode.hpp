// A trial's calibration mode (calibration.mode, the `mode` column of the results): a
// problem mode (estimators/problem.hpp), alone or as a maximum a-posteriori update of
// the experiment's quiet-area calibration ([prior], issue 18), written "MODE+prior".
#pragma once

#include <compare>
#include <string>

#include "estimators/problem.hpp"

namespace gradcomp {

struct TrialMode {
  Mode mode = Mode::kConstraint;
  bool prior = false;  // the MAP with the [prior] calibration (run/quiet_area_prior.hpp)
  auto operator<=>(const TrialMode&) const = default;
};

std::string ToString(TrialMode m);  // "constraint", "integrated+prior", ...
// The four modes and each with "+prior"; InputError listing them otherwise.
TrialMode TrialModeFromString(const std::string& s);

}  // namespace gradcomp
