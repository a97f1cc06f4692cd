#include "estimators/ellipsoid_fit.hpp"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <cmath>
#include <fmt/format.h>

namespace gradcomp {

namespace {

// r = |W (b - o)| - F, W upper triangular from p[0..5] = (w00, w01, w02, w11, w12, w22).
struct MagnitudeResidual {
  Vec3 b;
  double f;
  template <typename T>
  bool operator()(const T* w, const T* o, T* r) const {
    const T d0 = T(b[0]) - o[0], d1 = T(b[1]) - o[1], d2 = T(b[2]) - o[2];
    const T x = w[0] * d0 + w[1] * d1 + w[2] * d2;
    const T y = w[3] * d1 + w[4] * d2;
    const T z = w[5] * d2;
    r[0] = ceres::sqrt(x * x + y * y + z * z) - T(f);
    return true;
  }
};

}  // namespace

EllipsoidFit FitEllipsoid(const std::vector<Vec3>& b, const std::vector<double>& f, const std::string& what) {
  if (b.size() != f.size())
    throw InputError(fmt::format("{}: {} readings and {} magnitudes", what, b.size(), f.size()));
  if (b.size() < 9)
    throw InputError(fmt::format("{}: {} samples; an ellipsoid fit needs at least 9 (better an attitude sweep)", what,
                                 b.size()));
  for (double m : f)
    if (!(m > 0) || !std::isfinite(m)) throw InputError(fmt::format("{}: field magnitudes must be positive", what));
  // Algebraic fit, scaled by the mean magnitude so that the unknowns are O(1): the
  // quadric u^T Q u - 2 v^T u + c = 0 through the readings u = b / scale (the smallest
  // right singular vector; its scale is free), then Q scaled so that the ellipsoid's
  // radius is 1 (the mean magnitude; the refinement uses each sample's own).
  double scale = 0;
  for (double m : f) scale += m;
  scale /= static_cast<double>(f.size());
  const Eigen::Index n = static_cast<Eigen::Index>(b.size());
  Eigen::MatrixXd a(n, 10);
  for (Eigen::Index s = 0; s < n; ++s) {
    const Vec3 u = b[static_cast<std::size_t>(s)] / scale;
    // Q = [q0 q1 q2; q1 q3 q4; q2 q4 q5]
    a.row(s) << u[0] * u[0], 2 * u[0] * u[1], 2 * u[0] * u[2], u[1] * u[1], 2 * u[1] * u[2], u[2] * u[2], -2 * u[0],
        -2 * u[1], -2 * u[2], 1.0;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  EllipsoidFit out;
  // One quadric through the readings: the second-smallest singular value must be clear
  // of zero (readings on a circle or a plane lie on many quadrics).
  out.algebraic_condition = sv[8] > 0 ? sv[0] / sv[8] : INFINITY;
  if (!(sv[8] > 1e-9 * sv[0]))
    throw InputError(fmt::format("{}: the readings do not determine an ellipsoid (condition number {:.3g}): they "
                                 "need to cover more directions (an attitude sweep)",
                                 what, out.algebraic_condition));
  Eigen::VectorXd p = svd.matrixV().col(9);
  Mat3 q;
  q << p[0], p[1], p[2], p[1], p[3], p[4], p[2], p[4], p[5];
  if (q.trace() < 0) q = -q, p = -p;
  const Vec3 v(p[6], p[7], p[8]);
  const Vec3 center = q.ldlt().solve(v);
  const double radius2 = center.dot(q * center) - p[9];  // (u - o)^T Q (u - o) = radius2
  const Eigen::LLT<Mat3> llt(q / radius2);
  if (!(radius2 > 0) || llt.info() != Eigen::Success)
    throw InputError(fmt::format("{}: the fitted quadric is not an ellipsoid (not positive definite): too little "
                                 "attitude coverage, or magnitudes that do not belong to these readings",
                                 what));
  const Vec3 o_scaled = center;
  const Mat3 w_scaled = llt.matrixU();  // Q / radius2 = U^T U: |U (u - o)| = 1, so |U (b - o)| = scale
  double w[6] = {w_scaled(0, 0), w_scaled(0, 1), w_scaled(0, 2), w_scaled(1, 1), w_scaled(1, 2), w_scaled(2, 2)};
  double o[3] = {o_scaled[0] * scale, o_scaled[1] * scale, o_scaled[2] * scale};
  ceres::Problem problem;
  for (std::size_t s = 0; s < b.size(); ++s)
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<MagnitudeResidual, 1, 6, 3>(new MagnitudeResidual{b[s], f[s]}), nullptr, w, o);
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = 100;
  opt.function_tolerance = 1e-15;
  opt.gradient_tolerance = 1e-15;
  opt.parameter_tolerance = 1e-14;
  opt.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  out.iterations = static_cast<int>(summary.iterations.size());
  out.w << w[0], w[1], w[2], 0, w[3], w[4], 0, 0, w[5];
  if (out.w(0, 0) < 0) out.w.row(0) *= -1;  // the sign of a row is a reflection of the recovered field
  if (out.w(1, 1) < 0) out.w.row(1) *= -1;
  if (out.w(2, 2) < 0) out.w.row(2) *= -1;
  out.offset_nT = Vec3(o[0], o[1], o[2]);
  double ss = 0;
  for (std::size_t s = 0; s < b.size(); ++s) {
    const double r = (out.w * (b[s] - out.offset_nT)).norm() - f[s];
    ss += r * r;
  }
  out.rms_nT = std::sqrt(ss / static_cast<double>(b.size()));
  return out;
}

Mat3 AlignVectors(const std::vector<Vec3>& x, const std::vector<Vec3>& y) {
  if (x.size() != y.size() || x.size() < 2)
    throw InputError(fmt::format("vector matching: {} and {} vectors; at least 2 pairs", x.size(), y.size()));
  Mat3 h = Mat3::Zero();
  for (std::size_t s = 0; s < x.size(); ++s) h += y[s] * x[s].transpose();
  const Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  if (svd.singularValues()[1] <= 1e-12 * svd.singularValues()[0])
    throw InputError("vector matching: the vectors are all parallel; the rotation is not determined");
  return svd.matrixU() * d * svd.matrixV().transpose();
}

}  // namespace gradcomp
