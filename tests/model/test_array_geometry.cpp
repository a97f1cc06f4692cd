// N-sensor arrays: the layout presets, the generalised difference algorithm against a
// linear field, what each geometry measures (derived in docs/identifiability.md, "Arrays
// beyond the tetrahedron"), the noise covariance of the fused tensor against closed forms
// and Monte Carlo, and the refusal of degenerate geometries.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <vector>

#include "model/array_geometry.hpp"
#include "model/gradiometer.hpp"
#include "model/rng.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::RandomVec;
using test::RelErr;

constexpr ComponentStatus M = ComponentStatus::kMeasured, I = ComponentStatus::kInferred,
                          U = ComponentStatus::kUnobservable;

ArrayGeometry Preset(ArrayLayout layout, double d = 1.0, bool centre = false, int sensors = 0, int axis = 0) {
  ArrayOptions o;
  o.layout = layout;
  o.baseline_m = d;
  o.centre = centre;
  o.sensors = sensors;
  o.axis = axis;
  return ArrayGeometry::Build(o);
}

std::vector<ArrayGeometry> EveryPreset() {
  return {Preset(ArrayLayout::kTrirectangular, 0.7), Preset(ArrayLayout::kCross, 1.3),
          Preset(ArrayLayout::kCross, 1.3, true),    Preset(ArrayLayout::kCube, 0.5),
          Preset(ArrayLayout::kAxial, 2.0),          Preset(ArrayLayout::kLine, 0.4, false, 5, 1),
          ArrayGeometry::FromPositions({Vec3(0.3, -0.2, 0.1), Vec3(1.1, 0.15, -0.05), Vec3(0.55, 0.9, 0.2),
                                        Vec3(0.1, 0.35, 0.85), Vec3(-0.4, 0.6, 0.3), Vec3(0.2, -0.7, 0.9)})};
}

// A random symmetric traceless tensor (nT/m).
Mat3 RandomGradient(Rng& rng) {
  Mat3 g;
  for (int r = 0; r < 3; ++r)
    for (int c = r; c < 3; ++c) g(r, c) = g(c, r) = rng.Uniform(-50, 50);
  g(2, 2) = -g(0, 0) - g(1, 1);
  return g;
}

std::vector<Vec3> LinearField(const ArrayGeometry& a, const Vec3& b0, const Mat3& g) {
  std::vector<Vec3> b;
  for (const Vec3& p : a.positions_m()) b.push_back(b0 + g * p);
  return b;
}

Eigen::Matrix<double, 9, 9> KronI3(const Mat3& s) {
  Eigen::Matrix<double, 9, 9> k = Eigen::Matrix<double, 9, 9>::Zero();
  for (int j = 0; j < 3; ++j) k.block<3, 3>(3 * j, 3 * j) = s;
  return k;
}

