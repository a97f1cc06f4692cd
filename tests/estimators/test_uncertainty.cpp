// The Cramer-Rao bound against Monte Carlo, gls against lls, and the identifiability
// analysis against the ranks derived by hand.
#include <gtest/gtest.h>

#include "estimators/registry.hpp"
#include "estimators/uncertainty.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::MakeDataset;

Recording AddNoise(const Recording& clean, double sigma, std::uint64_t seed) {
  Recording r = clean;
  Rng rng(seed);
  for (double& v : r.b_nT) v += sigma * rng.Normal();
  return r;
}

TEST(Uncertainty, NoiseCovarianceMatchesSampledDifferenceAlgorithm) {
  // Draw sensor noise, push it through the difference algorithm and the mode functional,
  // and compare the sample covariance with Sigma = L (I kron a^T (I + 1 1^T) a) L^T.
  const Gradiometer grad = Gradiometer::FromPositions(
      {Vec3(0.1, 0, 0), Vec3(1.2, 0.1, 0), Vec3(0.2, 0.9, 0.1), Vec3(0.1, 0.2, 1.3)});
  Rng rng(3);
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const int n = ResidualsPerSample(mode);
    Eigen::MatrixXd acc = Eigen::MatrixXd::Zero(n, n);
    const int draws = 200000;
    for (int d = 0; d < draws; ++d) {
      std::array<Vec3, 4> e;
      for (auto& v : e) v = Vec3(rng.Normal(), rng.Normal(), rng.Normal());
      const Eigen::Matrix<double, 9, 1> y = ModeFunctional(mode, grad.DifferenceTensor(e));
      acc += y.head(n) * y.head(n).transpose();
    }
    acc /= draws;
    const Eigen::MatrixXd sigma = ResidualNoiseCovariance(mode, grad.a()).topLeftCorner(n, n);
    EXPECT_LT((acc - sigma).cwiseAbs().maxCoeff(), 0.02 * sigma.cwiseAbs().maxCoeff()) << ToString(mode);
  }
}

class MonteCarlo : public ::testing::TestWithParam<Mode> {};

TEST_P(MonteCarlo, GlsReachesTheBoundAndLlsIsNoBetter) {
  // No target, so the model is exact and the only error is sensor noise.
  const auto d = MakeDataset(50, 31, /*with_target=*/false);
  const double sigma = 1.0;
  const CalibrationProblem clean(d.rec, d.grad, GetParam());
  const Identifiability id = AnalyzeIdentifiability(clean);
  const CramerRao bound = CramerRaoBound(clean, sigma);
  const Vector36 truth_id = CalibrationProblem::ToInternal(ProjectTheta(id, d.truth));
  const int trials = 600;
  double mse_gls = 0, mse_lls = 0, sigma_sum = 0;
  for (int t = 0; t < trials; ++t) {
    const Recording noisy = AddNoise(d.rec, sigma, 1000 + static_cast<std::uint64_t>(t));
    const CalibrationProblem p(noisy, d.grad, GetParam());
    const LlsSolution g = SolveGeneralisedLeastSquares(p);
    const LlsSolution l = SolveLeastSquaresMinNorm(p);
    mse_gls += (CalibrationProblem::ToInternal(ProjectTheta(id, CalibrationProblem::FromInternal(g.x))) - truth_id)
                   .squaredNorm();
    mse_lls += (CalibrationProblem::ToInternal(ProjectTheta(id, CalibrationProblem::FromInternal(l.x))) - truth_id)
                   .squaredNorm();
    sigma_sum += EstimateSigma(p, CalibrationProblem::FromInternal(g.x), g.rank);
  }
  mse_gls /= trials;
  mse_lls /= trials;
  EXPECT_NEAR(mse_gls / bound.mse_internal, 1.0, 0.10) << "gls MSE " << mse_gls << " bound " << bound.mse_internal;
  EXPECT_GE(mse_lls, mse_gls * (1 - 1e-9));
  EXPECT_NEAR(sigma_sum / trials, sigma, 0.03);
}

INSTANTIATE_TEST_SUITE_P(BothModes, MonteCarlo, ::testing::Values(Mode::kConstraint, Mode::kReference),
                         [](const auto& tp) { return std::string(ToString(tp.param)); });

// The external field's difference tensor of each sample: gref_* of the simulation.
std::vector<Mat3> ExternalTensors(const Recording& rec) {
  std::vector<Mat3> g;
  for (std::size_t s = 0; s < rec.rows; ++s) g.push_back(rec.Gref(s));
  return g;
}

