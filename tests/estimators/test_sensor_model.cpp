// The scalar mode's model of the sensors (estimators/sensor_model.hpp), against
// readings written here by hand from the physics (b_i = M_i (B + K_i B + Bh_i) + o_i in
// a uniform field of known magnitude), independent of the simulator: the Lift and the
// core's Jacobians against finite differences, zero residuals at the vehicle's true
// sensor models, recovery from the nominal start, the implied coefficients against
// TrueCoefficients, and the Cramer-Rao bound against Monte Carlo at 1 nT.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "estimators/calibration_model.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/registry.hpp"
#include "estimators/sensor_model.hpp"
#include "model/compensation.hpp"
#include "model/rng.hpp"
#include "model/trajectory.hpp"
#include "model/vehicle.hpp"
#include "sensor_error_fixture.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::kDeg;
constexpr double kF_nT = 50000.0;

using test::VehicleWithSensorErrors;

// Readings of the four sensors at `n` random attitudes in a uniform field of magnitude
// kF_nT (the vehicle's induced field driven by it, seed eq. 13), noise sigma_nT.
Recording ScalarReadings(const Vehicle& v, std::size_t n, double sigma_nT, std::uint64_t seed) {
  Rng rng(seed);
  Rng noise(seed + 1000);
  Recording rec;
  rec.source = "hand-written readings";
  rec.rows = n;
  rec.has_f = true;
  const Vec3 earth = kF_nT * Vec3(std::cos(60 * kDeg), 0.0, std::sin(60 * kDeg));
  for (std::size_t s = 0; s < n; ++s) {
    const Vec3 b = RandomRotation(rng) * earth;
    for (int i = 0; i < 4; ++i) {
      const SensorErrors& e = (*v.sensor_errors)[static_cast<std::size_t>(i)];
      const Vec3 reading = e.Read(b + v.K[i] * b + v.Bh_nT[i]);
      for (int k = 0; k < 3; ++k) rec.b_nT.push_back(reading[k] + sigma_nT * noise.Normal());
    }
    rec.f_nT.push_back(kF_nT);
  }
  return rec;
}

const SensorModelImpl& ScalarModel() { return static_cast<const SensorModelImpl&>(SensorModel()); }

TEST(SensorModel, LiftJacobianMatchesFiniteDifferences) {
  Rng rng(7);
  Eigen::VectorXd x(kSensorModelParameters);
  for (int i = 0; i < x.size(); ++i) x[i] = 0.5 * rng.Normal();
  Eigen::VectorXd z(88), zp(88), zm(88);
  Eigen::MatrixXd jac(88, kSensorModelParameters);
  ScalarModel().Lift(x.data(), z.data(), jac.data());
  for (int j = 0; j < x.size(); ++j) {
    const double h = 1e-6;
    Eigen::VectorXd xp = x, xm = x;
    xp[j] += h, xm[j] -= h;
    ScalarModel().Lift(xp.data(), zp.data(), nullptr);
    ScalarModel().Lift(xm.data(), zm.data(), nullptr);
    const Eigen::VectorXd fd = (zp - zm) / (2 * h);
    // Rounding of z's entries (up to o^T Q o ~ 1e5) over 2h.
    EXPECT_LT((fd - jac.col(j)).norm(), 1e-6 * (1 + z.cwiseAbs().maxCoeff()))
        << ScalarModel().Parameters()[static_cast<std::size_t>(j)].name;
  }
}

TEST(SensorModel, CoreResidualsAreAffineWithTheirJacobian) {
  const Vehicle v = VehicleWithSensorErrors();
  const Recording rec = ScalarReadings(v, 20, 0.0, 3);
  const ModelProblem p(ScalarModel(), rec, Gradiometer::Trirectangular(1.0), Mode::kScalar);
  ASSERT_EQ(p.residuals_per_sample(), kSensorModelResiduals);
  Rng rng(11);
  Eigen::VectorXd z(88);
  for (int i = 0; i < 88; ++i) z[i] = rng.Normal();
  const Eigen::VectorXd z0 = Eigen::VectorXd::Zero(88);
  using Row = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  for (std::size_t s : {0u, 7u, 19u}) {
    Eigen::VectorXd r(kSensorModelResiduals), r0(kSensorModelResiduals);
    Row j(kSensorModelResiduals, 88);
    ScalarModel().CoreResiduals(p, s, z.data(), r.data(), j.data());
    ScalarModel().CoreResiduals(p, s, z0.data(), r0.data(), nullptr);
    // Affine: r(z) = r(0) + J z exactly (to rounding of terms of size b^2 / F).
    EXPECT_LT((r - (r0 + j * z)).norm(), 1e-6 * (1 + r.norm())) << s;
  }
}

