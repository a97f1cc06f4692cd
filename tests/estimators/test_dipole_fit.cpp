// The multi-sample dipole fit: exact recovery, and its covariance against the
// Cramer-Rao bound (from finite differences of the analytic dipole field) and a seeded
// Monte Carlo.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "estimators/dipole_fit.hpp"
#include "model/dipole.hpp"
#include "model/array_geometry.hpp"
#include "model/gradiometer.hpp"
#include "model/rng.hpp"
#include "model/trajectory.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::RandomUnit;
using test::RandomVec;
using test::RelErr;

const Vec3 kEarthNed(24000.0, -2000.0, 43000.0);

struct Window {
  std::vector<Vec3> positions_m;
  std::vector<DipoleFitSample> samples;  // noise-free readings
};

// n samples of a vehicle wandering within spread_m of the origin with random attitudes,
// a dipole d fixed in the world (NED); the fit frame is NED.
// The array: the trirectangular one of that baseline, or the given positions.
Window MakeWindow(const Dipole& d, int n, double spread_m, double baseline_m, Rng& rng,
                  std::vector<Vec3> positions_m = {}) {
  Window w;
  if (positions_m.empty()) {
    const auto p = Gradiometer::Trirectangular(baseline_m).positions_m();
    positions_m.assign(p.begin(), p.end());
  }
  w.positions_m = positions_m;
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : positions_m) c += p / static_cast<double>(positions_m.size());
  for (int s = 0; s < n; ++s) {
    DipoleFitSample smp;
    smp.body_to_frame = RandomRotation(rng);
    smp.origin_m = RandomVec(rng, spread_m);
    const Mat3 rt = smp.body_to_frame.transpose();
    for (const Vec3& p : positions_m) {
      const Vec3 x = smp.origin_m + smp.body_to_frame * (p - c);
      smp.b_nT.push_back(rt * (DipoleField_nT(d, x) + kEarthNed));
    }
    smp.background_nT = rt * kEarthNed;
    w.samples.push_back(smp);
  }
  return w;
}

TEST(DipoleFit, RecoversPositionAndMomentOnExactData) {
  Rng rng(3001);
  for (int t = 0; t < 10; ++t) {
    Dipole d;
    d.position_m = rng.Uniform(6.0, 30.0) * RandomUnit(rng);
    d.moment_Am2 = rng.Uniform(5e3, 5e4) * RandomUnit(rng);
    const Window w = MakeWindow(d, 8, 2.0, 0.5, rng);
    Vec3 p0, m0;
    ASSERT_TRUE(ClosedFormStart(w.samples, w.positions_m, {}, &p0, &m0));
    EXPECT_GT(RelErr(p0, d.position_m), 1e-4);  // the start is off by the finite baseline
    for (DipoleFitData data : {DipoleFitData::kFields, DipoleFitData::kDifferences}) {
      DipoleFitOptions o;
      o.data = data;
      const DipoleFitResult r = FitDipole(w.samples, w.positions_m, p0, m0, o);
      EXPECT_TRUE(r.converged) << r.message;
      EXPECT_LT(RelErr(r.position_m, d.position_m), 1e-6) << t << " " << ToString(data);
      EXPECT_LT(RelErr(r.moment_Am2, d.moment_Am2), 1e-6) << t << " " << ToString(data);
      EXPECT_LT(r.residual_rms_nT, 1e-6);
    }
  }
}

