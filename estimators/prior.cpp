#include "estimators/prior.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <memory>

#include "estimators/calibration_model.hpp"
#include "estimators/pseudo_inverse.hpp"

namespace gradcomp {

namespace {
// p = T x: the columns of T are FromInternal of the unit vectors (linear for every model).
Eigen::MatrixXd InternalToPhysical(const CalibrationModel& model) {
  const int d = model.Dimension();
  Eigen::MatrixXd t(d, d);
  for (int i = 0; i < d; ++i) t.col(i) = model.FromInternal(Eigen::VectorXd::Unit(d, i));
  return t;
}
}  // namespace

void CheckPrior(const GaussianPrior& prior, const CalibrationModel& model) {
  const std::string& src = prior.source;
  if (prior.model != model.Name())
    throw InputError(fmt::format("{}: key \"model\": the prior is of model '{}', the calibration's model is '{}'; "
                                 "a prior applies only to the same model",
                                 src, prior.model, model.Name()));
  const int d = model.Dimension();
  if (prior.mean.size() != d || prior.covariance.rows() != d || prior.covariance.cols() != d)
    throw InputError(fmt::format("{}: the prior has {} parameters and a {} x {} covariance; model '{}' has {} "
                                 "parameters (other model settings?)",
                                 src, prior.mean.size(), prior.covariance.rows(), prior.covariance.cols(),
                                 model.Name(), d));
  if (!prior.mean.allFinite()) throw InputError(fmt::format("{}: the prior's parameters are not all finite", src));
  if (!prior.covariance.allFinite())
    throw InputError(fmt::format("{}: the prior's covariance is not all finite", src));
  const double scale = prior.covariance.cwiseAbs().maxCoeff();
  if (!(scale > 0))
    throw InputError(fmt::format("{}: the prior's covariance is zero (sigma_nT {:g}): it carries no usable "
                                 "uncertainty; expected a positive variance (calibrate it with --sigma > 0)",
                                 src, prior.sigma_nT));
  if ((prior.covariance - prior.covariance.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale)
    throw InputError(fmt::format("{}: the prior's covariance is not symmetric", src));
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(prior.covariance);
  if (es.eigenvalues().minCoeff() < -1e-8 * es.eigenvalues().cwiseAbs().maxCoeff())
    throw InputError(fmt::format("{}: the prior's covariance has a negative eigenvalue {:g} (largest {:g}): "
                                 "expected a positive semi-definite matrix",
                                 src, es.eigenvalues().minCoeff(), es.eigenvalues().cwiseAbs().maxCoeff()));
}

PriorTerm::PriorTerm(const CalibrationModel& model, const GaussianPrior& prior, double weight, double eig_tol)
    : source_(prior.source), weight_(weight) {
  const int d = model.Dimension();
  x0_ = model.ToInternal(prior.mean);
  // Sigma0_x = T^-1 Sigma0 T^-T; T is a scaling (possibly permuted), so well conditioned.
  const Eigen::MatrixXd t = InternalToPhysical(model);
  const Eigen::MatrixXd tinv = t.inverse();
  Eigen::MatrixXd s = tinv * prior.covariance * tinv.transpose();
  s = 0.5 * (s + s.transpose());
  const DynamicPseudoInverse e = PseudoInverseOfSymmetricDynamic(s, eig_tol);
  i0_ = 0.5 * (e.inverse + e.inverse.transpose());
  rank_ = e.rank;
  lambda_ = weight_ * i0_;
  // U = diag(sqrt(weight / lambda_i)) V^T over the kept eigenvalues of Sigma0_x.
  u_.resize(rank_, d);
  int k = 0;
  for (int i = 0; i < d; ++i)
    if (e.kept[i] > 0) u_.row(k++) = std::sqrt(weight_ / e.eigenvalues[i]) * e.eigenvectors.col(i).transpose();
}

double PriorTerm::Value(const double* x, double* grad) const {
  const int d = dimension();
  const Eigen::VectorXd dx = Eigen::Map<const Eigen::VectorXd>(x, d) - x0_;
  const Eigen::VectorXd ld = lambda_ * dx;
  if (grad) Eigen::Map<Eigen::VectorXd>(grad, d) += 2.0 * ld;
  return dx.dot(ld);
}

void PriorTerm::Residuals(const double* x, double* r, double* jac) const {
  const int d = dimension();
  const Eigen::VectorXd dx = Eigen::Map<const Eigen::VectorXd>(x, d) - x0_;
  Eigen::Map<Eigen::VectorXd>(r, rank_) = u_ * dx;
  if (jac) Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(jac, rank_, d) = u_;
}

}  // namespace gradcomp
