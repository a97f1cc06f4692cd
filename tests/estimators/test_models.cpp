// The calibration models (calibration_model.hpp): the coefficients model is today's
// problem bit for bit; the physical model's map (seed eq. 14) and Jacobians against
// finite differences and what each mode identifies in its parameters; the eddy model's
// rate, residuals and statistics; identifiability and the CRLB from Jacobians against
// the closed forms.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>

#include "estimators/coefficients_model.hpp"
#include "estimators/eddy_model.hpp"
#include "estimators/lls.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/physical_model.hpp"
#include "estimators/uncertainty.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

const test::Dataset& ModelsData() {
  static const test::Dataset d = test::MakeDataset(40, 2013);
  return d;
}

// Central-difference Jacobian of the residuals of sample s at x.
RowMatrix NumericJacobian(const ModelProblem& p, std::size_t s, const Eigen::VectorXd& x, double h) {
  const int n = p.residuals_per_sample(), d = p.dimension();
  RowMatrix j(n, d);
  Eigen::VectorXd rp(n), rm(n);
  for (int k = 0; k < d; ++k) {
    Eigen::VectorXd xp = x, xm = x;
    xp[k] += h, xm[k] -= h;
    p.SampleResiduals(s, xp.data(), rp.data(), nullptr);
    p.SampleResiduals(s, xm.data(), rm.data(), nullptr);
    j.col(k) = (rp - rm) / (2 * h);
  }
  return j;
}

TEST(Models, RegistryListsTheFiveAndRejectsUnknownNames) {
  ASSERT_EQ(Models().size(), 6u);
  EXPECT_EQ(Models()[0]->Name(), "coefficients");
  EXPECT_EQ(&ModelByName("physical"), &PhysicalModel());
  EXPECT_EQ(ModelByName("eddy").Dimension(), 63);
  const std::string msg = test::InputErrorMessage([] { ModelByName("tolles_lawson"); });
  EXPECT_TRUE(test::Contains(msg, "tolles_lawson"));
  EXPECT_TRUE(test::Contains(msg, "coefficients, physical, eddy, tolles-lawson, sensors"));
  EXPECT_EQ(ModelByName("sensors").Dimension(), 45);
}

TEST(CoefficientsModel, IsTodaysProblemBitForBit) {
  const auto& d = ModelsData();
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const CalibrationProblem lp(d.rec, d.grad, mode);
    const ModelProblem wrapped(lp);
    const ModelProblem built(CoefficientsModel(), d.rec, d.grad, mode);
    const Vector36 x = CalibrationProblem::ToInternal(d.truth) * 0.7;
    EXPECT_EQ(wrapped.Objective(x.data()), lp.ObjectiveInternal(x.data()));
    EXPECT_EQ(built.Objective(x.data()), lp.ObjectiveInternal(x.data()));
    Vector36 g1, g2;
    EXPECT_EQ(built.ObjectiveAndGradient(x.data(), g1.data()), lp.ObjectiveAndGradientInternal(x.data(), g2.data()));
    EXPECT_EQ(g1, g2);
    double r1[9], r2[9], j1[9 * 36], j2[9 * 36];
    built.SampleResiduals(3, x.data(), r1, j1);
    lp.SampleResidualsInternal(3, x.data(), r2, j2);
    for (int i = 0; i < lp.residuals_per_sample(); ++i) EXPECT_EQ(r1[i], r2[i]);
    for (int i = 0; i < lp.residuals_per_sample() * 36; ++i) EXPECT_EQ(j1[i], j2[i]);
    EXPECT_EQ(Eigen::MatrixXd(built.Hessian(x.data())), Eigen::MatrixXd(lp.HessianInternal()));
    // Parameters are theta in SPEC order; internal coordinates are the problem's.
    EXPECT_EQ(CoefficientsModel().ToInternal(d.truth), Eigen::VectorXd(CalibrationProblem::ToInternal(d.truth)));
    EXPECT_EQ(CoefficientsModel().Parameters()[27].name, "b21_x");
    EXPECT_EQ(CoefficientsModel().Parameters()[1].name, "k21_xy");
  }
}

