// Model `sensors`: each fluxgate's own linear model, calibrated in the scalar mode from
// the magnitude of the field (issue 18: calibration without a reference tensor).
//
// Sensor i reads b_i = A_i B + c_i (+ A_i-weighted field differences, below): A_i the
// sensor's errors and the vehicle's induced field together (A_i = M_i (I + K_i),
// model/sensor_errors.hpp), c_i its offset and the permanent field (c_i = M_i Bh_i + o_i).
// Its model is the inverse map
//   B^_i = W_i (b_i - o_i),   W_i = I + dW_i,
// identified from what the scalar mode knows: the field's magnitude F_s at every sample
// (a scalar magnetometer's f_nT, or a quiet area of known intensity), and that the four
// sensors see the same field. Per sample, 10 residuals (nT):
//   scalar    (i = 1..4):  (F_s^2 - |W_i (b_i - o_i)|^2) / (2 F_s)  ~  F_s - |B^_i|
//   matching  (i = 2..4, j = 1, 2):  e_j . (B^_i - B^_1), whitened across i
// with e_1, e_2 unit vectors orthogonal to sensor 1's reading b_1 (the matching rows
// carry only what the scalar rows do not: the components across the field, which a
// rotation moves), whitened by T = (I + 1 1^T)^(-1/2) = I - 1 1^T / 6 over i (the three
// differences share sensor 1's noise). To first order in the sensors' deviations from
// the identity, white reading noise sigma gives every residual variance sigma^2 and no
// correlation (the 10 residuals come from 12 noise components, none redundant). The
// recovered field is W_i b_i, so the noise is W_i's: with the vehicle's soft iron
// (|K| ~ 0.1 on the seed's vehicle) the residuals' variances differ from sigma^2 by
// tens of percent, alike for the four sensors; the Cramer-Rao bound uses each sample's
// exact first-order covariance L L^T (SampleNoiseCovariance: L = dr/d(readings)), and
// least squares is efficient to the extent the sensors' W_i are alike.
// The scalar rows fix each W_i up to a rotation (the ellipsoid of the single-magnetometer
// hard- and soft-iron calibration, estimators/ellipsoid_fit.hpp); the matching rows
// align sensors 2..4 to sensor 1 (vector matching); sensor 1's rotation is the gauge,
// fixed by taking W_1 upper triangular. 45 parameters: dW_1 (xx xy xz yy yz zz), o_1,
// then for i = 2..4 dW_i (9, row-major) and o_i (nT). x = 0 is W = I, o = 0: every
// estimator's start is the nominal sensor.
//
// Affine core (calibration_model.hpp): z per sensor = (W 9, u = W o 3, Q = W^T W 6,
// v = Q o 3, c = o^T Q o 1), 88 unknowns, since |W (b - o)|^2 = b^T Q b - 2 v^T b + c and
// e_j . B^ = e_j . (W b - u); Lift maps x to z (polynomial, analytic Jacobian).
//
// What the estimate means (ImpliedTheta, so that compensate works unchanged): in a
// uniform field B^_i = B^_1, i.e. b_i = W_i^-1 W_1 (b_1 - o_1) + o_i, so
//   I + k_i1 = W_i^-1 W_1,   b_i1 = o_i - (I + k_i1) o_1
// (with the truth W_i = R A_i^-1 and o_i = c_i these are TrueCoefficients' A_i A_1^-1 - I
// and c_i - (I + k_i1) c_1: the rotation R cancels).
//
// What the data cannot give: the matching rows assume the four sensors see the same
// field, so a field gradient G (a target, geology) biases the alignment by G times the
// baseline; the scalar rows take F_s at every sensor, so |B| differing across the array
// (the target again) biases the ellipsoids. Both are what the scalar mode is: honest
// far from targets, biased near them (experiments/selfcal.toml measures how much).
//
// The integrated mode (issue 18): the same parameters and magnitudes, no uniform field
// assumed. Per sample 8 residuals: minus the seed's tensor constraints (eq. 19-20:
// asymmetry 12, 13, 23 and trace, nT/m) of the tensor the difference algorithm fuses
// from the corrected fields, G^ = [B^_2 - B^_1, B^_3 - B^_1, B^_4 - B^_1] a, linear in
// (W_i, u_i) and so affine in the same core; then the 4 scalar rows. The 8 rows are
// whitened together by L^-1, L L^T their first-order noise covariance at the nominal
// sensors (W = I, o = 0: from the sample's readings alone, so the rows stay affine in
// z; the scalar rows share the readings' noise with the tensor rows). The tensor rows
// hold anywhere (a target's tensor is symmetric and traceless); they see the sensors'
// relative rotations through the field itself (dR_i B, ~50 000 nT), so no vector
// matching is needed: rank 45 near and far from a target (docs/identifiability.md).
// What the 45 parameters cannot hold: the tensor rows also see the common rotation R of
// the gauge (B^_i = R B_i gives G^ = R G, not symmetric), where the field has a gradient;
// so near a target the gauge's truth (R from the QR of A_1^-1) leaves residuals of order
// |R - I| |G|; and the difference algorithm's tensor of a target's field is symmetric
// and traceless only to first order in baseline / distance. Each biases b by a few
// hundredths of a nT at 30 m (tests/estimators/test_sensor_model_integrated.cpp).
//
// Magnitudes: F_i per sensor from the recording's f1_nT..f4_nT, else f_nT for all four.
// Settings: intensity_nT (F for every sample and sensor, a quiet area of known
// intensity; it overrides the columns). A recording with neither column and no
// intensity_nT is refused.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "estimators/calibration_model.hpp"

