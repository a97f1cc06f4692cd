// The Gaussian prior (estimators/prior.hpp): the MAP estimate of every estimator
// against the closed-form posterior mean, the constraint mode completed by a
// reference-mode prior (also after a hard-iron drift), and the posterior's Cramer-Rao
// bound against the information computed here from the per-sample Jacobians.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <random>

#include "estimators/lls.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/prior.hpp"
#include "estimators/registry.hpp"
#include "estimators/uncertainty.hpp"
#include "fixtures.hpp"
#include "model/rng.hpp"

namespace gradcomp {
namespace {

using test::MakeDataset;

// The data of the coefficients model stacked from the per-sample path: r = y + J x.
struct Stacked {
  Eigen::MatrixXd j;  // d(r)/dx, (m n) x 36
  Eigen::VectorXd y;  // r(0)
};
Stacked Stack(const CalibrationProblem& p) {
  const int n = p.residuals_per_sample();
  Stacked s{Eigen::MatrixXd(static_cast<Eigen::Index>(p.samples()) * n, kNumTheta),
            Eigen::VectorXd(static_cast<Eigen::Index>(p.samples()) * n)};
  const Vector36 zero = Vector36::Zero();
  for (std::size_t k = 0; k < p.samples(); ++k) {
    double r[9], jac[9 * kNumTheta];
    p.SampleResidualsInternal(k, zero.data(), r, jac);
    for (int i = 0; i < n; ++i) {
      const auto row = static_cast<Eigen::Index>(k) * n + i;
      s.y[row] = r[i];
      for (int c = 0; c < kNumTheta; ++c) s.j(row, c) = jac[i * kNumTheta + c];
    }
  }
  return s;
}

// theta = T x (the coefficients' internal scaling, a permuted diagonal).
Eigen::MatrixXd InternalToTheta() {
  Eigen::MatrixXd t(kNumTheta, kNumTheta);
  for (int i = 0; i < kNumTheta; ++i) t.col(i) = CalibrationProblem::FromInternal(Vector36::Unit(i));
  return t;
}

// The residual noise variance per component per unit sigma^2 (the mode's mean).
double MeanResidualVariance(const CalibrationProblem& p) {
  const int n = p.residuals_per_sample();
  return ResidualNoiseCovariance(p.mode(), p.gradiometer().a()).topLeftCorner(n, n).trace() / n;
}

// A random covariance in theta's units: A A^T with `rank` columns, scaled per parameter.
Eigen::MatrixXd RandomCovariance(int rank, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  Eigen::MatrixXd a(kNumTheta, rank);
  for (int i = 0; i < kNumTheta; ++i)
    for (int c = 0; c < rank; ++c) a(i, c) = n01(rng);
  const Eigen::MatrixXd t = InternalToTheta();
  return 0.01 * t * a * a.transpose() * t.transpose();
}

// The pseudo-inverse of a symmetric matrix by a complete orthogonal decomposition
// (not the code's eigen-decomposition).
Eigen::MatrixXd Pinv(const Eigen::MatrixXd& m, double threshold) {
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(m);
  cod.setThreshold(threshold);
  return cod.pseudoInverse();
}

TEST(Prior, MapOfLlsAndCeresIsTheClosedFormPosteriorMean) {
  const auto d = MakeDataset(120, 41, false, 0.5);
  const double sigma = 0.5;
  const Eigen::MatrixXd t = InternalToTheta(), tinv = t.inverse();
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    for (int prior_rank : {36, 20}) {  // full, and rank-deficient (information on its range only)
      const CalibrationProblem cp(d.rec, d.grad, mode);
      GaussianPrior prior;
      prior.source = "test prior";
      prior.model = "coefficients";
      prior.mean = d.truth + 0.2 * t * Eigen::VectorXd::LinSpaced(kNumTheta, -1, 1);
      prior.covariance = RandomCovariance(prior_rank, 7 + static_cast<std::uint64_t>(prior_rank));
      prior.sigma_nT = sigma;
      ModelProblem mp(cp);
      AttachPrior(mp, prior, sigma);
      ASSERT_EQ(mp.prior()->rank(), prior_rank);
      // Closed form: minimise |y + J x|^2 + (x - x0)^T Lambda (x - x0),
      // Lambda = sigma^2 v Sigma0_x^+: (J^T J + Lambda) x = -J^T y + Lambda x0.
      const Stacked s = Stack(cp);
      const Eigen::VectorXd x0 = tinv * prior.mean;
      const Eigen::MatrixXd sigma0_x = tinv * prior.covariance * tinv.transpose();
      const Eigen::MatrixXd lambda = sigma * sigma * MeanResidualVariance(cp) * Pinv(sigma0_x, 1e-10);
      const Eigen::MatrixXd h = s.j.transpose() * s.j + lambda;
      const Eigen::VectorXd rhs = -s.j.transpose() * s.y + lambda * x0;
      // Constraint mode with a rank-20 prior: 16 + 20 = 36 when the prior's range
      // covers the data's null space (random directions do, generically).
      const Eigen::VectorXd expected = h.ldlt().solve(rhs);
      for (const char* name : {"lls", "ceres", "ipopt"}) {
        EstimatorOptions o;
        o.bounds = Bounds::None();
        const EstimatorSummary sum = DefaultRegistry().Create(name)->Solve(mp, o);
        ASSERT_TRUE(sum.IsUsable()) << name << " " << sum.BriefReport();
        const Eigen::VectorXd x = tinv * sum.parameters;
        EXPECT_LT((x - expected).norm(), 1e-6 * (1 + expected.norm()))
            << name << " " << ToString(mode) << " prior rank " << prior_rank;
        // The objective reported is the MAP objective at the estimate.
        const double f = (s.y + s.j * x).squaredNorm() + (x - x0).dot(lambda * (x - x0));
        EXPECT_NEAR(sum.objective, f, 1e-8 * f) << name;
      }
    }
  }
}

TEST(Prior, ObjectiveGradientHessianAndSamplesIncludeThePrior) {
  const auto d = MakeDataset(40, 42, true, 0.3);
  const CalibrationProblem cp(d.rec, d.grad, Mode::kConstraint);
  GaussianPrior prior{"p", "coefficients", d.truth, RandomCovariance(30, 3), 1.0};
  ModelProblem mp(cp);
  AttachPrior(mp, prior, 2.0);
  EXPECT_FALSE(mp.uses_linear_forms());
  Eigen::VectorXd x = CalibrationProblem::ToInternal(d.truth);
  x += Eigen::VectorXd::LinSpaced(kNumTheta, 0.1, -0.3);
  Eigen::VectorXd g(kNumTheta);
  const double f = mp.ObjectiveAndGradient(x.data(), g.data());
  // Against the per-sample path (data residuals plus the prior's block).
  EXPECT_NEAR(f, mp.ObjectiveBySamples(x.data()), 1e-9 * f);
  EXPECT_NEAR(f - mp.DataObjective(x.data()), mp.prior()->Value(x.data(), nullptr), 1e-9 * f);
  // Gradient by central differences; the Hessian (quadratic) from gradient differences.
  const Eigen::MatrixXd hess = mp.Hessian(x.data());
  for (int i = 0; i < kNumTheta; i += 5) {
    const double h = 1e-4;
    Eigen::VectorXd xp = x, xm = x;
    xp[i] += h, xm[i] -= h;
    EXPECT_NEAR(g[i], (mp.Objective(xp.data()) - mp.Objective(xm.data())) / (2 * h), 1e-6 * (1 + std::abs(g[i])));
    Eigen::VectorXd gp(kNumTheta), gm(kNumTheta);
    mp.ObjectiveAndGradient(xp.data(), gp.data());
    mp.ObjectiveAndGradient(xm.data(), gm.data());
    EXPECT_LT(((gp - gm) / (2 * h) - hess.col(i)).norm(), 1e-6 * (1 + hess.col(i).norm()));
  }
}

// The lv2013 vehicle, optionally with sensor `drift_sensor`'s permanent field changed.
test::Dataset Flight(std::size_t n, std::uint64_t seed, const Vec3& drift_nT, int drift_sensor = 2) {
  test::Dataset d = MakeDataset(2, seed, false);
  d.scenario.vehicle.Bh_nT[static_cast<std::size_t>(drift_sensor)] += drift_nT;
  d.rec = ToRecording(Simulate(d.scenario, n, seed), "test");
  d.truth = TrueCoefficients(d.scenario.vehicle).ToTheta();
  return d;
}

// A reference-mode calibration in a quiet area as the prior (lls, noise-free data, the
// bound for sigma_nT).
GaussianPrior QuietAreaPrior(const test::Dataset& d, double sigma_nT) {
  const CalibrationProblem ref(d.rec, d.grad, Mode::kReference);
  const LlsSolution s = SolveLeastSquaresMinNorm(ref);
  EXPECT_EQ(s.rank, 36);
  return GaussianPrior{"quiet-area prior", "coefficients", CalibrationProblem::FromInternal(s.x),
                       CramerRaoBound(ref, sigma_nT).covariance_theta, sigma_nT};
}

TEST(Prior, ConstraintModeWithAReferencePriorRecoversAll36) {
  const test::Dataset quiet = Flight(200, 43, Vec3::Zero());
  const GaussianPrior prior = QuietAreaPrior(quiet, 1.0);
  const test::Dataset mission = Flight(300, 44, Vec3::Zero());
  const CalibrationProblem cp(mission.rec, mission.grad, Mode::kConstraint);
  ModelProblem mp(cp);
  AttachPrior(mp, prior, 1.0);
  const Eigen::VectorXd truth = CalibrationProblem::ToInternal(mission.truth);
  const ModelIdentifiability id = AnalyzeModelIdentifiability(mp, truth);
  EXPECT_EQ(id.data_rank, 16);
  EXPECT_EQ(id.rank, 36);
  // Data alone: 16 directions, the minimum-norm rest far from the truth.
  const Eigen::VectorXd alone = SolveLeastSquaresMinNorm(cp).x;
  EXPECT_GT((alone - truth).norm(), 0.1 * truth.norm());
  for (const char* name : {"lls", "ceres"}) {
    EstimatorOptions o;
    o.bounds = Bounds::None();
    const EstimatorSummary sum = DefaultRegistry().Create(name)->Solve(mp, o);
    const Eigen::VectorXd x = CalibrationProblem::ToInternal(sum.theta);
    EXPECT_LT((x - truth).norm(), 1e-6 * truth.norm()) << name;
  }
}

TEST(Prior, AfterAHardIronDriftTheDataMoveWhatTheyIdentifyAndThePriorKeepsTheRest) {
  // The prior in a quiet area (sigma 1 nT); the mission after sensor 3's permanent field
  // drifted by (3, -2, 4) nT, with much more information (sigma 0.001 nT declared on
  // noise-free data): the MAP is then the limit of a dominant likelihood.
  const test::Dataset quiet = Flight(200, 45, Vec3::Zero());
  const GaussianPrior prior = QuietAreaPrior(quiet, 1.0);
  const test::Dataset mission = Flight(300, 46, Vec3(3, -2, 4));
  const CalibrationProblem cp(mission.rec, mission.grad, Mode::kConstraint);
  ModelProblem mp(cp);
  AttachPrior(mp, prior, 1e-3);
  const Eigen::VectorXd x0 = CalibrationProblem::ToInternal(prior.mean);
  const Eigen::VectorXd x1 = CalibrationProblem::ToInternal(mission.truth);
  const Eigen::VectorXd drift = x1 - x0;
  ASSERT_GT(drift.norm(), 0.1);
  // The constraint mode's identifiable subspace, from the stacked Jacobian here.
  const Stacked s = Stack(cp);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(s.j.transpose() * s.j);
  const double cut = 1e-12 * es.eigenvalues().maxCoeff();
  Eigen::MatrixXd range(kNumTheta, 0), null(kNumTheta, 0);
  for (int i = 0; i < kNumTheta; ++i) {
    Eigen::MatrixXd& m = es.eigenvalues()[i] > cut ? range : null;
    m.conservativeResize(Eigen::NoChange, m.cols() + 1);
    m.col(m.cols() - 1) = es.eigenvectors().col(i);
  }
  ASSERT_EQ(range.cols(), 16);
  const Eigen::MatrixXd p = range * range.transpose(), q = null * null.transpose();
  // The drift has identifiable and unidentifiable parts (the test is not vacuous).
  ASSERT_GT((p * drift).norm(), 0.2 * drift.norm());
  ASSERT_GT((q * drift).norm(), 0.2 * drift.norm());
  // In the limit, on the data's null space the MAP is the prior's conditional mean
  // given the identified part: x = x1 + N c, c = -(N^T L N)^-1 N^T L (x1 - x0), with L
  // the prior's information (any multiple). L couples the two subspaces, so the null
  // part keeps x0's value plus that correction (which is 0 when the drift is unidentifiable).
  const Eigen::MatrixXd info = Pinv(CramerRaoBound(CalibrationProblem(quiet.rec, quiet.grad, Mode::kReference), 1.0)
                                        .covariance_internal,
                                    1e-12);
  const Eigen::VectorXd c = -(null.transpose() * info * null).ldlt().solve(null.transpose() * info * drift);
  const Eigen::VectorXd kept = q * x0 + null * (null.transpose() * (x1 - x0) + c);  // = q (x1 + N c)
  for (const char* name : {"lls", "ceres"}) {
    EstimatorOptions o;
    o.bounds = Bounds::None();
    const EstimatorSummary sum = DefaultRegistry().Create(name)->Solve(mp, o);
    const Eigen::VectorXd x = CalibrationProblem::ToInternal(sum.theta);
    // The identifiable directions at the new truth...
    EXPECT_LT((p * (x - x1)).norm(), 1e-3 * drift.norm()) << name;
    // ... the others at the prior's (conditioned on them).
    EXPECT_LT((q * x - kept).norm(), 1e-3 * drift.norm()) << name;
  }
  // The data alone would not: their minimum-norm estimate has no null part at all.
  EXPECT_GT((q * (SolveLeastSquaresMinNorm(cp).x - x1)).norm(), 0.1 * x1.norm());
}

TEST(Prior, CramerRaoBoundWithThePriorIsThePosteriorInformationsInverse) {
  const auto d = MakeDataset(60, 47, true, 0.5);
  const double sigma = 0.7;
  const Eigen::MatrixXd t = InternalToTheta(), tinv = t.inverse();
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const CalibrationProblem cp(d.rec, d.grad, mode);
    GaussianPrior prior{"p", "coefficients", d.truth, RandomCovariance(24, 11), 2.0};
    ModelProblem mp(cp);
    AttachPrior(mp, prior, sigma);
    // Fisher information of the data: sum J_s^T W J_s / sigma^2, W the inverse of the
    // difference algorithm's residual covariance; plus the prior's Sigma0_x^+.
    const int n = cp.residuals_per_sample();
    const Eigen::MatrixXd w = ResidualNoiseCovariance(mode, d.grad.a()).topLeftCorner(n, n).inverse();
    const Stacked s = Stack(cp);
    Eigen::MatrixXd fisher = Eigen::MatrixXd::Zero(kNumTheta, kNumTheta);
    for (std::size_t k = 0; k < cp.samples(); ++k) {
      const Eigen::MatrixXd jk = s.j.middleRows(static_cast<Eigen::Index>(k) * n, n);
      fisher += jk.transpose() * w * jk;
    }
    const Eigen::MatrixXd posterior =
        fisher / (sigma * sigma) + Pinv(tinv * prior.covariance * tinv.transpose(), 1e-10);
    const Eigen::MatrixXd expected = posterior.inverse();  // full rank: 16 or 36 + 24 >= 36
    const Eigen::VectorXd x = CalibrationProblem::ToInternal(d.truth);
    const ModelCramerRao crlb = ModelCramerRaoBound(mp, x, sigma);
    EXPECT_LT((crlb.covariance_internal - expected).norm(), 1e-6 * expected.norm()) << ToString(mode);
    EXPECT_LT((crlb.covariance - t * expected * t.transpose()).norm(), 1e-6 * (t * expected * t.transpose()).norm());
    // Without the prior, the constraint mode's bound is the data's alone (rank 16).
    if (mode == Mode::kConstraint) {
      const ModelProblem data(cp);
      EXPECT_EQ(AnalyzeModelIdentifiability(data, x).rank, 16);
      EXPECT_EQ(AnalyzeModelIdentifiability(mp, x).rank, 36);
    }
  }
}

