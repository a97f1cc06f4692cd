// The integrated mode of the sensors' model (estimators/sensor_model.hpp): the seed's
// tensor constraints (eq. 19-20) on the corrected fields with the fields' magnitudes,
// against readings written here by hand from the physics, independent of the simulator:
// a vehicle passes a magnetic dipole (model/dipole.hpp) at random attitudes, sensor i
// reads b_i = M_i ((I + K_i) B_i + Bh_i) + o_i of the field B_i at its own position
// (the per-sensor linear model the sensors' model inverts), and f_i = |B_i|.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <fmt/format.h>
#include <vector>

#include "estimators/calibration_model.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/registry.hpp"
#include "estimators/sensor_model.hpp"
#include "model/compensation.hpp"
#include "model/dipole.hpp"
#include "model/rng.hpp"
#include "model/trajectory.hpp"
#include "model/vehicle.hpp"
#include "sensor_error_fixture.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::kDeg;

using test::VehicleWithSensorErrors;

const Gradiometer& Array() {
  static const Gradiometer g = Gradiometer::Trirectangular(1.0);
  return g;
}

// A target of 3e4 A m^2 at the origin: ~100 nT and ~10 nT/m at 30 m.
const Dipole kTarget{Vec3::Zero(), Vec3(2.0e4, -1.0e4, 2.0e4)};
const Vec3 kEarth_nT = 50000.0 * Vec3(std::cos(60 * kDeg), 0.0, std::sin(60 * kDeg));

struct Pass {
  Recording rec;
  std::vector<std::array<Vec3, 4>> clean;  // noise-free readings
};

// The target's field: the dipole's, or its first-order expansion about the array's
// origin (a uniform gradient across the array, of which the difference algorithm's
// tensor is exact: symmetric and traceless).
enum class Field { kDipole, kLinear };

