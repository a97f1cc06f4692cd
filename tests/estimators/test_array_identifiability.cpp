// Identifiability and the Cramer-Rao bound of the per-baseline compensation model on
// N-sensor arrays: the ranks derived on paper (docs/identifiability.md, "Arrays beyond the
// tetrahedron"), the trirectangular array against the four-sensor code
// (AnalyzeIdentifiability, CramerRaoBound, ResidualNoiseCovariance), the bound's
// dependence on the geometry as derived, and GLS reaching the bound by Monte Carlo.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "estimators/array_identifiability.hpp"
#include "estimators/coefficients_model.hpp"
#include "estimators/uncertainty.hpp"
#include "model/rng.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::RelErr;

ArrayGeometry Preset(ArrayLayout layout, double d = 1.0, bool centre = false, int sensors = 0) {
  ArrayOptions o;
  o.layout = layout;
  o.baseline_m = d;
  o.centre = centre;
  o.sensors = sensors;
  return ArrayGeometry::Build(o);
}

// A recording whose sensor 1 reads b1 (the other sensors: anything; identifiability and
// the bound depend on B1' alone).
Recording RecordingOf(const std::vector<Vec3>& b1) {
  Recording rec;
  rec.source = "test";
  rec.rows = b1.size();
  rec.b_nT.assign(12 * b1.size(), 0.0);
  for (std::size_t s = 0; s < b1.size(); ++s)
    for (int i = 0; i < 4; ++i)
      for (int c = 0; c < 3; ++c) rec.b_nT[12 * s + 3 * static_cast<std::size_t>(i) + static_cast<std::size_t>(c)] = b1[s][c] + 10.0 * i;
  return rec;
}

struct Derived {
  const char* name;
  ArrayGeometry geometry;
  int redundancy, symmetry_trace;  // constraint equations per sample, on paper
};

TEST(ArrayIdentifiability, RanksOfEachModeForEachPresetAsDerived) {
  // Constraint equations per sample: 3 (N - 1 - k) redundancy + (3 k - rank H) symmetry
  // and trace, rank H = 5 (volume, plane) or 3 (line); reference: 3 (N - 1). Each times
  // rank Phi = 4 for a rich excitation, out of 12 (N - 1) unknowns.
  const std::vector<Derived> presets = {
      {"trirectangular", Preset(ArrayLayout::kTrirectangular), 0, 4},  // 16 / 36, the seed's
      {"cross", Preset(ArrayLayout::kCross), 3, 1},                    // 16 / 36
      {"cross+centre", Preset(ArrayLayout::kCross, 1.0, true), 6, 1},  // 28 / 48
      {"cube", Preset(ArrayLayout::kCube), 12, 4},                     // 64 / 84
      {"axial", Preset(ArrayLayout::kAxial), 0, 0},                    // 0 / 12
      {"line of 5", Preset(ArrayLayout::kLine, 1.0, false, 5), 9, 0},  // 36 / 48
  };
  const std::vector<Vec3> b1 = RandomAttitudeExcitation(40, 19);
  const std::vector<int> constraint_rank = {16, 16, 28, 64, 0, 36}, reference_rank = {36, 36, 48, 84, 12, 48};
  for (std::size_t i = 0; i < presets.size(); ++i) {
    const Derived& p = presets[i];
    const int n = p.geometry.sensors();
    const ArrayModeAnalysis c = AnalyzeArrayMode(p.geometry, Mode::kConstraint, b1, 1.0);
    const ArrayModeAnalysis r = AnalyzeArrayMode(p.geometry, Mode::kReference, b1, 1.0);
    EXPECT_EQ(c.unknowns, 12 * (n - 1)) << p.name;
    EXPECT_EQ(c.rank_phi, 4) << p.name;
    EXPECT_EQ(c.redundancy_equations, p.redundancy) << p.name;
    EXPECT_EQ(c.symmetry_trace_equations, p.symmetry_trace) << p.name;
    EXPECT_EQ(c.equations_per_sample, p.redundancy + p.symmetry_trace) << p.name;
    EXPECT_EQ(c.rank, 4 * (p.redundancy + p.symmetry_trace)) << p.name;
    EXPECT_EQ(c.rank, constraint_rank[i]) << p.name;
    EXPECT_EQ(r.equations_per_sample, 3 * (n - 1)) << p.name;
    EXPECT_EQ(r.rank, reference_rank[i]) << p.name;
    EXPECT_EQ(r.rank, r.unknowns) << p.name;
  }
}

