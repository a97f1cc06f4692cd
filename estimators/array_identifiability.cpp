#include "estimators/array_identifiability.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <fmt/format.h>

#include "model/rng.hpp"

namespace gradcomp {

namespace {

constexpr const char* kAxis = "xyz";

int RankOf(const Eigen::MatrixXd& m, double rel_tol) {
  if (m.rows() == 0 || m.cols() == 0) return 0;
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(m);
  const auto& s = svd.singularValues();
  if (!(s[0] > 0)) return 0;
  int r = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (s[i] > rel_tol * s[0]) ++r;
  return r;
}

Eigen::MatrixXd PseudoInverse(const Eigen::MatrixXd& sym, double eig_tol) {
  const Eigen::Index n = sym.rows();
  if (n == 0) return sym;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(sym);
  const double cut = eig_tol * es.eigenvalues().cwiseAbs().maxCoeff();
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(n);
  for (Eigen::Index i = 0; i < n; ++i)
    if (es.eigenvalues()[i] > cut && es.eigenvalues()[i] > 0) inv[i] = 1.0 / es.eigenvalues()[i];
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}

Eigen::Vector4d ScaledPhi(const Vec3& b1) { return Eigen::Vector4d(b1[0] * kScaleK, b1[1] * kScaleK, b1[2] * kScaleK, kScaleB_nT); }

// P_s: the 3 (N - 1) interference entries m_g = x_g^T phi~ as a matrix of the unknowns.
Eigen::MatrixXd InterferenceMap(int groups, const Eigen::Vector4d& phi) {
  Eigen::MatrixXd p = Eigen::MatrixXd::Zero(groups, 4 * groups);
  for (int g = 0; g < groups; ++g) p.block(g, 4 * g, 1, 4) = phi.transpose();
  return p;
}

// The weighted normal equations of a mode: info = sum J_s^T Wc J_s, Wc = (L Omega L^T)^-1.
struct ModeSystem {
  ArrayModeMap map;
  Eigen::MatrixXd weight, info;
  int groups = 0;
};

ModeSystem BuildSystem(const ArrayGeometry& geometry, Mode mode, const std::vector<Vec3>& b1_nT) {
  ModeSystem sys;
  sys.map = ArrayResidualMap(geometry, mode);
  const int sensors = geometry.sensors();
  sys.groups = 3 * (sensors - 1);
  const int u = 4 * sys.groups, c = static_cast<int>(sys.map.l.rows());
  const Eigen::MatrixXd omega = geometry.StackedDifferenceNoise();
  sys.weight = c > 0 ? Eigen::MatrixXd((sys.map.l * omega * sys.map.l.transpose()).inverse()) : Eigen::MatrixXd(0, 0);
  sys.info = Eigen::MatrixXd::Zero(u, u);
  if (c == 0) return sys;
  for (const Vec3& b1 : b1_nT) {
    const Eigen::MatrixXd js = sys.map.l * InterferenceMap(sys.groups, ScaledPhi(b1));
    sys.info.noalias() += js.transpose() * sys.weight * js;
  }
  return sys;
}

}  // namespace

Eigen::VectorXd SolveArrayGls(const ArrayGeometry& geometry, Mode mode, const std::vector<Vec3>& b1_nT,
                              const std::vector<Eigen::VectorXd>& differences, double rank_tol) {
  if (differences.size() != b1_nT.size())
    throw InputError(fmt::format("{} samples of differences for {} readings of sensor 1", differences.size(),
                                 b1_nT.size()));
  const ModeSystem sys = BuildSystem(geometry, mode, b1_nT);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(4 * sys.groups);
  if (sys.map.l.rows() == 0) return rhs;
  for (std::size_t s = 0; s < b1_nT.size(); ++s) {
    if (differences[s].size() != sys.groups)
      throw InputError(fmt::format("sample {}: {} differences, expected {}", s, differences[s].size(), sys.groups));
    const Eigen::MatrixXd js = sys.map.l * InterferenceMap(sys.groups, ScaledPhi(b1_nT[s]));
    rhs.noalias() += js.transpose() * (sys.weight * (sys.map.l * differences[s]));
  }
  return PseudoInverse(sys.info, rank_tol * rank_tol) * rhs;
}

Eigen::VectorXd ArrayThetaFromInternal(int sensors, const Eigen::VectorXd& x) {
  Eigen::VectorXd t(x.size());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const int ti = ArrayThetaIndexOfInternal(sensors, static_cast<int>(i));
    t[ti] = x[i] * (ti < 9 * (sensors - 1) ? kScaleK : kScaleB_nT);
  }
  return t;
}

int ArrayThetaIndexOfInternal(int sensors, int internal_index) {
  const int m = sensors - 1, g = internal_index / 4, p = internal_index % 4;
  const int r = g / m, j = g % m;
  return p < 3 ? 3 * m * r + 3 * j + p : 9 * m + m * r + j;
}

std::string ArrayParameterName(int sensors, int theta_index) {
  const int m = sensors - 1;
  if (theta_index < 9 * m) {
    const int r = theta_index / (3 * m), j = (theta_index % (3 * m)) / 3, c = theta_index % 3;
    return fmt::format("k{}1_{}{}", j + 2, kAxis[r], kAxis[c]);
  }
  const int t = theta_index - 9 * m;
  return fmt::format("b{}1_{}", t % m + 2, kAxis[t / m]);
}

