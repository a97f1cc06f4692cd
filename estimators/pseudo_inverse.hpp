// The Moore-Penrose pseudo-inverse of a small symmetric positive semi-definite matrix
// (the 4x4 Gram matrix Phi and the 9x9 mode map Q of problem.hpp) from its
// eigen-decomposition, with the numerical rank and the projector onto the range.
// Shared by lls (the min-norm solution) and uncertainty (identifiability, CRLB).
#pragma once

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

namespace gradcomp {

template <int N>
struct SymmetricPseudoInverse {
  Eigen::Matrix<double, N, N> inverse;       // the pseudo-inverse
  Eigen::Matrix<double, N, N> projector;     // onto the range (the kept eigenvectors)
  Eigen::Matrix<double, N, 1> eigenvalues;   // ascending
  Eigen::Matrix<double, N, N> eigenvectors;  // columns, in the order of eigenvalues
  Eigen::Matrix<double, N, 1> kept;          // 1 where an eigenvalue counts, else 0
  int rank = 0;
};

// An eigenvalue counts when it is positive and exceeds eig_tol times the largest
// magnitude (eig_tol = rank_tol^2 for a rank tolerance on singular values).
template <int N>
SymmetricPseudoInverse<N> PseudoInverseOfSymmetric(const Eigen::Matrix<double, N, N>& m, double eig_tol) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> es(m);
  SymmetricPseudoInverse<N> p;
  p.eigenvalues = es.eigenvalues();
  p.eigenvectors = es.eigenvectors();
  const double cut = eig_tol * p.eigenvalues.cwiseAbs().maxCoeff();
  Eigen::Matrix<double, N, 1> inv = Eigen::Matrix<double, N, 1>::Zero();
  p.kept.setZero();
  for (int i = 0; i < N; ++i)
    if (p.eigenvalues[i] > cut && p.eigenvalues[i] > 0) inv[i] = 1.0 / p.eigenvalues[i], p.kept[i] = 1.0, ++p.rank;
  p.inverse = p.eigenvectors * inv.asDiagonal() * p.eigenvectors.transpose();
  p.projector = p.eigenvectors * p.kept.asDiagonal() * p.eigenvectors.transpose();
  return p;
}

using DynamicPseudoInverse = SymmetricPseudoInverse<Eigen::Dynamic>;

// The same for a matrix of any size (the models' d x d information matrices).
inline DynamicPseudoInverse PseudoInverseOfSymmetricDynamic(const Eigen::MatrixXd& m, double eig_tol) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m);
  const Eigen::Index n = m.rows();
  DynamicPseudoInverse p;
  p.eigenvalues = es.eigenvalues();
  p.eigenvectors = es.eigenvectors();
  const double cut = n > 0 ? eig_tol * p.eigenvalues.cwiseAbs().maxCoeff() : 0.0;
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(n);
  p.kept = Eigen::VectorXd::Zero(n);
  for (Eigen::Index i = 0; i < n; ++i)
    if (p.eigenvalues[i] > cut && p.eigenvalues[i] > 0) inv[i] = 1.0 / p.eigenvalues[i], p.kept[i] = 1.0, ++p.rank;
  p.inverse = p.eigenvectors * inv.asDiagonal() * p.eigenvectors.transpose();
  p.projector = p.eigenvectors * p.kept.asDiagonal() * p.eigenvectors.transpose();
  return p;
}

}  // namespace gradcomp