TEST(ArrayIdentifiability, PoorExcitationScalesEveryRankByRankPhi) {
  // Yaw-only turns in a fixed field: B1'_z constant, so [B1'; 1] spans 3 dimensions and
  // every rank is 3 x the equations per sample (the seed's 12 / 27, docs/identifiability.md).
  std::vector<Vec3> b1;
  const Vec3 be(20000, 5000, 43000);
  for (int s = 0; s < 30; ++s) {
    const double psi = 0.3 * s;
    b1.emplace_back(std::cos(psi) * be[0] + std::sin(psi) * be[1], -std::sin(psi) * be[0] + std::cos(psi) * be[1], be[2]);
  }
  const ArrayModeAnalysis t = AnalyzeArrayMode(Preset(ArrayLayout::kTrirectangular), Mode::kConstraint, b1, 1.0);
  EXPECT_EQ(t.rank_phi, 3);
  EXPECT_EQ(t.rank, 12);
  EXPECT_EQ(AnalyzeArrayMode(Preset(ArrayLayout::kTrirectangular), Mode::kReference, b1, 1.0).rank, 27);
  EXPECT_EQ(AnalyzeArrayMode(Preset(ArrayLayout::kCube), Mode::kConstraint, b1, 1.0).rank, 48);
  EXPECT_EQ(AnalyzeArrayMode(Preset(ArrayLayout::kCube), Mode::kReference, b1, 1.0).rank, 63);
}

TEST(ArrayIdentifiability, TrirectangularMatchesTheFourSensorCode) {
  const double d = 0.8, sigma = 1.5;
  const ArrayGeometry g = Preset(ArrayLayout::kTrirectangular, d);
  const Gradiometer seed = Gradiometer::Trirectangular(d);
  // The fused tensor's noise: today's ResidualNoiseCovariance in reference mode.
  EXPECT_LT(RelErr(g.DifferenceTensorCovariance(), ResidualNoiseCovariance(Mode::kReference, seed.a())), 1e-12);
  // The constraint functionals span the seed's (asymmetry and trace of M a, eq. 19):
  // stacked, the rank stays 4.
  const ArrayModeMap map = ArrayResidualMap(g, Mode::kConstraint);
  const Eigen::Matrix<double, 9, 9> c = ResidualMap(Mode::kConstraint, seed.a());
  Eigen::MatrixXd both(8, 9);
  both << map.l, c.topRows(4);
  EXPECT_EQ(Eigen::FullPivLU<Eigen::MatrixXd>(both).setThreshold(1e-9).rank(), 4);

  const std::vector<Vec3> b1 = RandomAttitudeExcitation(25, 7);
  const Recording rec = RecordingOf(b1);
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const CalibrationProblem p(rec, seed, mode);
    const Identifiability id = AnalyzeIdentifiability(p);
    const CramerRao crlb = CramerRaoBound(p, sigma);
    const ArrayModeAnalysis a = AnalyzeArrayMode(g, mode, b1, sigma);
    EXPECT_EQ(a.rank, id.rank) << ToString(mode);
    EXPECT_EQ(a.rank, mode == Mode::kConstraint ? 16 : 36);  // docs/identifiability.md
    EXPECT_LT(RelErr(a.covariance_theta, Eigen::MatrixXd(crlb.covariance_theta)), 1e-8) << ToString(mode);
    EXPECT_NEAR(a.mse_internal, crlb.mse_internal, 1e-8 * crlb.mse_internal) << ToString(mode);
  }
  // Parameter names and order are SPEC's for N = 4.
  const std::vector<ModelParameter> names = CoefficientParameters();
  for (int i = 0; i < 36; ++i) EXPECT_EQ(ArrayParameterName(4, i), names[static_cast<std::size_t>(i)].name);
  for (int i = 0; i < 36; ++i) EXPECT_EQ(ArrayThetaIndexOfInternal(4, i), CalibrationProblem::ThetaIndexOfInternal(i));
}