TEST(ArrayGeometry, PresetsPlaceTheSensorsAsDocumented) {
  // The trirectangular preset is the seed's array exactly.
  const ArrayGeometry t = Preset(ArrayLayout::kTrirectangular, 0.5);
  const Gradiometer seed = Gradiometer::Trirectangular(0.5);
  ASSERT_EQ(t.sensors(), 4);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(t.positions_m()[static_cast<std::size_t>(i)], seed.positions_m()[static_cast<std::size_t>(i)]);
  EXPECT_EQ(t.BaselineMatrix(), Eigen::MatrixXd(seed.DifferenceMatrix()));
  // The cube's first four corners are the trirectangular array; all eight distinct corners.
  const ArrayGeometry c = Preset(ArrayLayout::kCube, 0.5);
  ASSERT_EQ(c.sensors(), 8);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(c.positions_m()[static_cast<std::size_t>(i)], seed.positions_m()[static_cast<std::size_t>(i)]);
  EXPECT_EQ(c.positions_m()[7], Vec3(0.5, 0.5, 0.5));
  EXPECT_EQ(Preset(ArrayLayout::kCross).sensors(), 4);
  EXPECT_EQ(Preset(ArrayLayout::kCross, 1.0, true).sensors(), 5);
  EXPECT_EQ(Preset(ArrayLayout::kCross, 1.0, true).positions_m()[0], Vec3::Zero());
  EXPECT_EQ(Preset(ArrayLayout::kCross, 2.0).positions_m()[1], Vec3(-1.0, 0, 0));
  EXPECT_EQ(Preset(ArrayLayout::kCross, 2.0, true).layout_name(), "cross+centre");
  EXPECT_EQ(Preset(ArrayLayout::kAxial, 2.0, false, 0, 2).positions_m()[1], Vec3(0, 0, 2.0));
  EXPECT_EQ(Preset(ArrayLayout::kLine).sensors(), 3);
  EXPECT_EQ(Preset(ArrayLayout::kLine, 0.5, false, 16).positions_m()[15], Vec3(7.5, 0, 0));
  // Spans and conditions: trirectangular and cube well conditioned (1 and 2), the cross a plane.
  EXPECT_EQ(t.dimension(), 3);
  EXPECT_NEAR(t.Condition(), 1.0, 1e-12);
  EXPECT_NEAR(c.Condition(), std::sqrt(8.0 / 2.0), 1e-12);  // R^T R = d^2 (2 I + 2 1 1^T): eigenvalues 8, 2, 2
  EXPECT_EQ(Preset(ArrayLayout::kCross).dimension(), 2);
  EXPECT_EQ(Preset(ArrayLayout::kAxial).dimension(), 1);
}

TEST(ArrayGeometry, DifferenceAlgorithmIsExactForALinearFieldOnEveryPreset) {
  Rng rng(19);
  for (const ArrayGeometry& a : EveryPreset()) {
    for (int rep = 0; rep < 3; ++rep) {
      const Mat3 g = RandomGradient(rng);
      const std::vector<Vec3> b = LinearField(a, RandomVec(rng, 5e4), g);
      const Mat3 fit = a.FitTensor(b), diff = a.DifferenceTensor(b);
      const TensorObservability& o = a.Observability();
      for (int i = 0; i < 9; ++i) {
        const ComponentStatus s = o.status[static_cast<std::size_t>(i)];
        const double truth = g(i / 3, i % 3);
        // Rounding: the readings are ~5e4 nT, the differences lose ~1e-11 of that.
        if (s != U) {
          EXPECT_NEAR(fit(i / 3, i % 3), truth, 1e-8) << a.layout_name() << " G" << kTensorSuffix[i];
        }
        if (s == M) {
          EXPECT_NEAR(diff(i / 3, i % 3), truth, 1e-8) << a.layout_name() << " G" << kTensorSuffix[i];
        }
      }
      if (a.dimension() == 3) {
        EXPECT_LT(RelErr(diff, g), 1e-10) << a.layout_name();
      }
      if (o.fit_rank == 5) {
        EXPECT_LT(RelErr(fit, g), 1e-10) << a.layout_name();
      }
    }
  }
}

TEST(ArrayGeometry, UnobservableCombinationsChangeNoReading) {
  // Axial along x: G_yy - G_zz and G_yz (= G_zy) move no difference; every other
  // symmetric traceless direction does.
  const ArrayGeometry a = Preset(ArrayLayout::kAxial, 1.5);
  Rng rng(5);
  const Mat3 g = RandomGradient(rng);
  Mat3 d1 = Mat3::Zero(), d2 = Mat3::Zero();
  d1(1, 1) = 7.0, d1(2, 2) = -7.0;
  d2(1, 2) = d2(2, 1) = 3.0;
  const Vec3 b0(1e4, -2e4, 4e4);
  const Eigen::VectorXd base = a.Differences(LinearField(a, b0, g));
  EXPECT_LT((a.Differences(LinearField(a, b0, g + d1)) - base).norm(), 1e-9);
  EXPECT_LT((a.Differences(LinearField(a, b0, g + d2)) - base).norm(), 1e-9);
  Mat3 d3 = Mat3::Zero();
  d3(0, 0) = 2.0, d3(1, 1) = -1.0, d3(2, 2) = -1.0;  // changes G_xx: seen
  EXPECT_GT((a.Differences(LinearField(a, b0, g + d3)) - base).norm(), 1.0);
}

