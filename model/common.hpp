// Shared types and the input-error exception used by every layer.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <array>
#include <stdexcept>
#include <string>

namespace gradcomp {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
// The nine components of a gradient tensor, row-major: xx,xy,xz,yx,yy,yz,zx,zy,zz.
using Tensor9 = Eigen::Matrix<double, 9, 1>;

// mu0 / 4pi in T*m/A.
inline constexpr double kMu0Over4Pi = 1e-7;
inline constexpr double kTeslaToNanoTesla = 1e9;
inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegToRad = kPi / 180.0;

// Component suffixes of a flattened tensor, in SPEC order.
inline constexpr std::array<const char*, 9> kTensorSuffix = {"xx", "xy", "xz", "yx", "yy",
                                                             "yz", "zx", "zy", "zz"};

inline Tensor9 Flatten(const Mat3& g) {
  Tensor9 t;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) t[3 * r + c] = g(r, c);
  return t;
}

inline Mat3 Unflatten(const Tensor9& t) {
  Mat3 g;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) g(r, c) = t[3 * r + c];
  return g;
}

// Bad input from a user or a file: the message names the file, line or key and
// what was expected. Commands turn it into exit status 2.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace gradcomp
