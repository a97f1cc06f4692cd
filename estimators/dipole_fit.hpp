// Multi-sample nonlinear least-squares fit of one dipole's position and moment to the
// readings of the N sensors (the seed's four, or any array of model/array_geometry.hpp)
// over a window of samples (Ceres, Levenberg-Marquardt),
// started from the closed form (model/localisation.hpp), with the covariance of the
// estimate from the Gauss-Newton information J^T J at the solution.
//
// The fit frame: sample s places the array centroid at origin_m with the rotation
// body_to_frame, so sensor i sits at x_si = origin_m + R_s (p_i - centroid). With the
// defaults (origin 0, R = I) the fit frame is the body frame about the centroid and
// the target is taken as fixed relative to the array over the window; with the
// vehicle's poses (R = body-to-NED, origin = the centroid in NED) it is the world
// frame and the target is fixed in the world.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/common.hpp"
#include "model/localisation.hpp"

namespace gradcomp {

struct DipoleFitSample {
  std::vector<Vec3> b_nT;  // the N readings, body frame (compensated or not)
  Vec3 background_nT = Vec3::Zero();  // body frame; used with DipoleFitData::kFields
  Mat3 body_to_frame = Mat3::Identity();
  Vec3 origin_m = Vec3::Zero();  // the array centroid in the fit frame
};

enum class DipoleFitData {
  // 3 N residuals per sample: B_i - (R_s^T B_dip(x_si) + background), each / sigma.
  kFields,
  // 3 (N - 1) per sample: the differences B_i - B_1 (i = 2..N), whitened for their
  // shared B_1 noise (covariance sigma^2 (I + 1 1^T) per axis). Needs no background and ignores
  // any field uniform over the array (sensor 1's own interference included), but a
  // single sample then does not determine all six unknowns: use a moving window.
  kDifferences,
};
const char* ToString(DipoleFitData d);
// The differences' whitening W = I - 1 1^T / c, the symmetric inverse square root of
// their covariance I + 1 1^T ((N - 1) x (N - 1)): c = (N - 1) / (1 - 1 / sqrt(N)), 6 for
// the seed's four sensors.
double DifferenceWhiteningDivisor(int sensors);

struct DipoleFitOptions {
  DipoleFitData data = DipoleFitData::kFields;
  // White noise per axis per sensor (nT). 0: estimated from the residual,
  // sigma^2 = RSS / (residuals - 6), and the covariance scaled by it.
  double sigma_nT = 0.0;
  int max_iterations = 100;
  // Also start from the best point of a coarse grid of positions about the window (each
  // with its least-squares moment, the model being linear in the moment) and keep the
  // solve that ends lower: robust to a closed-form start spoilt by a field the
  // background estimate does not remove (sensor 1's own interference).
  bool grid_start = true;
  void Validate(const std::string& prefix = "") const;  // throws InputError
};

struct DipoleFitResult {
  bool converged = false;
  std::string message;  // Ceres' summary message
  int iterations = 0;
  Vec3 position_m = Vec3::Zero();  // fit frame
  Vec3 moment_Am2 = Vec3::Zero();  // fit frame
  // Covariance of (position_m, moment_Am2): sigma^2 (J^T J)^-1 with J the Jacobian of
  // the unwhitened-by-sigma residuals; the Cramer-Rao bound when sigma is the truth.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double sigma_nT = 0.0;          // the sigma used (given or estimated)
  double residual_rms_nT = 0.0;   // sqrt(RSS / residuals), RSS in nT^2 (whitened)
  int residuals = 0;
};

// The geometry a fit needs: the sensor positions in the body frame (their centroid is
// the reference point).
// InputError for a window without samples or a sample whose readings are not one per
// position.
DipoleFitResult FitDipole(const std::vector<DipoleFitSample>& window, const std::vector<Vec3>& positions_m,
                          const Vec3& start_position_m, const Vec3& start_moment_Am2,
                          const DipoleFitOptions& opt = {});
DipoleFitResult FitDipole(const std::vector<DipoleFitSample>& window, const std::array<Vec3, 4>& positions_m,
                          const Vec3& start_position_m, const Vec3& start_moment_Am2,
                          const DipoleFitOptions& opt = {});

// A start for FitDipole: the closed form at every sample (tensor from the difference
// algorithm, field at the centroid minus background_nT), mapped into the fit frame, and
// the component-wise median of the located ones. False when none is located.
// Four sensors spanning three dimensions: the seed's difference algorithm; any other
// array: its fitted symmetric traceless tensor and the mean reading (it must see the
// whole tensor: InputError otherwise).
bool ClosedFormStart(const std::vector<DipoleFitSample>& window, const std::vector<Vec3>& positions_m,
                     const LocateOptions& lo, Vec3* position_m, Vec3* moment_Am2);
bool ClosedFormStart(const std::vector<DipoleFitSample>& window, const std::array<Vec3, 4>& positions_m,
                     const LocateOptions& lo, Vec3* position_m, Vec3* moment_Am2);

}  // namespace gradcomp
