// Closed-form dipole localisation (Euler relation) and the tensor invariants, against
// the analytic dipole field and tensor and against simulated array recordings.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <vector>

#include "model/compensation.hpp"
#include "model/dipole.hpp"
#include "model/localisation.hpp"
#include "model/rng.hpp"
#include "model/simulator.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::RandomUnit;
using test::RandomVec;
using test::RelErr;

constexpr double kC = kMu0Over4Pi * kTeslaToNanoTesla;  // nT m^3 / (A m^2)

TEST(Localisation, ExactFieldAndTensorGiveTheTruePositionAndMoment) {
  Rng rng(2001);
  for (int i = 0; i < 500; ++i) {
    Dipole d;
    d.position_m = RandomVec(rng, 20.0);
    d.moment_Am2 = rng.Uniform(1e2, 1e5) * RandomUnit(rng);
    const Vec3 x = d.position_m + rng.Uniform(2.0, 60.0) * RandomUnit(rng);
    const PointFix fix = LocateEuler(DipoleGradient_nT_m(d, x), DipoleField_nT(d, x));
    ASSERT_TRUE(IsLocated(fix.status)) << ToString(fix.status);
    const Vec3 truth = d.position_m - x;
    EXPECT_LT(RelErr(fix.position_m, truth), 1e-6) << i;
    EXPECT_LT(RelErr(fix.moment_Am2, d.moment_Am2), 1e-6) << i;
    EXPECT_LT(fix.euler_residual, 1e-9);
  }
}

TEST(Localisation, MomentPerpendicularToTheLineOfSightIsSolvedInThePlane) {
  // m . r = 0: G = 3c/r^5 (m r^T + r m^T) has eigenvalues +-3c|m|/r^4 and 0 (along
  // m x r); B = -c m / r^3 lies in the plane of m and r, and so does p.
  Dipole d;
  d.position_m = Vec3(3.0, -4.0, 12.0);
  d.moment_Am2 = Vec3(4.0, 3.0, 0.0) * 1000.0;  // perpendicular to position - 0
  const Vec3 x = Vec3::Zero();
  const Mat3 g = DipoleGradient_nT_m(d, x);
  const PointFix fix = LocateEuler(g, DipoleField_nT(d, x));
  EXPECT_EQ(fix.status, LocateStatus::kOkRank2);
  EXPECT_LT(RelErr(fix.position_m, d.position_m), 1e-9);
  EXPECT_LT(RelErr(fix.moment_Am2, d.moment_Am2), 1e-9);
}

TEST(Localisation, NoTargetGivesAStatusNotAPosition) {
  const PointFix zero = LocateEuler(Mat3::Zero(), Vec3(1.0, 2.0, 3.0));
  EXPECT_EQ(zero.status, LocateStatus::kNoSignal);
  EXPECT_TRUE(zero.position_m.array().isNaN().all());
  EXPECT_TRUE(zero.moment_Am2.array().isNaN().all());

  // A traceless tensor of rank 2 (eigenvalues +-1e-3, 0) is solved in its plane; a
  // floor above it says no signal.
  Mat3 rank_two = Mat3::Zero();
  rank_two(0, 1) = rank_two(1, 0) = 1e-3;
  EXPECT_EQ(LocateEuler(rank_two, Vec3(0, 0, 1)).status, LocateStatus::kOkRank2);

  // Below the floor: no signal.
  LocateOptions floor;
  floor.min_gradient_nT_m = 0.01;
  const PointFix weak = LocateEuler(rank_two, Vec3(0, 0, 1), floor);
  EXPECT_EQ(weak.status, LocateStatus::kNoSignal);
  EXPECT_TRUE(weak.position_m.array().isNaN().all());

  // Out of range.
  Dipole d;
  d.position_m = Vec3(0, 0, 50);
  d.moment_Am2 = Vec3(1e4, 0, 2e4);
  LocateOptions range;
  range.max_range_m = 40.0;
  const PointFix far = LocateEuler(DipoleGradient_nT_m(d, Vec3::Zero()), DipoleField_nT(d, Vec3::Zero()), range);
  EXPECT_EQ(far.status, LocateStatus::kOutOfRange);
  EXPECT_TRUE(far.position_m.array().isNaN().all());

  // Non-finite input.
  Mat3 bad = Mat3::Identity();
  bad(1, 2) = std::nan("");
  EXPECT_EQ(LocateEuler(bad, Vec3(1, 1, 1)).status, LocateStatus::kNonFinite);

  EXPECT_THROW(LocateOptions{0.5}.Validate(), InputError);
  LocateOptions neg;
  neg.min_gradient_nT_m = -1;
  EXPECT_THROW(neg.Validate(), InputError);
}

