#include "model/localisation.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

namespace gradcomp {

const char* ToString(LocateStatus s) {
  switch (s) {
    case LocateStatus::kOk: return "ok";
    case LocateStatus::kOkRank2: return "ok_rank2";
    case LocateStatus::kNoSignal: return "no_signal";
    case LocateStatus::kOutOfRange: return "out_of_range";
    case LocateStatus::kNonFinite: return "non_finite";
  }
  return "?";
}

void LocateOptions::Validate(const std::string& prefix) const {
  if (!(max_condition >= 1.0) || !std::isfinite(max_condition))
    throw InputError(fmt::format("{}max_condition: expected a finite number >= 1, got {}", prefix, max_condition));
  if (!(min_gradient_nT_m >= 0.0) || !std::isfinite(min_gradient_nT_m))
    throw InputError(fmt::format("{}min_gradient_nT_m: expected a finite number >= 0, got {}", prefix,
                                 min_gradient_nT_m));
  if (!(max_range_m > 0.0))
    throw InputError(fmt::format("{}max_range_m: expected a positive number, got {}", prefix, max_range_m));
}

Mat3 SymmetricTraceless(const Mat3& g) {
  Mat3 s = 0.5 * (g + g.transpose());
  s.diagonal().array() -= s.trace() / 3.0;
  return s;
}

PointFix LocateEuler(const Mat3& g, const Vec3& b, const LocateOptions& opt) {
  PointFix fix;
  if (!g.allFinite() || !b.allFinite()) {
    fix.status = LocateStatus::kNonFinite;
    return fix;
  }
  const Mat3 s = SymmetricTraceless(g);
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(s);
  const Vec3 lam = es.eigenvalues();
  const double big = lam.cwiseAbs().maxCoeff();
  const double small = lam.cwiseAbs().minCoeff();
  fix.condition = small > 0.0 ? big / small : std::numeric_limits<double>::infinity();
  if (!(big > opt.min_gradient_nT_m) || !(big > 0.0)) {
    fix.status = LocateStatus::kNoSignal;
    return fix;
  }
  const double cut = big / opt.max_condition;
  Vec3 inv_lam = Vec3::Zero();
  int rank = 0;
  for (int i = 0; i < 3; ++i)
    if (std::fabs(lam[i]) > cut) inv_lam[i] = 1.0 / lam[i], ++rank;
  if (rank < 2) {
    fix.status = LocateStatus::kNoSignal;
    return fix;
  }
  const Mat3& v = es.eigenvectors();
  const Vec3 p = 3.0 * (v * inv_lam.asDiagonal() * v.transpose() * b);
  const double bn = 3.0 * b.norm();
  fix.euler_residual = bn > 0.0 ? (s * p - 3.0 * b).norm() / bn : std::numeric_limits<double>::infinity();
  if (!(p.norm() <= opt.max_range_m)) {
    fix.status = LocateStatus::kOutOfRange;
    return fix;
  }
  fix.status = rank == 3 ? LocateStatus::kOk : LocateStatus::kOkRank2;
  fix.position_m = p;
  fix.moment_Am2 = MomentFromField(b, p);
  return fix;
}

Vec3 MomentFromField(const Vec3& b, const Vec3& p) {
  const Vec3 r = -p;  // observation point - dipole
  const double rn = r.norm();
  const Vec3 u = r / rn;
  const double c = kMu0Over4Pi * kTeslaToNanoTesla;
  return (rn * rn * rn / c) * (1.5 * u * u.dot(b) - b);
}

TensorInvariants ComputeInvariants(const Mat3& g) {
  TensorInvariants inv;
  const Mat3 s = SymmetricTraceless(g);
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(s, Eigen::EigenvaluesOnly);
  const Vec3 asc = es.eigenvalues();
  inv.eigenvalues_nT_m = Vec3(asc[2], asc[1], asc[0]);
  const double l1 = asc[2], l2 = asc[1], l3 = asc[0];
  inv.i1 = l1 * l2 + l2 * l3 + l3 * l1;
  inv.i2 = l1 * l2 * l3;
  // -l2^2 - l1 l3 >= 0 for a traceless tensor (l2 = -l1 - l3: l1^2 + l1 l3 + l3^2 >= 0).
  inv.nss_nT_m = std::sqrt(std::max(0.0, -l2 * l2 - l1 * l3));
  return inv;
}

Vec3 CentroidField(const std::array<Vec3, 4>& b) { return 0.25 * (b[0] + b[1] + b[2] + b[3]); }

}  // namespace gradcomp
