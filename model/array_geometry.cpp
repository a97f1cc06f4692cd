#include "model/array_geometry.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>

namespace gradcomp {

namespace {

// Relative tolerance of the rank computations on the (well-scaled) designs of the
// observability analysis.
constexpr double kRankTol = 1e-9;

int NumericalRank(const Eigen::MatrixXd& m, double rank_tol = kRankTol) {
  if (m.size() == 0) return 0;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(m);
  const auto& s = svd.singularValues();
  if (s.size() == 0 || !(s[0] > 0)) return 0;
  int rank = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (s[i] > rank_tol * s[0]) ++rank;
  return rank;
}

// Is the functional f (a row) a combination of the rows of m?
bool InRowSpace(const Eigen::MatrixXd& m, const Eigen::RowVectorXd& f, double rank_tol) {
  Eigen::MatrixXd stacked(m.rows() + 1, f.size());
  if (m.rows() > 0) stacked.topRows(m.rows()) = m;
  stacked.row(m.rows()) = f;
  return NumericalRank(stacked, rank_tol) == NumericalRank(m, rank_tol);
}

std::string ComponentName(int i) { return std::string("G") + kTensorSuffix[static_cast<std::size_t>(i)]; }

// Reduced row echelon form of the rows of m (tolerance relative to the largest entry).
Eigen::MatrixXd RowEchelon(Eigen::MatrixXd m) {
  const double tol = 1e-9 * std::max(1.0, m.cwiseAbs().maxCoeff());
  Eigen::Index row = 0;
  for (Eigen::Index c = 0; c < m.cols() && row < m.rows(); ++c) {
    Eigen::Index pivot = row;
    for (Eigen::Index r = row; r < m.rows(); ++r)
      if (std::abs(m(r, c)) > std::abs(m(pivot, c))) pivot = r;
    if (std::abs(m(pivot, c)) <= tol) continue;
    m.row(pivot).swap(m.row(row));
    m.row(row) /= m(row, c);
    for (Eigen::Index r = 0; r < m.rows(); ++r)
      if (r != row) m.row(r) -= m(r, c) * m.row(row);
    ++row;
  }
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      if (std::abs(m(r, c)) <= tol) m(r, c) = 0.0;
  return m.topRows(row);
}

std::string Combination(const Eigen::RowVectorXd& v) {
  std::string s;
  for (int i = 0; i < 9; ++i) {
    const double c = v[i];
    if (c == 0.0) continue;
    const double mag = std::abs(c);
    const std::string coef = std::abs(mag - 1.0) < 1e-9 ? "" : fmt::format("{:.4g} ", mag);
    if (s.empty())
      s = fmt::format("{}{}{}", c < 0 ? "-" : "", coef, ComponentName(i));
    else
      s += fmt::format(" {} {}{}", c < 0 ? "-" : "+", coef, ComponentName(i));
  }
  return s;
}

const char* SpanName(int k) { return k == 3 ? "a volume" : k == 2 ? "a plane" : k == 1 ? "a line" : "a point"; }

// I_3 kron m.
Eigen::MatrixXd KronI3(const Eigen::MatrixXd& m) {
  Eigen::MatrixXd k = Eigen::MatrixXd::Zero(3 * m.rows(), 3 * m.cols());
  for (int j = 0; j < 3; ++j) k.block(j * m.rows(), j * m.cols(), m.rows(), m.cols()) = m;
  return k;
}

}  // namespace

const std::vector<ArrayLayoutInfo>& ArrayLayouts() {
  static const std::vector<ArrayLayoutInfo> table = {
      {ArrayLayout::kPositions, "positions", 0, 0, "N positions given (sensor 1 the reference)"},
      {ArrayLayout::kTrirectangular, "trirectangular", 4, 3,
       "sensor 1 at the origin, sensors 2, 3, 4 at d x, d y, d z (the seed's array)"},
      {ArrayLayout::kCross, "cross", 4, 2,
       "four sensors at +-d/2 x, +-d/2 y about the origin (order +x, -x, +y, -y); with centre a fifth at the "
       "origin, then sensor 1"},
      {ArrayLayout::kCube, "cube", 8, 3,
       "the eight corners of [0, d]^3: 000, d00, 0d0, 00d, dd0, d0d, 0dd, ddd (the first four trirectangular)"},
      {ArrayLayout::kAxial, "axial", 2, 1, "two sensors: the origin and d along the axis"},
      {ArrayLayout::kLine, "line", 0, 1, "N sensors (default 3) at 0, d, 2d, ... along the axis"},
  };
  return table;
}

const ArrayLayoutInfo& LayoutInfo(ArrayLayout layout) {
  for (const auto& l : ArrayLayouts())
    if (l.layout == layout) return l;
  return ArrayLayouts().front();
}

ArrayLayout ArrayLayoutFromString(const std::string& name) {
  std::vector<std::string> names;
  for (const auto& l : ArrayLayouts()) {
    if (l.layout == ArrayLayout::kPositions) continue;
    if (name == l.name) return l.layout;
    names.emplace_back(l.name);
  }
  throw InputError(fmt::format("unknown array layout '{}'; expected one of {}", name, fmt::join(names, ", ")));
}

std::optional<int> ArrayAxisFromString(const std::string& name) {
  for (int axis = 0; axis < 3; ++axis)
    if (name.size() == 1 && name[0] == "xyz"[axis]) return axis;
  return std::nullopt;
}

void ArrayOptions::Validate() const {
  const ArrayLayoutInfo& info = LayoutInfo(layout);
  if (!(max_condition >= 1.0) || !std::isfinite(max_condition))
    throw InputError(fmt::format("max_condition must be a finite number >= 1, got {}", max_condition));
  if (layout == ArrayLayout::kPositions) {
    const int n = static_cast<int>(positions_m.size());
    if (n < kMinArraySensors || n > kMaxArraySensors)
      throw InputError(fmt::format("positions_m: expected {} to {} sensor positions, got {}", kMinArraySensors,
                                   kMaxArraySensors, n));
    for (int i = 0; i < n; ++i) {
      const Vec3& p = positions_m[static_cast<std::size_t>(i)];
      if (!p.allFinite() || p.norm() > kMaxArrayExtent_m)
        throw InputError(fmt::format("positions_m: sensor {} must be finite and within {} m of the body origin",
                                     i + 1, kMaxArrayExtent_m));
    }
    if (dimension < 0 || dimension > 3)
      throw InputError(fmt::format("dimension: expected 1 (line), 2 (plane), 3 (volume) or 0 (inferred), got {}",
                                   dimension));
    return;
  }
  if (!positions_m.empty())
    throw InputError(fmt::format("positions_m is for a list of positions, not with layout '{}'", info.name));
  if (!(baseline_m > 0.0) || !(baseline_m <= kMaxArrayExtent_m))
    throw InputError(fmt::format("baseline_m must be a number in (0, {}] m, got {}", kMaxArrayExtent_m, baseline_m));
  if (layout == ArrayLayout::kLine) {
    if (sensors != 0 && (sensors < kMinArraySensors || sensors > kMaxArraySensors))
      throw InputError(fmt::format("sensors: a line has {} to {} sensors, got {}", kMinArraySensors,
                                   kMaxArraySensors, sensors));
  } else {
    const int fixed = info.sensors + (layout == ArrayLayout::kCross && centre ? 1 : 0);
    if (sensors != 0 && sensors != fixed)
      throw InputError(fmt::format("sensors: layout '{}' has {} sensors, got {}", info.name, fixed, sensors));
  }
  if (centre && layout != ArrayLayout::kCross)
    throw InputError(fmt::format("centre is an option of layout 'cross', not of '{}'", info.name));
  if ((layout == ArrayLayout::kAxial || layout == ArrayLayout::kLine) ? (axis < 0 || axis > 2) : axis != 0)
    throw InputError(fmt::format("axis: expected 0 (x), 1 (y) or 2 (z) for layouts axial and line, got {} for '{}'",
                                 axis, info.name));
  if (dimension != 0 && dimension != info.dimension)
    throw InputError(fmt::format("dimension: layout '{}' spans {} dimension(s), got {}", info.name, info.dimension,
                                 dimension));
}

const char* ToString(ComponentStatus s) {
  return s == ComponentStatus::kMeasured ? "measured" : s == ComponentStatus::kInferred ? "inferred" : "unobservable";
}

std::vector<std::string> TensorObservability::Components(ComponentStatus s) const {
  std::vector<std::string> out;
  for (int i = 0; i < 9; ++i)
    if (status[static_cast<std::size_t>(i)] == s) out.push_back(ComponentName(i));
  return out;
}

std::string TensorObservability::Describe() const {
  const auto m = Components(ComponentStatus::kMeasured), i = Components(ComponentStatus::kInferred),
             u = Components(ComponentStatus::kUnobservable);
  std::string s = fmt::format("measures {}", m.empty() ? "nothing" : fmt::format("{}", fmt::join(m, " ")));
  if (!i.empty()) s += fmt::format("; infers {} from symmetry and zero trace", fmt::join(i, " "));
  if (!u.empty())
    s += fmt::format("; cannot see {} (unobservable: {})", fmt::join(u, " "),
                     fmt::join(unobservable_combinations, ", "));
  return s;
}

Eigen::Matrix<double, 9, 5> SymmetricTracelessBasis() {
  Eigen::Matrix<double, 9, 5> t = Eigen::Matrix<double, 9, 5>::Zero();
  const double r2 = 1.0 / std::sqrt(2.0), r6 = 1.0 / std::sqrt(6.0);
  t(1, 0) = t(3, 0) = r2;  // xy, yx
  t(2, 1) = t(6, 1) = r2;  // xz, zx
  t(5, 2) = t(7, 2) = r2;  // yz, zy
  t(0, 3) = r2, t(4, 3) = -r2;
  t(0, 4) = r6, t(4, 4) = r6, t(8, 4) = -2.0 * r6;
  return t;
}

TensorObservability ObservabilityOfDirections(const Eigen::MatrixXd& directions, double rank_tol) {
  // The data of one sample fix G V_k: the nine-component design D9 = I_3 kron V_k^T
  // (row (j, l) reads row j of G along direction l). In the symmetric traceless
  // parameters, D5 = D9 T. A component is measured when its unit functional is in the
  // row space of D9, inferred when (restricted to symmetric traceless tensors) it is in
  // the row space of D5, unobservable otherwise.
  TensorObservability o;
  o.dimension = static_cast<int>(directions.cols());
  const Eigen::MatrixXd d9 = KronI3(directions.transpose());
  const Eigen::Matrix<double, 9, 5> t = SymmetricTracelessBasis();
  const Eigen::MatrixXd d5 = d9.rows() > 0 ? Eigen::MatrixXd(d9 * t) : Eigen::MatrixXd(0, 5);
  o.measured_rank = NumericalRank(d9, rank_tol);
  o.fit_rank = NumericalRank(d5, rank_tol);
  for (int i = 0; i < 9; ++i) {
    Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(9);
    e[i] = 1.0;
    ComponentStatus& s = o.status[static_cast<std::size_t>(i)];
    if (InRowSpace(d9, e, rank_tol))
      s = ComponentStatus::kMeasured;
    else if (InRowSpace(d5, e * t, rank_tol))
      s = ComponentStatus::kInferred;
    else
      s = ComponentStatus::kUnobservable;
  }
  if (o.fit_rank < 5) {
    // Null space of D5, as tensors T n, in reduced row echelon form.
    Eigen::MatrixXd null5;
    if (d5.rows() > 0) {
      const Eigen::JacobiSVD<Eigen::MatrixXd> svd(d5, Eigen::ComputeFullV);
      null5 = svd.matrixV().rightCols(5 - o.fit_rank);
    } else {
      null5 = Eigen::MatrixXd::Identity(5, 5);
    }
    const Eigen::MatrixXd rows = (t * null5).transpose();
    const Eigen::MatrixXd ech = RowEchelon(rows);
    for (Eigen::Index r = 0; r < ech.rows(); ++r) o.unobservable_combinations.push_back(Combination(ech.row(r)));
  }
  return o;
}

ArrayGeometry ArrayGeometry::Build(const ArrayOptions& options) {
  options.Validate();
  const double d = options.baseline_m;
  std::vector<Vec3> p;
  Vec3 axis = Vec3::Zero();
  axis[options.axis] = 1.0;
  switch (options.layout) {
    case ArrayLayout::kPositions:
      return FromPositions(options.positions_m, options.dimension, options.max_condition);
    case ArrayLayout::kTrirectangular:
      // Exactly Gradiometer::Trirectangular (model/gradiometer.cpp).
      p = {Vec3::Zero(), Vec3(d, 0, 0), Vec3(0, d, 0), Vec3(0, 0, d)};
      break;
    case ArrayLayout::kCross:
      if (options.centre) p.push_back(Vec3::Zero());
      for (const Vec3& v : {Vec3(0.5 * d, 0, 0), Vec3(-0.5 * d, 0, 0), Vec3(0, 0.5 * d, 0), Vec3(0, -0.5 * d, 0)})
        p.push_back(v);
      break;
    case ArrayLayout::kCube:
      p = {Vec3::Zero(),    Vec3(d, 0, 0), Vec3(0, d, 0), Vec3(0, 0, d),
           Vec3(d, d, 0), Vec3(d, 0, d), Vec3(0, d, d), Vec3(d, d, d)};
      break;
    case ArrayLayout::kAxial:
      p = {Vec3::Zero(), d * axis};
      break;
    case ArrayLayout::kLine: {
      const int n = options.sensors == 0 ? 3 : options.sensors;
      for (int i = 0; i < n; ++i) p.push_back(static_cast<double>(i) * d * axis);
      break;
    }
  }
  const ArrayLayoutInfo& info = LayoutInfo(options.layout);
  ArrayGeometry g = FromPositions(p, info.dimension, options.max_condition);
  g.layout_name_ = options.layout == ArrayLayout::kCross && options.centre ? "cross+centre" : info.name;
  return g;
}

ArrayGeometry ArrayGeometry::FromPositions(const std::vector<Vec3>& positions_m, int dimension,
                                           double max_condition) {
  ArrayOptions check;
  check.layout = ArrayLayout::kPositions;
  check.positions_m = positions_m;
  check.dimension = dimension;
  check.max_condition = max_condition;
  check.Validate();

  ArrayGeometry g;
  g.positions_m_ = positions_m;
  const int n = static_cast<int>(positions_m.size());
  g.r_.resize(n - 1, 3);
  for (int i = 1; i < n; ++i) g.r_.row(i - 1) = (positions_m[static_cast<std::size_t>(i)] - positions_m[0]).transpose();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(g.r_, Eigen::ComputeFullU | Eigen::ComputeFullV);
  for (Eigen::Index i = 0; i < svd.singularValues().size(); ++i) g.singular_values_[i] = svd.singularValues()[i];
  const Vec3& s = g.singular_values_;
  const Eigen::MatrixXd& v = svd.matrixV();

  // What the geometry can still measure when refused: the directions above 1 / limit,
  // known to that precision (a plane tilted by less than 1 / limit still measures its
  // nearest axes' columns).
  auto still = [&]() {
    int k = 0;
    for (int i = 0; i < 3; ++i)
      if (s[0] > 0 && s[i] > s[0] / max_condition) ++k;
    if (k == 0) return std::string("it measures nothing");
    return fmt::format("as {} it {}", SpanName(k),
                       ObservabilityOfDirections(v.leftCols(k), 1.0 / max_condition).Describe());
  };
  auto cond_of = [&](int k) { return k >= 1 && s[k - 1] > 0 ? s[0] / s[k - 1] : std::numeric_limits<double>::infinity(); };
  const std::string svs = fmt::format("singular values of the baselines {:.3g} {:.3g} {:.3g} m", s[0], s[1], s[2]);

  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const double dist = (positions_m[static_cast<std::size_t>(i)] - positions_m[static_cast<std::size_t>(j)]).norm();
      if (dist <= kCoincidentSensors_m)
        throw InputError(fmt::format(
            "sensors {} and {} coincide ({:.3g} m apart, at least {:.3g} m expected); condition number of the "
            "baseline matrix {:.3g} ({}); {}",
            i + 1, j + 1, dist, kCoincidentSensors_m, cond_of(3), svs, still()));
    }

