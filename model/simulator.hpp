// Simulation of a gradiometer on a vehicle: trajectory -> true fields -> interference
// (seed eq. 8) -> noisy readings, with the truth tensors alongside.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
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
  double f_sigma_nT = 0.0;  // white Gaussian on the scalar magnetometer (Vehicle::scalar)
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
  // The scalar magnetometer (only with Vehicle::scalar; else NaN): measured f and the
  // interference-free total field at sensor 1, |B_1|.
  double f_nT = std::numeric_limits<double>::quiet_NaN();
  double fref_nT = std::numeric_limits<double>::quiet_NaN();
  // With a [background] model = "wmm": where the vehicle is on the globe and when
  // (model/geographic_field.hpp), the recording's lat, lon, height_km and date; else NaN.
  double latitude_deg = std::numeric_limits<double>::quiet_NaN();
  double longitude_deg = std::numeric_limits<double>::quiet_NaN();
  double height_km = std::numeric_limits<double>::quiet_NaN();
  double decimal_year = std::numeric_limits<double>::quiet_NaN();
};

// n samples from `seed`. The trajectory, the sensor noise and the scalar
// magnetometer's noise draw from separate streams, so changing one sigma moves nothing
// else. The scalar magnetometer's eddy terms use per-sample derivatives of the whole
// series (MagNav.jl's fdm), as the model computes them on a segment.
std::vector<SimulatedSample> Simulate(const Scenario& sc, std::size_t n, std::uint64_t seed);

// The same samples handed to consume(first, samples) in order, chunk_rows at a time
// (the last chunk shorter), the chunk's vector reused: memory of one chunk, not of n
// samples (except with a scalar magnetometer, whose eddy terms need the whole series).
// consume may take the samples (swap them out for another vector, whose contents are
// then overwritten by the next chunk) instead of copying them.
void SimulateChunked(const Scenario& sc, std::size_t n, std::uint64_t seed, std::size_t chunk_rows,
                     const std::function<void(std::size_t first, std::vector<SimulatedSample>& samples)>& consume);

// The true fields at the four sensors (body frame) for one pose.
std::array<Vec3, 4> TrueSensorFields(const Scenario& sc, const Pose& pose);

}  // namespace gradcomp
