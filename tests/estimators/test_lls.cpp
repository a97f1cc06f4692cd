// lls: minimum-norm least squares, its rank, and what constraint mode can see.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "estimators/lls.hpp"
#include "estimators/registry.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::MakeDataset;

// Dense reference solution: stack every sample's Jacobian and solve by complete
// orthogonal decomposition (minimum norm) - no use of the Kronecker structure.
Vector36 DenseMinNorm(const CalibrationProblem& p) {
  const int n = p.residuals_per_sample();
  Eigen::MatrixXd J(static_cast<Eigen::Index>(p.samples()) * n, kNumTheta);
  Eigen::VectorXd y(J.rows());
  const Vector36 zero = Vector36::Zero();
  for (std::size_t s = 0; s < p.samples(); ++s) {
    double r[9], jac[9 * kNumTheta];
    p.SampleResidualsInternal(s, zero.data(), r, jac);
    for (int i = 0; i < n; ++i) {
      const auto row = static_cast<Eigen::Index>(s) * n + i;
      y[row] = r[i];  // r(0) = y_s
      for (int j = 0; j < kNumTheta; ++j) J(row, j) = -jac[i * kNumTheta + j];
    }
  }
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(J);
  cod.setThreshold(1e-10);
  return cod.solve(y);
}

TEST(Lls, MatchesDenseMinimumNormSolutionInBothModes) {
  const auto d = MakeDataset(80, 21, true, 0.5);
  for (Mode m : {Mode::kConstraint, Mode::kReference}) {
    const CalibrationProblem p(d.rec, d.grad, m);
    const LlsSolution s = SolveLeastSquaresMinNorm(p);
    const Vector36 dense = DenseMinNorm(p);
    EXPECT_LT((s.x - dense).norm(), 1e-8 * dense.norm()) << ToString(m);
  }
}

TEST(Lls, ConstraintModeRank16AndCompensatedTensorsSymmetricTraceless) {
  // No target: the interference-free tensor is zero, hence symmetric and traceless,
  // and the constraints (seed eq. 19) hold exactly at the truth.
  const auto d = MakeDataset(150, 22, /*with_target=*/false);
  const CalibrationProblem p(d.rec, d.grad, Mode::kConstraint, 0, 50);
  const auto sum = DefaultRegistry().Create("lls")->Solve(p, EstimatorOptions{});
  EXPECT_EQ(sum.rank, 16);
  const Coefficients c = Coefficients::FromTheta(sum.theta);
  double worst_asym = 0, worst_trace = 0;
  for (std::size_t s = 50; s < 150; ++s) {
    std::array<Vec3, 4> b;
    for (int i = 0; i < 4; ++i) b[i] = d.rec.B(s, i);
    const Mat3 g = Compensate(d.grad.DifferenceTensor(b), c, b[0], d.grad.a());
    worst_asym = std::max(worst_asym, (g - g.transpose()).cwiseAbs().maxCoeff());
    worst_trace = std::max(worst_trace, std::abs(g.trace()));
  }
  EXPECT_LT(worst_asym, 1e-6);
  EXPECT_LT(worst_trace, 1e-6);
  // ... and yet the invisible (symmetric traceless) part of D remains: the constraint
  // fit does not reach the reference tensor.
  const auto ref = SolveLeastSquaresMinNorm(CalibrationProblem(d.rec, d.grad, Mode::kReference, 0, 50));
  EXPECT_EQ(ref.rank, 36);
}

TEST(Lls, RankDropsForYawOnlyAndConstantAttitudes) {
  // Yaw-only turns: B1' = (I + K1) Rz(psi)^T B + B1h spans {cos psi, sin psi, 1}, so
  // phi = [B1'; 1] spans 3 dimensions: rank(Phi) = 3. A constant attitude: phi is
  // constant, rank(Phi) = 1. rank = rank(Phi) x rank(Q), rank(Q) = 4 or 9.
  // A level survey flies heading and heading + 180 only: without a target B1' takes
  // two values, so phi takes two distinct values: rank(Phi) = 2. (Lines are 100 m at
  // 2 m/s and 10 Hz, 501 samples each: 1200 samples fly three lines.)
  auto yaw = MakeDataset(1200, 23, false, 0.0, TrajectoryKind::kSurvey);
  EXPECT_EQ(SolveLeastSquaresMinNorm(CalibrationProblem(yaw.rec, yaw.grad, Mode::kReference)).rank_phi, 2);
  Scenario sc = yaw.scenario;
  sc.trajectory.kind = TrajectoryKind::kManeuver;
  sc.trajectory.roll_amplitude_deg = sc.trajectory.pitch_amplitude_deg = 0.0;
  sc.trajectory.yaw_amplitude_deg = 30.0;
  const Recording yaw_only = ToRecording(Simulate(sc, 400, 5), "yaw");
  const auto s = SolveLeastSquaresMinNorm(CalibrationProblem(yaw_only, yaw.grad, Mode::kReference));
  EXPECT_EQ(s.rank_phi, 3);
  EXPECT_EQ(s.rank, 27);
  EXPECT_EQ(SolveLeastSquaresMinNorm(CalibrationProblem(yaw_only, yaw.grad, Mode::kConstraint)).rank, 12);
  sc.trajectory.lines = 1;
  sc.trajectory.kind = TrajectoryKind::kSurvey;
  const Recording constant = ToRecording(Simulate(sc, 50, 6), "const");
  EXPECT_EQ(SolveLeastSquaresMinNorm(CalibrationProblem(constant, yaw.grad, Mode::kReference)).rank, 9);
  EXPECT_EQ(SolveLeastSquaresMinNorm(CalibrationProblem(constant, yaw.grad, Mode::kConstraint)).rank, 4);
}

}  // namespace
}  // namespace gradcomp