TEST(PhysicalModel, MapIsSeedEquation14AtTheTruth) {
  const Vehicle v = Lv2013Vehicle();
  const Eigen::VectorXd p = PhysicalModel().TrueParameters(v);
  EXPECT_EQ(p[0], 0.5);       // K1_xx
  EXPECT_EQ(p[24], 4000.0);   // B1h_x
  const Theta theta = PhysicalModel().ImpliedTheta(p);
  EXPECT_LE((theta - TrueCoefficients(v).ToTheta()).cwiseAbs().maxCoeff(), 1e-12 * 4000);
}

TEST(PhysicalModel, JacobiansMatchFiniteDifferences) {
  const auto& d = ModelsData();
  const Eigen::VectorXd p0 = PhysicalModel().TrueParameters(d.scenario.vehicle);
  // Map: d theta / d p against central differences (physical units).
  Matrix36 jac;
  PhysicalModelImpl::Map(p0, &jac);
  for (int k = 0; k < 36; ++k) {
    const double h = k < 24 ? 1e-6 : 1e-3;
    Eigen::VectorXd pp = p0, pm = p0;
    pp[k] += h, pm[k] -= h;
    const Theta num = (PhysicalModelImpl::Map(pp, nullptr) - PhysicalModelImpl::Map(pm, nullptr)) / (2 * h);
    EXPECT_LE((num - jac.col(k)).norm(), 1e-6 * (1 + jac.col(k).norm())) << PhysicalModel().Parameters()[k].name;
  }
  // Residuals: analytic J against central differences, both modes, two points.
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const ModelProblem mp(PhysicalModel(), d.rec, d.grad, mode);
    for (const Eigen::VectorXd& x : {PhysicalModel().ToInternal(p0), Eigen::VectorXd(Eigen::VectorXd::Zero(36))}) {
      const int n = mp.residuals_per_sample();
      Eigen::VectorXd r(n);
      RowMatrix j(n, 36);
      mp.SampleResiduals(5, x.data(), r.data(), j.data());
      const RowMatrix num = NumericJacobian(mp, 5, x, 1e-3);
      EXPECT_LE((num - j).norm(), 1e-6 * j.norm()) << ToString(mode);
      // Gradient of the statistics form against the per-sample sum.
      Eigen::VectorXd g(36);
      const double f = mp.ObjectiveAndGradient(x.data(), g.data());
      EXPECT_NEAR(f, mp.ObjectiveBySamples(x.data()), 1e-9 * mp.ZeroObjective());
      for (int k = 0; k < 36; k += 7) {
        Eigen::VectorXd xp = x, xm = x;
        xp[k] += 1e-3, xm[k] -= 1e-3;
        EXPECT_NEAR((mp.Objective(xp.data()) - mp.Objective(xm.data())) / 2e-3, g[k],
                    1e-6 * g.norm() + 1e-9 * mp.ZeroObjective());
      }
    }
  }
}

// The rank of the physical parameters and what is confounded (physical_model.hpp).
// Directions are in internal coordinates (K / 1e-3, B^h / 10 nT).
Eigen::VectorXd Direction(const std::vector<std::pair<int, double>>& entries) {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(36);
  for (const auto& [i, value] : entries) v[i] = value;
  return v.normalized();
}

// |P v| / |v|: how much of v the data identify (0: unobservable).
double Seen(const ModelIdentifiability& id, const Eigen::VectorXd& v) { return (id.projector * v).norm() / v.norm(); }

