// What every use case (calibrate, compensate, analyze, locate) takes from a front end:
// how the front end spells its options in messages, where warnings go, the recording (a
// file or rows in memory) and the array (a file or positions). The command line and
// the Python module fill these; the checks, the messages and the flow are the use
// case's.
#pragma once

#include <array>
#include <optional>
#include <string>

#include "estimators/calibration_model.hpp"
#include "estimators/estimator.hpp"
#include "estimators/problem.hpp"
#include "model/gradiometer.hpp"
#include "model/plausibility.hpp"
#include "model/recording.hpp"
#include "model/io/recording_stream.hpp"

namespace gradcomp {

// How a front end names the request's options in messages: the command line's
// "--first", Python's "first=". One table, so that a message is written once.
struct OptionNames {
  std::string array, mode, first, samples, sigma, prior, intensity, settings, rank_tol, wmm_intensity;
  std::string array_forms;   // what an array may be given as
  std::string more_sensors;  // how to read more sensors of a file ({} the count); empty: automatic
  std::string latitude, longitude, height, date;  // the field use case's point
  static OptionNames CommandLine();
  static OptionNames Python();
  // An option with its value as the front end writes it ("--first 5", "first=5"), and
  // its name alone ("--prior", "prior").
  static std::string Spell(const std::string& option, const std::string& value);
  static std::string Bare(const std::string& option);
};

// Where a use case says what is not its result: warnings (the command line's stderr
// after "gradcomp: warning: ", Python's warnings module) and notes (a line the command
// prints on stdout as it happens, e.g. the condition number before a long solve).
class Reporter {
 public:
  virtual ~Reporter() = default;
  virtual void Warn(const std::string& message) = 0;
  virtual void Note(const std::string& message) = 0;
};

// Collects what was said, in order (Python, tests).
class CollectingReporter final : public Reporter {
 public:
  void Warn(const std::string& message) override { warnings.push_back(message); }
  void Note(const std::string& message) override { notes.push_back(message); }
  std::vector<std::string> warnings, notes;
};

// The recording a use case reads: a file (a recording CSV or HDF5, or any flight-data
// file through `map`) or rows already in memory (then `path` only names them).
struct RecordingInput {
  std::string path;
  std::string map;
  bool skip_bad_rows = false;
  const Recording* in_memory = nullptr;  // must outlive the call
  std::string Name() const { return in_memory ? in_memory->source : path; }
};

// The array of a gradiometer model: a TOML file with an [array] table, or the four
// sensor positions. Neither: not given.
struct ArrayInput {
  std::string path;
  std::optional<std::array<Vec3, 4>> positions_m;
  bool Given() const { return !path.empty() || positions_m.has_value(); }
  // "--array a.toml" / "array=a.toml", or the option alone for positions.
  std::string What(const OptionNames& names) const;
  Gradiometer Load() const;  // InputError naming the file and key
};

// What the use cases on a model's rows (calibrate, analyze) take alike: the rows, the
// model and its settings, the mode, the array, a prior and sigma, and how the front end
// names them.
struct ModelRequest {
  RecordingInput recording;
  std::string model = "coefficients";
  Settings settings;  // the model's keys (and, for calibrate, the estimator's), mixed
  std::optional<double> intensity_nT;
  // The scalar and integrated modes' magnitude per row from the World Magnetic Model at
  // the recording file's lat, lon, height_km and date columns (WithModelIntensity).
  bool intensity_from_wmm = false;
  std::string mode;  // empty: not given (a model without a gradiometer)
  ArrayInput array;
  std::optional<long long> first, samples;
  std::optional<double> sigma_nT;
  std::string prior;  // a coefficients file of an earlier calibration; empty: none
  OptionNames names = OptionNames::CommandLine();
};

// InputError naming the sigma option unless it is absent or a finite number >= 0.
void CheckSigma(const ModelRequest& q);
// InputError for rows in memory with fewer vector sensors than the model reads (a file
// is read with the model's ReadOptions::min_sensors, which refuses it there).
void CheckSensors(const ModelRequest& q, const Recording& rec, const CalibrationModel& model);

// The comma-separated fields of a line in the plain dialect (a recording's header or
// one of its kept lines), each trimmed of blanks.
std::vector<std::string> SplitFields(const std::string& line);

// A recording a use case reads: chunk by chunk (RecordingStream; its ForEachChunk may
// be called once) or whole (a --map, bad rows skipped, or rows in memory: then `whole`
// points at them). The bad rows skip_bad_rows left out are reported to `reporter`.
class OpenedRecording {
 public:
  OpenedRecording(const RecordingInput& in, const ReadOptions& ro, bool streaming, Reporter& reporter);
  OpenedRecording(const OpenedRecording&) = delete;  // `whole` may point into it
  OpenedRecording& operator=(const OpenedRecording&) = delete;
  std::optional<RecordingStream> stream;
  const Recording* whole = nullptr;
  const Recording& header() const { return stream ? stream->header() : *whole; }

