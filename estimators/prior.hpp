// A Gaussian prior on a model's parameters (issue 18): the maximum a-posteriori (MAP)
// estimate that combines an earlier calibration N(p0, Sigma0) with new data, e.g. a
// quiet-area calibration before a mission with the mission's constraint-mode data after
// the permanent magnetisation drifted.
//
// Weight. The data objective F(x) = sum_s |r_s|^2 (calibration_model.hpp) is
// unweighted, in the residuals' units ((nT/m)^2 for the gradiometer's modes), while the
// noise of sample s's residuals is sigma^2 Sigma_s, Sigma_s per unit sigma^2
// (uncertainty.hpp: the difference algorithm's covariance, or the model's own). Taking
// the residuals as white with their mean variance sigma^2 v,
//   v = sum_s tr(Sigma_s) / (m n)        (ResidualNoiseTrace / (samples x residuals)),
// the negative log-posterior times sigma^2 v is
//   F(x) + (x - x0)^T Lambda (x - x0),   Lambda = sigma^2 v I0,   I0 = Sigma0_x^+,
// in the model's internal coordinates x (x0 = ToInternal(p0); Sigma0_x = T^-1 Sigma0
// T^-T for p = T x). Attached to a ModelProblem (SetPrior), this is what Objective,
// ObjectiveAndGradient and Hessian return, and every estimator minimises it; the
// per-sample estimators (ceres) add one residual block r_p = U (x - x0), U^T U =
// Lambda. A prior calibrated with the same sigma as the data's has Sigma0 = sigma^2
// I_prior^+, so Lambda = v I_prior: the MAP does not depend on the value of sigma then.
//
// A rank-deficient Sigma0 (a constraint-mode calibration: 16 of 36 directions) gives
// information on its range only (the pseudo-inverse, eigenvalues below eig_tol times
// the largest count as zero): the prior says nothing along its null space.
//
// The posterior information (model_uncertainty.hpp) is the data's Fisher information
// plus I0; the design information J^T J + Lambda gives the rank with the prior.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

namespace gradcomp {

class CalibrationModel;
class ModelProblem;

// An earlier calibration as a prior, in the model's parameters and physical units.
struct GaussianPrior {
  std::string source;          // where it came from (a coefficients file), for messages
  std::string model;           // the calibration model's name
  Eigen::VectorXd mean;        // p0 (the coefficients model: theta in SPEC order)
  Eigen::MatrixXd covariance;  // Sigma0 (d x d), symmetric positive semi-definite
  double sigma_nT = 0;         // the noise sigma the covariance was computed with
};

// Relative eigenvalue tolerance of Sigma0's pseudo-inverse (the square of the rank
// tolerance 1e-7 used on singular values elsewhere).
inline constexpr double kPriorEigenTolerance = 1e-14;

// Checks the prior against the model: its name, the dimension, finite values, a
// symmetric covariance with no clearly negative eigenvalue and some positive variance.
// Throws InputError naming the prior's source and what is wrong.
void CheckPrior(const GaussianPrior& prior, const CalibrationModel& model);

// The prior in the model's internal coordinates, with its weight: what ModelProblem adds.
class PriorTerm {
 public:
  // weight: sigma^2 v (PriorWeight). CheckPrior first.
  PriorTerm(const CalibrationModel& model, const GaussianPrior& prior, double weight,
            double eig_tol = kPriorEigenTolerance);
  const std::string& source() const { return source_; }
  int dimension() const { return static_cast<int>(x0_.size()); }
  const Eigen::VectorXd& mean_internal() const { return x0_; }       // x0
  const Eigen::MatrixXd& information_internal() const { return i0_; }  // I0 = Sigma0_x^+
  const Eigen::MatrixXd& lambda() const { return lambda_; }          // weight I0
  double weight() const { return weight_; }
  int rank() const { return rank_; }  // of Sigma0: the prior's residual count
  // (x - x0)^T Lambda (x - x0); adds its gradient 2 Lambda (x - x0) to *grad if not null.
  double Value(const double* x, double* grad) const;
  // r = U (x - x0) (rank() entries); jac (rank() x d, row-major) = U if not null.
  void Residuals(const double* x, double* r, double* jac) const;

 private:
  std::string source_;
  Eigen::VectorXd x0_;
  Eigen::MatrixXd i0_, lambda_, u_;
  double weight_ = 0;
  int rank_ = 0;
};

// In prior_weight.cpp (they need the residuals' noise, model_uncertainty.hpp):
// sigma^2 v of the data problem p (its prior not counted), v at internal x.
double PriorWeight(const ModelProblem& p, double sigma_nT, const Eigen::VectorXd& x);

// Checks the prior, weighs it for p's data at the prior's mean and attaches it to p.
void AttachPrior(ModelProblem& p, const GaussianPrior& prior, double sigma_nT);

}  // namespace gradcomp