  int k = dimension;
  if (k == 0) {
    for (int i = 0; i < 3; ++i)
      if (s[i] > kFlatTolerance * s[0]) ++k;
  } else if (k < 3 && s[k] > s[0] / max_condition) {
    throw InputError(fmt::format(
        "the array is declared to span {} but its baselines span more ({}; s{}/s1 = {:.3g} above 1/{:.3g}): "
        "declare dimension {} or correct the positions",
        SpanName(k), svs, k + 1, s[k] / s[0], max_condition, k + 1));
  }
  if (k > n - 1)
    throw InputError(fmt::format("{} sensors cannot span {}: {} baselines", n, SpanName(k), n - 1));
  g.condition_ = cond_of(k);
  if (!(g.condition_ <= max_condition))
    throw InputError(fmt::format(
        "degenerate array geometry: declared or found to span {} but the condition number of the baseline matrix "
        "over {} directions is {:.3g}, expected at most {:.3g} ({}); {}",
        SpanName(k), k, g.condition_, max_condition, svs, still()));
  g.dimension_ = k;
  g.directions_ = v.leftCols(k);

  // R_k = U_k S_k V_k^T (the baselines with the unspanned directions cut), R_k^+.
  const Eigen::MatrixXd uk = svd.matrixU().leftCols(k);
  const Eigen::VectorXd sk = s.head(k);
  const Eigen::MatrixXd rk = uk * sk.asDiagonal() * g.directions_.transpose();
  g.r_pinv_ = g.directions_ * sk.cwiseInverse().asDiagonal() * uk.transpose();

