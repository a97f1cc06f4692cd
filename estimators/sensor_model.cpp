#include "estimators/sensor_model.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include "estimators/estimator.hpp"
#include "model/compensation.hpp"

namespace gradcomp {

namespace {

constexpr int kCorePerSensor = 22;  // W 9, u 3, Q 6, v 3, c 1
constexpr double kMatrixScale = 0.01, kMatrixBox = 0.5;
constexpr double kOffsetScale_nT = 1000.0, kOffsetBox_nT = 50000.0;
const char* const kAxes = "xyz";
// Sensor 1's upper triangle, in parameter order.
constexpr int kUpper[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
// Q's six entries (symmetric), in core order.
constexpr int kSym[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};

// First parameter of sensor i (0-based) and its count of matrix entries.
int ParamBase(int i) { return i == 0 ? 0 : 9 + 12 * (i - 1); }
int MatrixCount(int i) { return i == 0 ? 6 : 9; }

// The matrix entry (row, col) of matrix parameter m of sensor i.
std::pair<int, int> MatrixEntry(int i, int m) {
  if (i == 0) return {kUpper[m][0], kUpper[m][1]};
  return {m / 3, m % 3};
}

// Two unit vectors orthogonal to b (and to each other), deterministic.
std::pair<Vec3, Vec3> Across(const Vec3& b) {
  const double n = b.norm();
  const Vec3 u = n > 0 ? Vec3(b / n) : Vec3::UnitZ();
  int k = 0;
  for (int a = 1; a < 3; ++a)
    if (std::abs(u[a]) < std::abs(u[k])) k = a;
  const Vec3 e1 = (Vec3::Unit(k) - u[k] * u).normalized();
  return {e1, u.cross(e1)};
}

// T = (I + 1 1^T)^(-1/2) = I - 1 1^T / 6: the matching rows' whitening over i = 2..4.
double Whiten(int i, int k) { return (i == k ? 1.0 : 0.0) - 1.0 / 6.0; }

}  // namespace

SensorModelImpl::SensorModelImpl(double intensity_nT) : intensity_nT_(intensity_nT) {
  description_ =
      "each sensor's linear model B^ = (I + dW)(b - o), from the field's magnitude and vector matching (45 "
      "parameters; scalar mode)";
  for (int i = 0; i < 4; ++i) {
    for (int m = 0; m < MatrixCount(i); ++m) {
      const auto [r, c] = MatrixEntry(i, m);
      parameters_.push_back(
          {fmt::format("dW{}_{}{}", i + 1, kAxes[r], kAxes[c]), "1", kMatrixScale, -kMatrixBox, kMatrixBox});
    }
    for (int a = 0; a < 3; ++a)
      parameters_.push_back({fmt::format("o{}_{}", i + 1, kAxes[a]), "nT", kOffsetScale_nT, -kOffsetBox_nT,
                             kOffsetBox_nT});
  }
}

std::shared_ptr<const CalibrationModel> SensorModelImpl::Configure(const Settings& settings) const {
  if (settings.empty()) return std::shared_ptr<const CalibrationModel>(std::shared_ptr<const CalibrationModel>(), this);
  double f = 0;
  for (const auto& [key, value] : settings.values()) {
    if (key != "intensity_nT")
      throw InputError(fmt::format("model 'sensors': unknown setting '{}'; known: intensity_nT", key));
    char* end = nullptr;
    f = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size())
      throw InputError(fmt::format("model 'sensors': intensity_nT must be a number of nT, got '{}'", value));
  }
  if (!(f >= 1000 && f <= 100000))
    throw InputError(fmt::format("model 'sensors': intensity_nT must be the field's magnitude in nT, between 1000 "
                                 "and 100000 (the Earth's is 22000 to 67000); got {}",
                                 f));
  return std::make_shared<SensorModelImpl>(f);
}

std::vector<std::pair<std::string, std::string>> SensorModelImpl::SettingValues() const {
  return {{"intensity_nT", intensity_nT_ > 0 ? fmt::format("{}", intensity_nT_) : std::string("f_nT")}};
}

double SensorModelImpl::Magnitude(const Recording& rec, std::size_t row) const {
  return intensity_nT_ > 0 ? intensity_nT_ : rec.f_nT[row];
}

void SensorModelImpl::CheckData(const Recording& rec, std::size_t first, std::size_t count) const {
  if (intensity_nT_ > 0) return;
  if (!rec.has_f)
    throw InputError(fmt::format(
        "{}: the scalar mode needs the field's magnitude at the sensors: a column f_nT (a scalar magnetometer) or "
        "the intensity of a quiet area (--intensity-nT F; model setting intensity_nT)",
        rec.source));
  for (std::size_t s = first; s < first + count; ++s)
    if (!(rec.f_nT[s] > 0) || !std::isfinite(rec.f_nT[s]))
      throw InputError(fmt::format("{}: data row {}: f_nT must be a positive magnitude in nT for the scalar mode, got {}",
                                   rec.source, s + 1, rec.f_nT[s]));
}

std::array<Mat3, 4> SensorModelImpl::Matrices(const Eigen::VectorXd& p) {
  std::array<Mat3, 4> w;
  for (int i = 0; i < 4; ++i) {
    w[static_cast<std::size_t>(i)] = Mat3::Identity();
    for (int m = 0; m < MatrixCount(i); ++m) {
      const auto [r, c] = MatrixEntry(i, m);
      w[static_cast<std::size_t>(i)](r, c) += p[ParamBase(i) + m];
    }
  }
  return w;
}

std::array<Vec3, 4> SensorModelImpl::Offsets(const Eigen::VectorXd& p) {
  std::array<Vec3, 4> o;
  for (int i = 0; i < 4; ++i) o[static_cast<std::size_t>(i)] = p.segment<3>(ParamBase(i) + MatrixCount(i));
  return o;
}

Eigen::VectorXd SensorModelImpl::FromSensors(const std::array<Mat3, 4>& w, const std::array<Vec3, 4>& o_nT) {
  Eigen::VectorXd p(kSensorModelParameters);
  for (int i = 0; i < 4; ++i) {
    const Mat3 d = w[static_cast<std::size_t>(i)] - Mat3::Identity();
    for (int m = 0; m < MatrixCount(i); ++m) {
      const auto [r, c] = MatrixEntry(i, m);
      p[ParamBase(i) + m] = d(r, c);
    }
    p.segment<3>(ParamBase(i) + MatrixCount(i)) = o_nT[static_cast<std::size_t>(i)];
  }
  return p;
}

void SensorModelImpl::Lift(const double* x, double* z, double* dzdx) const {
  const Eigen::Map<const Eigen::VectorXd> xv(x, kSensorModelParameters);
  const Eigen::VectorXd p = FromInternal(xv);
  const std::array<Mat3, 4> w = Matrices(p);
  const std::array<Vec3, 4> o = Offsets(p);
  Eigen::Map<Eigen::MatrixXd> jac(dzdx, dzdx ? CoreDimension() : 0, dzdx ? kSensorModelParameters : 0);
  if (dzdx) jac.setZero();
  // z of one sensor from (W, o); also used with (dW, do) for the Jacobian's columns.
  auto core = [](const Mat3& wm, const Vec3& om, double* zi) {
    const Vec3 u = wm * om;
    const Mat3 q = wm.transpose() * wm;
    const Vec3 v = q * om;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) zi[3 * r + c] = wm(r, c);
    for (int a = 0; a < 3; ++a) zi[9 + a] = u[a];
    for (int e = 0; e < 6; ++e) zi[12 + e] = q(kSym[e][0], kSym[e][1]);
    for (int a = 0; a < 3; ++a) zi[18 + a] = v[a];
    zi[21] = om.dot(v);
  };
  for (int i = 0; i < 4; ++i) {
    const Mat3& wm = w[static_cast<std::size_t>(i)];
    const Vec3& om = o[static_cast<std::size_t>(i)];
    core(wm, om, z + kCorePerSensor * i);
    if (!dzdx) continue;
    const Mat3 q = wm.transpose() * wm;
    const Vec3 u = wm * om;
    const int nparam = MatrixCount(i) + 3;
    for (int k = 0; k < nparam; ++k) {
      const int col = ParamBase(i) + k;
      const double scale = parameters_[static_cast<std::size_t>(col)].scale;
      Mat3 dw = Mat3::Zero();
      Vec3 dov = Vec3::Zero();
      if (k < MatrixCount(i)) {
        const auto [r, c] = MatrixEntry(i, k);
        dw(r, c) = scale;
      } else {
        dov[k - MatrixCount(i)] = scale;
      }
      // d(W o) = dW o + W do, d(W^T W) = dW^T W + W^T dW, d(Q o) = dQ o + Q do,
      // d(o^T Q o) = 2 o^T Q do + o^T dQ o.
      const Vec3 du = dw * om + wm * dov;
      const Mat3 dq = dw.transpose() * wm + wm.transpose() * dw;
      const Vec3 dv = dq * om + q * dov;
      const double dc = 2.0 * u.dot(wm * dov) + om.dot(dq * om);
      double* zi = &jac(kCorePerSensor * i, col);
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) zi[3 * r + c] = dw(r, c);
      for (int a = 0; a < 3; ++a) zi[9 + a] = du[a];
      for (int e = 0; e < 6; ++e) zi[12 + e] = dq(kSym[e][0], kSym[e][1]);
      for (int a = 0; a < 3; ++a) zi[18 + a] = dv[a];
      zi[21] = dc;
    }
  }
}

