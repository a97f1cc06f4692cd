// The data of one trial of an experiment with [[source]] tables (issue 19): the hull
// vehicle (model/array_simulator.hpp) carrying the experiment's array of N sensors, and
// what every mode's per-baseline coefficients (estimators/array_model.hpp) give on it.
//
// Simulated: calibration.samples then test_samples samples of the array from the
// trial's seed (SimulateArray: the noise sigma_nT of [noise]). The truth theta_true is
// TrueArrayCoefficients of the hull at the placed sensors, exact for the model.
//
// Per mode (constraint or reference), as for the seed's vehicle (run/mode_evaluation.hpp):
//   - rank and bound: of the calibration rows' Jacobian at theta_true
//     (model_uncertainty.hpp), crlb_theta relative to the identifiable part of the truth;
//   - the compensation metrics of run/metrics.hpp on the test samples, with the tensor the
//     array measures: G_m the symmetric traceless tensor fitted to the differences d
//     (ArrayGeometry::FitTensorFromDifferences), G^ the one fitted to d - m^ (m^ the
//     estimate's ArrayInterference), the reference the one fitted to the clean
//     differences, the truth the analytic tensor at the centroid (after_true_nT_m: NaN
//     for an array that cannot see the whole tensor);
//   - achievable: those metrics for theta_true projected on what the mode identifies;
//   - parameter errors in the model's scaled coordinates (k / 1e-3, b / 10 nT);
//   - bias_theta: the model error's bias on the identifiable subspace (relative, as
//     crlb_theta): the minimum-norm (lls) estimate from the same samples without noise
//     minus the projected truth. The rows' model error is the finite baseline's: the
//     reference tensor's differences G_ref r_i and the symmetric traceless fit are not
//     the differences of a curved field.
// A mode without equations on the geometry (the axial pair's constraint mode) has no
// evaluation: its rows fail, saying why.
//
// Localisation (a [[target]], localisation.enabled): the window fit of any array
// (run/localisation_metric.hpp) on the test samples in the world frame, before and after
// the readings are compensated (B_i' - k_i1 B_1' - b_i1 for i >= 2), and its bound.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "experiments/config/config.hpp"
#include "experiments/run/mode_evaluation.hpp"
#include "model/array_simulator.hpp"

namespace gradcomp {

// The scenario of cfg's hull array (cfg.hull set): its placed sensors and sources, the
// experiment's background, targets, trajectory and noise sigma_nT.
ArrayScenario HullScenario(const ExperimentConfig& cfg);

class HullTrial {
 public:
  // cfg.hull must be set. Simulates the trial's samples from `seed`.
  HullTrial(const ExperimentConfig& cfg, std::uint64_t seed);
  HullTrial(const HullTrial&) = delete;
  HullTrial& operator=(const HullTrial&) = delete;

  // The mode's evaluation (it refers to this trial, which must outlive it), or nullptr
  // with *failure saying why (no equations in this mode on this geometry).
  std::unique_ptr<ModeEvaluation> Evaluate(Mode mode, std::string* failure) const;

  bool Locates() const { return locate_; }
  double LocalisationBefore_m() const { return loc_before_m_; }
  double LocalisationCrlb_m() const { return loc_crlb_m_; }
  // The median error (m) of the window fits on the test readings compensated with theta.
  double LocalisationAfter_m(const Eigen::VectorXd& theta) const;

  const ArrayGeometry& geometry() const { return hull_.geometry; }
  const Recording& recording() const { return all_; }  // every sample (t, b1..bN, gref_*, gtrue_*)
  // The same samples without noise (recording() when the noise is zero).
  const Recording& noise_free_recording() const { return sigma_nT_ > 0 ? noise_free_ : all_; }
  const std::vector<ArraySample>& test() const { return test_; }
  const Eigen::VectorXd& theta_true() const { return theta_true_; }
  std::size_t calibration_rows() const { return ncal_; }
  double sigma_nT() const { return sigma_nT_; }

 private:
  const HullArrayConfig& hull_;
  const ExperimentConfig& cfg_;
  std::size_t ncal_ = 0;
  double sigma_nT_ = 0;
  Recording all_, noise_free_;
  std::vector<ArraySample> test_;
  Eigen::VectorXd theta_true_;
  bool locate_ = false;
  double loc_before_m_, loc_crlb_m_;
};

// Readings with the interference of coefficients theta removed: B_i' - (k_i1 B_1' +
// b_i1) for i = 2 ... N, sensor 1 as read (its differences are then compensated, seed
// eq. 14 per baseline).
std::vector<Vec3> CompensateArrayReadings(const std::vector<Vec3>& b_nT, const Eigen::VectorXd& theta);

}  // namespace gradcomp
