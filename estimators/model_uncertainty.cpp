#include "estimators/model_uncertainty.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <Eigen/QR>

#include "estimators/pseudo_inverse.hpp"
#include "estimators/uncertainty.hpp"

namespace gradcomp {

namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// sum_s J_s^T W_s J_s: W_s = identity when w is null, else *w, or the inverse of the
// model's own covariance of sample s when it has one (per_sample).
Eigen::MatrixXd Information(const ModelProblem& p, const Eigen::VectorXd& x, const Eigen::MatrixXd* w,
                            bool per_sample = false) {
  const int d = p.dimension(), n = p.residuals_per_sample();
  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(d, d);
  Eigen::VectorXd r(n);
  RowMatrix j(n, d);
  Eigen::MatrixXd cov(n, n);
  for (std::size_t s = 0; s < p.samples(); ++s) {
    p.SampleResiduals(s, x.data(), r.data(), j.data());
    if (per_sample && p.model().SampleNoiseCovariance(p, s, x.data(), &cov))
      info.noalias() += j.transpose() * cov.ldlt().solve(j);
    else if (w)
      info.noalias() += j.transpose() * (*w) * j;
    else
      info.noalias() += j.transpose() * j;
  }
  return 0.5 * (info + info.transpose());
}

// The rank of a symmetric information matrix as lls decides it for a model that
// equilibrates its design (CalibrationModel::EquilibratesItsDesign): on the matrix with its columns equilibrated,
// M_s = D^-1 M D^-1 with D = sqrt(diag M), so that the rank does not depend on the
// units of the internal coordinates. The eigenvalues are M_s's; the null directions
// (eigenvectors not kept) are D^-1 times M_s's, normalised; the projector is the
// orthogonal one onto their complement in the caller's coordinates.
DynamicPseudoInverse EquilibratedDecomposition(const Eigen::MatrixXd& m, double eig_tol) {
  const Eigen::Index n = m.rows();
  Eigen::VectorXd dinv(n);
  for (Eigen::Index i = 0; i < n; ++i) dinv[i] = m(i, i) > 0 ? 1.0 / std::sqrt(m(i, i)) : 1.0;
  DynamicPseudoInverse e = PseudoInverseOfSymmetricDynamic(dinv.asDiagonal() * m * dinv.asDiagonal(), eig_tol);
  const Eigen::Index k = n - e.rank;
  Eigen::MatrixXd null(n, k);
  for (Eigen::Index i = 0, c = 0; i < n; ++i)
    if (e.kept[i] == 0) null.col(c++) = dinv.asDiagonal() * e.eigenvectors.col(i);
  // An orthonormal basis of those directions (they are no longer orthogonal).
  const Eigen::MatrixXd q = k > 0 ? Eigen::MatrixXd(Eigen::HouseholderQR<Eigen::MatrixXd>(null).householderQ() *
                                                    Eigen::MatrixXd::Identity(n, k))
                                  : Eigen::MatrixXd(n, 0);
  for (Eigen::Index i = 0, c = 0; i < n; ++i)
    if (e.kept[i] == 0) e.eigenvectors.col(i) = q.col(c++);
  e.projector = Eigen::MatrixXd::Identity(n, n) - q * q.transpose();
  return e;
}

}  // namespace

ModelIdentifiability AnalyzeModelIdentifiability(const ModelProblem& p, const Eigen::VectorXd& x, double rank_tol) {
  ModelIdentifiability id;
  id.rank_tol = rank_tol;
  id.dimension = p.dimension();
  const Eigen::MatrixXd data = Information(p, x, nullptr);
  // The rank as lls decides it: on equilibrated columns where the model says so.
  const auto decompose = [&](const Eigen::MatrixXd& m) {
    return p.model().EquilibratesItsDesign() ? EquilibratedDecomposition(m, rank_tol * rank_tol)
                                             : PseudoInverseOfSymmetricDynamic(m, rank_tol * rank_tol);
  };
  const DynamicPseudoInverse e = decompose(p.prior() != nullptr ? Eigen::MatrixXd(data + p.prior()->lambda()) : data);
  id.rank = e.rank;
  id.data_rank = p.prior() != nullptr ? decompose(data).rank : e.rank;
  id.projector = e.projector;
  for (int i = 0; i < id.dimension; ++i) id.singular_values.push_back(std::sqrt(std::max(0.0, e.eigenvalues[i])));
  std::sort(id.singular_values.begin(), id.singular_values.end(), std::greater<>());
  const double smax = id.singular_values.empty() ? 0.0 : id.singular_values.front();
  double smin = smax;
  for (double s : id.singular_values)
    if (s > rank_tol * smax) smin = s;
  id.condition = smin > 0 ? smax / smin : std::numeric_limits<double>::infinity();
  id.null_space.resize(id.dimension, id.dimension - id.rank);
  int k = 0;
  for (int i = 0; i < id.dimension; ++i)
    if (e.kept[i] == 0) id.null_space.col(k++) = e.eigenvectors.col(i);
  // Name the null space: the parameters it involves, and each direction.
  for (int c = 0; c < id.null_space.cols(); ++c)
    id.unobservable.push_back(p.model().DescribeDirection(id.null_space.col(c)));
  return id;
}

