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
// The model is built for one geometry and mode: in code (the arrays study,
// experiments/run/array_study.hpp, builds it per case) or by its settings (KEY=VALUE,
// `calibrate --model array-coefficients --set layout=cube --set mode=reference`):
// layout (a preset of model/array_geometry.hpp, default trirectangular), baseline_m (1),
// centre (false), axis (x), sensors (0: the preset's), mode (constraint). Recordings
// must hold that geometry's N sensors (b1x..bNz; the commands read them with
// min_sensors = N). compensate appends the fitted symmetric traceless tensor of the
// compensated differences (gxx..gzz, nT/m; zero where the geometry cannot see) and of
// the measured ones (gm_xx..gm_zz).
#pragma once

#include <memory>

#include "estimators/array_identifiability.hpp"
#include "estimators/calibration_model.hpp"
#include "estimators/setting_table.hpp"

namespace gradcomp {

class ArrayCoefficientsModel final : public CalibrationModel {
 public:
  // Throws InputError for a mode other than constraint or reference.
  ArrayCoefficientsModel(ArrayGeometry geometry, Mode mode);
  // Every setting at its default (the registry's instance, whose settings it records).
  static std::shared_ptr<const CalibrationModel> Default();
  const std::string& Name() const override { return name_; }
  const std::string& Description() const override { return description_; }
  const std::vector<ModelParameter>& Parameters() const override { return parameters_; }
  bool Affine() const override { return true; }
  bool CoreIsCoefficients() const override { return false; }
  int CoreDimension() const override { return static_cast<int>(parameters_.size()); }
  bool UsesGradiometer() const override { return false; }
  int SensorsNeeded() const override { return geometry_.sensors(); }
  bool CarriesArray() const override { return true; }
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

  // The settings and what they accept (`gradcomp models`, docs/models.md).
  const SettingTable& SettingsTable() const override;
  std::vector<std::pair<std::string, std::string>> SettingValues() const override { return setting_values_; }
  // gref_* in the reference mode it was built for.
  unsigned RecordingColumns(Mode m) const override;
  AppendedColumns CompensationColumns(const Eigen::VectorXd& p, const Recording& rec) const override;

 protected:
  std::shared_ptr<const CalibrationModel> Configured(const Settings& settings) const override;

 public:

  const ArrayGeometry& geometry() const { return geometry_; }
  Mode mode() const { return mode_; }
  int EquationsPerSample() const { return static_cast<int>(map_.l.rows()); }

 private:
  // InputError when the recording says (its array comment) it holds another array.
  void CheckRecordingArray(const Recording& rec) const;
  ArrayGeometry geometry_;
  Mode mode_;
  ArrayModeMap map_;
  Eigen::MatrixXd whiten_;  // S L: the whitened residual functionals
  std::string name_ = "array-coefficients", description_;
  std::vector<ModelParameter> parameters_;
  std::vector<std::pair<std::string, std::string>> setting_values_;
};

// The model with its default settings (the trirectangular array, constraint mode).
const CalibrationModel& ArrayCoefficients();

// The interference k_i1 B_1' + b_i1 of each difference (ArrayGeometry::Differences'
// order) at coefficients theta (theta order, physical units): seed eq. 14 per baseline.
Eigen::VectorXd ArrayInterference(int sensors, const Eigen::VectorXd& theta, const Vec3& b1_nT);

}  // namespace gradcomp
