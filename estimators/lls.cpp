#include "estimators/lls.hpp"

#include <algorithm>
#include <fmt/format.h>

#include "estimators/pseudo_inverse.hpp"
#include "estimators/prior.hpp"
#include "estimators/registry.hpp"
#include "estimators/streaming_qr.hpp"

namespace gradcomp {

namespace {

// Settings of lls and gls, typed (the rows of ClosedFormSettingTable, checked there).
struct ClosedFormSettings {
  double rank_tol = 1e-7;
  double ridge = 0.0;

  static ClosedFormSettings Read(const std::string& name, const Settings& s) {
    s.Check(name, ClosedFormSettingTable());
    ClosedFormSettings c;
    c.rank_tol = s.Number("rank_tol", c.rank_tol);
    c.ridge = s.Number("ridge", c.ridge);
    return c;
  }
  bool IsValid(std::string*) const { return true; }  // the table's ranges are all there is
};

}  // namespace

const SettingTable& ClosedFormSettingTable() {
  static const SettingTable table = {
      {"rank_tol", SettingType::kNumber, "1e-7", "(0, 1)",
       "relative singular-value tolerance: singular values below rank_tol times the largest count as zero "
       "(the numerical rank reported, the minimum-norm solution along the rest); for the coefficients model those "
       "of its 4x4 Gram and the mode's map, for the other affine models those of a QR of the rows (tolles-lawson: "
       "with equilibrated columns, minimum |D x|, D the columns' norms)"},
      {"ridge", SettingType::kNumber, "0", ">= 0",
       "ridge lambda: minimise F + lambda |p|^2, p the model's parameters in their physical units "
       "(MagNav.jl's lambda for tolles-lawson; with lambda > 0 the coefficients are solved through the "
       "dense normal equations)"},
  };
  return table;
}

void ClosedFormEstimator::CheckOptions(const EstimatorOptions& o) const {
  CheckGenericOptions(o);
  TypedSettings<ClosedFormSettings>(info_.name, o.settings);
}

ClosedFormEstimator::ClosedFormEstimator(EstimatorInfo info, Solver solve)
    : info_(std::move(info)), solve_(solve) {}

EstimatorSummary ClosedFormEstimator::DoSolveModel(const ModelProblem& mp, const EstimatorOptions& o,
                                              const ParameterBounds&) {
  const ClosedFormSettings settings = TypedSettings<ClosedFormSettings>(info_.name, o.settings);
  const double tol = settings.rank_tol;
  // Ridge breaks the Kronecker structure of the coefficients' normal equations: the
  // dense path then serves every model alike.
  if (!mp.uses_linear_forms() || settings.ridge > 0) {
    const GenericLlsResult g =
        SolveModelLeastSquares(mp, tol, o.max_iterations > 0 ? o.max_iterations : 100, settings.ridge);
    EstimatorSummary sum;
    sum.status = g.converged ? SolveStatus::kConverged : SolveStatus::kMaxIterations;
    sum.parameters = mp.FromInternal(g.x);
    sum.iterations = sum.evaluations = g.iterations;
    sum.rank = g.rank;
    sum.message = g.message;
    return sum;
  }
  const CalibrationProblem& p = mp.linear();
  const LlsSolution s = solve_(p, tol);
  EstimatorSummary sum;
  sum.status = SolveStatus::kConverged;
  sum.parameters = CalibrationProblem::FromInternal(s.x);
  sum.iterations = sum.evaluations = 1;
  sum.rank = s.rank;
  sum.message = fmt::format("rank(Phi) {} x rank(Q) {}", s.rank_phi, s.rank_q);
  return sum;
}


LlsSolution SolveKroneckerMinNorm(const Eigen::Matrix4d& phi, const Eigen::Matrix<double, 4, 9>& rhs,
                                  const Eigen::Matrix<double, 9, 9>& q, double rank_tol) {
  LlsSolution s;
  const double eig_tol = rank_tol * rank_tol;
  const SymmetricPseudoInverse<4> phi_pinv = PseudoInverseOfSymmetric<4>(phi, eig_tol);
  const SymmetricPseudoInverse<9> q_pinv = PseudoInverseOfSymmetric<9>(q, eig_tol);
  s.rank_phi = phi_pinv.rank, s.phi_eigenvalues = phi_pinv.eigenvalues;
  s.rank_q = q_pinv.rank, s.q_eigenvalues = q_pinv.eigenvalues;
  const Eigen::Matrix<double, 4, 9> x = phi_pinv.inverse * rhs * q_pinv.inverse;
  s.x = Eigen::Map<const Vector36>(x.data());
  s.rank = s.rank_phi * s.rank_q;
  return s;
}

namespace {

// An affine model with a core factor (calibration_model.hpp, CoreFactor): min F
// (+ ridge |T x|^2, + the prior's term) by an orthogonal factorisation of the data's
// R with the prior's and the ridge's rows appended, never the normal equations (whose
// rounding costs eps cond^2: see streaming_qr.hpp). The rank counts the design's
// singular values above rank_tol times the largest, a rank-deficient problem gets the
// minimiser of smallest norm: both with equilibrated columns (|D x|, D the columns'
// norms) for a model that says so (EquilibratesItsDesign), else in internal coordinates.
GenericLlsResult SolveAffineByQr(const ModelProblem& p, double rank_tol, double ridge) {
  const int d = p.dimension();
  const Eigen::MatrixXd& r = p.CoreFactor();
  StreamingQr qr(d);
  // R's rows are rows of [J | -y] of a problem with the same F.
  qr.AddRows(r.leftCols(d), -r.col(d));
  if (const PriorTerm* prior = p.prior()) {  // rows U (x - x0): J = U, y = U x0
    const int k = prior->rank();
    Eigen::VectorXd r0(k);
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> u(k, d);
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(d);
    prior->Residuals(zero.data(), r0.data(), u.data());
    qr.AddRows(u, -r0);
  }
  if (ridge > 0) {  // lambda |p|^2 with p = T x (FromInternal is linear)
    Eigen::MatrixXd t(d, d);
    for (int i = 0; i < d; ++i) t.col(i) = p.FromInternal(Eigen::VectorXd::Unit(d, i));
    qr.AppendRidge(t, ridge);
  }
  // Equilibrated columns or internal coordinates, as the model declares.
  const bool equilibrate = p.model().EquilibratesItsDesign();
  const QrSolution s = qr.Solve(rank_tol, equilibrate ? ColumnScaling::kEquilibrate : ColumnScaling::kNone);
  GenericLlsResult out;
  out.x = s.x;
  out.rank = s.rank;
  out.iterations = 1;
  out.message = fmt::format("QR of the design{}, {} unknowns, rank {}, condition number {:.3g}",
                            equilibrate ? " (columns equilibrated)" : "", d, s.rank, s.condition_number);
  if (ridge > 0) out.message += fmt::format(", ridge {:g}", ridge);
  if (p.prior() != nullptr) out.message += fmt::format(", with the prior ({} directions)", p.prior()->rank());
  return out;
}

}  // namespace

GenericLlsResult SolveModelLeastSquares(const ModelProblem& p, double rank_tol, long long max_iterations,
                                        double ridge) {
  const int d = p.dimension();
  if (p.affine() && p.CoreFactor().rows() == d + 1) return SolveAffineByQr(p, rank_tol, ridge);
  GenericLlsResult out;
  out.x = Eigen::VectorXd::Zero(d);
  const double eig_tol = rank_tol * rank_tol;
  // Ridge: lambda |p|^2 with p = T x (FromInternal is linear), i.e. x^T (lambda T^T T) x.
  Eigen::MatrixXd penalty;
  if (ridge > 0) {
    Eigen::MatrixXd t(d, d);
    for (int i = 0; i < d; ++i) t.col(i) = p.FromInternal(Eigen::VectorXd::Unit(d, i));
    penalty = ridge * (t.transpose() * t);
  }
  // The objective minimised: F, plus the ridge term.
  auto objective = [&](const Eigen::VectorXd& x, double* g) {
    double v = p.ObjectiveAndGradient(x.data(), g);
    if (ridge > 0) {
      const Eigen::VectorXd px = penalty * x;
      v += x.dot(px);
      if (g) Eigen::Map<Eigen::VectorXd>(g, d) += 2.0 * px;
    }
    return v;
  };
  Eigen::VectorXd grad(d);
  double f = objective(out.x, grad.data());
  // Newton steps on the Gauss-Newton model of F (exact for affine models: one step).
  for (long long it = 0; it < std::max<long long>(1, max_iterations); ++it) {
    Eigen::MatrixXd h = p.Hessian(out.x.data());
    if (ridge > 0) h += 2.0 * penalty;
    const DynamicPseudoInverse pinv = PseudoInverseOfSymmetricDynamic(h, eig_tol);
    out.rank = pinv.rank;
    const Eigen::VectorXd step = -(pinv.inverse * grad);
    ++out.iterations;
    double t = 1.0;
    Eigen::VectorXd trial = out.x + step;
    double ft = objective(trial, nullptr);
    for (int halve = 0; halve < 40 && !(ft <= f) && p.affine() == false; ++halve) {
      t *= 0.5;
      trial = out.x + t * step;
      ft = objective(trial, nullptr);
    }
    if (p.affine()) {
      out.x = trial;
      out.message = ridge > 0 ? fmt::format("normal equations of {} unknowns with ridge {:g}, rank {}", d, ridge, out.rank)
                              : fmt::format("normal equations of {} unknowns, rank {}", d, out.rank);
      if (p.prior() != nullptr) out.message += fmt::format(" with the prior ({} directions)", p.prior()->rank());
      return out;
    }
    if (!(ft <= f)) {
      out.message = fmt::format("Gauss-Newton: no decrease after {} iterations (rank {})", out.iterations, out.rank);
      return out;
    }
    const double decrease = f - ft;
    out.x = trial;
    f = objective(out.x, grad.data());
    if (decrease <= 1e-15 * std::max(f, p.ZeroObjective() * 1e-30) || step.norm() * t <= 1e-12 * (1 + out.x.norm())) {
      out.message = fmt::format("Gauss-Newton converged after {} iterations (rank {})", out.iterations, out.rank);
      return out;
    }
  }
  out.converged = false;
  out.message = fmt::format("Gauss-Newton: iteration limit {} (rank {})", out.iterations, out.rank);
  return out;
}

LlsSolution SolveLeastSquaresMinNorm(const CalibrationProblem& p, double rank_tol) {
  return SolveKroneckerMinNorm(p.Gram(), p.YC(), p.Q(), rank_tol);
}

void RegisterLls(EstimatorRegistry& r) {
  const EstimatorInfo info{"lls", "linear least squares, minimum-norm when rank-deficient (4x4 Gram, O(m))",
                           /*uses_bounds=*/false, /*needs_box=*/false, /*stochastic=*/false, Accuracy::kExact,
                           /*objective_ratio=*/1.0, ClosedFormSettingTable(), "eigen", /*statistics_only=*/true};
  r.Add(info, [info](const std::string&) {
    return std::make_unique<ClosedFormEstimator>(info, &SolveLeastSquaresMinNorm);
  });
}

}  // namespace gradcomp