TEST(DipoleFit, AnyArrayThatSeesTheTensorRecoversPositionAndMoment) {
  // The planar cross (four, and five with its centre) and the cube: exact readings at
  // their sensors, the fit of the fields and of the whitened differences exact too.
  Rng rng(3002);
  for (const auto& [layout, centre] : {std::pair{ArrayLayout::kCross, false}, std::pair{ArrayLayout::kCross, true},
                                       std::pair{ArrayLayout::kCube, false}}) {
    ArrayOptions o;
    o.layout = layout;
    o.baseline_m = 0.5;
    o.centre = centre;
    const ArrayGeometry g = ArrayGeometry::Build(o);
    Dipole d;
    d.position_m = rng.Uniform(6.0, 30.0) * RandomUnit(rng);
    d.moment_Am2 = rng.Uniform(5e3, 5e4) * RandomUnit(rng);
    const Window w = MakeWindow(d, 8, 2.0, 0.5, rng, g.positions_m());
    Vec3 p0, m0;
    ASSERT_TRUE(ClosedFormStart(w.samples, w.positions_m, {}, &p0, &m0)) << g.layout_name();
    EXPECT_LT(RelErr(p0, d.position_m), 0.05) << g.layout_name();  // the start: the centroid's tensor to O(d/r)^2
    for (DipoleFitData data : {DipoleFitData::kFields, DipoleFitData::kDifferences}) {
      DipoleFitOptions fo;
      fo.data = data;
      const DipoleFitResult r = FitDipole(w.samples, w.positions_m, p0, m0, fo);
      EXPECT_TRUE(r.converged) << r.message;
      EXPECT_EQ(r.residuals, 8 * (data == DipoleFitData::kFields ? 3 * g.sensors() : 3 * (g.sensors() - 1)));
      EXPECT_LT(RelErr(r.position_m, d.position_m), 1e-6) << g.layout_name() << " " << ToString(data);
      EXPECT_LT(RelErr(r.moment_Am2, d.moment_Am2), 1e-6) << g.layout_name() << " " << ToString(data);
    }
  }
  // The axial pair cannot see the whole tensor: no closed-form start.
  ArrayOptions axial;
  axial.layout = ArrayLayout::kAxial;
  const ArrayGeometry pair = ArrayGeometry::Build(axial);
  Dipole d{Vec3(3, 4, 12), Vec3(1e4, 0, 2e4)};
  const Window w = MakeWindow(d, 4, 2.0, 1.0, rng, pair.positions_m());
  Vec3 p0, m0;
  EXPECT_THROW(ClosedFormStart(w.samples, w.positions_m, {}, &p0, &m0), InputError);
}

TEST(DipoleFit, DifferenceWhiteningInvertsTheirCovariance) {
  // W = I - 1 1^T / c with c = DifferenceWhiteningDivisor(N): W (I + 1 1^T) W = I, so the
  // N - 1 differences of independent unit-noise readings whiten to unit covariance.
  EXPECT_EQ(DifferenceWhiteningDivisor(4), 6.0);  // the seed's four sensors: exactly 6
  for (int n = 2; n <= 16; ++n) {
    const int m = n - 1;
    const Eigen::MatrixXd ones = Eigen::MatrixXd::Ones(m, m);
    const Eigen::MatrixXd w = Eigen::MatrixXd::Identity(m, m) - ones / DifferenceWhiteningDivisor(n);
    const Eigen::MatrixXd c = w * (Eigen::MatrixXd::Identity(m, m) + ones) * w;
    EXPECT_LT((c - Eigen::MatrixXd::Identity(m, m)).norm(), 1e-12) << n;
  }
}

TEST(DipoleFit, BadOptionsAndAnEmptyWindowAreInputErrors) {
  DipoleFitOptions o;
  o.sigma_nT = -1;
  EXPECT_THROW(o.Validate(), InputError);
  o.sigma_nT = 0, o.max_iterations = 0;
  EXPECT_THROW(o.Validate(), InputError);
  EXPECT_THROW(FitDipole({}, Gradiometer::Trirectangular(1).positions_m(), Vec3(1, 0, 0), Vec3(1, 0, 0)),
               InputError);
}

