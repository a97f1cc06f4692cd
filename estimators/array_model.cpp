#include "estimators/array_model.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <fmt/format.h>

#include "estimators/coefficients_model.hpp"
#include "estimators/estimator.hpp"
#include "model/compensation.hpp"

namespace gradcomp {

namespace {
constexpr const char* kModelName = "array-coefficients";
}  // namespace

const SettingTable& ArrayCoefficientsModel::SettingsTable() const {
  static const SettingTable table = {
      {"layout", SettingType::kChoice, "trirectangular", "trirectangular | cross | cube | axial | line",
       "the array's layout preset (model/array_geometry.hpp)"},
      {"baseline_m", SettingType::kNumber, "1", "(0, 100]", "edge, arm span or spacing of the preset (m)"},
      {"centre", SettingType::kBool, "false", "", "cross: a fifth sensor at the centre (then sensor 1)"},
      {"axis", SettingType::kChoice, "x", "x | y | z", "axial and line: the axis"},
      {"sensors", SettingType::kInteger, "0 (the preset's; line: 3)", "[0, 16]", "line: the number of sensors"},
      {"mode", SettingType::kChoice, "constraint", "constraint | reference",
       "the residuals: symmetry, trace and the baselines' redundancy, or the reference tensor gref_*"},
  };
  return table;
}

std::shared_ptr<const CalibrationModel> ArrayCoefficientsModel::Configured(const Settings& settings) const {
  // Every value checked against its row (Configure): the conversions cannot fail.
  const auto text = [&](const char* key, const char* fallback) {
    const auto it = settings.values().find(key);
    return it == settings.values().end() ? std::string(fallback) : it->second;
  };
  ArrayOptions o;
  const std::string layout = text("layout", "trirectangular"), axis = text("axis", "x"), centre = text("centre", "false");
  o.layout = ArrayLayoutFromString(layout);
  o.baseline_m = std::stod(text("baseline_m", "1"));
  o.centre = centre == "true" || centre == "1";
  o.axis = *ArrayAxisFromString(axis);
  o.sensors = std::stoi(text("sensors", "0"));
  const Mode mode = ModeFromString(text("mode", "constraint"));
  ArrayGeometry g;
  try {
    o.Validate();
    g = ArrayGeometry::Build(o);
  } catch (const InputError& e) {
    throw InputError(fmt::format("model '{}': {}", kModelName, e.what()));
  }
  auto model = std::make_shared<ArrayCoefficientsModel>(std::move(g), mode);
  model->setting_values_ = {{"layout", layout},
                            {"baseline_m", fmt::format("{}", o.baseline_m)},
                            {"centre", o.centre ? "true" : "false"},
                            {"axis", axis},
                            {"sensors", fmt::format("{}", o.sensors)},
                            {"mode", ToString(mode)}};
  return model;
}

std::shared_ptr<const CalibrationModel> ArrayCoefficientsModel::Default() {
  const ArrayCoefficientsModel base(ArrayGeometry::Build(ArrayOptions{}), Mode::kConstraint);
  return base.Configured(Settings{});
}

void ArrayCoefficientsModel::CheckRecordingArray(const Recording& rec) const {
  if (!rec.has_array) return;
  // The recording's '# array positions_m': the same baselines (and so as many sensors),
  // or refused.
  if (static_cast<int>(rec.array_positions_m.size()) != geometry_.sensors())
    throw InputError(fmt::format("{}: the recording's array ('# array positions_m' comment) has {} sensors, the "
                                 "model's {} array {}; set layout (and sensors) to the recording's array",
                                 rec.source, rec.array_positions_m.size(), geometry_.layout_name(),
                                 geometry_.sensors()));
  const double worst = geometry_.BaselineMismatch_m(rec.array_positions_m);
  if (worst > 1e-6)
    throw InputError(fmt::format("{}: the recording's array ('# array positions_m' comment: {}) is not the model's {} "
                                 "array (baselines differ by up to {:.3g} m); set layout and baseline_m to the "
                                 "recording's array",
                                 rec.source, FormatArray(rec.array_positions_m), geometry_.layout_name(), worst));
}

unsigned ArrayCoefficientsModel::RecordingColumns(Mode) const {
  return mode_ == Mode::kReference ? kColumnsGref : 0u;
}

AppendedColumns ArrayCoefficientsModel::CompensationColumns(const Eigen::VectorXd& p, const Recording& rec) const {
  const int n = geometry_.sensors();
  if (rec.sensors != n)
    throw InputError(fmt::format("{}: {} vector sensors, the coefficients' {} array has {}", rec.source, rec.sensors,
                                 geometry_.layout_name(), n));
  CheckRecordingArray(rec);
  AppendedColumns out;
  for (const char* s : kTensorSuffix) out.names.push_back(std::string("g") + s);
  for (const char* s : kTensorSuffix) out.names.push_back(std::string("gm_") + s);
  out.values.reserve(18 * rec.rows);
  std::vector<Vec3> b(static_cast<std::size_t>(n));
  for (std::size_t s = 0; s < rec.rows; ++s) {
    for (int i = 0; i < n; ++i) b[static_cast<std::size_t>(i)] = rec.B(s, i);
    const Eigen::VectorXd d = geometry_.Differences(b);
    const Tensor9 g = Flatten(geometry_.FitTensorFromDifferences(d - ArrayInterference(n, p, b[0])));
    const Tensor9 gm = Flatten(geometry_.FitTensorFromDifferences(d));
    out.values.insert(out.values.end(), g.data(), g.data() + 9);
    out.values.insert(out.values.end(), gm.data(), gm.data() + 9);
  }
  return out;
}

const CalibrationModel& ArrayCoefficients() {
  static const std::shared_ptr<const CalibrationModel> m = ArrayCoefficientsModel::Default();
  return *m;
}

ArrayCoefficientsModel::ArrayCoefficientsModel(ArrayGeometry geometry, Mode mode)
    : geometry_(std::move(geometry)), mode_(mode), map_(ArrayResidualMap(geometry_, mode)) {
  const int n = geometry_.sensors();
  description_ = fmt::format("an N-sensor array's per-baseline coefficients k_i1, b_i1, 12 (N - 1) (settings layout, "
                             "baseline_m, centre, axis, sensors, mode); here the {}-sensor {} array, {} mode, {} "
                             "unknowns",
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
  // S = (L Omega L^T)^(-1/2), positive definite since L has full row rank.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(map_.l * geometry_.StackedDifferenceNoise() *
                                                          map_.l.transpose());
  const Eigen::MatrixXd s =
      es.eigenvectors() * es.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
  whiten_ = s * map_.l;
}

AffineRows ArrayCoefficientsModel::BuildRows(const Recording& rec, std::size_t first, std::size_t count) const {
  const int n = geometry_.sensors(), m = n - 1, groups = 3 * m, c = EquationsPerSample();
  if (rec.sensors != n)
    throw InputError(fmt::format("{}: {} vector sensors, the {} array has {}", rec.source, rec.sensors,
                                 geometry_.layout_name(), n));
  CheckRecordingArray(rec);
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
  // Condition number of the whitened design (scaled coordinates) over its nonzero
  // singular values: the mode's unidentifiable directions are its rank, not its conditioning.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(rows.a.transpose() * rows.a, Eigen::EigenvaluesOnly);
  const double top = es.eigenvalues().maxCoeff();
  double low = top;
  for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i)
    if (es.eigenvalues()[i] > 1e-14 * top) low = std::min(low, es.eigenvalues()[i]);
  rows.condition_number = top > 0 ? std::sqrt(top / low) : 0.0;
  rows.note = fmt::format("{} samples x {} {} mode equations of the {} array, nonzero part", count, c, ToString(mode_),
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