ArrayModeMap ArrayResidualMap(const ArrayGeometry& geometry, Mode mode) {
  const int n = 3 * (geometry.sensors() - 1);
  ArrayModeMap map;
  if (mode == Mode::kReference) {
    map.l = Eigen::MatrixXd::Identity(n, n);
    return map;
  }
  if (mode != Mode::kConstraint)
    throw InputError(fmt::format("mode '{}': the coefficients of an array have residuals in the constraint and "
                                 "reference modes only",
                                 ToString(mode)));
  const Eigen::MatrixXd& h = geometry.FitDesign();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(h, Eigen::ComputeFullU);
  const int rank_h = RankOf(h, 1e-9);
  map.l = svd.matrixU().rightCols(n - rank_h).transpose();
  map.redundancy_equations = 3 * (geometry.sensors() - 1 - geometry.dimension());
  map.symmetry_trace_equations = 3 * geometry.dimension() - rank_h;
  return map;
}

ArrayModeAnalysis AnalyzeArrayMode(const ArrayGeometry& geometry, Mode mode, const std::vector<Vec3>& b1_nT,
                                   double sigma_nT, double rank_tol) {
  if (!(sigma_nT >= 0) || !std::isfinite(sigma_nT))
    throw InputError(fmt::format("sigma_nT must be a finite number >= 0, got {}", sigma_nT));
  const ArrayModeMap map = ArrayResidualMap(geometry, mode);
  const int sensors = geometry.sensors(), groups = 3 * (sensors - 1), u = 4 * groups;
  const int c = static_cast<int>(map.l.rows());
  ArrayModeAnalysis a;
  a.mode = mode;
  a.unknowns = u;
  a.equations_per_sample = c;
  a.redundancy_equations = map.redundancy_equations;
  a.symmetry_trace_equations = map.symmetry_trace_equations;
  a.samples = b1_nT.size();
  a.sigma_nT = sigma_nT;

  // The stacked design, sample by sample (for its rank), and the weighted information.
  const ModeSystem sys = BuildSystem(geometry, mode, b1_nT);
  Eigen::MatrixXd design(static_cast<Eigen::Index>(a.samples) * c, u);
  Eigen::Matrix4d phi_gram = Eigen::Matrix4d::Zero();
  for (std::size_t s = 0; s < a.samples; ++s) {
    const Eigen::Vector4d phi = ScaledPhi(b1_nT[s]);
    phi_gram += phi * phi.transpose();
    if (c > 0) design.middleRows(static_cast<Eigen::Index>(s) * c, c) = map.l * InterferenceMap(groups, phi);
  }
  const Eigen::MatrixXd& info = sys.info;
  a.rank = RankOf(design, rank_tol);
  a.rank_phi = RankOf(phi_gram, rank_tol * rank_tol);
  a.covariance_internal = sigma_nT * sigma_nT * PseudoInverse(info, rank_tol * rank_tol);
  a.mse_internal = a.covariance_internal.trace();
  a.covariance_theta = Eigen::MatrixXd::Zero(u, u);
  const auto scale = [&](int theta) { return theta < 9 * (sensors - 1) ? kScaleK : kScaleB_nT; };
  for (int i = 0; i < u; ++i)
    for (int k = 0; k < u; ++k) {
      const int ti = ArrayThetaIndexOfInternal(sensors, i), tk = ArrayThetaIndexOfInternal(sensors, k);
      a.covariance_theta(ti, tk) = scale(ti) * scale(tk) * a.covariance_internal(i, k);
    }
  const int nk = 9 * (sensors - 1), nb = 3 * (sensors - 1);
  a.k_rms = std::sqrt(a.covariance_theta.diagonal().head(nk).sum() / nk);
  a.b_rms_nT = std::sqrt(a.covariance_theta.diagonal().tail(nb).sum() / nb);

  if (mode == Mode::kReference && a.samples > 0) {
    // The compensated sample's fitted tensor errs by FitTensor(P_s dx): its covariance's
    // trace, averaged over the calibration samples.
    Eigen::MatrixXd fit(9, groups);
    for (int g = 0; g < groups; ++g) {
      Eigen::VectorXd e = Eigen::VectorXd::Zero(groups);
      e[g] = 1.0;
      fit.col(g) = Flatten(geometry.FitTensorFromDifferences(e));
    }
    double sum = 0;
    for (std::size_t s = 0; s < a.samples; ++s) {
      const Eigen::MatrixXd j = fit * InterferenceMap(groups, ScaledPhi(b1_nT[s]));
      sum += (j * a.covariance_internal * j.transpose()).trace();
    }
    a.compensated_tensor_mse = sum / static_cast<double>(a.samples);
  }
  return a;
}

std::vector<Vec3> RandomAttitudeExcitation(std::size_t samples, std::uint64_t seed, double field_nT) {
  Rng rng(seed);
  std::vector<Vec3> b(samples);
  for (Vec3& v : b) v = field_nT * Vec3(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
  return b;
}

}  // namespace gradcomp
