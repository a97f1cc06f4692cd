#include "estimators/dipole_fit.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "model/gradiometer.hpp"

namespace gradcomp {

const char* ToString(DipoleFitData d) {
  switch (d) {
    case DipoleFitData::kFields: return "fields";
    case DipoleFitData::kDifferences: return "differences";
  }
  return "?";
}

void DipoleFitOptions::Validate(const std::string& prefix) const {
  if (!(sigma_nT >= 0.0) || !std::isfinite(sigma_nT))
    throw InputError(fmt::format("{}sigma_nT: expected a finite number >= 0, got {}", prefix, sigma_nT));
  if (max_iterations < 1)
    throw InputError(fmt::format("{}max_iterations: expected at least 1, got {}", prefix, max_iterations));
}

namespace {

constexpr double kFieldScale = kMu0Over4Pi * kTeslaToNanoTesla;

// The dipole field (model/dipole.cpp) for any scalar type (Ceres' Jets included).
template <typename T>
Eigen::Matrix<T, 3, 1> DipoleFieldT(const Eigen::Matrix<T, 3, 1>& q, const Eigen::Matrix<T, 3, 1>& m,
                                    const Vec3& x) {
  using std::sqrt;
  const Eigen::Matrix<T, 3, 1> r = x.cast<T>() - q;
  const T r2 = r.squaredNorm();
  const T rn = sqrt(r2);
  const T mr = m.dot(r);
  return T(kFieldScale) * (T(3.0) * mr * r / (r2 * r2 * rn) - m / (r2 * rn));
}

// One sample's residuals (nT).
struct SampleResidual {
  std::array<Vec3, 4> x;   // sensor positions in the fit frame
  Mat3 frame_to_body;      // R_s^T
  std::array<Vec3, 4> b;   // readings (body)
  Vec3 background;         // body
  DipoleFitData data;

