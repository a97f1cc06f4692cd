// The arrays study's file (experiments/arrays.toml; issue 19): one vehicle, background,
// target and trajectory, seen by several arrays, calibrated in each mode at each noise
// level by each estimator (experiments/run/array_study.hpp runs it).
//
//   name, seed, samples (calibration, per case), validation_samples (noise-free, for
//   the compensation metric), noise_nT = [...], modes = ["constraint", "reference"],
//   array_centre_m = [x, y, z] (where every array's centroid sits in the body frame)
//   [[geometry]]  an array: layout = NAME with baseline_m, sensors, centre, axis, or
//                 positions_m = [[x, y, z], ...] with dimension (as gradcomp arrays --array)
//   [[source]]    the hull (model/array_simulator.hpp): position_m, polarisability_m3
//                 (induced, chi V), moment_Am2 (permanent); either or both
//   [background], [[target]], [trajectory], [estimators]: as in an experiment file
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "experiments/config/array_tables.hpp"
#include "experiments/config/estimator_specs.hpp"
#include "model/array_simulator.hpp"

namespace gradcomp {

struct ArrayStudyConfig {
  std::string file;
  std::string name = "arrays";
  std::uint64_t seed = 19;
  std::size_t samples = 600;
  std::size_t validation_samples = 300;
  std::vector<double> noise_nT = {0.0, 1.0};
  std::vector<Mode> modes = {Mode::kConstraint, Mode::kReference};
  std::vector<ArrayOptions> geometries;
  Vec3 array_centre_m = Vec3::Zero();
  HullVehicle vehicle;
  EarthField background;
  std::vector<Dipole> targets;
  TrajectoryConfig trajectory;
  std::vector<EstimatorSpec> estimators;
  std::vector<std::string> warnings;  // implausible values (not errors)
};

// Reads and validates the file: every key known, every geometry buildable (a degenerate
// one is refused with its condition number), every hull source clear of every array's
// sensors; InputError naming file, line and key.
ArrayStudyConfig LoadArrayStudy(const std::string& path);
// The file is an arrays study (it has [[geometry]] tables), not an experiment file.
// InputError for a file that is no TOML.
bool IsArrayStudyFile(const std::string& path);

}  // namespace gradcomp