TEST(PhysicalModel, WhatEachModeIdentifies) {
  const auto& d = ModelsData();
  const Vehicle& veh = d.scenario.vehicle;
  const Eigen::VectorXd x = PhysicalModel().ToInternal(PhysicalModel().TrueParameters(veh));
  const Coefficients k = TrueCoefficients(veh);
  // B_1^h shifted by e_c and each B_i^h by (I + k_i1) e_c: b_i1 unchanged exactly.
  std::vector<Eigen::VectorXd> b_common;
  for (int c = 0; c < 3; ++c) {
    std::vector<std::pair<int, double>> e = {{24 + c, 1.0}};
    for (int i = 1; i < 4; ++i) {
      const Vec3 w = (Mat3::Identity() + k.k.block<3, 3>(0, 3 * (i - 1))) * Vec3::Unit(c);
      for (int r = 0; r < 3; ++r) e.push_back({24 + 3 * i + r, w[r]});
    }
    b_common.push_back(Direction(e));
  }
  // Every K_i shifted by the same multiple of I + K_1 (the diagonal entries xx, yy, zz).
  std::vector<std::pair<int, double>> kc;
  for (int i = 0; i < 4; ++i)
    for (int s : {0, 3, 5}) kc.push_back({6 * i + s, 1.0 + veh.K[0](s == 0 ? 0 : s == 3 ? 1 : 2, s == 0 ? 0 : s == 3 ? 1 : 2)});
  const Eigen::VectorXd k_common = Direction(kc);
  // K_1 alone (its xy entry): seen only through W, weighted by K_i - K_1 ~ 1e-3.
  const Eigen::VectorXd k1_alone = Direction({{1, 1.0}});
  // A difference K_2 - K_1 (K_2's xy entry): seen directly through k_21.
  const Eigen::VectorXd k2_alone = Direction({{6 + 1, 1.0}});
  {
    const ModelProblem mp(PhysicalModel(), d.rec, d.grad, Mode::kReference);
    const ModelIdentifiability id = AnalyzeModelIdentifiability(mp, x, 1e-7);
    for (double sv : id.singular_values) std::printf("%.3e ", sv / id.singular_values[0]);
    std::printf("\n");
    // Measured at the lv2013 truth: 27 singular values within [0.1, 1] of the largest,
    // 5 in [2e-5, 2e-4] (K_1 through W), 1 at ~1e-8 (the common K shift) and 3 zero
    // (the common B^h shift): rank 32 at the default tolerance 1e-7, 27 at 1e-3.
    EXPECT_EQ(id.rank, 32);
    EXPECT_EQ(AnalyzeModelIdentifiability(mp, x, 1e-3).rank, 27);
    EXPECT_NEAR(id.singular_values[26] / id.singular_values[0], 0.1, 0.05);
    EXPECT_LT(id.singular_values[27] / id.singular_values[0], 1e-3);
    EXPECT_GT(id.singular_values[31] / id.singular_values[0], 1e-6);
    for (const auto& v : b_common) EXPECT_LE(Seen(id, v), 1e-6);
    EXPECT_LE(Seen(id, k_common), 0.05);  // nearly unobservable (measured 0.017)
    EXPECT_GE(Seen(id, k1_alone), 0.99);   // identifiable, if weakly
    EXPECT_GE(Seen(id, k2_alone), 0.999);
    EXPECT_TRUE(test::Contains(id.unobservable[0], "B1h"));
  }
  {
    const ModelProblem mp(PhysicalModel(), d.rec, d.grad, Mode::kConstraint);
    const ModelIdentifiability id = AnalyzeModelIdentifiability(mp, x, 1e-7);
    for (double sv : id.singular_values) std::printf("%.3e ", sv / id.singular_values[0]);
    std::printf("\n");
    // Measured: 15 singular values within [0.13, 1], one at 9e-6 (through K_1), the
    // rest below 1e-8: rank 16 at 1e-7, 15 at 1e-3.
    EXPECT_EQ(id.rank, 16);
    EXPECT_EQ(AnalyzeModelIdentifiability(mp, x, 1e-3).rank, 15);
    for (const auto& v : b_common) EXPECT_LE(Seen(id, v), 1e-6);
  }
}

TEST(ModelUncertainty, AgreesWithTheClosedFormsOnTheCoefficients) {
  const auto& d = ModelsData();
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const CalibrationProblem lp(d.rec, d.grad, mode);
    const ModelProblem mp(lp);
    const Eigen::VectorXd x = CalibrationProblem::ToInternal(d.truth);
    const Identifiability closed = AnalyzeIdentifiability(lp);
    const ModelIdentifiability generic = AnalyzeModelIdentifiability(mp, x);
    EXPECT_EQ(generic.rank, closed.rank) << ToString(mode);
    ASSERT_EQ(generic.singular_values.size(), closed.singular_values.size());
    for (int i = 0; i < closed.rank; ++i)
      EXPECT_NEAR(generic.singular_values[i], closed.singular_values[i], 1e-8 * closed.singular_values[0]);
    const CramerRao c = CramerRaoBound(lp, 1.0);
    const ModelCramerRao g = ModelCramerRaoBound(mp, x, 1.0);
    EXPECT_LE((g.covariance_internal - Eigen::MatrixXd(c.covariance_internal)).norm(),
              1e-6 * c.covariance_internal.norm())
        << ToString(mode);
    EXPECT_LE((g.covariance - Eigen::MatrixXd(c.covariance_theta)).norm(), 1e-6 * c.covariance_theta.norm());
  }
}

