// One conformance suite, instantiated for every registered estimator (after manif's
// one-suite-every-type idea): reference mode, noise-free, random attitudes, 50
// samples, a wide box containing the truth, default options apart from bounds and
// seed. The truth is known, so each estimator is checked against it, not against
// itself.
#include <gtest/gtest.h>

#include "estimators/registry.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

enum class Expect { kExact, kLocal, kGlobal, kGa, kImproves };

Expect ExpectationOf(const std::string& name) {
  if (name == "lls" || name == "ceres" || name == "ipopt") return Expect::kExact;
  if (name == "nlopt:LN_BOBYQA" || name == "nlopt:LD_LBFGS" || name == "nlopt:LD_SLSQP") return Expect::kLocal;
  if (name == "cmaes" || name == "nlopt:GN_ESCH" || name == "nlopt:GN_ISRES" || name == "nlopt:GN_CRS2_LM")
    return Expect::kGlobal;
  if (name == "ga") return Expect::kGa;
  return Expect::kImproves;  // other NLopt algorithms: no accuracy promise, but sane
}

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
  switch (ExpectationOf(GetParam())) {
    case Expect::kExact: EXPECT_LE(rel, 1e-8); break;
    case Expect::kLocal: EXPECT_LE(rel, 1e-6); break;
    case Expect::kGlobal: EXPECT_LE(f_ratio, 1e-3); break;
    case Expect::kGa: EXPECT_LE(f_ratio, 0.1); break;
    case Expect::kImproves: EXPECT_LE(f_ratio, 1.0); break;
  }
}

TEST_P(Conformance, SameSeedGivesIdenticalSummary) {
  const auto& d = Data();
  const CalibrationProblem p(d.rec, d.grad, Mode::kReference);
  const auto est = DefaultRegistry().Create(GetParam());
  EstimatorOptions o = WideOptions(99);
  if (est->Info().stochastic) o.max_evaluations = 0;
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
