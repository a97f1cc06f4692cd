// Model `eddy`: the seed's coefficients plus an eddy-current term. The vehicle's
// eddy-current field at sensor i is E_i dB_1/dt (E_i 3 x 3, in seconds; dB_1/dt the
// time derivative of the true field at sensor 1, body frame). With B_i' = B_i + K_i B_1
// + B_i^h + E_i dB_1/dt (seed eq. 8 plus the eddy field) and dB_1'/dt ~ (I + K_1) dB_1/dt,
// the difference algorithm gains
//   D = [k_(j+2)1 B1' + b_(j+2)1 + e_j dB1'/dt]_(j=1..3) a,  e_j = (E_(j+1) - E_1)(I + K_1)^-1
// (seed eq. 17 extended; neglected: k_(j+2)1 E_1 dB_1/dt and E_1 d^2B_1/dt^2, both of
// second order in small quantities). 63 parameters, all linear: the 36 of the
// coefficients model (same names and order) and e21_xx .. e41_zz (e = [e21 e31 e41],
// 3 x 9, row-major like k), in seconds. dB1'/dt comes from the recording's t column by
// central differences (ReferenceRate: one-sided at the ends and at gaps in t, which
// split the recording into segments); a recording without t or with non-increasing t
// is bad input. The residuals are affine, so the objective uses the dense sufficient
// statistics (63 x 63). Bounds: none (default box |k| <= 0.05, |b| <= 200 nT,
// |e| <= 0.01 s).
#pragma once

#include "estimators/calibration_model.hpp"

namespace gradcomp {

class EddyModelImpl final : public CalibrationModel {
 public:
  static constexpr int kDimension = 63;
  EddyModelImpl();
  const std::string& Name() const override { return name_; }
  const std::string& Description() const override { return description_; }
  const std::vector<ModelParameter>& Parameters() const override { return parameters_; }
  bool Affine() const override { return true; }
  bool NeedsRate() const override { return true; }
  bool CoreIsCoefficients() const override { return false; }
  int CoreDimension() const override { return kDimension; }
  void CoreResiduals(const ModelProblem& p, std::size_t s, const double* z, double* r, double* jac) const override;
  Eigen::VectorXd ToInternal(const Eigen::VectorXd& p) const override;
  Eigen::VectorXd FromInternal(const Eigen::VectorXd& x) const override;
  Theta ImpliedTheta(const Eigen::VectorXd& p) const override { return p.head<kNumTheta>(); }
  Mat3 Compensate(const Eigen::VectorXd& p, const Mat3& gm, const Vec3& b1_nT, const Vec3& db1dt_nT_s,
                  const Mat3& a) const override;
  Eigen::VectorXd TrueParameters(const Vehicle& v) const override;

  // The eddy coefficients e (3 x 9, [e21 e31 e41], seconds) of a parameter vector.
  static Eigen::Matrix<double, 3, 9> EddyMatrix(const Eigen::VectorXd& p);

 private:
  std::string name_ = "eddy", description_;
  std::vector<ModelParameter> parameters_;
};

const CalibrationModel& EddyModel();

}  // namespace gradcomp
