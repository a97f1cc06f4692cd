// The calibration problem: the sufficient-statistics path against the per-sample path
// and against the seed's formulas written out (eq. 18-20), derivatives against finite
// differences.
#include <gtest/gtest.h>

#include "estimators/problem.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::MakeDataset;

Vector36 RandomX(Rng& rng) {
  Vector36 x;
  for (int i = 0; i < kNumTheta; ++i) x[i] = rng.Uniform(-2.0, 2.0);
  return x;
}

class ProblemTest : public ::testing::TestWithParam<Mode> {};

TEST_P(ProblemTest, SufficientStatisticsEqualPerSampleSumAndSeedFormula) {
  const auto d = MakeDataset(40, 11);
  const CalibrationProblem p(d.rec, d.grad, GetParam());
  Rng rng(5);
  for (int trial = 0; trial < 5; ++trial) {
    const Vector36 x = RandomX(rng);
    const Theta theta = CalibrationProblem::FromInternal(x);
    double direct = 0.0, residual_sum = 0.0;
    double r[9];
    for (std::size_t s = 0; s < p.samples(); ++s) {
      direct += p.SampleObjectiveDirect(s, theta);
      p.SampleResidualsInternal(s, x.data(), r, nullptr);
      for (int i = 0; i < p.residuals_per_sample(); ++i) residual_sum += r[i] * r[i];
    }
    const double stats = p.ObjectiveInternal(x);
    EXPECT_NEAR(stats, direct, 1e-10 * direct);
    EXPECT_NEAR(residual_sum, direct, 1e-10 * direct);
  }
  // F(0) is the sum of squares of the uncompensated residuals.
  double f0 = 0.0;
  for (std::size_t s = 0; s < p.samples(); ++s) f0 += p.SampleObjectiveDirect(s, Theta::Zero());
  EXPECT_NEAR(p.ZeroObjective(), f0, 1e-12 * f0);
}

TEST_P(ProblemTest, GradientAndHessianMatchFiniteDifferences) {
  const auto d = MakeDataset(30, 12);
  const CalibrationProblem p(d.rec, d.grad, GetParam());
  Rng rng(6);
  const Vector36 x = RandomX(rng);
  Vector36 g;
  p.ObjectiveAndGradientInternal(x.data(), g.data());
  const double h = 1e-4;
  for (int i = 0; i < kNumTheta; ++i) {
    Vector36 xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    // F is quadratic: the central difference is exact up to rounding.
    const double fd = (p.ObjectiveInternal(xp) - p.ObjectiveInternal(xm)) / (2 * h);
    EXPECT_NEAR(g[i], fd, 1e-6 * (std::abs(fd) + p.ZeroObjective() * 1e-6)) << "component " << i;
    Vector36 gp, gm;
    p.ObjectiveAndGradientInternal(xp.data(), gp.data());
    p.ObjectiveAndGradientInternal(xm.data(), gm.data());
    const Vector36 hcol = (gp - gm) / (2 * h);
    EXPECT_LT((hcol - p.HessianInternal().col(i)).norm(), 1e-7 * p.HessianInternal().norm()) << "column " << i;
  }
}

TEST_P(ProblemTest, SampleJacobianMatchesFiniteDifferences) {
  const auto d = MakeDataset(5, 13);
  const CalibrationProblem p(d.rec, d.grad, GetParam());
  Rng rng(7);
  const Vector36 x = RandomX(rng);
  const int n = p.residuals_per_sample();
  for (std::size_t s = 0; s < p.samples(); ++s) {
    double r[9], jac[9 * kNumTheta];
    p.SampleResidualsInternal(s, x.data(), r, jac);
    for (int j = 0; j < kNumTheta; ++j) {
      Vector36 xp = x, xm = x;
      xp[j] += 1e-3;
      xm[j] -= 1e-3;
      double rp[9], rm[9];
      p.SampleResidualsInternal(s, xp.data(), rp, nullptr);
      p.SampleResidualsInternal(s, xm.data(), rm, nullptr);
      for (int i = 0; i < n; ++i)
        EXPECT_NEAR(jac[i * kNumTheta + j], (rp[i] - rm[i]) / 2e-3, 1e-7 * (1 + std::abs(jac[i * kNumTheta + j])));
    }
  }
}

TEST_P(ProblemTest, TruthIsAZeroOfTheObjectiveWithoutTarget) {
  // No target: G_ref = 0, symmetric and traceless, so the true coefficients satisfy
  // both modes exactly (seed eq. 19 with eq. 14-18 exact on noise-free data).
  const auto d = MakeDataset(60, 14, /*with_target=*/false);
  const CalibrationProblem p(d.rec, d.grad, GetParam());
  EXPECT_LT(p.Objective(d.truth), 1e-12 * p.ZeroObjective());
}

TEST(ProblemScaling, InternalRoundTripAndOrder) {
  Theta t;
  for (int i = 0; i < kNumTheta; ++i) t[i] = i + 1.0;
  EXPECT_EQ(CalibrationProblem::FromInternal(CalibrationProblem::ToInternal(t)), t);
  // x[4 g + p]: group g = 3 r + j; p < 3 is k[r][3j + p], p = 3 is b[r][j].
  const Vector36 x = CalibrationProblem::ToInternal(t);
  const int r = 1, j = 2;
  EXPECT_DOUBLE_EQ(x[4 * (3 * r + j) + 1], t[9 * r + 3 * j + 1] / kScaleK);
  EXPECT_DOUBLE_EQ(x[4 * (3 * r + j) + 3], t[27 + 3 * r + j] / kScaleB_nT);
}

TEST(ProblemErrors, ModesAndBoundsByName) {
  EXPECT_EQ(ModeFromString("constraint"), Mode::kConstraint);
  EXPECT_EQ(ModeFromString("reference"), Mode::kReference);
  EXPECT_EQ(ModeFromString("scalar"), Mode::kScalar);
  EXPECT_EQ(ModeFromString("integrated"), Mode::kIntegrated);
  for (Mode m : {Mode::kConstraint, Mode::kReference, Mode::kScalar, Mode::kIntegrated})
    EXPECT_EQ(ModeFromString(ToString(m)), m);
  EXPECT_TRUE(test::Contains(test::InputErrorMessage([] { ModeFromString("both"); }),
                             "constraint, reference, scalar or integrated"));
  const Bounds paper = Bounds::FromName("paper");
  EXPECT_EQ(paper.upper[0], 0.01);
  EXPECT_EQ(paper.upper[35], 10.0);
  EXPECT_FALSE(Bounds::FromName("none").IsFinite());
  EXPECT_TRUE(test::Contains(test::InputErrorMessage([] { Bounds::FromName("tight"); }), "paper or none"));
}

INSTANTIATE_TEST_SUITE_P(BothModes, ProblemTest, ::testing::Values(Mode::kConstraint, Mode::kReference),
                         [](const auto& tp) { return std::string(ToString(tp.param)); });

}  // namespace
}  // namespace gradcomp