void SensorModelImpl::CoreResiduals(const ModelProblem& p, std::size_t s, const double* z, double* r,
                                    double* jac) const {
  const Recording& rec = p.recording();
  const std::size_t row = p.first() + s;
  const double f = Magnitude(rec, row);
  constexpr int nc = 88;
  if (jac) std::fill(jac, jac + kSensorModelResiduals * nc, 0.0);
  std::array<Vec3, 4> b;
  for (int i = 0; i < 4; ++i) b[static_cast<std::size_t>(i)] = rec.B(row, i);
  // Scalar rows: (F^2 - q) / (2F), q = b^T Q b - 2 v^T b + c.
  for (int i = 0; i < 4; ++i) {
    const double* zi = z + kCorePerSensor * i;
    const Vec3& bi = b[static_cast<std::size_t>(i)];
    double dq[10];  // dq/d(Q 6, v 3, c)
    for (int e = 0; e < 6; ++e) {
      const int a = kSym[e][0], c = kSym[e][1];
      dq[e] = (a == c ? 1.0 : 2.0) * bi[a] * bi[c];
    }
    for (int a = 0; a < 3; ++a) dq[6 + a] = -2.0 * bi[a];
    dq[9] = 1.0;
    double q = 0;
    for (int e = 0; e < 10; ++e) q += dq[e] * zi[12 + e];
    r[i] = (f * f - q) / (2.0 * f);
    if (jac)
      for (int e = 0; e < 10; ++e) jac[i * nc + kCorePerSensor * i + 12 + e] = -dq[e] / (2.0 * f);
  }
  // Matching rows: e_j . (B^_i - B^_1), B^ = W b - u, whitened over i = 2..4.
  const auto [e1, e2] = Across(b[0]);
  const Vec3 e[2] = {e1, e2};
  // d(e . B^_i)/dz_i: W row-major entries e_r b_c, u entries -e_a.
  auto field_along = [&](int i, const Vec3& ej, double* grad) {
    const double* zi = z + kCorePerSensor * i;
    const Vec3& bi = b[static_cast<std::size_t>(i)];
    double v = 0;
    for (int rr = 0; rr < 3; ++rr)
      for (int c = 0; c < 3; ++c) {
        grad[3 * rr + c] = ej[rr] * bi[c];
        v += grad[3 * rr + c] * zi[3 * rr + c];
      }
    for (int a = 0; a < 3; ++a) {
      grad[9 + a] = -ej[a];
      v += grad[9 + a] * zi[9 + a];
    }
    return v;
  };
  for (int j = 0; j < 2; ++j) {
    double g1[12], gi[3][12];
    const double v1 = field_along(0, e[j], g1);
    double d[3];
    for (int i = 1; i < 4; ++i) d[i - 1] = field_along(i, e[j], gi[i - 1]) - v1;
    for (int i = 0; i < 3; ++i) {
      const int row_r = 4 + 3 * j + i;
      double v = 0;
      for (int k = 0; k < 3; ++k) v += Whiten(i, k) * d[k];
      r[row_r] = v;
      if (!jac) continue;
      double* jr = jac + row_r * nc;
      double w1 = 0;
      for (int k = 0; k < 3; ++k) {
        const double t = Whiten(i, k);
        w1 += t;
        for (int a = 0; a < 12; ++a) jr[kCorePerSensor * (k + 1) + a] += t * gi[k][a];
      }
      for (int a = 0; a < 12; ++a) jr[a] -= w1 * g1[a];
    }
  }
}

