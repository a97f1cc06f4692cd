// One fluxgate calibrated from the magnitude of the field it measures (issue 18, the
// `scalar` mode's per-sensor step; the hard- and soft-iron calibration of single
// magnetometers). A sensor reads b = M B + o (model/sensor_errors.hpp, with the
// vehicle's fields folded into M and o); when |B| = F_s is known at every sample (a
// scalar magnetometer, or a quiet area's intensity), W = M^-1 and o follow up to a
// rotation of the recovered field: |W (b_s - o)| = F_s for every s determines
// Q = W^T W and o, and W = chol(Q) (upper triangular, positive diagonal) is one
// representative: M = R^T W^-1 for an unknown rotation R.
//
// Algebraic start: (b - o)^T Q (b - o) = F^2 is linear in (Q, v = Q o, c = o^T Q o):
//   b^T Q b - 2 v^T b + c = F_s^2   (10 unknowns, least squares),
// then o = Q^-1 v. Refinement: Levenberg-Marquardt (Ceres) on r_s = |W (b_s - o)| - F_s
// over the 6 entries of the upper-triangular W and o (nT residuals).
//
// The readings must cover enough directions (an attitude sweep): the algebraic design's
// condition number is reported, and a Q that is not positive definite (too little
// coverage or a wrong F) is an InputError naming the sensor.
#pragma once

#include <string>
#include <vector>

#include "model/common.hpp"

namespace gradcomp {

struct EllipsoidFit {
  Mat3 w = Mat3::Identity();  // upper triangular, positive diagonal: |W (b - o)| = |B|
  Vec3 offset_nT = Vec3::Zero();
  double rms_nT = 0;          // rms of |W (b_s - o)| - F_s at the solution
  double algebraic_condition = 0;
  int iterations = 0;
};

// `what` names the sensor in messages. At least 9 samples; magnitudes > 0.
EllipsoidFit FitEllipsoid(const std::vector<Vec3>& b_nT, const std::vector<double>& magnitude_nT,
                          const std::string& what = "sensor");

// The rotation R minimising sum_s |R x_s - y_s|^2 (orthogonal Procrustes: R = U V^T of
// the SVD of sum y x^T, with det R = +1). At least 2 non-parallel pairs.
Mat3 AlignVectors(const std::vector<Vec3>& x, const std::vector<Vec3>& y);

}  // namespace gradcomp