TEST(Uncertainty, ModelErrorBiasIsTheNoiseFreeErrorOfLls) {
  // Noise-free, with a target 30 m away: the constraint-mode lls error on the identifiable
  // subspace is exactly the bias from the asymmetry and trace of the target's 1 m
  // difference tensor; the reference mode, which subtracts G_ref, has none.
  const auto d = MakeDataset(50, 31, /*with_target=*/true);
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const CalibrationProblem p(d.rec, d.grad, mode);
    const Identifiability id = AnalyzeIdentifiability(p);
    const Vector36 truth_id = CalibrationProblem::ToInternal(ProjectTheta(id, d.truth));
    const Vector36 error = SolveLeastSquaresMinNorm(p).x - truth_id;
    const Vector36 bias = ModelErrorBias(p, ExternalTensors(d.rec));
    EXPECT_LT((error - bias).norm(), 1e-8 * truth_id.norm()) << ToString(mode);
    if (mode == Mode::kConstraint) {
      EXPECT_GT(bias.norm(), 1e-3 * truth_id.norm());
    } else {
      EXPECT_EQ(bias.norm(), 0.0);
    }
  }
  // Without a target the constraint model is exact.
  const auto quiet = MakeDataset(50, 31, /*with_target=*/false);
  const CalibrationProblem p(quiet.rec, quiet.grad, Mode::kConstraint);
  EXPECT_LT(ModelErrorBias(p, ExternalTensors(quiet.rec)).norm(), 1e-9);
}

TEST(MonteCarloWithTarget, TheMseIsTheBoundPlusTheSquaredBias) {
  // Constraint mode with a target: the model error biases lls/gls, and their mean squared
  // error on the identifiable subspace is the bound plus the squared bias, neither alone.
  const auto d = MakeDataset(50, 31, /*with_target=*/true);
  const double sigma = 1.0;
  const CalibrationProblem clean(d.rec, d.grad, Mode::kConstraint);
  const Identifiability id = AnalyzeIdentifiability(clean);
  const double bound = CramerRaoBound(clean, sigma).mse_internal;
  const double bias2 = ModelErrorBias(clean, ExternalTensors(d.rec)).squaredNorm();
  const Vector36 truth_id = CalibrationProblem::ToInternal(ProjectTheta(id, d.truth));
  const int trials = 400;
  double mse = 0;
  for (int t = 0; t < trials; ++t) {
    const Recording noisy = AddNoise(d.rec, sigma, 5000 + static_cast<std::uint64_t>(t));
    const CalibrationProblem p(noisy, d.grad, Mode::kConstraint);
    const LlsSolution g = SolveGeneralisedLeastSquares(p);
    mse += (CalibrationProblem::ToInternal(ProjectTheta(id, CalibrationProblem::FromInternal(g.x))) - truth_id)
               .squaredNorm();
  }
  mse /= trials;
  // Both parts matter here, so the test fails when either is left out.
  EXPECT_GT(bias2, 0.2 * bound) << "bias^2 " << bias2 << " bound " << bound;
  EXPECT_GT(bound, 0.2 * bias2) << "bias^2 " << bias2 << " bound " << bound;
  EXPECT_NEAR(mse / (bound + bias2), 1.0, 0.10) << "MSE " << mse << " bound " << bound << " bias^2 " << bias2;
}

TEST(Uncertainty, GlsEqualsLlsBecauseEveryEquationSharesItsRegressors) {
  const auto d = MakeDataset(40, 32, true, 2.0);
  for (Mode m : {Mode::kConstraint, Mode::kReference}) {
    const CalibrationProblem p(d.rec, d.grad, m);
    const Vector36 g = SolveGeneralisedLeastSquares(p).x, l = SolveLeastSquaresMinNorm(p).x;
    EXPECT_LT((g - l).norm(), 1e-9 * l.norm()) << ToString(m);
  }
}

TEST(Identifiability, RanksAndUnobservableDirections) {
  // Random attitudes excite [B1'; 1] in 4 dimensions: rank 4 x 4 = 16 (constraint: the
  // antisymmetric part, 3, and the trace, 1, of D) and 4 x 9 = 36 (reference).
  const auto d = MakeDataset(60, 33);
  const Identifiability c = AnalyzeIdentifiability(CalibrationProblem(d.rec, d.grad, Mode::kConstraint));
  const Identifiability r = AnalyzeIdentifiability(CalibrationProblem(d.rec, d.grad, Mode::kReference));
  EXPECT_EQ(c.rank, 16);
  EXPECT_EQ(r.rank, 36);
  ASSERT_EQ(c.unobservable.size(), 1u);
  EXPECT_TRUE(test::Contains(c.unobservable[0], "symmetric traceless"));
  EXPECT_TRUE(test::Contains(c.unobservable[0], "20 parameters"));
  EXPECT_TRUE(r.unobservable.empty());
  EXPECT_EQ(c.singular_values.size(), 36u);
  EXPECT_GT(r.condition, 1.0);
  // A constant attitude: phi constant, rank(Phi) = 1, and the description names it.
  Scenario sc = d.scenario;
  sc.targets.clear();
  sc.trajectory.kind = TrajectoryKind::kSurvey;
  sc.trajectory.lines = 1;
  const Recording level = ToRecording(Simulate(sc, 30, 2), "level");
  const Identifiability k = AnalyzeIdentifiability(CalibrationProblem(level, d.grad, Mode::kReference));
  EXPECT_EQ(k.rank, 9);
  EXPECT_EQ(k.unobservable.size(), 3u);
  EXPECT_TRUE(test::Contains(k.unobservable[0], "do not excite"));
}

}  // namespace
}  // namespace gradcomp
