// Numerical faults are recorded in the summary, never thrown past Solve().
#include <gtest/gtest.h>

#include <stdexcept>

#include "estimators/registry.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

enum class Fault { kThrow, kNan, kInf };

class FaultyEstimator final : public Estimator {
 public:
  explicit FaultyEstimator(Fault f) : fault_(f) {}
  const EstimatorInfo& Info() const override {
    static const EstimatorInfo i{"faulty", "injects a fault", true, false, false, Accuracy::kBestEffort, 1.0, {}, "gradcomp"};
    return i;
  }

 protected:
  EstimatorSummary DoSolve(const CalibrationProblem&, const EstimatorOptions&, const Bounds&) override {
    if (fault_ == Fault::kThrow) throw std::runtime_error("injected failure");
    EstimatorSummary s;
    s.status = SolveStatus::kConverged;
    s.theta = Theta::Zero();
    s.theta[5] = fault_ == Fault::kNan ? std::numeric_limits<double>::quiet_NaN()
                                       : std::numeric_limits<double>::infinity();
    return s;
  }

 private:
  Fault fault_;
};

TEST(Faults, ThrowNanAndInfAreRecordedWithTheirStatus) {
  const auto d = test::MakeDataset(20, 51);
  const CalibrationProblem p(d.rec, d.grad, Mode::kReference);
  EstimatorSummary s = FaultyEstimator(Fault::kThrow).Solve(p, EstimatorOptions{});
  EXPECT_EQ(s.status, SolveStatus::kFailed);
  EXPECT_TRUE(test::Contains(s.message, "injected failure"));
  EXPECT_GE(s.solve_time_s, 0.0);
  s = FaultyEstimator(Fault::kNan).Solve(p, EstimatorOptions{});
  EXPECT_EQ(s.status, SolveStatus::kNumericalFailure);
  EXPECT_TRUE(std::isnan(s.objective));
  s = FaultyEstimator(Fault::kInf).Solve(p, EstimatorOptions{});
  EXPECT_EQ(s.status, SolveStatus::kNumericalFailure);
}

TEST(Faults, TimeBudgetStopsWithTheBestPointSoFar) {
  const auto d = test::MakeDataset(50, 52);
  const CalibrationProblem p(d.rec, d.grad, Mode::kReference);
  EstimatorOptions o;
  o.bounds = Bounds::WideBox();
  o.time_budget_s = 0.05;
  o.settings.Set("generations", "100000000");
  const EstimatorSummary s = DefaultRegistry().Create("ga")->Solve(p, o);
  EXPECT_EQ(s.status, SolveStatus::kTimeBudget);
  EXPECT_LT(s.solve_time_s, 1.0);
  EXPECT_TRUE(s.theta.allFinite());
  EXPECT_LT(s.objective, p.ZeroObjective());
}

}  // namespace
}  // namespace gradcomp