TEST(ArrayGeometry, WhatEachGeometrySeesAsDerived) {
  // docs/identifiability.md, "Arrays beyond the tetrahedron". Tensor9 order
  // xx xy xz yx yy yz zx zy zz; G[j][c] = dB_j/dx_c.
  using S = std::array<ComponentStatus, 9>;
  const S all = {M, M, M, M, M, M, M, M, M};
  EXPECT_EQ(Preset(ArrayLayout::kTrirectangular).Observability().status, all);
  EXPECT_EQ(Preset(ArrayLayout::kCube).Observability().status, all);
  // Plane z = 0: the columns c = x, y measured; G_xz, G_yz by symmetry, G_zz by the trace.
  const S plane = {M, M, I, M, M, I, M, M, I};
  EXPECT_EQ(Preset(ArrayLayout::kCross).Observability().status, plane);
  EXPECT_EQ(Preset(ArrayLayout::kCross, 1.0, true).Observability().status, plane);
  // Line along x: the column c = x measured, G_xy, G_xz by symmetry, the rest unseen.
  const S axial_x = {M, I, I, M, U, U, M, U, U};
  const TensorObservability ax = Preset(ArrayLayout::kAxial).Observability();
  EXPECT_EQ(ax.status, axial_x);
  EXPECT_EQ(ax.unobservable_combinations, (std::vector<std::string>{"Gyy - Gzz", "Gyz + Gzy"}));
  EXPECT_EQ(Preset(ArrayLayout::kLine, 1.0, false, 6).Observability().status, axial_x);
  // Line along z: the column c = z; G_zx, G_zy by symmetry; G_xx - G_yy and G_xy unseen.
  const TensorObservability az = Preset(ArrayLayout::kAxial, 1.0, false, 0, 2).Observability();
  EXPECT_EQ(az.status, (S{U, U, M, U, U, M, I, I, M}));
  EXPECT_EQ(az.unobservable_combinations, (std::vector<std::string>{"Gxx - Gyy", "Gxy + Gyx"}));
  // A tilted plane (normal (1, 1, 1)) measures no single component but infers all nine.
  const ArrayGeometry tilted =
      ArrayGeometry::FromPositions({Vec3::Zero(), Vec3(1, -1, 0), Vec3(1, 0, -1), Vec3(0, 1, -1)});
  EXPECT_EQ(tilted.dimension(), 2);
  EXPECT_EQ(tilted.Observability().status, (S{I, I, I, I, I, I, I, I, I}));
  // Ranks: nine-component design 3 k, symmetric traceless 5, 5, 3.
  EXPECT_EQ(Preset(ArrayLayout::kCube).Observability().measured_rank, 9);
  EXPECT_EQ(Preset(ArrayLayout::kCross).Observability().measured_rank, 6);
  EXPECT_EQ(Preset(ArrayLayout::kCross).Observability().fit_rank, 5);
  EXPECT_EQ(ax.measured_rank, 3);
  EXPECT_EQ(ax.fit_rank, 3);
  EXPECT_TRUE(Contains(ax.Describe(), "measures Gxx Gyx Gzx; infers Gxy Gxz")) << ax.Describe();
}