  template <typename T>
  bool operator()(const T* q_, const T* m_, T* res) const {
    const Eigen::Matrix<T, 3, 1> q(q_[0], q_[1], q_[2]), m(m_[0], m_[1], m_[2]);
    std::array<Eigen::Matrix<T, 3, 1>, 4> e;
    for (int i = 0; i < 4; ++i)
      e[static_cast<std::size_t>(i)] = b[static_cast<std::size_t>(i)].cast<T>() -
                                       frame_to_body.cast<T>() * DipoleFieldT(q, m, x[static_cast<std::size_t>(i)]);
    if (data == DipoleFitData::kFields) {
      for (int i = 0; i < 4; ++i)
        for (int a = 0; a < 3; ++a) res[3 * i + a] = e[static_cast<std::size_t>(i)][a] - T(background[a]);
      return true;
    }
    // Differences d_i = e_(i+1) - e_1 per axis, whitened by W = I - 1 1^T / 6, the
    // symmetric inverse square root of I + 1 1^T.
    for (int a = 0; a < 3; ++a) {
      T d[3], sum = T(0.0);
      for (int i = 0; i < 3; ++i) d[i] = e[static_cast<std::size_t>(i + 1)][a] - e[0][a], sum += d[i];
      for (int i = 0; i < 3; ++i) res[3 * i + a] = d[i] - sum / T(6.0);
    }
    return true;
  }
};

}  // namespace

DipoleFitResult FitDipole(const std::vector<DipoleFitSample>& window, const std::array<Vec3, 4>& positions_m,
                          const Vec3& start_position_m, const Vec3& start_moment_Am2, const DipoleFitOptions& opt) {
  opt.Validate();
  if (window.empty()) throw InputError("dipole fit: the window has no samples");
  const Vec3 centroid = 0.25 * (positions_m[0] + positions_m[1] + positions_m[2] + positions_m[3]);
  double q[3] = {start_position_m[0], start_position_m[1], start_position_m[2]};
  double m[3] = {start_moment_Am2[0], start_moment_Am2[1], start_moment_Am2[2]};
  ceres::Problem problem;
  const int per_sample = opt.data == DipoleFitData::kFields ? 12 : 9;
  for (const auto& s : window) {
    auto* f = new SampleResidual;
    for (int i = 0; i < 4; ++i)
      f->x[static_cast<std::size_t>(i)] = s.origin_m + s.body_to_frame * (positions_m[static_cast<std::size_t>(i)] - centroid);
    f->frame_to_body = s.body_to_frame.transpose();
    f->b = s.b_nT;
    f->background = s.background_nT;
    f->data = opt.data;
    ceres::CostFunction* cost =
        opt.data == DipoleFitData::kFields
            ? static_cast<ceres::CostFunction*>(new ceres::AutoDiffCostFunction<SampleResidual, 12, 3, 3>(f))
            : static_cast<ceres::CostFunction*>(new ceres::AutoDiffCostFunction<SampleResidual, 9, 3, 3>(f));
    problem.AddResidualBlock(cost, nullptr, q, m);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = opt.max_iterations;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.function_tolerance = 1e-14;
  so.parameter_tolerance = 1e-14;
  so.gradient_tolerance = 1e-16;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  DipoleFitResult out;
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  out.message = summary.message;
  out.iterations = static_cast<int>(summary.iterations.size());
  out.position_m = Vec3(q[0], q[1], q[2]);
  out.moment_Am2 = Vec3(m[0], m[1], m[2]);
  out.residuals = per_sample * static_cast<int>(window.size());

  // Jacobian at the solution (columns: q, then m) and the information J^T J.
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = {q, m};
  eo.num_threads = 1;
  double cost = 0.0;
  ceres::CRSMatrix crs;
  problem.Evaluate(eo, &cost, nullptr, nullptr, &crs);
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int k = crs.rows[static_cast<std::size_t>(r)]; k < crs.rows[static_cast<std::size_t>(r) + 1]; ++k)
      j(r, crs.cols[static_cast<std::size_t>(k)]) = crs.values[static_cast<std::size_t>(k)];
  const double rss = 2.0 * cost;
  out.residual_rms_nT = std::sqrt(rss / out.residuals);
  const int dof = out.residuals - 6;
  out.sigma_nT = opt.sigma_nT > 0.0 ? opt.sigma_nT
                                    : (dof > 0 ? std::sqrt(rss / dof) : std::numeric_limits<double>::quiet_NaN());
  const Eigen::Matrix<double, 6, 6> info = j.transpose() * j;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(info);
  const auto& ev = es.eigenvalues();
  if (ev[0] > 1e-12 * ev[5] && ev[0] > 0.0) {
    out.covariance = out.sigma_nT * out.sigma_nT *
                     (es.eigenvectors() * ev.cwiseInverse().asDiagonal() * es.eigenvectors().transpose());
  } else {
    out.covariance.setConstant(std::numeric_limits<double>::quiet_NaN());  // not identifiable
  }
  return out;
}

bool ClosedFormStart(const std::vector<DipoleFitSample>& window, const std::array<Vec3, 4>& positions_m,
                     const LocateOptions& lo, Vec3* position_m, Vec3* moment_Am2) {
  const Gradiometer grad = Gradiometer::FromPositions(positions_m);
  std::array<std::vector<double>, 6> comp;
  for (const auto& s : window) {
    const PointFix fix = LocateEuler(grad.DifferenceTensor(s.b_nT), CentroidField(s.b_nT) - s.background_nT, lo);
    if (!IsLocated(fix.status)) continue;
    const Vec3 p = s.origin_m + s.body_to_frame * fix.position_m;
    const Vec3 mm = s.body_to_frame * fix.moment_Am2;
    for (int a = 0; a < 3; ++a) comp[static_cast<std::size_t>(a)].push_back(p[a]);
    for (int a = 0; a < 3; ++a) comp[static_cast<std::size_t>(3 + a)].push_back(mm[a]);
  }
  if (comp[0].empty()) return false;
  double med[6];
  for (std::size_t k = 0; k < 6; ++k) {
    auto& v = comp[k];
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    med[k] = v[v.size() / 2];
  }
  *position_m = Vec3(med[0], med[1], med[2]);
  *moment_Am2 = Vec3(med[3], med[4], med[5]);
  return true;
}

}  // namespace gradcomp
