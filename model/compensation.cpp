#include "model/compensation.hpp"

namespace gradcomp {

Theta Coefficients::ToTheta() const {
  Theta t;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 9; ++c) t[9 * r + c] = k(r, c);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) t[27 + 3 * r + c] = b_nT(r, c);
  return t;
}

Coefficients Coefficients::FromTheta(const Theta& t) {
  Coefficients c;
  for (int r = 0; r < 3; ++r)
    for (int j = 0; j < 9; ++j) c.k(r, j) = t[9 * r + j];
  for (int r = 0; r < 3; ++r)
    for (int j = 0; j < 3; ++j) c.b_nT(r, j) = t[27 + 3 * r + j];
  return c;
}

Coefficients TrueCoefficients(const Vehicle& v) {
  // A_i = M_i (I + K_i), c_i = M_i Bh_i + o_i (M = I, o = 0 without sensor errors):
  // k_i1 = A_i A_1^-1 - I, b_i1 = c_i - (I + k_i1) c_1 (model/sensor_errors.hpp; without
  // sensor errors k_i1 = (K_i - K_1)(I + K_1)^-1, b_i1 = Bh_i - (I + k_i1) Bh_1).
  std::array<Mat3, 4> a;
  std::array<Vec3, 4> c;
  for (int i = 0; i < 4; ++i) {
    const Mat3 m = v.sensor_errors ? (*v.sensor_errors)[static_cast<std::size_t>(i)].Matrix() : Mat3::Identity();
    const Vec3 o = v.sensor_errors ? (*v.sensor_errors)[static_cast<std::size_t>(i)].offset_nT : Vec3::Zero();
    a[static_cast<std::size_t>(i)] = m * (Mat3::Identity() + v.K[i]);
    c[static_cast<std::size_t>(i)] = m * v.Bh_nT[i] + o;
  }
  Coefficients out;
  const Mat3 inv = a[0].inverse();
  for (int i = 1; i < 4; ++i) {
    const Mat3 ki1 = v.sensor_errors ? Mat3(a[static_cast<std::size_t>(i)] * inv - Mat3::Identity())
                                     : Mat3((v.K[i] - v.K[0]) * (Mat3::Identity() + v.K[0]).inverse());
    out.k.block<3, 3>(0, 3 * (i - 1)) = ki1;
    out.b_nT.col(i - 1) = v.sensor_errors ? Vec3(c[static_cast<std::size_t>(i)] - (Mat3::Identity() + ki1) * c[0])
                                          : Vec3((v.Bh_nT[i] - v.Bh_nT[0]) - ki1 * v.Bh_nT[0]);
  }
  return out;
}

Mat3 InterferenceTensor(const Coefficients& c, const Vec3& b1, const Mat3& a) {
  Mat3 m;
  for (int j = 0; j < 3; ++j) m.col(j) = c.k.block<3, 3>(0, 3 * j) * b1 + c.b_nT.col(j);
  return m * a;
}

std::array<Vec3, 4> CompensateReadings(const std::array<Vec3, 4>& b, const Coefficients& c) {
  std::array<Vec3, 4> out = b;
  for (int j = 0; j < 3; ++j)
    out[static_cast<std::size_t>(j + 1)] -= c.k.block<3, 3>(0, 3 * j) * b[0] + c.b_nT.col(j);
  return out;
}

}  // namespace gradcomp
