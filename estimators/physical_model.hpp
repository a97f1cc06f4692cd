// Model `physical`: the seed's own unknowns, the induced-field matrices K_i (symmetric,
// 6 each, dimensionless; seed eq. 6) and the permanent fields B_i^h (3 each, nT; eq. 7)
// of the four sensors, 36 parameters in the order K1 (xx xy xz yy yz zz) .. K4, then
// B1h (x y z) .. B4h. They enter the difference algorithm only through the
// coefficients of seed eq. 14,
//   k_i1 = (K_i - K_1) W,  W = (I + K_1)^-1,   b_i1 = (B_i^h - B_1^h) - k_i1 B_1^h,
// so the residuals are those of the coefficients model at theta(p): nonlinear in p
// (through W and the product k_i1 B_1^h). Analytic Jacobian of the map (dW = -W dK_1 W):
//   dk_i1/dK_i = S W,            dk_i1/dK_1 = -(I + k_i1) S W      (S: symmetric unit),
//   db_i1 = dB_i^h - (I + k_i1) dB_1^h - dk_i1 B_1^h.
//
// What the data identify (derivation; the tests assert it on the Jacobian at the
// lv2013 truth, see docs/models.md for the numbers):
// - Reference mode (coefficients: all 36 identifiable). The map p -> theta has a
//   3-dimensional null space at every point: shifting B_1^h by v and every B_i^h by
//   (I + k_i1) v leaves b_i1 unchanged (to first order), so B_1^h is confounded with
//   the common part of the B_i^h; only the differences B_i^h - (I + k_i1) B_1^h are
//   seen. The remaining 33 directions are identifiable, K_1 among them only through
//   W, i.e. with a sensitivity of |K_i - K_1| ~ 1e-3 relative to that of the
//   differences K_i - K_1: rank 33 of 36, with K_1's singular values ~1e-3 of the
//   others. A wider tolerance (1e-3) counts K_1 as unobservable too: rank 27.
// - Constraint mode: the coefficients' identifiable subspace has 16 of 36 directions
//   (the antisymmetric part and trace of each term of D); through the map, rank 16 of
//   36 at the truth (p's 36 directions are projected on those 16).
// Bounds: `none` (estimators that need a box use the default box |K| <= 0.9,
// |B^h| <= 20000 nT). The seed's `paper` bounds apply to the coefficients only.
#pragma once

#include "estimators/calibration_model.hpp"

namespace gradcomp {

class PhysicalModelImpl final : public CalibrationModel {
 public:
  PhysicalModelImpl();
  const std::string& Name() const override { return name_; }
  const std::string& Description() const override { return description_; }
  const std::vector<ModelParameter>& Parameters() const override { return parameters_; }
  bool Affine() const override { return false; }
  bool CoreIsCoefficients() const override { return true; }
  void Lift(const double* x, double* z, double* dzdx) const override;
  Theta ImpliedTheta(const Eigen::VectorXd& p) const override;
  Eigen::VectorXd TrueParameters(const Vehicle& v) const override;

  // Seed eq. 14 in physical units, and d theta / d p (36 x 36) if not null.
  static Theta Map(const Eigen::VectorXd& p, Matrix36* dtheta_dp);

 private:
  std::string name_ = "physical", description_;
  std::vector<ModelParameter> parameters_;
};

const CalibrationModel& PhysicalModel();

}  // namespace gradcomp
