#include "model/trajectory.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <fmt/format.h>

namespace gradcomp {

TrajectoryKind TrajectoryKindFromString(const std::string& s) {
  if (s == "random_attitude") return TrajectoryKind::kRandomAttitude;
  if (s == "maneuver") return TrajectoryKind::kManeuver;
  if (s == "survey") return TrajectoryKind::kSurvey;
  if (s == "smooth") return TrajectoryKind::kSmooth;
  throw InputError(fmt::format(
      "unknown trajectory kind '{}'; expected random_attitude, maneuver, survey or smooth", s));
}

const char* ToString(TrajectoryKind k) {
  switch (k) {
    case TrajectoryKind::kRandomAttitude: return "random_attitude";
    case TrajectoryKind::kManeuver: return "maneuver";
    case TrajectoryKind::kSurvey: return "survey";
    case TrajectoryKind::kSmooth: return "smooth";
  }
  return "?";
}

namespace {
void RequirePositive(double v, const std::string& key) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw InputError(fmt::format("{}: expected a positive number, got {}", key, v));
}
void RequireNonNegative(double v, const std::string& key) {
  if (!(v >= 0.0) || !std::isfinite(v))
    throw InputError(fmt::format("{}: expected a non-negative number, got {}", key, v));
}
void RequireFinite(double v, const std::string& key) {
  if (!std::isfinite(v)) throw InputError(fmt::format("{}: expected a finite number, got {}", key, v));
}
}  // namespace

void TrajectoryConfig::Validate(const std::string& p) const {
  RequirePositive(rate_hz, p + "rate_hz");
  if (!center_m.allFinite()) throw InputError(p + "center_m: expected finite numbers");
  RequireNonNegative(spread_m, p + "spread_m");
  RequireFinite(roll_amplitude_deg, p + "roll_amplitude_deg");
  RequireFinite(pitch_amplitude_deg, p + "pitch_amplitude_deg");
  RequireFinite(yaw_amplitude_deg, p + "yaw_amplitude_deg");
  RequirePositive(period_s, p + "period_s");
  if (cycles < 1) throw InputError(fmt::format("{}cycles: expected at least 1, got {}", p, cycles));
  RequireFinite(heading_deg, p + "heading_deg");
  RequireNonNegative(speed_mps, p + "speed_mps");
  RequirePositive(line_length_m, p + "line_length_m");
  RequireNonNegative(line_spacing_m, p + "line_spacing_m");
  if (lines < 1) throw InputError(fmt::format("{}lines: expected at least 1, got {}", p, lines));
  RequireFinite(offset_m, p + "offset_m");
  RequireFinite(depth_m, p + "depth_m");
  RequirePositive(max_rate_deg_s, p + "max_rate_deg_s");
  if (kind == TrajectoryKind::kSmooth) {
    const double phi = 0.5 * (1.0 + std::sqrt(5.0));
    const double rates[3] = {2 * kPi * std::abs(roll_amplitude_deg) / period_s,
                             2 * kPi * std::abs(pitch_amplitude_deg) / (phi * period_s),
                             2 * kPi * std::abs(yaw_amplitude_deg) / (phi * phi * period_s)};
    const char* names[3] = {"roll_amplitude_deg", "pitch_amplitude_deg", "yaw_amplitude_deg"};
    for (int i = 0; i < 3; ++i)
      if (rates[i] > max_rate_deg_s)
        throw InputError(fmt::format("{}{}: peak rate {:.3g} deg/s exceeds {}max_rate_deg_s = {:g}", p, names[i],
                                     rates[i], p, max_rate_deg_s));
  }
  if (kind == TrajectoryKind::kSurvey && !(speed_mps > 0.0))
    throw InputError(p + "speed_mps: a survey needs a positive speed");
}

Mat3 RandomRotation(Rng& rng) {
  const double u1 = rng.Uniform(), u2 = rng.Uniform(), u3 = rng.Uniform();
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  Eigen::Quaterniond q(b * std::cos(2 * kPi * u3), a * std::sin(2 * kPi * u2),
                       a * std::cos(2 * kPi * u2), b * std::sin(2 * kPi * u3));
  return q.normalized().toRotationMatrix();
}

