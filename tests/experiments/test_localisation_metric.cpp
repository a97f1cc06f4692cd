// The localisation metric of a trial: median target position error before and after
// compensation, on simulated test samples whose truth is known.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "experiments/config/estimator_specs.hpp"
#include "experiments/config/sweep.hpp"
#include "experiments/run/localisation_metric.hpp"
#include "experiments/run/trial.hpp"
#include "experiments/tiny_experiment.hpp"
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
  sc.background = EarthField::Constant(50000, 60, -5);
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

// The position bound: zero without noise, proportional to sigma, and what a Monte
// Carlo of the fit on perfectly compensated readings gives. For a Gaussian error of
// covariance C, |e|^2 / trace C has mean 1 and (3 nearly equal axes) median about
// 0.79 (chi-square with 3 degrees of freedom: median 2.37 / 3). The median over 40
// draws is robust to the odd window whose fit ends in another local minimum (it
// happens: about one in 40 at 3 nT here), and its standard error is about 20 %.
TEST(LocalisationMetric, CrlbIsTheSpreadOfThePerfectlyCompensatedFit) {
  Scenario sc = MakeScenario(true, Vec3(6.0, -8.0, 12.0));
  const auto clean = Simulate(sc, 10, 3);
  LocalisationMetricOptions o;
  EXPECT_EQ(LocalisationCrlb(clean, sc, o), 0.0);
  sc.noise.sigma_nT = 1.0;
  const double one = LocalisationCrlb(Simulate(sc, 10, 3), sc, o);
  sc.noise.sigma_nT = 2.0;
  const double two = LocalisationCrlb(Simulate(sc, 10, 3), sc, o);
  EXPECT_GT(one, 0.0);
  EXPECT_NEAR(two / one, 2.0, 0.02);  // sigma^2 (J^T J)^-1, J nearly the same
  sc.noise.sigma_nT = 3.0;
  const Coefficients truth = TrueCoefficients(sc.vehicle);
  std::vector<double> ratio2;
  for (int d = 0; d < 40; ++d) {
    const auto test = Simulate(sc, 10, 100 + static_cast<std::uint64_t>(d));
    const double bound = LocalisationCrlb(test, sc, o);
    const double err = MedianLocalisationError(test, sc, &truth, o).median_m;  // one window: its error
    ratio2.push_back((err / bound) * (err / bound));
  }
  std::sort(ratio2.begin(), ratio2.end());
  const double median = 0.5 * (ratio2[19] + ratio2[20]);
  EXPECT_GT(median, 0.79 * 0.6);
  EXPECT_LT(median, 0.79 * 1.5);
  o.window = 1;
  EXPECT_TRUE(std::isnan(LocalisationCrlb(clean, sc, o)));  // the closed form is not a fit
}

TEST(LocalisationMetric, NoTargetIsNaNAndBadOptionsThrow) {
  Scenario sc = MakeScenario(false, Vec3(0, 0, 10));
  sc.targets.clear();
  const LocalisationMetrics m = EvaluateLocalisation(Simulate(sc, 5, 1), sc, Coefficients{});
  EXPECT_TRUE(std::isnan(m.before_m) && std::isnan(m.after_m));
  EXPECT_TRUE(std::isnan(LocalisationCrlb(Simulate(sc, 5, 1), sc)));
  LocalisationMetricOptions o;
  o.window = 0;
  EXPECT_THROW(o.Validate(), InputError);
}

// Every trial with a target reports the metric: noise-free, reference mode with lls
// compensates the differences exactly, so the target is found where it is, while the
// uncompensated readings miss it by metres; [localisation] enabled = false leaves NaN.
TEST(LocalisationMetric, TrialRowsCarryIt) {
  const std::string text = std::string(test::kTinyExperiment) + "[estimators]\nnames = [\"lls\"]\n";
  ExperimentConfig cfg = ParseExperiment(toml::parse(text), "tiny.toml");
  cfg.scenario.noise.sigma_nT = 0.0;
  SweepPoint pt;
  pt.config = cfg;
  const TrialOutput out = RunTrial(pt, 0, BuildEstimatorSpecs(cfg), 0);
  ASSERT_EQ(out.rows.size(), 2u);
  for (const TrialRow& r : out.rows) {
    EXPECT_GT(r.loc_before_m, 1.0) << ToString(r.mode);
    EXPECT_EQ(r.loc_crlb_m, 0.0);
    if (r.mode.mode == Mode::kReference) EXPECT_LT(r.loc_after_m, 1e-6);
    else EXPECT_TRUE(std::isfinite(r.loc_after_m));
  }
  pt.config.localisation.enabled = false;
  for (const TrialRow& r : RunTrial(pt, 0, BuildEstimatorSpecs(cfg), 0).rows)
    EXPECT_TRUE(std::isnan(r.loc_before_m) && std::isnan(r.loc_after_m) && std::isnan(r.loc_crlb_m));
}

}  // namespace
}  // namespace gradcomp
