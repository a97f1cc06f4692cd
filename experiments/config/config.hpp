// The experiment file (SPEC "Experiment file"): scenario, calibration protocol,
// estimators and sweep. Also read as a scenario by simulate and as an array file.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <toml++/toml.h>
#include <vector>

#include "estimators/calibration_model.hpp"
#include "estimators/problem.hpp"
#include "experiments/config/trial_mode.hpp"
#include "model/array_simulator.hpp"
#include "model/gradiometer.hpp"
#include "model/recording.hpp"
#include "model/simulator.hpp"

namespace gradcomp {

// calibration.bounds: the box of theta the estimators honour (seed eq. 21 or none).
enum class BoundsChoice { kPaper, kNone };
const char* ToString(BoundsChoice b);                     // "paper", "none"
BoundsChoice BoundsChoiceFromString(const std::string& s);  // throws InputError
Bounds BoundsOf(BoundsChoice b);

struct CalibrationConfig {
  std::vector<TrialMode> modes = {TrialMode{}};  // calibration modes, in file order
  int samples = 50;                               // calibration set
  int test_samples = 100;                         // test set, after the calibration set
  BoundsChoice bounds = BoundsChoice::kPaper;  // "none" by default for the other models
  // calibration.model: what the estimators fit (estimators/calibration_model.hpp),
  // configured by [calibration.model_settings] (kept alive by configured_model).
  const CalibrationModel* model = &CoefficientsModel();
  std::shared_ptr<const CalibrationModel> configured_model;
};

// [recording]: every trial's data from a file instead of the simulator (a real flight
// segment, or a recording written elsewhere), read through a column mapping as
// `gradcomp import` reads it. The first train_fraction of its rows are the calibration
// rows, the rest the test rows (calibration.samples and test_samples follow from it).
// Only for models of a scalar magnetometer (tolles-lawson): the data hold no truth.
struct RecordingSourceConfig {
  std::string file;  // as resolved: relative paths are relative to the experiment file
  std::string map;   // a built-in mapping name or a mapping file; empty: the identity
  double train_fraction = 0.7;
  std::shared_ptr<const Recording> data;
};

// [localisation]: the localisation metric of every trial whose scenario has a target
// (run/localisation_metric.hpp): the target located before and after compensation.
struct LocalisationConfig {
  bool enabled = true;
  int window = 10;  // test samples per fit; 1: the closed form per sample
  // When set, the first target is moved to this distance (m) from the world origin
  // (the trajectory's centre) along its direction: a scalar key a sweep can vary.
  std::optional<double> target_distance_m;
};

// [prior]: the calibration before the mission that the "+prior" modes update (issue 18,
// run/quiet_area_prior.hpp). The vehicle in a quiet area (the scenario without its
// targets) with its permanent fields B_i^h lower by hard_iron_drift_nT than in the
// mission (the drift after a power cycle or a knock), calibrated on `samples` rows of
// its own by `estimator`, with everything a quiet area gives: the mode's model in the
// reference mode (the area's tensor is known) or, for the sensors' model, in the
// integrated mode (its intensity is known). Its estimate and covariance are the prior.
struct PriorConfig {
  int samples = 200;
  std::string estimator = "lls";
  std::array<Vec3, 4> hard_iron_drift_nT = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
};

// [[source]] (issue 19): the vehicle as point sources in its hull, which can carry any
// array of [array] (a layout preset or N positions, placed with its centroid at
// array_centre_m in the body frame). The trials simulate that array
// (model/array_simulator.hpp) and calibrate its per-baseline coefficients (model
// array-coefficients of that geometry, in each trial's mode; run/hull_trial.hpp).
struct HullArrayConfig {
  ArrayOptions options;           // [array] as read
  ArrayGeometry geometry;         // as declared (its baselines)
  std::vector<Vec3> positions_m;  // placed in the body frame, sensor 1 first
  Vec3 array_centre_m = Vec3::Zero();
  HullVehicle vehicle;
};

struct EstimatorsConfig {
  std::vector<std::string> names;
  // Per-estimator option tables, [estimators.NAME], kept for the estimator layer.
  std::map<std::string, toml::table> options;
};

struct ExperimentConfig {
  std::string file;  // where it was read from
  std::string name = "experiment";
  std::uint64_t seed = 1;
  int repetitions = 1;
  double time_budget_s = 60.0;  // per estimator per trial
  Scenario scenario;
  CalibrationConfig calibration;
  LocalisationConfig localisation;
  std::optional<PriorConfig> prior;  // with a "+prior" mode only
  EstimatorsConfig estimators;
  std::optional<RecordingSourceConfig> recording;
  std::optional<HullArrayConfig> hull;  // with [[source]] tables: scenario's array and vehicle unused
  toml::table sweep;  // the raw [sweep] table (dotted key -> array of scalars)
  toml::table raw;    // the whole file as read (sweep values not applied)
  // Physical values outside their plausible range (model/plausibility.hpp): file, line,
  // key, value and the unit the number looks like; the commands print them.
  std::vector<std::string> warnings;

  std::size_t TotalSamples() const {
    return static_cast<std::size_t>(calibration.samples + calibration.test_samples);
  }
};

// A seed: every unsigned 64-bit integer, in decimal digits (0 ... 18446744073709551615 =
// 2^64 - 1). Anything else (a sign, a fraction, a larger number, text) is an InputError
// that begins with `what` (e.g. "--seed").
std::uint64_t ParseSeed(std::string_view text, const std::string& what);

// Reads and validates an experiment file; InputError names file, line and key.
ExperimentConfig LoadExperiment(const std::string& path);
// The same with calibration.model set to `model` (run --model): as if the file said it.
// InputError when the file's [sweep] varies calibration.model.
ExperimentConfig LoadExperiment(const std::string& path, const std::string& model);
// sweep_point: the table is one point of a [sweep] (ExpandSweep, without the [sweep]
// table): the checks of the whole sweep were made on the file (a [trajectory] knob must
// apply to the kind or to one of the kinds the sweep gives it) and are not repeated.
ExperimentConfig ParseExperiment(const toml::table& table, const std::string& file, bool sweep_point = false);

class TomlReader;  // experiments/config/toml_reader.hpp
// The tables an experiment shares with the arrays study (experiments/run/array_study.hpp):
// [background], the [[target]] list and [trajectory]. Implausible values append to
// `warnings`; impossible ones are InputError naming file, line and key. swept_kinds:
// the trajectory kinds a [sweep] gives (0 without one), so that a knob of one of them
// is accepted.
EarthField ParseBackground(TomlReader& r, std::vector<std::string>& warnings);
std::vector<Dipole> ParseTargets(const toml::array& targets, const std::string& file,
                                 std::vector<std::string>& warnings);
TrajectoryConfig ParseTrajectory(TomlReader& r, unsigned swept_kinds = 0);
// [estimators]: names = [...] and an options table per estimator (r reads `est`).
EstimatorsConfig ParseEstimators(const toml::table& est, TomlReader& r);

// Reads the [array] table of any TOML file (an experiment file works as one).
Gradiometer LoadArray(const std::string& path);
Gradiometer ParseArray(const toml::table& array_table, const std::string& file,
                       const std::string& prefix);

}  // namespace gradcomp
