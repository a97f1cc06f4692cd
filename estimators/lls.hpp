// Linear least squares: the minimum-norm solution of the normal equations, exploiting
// their Kronecker structure (see problem.hpp): grad F = 0  <=>  Phi X Q = Y C, so
// X = Phi^+ (Y C) Q^+, with a 4x4 Gram matrix Phi shared by all right-hand sides and a
// fixed 9x9 map Q = C^T C of the mode and array. rank = rank(Phi) * rank(Q): at most
// 4 x 4 = 16 in constraint mode (Q has rank 4), 36 in reference mode.
#pragma once

#include "estimators/estimator.hpp"

namespace gradcomp {

struct LlsSolution {
  Vector36 x;       // internal coordinates
  int rank = 0;     // rank(Phi) * rank(Q)
  int rank_phi = 0, rank_q = 0;
  Eigen::Vector4d phi_eigenvalues;              // ascending
  Eigen::Matrix<double, 9, 1> q_eigenvalues;    // ascending
};

// Minimum-norm solution of Phi X Q = rhs (Phi 4x4, Q 9x9 symmetric positive
// semi-definite): X = Phi^+ rhs Q^+, with the numerical ranks. Shared by lls and gls.
LlsSolution SolveKroneckerMinNorm(const Eigen::Matrix4d& phi, const Eigen::Matrix<double, 4, 9>& rhs,
                                  const Eigen::Matrix<double, 9, 9>& q, double rank_tol);

// The settings of lls and gls (rank_tol, ridge).
const SettingTable& ClosedFormSettingTable();

// The closed-form estimators (lls, gls): one solve, settings rank_tol and ridge
// (lambda >= 0: minimise F + lambda |p|^2, p the model's parameters in physical units;
// through the dense path below, also for the coefficients), bounds ignored.
class ClosedFormEstimator final : public Estimator {
 public:
  using Solver = LlsSolution (*)(const CalibrationProblem&, double rank_tol);
  ClosedFormEstimator(EstimatorInfo info, Solver solve);
  const EstimatorInfo& Info() const override { return info_; }
  // Statistics pass and one 4x4 / 9x9 solve.
  double PlannedSeconds(long long samples, const EstimatorOptions&) const override {
    return 1e-5 + 4e-8 * static_cast<double>(samples);
  }

 protected:
  EstimatorSummary DoSolveModel(const ModelProblem& p, const EstimatorOptions& o, const ParameterBounds&) override;

 public:
  void CheckOptions(const EstimatorOptions& o) const override;

 private:
  EstimatorInfo info_;
  Solver solve_;
};

// Any other model: the minimum-norm solution of its normal equations (affine models:
// H z = -g from the dense statistics) or, for nonlinear models, Gauss-Newton from zero
// with minimum-norm steps and step halving (a local optimum). Internal coordinates.
// gls runs the same: for the eddy model every residual group has the same regressors
// [phi~; dB1'/dt] as well, so generalised and ordinary least squares coincide; for the
// physical model the difference-algorithm weighting is not applied.
struct GenericLlsResult {
  Eigen::VectorXd x;
  int rank = 0;
  long long iterations = 0;
  bool converged = true;
  std::string message;
};
// With a prior on p (prior.hpp) its term is part of the objective and of the Hessian:
// for affine models the augmented normal equations (H + Lambda) x = -g + Lambda x0, the
// MAP estimate. ridge > 0 minimises F + ridge |p|^2 (p the model's parameters in physical units;
// MagNav.jl's lambda for Tolles-Lawson): (H + ridge T^T T) x = -g for affine models.
GenericLlsResult SolveModelLeastSquares(const ModelProblem& p, double rank_tol, long long max_iterations,
                                        double ridge = 0.0);

// rank_tol: relative tolerance on singular values of the (scaled) design: an
// eigenvalue of Phi or Q counts when it exceeds rank_tol^2 times the largest.
LlsSolution SolveLeastSquaresMinNorm(const CalibrationProblem& p, double rank_tol = 1e-7);

}  // namespace gradcomp
