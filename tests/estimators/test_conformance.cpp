// One conformance suite, instantiated for every registered estimator (after manif's
// one-suite-every-type idea): reference mode, noise-free, random attitudes, 50
// samples, a wide box containing the truth, default options apart from bounds and
// seed. The truth is known, so each estimator is checked against it, not against
// itself.
#include <gtest/gtest.h>

#include <cstdio>

#include "estimators/registry.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

const test::Dataset& Data() {
  static const test::Dataset d = test::MakeDataset(50, 2013);
  return d;
}

EstimatorOptions WideOptions(std::uint64_t seed = 7) {
  EstimatorOptions o;
  o.bounds = Bounds::WideBox();  // |k| <= 0.05, |b| <= 200 nT: contains the lv2013 truth
  o.seed = seed;
  return o;
}

class Conformance : public ::testing::TestWithParam<std::string> {};

TEST_P(Conformance, ReferenceModeNoiseFreeRecoversTruth) {
  const auto& d = Data();
  ASSERT_TRUE(Bounds::WideBox().Contains(d.truth));
  const CalibrationProblem p(d.rec, d.grad, Mode::kReference);
  const auto est = DefaultRegistry().Create(GetParam());
  const EstimatorSummary s = est->Solve(p, WideOptions());
  SCOPED_TRACE(s.BriefReport());
  ASSERT_TRUE(s.theta.allFinite());
  EXPECT_NE(s.status, SolveStatus::kFailed);
  EXPECT_NE(s.status, SolveStatus::kNumericalFailure);
  EXPECT_GE(s.solve_time_s, 0.0);
  EXPECT_NEAR(s.objective, p.Objective(s.theta), 1e-9 * p.ZeroObjective());
  const Vector36 x = CalibrationProblem::ToInternal(d.truth);
  const double rel = (CalibrationProblem::ToInternal(s.theta) - x).norm() / x.norm();
  const double f_ratio = s.objective / p.ZeroObjective();
  // What the estimator's registration promises (EstimatorInfo::accuracy).
  const EstimatorInfo& info = est->Info();
  switch (info.accuracy) {
    case Accuracy::kExact: EXPECT_LE(rel, 1e-8); break;
    case Accuracy::kLocalOptimum: EXPECT_LE(rel, 1e-6); break;
    case Accuracy::kGlobalWithinBudget: EXPECT_LE(f_ratio, info.objective_ratio); break;
    case Accuracy::kBestEffort: EXPECT_LE(f_ratio, 1.0); break;
  }
}

// A harder problem for the same promises (issue 14): a skewed array, a target 8 m
// away, sigma = 1 nT, the wide box. With noise the optimum F* is not zero: the
// promise of the global class is on the excess, (F - F*) <= ratio (F(0) - F*), and the
// exact and local classes must land on the least-squares optimum (lls, the closed
// form; the truth lies inside the box and so does the optimum).
const test::Dataset& HardData() {
  static const test::Dataset d = [] {
    test::Dataset h;
    h.grad = Gradiometer::FromPositions(
        {Vec3(0, 0, 0), Vec3(1.2, 0.1, -0.1), Vec3(0.2, 0.8, 0.3), Vec3(-0.1, 0.3, 1.1)});
    h.scenario.positions_m = h.grad.positions_m();
    h.scenario.vehicle = Lv2013Vehicle();
    h.scenario.background = EarthField::Constant(50000.0, 60.0, -5.0);
    h.scenario.targets.push_back(Dipole{Vec3(3, -2, 7), Vec3(2e4, 1e4, 5e4)});
    h.scenario.trajectory.spread_m = 2.0;
    h.scenario.noise.sigma_nT = 1.0;
    h.rec = ToRecording(Simulate(h.scenario, 50, 31), "hard");
    h.truth = TrueCoefficients(h.scenario.vehicle).ToTheta();
    return h;
  }();
  return d;
}

TEST_P(Conformance, ClassHoldsOnASkewedArrayWithANearTargetAndNoise) {
  const auto& d = HardData();
  ASSERT_TRUE(Bounds::WideBox().Contains(d.truth));
  const CalibrationProblem p(d.rec, d.grad, Mode::kReference);
  const auto lls = DefaultRegistry().Create("lls")->Solve(p, WideOptions());
  ASSERT_TRUE(Bounds::WideBox().Contains(lls.theta));
  const double f_star = lls.objective, f0 = p.ZeroObjective();
  const auto est = DefaultRegistry().Create(GetParam());
  const EstimatorInfo& info = est->Info();
  // Best effort promises only F <= F(0), which the test above checks; the slow ones
  // (COBYLA, NEWUOA_BOUND, MLSL: seconds each) are not run twice.
  if (info.accuracy == Accuracy::kBestEffort) GTEST_SKIP() << "best effort: F <= F(0) checked above";
  const EstimatorSummary s = est->Solve(p, WideOptions());
  SCOPED_TRACE(s.BriefReport());
  ASSERT_TRUE(s.theta.allFinite());
  if (info.uses_bounds) {
    EXPECT_TRUE(Bounds::WideBox().Contains(s.theta));
  }
  const double excess = (s.objective - f_star) / (f0 - f_star);
  const Vector36 x = CalibrationProblem::ToInternal(lls.theta);
  const double rel = (CalibrationProblem::ToInternal(s.theta) - x).norm() / x.norm();
  std::printf("%s: (F - F*) / (F(0) - F*) = %.3g, distance to the optimum %.3g\n", GetParam().c_str(), excess, rel);
  switch (info.accuracy) {
    case Accuracy::kExact: EXPECT_LE(rel, 1e-8); break;
    case Accuracy::kLocalOptimum: EXPECT_LE(rel, 1e-6); break;
    case Accuracy::kGlobalWithinBudget: EXPECT_LE(excess, info.objective_ratio); break;
    case Accuracy::kBestEffort: break;
  }
}