  // GLS fit of the five symmetric traceless parameters.
  const Eigen::Matrix<double, 9, 5> t = SymmetricTracelessBasis();
  g.h_ = KronI3(rk) * t;
  const Eigen::MatrixXd w_inv =
      Eigen::MatrixXd::Identity(n - 1, n - 1) - Eigen::MatrixXd::Ones(n - 1, n - 1) / static_cast<double>(n);
  const Eigen::MatrixXd omega_inv = KronI3(w_inv);
  const Eigen::Matrix<double, 5, 5> info = g.h_.transpose() * omega_inv * g.h_;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> es(info);
  const double cut = kRankTol * es.eigenvalues().cwiseAbs().maxCoeff();
  Eigen::Matrix<double, 5, 1> inv = Eigen::Matrix<double, 5, 1>::Zero();
  for (int i = 0; i < 5; ++i)
    if (es.eigenvalues()[i] > cut) inv[i] = 1.0 / es.eigenvalues()[i];
  g.fit_info_pinv_ = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
  g.fit_ = g.fit_info_pinv_ * g.h_.transpose() * omega_inv;
  g.observability_ = ObservabilityOfDirections(g.directions_);
  return g;
}

Vec3 ArrayGeometry::Centroid_m() const {
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : positions_m_) c += p;
  return c / static_cast<double>(positions_m_.size());
}

