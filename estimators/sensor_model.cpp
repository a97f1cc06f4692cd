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
      "each sensor's linear model B^ = (I + dW)(b - o), from the field's magnitude and vector matching (scalar "
      "mode) or the magnitude and the seed's tensor constraints on the corrected fields (integrated mode); 45 "
      "parameters";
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

const SettingTable& SensorModelImpl::SettingsTable() const {
  static const SettingTable table = {
      {"intensity_nT", SettingType::kNumber, "f1_nT..f4_nT, else f_nT (the recording's)", "",
       "the field's magnitude (nT) of a quiet area, 1000 to 100000 (the Earth's is 22000 to 67000), for recordings "
       "without f_nT or f1_nT..f4_nT (calibrate --intensity-nT)"},
  };
  return table;
}

std::shared_ptr<const CalibrationModel> SensorModelImpl::Configured(const Settings& settings) const {
  // The table checked a number; its range is the field's, said in the model's words.
  const double f = std::stod(settings.values().at("intensity_nT"));
  if (!(f >= 1000 && f <= 100000))
    throw InputError(fmt::format("model 'sensors': intensity_nT must be the field's magnitude in nT, between 1000 "
                                 "and 100000 (the Earth's is 22000 to 67000); got {}",
                                 f));
  return std::make_shared<SensorModelImpl>(f);
}

std::vector<std::pair<std::string, std::string>> SensorModelImpl::SettingValues() const {
  return {{"intensity_nT",
           intensity_nT_ > 0 ? fmt::format("{}", intensity_nT_) : std::string("f1_nT..f4_nT or f_nT")}};
}

double SensorModelImpl::Magnitude(const Recording& rec, std::size_t row, int sensor) const {
  if (intensity_nT_ > 0) return intensity_nT_;
  return rec.has_f_sensors ? rec.FSensor(row, sensor) : rec.f_nT[row];
}