bool SensorModelImpl::SampleNoiseCovariance(const ModelProblem& p, std::size_t s, const double* x,
                                            Eigen::MatrixXd* cov) const {
  // r = L n to first order, n the 12 reading noises: scalar rows -(W_i^T B^_i)^T / F on
  // sensor i; matching rows sum_k T(i, k) e_j^T (W_k n_k - W_1 n_1).
  const Recording& rec = p.recording();
  const std::size_t row = p.first() + s;
  const double f = Magnitude(rec, row);
  const Eigen::VectorXd par = FromInternal(Eigen::Map<const Eigen::VectorXd>(x, kSensorModelParameters));
  const std::array<Mat3, 4> w = Matrices(par);
  const std::array<Vec3, 4> o = Offsets(par);
  Eigen::Matrix<double, kSensorModelResiduals, 12> l = Eigen::Matrix<double, kSensorModelResiduals, 12>::Zero();
  for (int i = 0; i < 4; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3 field = w[k] * (rec.B(row, i) - o[k]);
    l.block<1, 3>(i, 3 * i) = -(w[k].transpose() * field).transpose() / f;
  }
  const auto [e1, e2] = Across(rec.B(row, 0));
  const Vec3 e[2] = {e1, e2};
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) {
        const double t = Whiten(i, k);
        l.block<1, 3>(4 + 3 * j + i, 3 * (k + 1)) += t * (e[j].transpose() * w[static_cast<std::size_t>(k + 1)]);
        l.block<1, 3>(4 + 3 * j + i, 0) -= t * (e[j].transpose() * w[0]);
      }
  *cov = l * l.transpose();
  return true;
}

