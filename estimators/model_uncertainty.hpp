// Identifiability and the Cramer-Rao bound for any calibration model, from its
// per-sample Jacobian at an estimate (internal coordinates x):
//   design information     J^T J = sum_s J_s^T J_s              (rank, singular values)
//   Fisher information     I = sum_s J_s^T Sigma^-1 J_s / sigma^2
// with Sigma the difference algorithm's residual noise covariance per unit sigma^2
// (uncertainty.hpp: ResidualNoiseCovariance). The bound on the identifiable subspace is
// I^+; the unobservable directions are the null space of J^T J, named in the model's
// own parameters. For the coefficients model J_s = -(C kron phi~_s^T), so J^T J =
// Q kron Phi and I = (Q~ kron Phi) / sigma^2: the closed forms of uncertainty.hpp are
// the linear special case (a test checks that both agree).
// With a prior on the problem (prior.hpp): the design information is J^T J + Lambda
// (the rank with the prior; full when the prior covers the data's null space) and the
// posterior information I + I0 (I0 = Sigma0^+ in internal coordinates), so the bound is
// (I + I0)^+: the Bayesian (van Trees) bound of the MAP estimate.
#pragma once

#include <string>
#include <vector>

#include "estimators/calibration_model.hpp"

namespace gradcomp {

struct ModelIdentifiability {
  double rank_tol = 0;
  int dimension = 0;
  int rank = 0;       // with the prior, when the problem has one
  int data_rank = 0;  // of the data alone (rank when there is no prior)
  // Of the scaled design J (with the prior: of J^T J + Lambda), descending; for a model
  // that equilibrates its design, of the design with equilibrated columns (as lls).
  std::vector<double> singular_values;
  double condition = 0;                 // largest / smallest counted singular value
  Eigen::MatrixXd null_space;           // internal coordinates, orthonormal columns
  Eigen::MatrixXd projector;            // onto the identifiable subspace (internal)
  std::vector<std::string> unobservable;  // one line per null direction, in the model's names
};
ModelIdentifiability AnalyzeModelIdentifiability(const ModelProblem& p, const Eigen::VectorXd& x,
                                                 double rank_tol = 1e-7);

// sum_s tr(Sigma_s): the residuals' noise variance per unit sigma^2 summed over the
// samples, at internal x (the model's own per-sample covariance, or the mode's), so that
// E F ~ sigma^2 (that - rank) for white noise (to first order).
double ResidualNoiseTrace(const ModelProblem& p, const Eigen::VectorXd& x);

struct ModelCramerRao {
  double sigma_nT = 0;
  Eigen::MatrixXd fisher_internal;      // per unit sigma^2: sum J^T Sigma^-1 J (the data's)
  Eigen::MatrixXd prior_information_internal;  // I0 (zero without a prior)
  // sigma^2 (fisher + sigma^2 I0)^+ = (fisher / sigma^2 + I0)^+, on the identifiable subspace
  Eigen::MatrixXd covariance_internal;
  Eigen::MatrixXd covariance;           // the same in the model's parameters and units
  double mse_internal = 0;              // trace of covariance_internal
};
ModelCramerRao ModelCramerRaoBound(const ModelProblem& p, const Eigen::VectorXd& x, double sigma_nT,
                                   double rank_tol = 1e-7);

}  // namespace gradcomp
