#include "estimators/lls.hpp"

#include <fmt/format.h>

#include "estimators/pseudo_inverse.hpp"
#include "estimators/registry.hpp"

namespace gradcomp {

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
  const SymmetricPseudoInverse<4> phi_pinv = PseudoInverseOfSymmetric<4>(phi, eig_tol);
  const SymmetricPseudoInverse<9> q_pinv = PseudoInverseOfSymmetric<9>(q, eig_tol);
  s.rank_phi = phi_pinv.rank, s.phi_eigenvalues = phi_pinv.eigenvalues;
  s.rank_q = q_pinv.rank, s.q_eigenvalues = q_pinv.eigenvalues;
  const Eigen::Matrix<double, 4, 9> x = phi_pinv.inverse * rhs * q_pinv.inverse;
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
