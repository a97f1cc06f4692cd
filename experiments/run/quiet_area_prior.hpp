// The prior of a trial's "+prior" modes (issue 18, config.hpp [prior]): the calibration
// made before the mission, in a quiet area, of the vehicle before its permanent fields
// drifted. Its estimate and Cramer-Rao covariance are the Gaussian prior of the MAP
// update (estimators/prior.hpp) on the mission's data.
#pragma once

#include <cstdint>

#include "estimators/prior.hpp"
#include "estimators/problem.hpp"
#include "experiments/config/config.hpp"

namespace gradcomp {

// The noise sigma that weighs the prior against the data (prior.hpp): the mission's,
// or 1 nT for noise-free data, which gives the MAP's limit as sigma goes to 0 (the prior
// and the data share their sigma, so the MAP does not depend on its value).
double PriorSigma_nT(double sigma_nT);

// The quiet-area calibration for `mode`'s model (run/mode_evaluation.hpp ModelForMode):
// cfg.scenario without its targets and with B_i^h - hard_iron_drift_nT, cfg.prior->samples
// rows simulated from DeriveSeed({trial_seed, stream}), solved by cfg.prior->estimator
// without bounds; covariance at PriorSigma_nT. Throws std::runtime_error when the
// estimator gives no usable estimate (the trial records it on the mode's rows).
GaussianPrior QuietAreaPrior(const ExperimentConfig& cfg, Mode mode, std::uint64_t trial_seed);

}  // namespace gradcomp
