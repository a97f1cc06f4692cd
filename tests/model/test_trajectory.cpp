// Trajectories: uniform random attitudes, the maneuver pattern and survey lines.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "model/background.hpp"
#include "model/rng.hpp"
#include "model/trajectory.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;

double WrapTrajectoryDeg(double d) {
  d = std::fmod(d, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d <= -180.0) d += 360.0;
  return d;
}

TEST(Trajectory, RandomRotationsAreUniform) {
  // For the Haar measure on SO(3), E[R] = 0 and E[R_ij^2] = 1/3 (the columns are
  // uniform unit vectors). With n = 20000: standard error of a mean entry ~ 0.004,
  // of a mean square ~ 0.002.
  Rng rng(501);
  const int n = 20000;
  Mat3 mean = Mat3::Zero(), mean_sq = Mat3::Zero();
  double mean_trace = 0.0;
  for (int s = 0; s < n; ++s) {
    const Mat3 r = RandomRotation(rng);
    ASSERT_LT((r.transpose() * r - Mat3::Identity()).norm(), 1e-12);
    ASSERT_NEAR(r.determinant(), 1.0, 1e-12);
    mean += r;
    mean_sq += r.cwiseProduct(r);
    mean_trace += r.trace();
  }
  mean /= n;
  mean_sq /= n;
  mean_trace /= n;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(mean(i, j), 0.0, 0.02) << i << "," << j;
      EXPECT_NEAR(mean_sq(i, j), 1.0 / 3.0, 0.01) << i << "," << j;
    }
  // Trace = 1 + 2 cos(angle); uniform rotations have E[trace] = 0 (a biased sampler,
  // e.g. uniform Euler angles, gives a different law for the angle).
  EXPECT_NEAR(mean_trace, 0.0, 0.03);
}

TEST(Trajectory, RandomAttitudePosesAreConsistentAndInTheCube) {
  TrajectoryConfig c;
  c.kind = TrajectoryKind::kRandomAttitude;
  c.rate_hz = 4.0;
  c.center_m = Vec3(10, -5, 2);
  c.spread_m = 3.0;
  Rng rng(502);
  const auto poses = GenerateTrajectory(c, 500, rng);
  ASSERT_EQ(poses.size(), 500u);
  for (std::size_t s = 0; s < poses.size(); ++s) {
    const Pose& p = poses[s];
    EXPECT_DOUBLE_EQ(p.t_s, static_cast<double>(s) / 4.0);
    EXPECT_LT((BodyToNed(p.attitude) - p.body_to_ned).norm(), 1e-9) << "sample " << s;
    EXPECT_LE((p.position_m - c.center_m).cwiseAbs().maxCoeff(), 3.0) << "sample " << s;
  }
  // Zero spread: the array stays at the centre.
  c.spread_m = 0.0;
  Rng rng2(503);
  for (const auto& p : GenerateTrajectory(c, 50, rng2)) EXPECT_EQ(p.position_m, c.center_m);
}

TEST(Trajectory, SameSeedSameTrajectory) {
  TrajectoryConfig c;
  c.spread_m = 2.0;
  Rng a(504), b(504), other(505);
  const auto pa = GenerateTrajectory(c, 100, a), pb = GenerateTrajectory(c, 100, b),
             pc = GenerateTrajectory(c, 100, other);
  bool differs = false;
  for (std::size_t s = 0; s < pa.size(); ++s) {
    EXPECT_EQ(pa[s].body_to_ned, pb[s].body_to_ned);
    EXPECT_EQ(pa[s].position_m, pb[s].position_m);
    EXPECT_EQ(pa[s].t_s, pb[s].t_s);
    if (pa[s].body_to_ned != pc[s].body_to_ned) differs = true;
  }
  EXPECT_TRUE(differs);
}

TEST(Trajectory, ManeuverStaysWithinAmplitudesAndVisitsAllHeadings) {
  TrajectoryConfig c;
  c.kind = TrajectoryKind::kManeuver;
  c.rate_hz = 10.0;
  c.roll_amplitude_deg = 15.0;
  c.pitch_amplitude_deg = 8.0;
  c.yaw_amplitude_deg = 5.0;
  c.period_s = 4.0;
  c.cycles = 2;
  c.speed_mps = 1.5;
  const std::size_t n = 2000;  // pattern: 12 segments x 8 s = 96 s = 960 samples
  Rng rng(506);
  const auto poses = GenerateTrajectory(c, n, rng);
  ASSERT_EQ(poses.size(), n);
  std::set<int> headings;
  double max_roll = 0, max_pitch = 0, max_yaw_dev = 0;
  for (std::size_t s = 0; s < n; ++s) {
    const Pose& p = poses[s];
    const double heading = 90.0 * std::round(p.attitude.yaw_deg / 90.0);
    const double yaw_dev = WrapTrajectoryDeg(p.attitude.yaw_deg - heading);
    headings.insert(static_cast<int>(std::lround(heading)) % 360);
    EXPECT_LE(std::fabs(p.attitude.roll_deg), c.roll_amplitude_deg + 1e-12) << "sample " << s;
    EXPECT_LE(std::fabs(p.attitude.pitch_deg), c.pitch_amplitude_deg + 1e-12) << "sample " << s;
    EXPECT_LE(std::fabs(yaw_dev), c.yaw_amplitude_deg + 1e-12) << "sample " << s;
    // One axis oscillates at a time.
    const int active = (p.attitude.roll_deg != 0) + (p.attitude.pitch_deg != 0) + (std::fabs(yaw_dev) > 1e-12);
    EXPECT_LE(active, 1) << "sample " << s;
    EXPECT_LT((BodyToNed(p.attitude) - p.body_to_ned).norm(), 1e-12) << "sample " << s;
    max_roll = std::max(max_roll, std::fabs(p.attitude.roll_deg));
    max_pitch = std::max(max_pitch, std::fabs(p.attitude.pitch_deg));
    max_yaw_dev = std::max(max_yaw_dev, std::fabs(yaw_dev));
    // The vehicle is level apart from the oscillations: it moves horizontally.
    if (s > 0) {
      EXPECT_NEAR(p.position_m.z(), poses[s - 1].position_m.z(), 1e-12);
    }
  }
  EXPECT_EQ(headings, (std::set<int>{0, 90, 180, 270}));
  // The oscillations reach (nearly) their amplitudes.
  EXPECT_GT(max_roll, 0.95 * c.roll_amplitude_deg);
  EXPECT_GT(max_pitch, 0.95 * c.pitch_amplitude_deg);
  EXPECT_GT(max_yaw_dev, 0.95 * c.yaw_amplitude_deg);

  // Within one leg the vehicle runs at speed_mps along its heading.
  for (std::size_t s = 1; s < 200; ++s) {  // first leg: heading 0, 24 s
    const Vec3 step = poses[s].position_m - poses[s - 1].position_m;
    EXPECT_LT((step - Vec3(c.speed_mps / c.rate_hz, 0, 0)).norm(), 1e-9) << "sample " << s;
  }
}