// The Fisher information of (position, moment) for white sensor noise sigma, from
// central differences of the analytic field at the truth: F = J^T J / sigma^2.
Eigen::Matrix<double, 6, 6> Crlb(const Window& w, const Dipole& d, double sigma_nT) {
  const Vec3 c = 0.25 * (w.positions_m[0] + w.positions_m[1] + w.positions_m[2] + w.positions_m[3]);
  auto model = [&](const Eigen::Matrix<double, 6, 1>& th) {
    Dipole dd;
    dd.position_m = th.head<3>();
    dd.moment_Am2 = th.tail<3>();
    Eigen::VectorXd out(12 * static_cast<Eigen::Index>(w.samples.size()));
    for (std::size_t s = 0; s < w.samples.size(); ++s) {
      const auto& smp = w.samples[s];
      for (int i = 0; i < 4; ++i) {
        const Vec3 x = smp.origin_m + smp.body_to_frame * (w.positions_m[static_cast<std::size_t>(i)] - c);
        out.segment<3>(static_cast<Eigen::Index>(12 * s) + 3 * i) = smp.body_to_frame.transpose() * DipoleField_nT(dd, x);
      }
    }
    return out;
  };
  Eigen::Matrix<double, 6, 1> th;
  th << d.position_m, d.moment_Am2;
  Eigen::MatrixXd j(12 * static_cast<Eigen::Index>(w.samples.size()), 6);
  for (int k = 0; k < 6; ++k) {
    const double h = (k < 3 ? 1e-4 : 1e-4 * d.moment_Am2.norm());
    Eigen::Matrix<double, 6, 1> a = th, b = th;
    a[k] += h, b[k] -= h;
    j.col(k) = (model(a) - model(b)) / (2 * h);
  }
  const Eigen::Matrix<double, 6, 6> fisher = j.transpose() * j / (sigma_nT * sigma_nT);
  return fisher.inverse();
}

// Position covariance of the fit over seeded noise draws against the CRLB: the RMS
// position error within 10 % of sqrt(trace CRLB_position), and the fit's own
// covariance (sigma estimated from the residual) within 10 % too.
TEST(DipoleFit, PositionCovarianceMatchesTheCramerRaoBoundAndAMonteCarlo) {
  Rng rng(3002);
  Dipole d;
  d.position_m = Vec3(6.0, -8.0, 9.0);
  d.moment_Am2 = Vec3(1.5e4, 1.0e4, 2.5e4);
  const double sigma = 2.0;
  const Window w = MakeWindow(d, 10, 1.0, 0.5, rng);
  const Eigen::Matrix<double, 6, 6> crlb = Crlb(w, d, sigma);
  const double crlb_pos = std::sqrt(crlb.topLeftCorner<3, 3>().trace());

  const int runs = 400;
  Rng noise(3003);
  double sq = 0.0, reported = 0.0;
  Vec3 bias = Vec3::Zero();
  for (int k = 0; k < runs; ++k) {
    std::vector<DipoleFitSample> noisy = w.samples;
    for (auto& s : noisy)
      for (auto& b : s.b_nT)
        for (int a = 0; a < 3; ++a) b[a] += sigma * noise.Normal();
    Vec3 p0, m0;
    ASSERT_TRUE(ClosedFormStart(noisy, w.positions_m, {}, &p0, &m0));
    const DipoleFitResult r = FitDipole(noisy, w.positions_m, p0, m0);
    ASSERT_TRUE(r.converged) << r.message;
    const Vec3 e = r.position_m - d.position_m;
    sq += e.squaredNorm();
    bias += e;
    reported += r.covariance.topLeftCorner<3, 3>().trace();
  }
  const double mc = std::sqrt(sq / runs);
  const double fit = std::sqrt(reported / runs);
  std::printf("position: CRLB %.4f m, Monte Carlo RMS %.4f m, fit's covariance %.4f m, |bias| %.4f m\n",
              crlb_pos, mc, fit, (bias / runs).norm());
  EXPECT_NEAR(mc / crlb_pos, 1.0, 0.10);
  EXPECT_NEAR(fit / crlb_pos, 1.0, 0.10);
  EXPECT_LT((bias / runs).norm(), 0.2 * crlb_pos);
}

}  // namespace
}  // namespace gradcomp
