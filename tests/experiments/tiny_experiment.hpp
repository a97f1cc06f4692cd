// A small experiment for the harness tests: 3 repetitions, both modes, 20 calibration
// and 10 test samples, noise 0.5 nT, a target, no estimators (tests add them).
#pragma once

#include <string>
#include <toml++/toml.h>

#include "experiments/config/estimator_specs.hpp"
#include "experiments/config/sweep.hpp"
#include "experiments/run/trial.hpp"

namespace gradcomp::test {

// One trial (repetition `rep`, sweep point 0) of an experiment given as TOML text.
inline TrialOutput RunTrialOf(const std::string& text, long long rep = 0) {
  SweepPoint pt;
  pt.config = ParseExperiment(toml::parse(text), "unit.toml");
  return RunTrial(pt, rep, BuildEstimatorSpecs(pt.config), 0);
}

inline constexpr const char* kTinyExperiment = R"(
name = "tiny"
seed = 7
repetitions = 3

[array]
layout = "trirectangular"
baseline_m = 1.0

[vehicle]
preset = "lv2013"

[[target]]
position_m = [0.0, 0.0, 30.0]
moment_Am2 = [20000.0, 10000.0, 50000.0]

[trajectory]
kind = "random_attitude"
spread_m = 4.0

[noise]
sigma_nT = 0.5

[calibration]
mode = ["constraint", "reference"]
samples = 20
test_samples = 10
bounds = "none"
)";

// A tiny arrays study (gradcomp arrays --experiment): two arrays, no noise, no target,
// a uniform field: the reference mode's model is exact.
inline constexpr const char* kTinyStudy = R"(name = "tiny"
seed = 3
samples = 60
validation_samples = 20
noise_nT = [0.0]
[[geometry]]
layout = "trirectangular"
[[geometry]]
layout = "axial"
[[source]]
position_m = [-2.5, 0.2, 0.3]
polarisability_m3 = 0.3
moment_Am2 = [0.6, 0.2, -0.3]
[trajectory]
kind = "random_attitude"
[estimators]
names = ["lls", "ceres"]
)";

}  // namespace gradcomp::test
