// F in a cancellation-free form, for the derivative-free and population estimators
// (nlopt:*, cmaes). Header-only so that it needs no build change.
//
// The sufficient-statistics form F = Syy - 2<X, YC> + <X, Phi X Q> subtracts numbers of
// size F(0) and so resolves F only to ~1e-16 F(0): a derivative-free method then cannot
// place x closer than ~1e-8 relative to the optimum. With Z the m x (4 + n) data matrix
// of rows [phi~_s^T, y_s^T] and its QR factor R = [R11 R12; 0 R22] (Z^T Z = R^T R),
//   F = || R12 - R11 X C^T ||_F^2 + || R22 ||_F^2,
// whose first term is computed from small numbers near the optimum (error ~ eps^2 F(0)).
// R is accumulated blockwise (TSQR), so the memory does not grow with the sample count.
#pragma once

#include <Eigen/Core>
#include <Eigen/QR>
#include <algorithm>
#include <cstddef>

#include "estimators/problem.hpp"

namespace gradcomp {

class QrObjective {
 public:
  explicit QrObjective(const CalibrationProblem& p) : n_(p.residuals_per_sample()) {
    const int k = 4 + n_;
    constexpr std::size_t kBlock = 512;
    Eigen::MatrixXd r = Eigen::MatrixXd::Zero(0, k);  // current triangular factor (<= k rows)
    for (std::size_t first = 0; first < p.samples(); first += kBlock) {
      const std::size_t count = std::min(kBlock, p.samples() - first);
      Eigen::MatrixXd z(r.rows() + static_cast<Eigen::Index>(count), k);
      z.topRows(r.rows()) = r;
      for (std::size_t i = 0; i < count; ++i) {
        const auto row = r.rows() + static_cast<Eigen::Index>(i);
        const Eigen::Vector4d phi = p.Phi(first + i);
        const Eigen::Matrix<double, 9, 1> y = p.Y(first + i);
        z.block(row, 0, 1, 4) = phi.transpose();
        z.block(row, 4, 1, n_) = y.head(n_).transpose();
      }
      Eigen::HouseholderQR<Eigen::MatrixXd> qr(z);
      const Eigen::Index rows = std::min<Eigen::Index>(z.rows(), k);
      r = qr.matrixQR().topRows(rows).triangularView<Eigen::Upper>();
    }
    Eigen::MatrixXd full = Eigen::MatrixXd::Zero(k, k);
    full.topRows(r.rows()) = r;
    r11_ = full.topLeftCorner(4, 4);
    r12_.leftCols(n_) = full.topRightCorner(4, n_);
    c0_ = full.bottomRightCorner(n_, n_).squaredNorm();
    ct_.leftCols(n_) = p.C().topRows(n_).transpose();
  }

  // F(x), x internal (x[4 g + p] = X[p][g]).
  double Value(const double* x) const {
    const Eigen::Map<const Eigen::Matrix<double, 4, 9>> X(x);
    const Eigen::Matrix<double, 4, 9> a = r12_ - r11_ * (X * ct_);
    return a.squaredNorm() + c0_;
  }

  // F(x) and, when g is not null, dF/dx (36, same layout).
  double ValueAndGradient(const double* x, double* g) const {
    const Eigen::Map<const Eigen::Matrix<double, 4, 9>> X(x);
    const Eigen::Matrix<double, 4, 9> a = r12_ - r11_ * (X * ct_);
    if (g) {
      Eigen::Map<Eigen::Matrix<double, 4, 9>> G(g);
      G.noalias() = -2.0 * (r11_.transpose() * a) * ct_.transpose();
    }
    return a.squaredNorm() + c0_;
  }

 private:
  int n_;
  Eigen::Matrix4d r11_ = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 9> r12_ = Eigen::Matrix<double, 4, 9>::Zero();
  Eigen::Matrix<double, 9, 9> ct_ = Eigen::Matrix<double, 9, 9>::Zero();  // C^T, columns >= n zero
  double c0_ = 0.0;
};

}  // namespace gradcomp