// The objective from the dense sufficient statistics equals the sum over the samples'
// residuals, at the nominal start and near the optimum of noisy data, where it is
// small against its terms (F(0) ~ 1e12 nT^2 here).
TEST(SensorModel, ObjectiveFromStatisticsMatchesTheSamples) {
  const Vehicle v = VehicleWithSensorErrors();
  const Recording rec = ScalarReadings(v, 100, 1.0, 13);
  const ModelProblem p(ScalarModel(), rec, Gradiometer::Trirectangular(1.0), Mode::kScalar);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(kSensorModelParameters);
  EXPECT_NEAR(p.Objective(zero.data()), p.ObjectiveBySamples(zero.data()), 1e-9 * p.ObjectiveBySamples(zero.data()));
  // F at the core's zero (not x = 0, which is W = I): the squared residuals at z = 0.
  double f0 = 0;
  Eigen::VectorXd r(kSensorModelResiduals);
  const Eigen::VectorXd z0 = Eigen::VectorXd::Zero(88);
  for (std::size_t s = 0; s < p.samples(); ++s) {
    ScalarModel().CoreResiduals(p, s, z0.data(), r.data(), nullptr);
    f0 += r.squaredNorm();
  }
  EXPECT_NEAR(p.ZeroObjective(), f0, 1e-12 * f0);
  const Eigen::VectorXd x = p.ToInternal(ScalarModel().TrueParameters(v));
  const double by_samples = p.ObjectiveBySamples(x.data());
  EXPECT_GT(by_samples, 100.0);  // ~ 10 residuals x 100 samples x sigma^2
  EXPECT_NEAR(p.Objective(x.data()), by_samples, 1e-3 * by_samples);
}