TEST(ArrayIdentifiability, BoundAgainstTheGeometryAsDerived) {
  // Reference mode: information Omega^-1 kron Phi, bound sigma^2 Omega kron Phi^-1: every
  // baseline's coefficients have the bound 2 sigma^2 Phi^-1 (Omega's diagonal is 2),
  // whatever the array - redundancy buys nothing per coefficient.
  const double sigma = 1.0;
  const std::vector<Vec3> b1 = RandomAttitudeExcitation(50, 3);
  Eigen::Matrix4d phi = Eigen::Matrix4d::Zero();
  for (const Vec3& b : b1) {
    const Eigen::Vector4d f(b[0] * kScaleK, b[1] * kScaleK, b[2] * kScaleK, kScaleB_nT);
    phi += f * f.transpose();
  }
  const Eigen::Matrix4d per_group = 2.0 * sigma * sigma * phi.inverse();
  const ArrayGeometry tri = Preset(ArrayLayout::kTrirectangular), cube = Preset(ArrayLayout::kCube),
                      axial = Preset(ArrayLayout::kAxial), cc = Preset(ArrayLayout::kCross, 1.0, true);
  for (const ArrayGeometry* g : {&tri, &cube, &axial, &cc}) {
    const ArrayModeAnalysis r = AnalyzeArrayMode(*g, Mode::kReference, b1, sigma);
    const int groups = 3 * (g->sensors() - 1);
    for (int k = 0; k < groups; ++k)
      EXPECT_LT(RelErr(Eigen::Matrix4d(r.covariance_internal.block(4 * k, 4 * k, 4, 4)), per_group), 1e-9)
          << g->layout_name();
    // ... but the compensated tensor improves with the array: from the coefficients' bound
    // the fitted tensor of a compensated calibration sample errs with mean trace
    // (phi~^T Phi^-1 phi~ averaged: 4 / m) sigma^2 tr FitTensorCovariance.
    const double m = static_cast<double>(b1.size());
    EXPECT_NEAR(r.compensated_tensor_mse, 4.0 / m * sigma * sigma * g->FitTensorCovariance().trace(),
                1e-9 * r.compensated_tensor_mse)
        << g->layout_name();
  }
  const double ratio = AnalyzeArrayMode(cube, Mode::kReference, b1, sigma).compensated_tensor_mse /
                       AnalyzeArrayMode(tri, Mode::kReference, b1, sigma).compensated_tensor_mse;
  EXPECT_NEAR(ratio, 25.0 / 72.0, 1e-9);  // the cube's tensor bound against the tetrahedron's

  // Constraint mode: information (N Wc N^T) kron Phi with Wc = (N^T Omega N)^-1, so the
  // bound's trace is sigma^2 tr(N^T Omega N) tr(Phi^-1), N^T Omega N the residuals' noise.
  for (const ArrayGeometry* g : {&tri, &cube, &cc}) {
    const ArrayModeMap map = ArrayResidualMap(*g, Mode::kConstraint);
    Eigen::MatrixXd omega = Eigen::MatrixXd::Zero(3 * (g->sensors() - 1), 3 * (g->sensors() - 1));
    for (int r = 0; r < 3; ++r)
      omega.block(r * (g->sensors() - 1), r * (g->sensors() - 1), g->sensors() - 1, g->sensors() - 1) =
          g->DifferenceNoise();
    const double expect = sigma * sigma * (map.l * omega * map.l.transpose()).trace() * phi.inverse().trace();
    EXPECT_NEAR(AnalyzeArrayMode(*g, Mode::kConstraint, b1, sigma).mse_internal, expect, 1e-9 * expect)
        << g->layout_name();
  }
}

TEST(ArrayIdentifiability, GlsReachesTheBoundOnTheCube) {
  // No target: the model is exact. Random coefficients, sensor noise sigma; the mean squared
  // error of GLS on the identifiable subspace against the trace of the bound (within 10 %:
  // 100 trials of a sum over >= 64 identifiable directions).
  const ArrayGeometry cube = Preset(ArrayLayout::kCube, 0.5);
  const std::vector<Vec3> b1 = RandomAttitudeExcitation(30, 11);
  const double sigma = 1.0;
  const int n = cube.sensors(), groups = 3 * (n - 1);
  Rng rng(23);
  Eigen::VectorXd truth(4 * groups);
  for (Eigen::Index i = 0; i < truth.size(); ++i) truth[i] = rng.Uniform(-5, 5);
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const ArrayModeAnalysis bound = AnalyzeArrayMode(cube, mode, b1, sigma);
    // Projector on the identifiable subspace: cov^+ cov.
    const Eigen::MatrixXd cov = bound.covariance_internal;
    const Eigen::MatrixXd proj = cov * cov.completeOrthogonalDecomposition().pseudoInverse();
    double mse = 0;
    const int trials = 100;
    for (int t = 0; t < trials; ++t) {
      std::vector<Eigen::VectorXd> diffs;
      for (const Vec3& b : b1) {
        // A random symmetric traceless field difference (invisible to the constraint mode,
        // removed as G_ref in reference mode), the interference and the sensors' noise.
        std::vector<Vec3> e(static_cast<std::size_t>(n));
        for (Vec3& v : e) v = sigma * Vec3(rng.Normal(), rng.Normal(), rng.Normal());
        Eigen::VectorXd d = cube.Differences(e);
        const Eigen::Vector4d f(b[0] * kScaleK, b[1] * kScaleK, b[2] * kScaleK, kScaleB_nT);
        for (int g = 0; g < groups; ++g) d[g] += truth.segment(4 * g, 4).dot(f);
        if (mode == Mode::kConstraint) {
          Eigen::Matrix<double, 5, 1> theta;
          for (int k = 0; k < 5; ++k) theta[k] = rng.Uniform(-30, 30);
          d += cube.FitDesign() * theta;
        }
        diffs.push_back(d);
      }
      const Eigen::VectorXd x = SolveArrayGls(cube, mode, b1, diffs);
      mse += (proj * (x - truth)).squaredNorm();
    }
    mse /= trials;
    EXPECT_NEAR(mse / bound.mse_internal, 1.0, 0.1) << ToString(mode);
  }
}

TEST(ArrayIdentifiability, ScalarModeIsRefused) {
  EXPECT_TRUE(Contains(InputErrorMessage([] { ArrayResidualMap(Preset(ArrayLayout::kCube), Mode::kScalar); }),
                       "constraint and reference modes only"));
}

}  // namespace
}  // namespace gradcomp
