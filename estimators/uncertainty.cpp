#include "estimators/uncertainty.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <stdexcept>

#include "estimators/pseudo_inverse.hpp"
#include "estimators/registry.hpp"

namespace gradcomp {

Eigen::Matrix<double, 9, 9> ResidualNoiseCovariance(Mode mode, const Mat3& a) {
  const Mat3 s = a.transpose() * (Mat3::Identity() + Mat3::Ones()) * a;
  Eigen::Matrix<double, 9, 9> cov_g = Eigen::Matrix<double, 9, 9>::Zero();
  for (int r = 0; r < 3; ++r) cov_g.block<3, 3>(3 * r, 3 * r) = s;
  Eigen::Matrix<double, 9, 9> l = Eigen::Matrix<double, 9, 9>::Zero();
  for (int i = 0; i < 9; ++i) {
    Tensor9 e = Tensor9::Zero();
    e[i] = 1.0;
    l.col(i) = ModeFunctional(mode, Unflatten(e));
  }
  return l * cov_g * l.transpose();
}

namespace {

// n x n block of a 9 x 9 buffer, inverted.
Eigen::MatrixXd InverseBlock(const Eigen::Matrix<double, 9, 9>& m, int n) {
  return m.topLeftCorner(n, n).inverse();
}

Matrix36 Kron(const Eigen::Matrix<double, 9, 9>& q, const Eigen::Matrix4d& phi) {
  Matrix36 k;
  for (int g = 0; g < 9; ++g)
    for (int h = 0; h < 9; ++h) k.block<4, 4>(4 * g, 4 * h) = q(g, h) * phi;
  return k;
}

// Q~ = C^T Sigma^-1 C.
Eigen::Matrix<double, 9, 9> WeightedQ(const CalibrationProblem& p) {
  const int n = p.residuals_per_sample();
  const Eigen::MatrixXd w = InverseBlock(ResidualNoiseCovariance(p.mode(), p.gradiometer().a()), n);
  const Eigen::MatrixXd c = p.C().topRows(n);
  return c.transpose() * w * c;
}

std::string Describe(const Eigen::Vector4d& v) {
  // v combines phi~ = [B1'x 1e-3, B1'y 1e-3, B1'z 1e-3, 10 nT]: in physical terms the
  // response of D along this combination of the linear terms (k B1') and the
  // constant term (b).
  std::vector<std::string> parts;
  const char* names[] = {"k.B1'x", "k.B1'y", "k.B1'z", "b"};
  for (int i = 0; i < 4; ++i)
    if (std::abs(v[i]) > 1e-3) parts.push_back(fmt::format("{:+.3f} {}", v[i], names[i]));
  return fmt::format("{}", fmt::join(parts, " "));
}

}  // namespace

Identifiability AnalyzeIdentifiability(const CalibrationProblem& p, double rank_tol) {
  Identifiability id;
  id.rank_tol = rank_tol;
  const double eig_tol = rank_tol * rank_tol;
  const SymmetricPseudoInverse<4> ephi = PseudoInverseOfSymmetric<4>(p.Gram(), eig_tol);
  const SymmetricPseudoInverse<9> eq = PseudoInverseOfSymmetric<9>(p.Q(), eig_tol);
  id.projector_phi = ephi.projector;
  id.projector_q = eq.projector;
  id.phi_eigenvalues = ephi.eigenvalues;
  id.q_eigenvalues = eq.eigenvalues;
  id.rank_phi = ephi.rank;
  id.rank_q = eq.rank;
  id.rank = id.rank_phi * id.rank_q;
  // J^T J = Q kron Phi: singular values of J are sqrt(lambda_Q lambda_Phi).
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 4; ++j) id.singular_values.push_back(std::sqrt(std::max(0.0, eq.eigenvalues[i] * ephi.eigenvalues[j])));
  std::sort(id.singular_values.begin(), id.singular_values.end(), std::greater<>());
  const double smax = id.singular_values.front();
  double smin = smax;
  for (double s : id.singular_values)
    if (s > rank_tol * smax) smin = s;
  id.condition = smin > 0 ? smax / smin : std::numeric_limits<double>::infinity();