TEST(Localisation, InvariantsOfADipoleTensor) {
  Rng rng(2002);
  for (int i = 0; i < 200; ++i) {
    Dipole d;
    d.moment_Am2 = rng.Uniform(1e2, 1e5) * RandomUnit(rng);
    const double r = rng.Uniform(2.0, 50.0);
    const Vec3 x = r * RandomUnit(rng);
    const Mat3 g = DipoleGradient_nT_m(d, x);
    const TensorInvariants inv = ComputeInvariants(g);
    // Normalised source strength of a dipole: 3 c |m| / r^4 (Beiki et al. 2012).
    EXPECT_NEAR(inv.nss_nT_m / (3.0 * kC * d.moment_Am2.norm() / std::pow(r, 4)), 1.0, 1e-9);
    // I1: the sum of the principal 2x2 minors; I2: the determinant.
    const double minors = g(0, 0) * g(1, 1) - g(0, 1) * g(1, 0) + g(1, 1) * g(2, 2) - g(1, 2) * g(2, 1) +
                          g(0, 0) * g(2, 2) - g(0, 2) * g(2, 0);
    const double scale = std::pow(g.norm(), 2);
    EXPECT_NEAR(inv.i1 / scale, minors / scale, 1e-12);
    EXPECT_NEAR(inv.i2 / (scale * g.norm()), g.determinant() / (scale * g.norm()), 1e-12);
    EXPECT_GE(inv.eigenvalues_nT_m[0], inv.eigenvalues_nT_m[1]);
    EXPECT_GE(inv.eigenvalues_nT_m[1], inv.eigenvalues_nT_m[2]);
  }
  // Moment along the line of sight: G = 3c m / r^4 (I - 3 u u^T), eigenvalues
  // 3c m/r^4 x (1, 1, -2).
  Dipole d;
  d.moment_Am2 = Vec3(0, 0, 1e4);
  const Vec3 x(0, 0, 10.0);
  const TensorInvariants inv = ComputeInvariants(DipoleGradient_nT_m(d, x));
  const double a = 3.0 * kC * 1e4 / 1e4;
  EXPECT_LT(RelErr(inv.eigenvalues_nT_m, Vec3(a, a, -2.0 * a)), 1e-12);
}

TEST(Localisation, BackgroundFromTheRecordingOrGiven) {
  Rng rng(2003);
  const Vec3 ned(20000, -1000, 43000);
  std::vector<Mat3> r;
  std::vector<Vec3> f;
  for (int i = 0; i < 30; ++i) {
    Mat3 q = Eigen::AngleAxisd(rng.Uniform(0, 6), RandomUnit(rng)).toRotationMatrix();
    r.push_back(q);
    f.push_back(q.transpose() * ned);
  }
  // The mean of R_s B_s over the samples, rotated back, is each sample's own field when
  // the field is one constant NED vector; so is the given NED field.
  Vec3 mean_ned = Vec3::Zero();
  for (std::size_t i = 0; i < f.size(); ++i) mean_ned += BackgroundTerm(f[i], &r[i]);
  mean_ned /= static_cast<double>(f.size());
  EXPECT_LT(RelErr(mean_ned, ned), 1e-12);
  for (std::size_t i = 0; i < f.size(); ++i) {
    EXPECT_LT(RelErr(BodyBackground(ned, &r[i]), f[i]), 1e-12);
    EXPECT_LT(RelErr(BodyBackground(mean_ned, &r[i]), f[i]), 1e-12);
  }
  // Without attitude: the body-frame mean.
  const Vec3 body = (BackgroundTerm(Vec3(1, 2, 3), nullptr) + BackgroundTerm(Vec3(3, 4, 5), nullptr)) / 2.0;
  EXPECT_LT(RelErr(BodyBackground(body, nullptr), Vec3(2, 3, 4)), 1e-15);
}

TEST(Localisation, CompensatedReadingsGiveTheCompensatedTensorAndTheTrueDifferences) {
  // With the true coefficients of the seed's vehicle (seed eq. 14), the compensated
  // differences equal the interference-free ones (the induced driver being the
  // reference sensor's total field, seed eq. 13); and the difference algorithm on the
  // compensated readings is eq. 18's compensated tensor for any coefficients.
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(0.5).positions_m();
  sc.vehicle = Lv2013Vehicle();
  sc.targets = {Dipole{Vec3(3, 5, 12), Vec3(1e4, -2e4, 3e4)}};
  const Gradiometer grad = Gradiometer::FromPositions(sc.positions_m);
  const Coefficients truth = TrueCoefficients(sc.vehicle);
  Rng rng(2004);
  Coefficients any;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 9; ++c) any.k(r, c) = rng.Uniform(-0.01, 0.01);
    for (int c = 0; c < 3; ++c) any.b_nT(r, c) = rng.Uniform(-20, 20);
  }
  for (const auto& s : Simulate(sc, 20, 7)) {
    const std::array<Vec3, 4> comp = CompensateReadings(s.b_nT, truth);
    EXPECT_LT(RelErr(grad.DifferenceTensor(comp), s.gref), 1e-9);
    const Mat3 g = Compensate(grad.DifferenceTensor(s.b_nT), any, s.b_nT[0], grad.a());
    EXPECT_LT(RelErr(grad.DifferenceTensor(CompensateReadings(s.b_nT, any)), g), 1e-12);
  }
}