TEST(Trajectory, SurveyIsLevelOnTwoOpposedHeadings) {
  TrajectoryConfig c;
  c.kind = TrajectoryKind::kSurvey;
  c.rate_hz = 5.0;
  c.heading_deg = 30.0;
  c.speed_mps = 2.0;
  c.line_length_m = 40.0;
  c.line_spacing_m = 4.0;
  c.lines = 3;
  c.offset_m = -2.0;
  c.depth_m = 7.5;
  const std::size_t n = 400;  // 101 samples per line: 3 lines, then repeats
  Rng rng(507);
  const auto poses = GenerateTrajectory(c, n, rng);
  std::set<long> yaws;
  const Vec3 u(std::cos(30 * kDegToRad), std::sin(30 * kDegToRad), 0);
  const Vec3 v(-u.y(), u.x(), 0);
  for (std::size_t s = 0; s < n; ++s) {
    const Pose& p = poses[s];
    EXPECT_EQ(p.attitude.roll_deg, 0.0);
    EXPECT_EQ(p.attitude.pitch_deg, 0.0);
    yaws.insert(std::lround(p.attitude.yaw_deg * 1000.0));
    EXPECT_NEAR(p.position_m.z(), 7.5, 1e-12);
    // Cross-track position is offset_m + line * spacing; along-track within the line.
    const double cross = p.position_m.dot(v), along = p.position_m.dot(u);
    const double line = (cross - c.offset_m) / c.line_spacing_m;
    EXPECT_NEAR(line, std::round(line), 1e-9) << "sample " << s;
    EXPECT_GE(std::round(line), 0.0);
    EXPECT_LE(std::round(line), 2.0);
    EXPECT_LE(std::fabs(along), 0.5 * c.line_length_m + 1e-9) << "sample " << s;
    EXPECT_LT((BodyToNed(p.attitude) - p.body_to_ned).norm(), 1e-12);
    // Moving along the nose direction at speed_mps, within a line.
    if (s > 0 && std::fabs(poses[s - 1].position_m.dot(v) - cross) < 1e-9) {
      const Vec3 step = p.position_m - poses[s - 1].position_m;
      const Vec3 nose = p.body_to_ned * Vec3(1, 0, 0);
      EXPECT_LT((step - c.speed_mps / c.rate_hz * nose).norm(), 1e-9) << "sample " << s;
    }
  }
  EXPECT_EQ(yaws, (std::set<long>{30000, 210000}));

  // Without alternation every line is flown on the same heading.
  c.alternate = false;
  Rng rng2(508);
  for (const auto& p : GenerateTrajectory(c, n, rng2)) EXPECT_EQ(p.attitude.yaw_deg, 30.0);
}

TEST(Trajectory, KindNamesRoundTrip) {
  for (auto k : {TrajectoryKind::kRandomAttitude, TrajectoryKind::kManeuver, TrajectoryKind::kSurvey})
    EXPECT_EQ(TrajectoryKindFromString(ToString(k)), k);
  const std::string msg = InputErrorMessage([] { TrajectoryKindFromString("spiral"); });
  EXPECT_TRUE(Contains(msg, "spiral")) << msg;
  EXPECT_TRUE(Contains(msg, "random_attitude")) << msg;
}

TEST(Trajectory, ValidateNamesTheKey) {
  TrajectoryConfig c;
  EXPECT_NO_THROW(c.Validate("trajectory."));
  c.rate_hz = 0.0;
  EXPECT_TRUE(Contains(InputErrorMessage([&] { c.Validate("trajectory."); }), "trajectory.rate_hz"));
  c = TrajectoryConfig{};
  c.spread_m = -1.0;
  EXPECT_TRUE(Contains(InputErrorMessage([&] { c.Validate("trajectory."); }), "trajectory.spread_m"));
  c = TrajectoryConfig{};
  c.cycles = 0;
  EXPECT_TRUE(Contains(InputErrorMessage([&] { c.Validate("trajectory."); }), "trajectory.cycles"));
  c = TrajectoryConfig{};
  c.kind = TrajectoryKind::kSurvey;
  c.speed_mps = 0.0;
  EXPECT_TRUE(Contains(InputErrorMessage([&] { c.Validate("trajectory."); }), "trajectory.speed_mps"));
  c = TrajectoryConfig{};
  c.period_s = std::nan("");
  EXPECT_TRUE(Contains(InputErrorMessage([&] { c.Validate("trajectory."); }), "trajectory.period_s"));
}

}  // namespace
}  // namespace gradcomp
