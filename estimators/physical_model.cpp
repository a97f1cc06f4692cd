#include "estimators/physical_model.hpp"

#include <Eigen/LU>
#include <fmt/format.h>

namespace gradcomp {

namespace {

constexpr const char* kAxis = "xyz";
// Symmetric components: xx xy xz yy yz zz.
constexpr int kSymRow[6] = {0, 0, 0, 1, 1, 2};
constexpr int kSymCol[6] = {0, 1, 2, 1, 2, 2};
constexpr double kScaleKPhysical = 1e-3;
constexpr double kScaleBh_nT = 10.0;

Mat3 SymUnit(int s) {
  Mat3 m = Mat3::Zero();
  m(kSymRow[s], kSymCol[s]) = 1.0;
  m(kSymCol[s], kSymRow[s]) = 1.0;
  return m;
}

Mat3 KOf(const Eigen::VectorXd& p, int i) {
  Mat3 k;
  for (int s = 0; s < 6; ++s) k(kSymRow[s], kSymCol[s]) = k(kSymCol[s], kSymRow[s]) = p[6 * i + s];
  return k;
}

Vec3 BhOf(const Eigen::VectorXd& p, int i) { return p.segment<3>(24 + 3 * i); }

// theta indices of k_(j+2)1[r][c] and b_(j+2)1[r].
int KIndex(int j, int r, int c) { return 9 * r + 3 * j + c; }
int BIndex(int j, int r) { return 27 + 3 * r + j; }

}  // namespace

PhysicalModelImpl::PhysicalModelImpl()
    : description_("the seed's K_i (symmetric) and B_i^h of the four sensors, mapped to k, b by eq. 14 "
                   "(nonlinear); bounds none"),
      parameters_(36) {
  for (int i = 0; i < 4; ++i) {
    for (int s = 0; s < 6; ++s)
      parameters_[6 * i + s] = {fmt::format("K{}_{}{}", i + 1, kAxis[kSymRow[s]], kAxis[kSymCol[s]]), "1",
                                kScaleKPhysical, -0.9, 0.9};
    for (int c = 0; c < 3; ++c)
      parameters_[24 + 3 * i + c] = {fmt::format("B{}h_{}", i + 1, kAxis[c]), "nT", kScaleBh_nT, -20000.0, 20000.0};
  }
}

Theta PhysicalModelImpl::Map(const Eigen::VectorXd& p, Matrix36* jac) {
  const Mat3 k1 = KOf(p, 0);
  const Mat3 w = (Mat3::Identity() + k1).inverse();
  const Vec3 b1 = BhOf(p, 0);
  Theta theta;
  Mat3 kj[3];
  for (int j = 0; j < 3; ++j) {
    kj[j] = (KOf(p, j + 1) - k1) * w;
    const Vec3 bj = (BhOf(p, j + 1) - b1) - kj[j] * b1;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) theta[KIndex(j, r, c)] = kj[j](r, c);
      theta[BIndex(j, r)] = bj[r];
    }
  }
  if (jac) {
    jac->setZero();
    auto put = [&](int col, int j, const Mat3& dk, const Vec3& db) {
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) (*jac)(KIndex(j, r, c), col) = dk(r, c);
        (*jac)(BIndex(j, r), col) = db[r];
      }
    };
    for (int s = 0; s < 6; ++s) {
      const Mat3 sw = SymUnit(s) * w;
      for (int j = 0; j < 3; ++j) {
        // K_1: dk_j = -(I + k_j) S W; db_j = -dk_j B_1^h.
        const Mat3 dk1 = -(Mat3::Identity() + kj[j]) * sw;
        put(s, j, dk1, -dk1 * b1);
        // K_(j+2): dk_j = S W.
        put(6 * (j + 1) + s, j, sw, -sw * b1);
      }
    }
    for (int c = 0; c < 3; ++c) {
      const Vec3 e = Vec3::Unit(c);
      for (int j = 0; j < 3; ++j) {
        put(24 + c, j, Mat3::Zero(), -(Mat3::Identity() + kj[j]) * e);  // B_1^h
        put(24 + 3 * (j + 1) + c, j, Mat3::Zero(), e);                  // B_(j+2)^h
      }
    }
  }
  return theta;
}

void PhysicalModelImpl::Lift(const double* x, double* z, double* dzdx) const {
  Eigen::VectorXd p(36);
  for (int i = 0; i < 36; ++i) p[i] = x[i] * parameters_[i].scale;
  Matrix36 dtheta;
  const Theta theta = Map(p, dzdx ? &dtheta : nullptr);
  Eigen::Map<Vector36> zmap(z);
  zmap = CalibrationProblem::ToInternal(theta);
  if (dzdx) {
    // z_i = theta_(pi(i)) / scale_(pi(i)); p_k = x_k scale_k.
    const Vector36 zscale = CalibrationProblem::Scale();
    Eigen::Map<Eigen::MatrixXd> m(dzdx, 36, 36);
    for (int i = 0; i < 36; ++i) {
      const int t = CalibrationProblem::ThetaIndexOfInternal(i);
      for (int k = 0; k < 36; ++k) m(i, k) = dtheta(t, k) * parameters_[k].scale / zscale[t];
    }
  }
}

Theta PhysicalModelImpl::ImpliedTheta(const Eigen::VectorXd& p) const { return Map(p, nullptr); }

Eigen::VectorXd PhysicalModelImpl::TrueParameters(const Vehicle& v) const {
  Eigen::VectorXd p(36);
  for (int i = 0; i < 4; ++i) {
    for (int s = 0; s < 6; ++s) p[6 * i + s] = v.K[i](kSymRow[s], kSymCol[s]);
    p.segment<3>(24 + 3 * i) = v.Bh_nT[i];
  }
  return p;
}

const CalibrationModel& PhysicalModel() {
  static const PhysicalModelImpl m;
  return m;
}

}  // namespace gradcomp