Recording WithTimes(Recording rec, const std::vector<double>& t) {
  rec.has_t = true;
  rec.t_s = t;
  return rec;
}

TEST(EddyModel, RateByCentralDifferencesSplitAtGaps) {
  // B1' linear in t on each segment: the differences are exact.
  Recording rec = ModelsData().rec.Slice(0, 7);
  const std::vector<double> t = {0.0, 0.1, 0.2, 0.3, 5.0, 5.1, 5.2};
  for (std::size_t s = 0; s < 7; ++s)
    for (int c = 0; c < 3; ++c) rec.b_nT[12 * s + c] = (c + 1) * 100.0 * t[s] + (t[s] > 1 ? 7.0 : 0.0);
  const std::vector<Vec3> rate = ReferenceRate(WithTimes(rec, t));
  for (std::size_t s = 0; s < 7; ++s) EXPECT_LE((rate[s] - Vec3(100, 200, 300)).norm(), 1e-9) << s;
  // A quadratic: central differences are exact inside, one-sided ones at the ends.
  for (std::size_t s = 0; s < 7; ++s) rec.b_nT[12 * s] = t[s] * t[s];
  const std::vector<Vec3> q = ReferenceRate(WithTimes(rec, t));
  EXPECT_NEAR(q[1][0], 2 * 0.1, 1e-12);
  EXPECT_NEAR(q[0][0], 0.1, 1e-12);   // (0.01 - 0) / 0.1
  EXPECT_NEAR(q[3][0], 0.5, 1e-12);   // end of segment 1: (0.09 - 0.04) / 0.1
  EXPECT_NEAR(q[4][0], 10.1, 1e-9);   // start of segment 2: (26.01 - 25) / 0.1
}

TEST(EddyModel, RecordingWithoutUsableTimeIsBadInput) {
  Recording rec = ModelsData().rec.Slice(0, 5);
  rec.has_t = false;
  EXPECT_TRUE(test::Contains(test::InputErrorMessage([&] { ReferenceRate(rec); }), "t column"));
  const std::string msg =
      test::InputErrorMessage([&] { ReferenceRate(WithTimes(rec, {0.0, 0.1, 0.1, 0.3, 0.4})); });
  EXPECT_TRUE(test::Contains(msg, "data row 3"));
  EXPECT_TRUE(test::Contains(msg, "does not increase"));
  EXPECT_TRUE(test::Contains(
      test::InputErrorMessage([&] { ModelProblem(EddyModel(), rec, ModelsData().grad, Mode::kReference); }), "t column"));
}

TEST(EddyModel, ResidualsStatisticsAndJacobian) {
  const auto& d = ModelsData();
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const ModelProblem mp(EddyModel(), d.rec, d.grad, mode);
    ASSERT_EQ(mp.dimension(), 63);
    Eigen::VectorXd p = EddyModel().TrueParameters(d.scenario.vehicle);
    for (int i = 36; i < 63; ++i) p[i] = 1e-4 * std::sin(i);
    const Eigen::VectorXd x = mp.ToInternal(p);
    EXPECT_LE((mp.FromInternal(x) - p).norm(), 1e-12 * p.norm());
    EXPECT_NEAR(mp.Objective(x.data()), mp.ObjectiveBySamples(x.data()), 1e-9 * mp.ZeroObjective());
    const int n = mp.residuals_per_sample();
    Eigen::VectorXd r(n);
    RowMatrix j(n, 63);
    mp.SampleResiduals(4, x.data(), r.data(), j.data());
    EXPECT_LE((NumericJacobian(mp, 4, x, 1e-2) - j).norm(), 1e-7 * j.norm());
    // Its compensation equals seed eq. 18 plus the eddy term by hand.
    const Vec3 rate = mp.Rate(4), b1 = mp.linear().B1(4);
    const Mat3 gm = mp.linear().Gm(4);
    const Coefficients c = Coefficients::FromTheta(p.head<36>());
    const Eigen::Matrix<double, 3, 9> e = EddyModelImpl::EddyMatrix(p);
    Mat3 m;
    for (int jj = 0; jj < 3; ++jj)
      m.col(jj) = c.k.block<3, 3>(0, 3 * jj) * b1 + c.b_nT.col(jj) + e.block<3, 3>(0, 3 * jj) * rate;
    EXPECT_LE((EddyModel().Compensate(p, gm, b1, rate, d.grad.a()) - (gm - m * d.grad.a())).norm(), 1e-9);
    // Residual of reference mode = vec(G^ - G_ref).
    if (mode == Mode::kReference) {
      const Mat3 ghat = EddyModel().Compensate(p, gm, b1, rate, d.grad.a());
      for (int i = 0; i < 9; ++i) EXPECT_NEAR(r[i], Flatten(ghat - mp.linear().Gref(4))[i], 1e-9);
    }
  }
}

}  // namespace
}  // namespace gradcomp

