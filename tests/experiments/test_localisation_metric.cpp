// The localisation metric of a trial: median target position error before and after
// compensation, on simulated test samples whose truth is known.
#include <gtest/gtest.h>

#include <cmath>

#include "experiments/run/localisation_metric.hpp"
#include "model/gradiometer.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

Scenario MakeScenario(bool interference, const Vec3& target_m) {
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(0.5).positions_m();
  if (interference) {
    sc.vehicle = Lv2013Vehicle();
  } else {
    for (int i = 0; i < 4; ++i) sc.vehicle.K[i].setZero(), sc.vehicle.Bh_nT[i].setZero();
  }
  sc.background = EarthField{50000, 60, -5};
  sc.targets = {Dipole{target_m, Vec3(2e4, 1e4, 3e4)}};
  sc.trajectory.kind = TrajectoryKind::kRandomAttitude;
  sc.trajectory.spread_m = 2.0;
  return sc;
}

TEST(LocalisationMetric, TrueCoefficientsLocateWhatTheUncompensatedTensorCannot) {
  const Scenario sc = MakeScenario(true, Vec3(10.0, -12.0, 18.0));
  const auto test = Simulate(sc, 40, 9);
  const LocalisationMetrics m = EvaluateLocalisation(test, sc, TrueCoefficients(sc.vehicle));
  EXPECT_EQ(m.windows, 4u);
  EXPECT_LT(m.after_m, 1e-3);  // noise-free, the differences are exactly compensated
  EXPECT_GT(m.before_m, 1.0);
  EXPECT_DOUBLE_EQ(m.located_after, 1.0);
  // No compensation (zero coefficients): after is before.
  const LocalisationMetrics z = EvaluateLocalisation(test, sc, Coefficients{});
  EXPECT_EQ(z.after_m, z.before_m);
}

TEST(LocalisationMetric, ClosedFormPerSampleCarriesTheFiniteBaselineError) {
  const Scenario sc = MakeScenario(false, Vec3(4.0, -4.0, 5.0));  // 7.5 m
  const auto test = Simulate(sc, 30, 10);
  LocalisationMetricOptions o;
  o.window = 1;
  const LocalisationMetrics m = EvaluateLocalisation(test, sc, Coefficients{}, o);
  EXPECT_EQ(m.windows, 30u);
  EXPECT_EQ(m.after_m, m.before_m);
  EXPECT_LT(m.before_m, 2.0 * 0.5);  // 2 d/r relative, i.e. 2 d
  EXPECT_GT(m.before_m, 0.01);
}

TEST(LocalisationMetric, NoTargetIsNaNAndBadOptionsThrow) {
  Scenario sc = MakeScenario(false, Vec3(0, 0, 10));
  sc.targets.clear();
  const LocalisationMetrics m = EvaluateLocalisation(Simulate(sc, 5, 1), sc, Coefficients{});
  EXPECT_TRUE(std::isnan(m.before_m) && std::isnan(m.after_m));
  LocalisationMetricOptions o;
  o.window = 0;
  EXPECT_THROW(o.Validate(), InputError);
}

}  // namespace
}  // namespace gradcomp
