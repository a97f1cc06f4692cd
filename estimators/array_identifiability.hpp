// Identifiability and the Cramer-Rao bound of the compensation model on an N-sensor array
// (issue 19): coefficients k_i1 (3 x 3) and b_i1 (3) for each sensor i = 2 ... N, 12 (N - 1)
// unknowns (the seed's 36 for N = 4, eq. 14-17).
//
// Model. Per sample s the measured differences are B'_i - B'_1 = G_s r_i + m_i,s with the
// interference m_i = k_i1 B1' + b_i1 (seed eq. 14): stacked like ArrayGeometry::
// Differences, m[(N - 1) r + i - 2] = x_g^T phi~ with group g = (N - 1) r + i - 2 (field
// component r, baseline i) and x_g = (k_i1[r][0..2], b_i1[r]) scaled as CalibrationProblem
// (k / 1e-3, b / 10 nT), phi~ = [B1' 1e-3; 10]. For N = 4 the groups are the seed's
// M[r][j] (problem.hpp) and the internal layout x[4 g + p] is CalibrationProblem's.
// The differences' noise is sigma^2 Omega, Omega = I_3 kron (I + 1 1^T) (array_geometry.hpp).
//
// Modes (the residual functionals L of one sample's 3 (N - 1) differences):
//   reference: G_ref known, L = I: every difference is a residual, 3 (N - 1) per sample.
//     (For N = 4 today's vec(G_m - G_ref) = vec(M a) is an invertible map of these.)
//   constraint: G_s unknown but symmetric and traceless: the residuals are the functionals
//     that annihilate every such field, an orthonormal basis of the left null space of
//     H = (I_3 kron R) T (ArrayGeometry::FitDesign), 3 (N - 1) - rank H per sample. They
//     are 3 (N - 1 - k) redundancy equations (linear dependences among the baselines, k
//     the dimension they span: sum_i c_i r_i = 0 gives sum_i c_i (B_i - B_1) = 0 per
//     component, whatever the field) and 3 k - rank H symmetry and trace equations (4 for a
//     volume: the seed's eq. 19, 1 for a plane: G_xy = G_yx in the plane, 0 for a line).
// With the same regressor phi~ in every equation, the design's information is
// (L^T (L Omega L^T)^-1 L) kron Phi, Phi = sum phi~ phi~^T: rank = (equations per sample)
// x rank Phi, and the bound is sigma^2 times its pseudo-inverse. The code builds the
// stacked design sample by sample and takes its rank and bound numerically; the tests
// compare them with these formulas and, for the trirectangular array, with
// AnalyzeIdentifiability and CramerRaoBound (estimators/uncertainty.hpp).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "estimators/problem.hpp"
#include "model/array_geometry.hpp"

namespace gradcomp {

inline int ArrayUnknowns(int sensors) { return 12 * (sensors - 1); }
// theta order for N sensors, SPEC's for N = 4: k_i1[r][c] at 3 (N - 1) r + 3 (i - 2) + c,
// then b_i1[r] at 9 (N - 1) + (N - 1) r + i - 2.
int ArrayThetaIndexOfInternal(int sensors, int internal_index);
// "k21_xx", "b21_x", ... of a theta index.
std::string ArrayParameterName(int sensors, int theta_index);

struct ArrayModeMap {
  Eigen::MatrixXd l;  // rows: the residual functionals on the 3 (N - 1) differences
  int redundancy_equations = 0;       // constraint: 3 (N - 1 - k)
  int symmetry_trace_equations = 0;   // constraint: 3 k - rank H
};
// Refuses Mode::kScalar and Mode::kIntegrated (InputError).
ArrayModeMap ArrayResidualMap(const ArrayGeometry& geometry, Mode mode);

struct ArrayModeAnalysis {
  Mode mode = Mode::kConstraint;
  int unknowns = 0;                 // 12 (N - 1)
  int equations_per_sample = 0;     // rows of L
  int redundancy_equations = 0, symmetry_trace_equations = 0;
  std::size_t samples = 0;
  int rank = 0;                     // numerical rank of the stacked design
  int rank_phi = 0;                 // rank of Phi (4 for a rich excitation)
  double sigma_nT = 0;
  Eigen::MatrixXd covariance_internal;  // Cramer-Rao bound, x[4 g + p] order
  Eigen::MatrixXd covariance_theta;     // the same in theta order, physical units
  double mse_internal = 0;              // trace of covariance_internal
  double k_rms = 0;                     // sqrt(mean bound variance of the k entries)
  double b_rms_nT = 0;                  // sqrt(mean bound variance of the b entries)
  // Reference mode: the mean over the calibration samples of the trace of the fitted
  // tensor's covariance after compensation, from the coefficients' bound alone
  // ((nT/m)^2; derived: (4 / m) sigma^2 tr FitTensorCovariance). 0 in constraint mode.
  double compensated_tensor_mse = 0;
};

// b1_nT: the reference sensor's readings B1' of the calibration samples (nT).
ArrayModeAnalysis AnalyzeArrayMode(const ArrayGeometry& geometry, Mode mode, const std::vector<Vec3>& b1_nT,
                                   double sigma_nT, double rank_tol = 1e-7);

// Generalised least squares for the coefficients (minimum norm on the unidentifiable
// part), internal x[4 g + p] order: y_s = L (d_s - G_ref r) with d_s the sample's
// differences (ArrayGeometry::Differences of the readings) and, in reference mode, the
// reference tensor's differences removed by the caller (pass d_s - H_ref). Attains the
// bound above when the model is exact.
Eigen::VectorXd SolveArrayGls(const ArrayGeometry& geometry, Mode mode, const std::vector<Vec3>& b1_nT,
                              const std::vector<Eigen::VectorXd>& differences, double rank_tol = 1e-7);
// theta (physical units, theta order) of internal x.
Eigen::VectorXd ArrayThetaFromInternal(int sensors, const Eigen::VectorXd& x);

// A rich excitation: B1' = R_s^T B_e for uniformly random attitudes R_s in an earth field
// of field_nT (uniform directions on the sphere), seeded.
std::vector<Vec3> RandomAttitudeExcitation(std::size_t samples, std::uint64_t seed, double field_nT = 50000.0);

}  // namespace gradcomp
