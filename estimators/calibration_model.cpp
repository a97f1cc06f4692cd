#include "estimators/calibration_model.hpp"

#include "estimators/streaming_qr.hpp"

#include "model/suggest.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <stdexcept>

#include "estimators/array_model.hpp"
#include "estimators/coefficients_model.hpp"
#include "estimators/eddy_model.hpp"
#include "estimators/estimator.hpp"
#include "estimators/physical_model.hpp"
#include "estimators/sensor_model.hpp"
#include "estimators/tolles_lawson_model.hpp"

namespace gradcomp {

ParameterBounds ParameterBounds::Unbounded(int n) {
  ParameterBounds b;
  b.lower = Eigen::VectorXd::Constant(n, -std::numeric_limits<double>::infinity());
  b.upper = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  return b;
}

ParameterBounds CalibrationModel::BoundsPreset(const std::string& name) const {
  if (name == "none") return ParameterBounds::Unbounded(Dimension());
  std::vector<std::string> names = {"none"};
  for (const auto& n : BoundsPresets()) names.push_back(n);
  throw InputError(fmt::format("model '{}' does not accept bounds '{}'; expected {}", Name(), name,
                               fmt::join(names, " or ")));
}

ParameterBounds CalibrationModel::DefaultBox() const {
  ParameterBounds b;
  const auto& ps = Parameters();
  b.lower.resize(Dimension());
  b.upper.resize(Dimension());
  for (int i = 0; i < Dimension(); ++i) b.lower[i] = ps[i].box_lower, b.upper[i] = ps[i].box_upper;
  return b;
}

Eigen::VectorXd CalibrationModel::ToInternal(const Eigen::VectorXd& p) const {
  Eigen::VectorXd x(Dimension());
  for (int i = 0; i < Dimension(); ++i) x[i] = p[i] / Parameters()[i].scale;
  return x;
}

Eigen::VectorXd CalibrationModel::FromInternal(const Eigen::VectorXd& x) const {
  Eigen::VectorXd p(Dimension());
  for (int i = 0; i < Dimension(); ++i) p[i] = x[i] * Parameters()[i].scale;
  return p;
}

ParameterBounds CalibrationModel::ToInternal(const ParameterBounds& b) const {
  // Scales are positive, so the order of the sides is kept; infinities stay infinite.
  return ParameterBounds{ToInternal(b.lower), ToInternal(b.upper)};
}

const SettingTable& CalibrationModel::SettingsTable() const {
  static const SettingTable none;
  return none;
}

std::vector<std::string> CalibrationModel::SettingKeys() const {
  std::vector<std::string> keys;
  for (const SettingSpec& row : SettingsTable()) keys.push_back(row.name);
  return keys;
}

std::shared_ptr<const CalibrationModel> CalibrationModel::Configure(const Settings& settings) const {
  // Not owned: the registry's models live for the whole program.
  if (settings.empty()) return std::shared_ptr<const CalibrationModel>(std::shared_ptr<const CalibrationModel>(), this);
  const SettingTable& table = SettingsTable();
  const std::vector<std::string> keys = SettingKeys();
  for (const auto& [key, value] : settings.values()) {
    if (table.empty())
      throw InputError(fmt::format("model '{}' has no settings; got '{}={}'", Name(), key, value));
    const std::string& name = key;  // (a structured binding cannot be captured before C++20's clang)
    const auto row = std::find_if(table.begin(), table.end(), [&](const SettingSpec& r) { return r.name == name; });
    if (row == table.end())
      throw InputError(fmt::format("model '{}': unknown setting '{}'{}; known settings: {} (`gradcomp models` lists "
                                   "them)",
                                   Name(), key, DidYouMean(key, keys), fmt::join(keys, ", ")));
    const std::string err = CheckSettingValue(*row, value);
    if (!err.empty()) throw InputError(fmt::format("model '{}': setting '{}': {}", Name(), key, err));
  }
  return Configured(settings);
}

std::shared_ptr<const CalibrationModel> CalibrationModel::Configured(const Settings&) const {
  throw std::logic_error("model " + Name() + " has a settings table but does not read it (Configured)");
}

void CalibrationModel::SplitSettings(const Settings& all, Settings* model_settings, Settings* rest) const {
  const std::vector<std::string> keys = SettingKeys();
  for (const auto& [key, value] : all.values())
    (std::find(keys.begin(), keys.end(), key) != keys.end() ? model_settings : rest)->Set(key, value);
}

AffineRows CalibrationModel::BuildRows(const Recording&, std::size_t, std::size_t) const {
  throw std::logic_error("model " + Name() + " reads the gradiometer and builds no rows of its own");
}

Eigen::VectorXd CalibrationModel::ScalarInterference(const Eigen::VectorXd&, const Recording&) const {
  throw std::logic_error("model " + Name() + " is no scalar-magnetometer model");
}

AppendedColumns CalibrationModel::CompensationColumns(const Eigen::VectorXd&, const Recording& rec) const {
  throw InputError(fmt::format("{}: model '{}' is compensated from the gradiometer's tensor, not by columns of its own",
                               rec.source, Name()));
}

void CalibrationModel::CoreResiduals(const ModelProblem& p, std::size_t s, const double* z, double* r,
                                     double* jac) const {
  if (!UsesGradiometer()) {
    // Own rows: r = y_s - A_s z, dr/dz = -A_s.
    const AffineRows& rows = p.rows();
    const auto a = rows.a.row(static_cast<Eigen::Index>(s));
    const Eigen::Map<const Eigen::VectorXd> zv(z, a.size());
    r[0] = rows.y[static_cast<Eigen::Index>(s)] - a.dot(zv);
    if (jac)
      for (Eigen::Index k = 0; k < a.size(); ++k) jac[k] = -a[k];
    return;
  }
  if (!CoreIsCoefficients()) throw std::logic_error("model " + Name() + " must define CoreResiduals");
  p.linear().SampleResidualsInternal(s, z, r, jac);
}

void CalibrationModel::Lift(const double* x, double* z, double* dzdx) const {
  const int d = Dimension();
  std::copy(x, x + d, z);
  if (dzdx) {
    Eigen::Map<Eigen::MatrixXd> m(dzdx, CoreDimension(), d);
    m.setIdentity();
  }
}

Mat3 CalibrationModel::Compensate(const Eigen::VectorXd& p, const Mat3& gm, const Vec3& b1, const Vec3&,
                                  const Mat3& a) const {
  return gradcomp::Compensate(gm, Coefficients::FromTheta(ImpliedTheta(p)), b1, a);
}

std::string CalibrationModel::DescribeDirection(const Eigen::VectorXd& x) const {
  // x in internal coordinates, unit norm: name the components above 0.05.
  std::vector<int> idx;
  for (int i = 0; i < x.size(); ++i)
    if (std::abs(x[i]) > 0.05) idx.push_back(i);
  std::sort(idx.begin(), idx.end(), [&](int a, int b) { return std::abs(x[a]) > std::abs(x[b]); });
  std::vector<std::string> parts;
  for (int i : idx) parts.push_back(fmt::format("{:+.3f} {}", x[i], Parameters()[i].name));
  return fmt::format("{}", fmt::join(parts, " "));
}

const std::vector<const CalibrationModel*>& Models() {
  static const std::vector<const CalibrationModel*> models = {&CoefficientsModel(), &PhysicalModel(),
                                                              &EddyModel(), &TollesLawsonModel(),
                                                              &SensorModel(), &ArrayCoefficients()};
  return models;
}

std::string ModelNamesText() {
  std::vector<std::string> names;
  for (const auto* m : Models()) names.push_back(m->Name());
  return fmt::format("{}", fmt::join(names, ", "));
}

const CalibrationModel& ModelByName(const std::string& name) {
  for (const auto* m : Models())
    if (m->Name() == name) return *m;
  throw InputError(fmt::format("unknown model '{}'; valid models: {}", name, ModelNamesText()));
}

unsigned CalibrationModel::RecordingColumns(Mode m) const {
  return (m == Mode::kReference ? kColumnsGref : 0u) | (NeedsRate() ? kColumnsTime : 0u);
}

std::vector<Vec3> ReferenceRate(const Recording& rec) {
  if (!rec.has_t)
    throw InputError(fmt::format("{}: the eddy model needs a t column (s) to differentiate B1' in time", rec.source));
  const std::size_t n = rec.rows;
  if (n < 2) throw InputError(fmt::format("{}: the eddy model needs at least 2 rows to differentiate B1'", rec.source));
  std::vector<double> dt(n - 1);
  for (std::size_t s = 0; s + 1 < n; ++s) {
    dt[s] = rec.t_s[s + 1] - rec.t_s[s];
    if (!(dt[s] > 0))
      throw InputError(fmt::format("{}: data row {}: t = {} does not increase (previous row t = {}); the eddy "
                                   "model needs increasing times",
                                   rec.source, s + 2, rec.t_s[s + 1], rec.t_s[s]));
  }
  std::vector<double> sorted = dt;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double gap = 1.5 * sorted[sorted.size() / 2];
  // Segment boundaries: a spacing above `gap` separates rows s and s + 1.
  auto linked = [&](std::size_t s) { return dt[s] <= gap; };  // rows s and s + 1 in one segment
  std::vector<Vec3> rate(n, Vec3::Zero());
  for (std::size_t s = 0; s < n; ++s) {
    const bool prev = s > 0 && linked(s - 1), next = s + 1 < n && linked(s);
    if (prev && next) {
      rate[s] = (rec.B(s + 1, 0) - rec.B(s - 1, 0)) / (rec.t_s[s + 1] - rec.t_s[s - 1]);
    } else if (next) {
      rate[s] = (rec.B(s + 1, 0) - rec.B(s, 0)) / dt[s];
    } else if (prev) {
      rate[s] = (rec.B(s, 0) - rec.B(s - 1, 0)) / dt[s - 1];
    }  // an isolated row (gaps on both sides): no derivative, zero
  }
  return rate;
}

ModelProblem::ModelProblem(const CalibrationProblem& linear)
    : linear_(&linear), model_(&CoefficientsModel()), mode_(linear.mode()) {}

ModelProblem::ModelProblem(const CalibrationModel& model, const Recording& rec, const Gradiometer& grad, Mode mode)
    : ModelProblem(model, rec, grad, mode, 0, rec.rows) {}

ModelProblem::ModelProblem(const CalibrationModel& model, const Recording& rec, const Gradiometer& grad, Mode mode,
                           std::size_t first, std::size_t count)
    : model_(&model), rec_(&rec), first_(first), mode_(mode) {
  if (!model.UsesGradiometer()) {
    BuildOwnRows(rec, first, count);
    return;
  }
  if (!model.Supports(mode))
    throw InputError(fmt::format("model '{}' does not support mode '{}'{}", model.Name(), ToString(mode),
                                 SensorsMode(mode) ? fmt::format(" (the {} mode calibrates model 'sensors')", ToString(mode))
                                                   : std::string()));
  model.CheckData(rec, first, count);
  // The scalar and integrated modes have no residuals of the seed's coefficients: the
  // gradiometer's data (G_m, B1') come from the constraint mode's problem, whose
  // residuals the model's own replace.
  owned_ = std::make_unique<CalibrationProblem>(rec, grad, SensorsMode(mode) ? Mode::kConstraint : mode, first,
                                                count);
  linear_ = owned_.get();
  if (model.NeedsRate()) {
    const std::vector<Vec3> all = ReferenceRate(rec);
    rate_.assign(all.begin() + static_cast<std::ptrdiff_t>(first),
                 all.begin() + static_cast<std::ptrdiff_t>(first + count));
  }
  own_residuals_ = model.SampleResidualCount(mode) != ResidualsPerSample(mode);
  if (!model.CoreIsCoefficients()) AccumulateDense();
}

ModelProblem::ModelProblem(const CalibrationModel& model, const Recording& rec)
    : ModelProblem(model, rec, 0, rec.rows) {}

ModelProblem::ModelProblem(const CalibrationModel& model, const Recording& rec, std::size_t first, std::size_t count)
    : model_(&model), rec_(&rec), first_(first) {
  if (model.UsesGradiometer())
    throw InputError(fmt::format("model '{}' reads the gradiometer: it needs an array and a mode", model.Name()));
  BuildOwnRows(rec, first, count);
}

void ModelProblem::BuildOwnRows(const Recording& rec, std::size_t first, std::size_t count) {
  if (first > rec.rows || count > rec.rows - first)
    throw InputError(fmt::format("{}: rows {} to {} requested of {}", rec.source, first, first + count, rec.rows));
  rows_ = std::make_unique<AffineRows>(model_->BuildRows(rec, first, count));
  const AffineRows& r = *rows_;
  if (r.a.cols() != core_dimension() || r.y.size() != r.a.rows())
    throw std::logic_error(fmt::format("model {} built {} x {} rows for {} targets and {} unknowns", model_->Name(),
                                       r.a.rows(), r.a.cols(), r.y.size(), core_dimension()));
  rows_samples_ = static_cast<std::size_t>(r.a.rows());
  // F(z) = |y - A z|^2 = Syy + 2 z^T g + z^T H z with g = -A^T y, H = A^T A.
  syy_ = r.y.squaredNorm();
  h_ = r.a.transpose() * r.a;
  g_ = -(r.a.transpose() * r.y);
  StreamingQr qr(core_dimension());
  qr.AddRows(r.a, r.y);
  factor_ = qr.R();
}

const CalibrationProblem& ModelProblem::linear() const {
  if (!linear_)
    throw std::logic_error(fmt::format("model {} has no gradiometer problem (no array, no mode)", model_->Name()));
  return *linear_;
}

const AffineRows& ModelProblem::rows() const {
  if (!rows_) throw std::logic_error(fmt::format("model {} reads the gradiometer: no rows of its own", model_->Name()));
  return *rows_;
}

void ModelProblem::AccumulateDense() {
  // r_s(z) = r_s(0) + J_s z, so F = Syy + 2 z^T sum J^T r(0) + z^T sum J^T J z.
  const int c = core_dimension(), n = residuals_per_sample();
  h_ = Eigen::MatrixXd::Zero(c, c);
  g_ = Eigen::VectorXd::Zero(c);
  const Eigen::VectorXd z0 = Eigen::VectorXd::Zero(c);
  Eigen::VectorXd r(n);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> j(n, c);
  syy_ = 0;
  // The same rows into the factor of [J | -y], y = -r(0).
  StreamingQr qr(c);
  for (std::size_t s = 0; s < samples(); ++s) {
    model_->CoreResiduals(*this, s, z0.data(), r.data(), j.data());
    h_.noalias() += j.transpose() * j;
    g_.noalias() += j.transpose() * r;
    syy_ += r.squaredNorm();
    for (int i = 0; i < n; ++i) qr.AddRow(j.row(i).data(), -r[i]);
  }
  factor_ = qr.R();
}

double ModelProblem::Objective(const double* x) const {
  // The coefficients model: exactly today's sufficient-statistics objective.
  if (uses_linear_forms()) return linear_->ObjectiveInternal(x);
  return ObjectiveAndGradient(x, nullptr);
}

double ModelProblem::DataObjective(const double* x) const {
  if (is_coefficients()) return linear_->ObjectiveInternal(x);
  return DataObjectiveAndGradient(x, nullptr);
}

double ModelProblem::ObjectiveAndGradient(const double* x, double* grad) const {
  const double f = DataObjectiveAndGradient(x, grad);
  return prior_ ? f + prior_->Value(x, grad) : f;
}

double ModelProblem::DataObjectiveAndGradient(const double* x, double* grad) const {
  const int d = dimension(), c = core_dimension();
  const bool lifted = !model_->Affine();
  Eigen::VectorXd zbuf;
  Eigen::MatrixXd dzdx;
  const double* z = x;
  if (lifted) {
    zbuf.resize(c);
    if (grad) dzdx.resize(c, d);
    model_->Lift(x, zbuf.data(), grad ? dzdx.data() : nullptr);
    z = zbuf.data();
  }
  double f = 0;
  Eigen::VectorXd gz;
  double* gzp = grad;
  if (grad && lifted) {
    gz.resize(c);
    gzp = gz.data();
  }
  if (model_->CoreIsCoefficients()) {
    f = linear_->ObjectiveAndGradientInternal(z, gzp);
  } else if (rows_) {
    // A model with its own rows: F = |R11 z + r12|^2 + rho^2 from the factor of
    // [A | -y] (CoreFactor), without the cancellation of |y|^2 + 2 z^T g + z^T H z,
    // whose terms are each about |y|^2 (a scalar magnetometer's 5e4 nT per row) while
    // F is nT^2: that form rounds F to about 1e-16 |y|^2.
    const Eigen::Map<const Eigen::VectorXd> zv(z, c);
    const auto r11 = factor_.topLeftCorner(c, c).triangularView<Eigen::Upper>();
    Eigen::VectorXd e = r11 * zv;
    e += factor_.col(c).head(c);
    f = e.squaredNorm() + factor_(c, c) * factor_(c, c);
    if (gzp) {
      Eigen::VectorXd rte = r11.transpose() * e;
      Eigen::Map<Eigen::VectorXd>(gzp, c) = 2.0 * rte;
    }
  } else {
    const Eigen::Map<const Eigen::VectorXd> zv(z, c);
    const Eigen::VectorXd hz = h_ * zv;
    f = ZeroObjective() + 2.0 * zv.dot(g_) + zv.dot(hz);
    if (gzp) Eigen::Map<Eigen::VectorXd>(gzp, c) = 2.0 * (g_ + hz);
  }
  if (grad && lifted) Eigen::Map<Eigen::VectorXd>(grad, d) = dzdx.transpose() * gz;
  return f;
}

Eigen::MatrixXd ModelProblem::CoreHessian() const {
  if (model_->CoreIsCoefficients()) return linear_->HessianInternal();
  return 2.0 * h_;
}

Eigen::MatrixXd ModelProblem::Hessian(const double* x) const {
  Eigen::MatrixXd h;
  if (model_->Affine()) {
    h = CoreHessian();
  } else {
    const int d = dimension(), c = core_dimension();
    Eigen::VectorXd z(c);
    Eigen::MatrixXd dzdx(c, d);
    model_->Lift(x, z.data(), dzdx.data());
    h = dzdx.transpose() * CoreHessian() * dzdx;
  }
  if (prior_) h += 2.0 * prior_->lambda();
  return h;
}

void ModelProblem::SampleResiduals(std::size_t s, const double* x, double* r, double* jac) const {
  if (model_->Affine()) {
    model_->CoreResiduals(*this, s, x, r, jac);
    return;
  }
  const int d = dimension(), c = core_dimension(), n = residuals_per_sample();
  Eigen::VectorXd z(c);
  Eigen::MatrixXd dzdx(c, d);
  model_->Lift(x, z.data(), jac ? dzdx.data() : nullptr);
  if (!jac) {
    model_->CoreResiduals(*this, s, z.data(), r, nullptr);
    return;
  }
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> jz(n, c);
  model_->CoreResiduals(*this, s, z.data(), r, jz.data());
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(jac, n, d) = jz * dzdx;
}

double ModelProblem::ObjectiveBySamples(const double* x) const {
  const int n = residuals_per_sample();
  Eigen::VectorXd r(n);
  double f = 0;
  for (std::size_t s = 0; s < samples(); ++s) {
    SampleResiduals(s, x, r.data(), nullptr);
    f += r.squaredNorm();
  }
  if (prior_) {
    Eigen::VectorXd rp(prior_->rank());
    prior_->Residuals(x, rp.data(), nullptr);
    f += rp.squaredNorm();
  }
  return f;
}

}  // namespace gradcomp