  if (id.rank_q < 9) {
    // Constraint mode: C sees only the antisymmetric part and the trace of D = M a.
    id.unobservable.push_back(fmt::format(
        "the symmetric traceless part of every term of D = [k B1' + b] a ({} of 9 combinations each): of the "
        "constant term b a and of the three linear terms k B1'x, k B1'y, k B1'z - {} parameters; any interference "
        "that itself looks like a valid gradient (symmetric, traceless) is invisible to this mode",
        9 - id.rank_q, (9 - id.rank_q) * id.rank_phi));
  }
  for (int i = 0; i < 4; ++i) {
    if (ephi.kept[i] > 0) continue;
    Eigen::Vector4d v = ephi.eigenvectors.col(i);
    if (v.cwiseAbs().maxCoeff() == -v.minCoeff()) v = -v;
    id.unobservable.push_back(fmt::format(
        "the attitudes do not excite [B1'; 1] along {}: this combination of the linear and constant terms is "
        "unobservable in all {} residual groups - {} parameters",
        Describe(v), id.rank_q, id.rank_q));
  }
  return id;
}

Theta ProjectTheta(const Identifiability& id, const Theta& theta) {
  const Vector36 x = CalibrationProblem::ToInternal(theta);
  const Eigen::Map<const Eigen::Matrix<double, 4, 9>> X(x.data());
  const Eigen::Matrix<double, 4, 9> y = id.projector_phi * X * id.projector_q;
  return CalibrationProblem::FromInternal(Eigen::Map<const Vector36>(y.data()));
}

CramerRao CramerRaoBound(const CalibrationProblem& p, double sigma_nT, double rank_tol) {
  CramerRao c;
  c.sigma_nT = sigma_nT;
  const double eig_tol = rank_tol * rank_tol;
  const Eigen::Matrix4d phi_pinv = PseudoInverseOfSymmetric<4>(p.Gram(), eig_tol).inverse;
  const Eigen::Matrix<double, 9, 9> q_pinv = PseudoInverseOfSymmetric<9>(WeightedQ(p), eig_tol).inverse;
  c.covariance_internal = sigma_nT * sigma_nT * Kron(q_pinv, phi_pinv);
  c.mse_internal = c.covariance_internal.trace();
  // To theta order and units: theta_i = scale_i x_pi(i).
  const Vector36 scale = CalibrationProblem::Scale();
  for (int i = 0; i < kNumTheta; ++i)
    for (int k = 0; k < kNumTheta; ++k) {
      const int ti = CalibrationProblem::ThetaIndexOfInternal(i), tk = CalibrationProblem::ThetaIndexOfInternal(k);
      c.covariance_theta(ti, tk) = scale[ti] * scale[tk] * c.covariance_internal(i, k);
    }
  return c;
}

namespace {

// pinv(A) e = Phi^+ (Y_e C) Q^+ from Y_e = sum phi~_s e_s^T (4 x n).
Vector36 BiasOf(const CalibrationProblem& p, const Eigen::MatrixXd& ye, double rank_tol) {
  const Eigen::Matrix<double, 4, 9> rhs = ye * p.C().topRows(p.residuals_per_sample());
  return SolveKroneckerMinNorm(p.Gram(), rhs, p.Q(), rank_tol).x;
}

}  // namespace

Vector36 ModelErrorBias(const CalibrationProblem& p, const std::vector<Mat3>& g_ext, double rank_tol) {
  if (g_ext.size() != p.samples())
    throw std::invalid_argument(fmt::format("ModelErrorBias: {} tensors for {} samples", g_ext.size(), p.samples()));
  if (p.mode() == Mode::kReference) return Vector36::Zero();
  const int n = p.residuals_per_sample();
  Eigen::MatrixXd ye = Eigen::MatrixXd::Zero(4, n);
  for (std::size_t s = 0; s < p.samples(); ++s)
    ye.noalias() += p.Phi(s) * ModeFunctional(p.mode(), g_ext[s]).head(n).transpose();
  return BiasOf(p, ye, rank_tol);
}

Vector36 ModelErrorBias(const CalibrationProblem& p, const Eigen::Matrix<double, 4, 9>& phi_gext, double rank_tol) {
  if (p.mode() == Mode::kReference) return Vector36::Zero();
  const int n = p.residuals_per_sample();
  // The mode's functional L as a matrix (column i: L of the i-th unit tensor), so
  // Y_e = sum phi~ (L vec G_ext)^T = phi_gext L^T.
  Eigen::Matrix<double, 9, 9> l;
  for (int i = 0; i < 9; ++i) {
    Tensor9 e = Tensor9::Zero();
    e[i] = 1.0;
    l.col(i) = ModeFunctional(p.mode(), Unflatten(e));
  }
  return BiasOf(p, phi_gext * l.topRows(n).transpose(), rank_tol);
}

