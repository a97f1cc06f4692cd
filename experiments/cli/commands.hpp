// The gradcomp subcommands, one file each. Each returns the process exit status;
// InputError (bad input) propagates to main, which prints it and exits with
// kExitBadInput; any other exception is an internal failure, kExitInternal.
#pragma once

#include <CLI/CLI.hpp>
#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "estimators/estimator.hpp"
#include "model/array_geometry.hpp"
#include "model/common.hpp"
#include "model/plausibility.hpp"
#include "model/recording.hpp"
#include "model/recording_stream.hpp"

namespace gradcomp::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitInternal = 1;  // an internal failure, or an estimator that failed
inline constexpr int kExitBadInput = 2;  // bad input: a message names file, line or key; nothing written

// Registers a subcommand on app; the returned function runs it when it was chosen.
using Runner = std::function<int()>;
Runner AddSimulate(CLI::App& app);
Runner AddCalibrate(CLI::App& app);
Runner AddCompensate(CLI::App& app);
Runner AddLocate(CLI::App& app);
Runner AddEstimators(CLI::App& app);
Runner AddModels(CLI::App& app);
Runner AddArrays(CLI::App& app);
Runner AddRun(CLI::App& app);
Runner AddMerge(CLI::App& app);
Runner AddAnalyze(CLI::App& app);
Runner AddTable(CLI::App& app);
Runner AddReport(CLI::App& app);
Runner AddImport(CLI::App& app);
Runner AddRerun(CLI::App& app);

// The message of a command-line parse error: an unknown command or option is named
// with the nearest valid one ("did you mean"), otherwise CLI11's message; both with
// where to find the valid ones.
std::string ExplainParseError(const CLI::App& app, int argc, const char* const* argv, const CLI::ParseError& e);

// The rows --first/--samples choose of a recording of `rows` rows: [first, first +
// count), default all; InputError naming the option when they are out of range.
struct RowRange {
  long long first = 0, count = 0;
};
RowRange SelectRows(std::size_t rows, std::optional<long long> first, std::optional<long long> samples);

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

// --prior FILE (calibrate, analyze): an earlier calibration's coefficients file as a
// Gaussian prior for `model` (estimators/prior.hpp; coefficients_io.hpp: PriorOf).
// For a gradiometer model its positions_m must be those of `array_positions_m`
// (named by array_flag, e.g. "--array a.toml"). InputError naming the file and key.
GaussianPrior LoadPrior(const std::string& path, const CalibrationModel& model, const std::string& array_flag,
                        const std::array<Vec3, 4>& array_positions_m);
// The data's noise sigma (nT) that weighs a prior: --sigma when given, else the prior
// calibration's own (its uncertainty.sigma_nT: the same sensors). InputError when that
// is not positive. *source receives where it came from.
double PriorSigma(const GaussianPrior& prior, std::optional<double> sigma, std::string* source);

// Prints a warning (stderr) for each field level of rows [first, first + count) of a
// recording that is nowhere near the Earth's field (model/plausibility.hpp): numbers
// in µT, gauss or pT read as nT.
void WarnFieldUnits(const RecordingFieldLevels& levels, const std::string& recording);
void WarnFieldUnits(const Recording& rec, std::size_t first, std::size_t count, const std::string& recording);
// The levels of rows summed in sufficient statistics (sensor 1 only; f_rms_nT NaN).
RecordingFieldLevels FieldLevelsOf(const ProblemStatistics& st);

// A recording a command reads: chunk by chunk (RecordingStream; its ForEachChunk may be
// called once) or whole (through a --map; the bad rows --skip-bad-rows left out are
// reported on stderr).
struct OpenedRecording {
  OpenedRecording(const std::string& path, const ReadOptions& ro, const std::string& map, bool streaming);
  std::optional<RecordingStream> stream;
  std::optional<Recording> whole;
  const Recording& header() const { return stream ? stream->header() : *whole; }
};

// Says on stderr how many bad rows --skip-bad-rows left out of a recording, and the
// messages of the first of them (nothing when none was).
void ReportSkippedRows(const Recording& rec, const std::string& recording);
// The help text of --skip-bad-rows, the same on every command.
inline constexpr const char* kSkipBadRowsHelp =
    "Leave out data rows with a bad value (not a number, nan, out of range) or a wrong number of fields in the "
    "columns this command reads, instead of refusing the file; says how many and which (--first/--samples count "
    "the rows kept)";

// The [array] table of a TOML file as an N-sensor array: layout = NAME with its options,
// or positions_m = [[x, y, z], ...] (array_study_config.hpp's ParseArrayOptions);
// InputError naming file and key.
ArrayOptions ReadArrayFile(const std::string& path);

// KEY=VALUE items of --set into estimator settings.
Settings ParseSettings(const std::vector<std::string>& kv);

// --array and --mode (empty: not given) against what a model reads: both required for a
// gradiometer model, refused for a model that carries its array and mode in its
// settings (CarriesArray), ignored with a warning for the others. InputError naming the
// command or the flag.
void CheckArrayAndModeFlags(const CalibrationModel& model, const std::string& array, const std::string& mode,
                            const char* command);

}  // namespace gradcomp::cli