namespace gradcomp {

inline constexpr int kSensorModelParameters = 45;
inline constexpr int kSensorModelResiduals = 10;             // scalar mode
inline constexpr int kSensorModelIntegratedResiduals = 8;    // integrated mode

class SensorModelImpl final : public CalibrationModel {
 public:
  // intensity_nT <= 0: the recording's f_nT.
  explicit SensorModelImpl(double intensity_nT = 0);
  const std::string& Name() const override { return name_; }
  const std::string& Description() const override { return description_; }
  const std::vector<ModelParameter>& Parameters() const override { return parameters_; }
  bool Supports(Mode m) const override { return SensorsMode(m); }
  int SampleResidualCount(Mode m) const override {
    return m == Mode::kIntegrated ? kSensorModelIntegratedResiduals : kSensorModelResiduals;
  }
  bool Affine() const override { return false; }
  bool CoreIsCoefficients() const override { return false; }
  int CoreDimension() const override { return 88; }
  const SettingTable& SettingsTable() const override;
  std::vector<std::pair<std::string, std::string>> SettingValues() const override;
  void CheckData(const Recording& rec, std::size_t first, std::size_t count) const override;
  // The field's magnitude: per sensor (f1_nT..f4_nT) or one for all (f_nT).
  unsigned RecordingColumns(Mode) const override { return kColumnsF | kColumnsFSensors; }
  void CoreResiduals(const ModelProblem& p, std::size_t s, const double* z, double* r, double* jac) const override;
  void Lift(const double* x, double* z, double* dzdx) const override;
  bool SampleNoiseCovariance(const ModelProblem& p, std::size_t s, const double* x,
                             Eigen::MatrixXd* cov) const override;
  Theta ImpliedTheta(const Eigen::VectorXd& p) const override;
  Eigen::VectorXd TrueParameters(const Vehicle& v) const override;

  double intensity_nT() const { return intensity_nT_; }
  // The sensor models of a parameter vector (physical units): W_i and o_i (nT).
  static std::array<Mat3, 4> Matrices(const Eigen::VectorXd& p);
  static std::array<Vec3, 4> Offsets(const Eigen::VectorXd& p);
  // Parameters from sensor models (W_1 must be upper triangular).
  static Eigen::VectorXd FromSensors(const std::array<Mat3, 4>& w, const std::array<Vec3, 4>& o_nT);
  // The magnitude F_s used for sensor `sensor` (0..3) on row `row` of rec: the setting
  // intensity_nT when given, else the recording's f<sensor+1>_nT when it has the four,
  // else its f_nT.
  double Magnitude(const Recording& rec, std::size_t row, int sensor) const;
  std::array<double, 4> Magnitudes(const Recording& rec, std::size_t row) const;
  static std::array<Vec3, 4> Readings(const Recording& rec, std::size_t row);

 private:
  std::string name_ = "sensors", description_;
  double intensity_nT_ = 0;
  std::vector<ModelParameter> parameters_;

 protected:
  std::shared_ptr<const CalibrationModel> Configured(const Settings& settings) const override;
};

// The model with its default settings (the registry's entry).
const CalibrationModel& SensorModel();

// The model a mode calibrates: `model` itself, except that the scalar mode with the
// seed's coefficients (the default model, which has no residuals in it) calibrates the
// sensors' own models (SensorModel()).
const CalibrationModel& ModelForMode(const CalibrationModel& model, Mode mode);

}  // namespace gradcomp