TEST(ArrayGeometry, NoiseCovarianceReducesToTheFourSensorFormula) {
  // Any four non-coplanar sensors: I_3 kron a^T (I + 1 1^T) a (estimators/uncertainty.hpp).
  const std::vector<Vec3> skew = {Vec3(0.3, -0.2, 0.1), Vec3(1.1, 0.15, -0.05), Vec3(0.55, 0.9, 0.2),
                                  Vec3(0.1, 0.35, 0.85)};
  const Gradiometer g4 = Gradiometer::FromPositions({skew[0], skew[1], skew[2], skew[3]});
  const Mat3 s4 = g4.a().transpose() * (Mat3::Identity() + Mat3::Ones()) * g4.a();
  const ArrayGeometry a = ArrayGeometry::FromPositions(skew);
  EXPECT_LT(RelErr(a.DifferenceTensorCovariance(), KronI3(s4)), 1e-12);
  // The difference algorithm itself is the seed's eq. 5.
  Rng rng(2);
  std::vector<Vec3> b(4);
  std::array<Vec3, 4> b4;
  for (int i = 0; i < 4; ++i) b4[static_cast<std::size_t>(i)] = b[static_cast<std::size_t>(i)] = RandomVec(rng, 5e4);
  EXPECT_LT(RelErr(a.DifferenceTensor(b), g4.DifferenceTensor(b4)), 1e-12);
  // The fitted tensor's covariance is today's restricted to symmetric traceless tensors:
  // T (T^T Sigma_4^-1 T)^-1 T^T.
  const Eigen::Matrix<double, 9, 5> t = SymmetricTracelessBasis();
  const Eigen::Matrix<double, 9, 9> sigma4 = KronI3(s4);
  const Eigen::Matrix<double, 5, 5> info = t.transpose() * sigma4.inverse() * t;
  EXPECT_LT(RelErr(a.FitTensorCovariance(), Eigen::Matrix<double, 9, 9>(t * info.inverse() * t.transpose())), 1e-12);

  // Trirectangular, baseline d: S = (I + 1 1^T) / d^2 (trace 18 / d^2 over the nine
  // components), and the fitted tensor's information has eigenvalues d^2 {1/2, 5/8, 5/8,
  // 1, 1} (docs): trace of the covariance (2 + 8/5 + 8/5 + 1 + 1) / d^2 = 7.2 / d^2.
  const double d = 0.8;
  const ArrayGeometry tri = Preset(ArrayLayout::kTrirectangular, d);
  EXPECT_LT(RelErr(tri.DifferenceTensorCovariance(), KronI3((Mat3::Identity() + Mat3::Ones()) / (d * d))), 1e-12);
  EXPECT_NEAR(tri.FitTensorCovariance().trace() * d * d, 7.2, 1e-12);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> es(
      Eigen::Matrix<double, 5, 5>(t.transpose() * tri.FitTensorCovariance() * t));
  const Eigen::Matrix<double, 5, 1> expect = (Eigen::Matrix<double, 5, 1>() << 1.0, 1.0, 1.6, 1.6, 2.0).finished();
  EXPECT_LT((es.eigenvalues() * d * d - expect).norm(), 1e-12);
}

TEST(ArrayGeometry, CubeBoundBelowTheTetrahedronsByTheDerivedFactor) {
  // Equal baselines d. The bound's information is T^T (I_3 kron S) T with S the positions'
  // scatter about the centroid: cube 2 d^2 I (corners at +-d/2), so Cov = T T^T / (2 d^2),
  // trace 5 / (2 d^2) = 2.5 / d^2; trirectangular 7.2 / d^2 (above). Ratio 25/72.
  const double d = 0.6;
  const ArrayGeometry cube = Preset(ArrayLayout::kCube, d), tri = Preset(ArrayLayout::kTrirectangular, d);
  const Eigen::Matrix<double, 9, 5> t = SymmetricTracelessBasis();
  EXPECT_LT(RelErr(cube.FitTensorCovariance(), Eigen::Matrix<double, 9, 9>(t * t.transpose() / (2 * d * d))), 1e-12);
  EXPECT_NEAR(cube.FitTensorCovariance().trace() / tri.FitTensorCovariance().trace(), 25.0 / 72.0, 1e-12);
  // The nine-component difference algorithm (pseudo-inverse): cube R^+ W R^+T =
  // (I / 2 + 1 1^T / 8) / d^2, trace 3 * 15 / 8 = 5.625 / d^2 against 18 / d^2: ratio 5/16.
  EXPECT_LT(RelErr(cube.DifferenceTensorCovariance(), KronI3((0.5 * Mat3::Identity() + Mat3::Ones() / 8.0) / (d * d))),
            1e-12);
  EXPECT_NEAR(cube.DifferenceTensorCovariance().trace() / tri.DifferenceTensorCovariance().trace(), 5.0 / 16.0, 1e-12);
  // Cross of span d: S = diag(d^2/2, d^2/2, 0); the fitted tensor's bound is finite (all
  // five parameters seen), and adding the centre sensor changes S not at all (the centre is
  // the centroid), so the bound is the same.
  const ArrayGeometry cross = Preset(ArrayLayout::kCross, d), cc = Preset(ArrayLayout::kCross, d, true);
  EXPECT_LT(RelErr(cc.FitTensorCovariance(), cross.FitTensorCovariance()), 1e-12);
}

