// Online calibration of an affine model: its parameters follow the data row by row.
//
// The model (calibration_model.hpp) gives, per sample s, residuals affine in the
// internal parameters x: r_s = y_s - A_s x (A_s m x n, y_s m). Two estimators follow x
// through the samples, both started from a prior calibration (mean x0, covariance P0)
// and both the same recursion, a Kalman filter whose state is x:
//
//   predict   P- = P / lambda            (recursive least squares, forgetting lambda)
//             P- = P + Q dt              (Kalman filter, random walk of rate Q)
//   update    S = A P- A^T + sigma^2 I,  K = P- A^T S^-1,
//             x = x + K (y - A x),       P = P- - K S K^T.
//
// What each one estimates. Recursive least squares with forgetting lambda in (0, 1]
// minimises, after T samples,
//   sum_t lambda^(T-t) |y_t - A_t x|^2 / sigma^2 + lambda^T (x - x0)^T P0^-1 (x - x0),
// i.e. its information matrix is P_T^-1 = lambda^T P0^-1 + sum_t lambda^(T-t) A_t^T A_t
// / sigma^2: an exponential window of about 1 / (1 - lambda) samples; lambda = 1 is the
// batch least-squares estimate with the prior (the MAP estimate), and without a prior
// (P0 -> infinity) the batch least-squares estimate itself. The Kalman filter takes the
// parameters for a random walk, x_t = x_(t-1) + w_t with w_t ~ N(0, Q dt): Q from a
// stated drift rate (per unit of time, in internal units squared), P its posterior
// covariance when the model's noise is sigma^2 I, so that its normalised estimation
// error (x - x_true)^T P^-1 (x - x_true) is chi-squared with n degrees of freedom.
//
// A prior that holds some directions exactly (P0 singular: a calibration in the
// constraint mode knows 16 of the 36 coefficients' combinations, and its covariance is
// zero on the other 20) keeps them held: in exact arithmetic P stays zero there (the
// data's gain has no component in them), but rounding leaves ~1e-16 relative there,
// which forgetting would multiply by lambda^-t without bound (covariance windup: after
// 2700 rows at lambda = 0.95, by 1e60). So the eigenvectors of P0 below null_tolerance
// times its largest eigenvalue are held: P0 is zero on them and, with forgetting, P is
// projected off them after each prediction (O(n^2 h) for h held directions).
//
// Cost per sample: O(n^2 m) (P- A^T, then the rank-m downdate K S K^T), independent
// of the samples seen; memory O(n^2). The covariance is kept symmetric after each update.
#pragma once

#include <Eigen/Core>

namespace gradcomp {

enum class OnlineKind {
  kRecursiveLeastSquares,  // forgetting factor lambda
  kKalman,                 // random walk of stated rate
};
const char* ToString(OnlineKind k);  // "rls", "kalman"

struct OnlineOptions {
  OnlineKind kind = OnlineKind::kRecursiveLeastSquares;
  double forgetting = 1.0;  // rls: lambda in (0, 1]
  // kalman: the random walk's variance per unit of time of each internal parameter
  // (n entries, >= 0; the square of its drift rate in internal units).
  Eigen::VectorXd drift_variance_per_s;
  double sigma = 1.0;  // noise standard deviation of one residual (> 0)
  // Eigenvalues of P0 at most this times its largest are held directions (see above).
  double null_tolerance = 1e-14;
};

class OnlineLeastSquares {
 public:
  // x0 (n) and P0 (n x n, symmetric positive semi-definite: a zero variance holds that
  // direction at x0). Throws std::invalid_argument for a bad size or option.
  OnlineLeastSquares(Eigen::VectorXd x0, Eigen::MatrixXd p0, OnlineOptions options);

  // One sample: its residual rows r = y - A x (A m x n, y m), dt the time since the
  // previous sample (the Kalman filter's prediction; ignored by rls).
  void Update(const Eigen::MatrixXd& a, const Eigen::VectorXd& y, double dt = 0.0);

  const Eigen::VectorXd& x() const { return x_; }
  const Eigen::MatrixXd& covariance() const { return p_; }
  long long samples() const { return samples_; }
  const OnlineOptions& options() const { return options_; }
  int held_directions() const { return static_cast<int>(held_.cols()); }

 private:
  void ProjectOffHeld();
  OnlineOptions options_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd p_;
  Eigen::MatrixXd held_;  // n x h, orthonormal: the prior's held directions
  long long samples_ = 0;
};

}  // namespace gradcomp