// n samples at random attitudes and random directions from the target, at distance_m
// (+-10 %) from it. f_nT is the magnitude at the array's centroid (one scalar
// magnetometer), f1_nT..f4_nT each sensor's (per_sensor).
Pass Readings(const Vehicle& v, std::size_t n, double distance_m, double sigma_nT, std::uint64_t seed,
              bool per_sensor, Field field = Field::kDipole) {
  Rng rng(seed), noise(seed + 1000);
  Pass pass;
  Recording& rec = pass.rec;
  rec.source = "hand-written readings near a dipole";
  rec.rows = n;
  rec.has_f = true;
  rec.has_f_sensors = per_sensor;
  const Vec3 centroid = Array().Centroid_m();
  for (std::size_t s = 0; s < n; ++s) {
    const Mat3 r = RandomRotation(rng);  // body to world
    const Vec3 dir = Vec3(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
    const Vec3 at = distance_m * (1.0 + 0.1 * rng.Uniform(-1.0, 1.0)) * dir;
    const auto target = [&](const Vec3& x) {
      return field == Field::kDipole ? DipoleField_nT(kTarget, x)
                                     : Vec3(DipoleField_nT(kTarget, at) + DipoleGradient_nT_m(kTarget, at) * (x - at));
    };
    std::array<Vec3, 4> reading;
    for (int i = 0; i < 4; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const Vec3 x = at + r * Array().positions_m()[k];
      const Vec3 b = r.transpose() * (kEarth_nT + target(x));
      reading[k] = (*v.sensor_errors)[k].Read(b + v.K[i] * b + v.Bh_nT[i]);
      if (per_sensor) rec.f_sensors_nT.push_back(b.norm());
      for (int c = 0; c < 3; ++c) rec.b_nT.push_back(reading[k][c] + sigma_nT * noise.Normal());
    }
    pass.clean.push_back(reading);
    rec.f_nT.push_back((kEarth_nT + target(at + r * centroid)).norm());
  }
  return pass;
}

const SensorModelImpl& IntegratedModel() { return static_cast<const SensorModelImpl&>(SensorModel()); }

EstimatorSummary Solve(const char* name, const ModelProblem& p) {
  auto est = DefaultRegistry().Create(name);
  EstimatorOptions opt;
  opt.parameter_bounds = IntegratedModel().BoundsPreset("none");
  return est->Solve(p, opt);
}

// The model's residual count and support; the core residuals are affine in z with the
// Jacobian returned, and the composed Jacobian dr/dx is the finite difference's.
TEST(SensorModelIntegrated, ResidualsAreAffineInTheCoreWithTheirJacobians) {
  const Vehicle v = VehicleWithSensorErrors();
  const Pass pass = Readings(v, 20, 30.0, 0.0, 3, true);
  EXPECT_TRUE(IntegratedModel().Supports(Mode::kIntegrated));
  EXPECT_EQ(&ModelForMode(CoefficientsModel(), Mode::kIntegrated), &SensorModel());
  const ModelProblem p(IntegratedModel(), pass.rec, Array(), Mode::kIntegrated);
  ASSERT_EQ(p.residuals_per_sample(), kSensorModelIntegratedResiduals);
  constexpr int n = kSensorModelIntegratedResiduals;
  using Row = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Rng rng(11);
  Eigen::VectorXd z(88);
  for (int i = 0; i < 88; ++i) z[i] = rng.Normal();
  const Eigen::VectorXd z0 = Eigen::VectorXd::Zero(88);
  Eigen::VectorXd x(kSensorModelParameters);
  for (int i = 0; i < x.size(); ++i) x[i] = 0.3 * rng.Normal();
  for (std::size_t s : {0u, 7u, 19u}) {
    Eigen::VectorXd r(n), r0(n);
    Row j(n, 88);
    IntegratedModel().CoreResiduals(p, s, z.data(), r.data(), j.data());
    IntegratedModel().CoreResiduals(p, s, z0.data(), r0.data(), nullptr);
    EXPECT_LT((r - (r0 + j * z)).norm(), 1e-6 * (1 + r.norm())) << s;
    Row jx(n, kSensorModelParameters);
    p.SampleResiduals(s, x.data(), r.data(), jx.data());
    for (int k = 0; k < x.size(); ++k) {
      Eigen::VectorXd xp = x, xm = x, rp(n), rm(n);
      const double h = 1e-5;
      xp[k] += h, xm[k] -= h;
      p.SampleResiduals(s, xp.data(), rp.data(), nullptr);
      p.SampleResiduals(s, xm.data(), rm.data(), nullptr);
      EXPECT_LT(((rp - rm) / (2 * h) - jx.col(k)).norm(), 1e-5 * (1 + jx.col(k).norm())) << s << " " << k;
    }
  }
}

// The residuals' first-order noise covariance (what the Cramer-Rao bound uses) against
// the empirical covariance of the residuals at the true sensors over 4000 noise draws on
// one sample's readings (sigma = 1 nT; relative standard error ~ 1/sqrt(2000)).
TEST(SensorModelIntegrated, NoiseCovarianceMatchesMonteCarlo) {
  const Vehicle v = VehicleWithSensorErrors();
  const Pass pass = Readings(v, 1, 30.0, 0.0, 17, true);
  const Eigen::VectorXd x = IntegratedModel().ToInternal(IntegratedModel().TrueParameters(v));
  constexpr int n = kSensorModelIntegratedResiduals;
  Eigen::MatrixXd cov;
  {
    const ModelProblem p(IntegratedModel(), pass.rec, Array(), Mode::kIntegrated);
    ASSERT_TRUE(IntegratedModel().SampleNoiseCovariance(p, 0, x.data(), &cov));
  }
  Eigen::VectorXd r0(n);
  {
    const ModelProblem p(IntegratedModel(), pass.rec, Array(), Mode::kIntegrated);
    p.SampleResiduals(0, x.data(), r0.data(), nullptr);
  }
  Rng noise(99);
  constexpr int kDraws = 4000;
  Eigen::MatrixXd emp = Eigen::MatrixXd::Zero(n, n);
  Recording rec = pass.rec;
  Eigen::VectorXd r(n);
  for (int d = 0; d < kDraws; ++d) {
    for (std::size_t k = 0; k < 12; ++k) rec.b_nT[k] = pass.rec.b_nT[k] + noise.Normal();
    const ModelProblem p(IntegratedModel(), rec, Array(), Mode::kIntegrated);
    p.SampleResiduals(0, x.data(), r.data(), nullptr);
    emp += (r - r0) * (r - r0).transpose() / kDraws;
  }
  // Entry (a, b) of an empirical covariance has standard error sqrt((C_aa C_bb + C_ab^2) / N).
  for (int a = 0; a < n; ++a)
    for (int b = 0; b <= a; ++b) {
      const double se = std::sqrt((cov(a, a) * cov(b, b) + cov(a, b) * cov(a, b)) / kDraws);
      EXPECT_NEAR(emp(a, b), cov(a, b), 4.5 * se) << a << "," << b;
    }
  // Whitened at the nominal sensors, the rows have variances of order 1 per nT^2.
  for (int a = 0; a < n; ++a) EXPECT_GT(cov(a, a), 0.2) << a;
  for (int a = 0; a < n; ++a) EXPECT_LT(cov(a, a), 2.0) << a;
}


// Sensor 1 without the errors and soft iron that rotate: A_1 = M_1 (I + K_1) diagonal,
// so the gauge's rotation R (W_1 = R A_1^-1 upper triangular) is the identity and the
// truth has zero residuals also where the field has a gradient (see the model's header:
// the tensor rows see R G).
Vehicle GaugeExactVehicle(double k_scale = 1.0) {
  Vehicle v = VehicleWithSensorErrors(k_scale);
  v.K[0] = Mat3(v.K[0].diagonal().asDiagonal());
  (*v.sensor_errors)[0].nonorthogonality_rad = Vec3::Zero();
  (*v.sensor_errors)[0].misalignment_rad = Vec3::Zero();
  return v;
}

double KError(const Theta& t, const Vehicle& v) {
  return (t - TrueCoefficients(v).ToTheta()).head(27).cwiseAbs().maxCoeff();
}
double BError_nT(const Theta& t, const Vehicle& v) {
  return (t - TrueCoefficients(v).ToTheta()).tail(9).cwiseAbs().maxCoeff();
}

// Every one of the 45 parameters is identifiable from an attitude sweep without vector
// matching, at 30 m from the target (~10 nT/m) and at 300 m (~0.01 nT/m): the tensor
// rows see the sensors' relative rotations through the field itself.
TEST(SensorModelIntegrated, EveryParameterIsIdentifiableNearAndFar) {
  const Vehicle v = VehicleWithSensorErrors();
  const Eigen::VectorXd truth = IntegratedModel().TrueParameters(v);
  for (double distance_m : {30.0, 300.0}) {
    const Pass pass = Readings(v, 200, distance_m, 0.0, 9, true);
    const ModelProblem p(IntegratedModel(), pass.rec, Array(), Mode::kIntegrated);
    const ModelIdentifiability id = AnalyzeModelIdentifiability(p, p.ToInternal(truth));
    EXPECT_EQ(id.rank, kSensorModelParameters) << distance_m;
    EXPECT_LT(id.condition, 1e6) << distance_m;
  }
}

// Near the target (30 m, ~100 nT and ~10 nT/m), noise-free, with each sensor's
// magnitude: lls and Ceres find the true sensors from the nominal start (W = I, o = 0)
// and the coefficients they imply are TrueCoefficients'. On the same readings the
// scalar mode is biased by its vector matching (the sensors do not see one field),
// with one magnitude for all four or with each sensor's, and the integrated mode with
// one magnitude (the centroid's) by its scalar rows.
TEST(SensorModelIntegrated, RecoversTheSensorsNearATarget) {
  const Vehicle v = GaugeExactVehicle();
  const Eigen::VectorXd truth = IntegratedModel().TrueParameters(v);
  const Pass pass = Readings(v, 200, 30.0, 0.0, 9, true, Field::kLinear);
  const ModelProblem p(IntegratedModel(), pass.rec, Array(), Mode::kIntegrated);
  const Eigen::VectorXd xt = p.ToInternal(truth);
  EXPECT_LT(p.Objective(xt.data()), 1e-12 * p.ZeroObjective());  // zero residuals at the truth
  // To the precision of the dense statistics the objective is computed from (F(0) ~ 1e11
  // nT^2 against F = 0 at the optimum: F resolves ~1e-5).
  for (const char* name : {"lls", "ceres"}) {
    const EstimatorSummary sum = Solve(name, p);
    EXPECT_LT((p.ToInternal(sum.parameters) - xt).norm(), 1e-5 * xt.norm()) << name << ": " << sum.message;
    EXPECT_LT(KError(sum.theta, v), 1e-8) << name;
    EXPECT_LT(BError_nT(sum.theta, v), 2e-4) << name;
  }
  Recording one = pass.rec;
  one.has_f_sensors = false;
  one.f_sensors_nT.clear();
  const ModelProblem scalar_each(IntegratedModel(), pass.rec, Array(), Mode::kScalar);
  const ModelProblem scalar_one(IntegratedModel(), one, Array(), Mode::kScalar);
  const ModelProblem integrated_one(IntegratedModel(), one, Array(), Mode::kIntegrated);
  for (const ModelProblem* q : {&scalar_each, &scalar_one, &integrated_one}) {
    const EstimatorSummary sum = Solve("lls", *q);
    EXPECT_GT(BError_nT(sum.theta, v), 0.3) << ToString(q->mode()) << " " << q->recording().has_f_sensors;
  }
}

// What the 45 parameters and the difference algorithm cannot hold near the target: (a)
// the gauge's rotation R (W_1 = R A_1^-1 upper triangular; |R - I| ~ 0.02 from the seed's
// K_1 off its diagonal) turns the true tensor into R G, which is not symmetric; (b) the
// difference algorithm's tensor of the dipole's own field is symmetric and traceless
// only to first order in baseline / distance (~3 % at 30 m). Each biases b by a few
// hundredths of a nT, ten times below the scalar mode's bias on the same readings;
// far from the target (300 m) neither is seen.
TEST(SensorModelIntegrated, BiasesNearATargetAreSmall) {
  struct Case {
    const char* what;
    Vehicle v;
    Field field;
  };
  for (const Case& c : {Case{"gauge rotation", VehicleWithSensorErrors(), Field::kLinear},
                        Case{"difference algorithm", GaugeExactVehicle(), Field::kDipole}}) {
    const Pass near = Readings(c.v, 200, 30.0, 0.0, 9, true, c.field);
    const ModelProblem integrated(IntegratedModel(), near.rec, Array(), Mode::kIntegrated);
    const ModelProblem scalar(IntegratedModel(), near.rec, Array(), Mode::kScalar);
    const double b_integrated = BError_nT(Solve("lls", integrated).theta, c.v);
    const double b_scalar = BError_nT(Solve("lls", scalar).theta, c.v);
    EXPECT_GT(b_integrated, 1e-3) << c.what;  // the bias exists ...
    EXPECT_LT(b_integrated, 0.1) << c.what;   // ... and is small
    EXPECT_GT(b_scalar, 10 * b_integrated) << c.what;
  }
  const Vehicle v = VehicleWithSensorErrors();
  const Pass far = Readings(v, 200, 300.0, 0.0, 9, true);
  const ModelProblem integrated_far(IntegratedModel(), far.rec, Array(), Mode::kIntegrated);
  EXPECT_LT(BError_nT(Solve("lls", integrated_far).theta, v), 1e-4);
}

// Monte Carlo mean squared error (internal coordinates) of lls at sigma = 1 nT near the
// target over `reps` noise draws on the same readings, its Cramer-Rao bound's trace
// (from each sample's exact first-order covariance) and the mean's relative standard
// error sqrt(2 tr(C^2) / reps) / tr(C) (Gaussian errors of covariance C).
struct MonteCarlo {
  double mse = 0, bound = 0, rel_se = 0;
};
MonteCarlo RunMonteCarlo(const Vehicle& v, int reps) {
  const Eigen::VectorXd truth = IntegratedModel().TrueParameters(v);
  const Pass clean = Readings(v, 200, 30.0, 0.0, 21, true, Field::kLinear);
  const ModelProblem p0(IntegratedModel(), clean.rec, Array(), Mode::kIntegrated);
  const ModelCramerRao crlb = ModelCramerRaoBound(p0, p0.ToInternal(truth), 1.0);
  MonteCarlo mc;
  mc.bound = crlb.mse_internal;
  mc.rel_se = std::sqrt(2.0 * (crlb.covariance_internal * crlb.covariance_internal).trace() / reps) / mc.bound;
  auto est = DefaultRegistry().Create("lls");
  EstimatorOptions opt;
  opt.parameter_bounds = IntegratedModel().BoundsPreset("none");
  Recording rec = clean.rec;
  for (int rep = 0; rep < reps; ++rep) {
    Rng noise(7000 + static_cast<std::uint64_t>(rep));
    for (std::size_t k = 0; k < rec.b_nT.size(); ++k) rec.b_nT[k] = clean.rec.b_nT[k] + noise.Normal();
    const ModelProblem p(IntegratedModel(), rec, Array(), Mode::kIntegrated);
    const EstimatorSummary sum = est->Solve(p, opt);
    mc.mse += (p.ToInternal(sum.parameters) - p.ToInternal(truth)).squaredNorm() / reps;
  }
  return mc;
}

// With sensors whose W_i are near the identity (the seed's soft iron scaled by 0.1), the
// nominal whitening is the right one and least squares reaches the bound: the mean
// squared error is its trace to within 10 % (three standard errors of the mean or more).
// (With the seed's soft iron, |K| up to 0.5 so W_i ~ 0.67 on x, the whitening at the
// nominal sensors is not the true one: 300 draws gave 1.12 +- 0.02 times the bound.)
TEST(SensorModelIntegrated, ReachesItsCramerRaoBoundNearATarget) {
  const MonteCarlo mc = RunMonteCarlo(GaugeExactVehicle(0.1), 200);
  EXPECT_LT(3 * mc.rel_se, 0.1);
  std::printf("integrated Monte Carlo: mse / bound = %.4f (relative s.e. %.4f)\n", mc.mse / mc.bound, mc.rel_se);
  EXPECT_NEAR(mc.mse / mc.bound, 1.0, 0.1) << "mse " << mc.mse << " bound " << mc.bound << " s.e. " << mc.rel_se;
}

// Every estimator the scalar mode runs with (experiments/selfcal.toml's list) runs the
// integrated mode: a solve that is not refused, returns the 45 parameters and a finite
// F, which the local estimators (started at the nominal sensors) lower (a small budget
// each: what is checked is that the mode reaches them, not their speed).
TEST(SensorModelIntegrated, EveryEstimatorOfTheScalarModeRunsIt) {
  const Vehicle v = VehicleWithSensorErrors();
  const Pass pass = Readings(v, 60, 300.0, 0.0, 5, true);
  const ModelProblem p(IntegratedModel(), pass.rec, Array(), Mode::kIntegrated);
  const Eigen::VectorXd x0 = Eigen::VectorXd::Zero(kSensorModelParameters);
  const double f0 = p.Objective(x0.data());
  const std::vector<std::pair<const char*, bool>> estimators = {
      {"lls", true},       {"ceres", true}, {"ipopt", true}, {"nlopt:LN_BOBYQA", false}, {"nlopt:LD_LBFGS", true},
      {"cmaes", false},    {"ga", false}};
  for (const auto& [name, local] : estimators) {
    auto est = DefaultRegistry().Create(name);
    EstimatorOptions opt;
    opt.parameter_bounds = IntegratedModel().BoundsPreset("none");
    opt.max_evaluations = 400;
    opt.time_budget_s = 0.5;
    EstimatorSummary sum;
    ASSERT_NO_THROW(sum = est->Solve(p, opt)) << name;
    EXPECT_EQ(sum.parameters.size(), kSensorModelParameters) << name;
    EXPECT_TRUE(std::isfinite(sum.objective)) << name;
    if (local) {
      EXPECT_LT(sum.objective, f0) << name << ": " << sum.message;
    }
  }
}

}  // namespace
}  // namespace gradcomp