 private:
  std::optional<Recording> read_;
};

// How many bad rows skip_bad_rows left out of a recording and the messages of the
// first of them, as one warning (nothing when none was).
void ReportSkippedRows(const Recording& rec, const std::string& recording, Reporter& reporter);
// A warning for each field level nowhere near the Earth's field (model/plausibility.hpp).
void WarnFieldUnits(const RecordingFieldLevels& levels, const std::string& recording, Reporter& reporter);
// The levels of rows summed in sufficient statistics (sensor 1 only; f_rms_nT NaN).
RecordingFieldLevels FieldLevelsOf(const ProblemStatistics& st);

// The recording with f1_nT..f4_nT set, on every row, to the World Magnetic Model's
// total intensity at the row's place and date (the file's lat, lon, height_km and date
// columns, as `gradcomp field FILE` reads them): the scalar and integrated modes then
// fit each row's magnitude to the model's instead of one constant, for a survey long
// enough that the Earth's field changes along it. InputError naming the option for a
// mode other than scalar or integrated, with intensity_nT, for a recording not read
// from a file under gradcomp's names (a mapping, memory, skipped rows), and naming the
// file for a missing column or a place outside the model.
Recording WithModelIntensity(const ModelRequest& q, Mode mode, const Recording& rec);
// Those refusals alone, before anything is read (nothing without intensity_from_wmm).
void CheckModelIntensity(const ModelRequest& q, Mode mode);

// The rows first/samples choose of a recording of `rows` rows: [first, first + count),
// default all; InputError naming the option when they are out of range.
struct RowRange {
  long long first = 0, count = 0;
};
RowRange SelectRows(std::size_t rows, std::optional<long long> first, std::optional<long long> samples,
                    const OptionNames& names);

// Refuses (InputError naming both and the largest sensor offset) two arrays that
// differ by more than 1 um in any sensor position: coefficients belong to one array.
struct NamedArray {
  std::string what;  // e.g. "--coeffs c.json", "the recording r.csv ('# array positions_m' comment)"
  std::array<Vec3, 4> positions_m;
};
void RefuseArrayMismatch(const NamedArray& a, const NamedArray& b);
// The same against a recording's '# array positions_m' comment (when it has one), which
// must give the four sensors of `other` (the seed's models read four).
void RefuseRecordedArrayMismatch(const Recording& header, const std::string& recording, const NamedArray& other);

// A request's model: the named one (the sensors' own model for the scalar and
// integrated modes, sensor_model.hpp's ModelForMode) configured by its keys of
// `settings`, and the rest of `settings` (the estimator's).
struct ResolvedModel {
  std::shared_ptr<const CalibrationModel> model;
  Settings estimator_settings;
  Mode mode = Mode::kReference;  // the mode given; kReference for models without one
};
// mode empty: not given. intensity_nT: the field's magnitude, a setting of the models
// that take it (InputError naming names.intensity for the others). Then the array and
// mode against what the model reads: both required for a gradiometer model, refused
// for a model that carries its own (CarriesArray), ignored with a warning otherwise.
// A command without an estimator (with_estimator false) passes every key to the model,
// which refuses those it does not know.
ResolvedModel ResolveModel(const std::string& name, const std::string& mode, const Settings& settings,
                           std::optional<double> intensity_nT, bool array_given, const OptionNames& names,
                           const char* command, Reporter& reporter, bool with_estimator = true);

}  // namespace gradcomp
