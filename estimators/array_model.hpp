// Model `array-coefficients` (issue 19): the per-baseline compensation coefficients of an
// N-sensor array, k_i1 (3 x 3) and b_i1 (3) for i = 2 ... N, 12 (N - 1) parameters in the
// theta order of estimators/array_identifiability.hpp (the seed's 36 in SPEC order for
// N = 4), estimated in the constraint or reference mode derived there for whatever the
// geometry sees.
//
// Rows. Per sample s, d_s the 3 (N - 1) differences of the readings
// (ArrayGeometry::Differences) and L the mode's residual functionals (ArrayResidualMap):
//   reference:  y_s = S L (d_s - H_ref,s),  H_ref,s = the differences G_ref r_i of gref_*;
//   constraint: y_s = S L d_s (L annihilates every symmetric traceless field);
//   A_s = S L P_s,  P_s x = the interference k_i1 B_1' + b_i1 of each difference (seed
//   eq. 14) in the scaled coordinates x = theta / scale (k / 1e-3, b / 10 nT);
// S = (L Omega L^T)^(-1/2) whitens the residuals, Omega = I_3 kron (I + 1 1^T) the
// differences' noise per unit sigma (array_geometry.hpp), so that least squares on the
// rows is the generalised least squares that attains the Cramer-Rao bound of
// AnalyzeArrayMode. The rows are affine (UsesGradiometer() false): every estimator runs
// on their dense statistics, none knows the array.
//
// The model is built for one geometry and mode (the arrays study, experiments/run/
// array_study.hpp, builds it per case); recordings must hold that geometry's N sensors
// (model/array_simulator.hpp makes them). It is not among Models(): the commands read
// four-sensor files.
#pragma once

#include <memory>

#include "estimators/array_identifiability.hpp"
#include "estimators/calibration_model.hpp"

namespace gradcomp {

class ArrayCoefficientsModel final : public CalibrationModel {
 public:
  // Throws InputError for a mode other than constraint or reference.
  ArrayCoefficientsModel(ArrayGeometry geometry, Mode mode);
  const std::string& Name() const override { return name_; }
  const std::string& Description() const override { return description_; }
  const std::vector<ModelParameter>& Parameters() const override { return parameters_; }
  bool Affine() const override { return true; }
  bool CoreIsCoefficients() const override { return false; }
  int CoreDimension() const override { return static_cast<int>(parameters_.size()); }
  bool UsesGradiometer() const override { return false; }
  int SensorsNeeded() const override { return geometry_.sensors(); }
  // Throws InputError: a recording of another sensor count, the reference mode without
  // gref_*, or a mode with no equations on this geometry (the axial pair's constraint
  // mode: a line's differences obey no symmetry or trace relation).
  AffineRows BuildRows(const Recording& rec, std::size_t first, std::size_t count) const override;
  // The seed's theta for N = 4 (the same coefficients, SPEC order); zero otherwise (no
  // 36-coefficient form exists).
  Theta ImpliedTheta(const Eigen::VectorXd& p) const override;
  // The seed vehicle's coefficients for N = 4; InputError otherwise (a seed vehicle has
  // four sensors: model/array_simulator.hpp's TrueArrayCoefficients for the others).
  Eigen::VectorXd TrueParameters(const Vehicle& v) const override;

  const ArrayGeometry& geometry() const { return geometry_; }
  Mode mode() const { return mode_; }
  int EquationsPerSample() const { return static_cast<int>(map_.l.rows()); }

 private:
  ArrayGeometry geometry_;
  Mode mode_;
  ArrayModeMap map_;
  Eigen::MatrixXd whiten_;  // S L: the whitened residual functionals
  std::string name_ = "array-coefficients", description_;
  std::vector<ModelParameter> parameters_;
};

// The interference k_i1 B_1' + b_i1 of each difference (ArrayGeometry::Differences'
// order) at coefficients theta (theta order, physical units): seed eq. 14 per baseline.
Eigen::VectorXd ArrayInterference(int sensors, const Eigen::VectorXd& theta, const Vec3& b1_nT);

}  // namespace gradcomp
