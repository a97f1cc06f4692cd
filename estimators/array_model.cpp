#include "estimators/array_model.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "estimators/coefficients_model.hpp"
#include "model/compensation.hpp"

namespace gradcomp {

ArrayCoefficientsModel::ArrayCoefficientsModel(ArrayGeometry geometry, Mode mode)
    : geometry_(std::move(geometry)), mode_(mode), map_(ArrayResidualMap(geometry_, mode)) {
  const int n = geometry_.sensors(), groups = 3 * (n - 1);
  description_ = fmt::format("per-baseline coefficients k_i1, b_i1 of the {}-sensor {} array, {} mode ({} unknowns)",
                             n, geometry_.layout_name(), ToString(mode), ArrayUnknowns(n));
  const Bounds wide = Bounds::WideBox();  // the seed coefficients' default box, per kind
  parameters_.resize(static_cast<std::size_t>(ArrayUnknowns(n)));
  for (int t = 0; t < ArrayUnknowns(n); ++t) {
    const bool k = t < 9 * (n - 1);
    parameters_[static_cast<std::size_t>(t)] = {ArrayParameterName(n, t), k ? "1" : "nT", k ? kScaleK : kScaleB_nT,
                                                k ? wide.lower[0] : wide.lower[27], k ? wide.upper[0] : wide.upper[27]};
  }
  const int c = EquationsPerSample();
  if (c == 0) return;
  Eigen::MatrixXd omega = Eigen::MatrixXd::Zero(groups, groups);
  for (int r = 0; r < 3; ++r)
    omega.block(r * (n - 1), r * (n - 1), n - 1, n - 1) = geometry_.DifferenceNoise();
  // S = (L Omega L^T)^(-1/2), positive definite since L has full row rank.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(map_.l * omega * map_.l.transpose());
  const Eigen::MatrixXd s =
      es.eigenvectors() * es.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
  whiten_ = s * map_.l;
}

AffineRows ArrayCoefficientsModel::BuildRows(const Recording& rec, std::size_t first, std::size_t count) const {
  const int n = geometry_.sensors(), m = n - 1, groups = 3 * m, c = EquationsPerSample();
  if (rec.sensors != n)
    throw InputError(fmt::format("{}: {} vector sensors, the {} array has {}", rec.source, rec.sensors,
                                 geometry_.layout_name(), n));
  if (mode_ == Mode::kReference && !rec.has_gref)
    throw InputError(fmt::format("{}: the reference mode needs the reference tensor (gref_* columns)", rec.source));
  if (c == 0)
    throw InputError(fmt::format("the {} array has no {} mode equations: {}", geometry_.layout_name(), ToString(mode_),
                                 geometry_.Observability().Describe()));
  const Eigen::MatrixXd& r = geometry_.BaselineMatrix();
  AffineRows rows;
  rows.a = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(count) * c, ArrayUnknowns(n));
  rows.y.resize(static_cast<Eigen::Index>(count) * c);
  std::vector<Vec3> b(static_cast<std::size_t>(n));
  Eigen::MatrixXd p = Eigen::MatrixXd::Zero(groups, ArrayUnknowns(n));  // P_s, theta order, scaled
  for (std::size_t s = 0; s < count; ++s) {
    for (int i = 0; i < n; ++i) b[static_cast<std::size_t>(i)] = rec.B(first + s, i);
    Eigen::VectorXd d = geometry_.Differences(b);
    if (mode_ == Mode::kReference) {
      const Mat3 g = rec.Gref(first + s);
      for (int j = 0; j < 3; ++j) d.segment(m * j, m) -= r * g.row(j).transpose();
    }
    const Vec3& b1 = b[0];
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < m; ++i) {
        const int g = m * j + i;
        for (int col = 0; col < 3; ++col) p(g, 3 * m * j + 3 * i + col) = b1[col] * kScaleK;
        p(g, 9 * m + m * j + i) = kScaleB_nT;
      }
    const Eigen::Index at = static_cast<Eigen::Index>(s) * c;
    rows.y.segment(at, c) = whiten_ * d;
    rows.a.middleRows(at, c) = whiten_ * p;
  }
  rows.note = fmt::format("{} samples x {} {} mode equations of the {} array", count, c, ToString(mode_),
                          geometry_.layout_name());
  return rows;
}

Theta ArrayCoefficientsModel::ImpliedTheta(const Eigen::VectorXd& p) const {
  return geometry_.sensors() == 4 ? Theta(p) : Theta(Theta::Zero());
}

Eigen::VectorXd ArrayCoefficientsModel::TrueParameters(const Vehicle& v) const {
  if (geometry_.sensors() != 4)
    throw InputError(fmt::format("a seed vehicle has four sensors, the {} array {}", geometry_.layout_name(),
                                 geometry_.sensors()));
  return TrueCoefficients(v).ToTheta();
}

Eigen::VectorXd ArrayInterference(int sensors, const Eigen::VectorXd& theta, const Vec3& b1_nT) {
  const int m = sensors - 1;
  Eigen::VectorXd out(3 * m);
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < m; ++i)
      out[m * j + i] = theta.segment(3 * m * j + 3 * i, 3).dot(b1_nT) + theta[9 * m + m * j + i];
  return out;
}

}  // namespace gradcomp