double ArrayGeometry::BaselineMismatch_m(const std::vector<Vec3>& positions_m) const {
  if (static_cast<int>(positions_m.size()) != sensors()) return std::numeric_limits<double>::infinity();
  double worst = 0;
  for (int i = 1; i < sensors(); ++i)
    worst = std::max(worst, ((positions_m[static_cast<std::size_t>(i)] - positions_m[0]) - r_.row(i - 1).transpose()).norm());
  return worst;
}

Eigen::VectorXd ArrayGeometry::Differences(const std::vector<Vec3>& b_nT) const {
  const int n = sensors();
  if (static_cast<int>(b_nT.size()) != n)
    throw InputError(fmt::format("expected {} sensor readings for the {}-sensor array, got {}", n, n, b_nT.size()));
  Eigen::VectorXd d(3 * (n - 1));
  for (int j = 0; j < 3; ++j)
    for (int i = 1; i < n; ++i) d[(n - 1) * j + i - 1] = b_nT[static_cast<std::size_t>(i)][j] - b_nT[0][j];
  return d;
}

Mat3 ArrayGeometry::DifferenceTensor(const std::vector<Vec3>& b_nT) const {
  const Eigen::VectorXd d = Differences(b_nT);
  const int m = sensors() - 1;
  Mat3 g;
  for (int j = 0; j < 3; ++j) g.row(j) = (r_pinv_ * d.segment(m * j, m)).transpose();
  return g;
}

Mat3 ArrayGeometry::FitTensorFromDifferences(const Eigen::VectorXd& d) const {
  const Eigen::Matrix<double, 5, 1> theta = fit_ * d;
  return Unflatten(SymmetricTracelessBasis() * theta);
}

Mat3 ArrayGeometry::FitTensor(const std::vector<Vec3>& b_nT) const { return FitTensorFromDifferences(Differences(b_nT)); }

Eigen::MatrixXd ArrayGeometry::DifferenceNoise() const {
  const int m = sensors() - 1;
  return Eigen::MatrixXd::Identity(m, m) + Eigen::MatrixXd::Ones(m, m);
}

Eigen::MatrixXd ArrayGeometry::StackedDifferenceNoise() const { return KronI3(DifferenceNoise()); }

Eigen::Matrix<double, 9, 9> ArrayGeometry::DifferenceTensorCovariance() const {
  return KronI3(r_pinv_ * DifferenceNoise() * r_pinv_.transpose());
}

Eigen::Matrix<double, 9, 9> ArrayGeometry::FitTensorCovariance() const {
  const Eigen::Matrix<double, 9, 5> t = SymmetricTracelessBasis();
  return t * fit_info_pinv_ * t.transpose();
}

}  // namespace gradcomp