TEST(ArrayGeometry, NoiseCovarianceMatchesMonteCarlo) {
  // Sensor noise only (a zero field): the sample covariance of both estimates against the
  // formulas, each element within 5 standard errors sqrt((C_aa C_bb + C_ab^2) / n).
  const int draws = 20000;
  for (const ArrayGeometry& a : {Preset(ArrayLayout::kCube, 0.5), Preset(ArrayLayout::kCross, 1.0, true),
                                 Preset(ArrayLayout::kAxial, 1.0)}) {
    Rng rng(DeriveSeed({19, static_cast<std::uint64_t>(a.sensors())}));
    const double sigma = 2.0;
    Eigen::Matrix<double, 9, 9> acc_fit = Eigen::Matrix<double, 9, 9>::Zero(), acc_diff = acc_fit;
    std::vector<Vec3> e(static_cast<std::size_t>(a.sensors()));
    for (int n = 0; n < draws; ++n) {
      for (Vec3& v : e) v = sigma * Vec3(rng.Normal(), rng.Normal(), rng.Normal());
      const Tensor9 f = Flatten(a.FitTensor(e)), g = Flatten(a.DifferenceTensor(e));
      acc_fit += f * f.transpose();
      acc_diff += g * g.transpose();
    }
    using Mat9 = Eigen::Matrix<double, 9, 9>;
    const std::array<std::pair<Mat9, Mat9>, 2> cases = {
        std::pair<Mat9, Mat9>{acc_fit / draws, a.FitTensorCovariance() * sigma * sigma},
        std::pair<Mat9, Mat9>{acc_diff / draws, a.DifferenceTensorCovariance() * sigma * sigma}};
    for (const auto& [acc, cov] : cases) {
      for (int r = 0; r < 9; ++r)
        for (int c = 0; c < 9; ++c) {
          const double se = std::sqrt((cov(r, r) * cov(c, c) + cov(r, c) * cov(r, c)) / draws);
          EXPECT_LE(std::abs(acc(r, c) - cov(r, c)), 5 * se + 1e-12) << a.layout_name() << " " << r << "," << c;
        }
    }
  }
}

