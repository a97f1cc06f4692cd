#include "estimators/dipole_fit.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "model/array_geometry.hpp"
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

}  // namespace

double DifferenceWhiteningDivisor(int sensors) {
  return static_cast<double>(sensors - 1) / (1.0 - 1.0 / std::sqrt(static_cast<double>(sensors)));
}

namespace {

// One sample's residuals (nT).
struct SampleResidual {
  std::vector<Vec3> x;     // sensor positions in the fit frame
  Mat3 frame_to_body;      // R_s^T
  std::vector<Vec3> b;     // readings (body)
  Vec3 background;         // body
  DipoleFitData data;

  int Count() const { return static_cast<int>(data == DipoleFitData::kFields ? 3 * b.size() : 3 * (b.size() - 1)); }

  template <typename T>
  bool operator()(const T* q_, const T* m_, T* res) const {
    const Eigen::Matrix<T, 3, 1> q(q_[0], q_[1], q_[2]), m(m_[0], m_[1], m_[2]);
    const std::size_t n = b.size();
    std::vector<Eigen::Matrix<T, 3, 1>> e(n);
    for (std::size_t i = 0; i < n; ++i) e[i] = b[i].cast<T>() - frame_to_body.cast<T>() * DipoleFieldT(q, m, x[i]);
    if (data == DipoleFitData::kFields) {
      for (std::size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) res[3 * i + static_cast<std::size_t>(a)] = e[i][a] - T(background[a]);
      return true;
    }
    // Differences d_i = e_(i+1) - e_1 per axis (N - 1 of them), whitened by
    // W = I - 1 1^T / c (DifferenceWhiteningDivisor).
    const std::size_t mm = n - 1;
    const double c = DifferenceWhiteningDivisor(static_cast<int>(n));
    std::vector<T> d(mm);
    for (int a = 0; a < 3; ++a) {
      T sum = T(0.0);
      for (std::size_t i = 0; i < mm; ++i) d[i] = e[i + 1][a] - e[0][a], sum += d[i];
      for (std::size_t i = 0; i < mm; ++i) res[3 * i + static_cast<std::size_t>(a)] = d[i] - sum / T(c);
    }
    return true;
  }
};

}  // namespace

namespace {

std::vector<SampleResidual> MakeResiduals(const std::vector<DipoleFitSample>& window,
                                          const std::vector<Vec3>& positions_m, DipoleFitData data) {
  const std::size_t n = positions_m.size();
  if (n < 2) throw InputError(fmt::format("dipole fit: {} sensor position(s); a fit needs at least 2", n));
  Vec3 sum = positions_m[0];
  for (std::size_t i = 1; i < n; ++i) sum += positions_m[i];
  const Vec3 centroid = (1.0 / static_cast<double>(n)) * sum;  // 0.25 (p1 + p2 + p3 + p4) for four
  std::vector<SampleResidual> out;
  for (std::size_t k = 0; k < window.size(); ++k) {
    const DipoleFitSample& s = window[k];
    if (s.b_nT.size() != n)
      throw InputError(fmt::format("dipole fit: sample {} of the window has {} readings for {} sensor positions", k + 1,
                                   s.b_nT.size(), n));
    SampleResidual f;
    f.x.resize(n);
    for (std::size_t i = 0; i < n; ++i) f.x[i] = s.origin_m + s.body_to_frame * (positions_m[i] - centroid);
    f.frame_to_body = s.body_to_frame.transpose();
    f.b = s.b_nT;
    f.background = s.background_nT;
    f.data = data;
    out.push_back(f);
  }
  return out;
}

// The model is linear in the moment: at a fixed position q the best moment is a linear
// least-squares solution. Its residual sum of squares; the moment in *m.
double BestMomentAt(const std::vector<SampleResidual>& fs, int per_sample, const Vec3& q, Vec3* m) {
  Eigen::MatrixXd a(per_sample * static_cast<Eigen::Index>(fs.size()), 3);
  Eigen::VectorXd y(a.rows());
  std::vector<double> r0(static_cast<std::size_t>(per_sample)), rk(r0.size());
  const double zero[3] = {0, 0, 0};
  for (std::size_t s = 0; s < fs.size(); ++s) {
    fs[s](q.data(), zero, r0.data());
    for (int k = 0; k < 3; ++k) {
      double e[3] = {0, 0, 0};
      e[k] = 1.0;
      fs[s](q.data(), e, rk.data());
      for (int i = 0; i < per_sample; ++i) a(per_sample * static_cast<Eigen::Index>(s) + i, k) = r0[i] - rk[i];
    }
    for (int i = 0; i < per_sample; ++i) y(per_sample * static_cast<Eigen::Index>(s) + i) = r0[i];
  }
  *m = a.colPivHouseholderQr().solve(y);
  if (!m->allFinite()) return std::numeric_limits<double>::infinity();
  return (y - a * *m).squaredNorm();
}

}  // namespace