TEST_P(Conformance, SameSeedGivesIdenticalSummary) {
  const auto& d = Data();
  const CalibrationProblem p(d.rec, d.grad, Mode::kReference);
  const auto est = DefaultRegistry().Create(GetParam());
  EstimatorOptions o = WideOptions(99);
  // Identity needs no convergence: a budget of 2000 evaluations (not the default, which
  // runs the slow global algorithms for seconds) still takes every estimator through
  // its seeded start, its iterations and its stopping test.
  o.max_evaluations = 2000;
  const EstimatorSummary a = est->Solve(p, o);
  const EstimatorSummary b = DefaultRegistry().Create(GetParam())->Solve(p, o);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.theta, b.theta);  // bit-identical
  EXPECT_EQ(a.objective, b.objective);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.evaluations, b.evaluations);
  EXPECT_EQ(a.message, b.message);
}

TEST_P(Conformance, InvalidOptionsAreRejected) {
  const auto& d = Data();
  const CalibrationProblem p(d.rec, d.grad, Mode::kReference);
  const auto est = DefaultRegistry().Create(GetParam());
  EstimatorOptions o = WideOptions();
  o.time_budget_s = -1.0;
  std::string err;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_TRUE(test::Contains(err, "time_budget_s"));
  EXPECT_TRUE(test::Contains(test::InputErrorMessage([&] { est->Solve(p, o); }), "time_budget_s"));
  o = WideOptions();
  o.bounds.lower[3] = 1.0;
  o.bounds.upper[3] = -1.0;
  EXPECT_TRUE(test::Contains(test::InputErrorMessage([&] { est->Solve(p, o); }), "theta[3]"));
  o = WideOptions();
  o.settings.Set("no_such_setting", "1");
  EXPECT_TRUE(test::Contains(test::InputErrorMessage([&] { est->Solve(p, o); }), "no_such_setting"));
}

std::vector<std::string> AllNames() {
  std::vector<std::string> names;
  for (const auto& info : DefaultRegistry().List()) names.push_back(info.name);
  return names;
}

INSTANTIATE_TEST_SUITE_P(EveryEstimator, Conformance, ::testing::ValuesIn(AllNames()), [](const auto& tp) {
  std::string n = tp.param;
  for (char& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
});

TEST(ConformanceRegistry, ListsTheSpecNames) {
  const auto names = AllNames();
  for (const char* n : {"lls", "ga", "ceres", "ipopt", "cmaes", "nlopt:GN_ESCH", "nlopt:GN_ISRES",
                        "nlopt:GN_CRS2_LM", "nlopt:LN_BOBYQA", "nlopt:LD_LBFGS", "nlopt:LD_SLSQP"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  const std::string msg = test::InputErrorMessage([] { DefaultRegistry().Create("simplex"); });
  EXPECT_TRUE(test::Contains(msg, "lls"));
  EXPECT_TRUE(test::Contains(msg, "nlopt:"));
  EXPECT_TRUE(test::Contains(test::InputErrorMessage([] { DefaultRegistry().Create("nlopt:NO_SUCH"); }),
                             "NO_SUCH"));
}

TEST(ConformanceGa, FinerGenesAndMoreGenerationsReachTheThousandth) {
  // The seed's 10-bit genes quantise each unknown to 1/1023 of its range; with finer
  // genes and more generations the same algorithm gets much closer.
  const auto& d = Data();
  const CalibrationProblem p(d.rec, d.grad, Mode::kReference);
  EstimatorOptions o = WideOptions(3);
  o.settings.Set("gene_bits", "24");
  o.settings.Set("generations", "30000");
  const EstimatorSummary s = DefaultRegistry().Create("ga")->Solve(p, o);
  SCOPED_TRACE(s.BriefReport());
  EXPECT_LE(s.objective, 1e-3 * p.ZeroObjective());
}

}  // namespace
}  // namespace gradcomp