TEST(ArrayGeometry, DegenerateGeometriesAreRefusedWithTheConditionNumber) {
  // Coincident sensors.
  std::string msg = InputErrorMessage([] {
    ArrayGeometry::FromPositions({Vec3::Zero(), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 0, 0), Vec3(0, 0, 1)});
  });
  EXPECT_TRUE(Contains(msg, "sensors 2 and 4 coincide")) << msg;
  EXPECT_TRUE(Contains(msg, "condition number")) << msg;
  // Declared 3-D, coplanar: refused as a plane, saying what a plane measures.
  msg = InputErrorMessage([] {
    ArrayGeometry::FromPositions({Vec3::Zero(), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0)}, 3);
  });
  EXPECT_TRUE(Contains(msg, "condition number")) << msg;
  EXPECT_TRUE(Contains(msg, "as a plane it measures Gxx Gxy Gyx Gyy Gzx Gzy; infers Gxz Gyz Gzz")) << msg;
  // Nearly coplanar (1e-8 m off the plane over 1 m): condition ~1e8 beyond 1e6, reported.
  msg = InputErrorMessage([] {
    ArrayGeometry::FromPositions({Vec3::Zero(), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.5, 0.5, 1e-8)});
  });
  EXPECT_TRUE(Contains(msg, "condition number of the baseline matrix over 3 directions is 1.")) << msg;
  EXPECT_TRUE(Contains(msg, "e+08")) << msg;
  EXPECT_TRUE(Contains(msg, "as a plane it measures Gxx Gxy Gyx Gyy Gzx Gzy")) << msg;
  // A declared plane whose sensors lie on a line.
  msg = InputErrorMessage([] {
    ArrayGeometry::FromPositions({Vec3::Zero(), Vec3(1, 0, 0), Vec3(2, 0, 0), Vec3(3, 0, 0)}, 2);
  });
  EXPECT_TRUE(Contains(msg, "span a plane")) << msg;
  EXPECT_TRUE(Contains(msg, "as a line it measures Gxx Gyx Gzx; infers Gxy Gxz")) << msg;
  EXPECT_TRUE(Contains(msg, "Gyy - Gzz")) << msg;
  // A declared plane that is not flat.
  msg = InputErrorMessage([] {
    ArrayGeometry::FromPositions({Vec3::Zero(), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)}, 2);
  });
  EXPECT_TRUE(Contains(msg, "declare dimension 3")) << msg;
  // The limit is an option: a tighter one refuses the cube (condition 2).
  ArrayOptions o;
  o.layout = ArrayLayout::kCube;
  o.max_condition = 1.5;
  msg = InputErrorMessage([&] { ArrayGeometry::Build(o); });
  EXPECT_TRUE(Contains(msg, "is 2, expected at most 1.5")) << msg;
}

TEST(ArrayGeometry, OptionsAreValidated) {
  auto build = [](auto edit) {
    ArrayOptions o;
    edit(o);
    return InputErrorMessage([&] { ArrayGeometry::Build(o); });
  };
  EXPECT_TRUE(Contains(build([](ArrayOptions& o) { o.baseline_m = 0; }), "baseline_m must be a number in (0, 100]"));
  EXPECT_TRUE(Contains(build([](ArrayOptions& o) { o.baseline_m = 101; }), "baseline_m"));
  EXPECT_TRUE(Contains(build([](ArrayOptions& o) { o.layout = ArrayLayout::kLine, o.sensors = 17; }),
                       "a line has 2 to 16 sensors, got 17"));
  EXPECT_TRUE(Contains(build([](ArrayOptions& o) { o.layout = ArrayLayout::kCube, o.sensors = 5; }),
                       "layout 'cube' has 8 sensors, got 5"));
  EXPECT_TRUE(Contains(build([](ArrayOptions& o) { o.centre = true; }), "centre is an option of layout 'cross'"));
  EXPECT_TRUE(Contains(build([](ArrayOptions& o) { o.layout = ArrayLayout::kAxial, o.axis = 3; }), "axis"));
  EXPECT_TRUE(Contains(build([](ArrayOptions& o) { o.layout = ArrayLayout::kPositions, o.positions_m = {Vec3::Zero()}; }),
                       "expected 2 to 16 sensor positions, got 1"));
  EXPECT_TRUE(Contains(build([](ArrayOptions& o) {
                         o.layout = ArrayLayout::kPositions, o.positions_m = {Vec3::Zero(), Vec3(200, 0, 0)};
                       }),
                       "sensor 2 must be finite and within 100 m"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { ArrayLayoutFromString("hexagon"); }),
                       "expected one of trirectangular, cross, cube, axial, line"));
  EXPECT_EQ(ArrayLayoutFromString("cube"), ArrayLayout::kCube);
  EXPECT_TRUE(Contains(InputErrorMessage([] {
                         ArrayGeometry::FromPositions({Vec3::Zero(), Vec3(1, 0, 0)}).FitTensor({Vec3::Zero()});
                       }),
                       "expected 2 sensor readings"));
}

}  // namespace
}  // namespace gradcomp