LlsSolution SolveGeneralisedLeastSquares(const CalibrationProblem& p, double rank_tol) {
  // Whitened normal equations: Phi X Q~ = Y Sigma^-1 C, minimum norm.
  const int n = p.residuals_per_sample();
  const Eigen::MatrixXd w = InverseBlock(ResidualNoiseCovariance(p.mode(), p.gradiometer().a()), n);
  const Eigen::MatrixXd c = p.C().topRows(n);
  const Eigen::Matrix<double, 4, 9> rhs = p.Ymat().leftCols(n) * w * c;
  return SolveKroneckerMinNorm(p.Gram(), rhs, WeightedQ(p), rank_tol);
}

double EstimateSigma(const CalibrationProblem& p, const Theta& theta, int rank) {
  const int n = p.residuals_per_sample();
  const Eigen::MatrixXd w = InverseBlock(ResidualNoiseCovariance(p.mode(), p.gradiometer().a()), n);
  const Vector36 x = CalibrationProblem::ToInternal(theta);
  double rss = 0;
  if (!p.has_samples()) {
    // From the sufficient statistics: sum r^T W r with r = y - C X^T phi~ is
    // tr(W Syy) - 2 tr(W C X^T Y) + tr(C^T W C X^T Phi X) (clamped at 0: it cancels).
    const Eigen::Map<const Eigen::Matrix<double, 4, 9>> X(x.data());
    const Eigen::MatrixXd c = p.C().topRows(n);
    const Eigen::MatrixXd syy = p.SyyMat().topLeftCorner(n, n);
    const Eigen::MatrixXd y = p.Ymat().leftCols(n);
    const Eigen::MatrixXd xt = X.transpose();
    rss = (w * syy).trace() - 2.0 * (w * c * xt * y).trace() + (c.transpose() * w * c * xt * p.Gram() * X).trace();
    rss = std::max(rss, 0.0);
    const double dof0 = static_cast<double>(p.samples()) * n - rank;
    return dof0 > 0 ? std::sqrt(rss / dof0) : std::numeric_limits<double>::quiet_NaN();
  }
  Eigen::VectorXd r(n);
  for (std::size_t s = 0; s < p.samples(); ++s) {
    double buf[9];
    p.SampleResidualsInternal(s, x.data(), buf, nullptr);
    for (int i = 0; i < n; ++i) r[i] = buf[i];
    rss += r.dot(w * r);
  }
  const double dof = static_cast<double>(p.samples()) * n - rank;
  return dof > 0 ? std::sqrt(rss / dof) : std::numeric_limits<double>::quiet_NaN();
}

double PredictedCompensationMse(const CalibrationProblem& p, const CramerRao& crlb, const Eigen::Vector4d& phi) {
  // delta M entries (index g) = (X^ - X)^T phi; delta vec(D) = P delta m with P the
  // reference-mode map M -> vec(M a).
  const Eigen::Matrix<double, 9, 9> pm = ResidualMap(Mode::kReference, p.gradiometer().a());
  Eigen::Matrix<double, 9, kNumTheta> dm = Eigen::Matrix<double, 9, kNumTheta>::Zero();
  for (int g = 0; g < 9; ++g)
    for (int q = 0; q < 4; ++q) dm(g, 4 * g + q) = phi[q];
  const Eigen::Matrix<double, 9, kNumTheta> j = pm * dm;
  return (j * crlb.covariance_internal * j.transpose()).trace();
}

double PredictedCompensationMseSum(const CalibrationProblem& p, const CramerRao& crlb, const Eigen::Matrix4d& gram) {
  const Eigen::Matrix<double, 9, 9> pm = ResidualMap(Mode::kReference, p.gradiometer().a());
  Eigen::Matrix<double, 9, 9> m;
  for (int g = 0; g < 9; ++g)
    for (int h = 0; h < 9; ++h) m(g, h) = gram.cwiseProduct(crlb.covariance_internal.block<4, 4>(4 * g, 4 * h)).sum();
  return (pm.transpose() * pm * m).trace();
}

void RegisterGls(EstimatorRegistry& r) {
  const EstimatorInfo info{"gls",
                           "generalised least squares with the difference-algorithm noise covariance "
                           "(equals lls here: same regressors in every equation)",
                           /*uses_bounds=*/false, /*needs_box=*/false, /*stochastic=*/false, Accuracy::kExact,
                           /*objective_ratio=*/1.0, ClosedFormSettingTable(), "eigen", /*statistics_only=*/true};
  r.Add(info, [info](const std::string&) {
    return std::make_unique<ClosedFormEstimator>(info, &SolveGeneralisedLeastSquares);
  });
}

}  // namespace gradcomp