namespace {

Vec3 HeadingDirection(double heading_deg) {
  return Vec3(std::cos(heading_deg * kDegToRad), std::sin(heading_deg * kDegToRad), 0.0);
}

std::vector<Pose> RandomAttitudes(const TrajectoryConfig& c, std::size_t first, std::size_t n, Rng& rng) {
  std::vector<Pose> out(n);
  for (std::size_t s = first; s < first + n; ++s) {
    Pose& p = out[s - first];
    p.t_s = static_cast<double>(s) / c.rate_hz;
    p.body_to_ned = RandomRotation(rng);
    p.attitude = AttitudeFromRotation(p.body_to_ned);
    p.position_m = c.center_m;
    if (c.spread_m > 0.0)
      for (int i = 0; i < 3; ++i) p.position_m[i] += rng.Uniform(-c.spread_m, c.spread_m);
  }
  return out;
}

std::vector<Pose> Maneuver(const TrajectoryConfig& c, std::size_t first, std::size_t n) {
  const double segment_s = c.cycles * c.period_s;  // one axis on one heading
  const double pattern_s = 12.0 * segment_s;       // 4 headings x 3 axes
  std::vector<Pose> out(n);
  for (std::size_t s = first; s < first + n; ++s) {
    Pose& p = out[s - first];
    p.t_s = static_cast<double>(s) / c.rate_hz;
    const double tp = std::fmod(p.t_s, pattern_s);
    const int seg = std::min(11, static_cast<int>(tp / segment_s));
    const int heading_index = seg / 3, axis = seg % 3;
    const double tau = tp - seg * segment_s;
    const double wave = std::sin(2.0 * kPi * tau / c.period_s);
    const double heading = 90.0 * heading_index;
    p.attitude = Attitude{0.0, 0.0, heading};
    if (axis == 0) p.attitude.roll_deg = c.roll_amplitude_deg * wave;
    if (axis == 1) p.attitude.pitch_deg = c.pitch_amplitude_deg * wave;
    if (axis == 2) p.attitude.yaw_deg += c.yaw_amplitude_deg * wave;
    p.body_to_ned = BodyToNed(p.attitude);
    // Legs laid head to tail: each heading is flown for 3 segments.
    Vec3 pos = c.center_m;
    for (int h = 0; h < heading_index; ++h)
      pos += c.speed_mps * 3.0 * segment_s * HeadingDirection(90.0 * h);
    pos += c.speed_mps * (tp - 3.0 * segment_s * heading_index) * HeadingDirection(heading);
    p.position_m = pos;
  }
  return out;
}

std::vector<Pose> Survey(const TrajectoryConfig& c, std::size_t first, std::size_t n) {
  const double step_m = c.speed_mps / c.rate_hz;
  const auto per_line = static_cast<std::size_t>(std::floor(c.line_length_m / step_m)) + 1;
  const Vec3 u = HeadingDirection(c.heading_deg);
  const Vec3 v = HeadingDirection(c.heading_deg + 90.0);
  std::vector<Pose> out(n);
  for (std::size_t s = first; s < first + n; ++s) {
    Pose& p = out[s - first];
    p.t_s = static_cast<double>(s) / c.rate_hz;
    const std::size_t line = (s / per_line) % static_cast<std::size_t>(c.lines);
    const double along = -0.5 * c.line_length_m + static_cast<double>(s % per_line) * step_m;
    const bool reversed = c.alternate && (line % 2 == 1);
    const double cross = c.offset_m + static_cast<double>(line) * c.line_spacing_m;
    p.position_m = (reversed ? -along : along) * u + cross * v + Vec3(0, 0, c.depth_m);
    p.attitude = Attitude{0.0, 0.0, c.heading_deg + (reversed ? 180.0 : 0.0)};
    p.body_to_ned = BodyToNed(p.attitude);
  }
  return out;
}

std::vector<Pose> Smooth(const TrajectoryConfig& c, std::size_t first, std::size_t n) {
  std::vector<Pose> out(n);
  for (std::size_t s = first; s < first + n; ++s) out[s - first] = SmoothPose(c, static_cast<double>(s) / c.rate_hz);
  return out;
}

}  // namespace

Pose SmoothPose(const TrajectoryConfig& c, double t) {
  const double phi = 0.5 * (1.0 + std::sqrt(5.0));
  Pose p;
  p.t_s = t;
  p.attitude.roll_deg = c.roll_amplitude_deg * std::sin(2.0 * kPi * t / c.period_s);
  p.attitude.pitch_deg = c.pitch_amplitude_deg * std::sin(2.0 * kPi * t / (phi * c.period_s) + 1.0);
  p.attitude.yaw_deg = c.heading_deg + c.yaw_amplitude_deg * std::sin(2.0 * kPi * t / (phi * phi * c.period_s) + 2.0);
  p.body_to_ned = BodyToNed(p.attitude);
  p.position_m = c.center_m + c.speed_mps * t * HeadingDirection(c.heading_deg);
  return p;
}

std::vector<Pose> GenerateTrajectory(const TrajectoryConfig& cfg, std::size_t n, Rng& rng) {
  return GenerateTrajectory(cfg, 0, n, rng);
}

std::vector<Pose> GenerateTrajectory(const TrajectoryConfig& cfg, std::size_t first, std::size_t n, Rng& rng) {
  switch (cfg.kind) {
    case TrajectoryKind::kRandomAttitude: return RandomAttitudes(cfg, first, n, rng);
    case TrajectoryKind::kManeuver: return Maneuver(cfg, first, n);
    case TrajectoryKind::kSurvey: return Survey(cfg, first, n);
    case TrajectoryKind::kSmooth: return Smooth(cfg, first, n);
  }
  return {};
}

}  // namespace gradcomp
