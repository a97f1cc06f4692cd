#include "estimators/lls.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "estimators/registry.hpp"

namespace gradcomp {

namespace {

// Moore-Penrose pseudo-inverse of a symmetric positive semi-definite matrix.
template <int N>
Eigen::Matrix<double, N, N> PseudoInverse(const Eigen::Matrix<double, N, N>& m, double eig_tol,
                                          int* rank, Eigen::Matrix<double, N, 1>* eigenvalues) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> es(m);
  const auto& ev = es.eigenvalues();
  *eigenvalues = ev;
  const double cut = eig_tol * std::max(ev.cwiseAbs().maxCoeff(), 0.0);
  Eigen::Matrix<double, N, 1> inv = Eigen::Matrix<double, N, 1>::Zero();
  *rank = 0;
  for (int i = 0; i < N; ++i)
    if (ev[i] > cut && ev[i] > 0) inv[i] = 1.0 / ev[i], ++*rank;
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}

}  // namespace

ClosedFormEstimator::ClosedFormEstimator(EstimatorInfo info, Solver solve)
    : info_(std::move(info)), solve_(solve) {}

EstimatorSummary ClosedFormEstimator::DoSolve(const CalibrationProblem& p, const EstimatorOptions& o, const Bounds&) {
  o.settings.RejectUnknown(info_.name, {"rank_tol"});
  const double tol = o.settings.Number("rank_tol", 1e-7);
  if (!(tol > 0 && tol < 1)) throw InputError(fmt::format("estimator '{}': rank_tol must be in (0, 1)", info_.name));
  const LlsSolution s = solve_(p, tol);
  EstimatorSummary sum;
  sum.status = SolveStatus::kConverged;
  sum.theta = CalibrationProblem::FromInternal(s.x);
  sum.iterations = sum.evaluations = 1;
  sum.rank = s.rank;
  sum.message = fmt::format("rank(Phi) {} x rank(Q) {}", s.rank_phi, s.rank_q);
  return sum;
}


LlsSolution SolveKroneckerMinNorm(const Eigen::Matrix4d& phi, const Eigen::Matrix<double, 4, 9>& rhs,
                                  const Eigen::Matrix<double, 9, 9>& q, double rank_tol) {
  LlsSolution s;
  const double eig_tol = rank_tol * rank_tol;
  const Eigen::Matrix4d phi_pinv = PseudoInverse<4>(phi, eig_tol, &s.rank_phi, &s.phi_eigenvalues);
  const Eigen::Matrix<double, 9, 9> q_pinv = PseudoInverse<9>(q, eig_tol, &s.rank_q, &s.q_eigenvalues);
  const Eigen::Matrix<double, 4, 9> x = phi_pinv * rhs * q_pinv;
  s.x = Eigen::Map<const Vector36>(x.data());
  s.rank = s.rank_phi * s.rank_q;
  return s;
}

LlsSolution SolveLeastSquaresMinNorm(const CalibrationProblem& p, double rank_tol) {
  return SolveKroneckerMinNorm(p.Gram(), p.YC(), p.Q(), rank_tol);
}

void RegisterLls(EstimatorRegistry& r) {
  const EstimatorInfo info{"lls", "linear least squares, minimum-norm when rank-deficient (4x4 Gram, O(m))",
                           /*uses_bounds=*/false, /*needs_box=*/false, /*stochastic=*/false};
  r.Add(info, [info](const std::string&) {
    return std::make_unique<ClosedFormEstimator>(info, &SolveLeastSquaresMinNorm);
  });
}

}  // namespace gradcomp