// A noise-free, interference-free recording of a dipole at distance_m from the array
// (baseline 0.5 m, random attitudes), and the closed form's relative position error per
// sample with the known background.
struct ArrayError {
  double rel = 0, condition = 0;
};
std::vector<ArrayError> ArrayErrors(double baseline_m, double distance_m, std::uint64_t seed) {
  std::vector<ArrayError> err;
  Rng rng(seed);
  for (int t = 0; t < 4; ++t) {
    Scenario sc;
    sc.positions_m = Gradiometer::Trirectangular(baseline_m).positions_m();
    for (int i = 0; i < 4; ++i) sc.vehicle.K[i].setZero(), sc.vehicle.Bh_nT[i].setZero();
    sc.background = EarthField::Constant(50000, 60, -5);
    sc.trajectory.kind = TrajectoryKind::kRandomAttitude;
    Dipole d;
    d.position_m = distance_m * RandomUnit(rng);
    d.moment_Am2 = 3e4 * RandomUnit(rng);
    sc.targets = {d};
    const Vec3 c = Gradiometer::Trirectangular(baseline_m).Centroid_m();
    const Gradiometer grad = Gradiometer::FromPositions(sc.positions_m);
    for (const auto& s : Simulate(sc, 50, seed + static_cast<std::uint64_t>(t))) {
      const Mat3& rot = s.pose.body_to_ned;
      const Vec3 truth = rot.transpose() * (d.position_m - s.pose.position_m - rot * c);
      const Vec3 b = CentroidField(s.b_nT) - rot.transpose() * sc.background.Ned_nT();
      const PointFix fix = LocateEuler(grad.DifferenceTensor(s.b_nT), b);
      EXPECT_TRUE(IsLocated(fix.status));
      err.push_back({(fix.position_m - truth).norm() / truth.norm(), fix.condition});
    }
  }
  return err;
}

double Median(const std::vector<ArrayError>& e) {
  std::vector<double> v;
  for (const auto& x : e) v.push_back(x.rel);
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The difference tensor takes its column j from B_(j+1) - B_1, i.e. the gradient at
// the midpoint of sensors 1 and j+1, not at the centroid: an offset of order d. The
// tensor of a dipole falls as r^-4, so dG/G ~ 4 (d/r) x O(1) (first order in d/r);
// the mean field is second order (first-order terms cancel about the centroid); and
// Euler's p = 3 G^-1 B carries dG/G into dp/p. So |dp|/|p| = C d/r + O((d/r)^2).
// Per sample the tensor error is amplified by the condition number kappa of G (large
// when the moment is nearly perpendicular to the line of sight, where one eigenvalue
// vanishes), so |dp|/|p| <= K kappa d/r. Measured (median over random orientations and
// attitudes): 7.2 % at 8 m, 3.2 % at 16 m, 1.6 % at 32 m for d = 0.5 m, i.e. ~d/r;
// worst sample 0.57 kappa d/r. Asserted: every sample within 1.5 kappa d/r, the median
// below 2 d/r, and the first-order scaling (the error halves when the distance doubles
// or the baseline halves).
TEST(Localisation, FiniteBaselineErrorIsFirstOrderInBaselineOverDistance) {
  const double d = 0.5;
  const auto e8 = ArrayErrors(d, 8.0, 11), e16 = ArrayErrors(d, 16.0, 11), e32 = ArrayErrors(d, 32.0, 11);
  double worst = 0;
  for (const auto& e : e8) worst = std::max(worst, e.rel / (e.condition * d / 8.0));
  for (const auto& e : e16) worst = std::max(worst, e.rel / (e.condition * d / 16.0));
  EXPECT_LT(worst, 1.5);  // measured 0.57
  const double m8 = Median(e8), m16 = Median(e16), m32 = Median(e32);
  RecordProperty("median_rel_err_8m", std::to_string(m8));
  RecordProperty("median_rel_err_16m", std::to_string(m16));
  std::printf("closed-form median relative position error, d = 0.5 m: 8 m %.4f, 16 m %.4f, 32 m %.4f\n", m8,
              m16, m32);
  EXPECT_LT(m8, 2.0 * d / 8.0);
  EXPECT_GT(m8, 0.2 * d / 8.0);  // not vanishing: the error is real and first order
  EXPECT_NEAR(m8 / m16, 2.0, 0.3);
  EXPECT_NEAR(m16 / m32, 2.0, 0.3);
  // Halving the baseline halves the error too.
  const double h8 = Median(ArrayErrors(d / 2, 8.0, 11));
  EXPECT_NEAR(m8 / h8, 2.0, 0.3);
}

}  // namespace
}  // namespace gradcomp