void SensorModelImpl::CheckData(const Recording& rec, std::size_t first, std::size_t count) const {
  if (intensity_nT_ > 0) return;
  if (!rec.has_f_sensors && !rec.has_f)
    throw InputError(fmt::format(
        "{}: model 'sensors' (the scalar and integrated modes) needs the field's magnitude at the sensors: columns "
        "f1_nT..f4_nT (one magnitude per sensor), a column f_nT (a scalar magnetometer, the same magnitude for all "
        "four) or the intensity of a quiet area (--intensity-nT F; model setting intensity_nT)",
        rec.source));
  for (std::size_t s = first; s < first + count; ++s)
    for (int i = 0; i < (rec.has_f_sensors ? 4 : 1); ++i) {
      const double f = rec.has_f_sensors ? rec.FSensor(s, i) : rec.f_nT[s];
      if (!(f > 0) || !std::isfinite(f))
        throw InputError(fmt::format("{}: data row {}: {} must be a positive magnitude in nT for the {} modes, got {}",
                                     rec.source, s + 1,
                                     rec.has_f_sensors ? fmt::format("f{}_nT", i + 1) : std::string("f_nT"),
                                     "scalar and integrated", f));
    }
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

namespace {

// Scalar rows (both modes): r_i = (F_i^2 - q_i) / (2 F_i), q_i = b^T Q b - 2 v^T b + c;
// jac (rows x nc, row-major) gets row i's entries if not null.
void ScalarRows(const std::array<Vec3, 4>& b, const std::array<double, 4>& f, const double* z, double* r, double* jac,
                int nc) {
  for (int i = 0; i < 4; ++i) {
    const double* zi = z + kCorePerSensor * i;
    const Vec3& bi = b[static_cast<std::size_t>(i)];
    const double fi = f[static_cast<std::size_t>(i)];
    double dq[10];  // dq/d(Q 6, v 3, c)
    for (int e = 0; e < 6; ++e) {
      const int a = kSym[e][0], c = kSym[e][1];
      dq[e] = (a == c ? 1.0 : 2.0) * bi[a] * bi[c];
    }
    for (int a = 0; a < 3; ++a) dq[6 + a] = -2.0 * bi[a];
    dq[9] = 1.0;
    double q = 0;
    for (int e = 0; e < 10; ++e) q += dq[e] * zi[12 + e];
    r[i] = (fi * fi - q) / (2.0 * fi);
    if (jac)
      for (int e = 0; e < 10; ++e) jac[i * nc + kCorePerSensor * i + 12 + e] = -dq[e] / (2.0 * fi);
  }
}

// e . B^_i = e . (W_i b_i - u_i) at core z, and its gradient over sensor i's first 12
// core entries (W row-major e_r b_c, u -e_a).
double FieldAlong(const double* z, int i, const Vec3& bi, const Vec3& e, double* grad) {
  const double* zi = z + kCorePerSensor * i;
  double v = 0;
  for (int rr = 0; rr < 3; ++rr)
    for (int c = 0; c < 3; ++c) {
      grad[3 * rr + c] = e[rr] * bi[c];
      v += grad[3 * rr + c] * zi[3 * rr + c];
    }
  for (int a = 0; a < 3; ++a) {
    grad[9 + a] = -e[a];
    v += grad[9 + a] * zi[9 + a];
  }
  return v;
}

// The seed's tensor functionals (eq. 19-20: asymmetry 12, 13, 23 and trace) of the
// tensor G^ = Delta^ a fused by the difference algorithm from the corrected fields
// (Delta^ column j = B^_(j+2) - B^_1), as weights on the fields:
//   f_m(G^) = sum_i w[m][i] . B^_i.
// A unit B^_i(c) puts row c of G^ at row i-1 of a (i >= 1) or at minus the sum of a's
// rows (i = 0).
using TensorWeights = std::array<std::array<Vec3, 4>, 4>;
TensorWeights TensorRowWeights(const Mat3& a) {
  TensorWeights w;
  for (int i = 0; i < 4; ++i) {
    const Vec3 alpha = i == 0 ? Vec3(-a.colwise().sum().transpose()) : Vec3(a.row(i - 1).transpose());
    for (int c = 0; c < 3; ++c) {
      Mat3 unit = Mat3::Zero();
      unit.row(c) = alpha.transpose();
      const Eigen::Matrix<double, 9, 1> f = ModeFunctional(Mode::kConstraint, unit);
      for (int m = 0; m < 4; ++m) w[static_cast<std::size_t>(m)][static_cast<std::size_t>(i)][c] = f[m];
    }
  }
  return w;
}

using IntegratedNoiseMap = Eigen::Matrix<double, kSensorModelIntegratedResiduals, 12>;

// dr/dn of the integrated mode's raw (unwhitened) rows at sensor models (W, o), n the 12
// reading noises: tensor row m (0..3) -w[m][i]^T W_i on sensor i, scalar row 4 + i
// -(W_i^T B^_i)^T / F_i on sensor i.
IntegratedNoiseMap IntegratedNoise(const std::array<Vec3, 4>& b, const std::array<double, 4>& f,
                                   const std::array<Mat3, 4>& w, const std::array<Vec3, 4>& o,
                                   const TensorWeights& tw) {
  IntegratedNoiseMap l = IntegratedNoiseMap::Zero();
  for (int i = 0; i < 4; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3 field = w[k] * (b[k] - o[k]);
    l.block<1, 3>(4 + i, 3 * i) = -(w[k].transpose() * field).transpose() / f[k];
    for (int m = 0; m < 4; ++m) l.block<1, 3>(m, 3 * i) = -(tw[static_cast<std::size_t>(m)][k].transpose() * w[k]);
  }
  return l;
}

// The integrated mode's whitening: the Cholesky factor L of the raw rows' noise
// covariance N0 N0^T at the nominal sensors (W = I, o = 0: the readings themselves),
// which depends on the sample's readings only, so the whitened rows L^-1 r stay affine
// in the core. The tensor rows come first, so that the first four whitened rows are
// combinations of the tensor rows alone: they vanish at z = 0, and the dense
// statistics (expanded about z = 0) do not lose them to the cancellation of the scalar
// rows' F / 2 (any square root of the covariance gives the same objective).
Eigen::Matrix<double, kSensorModelIntegratedResiduals, kSensorModelIntegratedResiduals> IntegratedWhitening(
    const std::array<Vec3, 4>& b, const std::array<double, 4>& f, const TensorWeights& tw) {
  std::array<Mat3, 4> identity;
  std::array<Vec3, 4> zero;
  for (auto& m : identity) m = Mat3::Identity();
  for (auto& v : zero) v = Vec3::Zero();
  const IntegratedNoiseMap n0 = IntegratedNoise(b, f, identity, zero, tw);
  const Eigen::Matrix<double, kSensorModelIntegratedResiduals, kSensorModelIntegratedResiduals> cov =
      n0 * n0.transpose();
  return cov.llt().matrixL();
}

}  // namespace

std::array<Vec3, 4> SensorModelImpl::Readings(const Recording& rec, std::size_t row) {
  std::array<Vec3, 4> b;
  for (int i = 0; i < 4; ++i) b[static_cast<std::size_t>(i)] = rec.B(row, i);
  return b;
}

std::array<double, 4> SensorModelImpl::Magnitudes(const Recording& rec, std::size_t row) const {
  std::array<double, 4> f;
  for (int i = 0; i < 4; ++i) f[static_cast<std::size_t>(i)] = Magnitude(rec, row, i);
  return f;
}

void SensorModelImpl::CoreResiduals(const ModelProblem& p, std::size_t s, const double* z, double* r,
                                    double* jac) const {
  const Recording& rec = p.recording();
  const std::size_t row = p.first() + s;
  constexpr int nc = 88;
  const std::array<Vec3, 4> b = Readings(rec, row);
  const std::array<double, 4> f = Magnitudes(rec, row);
  if (p.mode() == Mode::kIntegrated) {
    // Raw rows: minus the seed's 4 tensor functionals of the fused corrected fields
    // (nT/m; eq. 19-20), then the 4 scalar rows (nT), whitened by the nominal noise
    // covariance.
    constexpr int n = kSensorModelIntegratedResiduals;
    const TensorWeights tw = TensorRowWeights(p.linear().gradiometer().a());
    Eigen::Matrix<double, n, 1> raw;
    Eigen::Matrix<double, n, nc, Eigen::RowMajor> jraw = Eigen::Matrix<double, n, nc, Eigen::RowMajor>::Zero();
    ScalarRows(b, f, z, raw.data() + 4, jac ? jraw.data() + 4 * nc : nullptr, nc);
    double grad[12];
    for (int m = 0; m < 4; ++m) {
      double v = 0;
      for (int i = 0; i < 4; ++i) {
        v += FieldAlong(z, i, b[static_cast<std::size_t>(i)],
                        tw[static_cast<std::size_t>(m)][static_cast<std::size_t>(i)], grad);
        if (jac)
          for (int a = 0; a < 12; ++a) jraw(m, kCorePerSensor * i + a) = -grad[a];
      }
      raw[m] = -v;
    }
    const auto l = IntegratedWhitening(b, f, tw);
    const auto tri = l.triangularView<Eigen::Lower>();
    Eigen::Map<Eigen::Matrix<double, n, 1>> rmap(r);
    rmap = tri.solve(raw);
    if (jac) {
      Eigen::Map<Eigen::Matrix<double, n, nc, Eigen::RowMajor>> jmap(jac);
      jmap = tri.solve(jraw);
    }
    return;
  }
  if (jac) std::fill(jac, jac + kSensorModelResiduals * nc, 0.0);
  ScalarRows(b, f, z, r, jac, nc);
  // Matching rows: e_j . (B^_i - B^_1), B^ = W b - u, whitened over i = 2..4.
  const auto [e1, e2] = Across(b[0]);
  const Vec3 e[2] = {e1, e2};
  for (int j = 0; j < 2; ++j) {
    double g1[12], gi[3][12];
    const double v1 = FieldAlong(z, 0, b[0], e[j], g1);
    double d[3];
    for (int i = 1; i < 4; ++i) d[i - 1] = FieldAlong(z, i, b[static_cast<std::size_t>(i)], e[j], gi[i - 1]) - v1;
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
  const Recording& rec = p.recording();
  const std::size_t row = p.first() + s;
  const std::array<Vec3, 4> b = Readings(rec, row);
  const std::array<double, 4> f = Magnitudes(rec, row);
  const Eigen::VectorXd par = FromInternal(Eigen::Map<const Eigen::VectorXd>(x, kSensorModelParameters));
  const std::array<Mat3, 4> w = Matrices(par);
  const std::array<Vec3, 4> o = Offsets(par);
  if (p.mode() == Mode::kIntegrated) {
    // r = L^-1 N n to first order at the parameters' sensor models (N: IntegratedNoise).
    const TensorWeights tw = TensorRowWeights(p.linear().gradiometer().a());
    const auto l = IntegratedWhitening(b, f, tw);
    const IntegratedNoiseMap m = l.triangularView<Eigen::Lower>().solve(IntegratedNoise(b, f, w, o, tw));
    *cov = m * m.transpose();
    return true;
  }
  // r = L n to first order, n the 12 reading noises: scalar rows -(W_i^T B^_i)^T / F_i on
  // sensor i; matching rows sum_k T(i, k) e_j^T (W_k n_k - W_1 n_1).
  Eigen::Matrix<double, kSensorModelResiduals, 12> l = Eigen::Matrix<double, kSensorModelResiduals, 12>::Zero();
  for (int i = 0; i < 4; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3 field = w[k] * (b[k] - o[k]);
    l.block<1, 3>(i, 3 * i) = -(w[k].transpose() * field).transpose() / f[k];
  }
  const auto [e1, e2] = Across(b[0]);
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
  if (SensorsMode(mode) && model.ParametersAreTheta()) return SensorModel();
  return model;
}

}  // namespace gradcomp
