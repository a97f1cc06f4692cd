// The compensation use case: one calibration applied to a recording, under `gradcomp
// compensate` and the Python module's compensate. A gradiometer model compensates
// every row on its own (seed eq. 18; the command streams them chunk by chunk); a model
// with rows of its own (tolles-lawson, array-coefficients) compensates the whole
// recording at once (its filter or its fit spans the rows). Both append named columns.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "experiments/results/coefficients_io.hpp"
#include "experiments/usecase/request.hpp"

namespace gradcomp {

class Compensator {
 public:
  // `source` names the file in messages and `option` how the front end passed it
  // ("--coeffs"). InputError naming it and the key for an unknown model, a bad setting
  // or (gradiometer models) a bad array.
  Compensator(CoefficientsFile file, std::string source, std::string option = "--coeffs");

  const CoefficientsFile& file() const { return file_; }
  const CalibrationModel& model() const { return *model_; }
  const std::string& source() const { return source_; }  // the coefficients file, as named
  // Seed eq. 18 row by row (CompensateRow); false: the whole recording at once.
  bool PerRow() const { return model_->UsesGradiometer(); }
  // Per-row models: the columns CompensateRow fills, gxx..gzz then gm_xx..gm_zz.
  // Others: the model's (known once a recording is compensated; see Compensate).
  static const std::vector<std::string>& TensorColumns();
  // What a recording must hold for the model (sensors, optional column groups).
  ReadOptions Reading() const;
  // Refuses (InputError) a recording whose '# array positions_m' comment, or the array
  // a caller names (`array`, when given), is not the calibration's; and a recording
  // that already has a column the compensation appends (`names`).
  void CheckRecording(const Recording& header, const std::string& recording, const std::vector<std::string>& names,
                      const std::optional<NamedArray>& array = std::nullopt) const;
  // Seed eq. 18 on row s of rec: *gm the measured tensor (difference algorithm), *g the
  // compensated one. rate: dB1'/dt of the row (NeedsRate models; zero otherwise).
  void CompensateRow(const Recording& rec, std::size_t s, const Vec3& rate, Mat3* g, Mat3* gm) const;
  // The same with parameters p of the model (its order and units) instead of the file's:
  // an online calibration's current ones (online.hpp).
  void CompensateRowWith(const Eigen::VectorXd& p, const Recording& rec, std::size_t s, const Vec3& rate, Mat3* g,
                         Mat3* gm) const;
  // The calibration's array (per-row models).
  const Gradiometer& gradiometer() const { return grad_; }

 private:
  // Seed eq. 18 on row s with the coefficients c (the coefficients model) or the
  // parameters p (any other model).
  void CompensateRowBy(const Coefficients& c, const Eigen::VectorXd& p, const Recording& rec, std::size_t s,
                       const Vec3& rate, Mat3* g, Mat3* gm) const;
  CoefficientsFile file_;
  std::string source_, option_;
  std::shared_ptr<const CalibrationModel> model_;
  Gradiometer grad_ = Gradiometer::Trirectangular(1.0);
};

// Every row of a recording in memory compensated: the appended columns' names and
// values (row-major). Per-row models: TensorColumns() (with dB1'/dt from the
// recording's t when the model needs it); the others: the model's CompensationColumns.
// The recording's array (its '# array positions_m' comment, or `array` when the caller
// knows it) must be the calibration's (InputError, as CheckRecording).
AppendedColumns Compensate(const Compensator& calibration, const Recording& rec,
                           const std::optional<NamedArray>& array = std::nullopt);

// A recording file compensated into a new file (`gradcomp compensate`): every input
// line and the appended columns (CSV), or for a per-row model and a .h5/.hdf5 `out` an
// HDF5 recording of the input's columns and the 18 tensor columns. Per-row models
// stream a recording under gradcomp's names chunk by chunk on every core (a few chunks
// in memory), written in file order and committed after the last row: a bad row
// anywhere leaves no output. InputError for bad input, nothing written.
struct OnlineSettings;  // online.hpp
struct CompensationRequest {
  RecordingInput recording;
  std::string coefficients;  // the coefficients file
  std::string array;         // an array file that must be the calibration's; empty: none
  std::string out;
  // Set: the coefficients follow the recording row by row (online.hpp), the whole
  // recording in memory; the appended columns then add drift_<parameter>.
  std::shared_ptr<const OnlineSettings> online;
};
struct CompensationReport {
  std::size_t rows = 0;
  bool has_gref = false;
  // Means over the rows of ||G_m - G_ref||_2 and ||G^ - G_ref||_2 (nT/m), with gref_*.
  double before_nT_m = 0, after_nT_m = 0;
  // A scalar model's figures of merit (std before and after, in band, improvement ratio).
  std::optional<ScalarFigures> figures;
  std::vector<std::string> lines;  // what the command prints
};
CompensationReport CompensateFile(const CompensationRequest& request, Reporter& reporter);

}  // namespace gradcomp
