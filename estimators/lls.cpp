#include "estimators/lls.hpp"

#include <fmt/format.h>

#include "estimators/pseudo_inverse.hpp"
#include "estimators/registry.hpp"

namespace gradcomp {

namespace {

// Settings of lls and gls: rank_tol (relative singular-value tolerance, default 1e-7).
struct ClosedFormSettings {
  double rank_tol = 1e-7;

  static ClosedFormSettings Read(const std::string& name, const Settings& s) {
    s.RejectUnknown(name, {"rank_tol"});
    ClosedFormSettings c;
    c.rank_tol = s.Number("rank_tol", c.rank_tol);
    return c;
  }
  bool IsValid(std::string* error) const {
    if (rank_tol > 0 && rank_tol < 1) return true;
    if (error) *error = fmt::format("rank_tol must be in (0, 1), got {}", rank_tol);
    return false;
  }
};

}  // namespace

void ClosedFormEstimator::CheckOptions(const EstimatorOptions& o) const {
  CheckGenericOptions(o);
  TypedSettings<ClosedFormSettings>(info_.name, o.settings);
}

ClosedFormEstimator::ClosedFormEstimator(EstimatorInfo info, Solver solve)
    : info_(std::move(info)), solve_(solve) {}

EstimatorSummary ClosedFormEstimator::DoSolve(const CalibrationProblem& p, const EstimatorOptions& o, const Bounds&) {
  const double tol = TypedSettings<ClosedFormSettings>(info_.name, o.settings).rank_tol;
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