TEST(Prior, BadPriorsAreRefusedNamingTheSource) {
  const auto d = MakeDataset(20, 48, false);
  const CalibrationProblem cp(d.rec, d.grad, Mode::kConstraint);
  ModelProblem mp(cp);
  const GaussianPrior good{"prior.json", "coefficients", d.truth, RandomCovariance(36, 1), 1.0};
  auto refused = [&](GaussianPrior p, double sigma, const char* says) {
    try {
      AttachPrior(mp, p, sigma);
      ADD_FAILURE() << "accepted: " << says;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("prior.json"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  GaussianPrior other = good;
  other.model = "physical";
  refused(other, 1.0, "model");
  GaussianPrior zero = good;
  zero.covariance.setZero();
  refused(zero, 1.0, "zero");
  GaussianPrior negative = good;
  negative.covariance(0, 0) = -1.0;
  refused(negative, 1.0, "negative");
  GaussianPrior small = good;
  small.mean.resize(10);
  refused(small, 1.0, "parameters");
  refused(good, 0.0, "sigma");
  EXPECT_EQ(mp.prior(), nullptr);
}

}  // namespace
}  // namespace gradcomp

namespace gradcomp {
namespace {

// Monte Carlo of the MAP at sigma = 1 nT, drift-free. Each draw: new noise on the same
// quiet-area readings, their reference-mode lls calibration (mean x0) with the bound's
// covariance Sigma0 as the prior; new noise on the mission's constraint-mode readings;
// the MAP by lls. lls is gls in reference mode (every equation shares its regressors),
// so x0 ~ N(truth, Sigma0) and the MAP's mean squared error is the posterior bound's
// trace, tr (J^T W J / sigma^2 + Sigma0^+)^-1, computed here from the stacked Jacobian
// and the difference algorithm's covariance, to Monte Carlo precision (the relative
// standard error of the mean, sqrt(2 tr C^2 / reps) / tr C for Gaussian errors).
TEST(Prior, TheMapOfTheConstraintModeReachesThePosteriorBound) {
  const double sigma = 1.0;
  const int reps = 200;
  const test::Dataset quiet = Flight(200, 51, Vec3::Zero());
  const test::Dataset mission = Flight(300, 52, Vec3::Zero());
  const Eigen::MatrixXd t = InternalToTheta(), tinv = t.inverse();
  const Eigen::MatrixXd sigma0 = CramerRaoBound(CalibrationProblem(quiet.rec, quiet.grad, Mode::kReference), sigma)
                                     .covariance_theta;
  // The bound, independently: the mission's Fisher information plus the prior's.
  const CalibrationProblem clean(mission.rec, mission.grad, Mode::kConstraint);
  const int n = clean.residuals_per_sample();
  const Eigen::MatrixXd w = ResidualNoiseCovariance(Mode::kConstraint, mission.grad.a()).topLeftCorner(n, n).inverse();
  const Stacked s = Stack(clean);
  Eigen::MatrixXd fisher = Eigen::MatrixXd::Zero(kNumTheta, kNumTheta);
  for (std::size_t k = 0; k < clean.samples(); ++k) {
    const Eigen::MatrixXd jk = s.j.middleRows(static_cast<Eigen::Index>(k) * n, n);
    fisher += jk.transpose() * w * jk;
  }
  const Eigen::MatrixXd c = (fisher / (sigma * sigma) + Pinv(tinv * sigma0 * tinv.transpose(), 1e-12)).inverse();
  const double bound = c.trace();
  const double rel_se = std::sqrt(2.0 * (c * c).trace() / reps) / bound;
  ASSERT_LT(3 * rel_se, 0.1);

  const Eigen::VectorXd truth = CalibrationProblem::ToInternal(mission.truth);
  auto lls = DefaultRegistry().Create("lls");
  EstimatorOptions o;
  o.bounds = Bounds::None();
  Recording q = quiet.rec, m = mission.rec;
  double mse = 0;
  for (int rep = 0; rep < reps; ++rep) {
    Rng noise(9100 + static_cast<std::uint64_t>(rep));
    for (std::size_t k = 0; k < q.b_nT.size(); ++k) q.b_nT[k] = quiet.rec.b_nT[k] + sigma * noise.Normal();
    for (std::size_t k = 0; k < m.b_nT.size(); ++k) m.b_nT[k] = mission.rec.b_nT[k] + sigma * noise.Normal();
    const LlsSolution x0 = SolveLeastSquaresMinNorm(CalibrationProblem(q, quiet.grad, Mode::kReference));
    const GaussianPrior prior{"draw", "coefficients", CalibrationProblem::FromInternal(x0.x), sigma0, sigma};
    const CalibrationProblem cp(m, mission.grad, Mode::kConstraint);
    ModelProblem mp(cp);
    AttachPrior(mp, prior, sigma);
    const EstimatorSummary sum = lls->Solve(mp, o);
    mse += (CalibrationProblem::ToInternal(sum.theta) - truth).squaredNorm() / reps;
  }
  std::printf("MAP Monte Carlo: mse / posterior bound = %.4f (relative s.e. %.4f)\n", mse / bound, rel_se);
  EXPECT_NEAR(mse / bound, 1.0, 0.1) << "mse " << mse << " bound " << bound;
}

}  // namespace
}  // namespace gradcomp
