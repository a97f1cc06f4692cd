#include "estimators/online_least_squares.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace gradcomp {

const char* ToString(OnlineKind k) { return k == OnlineKind::kKalman ? "kalman" : "rls"; }

OnlineLeastSquares::OnlineLeastSquares(Eigen::VectorXd x0, Eigen::MatrixXd p0, OnlineOptions options)
    : options_(std::move(options)), x_(std::move(x0)), p_(std::move(p0)) {
  const Eigen::Index n = x_.size();
  if (p_.rows() != n || p_.cols() != n) throw std::invalid_argument("online least squares: P0 is not n x n");
  if (!x_.allFinite() || !p_.allFinite()) throw std::invalid_argument("online least squares: x0 or P0 not finite");
  if (!(options_.sigma > 0) || !std::isfinite(options_.sigma))
    throw std::invalid_argument("online least squares: sigma must be > 0");
  if (options_.kind == OnlineKind::kRecursiveLeastSquares) {
    if (!(options_.forgetting > 0 && options_.forgetting <= 1))
      throw std::invalid_argument("online least squares: forgetting must be in (0, 1]");
  } else {
    if (options_.drift_variance_per_s.size() != n || !options_.drift_variance_per_s.allFinite() ||
        (options_.drift_variance_per_s.array() < 0).any())
      throw std::invalid_argument("online least squares: drift variance needs n finite entries >= 0");
  }
  if (!(options_.null_tolerance >= 0 && options_.null_tolerance < 1))
    throw std::invalid_argument("online least squares: null_tolerance must be in [0, 1)");
  p_ = 0.5 * (p_ + p_.transpose()).eval();
  // The held directions: P0's eigenvectors of eigenvalue <= tolerance * largest.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(p_);
  const Eigen::VectorXd& w = eig.eigenvalues();  // ascending
  const double tol = options_.null_tolerance * std::max(0.0, w.size() ? w[w.size() - 1] : 0.0);
  Eigen::Index h = 0;
  while (h < w.size() && w[h] <= tol) ++h;
  if (h == 0) return;
  held_ = eig.eigenvectors().leftCols(h);
  const Eigen::MatrixXd kept = eig.eigenvectors().rightCols(n - h);
  p_ = kept * w.tail(n - h).asDiagonal() * kept.transpose();
}

// P projected off the held directions N: (I - N N^T) P (I - N N^T).
void OnlineLeastSquares::ProjectOffHeld() {
  if (held_.cols() == 0) return;
  const Eigen::MatrixXd pn = p_ * held_;  // n x h
  p_ -= pn * held_.transpose() + held_ * pn.transpose() - held_ * (held_.transpose() * pn) * held_.transpose();
}

void OnlineLeastSquares::Update(const Eigen::MatrixXd& a, const Eigen::VectorXd& y, double dt) {
  const Eigen::Index n = x_.size(), m = a.rows();
  if (a.cols() != n || y.size() != m) throw std::invalid_argument("online least squares: A or y of the wrong size");
  // Predict.
  if (options_.kind == OnlineKind::kRecursiveLeastSquares) {
    if (options_.forgetting < 1) {
      p_ /= options_.forgetting;
      ProjectOffHeld();
    }
  } else if (dt > 0) {
    p_.diagonal() += options_.drift_variance_per_s * dt;
  }
  // Update: S = A P A^T + sigma^2 I (m x m), K = P A^T S^-1.
  const Eigen::MatrixXd pat = p_ * a.transpose();  // n x m
  Eigen::MatrixXd s = a * pat;
  s.diagonal().array() += options_.sigma * options_.sigma;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(s);
  const Eigen::MatrixXd kt = ldlt.solve(pat.transpose());  // K^T (m x n)
  x_ += kt.transpose() * (y - a * x_);
  // P = P - K S K^T = P - (P A^T) K^T.
  p_.noalias() -= pat * kt;
  p_ = 0.5 * (p_ + p_.transpose()).eval();
  ++samples_;
}

}  // namespace gradcomp