double ResidualNoiseTrace(const ModelProblem& p, const Eigen::VectorXd& x) {
  const int n = p.residuals_per_sample();
  if (!p.has_linear()) return static_cast<double>(p.samples());  // own rows: white, one per row
  const double constant = ResidualsPerSample(p.mode()) == n
                              ? ResidualNoiseCovariance(p.mode(), p.linear().gradiometer().a()).topLeftCorner(n, n).trace()
                              : static_cast<double>(n);
  Eigen::MatrixXd cov(n, n);
  double sum = 0;
  for (std::size_t s = 0; s < p.samples(); ++s)
    sum += p.model().SampleNoiseCovariance(p, s, x.data(), &cov) ? cov.trace() : constant;
  return sum;
}

ModelCramerRao ModelCramerRaoBound(const ModelProblem& p, const Eigen::VectorXd& x, double sigma_nT, double rank_tol) {
  ModelCramerRao c;
  c.sigma_nT = sigma_nT;
  const int n = p.residuals_per_sample(), d = p.dimension();
  // A model with its own rows (one residual per row): white noise, W = 1.
  const Eigen::MatrixXd w =
      p.has_linear() && ResidualsPerSample(p.mode()) == n
          ? Eigen::MatrixXd(
                ResidualNoiseCovariance(p.mode(), p.linear().gradiometer().a()).topLeftCorner(n, n).inverse())
          : Eigen::MatrixXd::Identity(n, n);
  c.fisher_internal = Information(p, x, &w, /*per_sample=*/true);
  c.prior_information_internal =
      p.prior() != nullptr ? p.prior()->information_internal() : Eigen::MatrixXd::Zero(d, d);
  const double s2 = sigma_nT * sigma_nT;
  const Eigen::MatrixXd information = c.fisher_internal + s2 * c.prior_information_internal;
  if (p.model().EquilibratesItsDesign()) {
    // The rank and the inverse on the equilibrated information D^-1 M D^-1 (D = sqrt
    // diag M), as lls and the rank analysis take such a model's design: its internal
    // coordinates leave columns orders of magnitude apart (Tolles-Lawson's eddy terms),
    // and a tolerance on M's own eigenvalues would drop directions the data determine.
    const Eigen::Index dim = information.rows();
    Eigen::VectorXd dinv(dim);
    for (Eigen::Index i = 0; i < dim; ++i)
      dinv[i] = information(i, i) > 0 ? 1.0 / std::sqrt(information(i, i)) : 1.0;
    const DynamicPseudoInverse e = PseudoInverseOfSymmetricDynamic(
        dinv.asDiagonal() * information * dinv.asDiagonal(), rank_tol * rank_tol);
    c.covariance_internal = s2 * (dinv.asDiagonal() * e.inverse * dinv.asDiagonal());
  } else {
    c.covariance_internal = s2 * PseudoInverseOfSymmetricDynamic(information, rank_tol * rank_tol).inverse;
  }
  c.mse_internal = c.covariance_internal.trace();
  // p = FromInternal(x) is linear (a scaling, possibly permuted): its matrix maps
  // internal covariances to physical ones.
  Eigen::MatrixXd t(d, d);
  for (int i = 0; i < d; ++i) t.col(i) = p.FromInternal(Eigen::VectorXd::Unit(d, i));
  c.covariance = t * c.covariance_internal * t.transpose();
  return c;
}

}  // namespace gradcomp
