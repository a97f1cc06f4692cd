// The box an estimator that needs one gets when given none: scaled to the problem for
// the affine models with a factor of their rows, and a solution that ends on it said
// as such (status at_bound, usable, with the parameters named), never "converged".
#include <gtest/gtest.h>

#include <string>

#include "estimators/estimator.hpp"
#include "estimators/registry.hpp"
#include "estimators/tolles_lawson_model.hpp"
#include "fixtures.hpp"
#include "tl_fixture.hpp"

namespace gradcomp {
namespace {

bool Has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The seed's coefficients with a hard iron beyond the default box (|b| <= 200 nT):
// sensor 3's permanent field 500 nT above sensor 1's, so that b31_x is about 500 nT
// and the optimum inside the box lies on its face.
TEST(DefaultBox, ASolutionOnTheDefaultBoxIsAtBoundAndNamesTheParameter) {
  test::Dataset d;
  d.scenario.positions_m = d.grad.positions_m();
  d.scenario.vehicle = Lv2013Vehicle();
  d.scenario.vehicle.Bh_nT[2] += Vec3(500.0, 0.0, 0.0);
  d.scenario.background = EarthField::Constant(50000.0, 60.0, -5.0);
  d.scenario.trajectory.spread_m = 4.0;
  d.rec = ToRecording(Simulate(d.scenario, 200, 3), "box");
  const CalibrationProblem problem(d.rec, d.grad, Mode::kReference);
  EstimatorOptions o;
  o.seed = 5;
  o.bounds = Bounds::None();  // as calibrate's default: no bounds given
  // The truth is outside the box: lls (no bounds) finds it, a box-bound estimator
  // cannot, and says so.
  const EstimatorSummary lls = DefaultRegistry().Create("lls")->Solve(problem, o);
  ASSERT_EQ(lls.status, SolveStatus::kConverged);
  EXPECT_GT(Coefficients::FromTheta(lls.theta).b_nT(0, 1), 400.0);  // b31_x
  const EstimatorSummary cmaes = DefaultRegistry().Create("cmaes")->Solve(problem, o);
  EXPECT_EQ(cmaes.status, SolveStatus::kAtBound) << cmaes.message;
  EXPECT_TRUE(cmaes.IsUsable());
  EXPECT_TRUE(Has(cmaes.message, "default box's bound")) << cmaes.message;
  EXPECT_TRUE(Has(cmaes.message, "b31_x")) << cmaes.message;
  EXPECT_NEAR(Coefficients::FromTheta(cmaes.theta).b_nT(0, 1), 200.0, 0.4);
  // Inside a box the user gives that holds the truth, the same estimator reaches it (a
  // box the user chose is never "at_bound": that status is the default box's).
  EstimatorOptions wide = o;
  wide.bounds.lower.setConstant(-1.0), wide.bounds.upper.setConstant(1.0);
  for (int i = 27; i < 36; ++i) wide.bounds.lower[i] = -1000.0, wide.bounds.upper[i] = 1000.0;
  const EstimatorSummary inside = DefaultRegistry().Create("cmaes")->Solve(problem, wide);
  EXPECT_TRUE(inside.IsUsable()) << inside.message;
  EXPECT_NEAR(Coefficients::FromTheta(inside.theta).b_nT(0, 1), Coefficients::FromTheta(lls.theta).b_nT(0, 1), 5.0);
  EXPECT_FALSE(Has(inside.message, "default box's bound")) << inside.message;
}

// Tolles-Lawson with a permanent term far beyond the model's default box (+-1000 nT):
// the box grows to hold 4 times the least-squares estimate, the message says so, and
// a global estimator reaches the least-squares optimum inside it.
TEST(DefaultBox, IsScaledToTheLeastSquaresEstimateOfAnAffineModel) {
  test::TlDataset d = test::MakeTlDataset(600);
  // A permanent term of 6000 nT along x: f gains 6000 cos(x-direction).
  const auto model = TollesLawsonModel().Configure([] {
    Settings s;
    s.Set("terms", test::kTlTerms);
    return s;
  }());
  {
    const ModelProblem p0(*model, d.rec);
    Eigen::VectorXd shift = Eigen::VectorXd::Zero(model->Dimension());
    shift[0] = 6000.0;
    const Eigen::VectorXd extra = model->ScalarInterference(shift, d.rec);
    for (std::size_t s = 0; s < d.rec.rows; ++s) d.rec.f_nT[s] += extra[static_cast<Eigen::Index>(s)];
  }
  const ModelProblem p(*model, d.rec);
  std::string note;
  const ParameterBounds box = ProblemScaledBox(p, &note);
  EXPECT_TRUE(Has(note, "widened on 1 of 16")) << note;
  EXPECT_GE(box.upper[0], 4 * 6000.0 * 0.99);
  EXPECT_EQ(box.upper[1], model->DefaultBox().upper[1]);  // the others stay
  EstimatorOptions o;
  o.seed = 9;
  o.bounds = Bounds::None();
  const EstimatorSummary lls = DefaultRegistry().Create("lls")->Solve(p, o);
  const EstimatorSummary cmaes = DefaultRegistry().Create("cmaes")->Solve(p, o);
  ASSERT_TRUE(cmaes.IsUsable()) << cmaes.message;
  EXPECT_NE(cmaes.status, SolveStatus::kAtBound) << cmaes.message;
  EXPECT_TRUE(Has(cmaes.message, "default box widened")) << cmaes.message;
  EXPECT_NEAR(cmaes.parameters[0], lls.parameters[0], 1.0) << cmaes.message;
  // At the optimum to 1e-12 of F(0) (noise-free rows: the optimum is 0 nT^2, F(0) about 2e10).
  EXPECT_LE(cmaes.objective - lls.objective, 1e-12 * p.ZeroObjective()) << cmaes.message;
}

}  // namespace
}  // namespace gradcomp
