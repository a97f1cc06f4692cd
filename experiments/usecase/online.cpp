#include "experiments/usecase/online.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <fmt/format.h>

#include "estimators/uncertainty.hpp"
#include "model/common.hpp"

namespace gradcomp {

void OnlineSettings::Check(const std::string& forgetting_option, const std::string& drift_option) const {
  if (!(forgetting > 0 && forgetting <= 1))
    throw InputError(fmt::format("{} {}: expected a forgetting factor in (0, 1]", forgetting_option, forgetting));
  if (!(drift_nT_per_sqrt_s >= 0) || !std::isfinite(drift_nT_per_sqrt_s))
    throw InputError(fmt::format("{} {}: expected a drift rate >= 0 (nT/sqrt(s))", drift_option, drift_nT_per_sqrt_s));
}

std::string OnlineSettings::Describe() const {
  return kind == OnlineKind::kKalman ? fmt::format("kalman, drift {} nT/sqrt(s)", drift_nT_per_sqrt_s)
                                     : fmt::format("rls, forgetting {}", forgetting);
}

namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The model's internal coordinates are linear in its parameters (x = J p) for every
// affine model (a scaling, and for the coefficients a reordering too): J from the model.
Eigen::MatrixXd InternalMap(const CalibrationModel& model) {
  const int n = model.Dimension();
  if (model.ToInternal(Eigen::VectorXd::Zero(n)).norm() != 0)
    throw std::logic_error("online compensation: the model's internal coordinates are not linear");
  Eigen::MatrixXd j(n, n);
  for (int i = 0; i < n; ++i) j.col(i) = model.ToInternal(Eigen::VectorXd::Unit(n, i));
  return j;
}

}  // namespace

AppendedColumns CompensateOnline(const Compensator& cal, const Recording& rec, const OnlineSettings& online) {
  const CalibrationModel& model = cal.model();
  const CoefficientsFile& file = cal.file();
  if (!cal.PerRow() || !model.Affine())
    throw InputError(fmt::format("{}: model '{}' has no online form: --online follows the per-row affine models of "
                                 "the gradiometer (coefficients, eddy); {}",
                                 cal.source(), model.Name(),
                                 cal.PerRow() ? "this model's parameters enter its residuals nonlinearly"
                                              : "this one fits filtered rows of the whole recording"));
  online.Check("--forgetting", "--drift-rate");
  cal.CheckRecording(rec, rec.source, {});
  if (rec.sensors < 4)
    throw InputError(fmt::format("{}: has {} vector sensor(s); model '{}' reads four", rec.source, rec.sensors,
                                 model.Name()));
  // The prior: the calibration and its covariance, in internal coordinates.
  const GaussianPrior prior = PriorOf(file, model, cal.source());
  if (!(prior.sigma_nT > 0))
    throw InputError(fmt::format("{}: key \"uncertainty.sigma_nT\": online compensation needs the noise sigma the "
                                 "covariance was computed with (> 0)",
                                 cal.source()));
  const Mode mode = ModeFromString(file.mode);
  const ModelProblem problem(model, rec, cal.gradiometer(), mode);
  const int n = model.Dimension(), m = problem.residuals_per_sample();
  const Eigen::MatrixXd j = InternalMap(model);
  OnlineOptions o;
  o.kind = online.kind;
  o.forgetting = online.forgetting;
  o.sigma = prior.sigma_nT;
  // The random walk of the nT parameters, in internal coordinates: J diag(q) J^T, diagonal
  // since J maps each parameter to one coordinate.
  Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; ++i)
    if (model.Parameters()[static_cast<std::size_t>(i)].unit == "nT") q[i] = std::pow(online.drift_nT_per_sqrt_s, 2);
  const Eigen::MatrixXd q_internal = j * q.asDiagonal() * j.transpose();
  o.drift_variance_per_s = q_internal.diagonal();
  if ((q_internal - Eigen::MatrixXd(o.drift_variance_per_s.asDiagonal())).norm() > 1e-12 * q_internal.norm())
    throw std::logic_error("online compensation: a parameter maps to several internal coordinates");
  OnlineLeastSquares filter(model.ToInternal(prior.mean), j * prior.covariance * j.transpose(), o);
  // The mode's residual noise covariance per unit sigma^2 (the model's own per sample
  // when it has one), whitened away: L^-1 r has covariance sigma^2 I.
  const Eigen::MatrixXd mode_cov =
      ResidualNoiseCovariance(mode, cal.gradiometer().a()).topLeftCorner(m, m);
  const std::vector<Vec3> rate = model.NeedsRate() ? ReferenceRate(rec) : std::vector<Vec3>();
  AppendedColumns out;
  out.names = Compensator::TensorColumns();
  for (const ModelParameter& p : model.Parameters()) out.names.push_back("drift_" + p.name);
  const std::size_t width = out.names.size();
  out.values.resize(width * rec.rows);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd r(m);
  RowMatrix jac(m, n);
  Eigen::MatrixXd cov(m, m);
  for (std::size_t s = 0; s < rec.rows; ++s) {
    // Compensated with the coefficients known before this row.
    Mat3 g, gm;
    cal.CompensateRowWith(model.FromInternal(filter.x()), rec, s, rate.empty() ? Vec3::Zero() : rate[s], &g, &gm);
    double* row = out.values.data() + width * s;
    for (int k = 0; k < 9; ++k) row[k] = g(k / 3, k % 3), row[9 + k] = gm(k / 3, k % 3);
    // The row's residuals r = y - A x: y = r(0), A = -dr/dx (affine).
    problem.SampleResiduals(s, zero.data(), r.data(), jac.data());
    if (!model.SampleNoiseCovariance(problem, s, filter.x().data(), &cov)) cov = mode_cov;
    const Eigen::LLT<Eigen::MatrixXd> chol(cov);
    const Eigen::MatrixXd a = chol.matrixL().solve(Eigen::MatrixXd(-jac));
    const Eigen::VectorXd y = chol.matrixL().solve(r);
    const double dt = rec.has_t && s > 0 ? rec.t_s[s] - rec.t_s[s - 1] : 1.0;
    filter.Update(a, y, dt > 0 ? dt : 0.0);
    const Eigen::VectorXd drift = model.FromInternal(filter.x()) - prior.mean;
    for (int i = 0; i < n; ++i) row[18 + i] = drift[i];
  }
  return out;
}

}  // namespace gradcomp