// At the vehicle's true sensor models (TrueParameters, derived from the physics in the
// model's header) every residual of noise-free readings vanishes, and the coefficients
// they imply are TrueCoefficients' (model/compensation.cpp, an independent derivation).
TEST(SensorModel, TruthHasZeroResidualsAndImpliesTheTrueCoefficients) {
  const Vehicle v = VehicleWithSensorErrors();
  const Recording rec = ScalarReadings(v, 50, 0.0, 5);
  const ModelProblem p(ScalarModel(), rec, Gradiometer::Trirectangular(1.0), Mode::kScalar);
  const Eigen::VectorXd truth = ScalarModel().TrueParameters(v);
  const Eigen::VectorXd x = p.ToInternal(truth);
  const std::array<Mat3, 4> w = SensorModelImpl::Matrices(truth);
  EXPECT_LT(std::abs(w[0](1, 0)) + std::abs(w[0](2, 0)) + std::abs(w[0](2, 1)), 1e-15);  // the gauge
  Eigen::VectorXd r(kSensorModelResiduals);
  double worst = 0;
  for (std::size_t s = 0; s < p.samples(); ++s) {
    p.SampleResiduals(s, x.data(), r.data(), nullptr);
    worst = std::max(worst, r.cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-6);  // nT, of fields of 50 000 nT
  const Theta implied = ScalarModel().ImpliedTheta(truth);
  const Theta expected = TrueCoefficients(v).ToTheta();
  EXPECT_LT((implied - expected).cwiseAbs().maxCoeff(), 1e-9 * (1 + expected.cwiseAbs().maxCoeff()));
}

// Every one of the 45 parameters is identifiable from an attitude sweep, and both a
// Gauss-Newton (lls) and Ceres find the truth from the nominal sensors (x = 0).
TEST(SensorModel, RecoversTheSensorsFromTheNominalStart) {
  const Vehicle v = VehicleWithSensorErrors();
  const Recording rec = ScalarReadings(v, 200, 0.0, 9);
  const ModelProblem p(ScalarModel(), rec, Gradiometer::Trirectangular(1.0), Mode::kScalar);
  const Eigen::VectorXd truth = ScalarModel().TrueParameters(v);
  const ModelIdentifiability id = AnalyzeModelIdentifiability(p, p.ToInternal(truth));
  EXPECT_EQ(id.rank, kSensorModelParameters);
  for (const char* name : {"lls", "ceres"}) {
    auto est = DefaultRegistry().Create(name);
    EstimatorOptions opt;
    opt.parameter_bounds = ScalarModel().BoundsPreset("none");
    const EstimatorSummary sum = est->Solve(p, opt);
    const Eigen::VectorXd err = p.ToInternal(sum.parameters) - p.ToInternal(truth);
    EXPECT_LT(err.norm(), 1e-6 * p.ToInternal(truth).norm()) << name << ": " << sum.message;
    EXPECT_LT((sum.theta - TrueCoefficients(v).ToTheta()).cwiseAbs().maxCoeff(), 1e-7) << name;
  }
}

// At sigma = 1 nT the estimate's mean squared error (internal coordinates, 200 noise
// draws) is the Cramer-Rao bound's trace to within 10 %, three standard errors of the
// mean or more (sqrt(2 tr C^2 / reps) / tr C for Gaussian errors); the bound from each
// sample's exact first-order covariance; least squares is efficient here because the
// four sensors' W_i are alike.
TEST(SensorModel, ReachesItsCramerRaoBound) {
  const Vehicle v = VehicleWithSensorErrors();
  const Eigen::VectorXd truth = ScalarModel().TrueParameters(v);
  const Recording clean = ScalarReadings(v, 200, 0.0, 21);
  const ModelProblem p0(ScalarModel(), clean, Gradiometer::Trirectangular(1.0), Mode::kScalar);
  const ModelCramerRao crlb = ModelCramerRaoBound(p0, p0.ToInternal(truth), 1.0);
  const double bound = crlb.mse_internal;
  auto est = DefaultRegistry().Create("lls");
  EstimatorOptions opt;
  opt.parameter_bounds = ScalarModel().BoundsPreset("none");
  double mse = 0;
  constexpr int kReps = 200;
  const double rel_se =
      std::sqrt(2.0 * (crlb.covariance_internal * crlb.covariance_internal).trace() / kReps) / bound;
  ASSERT_LT(3 * rel_se, 0.1);
  for (int rep = 0; rep < kReps; ++rep) {
    Recording rec = ScalarReadings(v, 200, 1.0, 21);
    // The same attitudes, new noise: redraw only the noise.
    Rng noise(5000 + static_cast<std::uint64_t>(rep));
    for (std::size_t k = 0; k < rec.b_nT.size(); ++k) rec.b_nT[k] = clean.b_nT[k] + noise.Normal();
    const ModelProblem p(ScalarModel(), rec, Gradiometer::Trirectangular(1.0), Mode::kScalar);
    const EstimatorSummary sum = est->Solve(p, opt);
    mse += (p.ToInternal(sum.parameters) - p.ToInternal(truth)).squaredNorm() / kReps;
  }
  std::printf("scalar Monte Carlo: mse / bound = %.4f (relative s.e. %.4f)\n", mse / bound, rel_se);
  EXPECT_NEAR(mse / bound, 1.0, 0.1) << "mse " << mse << " bound " << bound;
}

TEST(SensorModel, RefusesAMissingMagnitudeAndAnImplausibleIntensity) {
  const Vehicle v = VehicleWithSensorErrors();
  Recording rec = ScalarReadings(v, 20, 0.0, 3);
  rec.has_f = false;
  const Gradiometer grad = Gradiometer::Trirectangular(1.0);
  EXPECT_NE(test::InputErrorMessage([&] { (void)ModelProblem(ScalarModel(), rec, grad, Mode::kScalar); })
                .find("needs the field's magnitude"),
            std::string::npos);
  Settings s;
  s.Set("intensity_nT", "48");
  EXPECT_NE(test::InputErrorMessage([&] { (void)ScalarModel().Configure(s); })
                .find("intensity_nT must be the field's magnitude in nT"),
            std::string::npos);
  s.Set("intensity_nT", "50000");
  const auto configured = ScalarModel().Configure(s);
  EXPECT_NO_THROW((void)ModelProblem(*configured, rec, grad, Mode::kScalar));
  // The seed's coefficients have no residuals in this mode.
  EXPECT_NE(test::InputErrorMessage([&] { (void)ModelProblem(CoefficientsModel(), rec, grad, Mode::kScalar); })
                .find("does not support mode 'scalar'"),
            std::string::npos);
}

}  // namespace
}  // namespace gradcomp