namespace gradcomp {
namespace {

// The lv2013 vehicle with eddy currents on sensors 2-4 (E_1 = 0: the model of
// eddy_model.hpp is then exact up to the central differences of dB1'/dt) on a smooth
// maneuver, noise-free: the eddy model recovers the coefficients and e_j.
TEST(EddyModel, RecoversKnownEddyCurrentsFromNoiseFreeSimulation) {
  test::Dataset d;
  d.scenario.positions_m = d.grad.positions_m();
  d.scenario.vehicle = Lv2013Vehicle();
  d.scenario.vehicle.E_s[1] << 2e-4, 1e-4, 0, 0, -1e-4, 5e-5, 0, 0, 3e-4;
  d.scenario.vehicle.E_s[2] << -1e-4, 0, 2e-4, 1e-4, 1e-4, 0, 0, -2e-4, 0;
  d.scenario.vehicle.E_s[3] << 0, 3e-4, 0, 0, 2e-4, -1e-4, 1e-4, 0, -2e-4;
  d.scenario.background = EarthField::Constant(50000.0, 60.0, -5.0);
  d.scenario.trajectory.kind = TrajectoryKind::kSmooth;
  d.scenario.trajectory.roll_amplitude_deg = 30;
  d.scenario.trajectory.pitch_amplitude_deg = 30;
  d.scenario.trajectory.yaw_amplitude_deg = 90;
  d.scenario.trajectory.period_s = 10;
  d.scenario.trajectory.Validate("trajectory.");
  d.rec = ToRecording(Simulate(d.scenario, 400, 5), "eddy");
  const Eigen::VectorXd truth = EddyModel().TrueParameters(d.scenario.vehicle);
  for (Mode mode : {Mode::kReference}) {
    const ModelProblem mp(EddyModel(), d.rec, d.grad, mode);
    const GenericLlsResult s = SolveModelLeastSquares(mp, 1e-7, 1);
    EXPECT_EQ(s.rank, 63);
    const Eigen::VectorXd p = mp.FromInternal(s.x);
    const double e_err = (p.tail<27>() - truth.tail<27>()).norm() / truth.tail<27>().norm();
    const double k_err = (p.head<27>() - truth.head<27>()).norm() / truth.head<27>().norm();
    std::printf("eddy recovery: |e - e*| / |e*| = %.3g, |k - k*| / |k*| = %.3g\n", e_err, k_err);
    EXPECT_LE(e_err, 1e-2);
    EXPECT_LE(k_err, 1e-4);
    // Without the eddy term the coefficients model absorbs it badly.
    const CalibrationProblem lp(d.rec, d.grad, mode);
    const LlsSolution c = SolveLeastSquaresMinNorm(lp);
    const Theta theta = CalibrationProblem::FromInternal(c.x);
    EXPECT_GT((theta.head<27>() - truth.head<27>()).norm() / truth.head<27>().norm(), 10 * k_err);
  }
}

TEST(EddyModel, SimulatorRejectsEddyCurrentsOnANonSmoothTrajectory) {
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(1.0).positions_m();
  sc.vehicle = Lv2013Vehicle();
  sc.vehicle.E_s[1](0, 0) = 1e-4;
  EXPECT_TRUE(test::Contains(test::InputErrorMessage([&] { Simulate(sc, 10, 1); }), "smooth"));
  TrajectoryConfig t;
  t.kind = TrajectoryKind::kSmooth;
  t.period_s = 1.0;
  EXPECT_TRUE(test::Contains(test::InputErrorMessage([&] { t.Validate("trajectory."); }), "max_rate_deg_s"));
}

}  // namespace
}  // namespace gradcomp
