// The per-baseline coefficients as a model (estimators/array_model.hpp): the truth
// derived on paper recovered exactly by lls where the mode identifies everything, lls on
// the model's rows equal to the identifiability code's own GLS, the rank of each mode
// for each preset as derived, the constraint rows blind to every source-free linear
// field and only to those, and what cannot be fitted refused.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "estimators/array_model.hpp"
#include "estimators/registry.hpp"
#include "model/array_simulator.hpp"
#include "model/rng.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::RelErr;

ArrayScenario HullScenario(const ArrayGeometry& g, double sigma_nT, bool target) {
  ArrayScenario sc;
  sc.positions_m = PlaceArray(g, Vec3::Zero());
  sc.vehicle.sources = {{Vec3(-2.5, 0.2, 0.3), 0.3, Vec3(0.6, 0.2, -0.3)}, {Vec3(2.2, -0.3, 0.2), 0.25, Vec3::Zero()}};
  if (target) sc.targets = {Dipole{Vec3(0, 0, 20), Vec3(2e4, 1e4, 5e4)}};
  sc.trajectory.spread_m = 2.0;
  sc.sigma_nT = sigma_nT;
  return sc;
}

EstimatorSummary SolveLls(const ModelProblem& p) {
  EstimatorOptions o;
  o.bounds = Bounds::None();  // the per-baseline coefficients take no bound preset
  return DefaultRegistry().Create("lls")->Solve(p, o);
}

TEST(ArrayModel, ReferenceModeRecoversTheDerivedCoefficientsExactly) {
  // No target: a uniform field, gref_* zero and the model exact; noise-free, so lls must
  // return TrueArrayCoefficients (k_i1 = (K_i - K_1)(I + K_1)^-1, ...) to rounding.
  for (const ArrayGeometry& g : {test::PresetArray(ArrayLayout::kCube), test::PresetArray(ArrayLayout::kCross, true),
                                 test::PresetArray(ArrayLayout::kAxial)}) {
    const ArrayScenario sc = HullScenario(g, 0.0, false);
    const Recording rec = ToArrayRecording(SimulateArray(sc, 80, 2), g, "uniform");
    const ArrayCoefficientsModel model(g, Mode::kReference);
    const ModelProblem p(model, rec);
    const EstimatorSummary s = SolveLls(p);
    const Eigen::VectorXd truth = TrueArrayCoefficients(sc.vehicle, sc.positions_m);
    EXPECT_EQ(s.rank, 12 * (g.sensors() - 1)) << g.layout_name();
    EXPECT_LT(RelErr(s.parameters, truth), 1e-8) << g.layout_name();
  }
}

TEST(ArrayModel, LlsOnTheRowsIsTheIdentifiabilityCodesGls) {
  // SolveArrayGls builds its own weighted normal equations in another layout; the
  // model whitens its rows instead. Both are the minimum-norm GLS estimate.
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const ArrayGeometry g = test::PresetArray(ArrayLayout::kCross, true);
    const ArrayScenario sc = HullScenario(g, 1.0, true);
    const std::vector<ArraySample> samples = SimulateArray(sc, 200, 4);
    const Recording rec = ToArrayRecording(samples, g, "noisy");
    const ArrayCoefficientsModel model(g, mode);
    const EstimatorSummary s = SolveLls(ModelProblem(model, rec));
    std::vector<Vec3> b1;
    std::vector<Eigen::VectorXd> d;
    for (std::size_t k = 0; k < samples.size(); ++k) {
      b1.push_back(samples[k].b_nT[0]);
      Eigen::VectorXd dk = g.Differences(samples[k].b_nT);
      if (mode == Mode::kReference) {
        const Mat3 gref = rec.Gref(k);
        for (int j = 0; j < 3; ++j) dk.segment(4 * j, 4) -= g.BaselineMatrix() * gref.row(j).transpose();
      }
      d.push_back(dk);
    }
    const Eigen::VectorXd gls = ArrayThetaFromInternal(5, SolveArrayGls(g, mode, b1, d));
    EXPECT_LT(RelErr(s.parameters, gls), 1e-6) << ToString(mode);
  }
}

TEST(ArrayModel, RankOfEachModeForEachPresetAsDerived) {
  // Constraint: 3 (N - 1 - k) redundancy + (3 k - rank H) symmetry/trace equations per
  // sample, times rank Phi = 4 (docs/identifiability.md); reference: all 12 (N - 1).
  struct Case {
    ArrayGeometry g;
    int constraint_rank;
  };
  const Case cases[] = {{test::PresetArray(ArrayLayout::kTrirectangular), (0 + 4) * 4},
                        {test::PresetArray(ArrayLayout::kCross), (3 + 1) * 4},
                        {test::PresetArray(ArrayLayout::kCross, true), (6 + 1) * 4},
                        {test::PresetArray(ArrayLayout::kCube), (12 + 4) * 4}};
  for (const Case& c : cases) {
    const Recording rec = ToArrayRecording(SimulateArray(HullScenario(c.g, 1.0, true), 60, 9), c.g, "r");
    const ArrayCoefficientsModel constraint(c.g, Mode::kConstraint), reference(c.g, Mode::kReference);
    EXPECT_EQ(SolveLls(ModelProblem(constraint, rec)).rank, c.constraint_rank) << c.g.layout_name();
    EXPECT_EQ(SolveLls(ModelProblem(reference, rec)).rank, 12 * (c.g.sensors() - 1)) << c.g.layout_name();
  }
}

