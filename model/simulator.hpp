// Simulation of a gradiometer on a vehicle: trajectory -> true fields -> interference
// (seed eq. 8) -> noisy readings, with the truth tensors alongside.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "model/background.hpp"
#include "model/dipole.hpp"
#include "model/gradiometer.hpp"
#include "model/trajectory.hpp"
#include "model/vehicle.hpp"

namespace gradcomp {

struct NoiseConfig {
  double sigma_nT = 0.0;  // white Gaussian, per axis, per sensor
  std::optional<std::array<Vec3, 4>> bias_nT;  // constant per-sensor bias
};

struct Scenario {
  std::array<Vec3, 4> positions_m{};  // sensor positions in the body frame
  Vehicle vehicle;
  InducedDriver induced_driver = InducedDriver::kReferenceTotal;
  EarthField background;
  std::vector<Dipole> targets;
  TrajectoryConfig trajectory;
  NoiseConfig noise;
};

struct SimulatedSample {
  Pose pose;
  std::array<Vec3, 4> b_nT;  // measured fields B_i' (body frame)
  Mat3 gref;                 // difference algorithm on the interference-free, noise-free fields
  Mat3 gtrue;                // analytic tensor at the array centroid (body frame)
};

// n samples from `seed`. The trajectory and the noise draw from separate streams, so
// changing sigma_nT does not move the trajectory.
std::vector<SimulatedSample> Simulate(const Scenario& sc, std::size_t n, std::uint64_t seed);

// The true fields at the four sensors (body frame) for one pose.
std::array<Vec3, 4> TrueSensorFields(const Scenario& sc, const Pose& pose);

}  // namespace gradcomp