DipoleFitResult FitDipole(const std::vector<DipoleFitSample>& window, const std::array<Vec3, 4>& positions_m,
                          const Vec3& start_position_m, const Vec3& start_moment_Am2, const DipoleFitOptions& opt) {
  return FitDipole(window, std::vector<Vec3>(positions_m.begin(), positions_m.end()), start_position_m,
                   start_moment_Am2, opt);
}

DipoleFitResult FitDipole(const std::vector<DipoleFitSample>& window, const std::vector<Vec3>& positions_m,
                          const Vec3& start_position_m, const Vec3& start_moment_Am2, const DipoleFitOptions& opt) {
  opt.Validate();
  if (window.empty()) throw InputError("dipole fit: the window has no samples");
  const std::vector<SampleResidual> fs = MakeResiduals(window, positions_m, opt.data);
  const int per_sample = fs.front().Count();

  // Starts: the given one and, with grid_start, the best point of a coarse grid of
  // positions about the window (26 directions x 6 distances), each with its
  // least-squares moment. The solve that ends with the lower cost wins.
  std::vector<std::pair<Vec3, Vec3>> starts = {{start_position_m, start_moment_Am2}};
  if (opt.grid_start) {
    Vec3 centre = Vec3::Zero();
    for (const auto& s : window) centre += s.origin_m;
    centre /= static_cast<double>(window.size());
    double best = std::numeric_limits<double>::infinity();
    Vec3 bq = Vec3::Zero(), bm = Vec3::Zero();
    for (int ix = -1; ix <= 1; ++ix)
      for (int iy = -1; iy <= 1; ++iy)
        for (int iz = -1; iz <= 1; ++iz) {
          if (ix == 0 && iy == 0 && iz == 0) continue;
          const Vec3 u = Vec3(ix, iy, iz).normalized();
          for (double r : {1.5, 3.0, 6.0, 12.0, 24.0, 48.0}) {
            Vec3 m;
            const Vec3 q = centre + r * u;
            const double rss = BestMomentAt(fs, per_sample, q, &m);
            if (rss < best) best = rss, bq = q, bm = m;
          }
        }
    if (std::isfinite(best)) starts.emplace_back(bq, bm);
  }

  DipoleFitResult out;
  double best_cost = std::numeric_limits<double>::infinity();
  for (const auto& [q0, m0] : starts) {
    double q[3] = {q0[0], q0[1], q0[2]};
    double m[3] = {m0[0], m0[1], m0[2]};
    ceres::Problem problem;
    for (const auto& f : fs) {
      ceres::CostFunction* cost =
          new ceres::AutoDiffCostFunction<SampleResidual, ceres::DYNAMIC, 3, 3>(new SampleResidual(f), per_sample);
      problem.AddResidualBlock(cost, nullptr, q, m);
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = opt.max_iterations;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    so.function_tolerance = 1e-10;
    so.parameter_tolerance = 1e-10;
    so.gradient_tolerance = 1e-12;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    if (!(summary.final_cost < best_cost)) continue;
    best_cost = summary.final_cost;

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
  }
  return out;
}

bool ClosedFormStart(const std::vector<DipoleFitSample>& window, const std::array<Vec3, 4>& positions_m,
                     const LocateOptions& lo, Vec3* position_m, Vec3* moment_Am2) {
  return ClosedFormStart(window, std::vector<Vec3>(positions_m.begin(), positions_m.end()), lo, position_m,
                         moment_Am2);
}

bool ClosedFormStart(const std::vector<DipoleFitSample>& window, const std::vector<Vec3>& positions_m,
                     const LocateOptions& lo, Vec3* position_m, Vec3* moment_Am2) {
  ArrayOptions o;
  o.layout = ArrayLayout::kPositions;
  o.positions_m = positions_m;
  const ArrayGeometry geometry = ArrayGeometry::Build(o);
  const bool seed = geometry.sensors() == 4 && geometry.dimension() == 3;
  if (!seed)
    if (const std::vector<std::string> unseen = geometry.Observability().Components(ComponentStatus::kUnobservable);
        !unseen.empty())
      throw InputError(fmt::format("dipole fit: the array cannot see {} of the tensor, which the closed-form start "
                                   "needs",
                                   fmt::join(unseen, " ")));
  std::optional<Gradiometer> grad;
  if (seed) grad = Gradiometer::FromPositions({positions_m[0], positions_m[1], positions_m[2], positions_m[3]});
  std::array<std::vector<double>, 6> comp;
  for (const auto& s : window) {
    if (s.b_nT.size() != positions_m.size())
      throw InputError(fmt::format("dipole fit: {} readings for {} sensor positions", s.b_nT.size(), positions_m.size()));
    Mat3 g;
    Vec3 field;
    if (seed) {
      const std::array<Vec3, 4> b = {s.b_nT[0], s.b_nT[1], s.b_nT[2], s.b_nT[3]};
      g = grad->DifferenceTensor(b);
      field = CentroidField(b);
    } else {
      g = geometry.FitTensor(s.b_nT);
      field = Vec3::Zero();
      for (const Vec3& v : s.b_nT) field += v;
      field /= static_cast<double>(s.b_nT.size());
    }
    const PointFix fix = LocateEuler(g, field - s.background_nT, lo);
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
