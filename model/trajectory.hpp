// Vehicle trajectories: where the array is and how it is turned, sample by sample.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "model/background.hpp"
#include "model/common.hpp"
#include "model/rng.hpp"

namespace gradcomp {

enum class TrajectoryKind { kRandomAttitude, kManeuver, kSurvey, kSmooth };
TrajectoryKind TrajectoryKindFromString(const std::string& s);  // throws InputError
const char* ToString(TrajectoryKind k);

struct TrajectoryConfig {
  TrajectoryKind kind = TrajectoryKind::kRandomAttitude;
  double rate_hz = 10.0;  // sample rate, all kinds

  // random_attitude: attitude uniform on SO(3); position uniform in a cube of
  // half-width spread_m around center_m (world NED, m).
  Vec3 center_m = Vec3::Zero();
  double spread_m = 0.0;

  // maneuver: on each cardinal heading (0, 90, 180, 270 deg), `cycles` sinusoidal
  // oscillations of roll, then pitch, then yaw, each of period period_s, while the
  // vehicle runs at speed_mps on that heading starting from center_m.
  double roll_amplitude_deg = 10.0;
  double pitch_amplitude_deg = 10.0;
  double yaw_amplitude_deg = 10.0;
  double period_s = 6.0;
  int cycles = 1;

  // smooth: smooth, rate-limited rotations for a well-sampled dB/dt (eddy currents):
  // roll = roll_amplitude_deg sin(2 pi t / T), pitch = pitch_amplitude_deg
  // sin(2 pi t / (phi T) + 1), yaw = heading_deg + yaw_amplitude_deg sin(2 pi t /
  // (phi^2 T) + 2), T = period_s, phi the golden ratio (incommensurate periods cover the
  // attitudes); position center_m + speed_mps t along heading_deg. Each angle's peak
  // rate 2 pi A / period must not exceed max_rate_deg_s (Validate).
  double max_rate_deg_s = 30.0;

  // survey: straight level lines on heading_deg (every other line reversed when
  // alternate), at speed_mps, lines of length line_length_m centred on the origin
  // along-track; line l passes the origin at cross-track offset_m + l * line_spacing_m,
  // at depth_m (NED z).
  double heading_deg = 0.0;
  double speed_mps = 2.0;
  double line_length_m = 100.0;
  double line_spacing_m = 5.0;
  int lines = 4;
  double offset_m = 5.0;
  double depth_m = 0.0;
  bool alternate = true;

  // Throws InputError naming the key (prefix + name) when a value is out of range.
  void Validate(const std::string& prefix) const;
};

struct Pose {
  double t_s = 0.0;
  Vec3 position_m = Vec3::Zero();  // array origin (sensor-frame origin) in world NED
  Attitude attitude;
  Mat3 body_to_ned = Mat3::Identity();
};

// n poses; patterns shorter than n samples repeat. Random draws come from rng.
std::vector<Pose> GenerateTrajectory(const TrajectoryConfig& cfg, std::size_t n, Rng& rng);
// Poses [first, first + n) of that trajectory: called for consecutive ranges with the
// same rng, the poses of one call for all of them (a trajectory made chunk by chunk).
std::vector<Pose> GenerateTrajectory(const TrajectoryConfig& cfg, std::size_t first, std::size_t n, Rng& rng);

// The smooth kind's pose at any time t (the simulator differentiates it in time).
Pose SmoothPose(const TrajectoryConfig& cfg, double t_s);

// Uniform random rotation (Shoemake's quaternion method).
Mat3 RandomRotation(Rng& rng);

}  // namespace gradcomp
