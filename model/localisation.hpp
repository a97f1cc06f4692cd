// Locating a dipole target from the gradient tensor and the field at the array: the
// closed-form single-point (Euler-type) solution, the background it needs, and the
// rotation invariants of the tensor that detection methods threshold.
//
// Frames: everything here is in the body frame of the array. The target position is
// that of the dipole relative to the point where the tensor and the field are taken
// (the array centroid for Gradiometer::DifferenceTensor and CentroidField).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "model/common.hpp"

namespace gradcomp {

// Per-sample outcome of the closed form.
enum class LocateStatus : std::uint8_t {
  kOk,           // full-rank tensor: p = 3 G^-1 B
  kOkRank2,      // one eigenvalue ~ 0 (moment perpendicular to the line of sight):
                 // p = 3 G^+ B in the plane of the other two eigenvectors, still exact
  kNoSignal,     // tensor below min_gradient_nT_m, or rank < 2: no target in range
  kOutOfRange,   // |p| > max_range_m
  kNonFinite,    // a non-finite tensor or field
};
const char* ToString(LocateStatus s);
inline bool IsLocated(LocateStatus s) { return s == LocateStatus::kOk || s == LocateStatus::kOkRank2; }

struct LocateOptions {
  // Eigenvalues of the symmetric traceless tensor with |lambda| below
  // max(|lambda|) / max_condition count as zero.
  double max_condition = 1e6;
  // Spectral norm of the symmetric traceless tensor (nT/m: its largest eigenvalue
  // magnitude) below which there is no target in range.
  double min_gradient_nT_m = 0.0;
  // Positions farther than this are reported as out of range (m).
  double max_range_m = std::numeric_limits<double>::infinity();
  // Throws InputError naming the option (prefix + name) when a value is out of range.
  void Validate(const std::string& prefix = "") const;
};

struct PointFix {
  LocateStatus status = LocateStatus::kNoSignal;
  Vec3 position_m = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());  // dipole - array
  Vec3 moment_Am2 = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  double condition = std::numeric_limits<double>::infinity();  // max|lambda| / min|lambda|
  // |S p - 3 B| / |3 B|: how far B is from the range of the tensor (0 for a dipole).
  double euler_residual = std::numeric_limits<double>::quiet_NaN();
};

// Euler's homogeneity relation for a dipole field (degree -3 in x - x0):
// G (x - x0) = -3 B, so the dipole relative to the observation point is
// p = x0 - x = 3 G^-1 B (the r = -3 G^-1 B with r = x - x0). G is replaced by
// its symmetric traceless part S (what a source-free field has; it removes the
// antisymmetric and trace parts of noise and interference) and solved in S's
// eigenbasis. b_target_nT is the target's field alone (background removed).
// The moment then follows from the field: MomentFromField.
PointFix LocateEuler(const Mat3& g_nT_m, const Vec3& b_target_nT, const LocateOptions& opt = {});

// The moment of a dipole at p (relative to the observation point) that produces the
// field b there: B = c/r^3 (3 u u^T - I) m with r = -p, u = r/|r|, c = mu0/4pi, and
// (3 u u^T - I)^-1 = (3/2) u u^T - I, so m = r^3/c ((3/2) u u^T - I) B.
Vec3 MomentFromField(const Vec3& b_target_nT, const Vec3& position_m);

// The symmetric traceless part (G + G^T)/2 - tr(G)/3 I.
Mat3 SymmetricTraceless(const Mat3& g);

// Rotation invariants of the symmetric traceless part S of a tensor (Pedersen and
// Rasmussen 1990; Beiki et al. 2012): eigenvalues l1 >= l2 >= l3,
// I1 = l1 l2 + l2 l3 + l3 l1 (sum of the principal 2x2 minors, <= 0 for a traceless
// symmetric tensor), I2 = det S = l1 l2 l3, and the normalised source strength
// mu = sqrt(-l2^2 - l1 l3), which for a dipole is 3 c |m| / r^4 whatever the orientation.
struct TensorInvariants {
  Vec3 eigenvalues_nT_m = Vec3::Zero();  // descending
  double i1 = 0.0;                       // (nT/m)^2
  double i2 = 0.0;                       // (nT/m)^3
  double nss_nT_m = 0.0;
};
TensorInvariants ComputeInvariants(const Mat3& g_nT_m);

// The field at the centroid of four sensors: the mean of their readings (exact for a
// field linear in position, error second order in baseline / distance otherwise, since
// the first-order terms cancel about the centroid).
Vec3 CentroidField(const std::array<Vec3, 4>& b_nT);

// The background (earth) field at a sample, in the body frame, to subtract from the
// centroid field before LocateEuler:
//   given:       a known background (the [background] table) in NED; needs the attitude
//                (body_to_ned): b_s = R_s^T B_ned. Assumes the vehicle's own field at
//                the array is negligible or compensated.
//   otherwise:   the recording's own mean. With attitudes, the mean of R_s B_s in NED,
//                rotated back (assumes a constant earth field and that the target's
//                field, averaged over the recording, is small against it: the target
//                is in view in a small part of the recording). Without attitudes, the
//                mean of B_s in the body frame (assumes, besides, a constant attitude;
//                it then also removes any constant vehicle field at the array).
// The mean is the sum of BackgroundTerm over the samples (summed chunk by chunk for a
// recording of any length) over their number; BodyBackground turns it, or the given
// field, into the sample's body frame. body_to_ned: nullptr for a sample without attitude.
inline Vec3 BackgroundTerm(const Vec3& centroid_field_body_nT, const Mat3* body_to_ned) {
  return body_to_ned ? Vec3(*body_to_ned * centroid_field_body_nT) : centroid_field_body_nT;
}
inline Vec3 BodyBackground(const Vec3& background_nT, const Mat3* body_to_ned) {
  return body_to_ned ? Vec3(body_to_ned->transpose() * background_nT) : background_nT;
}

}  // namespace gradcomp