Theta SensorModelImpl::ImpliedTheta(const Eigen::VectorXd& p) const {
  // I + k_i1 = W_i^-1 W_1, b_i1 = o_i - (I + k_i1) o_1 (the header's derivation).
  const std::array<Mat3, 4> w = Matrices(p);
  const std::array<Vec3, 4> o = Offsets(p);
  Coefficients c;
  for (int i = 1; i < 4; ++i) {
    const Mat3 t = w[static_cast<std::size_t>(i)].inverse() * w[0];
    c.k.block<3, 3>(0, 3 * (i - 1)) = t - Mat3::Identity();
    c.b_nT.col(i - 1) = o[static_cast<std::size_t>(i)] - t * o[0];
  }
  return c.ToTheta();
}

Eigen::VectorXd SensorModelImpl::TrueParameters(const Vehicle& v) const {
  // W_i = R A_i^-1 with R fixed by W_1 upper triangular: A_1^-1 = R^T W_1 (QR with a
  // positive diagonal); o_i = c_i (model/compensation.cpp's A_i, c_i).
  std::array<Mat3, 4> a, w;
  std::array<Vec3, 4> c;
  for (int i = 0; i < 4; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Mat3 m = v.sensor_errors ? (*v.sensor_errors)[k].Matrix() : Mat3::Identity();
    const Vec3 off = v.sensor_errors ? (*v.sensor_errors)[k].offset_nT : Vec3::Zero();
    a[k] = m * (Mat3::Identity() + v.K[i]);
    c[k] = m * v.Bh_nT[i] + off;
  }
  const Eigen::HouseholderQR<Mat3> qr(a[0].inverse());
  Mat3 q = qr.householderQ();
  Mat3 upper = qr.matrixQR().template triangularView<Eigen::Upper>();
  for (int r = 0; r < 3; ++r)
    if (upper(r, r) < 0) upper.row(r) *= -1.0, q.col(r) *= -1.0;
  for (int i = 0; i < 4; ++i) w[static_cast<std::size_t>(i)] = q.transpose() * a[static_cast<std::size_t>(i)].inverse();
  w[0] = upper;
  return FromSensors(w, c);
}

const CalibrationModel& SensorModel() {
  static const SensorModelImpl model;
  return model;
}

const CalibrationModel& ModelForMode(const CalibrationModel& model, Mode mode) {
  if (mode == Mode::kScalar && model.Name() == CoefficientsModel().Name()) return SensorModel();
  return model;
}

}  // namespace gradcomp
