// The arrays study (issue 19): one vehicle and target seen by several arrays, the
// per-baseline coefficients (estimators/array_model.hpp) calibrated in each mode at each
// noise level by each estimator, and what each geometry buys.
//
// Per geometry the array is placed with its centroid at array_centre_m (body frame); the
// hull (model/array_simulator.hpp) gives every sensor its interference, so the truth
// theta_true (TrueArrayCoefficients) is exact for the model. Per case (geometry, noise,
// mode): `samples` calibration samples (seed derived from the study's seed and the noise
// level only, so every array flies the same poses and draws the same noise stream) and
// `validation_samples` noise-free samples of the same trajectory (another stream).
//
// Metrics, over the validation samples, of the interference e_s = d_s - d_clean,s left
// after removing the estimate's ArrayInterference from the differences d_s:
//   - differences: 100 (1 - |e| / |e0|), e0 the interference before compensation, all
//     3 (N - 1) differences of every sample (what the array reads);
//   - tensor: the same on the fitted symmetric traceless tensor of the differences
//     (ArrayGeometry::FitTensorFromDifferences: what reaches the estimate of G).
// achievable: the metric of the projection of theta_true onto what the mode identifies
// (the row space of the calibration design, scaled coordinates): the minimum-norm
// least-squares estimate of noise-free data when the model is exact. reached: the
// estimator's. The bound: AnalyzeArrayMode at 1 nT on the calibration samples.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "experiments/config/array_study_config.hpp"

namespace gradcomp {

struct ArrayStudyGeometry {
  std::string name;
  int sensors = 0, dimension = 0;
  TensorObservability observability;
  double tensor_noise_nT_m = 0;  // sqrt(trace FitTensorCovariance) at 1 nT per sensor axis
};

struct ArrayStudyRow {
  std::string geometry;
  int sensors = 0;
  Mode mode = Mode::kConstraint;
  double noise_nT = 0;
  std::string estimator;
  std::string status;  // the estimator's (SolveStatus), or "no-equations"
  int rank = 0, unknowns = 0, equations_per_sample = 0;
  double achievable_differences_pct = 0, reached_differences_pct = 0;
  double achievable_tensor_pct = 0, reached_tensor_pct = 0;
  double crlb_k_rms_1nT = 0, crlb_b_rms_nT_1nT = 0;  // bound at 1 nT on what the mode identifies
};

struct ArrayStudyResult {
  std::vector<ArrayStudyGeometry> geometries;
  std::vector<ArrayStudyRow> rows;  // geometry, noise, mode, estimator order
};

// A geometry's scenario in the study: the array placed with its centroid at
// array_centre_m, the study's hull, background, targets and trajectory (noise 0).
ArrayScenario ArrayStudyScenario(const ArrayStudyConfig& cfg, const ArrayGeometry& geometry);
// A geometry's calibration recording at sigma_nT as the study simulates it: `rows`
// samples from the stream DeriveSeed({seed, noise_index}) (the study's for its
// noise_nT[noise_index] and seed = cfg.seed), a comment saying so; t, attitude, b1x..bNz,
// gref_*, gtrue_*.
Recording ArrayStudyRecording(const ArrayStudyConfig& cfg, const ArrayGeometry& geometry, std::size_t noise_index,
                              double sigma_nT, std::size_t rows, std::uint64_t seed);

// progress (may be empty): one line per case as it finishes. recordings_dir (may be
// empty): each geometry's calibration recording at each noise level written there as
// an N-sensor HDF5 recording, GEOMETRY_NOISEnT.h5 (t, attitude, b1x..bNz, gref_*,
// gtrue_*), read back by ReadRecording with min_sensors = N.
ArrayStudyResult RunArrayStudy(const ArrayStudyConfig& cfg, const std::function<void(const std::string&)>& progress,
                               const std::string& recordings_dir = "");

// The files WriteArrayStudy writes.
inline constexpr const char* kArrayStudyFiles[] = {"summary.csv", "geometries.csv", "arrays.md"};
// summary.csv (one row per case), geometries.csv (what each geometry sees) and arrays.md
// (the README table) in out_dir, each written atomically once all are formatted.
void WriteArrayStudy(const ArrayStudyConfig& cfg, const ArrayStudyResult& result, const std::string& out_dir);
// The README table: per geometry and mode, what it measures, the rank, the achievable
// and (at the largest noise level) the reached tensor compensation per estimator, the
// bound on b and the fitted tensor's noise, both per 1 nT.
std::string ArrayStudyTable(const ArrayStudyConfig& cfg, const ArrayStudyResult& result);

}  // namespace gradcomp