TEST(ArrayModel, ConstraintRowsAreBlindToSourceFreeLinearFieldsOnly) {
  // Readings B_i = B0 + G p_i: with G symmetric and traceless the constraint rows'
  // targets vanish (to rounding); a curl (antisymmetric G) does not, for a volume array.
  const ArrayGeometry g = test::PresetArray(ArrayLayout::kCube);
  Rng rng(21);
  Mat3 a;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) a(r, c) = rng.Normal() * 40.0;
  Mat3 sym = 0.5 * (a + a.transpose());
  sym -= sym.trace() / 3.0 * Mat3::Identity();
  const Mat3 curl = 0.5 * (a - a.transpose());
  const auto rows_for = [&](const Mat3& grad) {
    Recording rec;
    rec.source = "linear";
    rec.rows = 5;
    rec.sensors = 8;
    for (std::size_t s = 0; s < rec.rows; ++s) {
      const Vec3 b0 = 5e4 * test::RandomUnit(rng);
      for (const Vec3& p : g.positions_m()) {
        const Vec3 b = b0 + grad * p;
        rec.b_nT.insert(rec.b_nT.end(), {b[0], b[1], b[2]});
      }
    }
    return ArrayCoefficientsModel(g, Mode::kConstraint).BuildRows(rec, 0, rec.rows);
  };
  EXPECT_LT(rows_for(sym).y.norm(), 1e-9 * sym.norm());
  EXPECT_GT(rows_for(curl).y.norm(), 0.1 * curl.norm());
}

TEST(ArrayModel, ConstraintModeSeesExactlyWhatTheFittedTensorDiscards) {
  // Any interference m splits as H a + Omega L^T c. The GLS fit of the symmetric
  // traceless tensor annihilates Omega L^T c (H^T Omega^-1 Omega L^T = (L H)^T = 0), the
  // constraint residuals see only c (L H = 0): what the data fix never reaches the
  // fitted tensor, and coefficients the mode cannot tell apart (a null-space direction
  // of the design) move the fitted tensor by their whole interference.
  for (const ArrayGeometry& g : {test::PresetArray(ArrayLayout::kTrirectangular), test::PresetArray(ArrayLayout::kCross),
                                 test::PresetArray(ArrayLayout::kCross, true), test::PresetArray(ArrayLayout::kCube)}) {
    const int n = g.sensors(), m = n - 1, groups = 3 * m;
    const Eigen::MatrixXd l = ArrayResidualMap(g, Mode::kConstraint).l;
    const Eigen::MatrixXd omega = g.StackedDifferenceNoise();
    Rng rng(5);
    Eigen::VectorXd c(l.rows());
    for (Eigen::Index i = 0; i < c.size(); ++i) c[i] = rng.Normal() * 30.0;
    const Eigen::VectorXd seen = omega * l.transpose() * c;
    EXPECT_LT(g.FitTensorFromDifferences(seen).norm(), 1e-12 * seen.norm()) << g.layout_name();

    const ArrayScenario sc = HullScenario(g, 0.0, true);
    const std::vector<ArraySample> samples = SimulateArray(sc, 40, 8);
    const Recording rec = ToArrayRecording(samples, g, "null");
    const ArrayCoefficientsModel model(g, Mode::kConstraint);
    const ModelProblem p(model, rec);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(p.CoreHessian());
    ASSERT_LT(es.eigenvalues()[0], 1e-9 * es.eigenvalues().maxCoeff());  // rank deficient
    const Eigen::VectorXd x_null = es.eigenvectors().col(0);          // internal coordinates
    const Eigen::VectorXd theta_null = p.FromInternal(x_null);
    for (const ArraySample& smp : samples) {
      const Eigen::VectorXd interference = ArrayInterference(n, theta_null, smp.b_nT[0]);
      EXPECT_LT((l * interference).norm(), 1e-9 * interference.norm());  // invisible to the mode
      const Mat3 fit = g.FitTensorFromDifferences(interference);
      Eigen::VectorXd back(groups);  // the fitted tensor's own differences
      for (int j = 0; j < 3; ++j) back.segment(m * j, m) = g.BaselineMatrix() * fit.row(j).transpose();
      EXPECT_LT((back - interference).norm(), 1e-9 * interference.norm()) << g.layout_name();  // all of it reaches G
    }
  }
}

TEST(ArrayModel, WhatCannotBeFittedIsRefused) {
  const ArrayGeometry pair = test::PresetArray(ArrayLayout::kAxial), cube = test::PresetArray(ArrayLayout::kCube);
  const Recording rec = ToArrayRecording(SimulateArray(HullScenario(pair, 0.0, false), 5, 1), pair, "pair.csv");
  // A line's differences obey no symmetry or trace relation: no constraint equations.
  std::string msg = InputErrorMessage([&] { ArrayCoefficientsModel(pair, Mode::kConstraint).BuildRows(rec, 0, 5); });
  EXPECT_TRUE(Contains(msg, "no constraint mode equations")) << msg;
  EXPECT_TRUE(Contains(msg, "cannot see")) << msg;
  msg = InputErrorMessage([&] { ArrayCoefficientsModel(cube, Mode::kReference).BuildRows(rec, 0, 5); });
  EXPECT_TRUE(Contains(msg, "pair.csv: 2 vector sensors, the cube array has 8")) << msg;
  Recording no_ref = rec;
  no_ref.has_gref = false;
  msg = InputErrorMessage([&] { ArrayCoefficientsModel(pair, Mode::kReference).BuildRows(no_ref, 0, 5); });
  EXPECT_TRUE(Contains(msg, "gref_*")) << msg;
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ArrayCoefficientsModel(cube, Mode::kScalar); }), "scalar"));
}

}  // namespace
}  // namespace gradcomp
