// Recording CSV (SPEC): the one reader every command uses, and the writer of simulate.
#pragma once

#include <optional>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "model/atomic_file.hpp"
#include "model/common.hpp"
#include "model/simulator.hpp"

namespace gradcomp {

// Most vector sensors a recording holds (the arrays of model/array_geometry.hpp).
inline constexpr int kMaxRecordingSensors = 16;

struct Recording {
  std::string source;  // file name, for messages
  std::size_t rows = 0;
  // b1x,b1y,b1z,...,bNz per row (nT): rows x BWidth(), row-major. Sensors beyond
  // `sensors` (only with ReadOptions::min_sensors < 4) are absent from the file and hold
  // NaN. More than four sensors (up to kMaxRecordingSensors) are read when a command
  // asks for them (ReadOptions::min_sensors) and made by the array simulator
  // (model/array_simulator.hpp).
  std::vector<double> b_nT;
  int sensors = 4;  // vector sensors 1..sensors present
  // Values per row of b_nT: 12 (four sensors, NaN beyond `sensors`), or 3 N for N > 4.
  std::size_t BWidth() const { return 3 * static_cast<std::size_t>(sensors > 4 ? sensors : 4); }
  bool has_gref = false, has_gtrue = false, has_t = false, has_attitude = false;
  bool has_f = false;            // a scalar magnetometer column f_nT
  std::vector<double> f_nT;      // rows (nT)
  bool has_fref = false;         // fref_nT: the interference-free total field (simulated truth)
  std::vector<double> fref_nT;   // rows (nT)
  // f1_nT..f4_nT: the field's magnitude at each vector sensor (e.g. a scalar
  // magnetometer beside each fluxgate), rows x 4.
  bool has_f_sensors = false;
  std::vector<double> f_sensors_nT;
  double FSensor(std::size_t s, int sensor) const { return f_sensors_nT[4 * s + static_cast<std::size_t>(sensor)]; }
  std::vector<double> gref;      // rows x 9 (nT/m)
  std::vector<double> gtrue;     // rows x 9 (nT/m)
  std::vector<double> t_s;       // rows
  std::vector<double> attitude;  // rows x 3: roll, pitch, yaw (deg)
  // Only with ReadOptions::keep_lines: the header and each data row as written
  // (without line ending), so that compensate can keep every input column.
  std::string header_line;
  std::vector<std::string> lines;
  // The '#' comment lines before the header, as written (without line ending).
  std::vector<std::string> comments;
  // The array the recording was made with, when a comment line says so
  // ("# array positions_m = [[x, y, z], ...]", 2 to 16 sensors in m, sensor 1 first;
  // simulate and the arrays study write it).
  bool has_array = false;
  std::vector<Vec3> array_positions_m;
  // Only with ReadOptions::skip_bad_rows: the data rows left out for a bad value or a
  // wrong field count, and the messages of the first kSkippedListed of them (the
  // message a read without skipping would have thrown: file, line, column).
  std::size_t skipped_rows = 0;
  std::vector<std::string> skipped;
  static constexpr std::size_t kSkippedListed = 10;

  const double* Row(std::size_t s) const { return b_nT.data() + BWidth() * s; }
  Vec3 B(std::size_t s, int sensor) const {  // sensor 0..sensors - 1
    const double* p = Row(s) + 3 * sensor;
    return Vec3(p[0], p[1], p[2]);
  }
  Mat3 Gref(std::size_t s) const { return TensorAt(gref, s); }
  Mat3 Gtrue(std::size_t s) const { return TensorAt(gtrue, s); }
  // Rows [first, first + count) as a new recording (keeps lines when present).
  Recording Slice(std::size_t first, std::size_t count) const;

 private:
  static Mat3 TensorAt(const std::vector<double>& v, std::size_t s);
};

// The per-row value vectors of a recording (b_nT, gref, gtrue, t_s, attitude, f_nT,
// fref_nT, f_sensors_nT) with their values per row in rec (b_nT: rec.BWidth()): one
// table for the code that copies, clears or joins rows.
struct RowVector {
  std::vector<double> Recording::*values;
  std::size_t width;
};
std::array<RowVector, 8> RowVectors(const Recording& rec);

// The optional column groups of a recording, as a mask (ReadOptions::columns).
enum ColumnGroup : unsigned {
  kColumnsTime = 1,      // t
  kColumnsAttitude = 2,  // roll, pitch, yaw
  kColumnsGref = 4,      // gref_*
  kColumnsGtrue = 8,     // gtrue_*
  kColumnsF = 16,        // f_nT
  kColumnsFref = 32,     // fref_nT
  kColumnsFSensors = 64,  // f1_nT..f4_nT
  kAllColumnGroups = 127,
};

struct ReadOptions {
  bool keep_lines = false;
  // The optional groups a command reads; the others are ignored as unknown columns
  // are (neither parsed nor checked: a 'nan' in a column the command does not use is
  // no error) and their has_* flags stay false.
  unsigned columns = kAllColumnGroups;
  // Leave out data rows with a bad value or a wrong field count instead of refusing
  // the file; Recording::skipped_rows counts them, Recording::skipped names the first.
  bool skip_bad_rows = false;
  // Fewest vector sensors a command needs (1..kMaxRecordingSensors): a one-sensor model
  // (Tolles-Lawson) reads recordings with b1x,b1y,b1z only, an N-sensor array's b1x..bNz.
  // Sensors present must be 1..k, complete; beyond max(4, min_sensors) they are unknown
  // columns, ignored.
  int min_sensors = 4;
};

// Throws InputError with file, line and column on any bad input: missing required
// column, duplicated header name, non-numeric, NaN/Inf or out-of-range value (|x| > 1e9
// in a field or tensor column), short or long row, empty file or no data rows.
// Optional column f_nT (a scalar magnetometer, nT) is read into f_nT when present, and
// fref_nT (its interference-free truth, as simulate writes it) into fref_nT, and the
// group f1_nT..f4_nT (the magnitude at each sensor, all four or none) into f_sensors_nT.
// Spreadsheet exports are read too: ';' or tab separators (detected from the header),
// RFC 4180 quoted names and fields, an empty trailing column, decimal commas with ';'
// or tab separators; where that would be a guess (mixed separators, a number that
// could hold a thousands separator) the message names the dialect and the import
// options that read it. With keep_lines such files' lines are kept in the plain
// dialect. Accepts a UTF-8 byte-order mark, CRLF line endings, '#' comment lines before the
// header, blank lines, any column order and unknown columns.
Recording ReadRecordingCsv(const std::string& path, const ReadOptions& opt = {});
// The same from text already in memory; `source` names it in messages.
Recording ParseRecordingCsv(std::string_view text, const std::string& source,
                            const ReadOptions& opt = {});

// v.reserve(n) and, for buffers of 4 MiB or more, transparent huge pages asked for
// before the first touch: fresh memory costs one page fault per 4 KiB page otherwise.
void ReserveLarge(std::vector<double>& v, std::size_t n);

// The reader in parts, for reading a recording chunk by chunk (recording_stream.hpp):
// the comments and header of a recording CSV in the plain dialect, then any range of
// its data lines, with the file's line numbers in messages.
class CsvRecordingParser {
 public:
  // Reads the '#' comments and the header (InputError as ReadRecordingCsv). `text`
  // must outlive the parser.
  CsvRecordingParser(std::string_view text, const std::string& source, const ReadOptions& opt);
  // The recording's columns, comments and array, without rows.
  const Recording& header() const { return header_; }
  // The text after the header line, and the header's line number (1-based).
  std::string_view data() const { return data_; }
  std::size_t header_line_no() const { return header_line_no_; }
  // Appends the data rows of `lines` (whole lines of the file; the first is line
  // line_no_before + 1) to `out`, a copy of header() or of a recording so filled.
  // `rows_hint`, when known, is the number of data rows in `lines` (for the reserve;
  // 0: counted).
  void ParseRows(std::string_view lines, std::size_t line_no_before, Recording& out,
                 std::size_t rows_hint = 0) const;
  // The same from columns already numbers (a binary recording): columns[c] holds
  // `count` values of header column c (nullptr: a column the recording ignores), rows
  // first_row.. (0-based) of the file; messages name the row and the column.
  void AppendColumns(const std::vector<const double*>& columns, std::size_t count, std::size_t first_row,
                     Recording& out) const;
  const std::vector<std::string>& names() const { return names_; }
  // Whether header column c is read (not ignored).
  bool Reads(std::size_t c) const { return (targets_[c] >> 8) != 0; }

 private:
  // AppendColumns' fast path: when every value read is good, the columns scattered into
  // rec's rows whole (true); false, with rec untouched, when some value is bad.
  bool ScatterColumns(const std::vector<const double*>& columns, std::size_t count, Recording& rec) const;
  Recording header_;
  std::vector<std::string> names_;
  std::vector<std::uint16_t> targets_;  // where each column goes (slot << 8 | index)
  ReadOptions opt_;
  std::string_view data_;
  std::size_t header_line_no_ = 0;
};

// A spreadsheet dialect (';' or tab separators, quotes, decimal commas, an empty
// trailing column) rewritten line by line into the plain one, keeping line numbers;
// empty when the text is plain already.
std::string NormalizeRecordingDialect(std::string_view text, const std::string& source);

// A recording in memory from simulated samples, as simulate would write and the reader
// would read it (t, attitude, b, gref, gtrue; f_nT and fref_nT with a scalar magnetometer).
Recording ToRecording(const std::vector<SimulatedSample>& samples, const std::string& source);

// Columns: t, roll, pitch, yaw, b1x..b4z, gref_xx..gref_zz, gtrue_xx..gtrue_zz, and
// f_nT, fref_nT when the samples have a scalar magnetometer (f_nT not NaN).
// Written atomically; numbers in shortest round-trip form (byte-identical per seed).
// With positions_m, a comment line records the array (ArrayComment).
void WriteRecordingCsv(const std::string& path, const std::vector<SimulatedSample>& samples,
                       const std::string& comment = "", const std::array<Vec3, 4>* positions_m = nullptr);

// The columns a recording's file holds, in file order (t, roll, pitch, yaw, b1x..bNz,
// gref_*, gtrue_*, f_nT, fref_nT, f1_nT..f4_nT, those it has): one table for the writers.
// Each column's values: rec.*member[row * width + index].
struct RecordingColumn {
  std::string name;
  std::vector<double> Recording::*member;
  std::size_t width, index;
};
std::vector<RecordingColumn> RecordingColumnsOf(const Recording& rec);

// A recording as a CSV (its comments, then RecordingColumnsOf), numbers in shortest
// round-trip form, written atomically: what ReadRecording reads back bit for bit.
void WriteRecordingCsv(const std::string& path, const Recording& rec);

// InputError naming `path` and the sample when a value is beyond what a recording
// holds (not finite, or |x| > 1e9 in a field or tensor column): what the writers check.
// `first`: the index of samples[0] in the recording (messages count samples from 1).
void CheckRecordable(const std::string& path, const std::vector<SimulatedSample>& samples, std::size_t first = 0);

// WriteRecordingCsv chunk by chunk: the header at construction, rows as they come
// (through a bounded buffer), the file in place at Commit (absent if never committed).
class SimulatedCsvWriter {
 public:
  // scalar: the samples carry the scalar magnetometer (f_nT, fref_nT columns).
  SimulatedCsvWriter(const std::string& path, bool scalar, const std::string& comment = "",
                     const std::array<Vec3, 4>* positions_m = nullptr);
  // Checks (CheckRecordable) and appends samples; `first` is the index of samples[0].
  void Append(const std::vector<SimulatedSample>& samples, std::size_t first);
  void Commit();

 private:
  // Rows [from, to) of samples as CSV lines, appended to out.
  void FormatRows(const std::vector<SimulatedSample>& samples, std::size_t from, std::size_t to,
                  fmt::memory_buffer& out) const;
  std::string path_;
  bool scalar_;
  AtomicOutputFile file_;
  fmt::memory_buffer buf_;  // the header, until rows are written after it
  std::vector<fmt::memory_buffer> pieces_;  // one per piece of a chunk (Append)
};

// The comment text (without "# ") that records an array in a recording:
// "array positions_m = [[x, y, z], [x, y, z], [x, y, z], [x, y, z]]" in shortest
// round-trip form.
std::string ArrayComment(const std::array<Vec3, 4>& positions_m);
std::string ArrayComment(const std::vector<Vec3>& positions_m);
// Records an array of N positions in rec: has_array, array_positions_m and its comment
// line (replacing an earlier one), so that both writers carry it.
void SetRecordingArray(Recording& rec, const std::vector<Vec3>& positions_m);
// The recording's array when its comment gives exactly four positions (what the seed's
// four-sensor checks compare with); nullopt otherwise.
std::optional<std::array<Vec3, 4>> FourSensorArray(const Recording& rec);
// Largest distance (m) between corresponding sensors of two arrays.
double ArrayDistance(const std::array<Vec3, 4>& a, const std::array<Vec3, 4>& b);
// An array for messages: "[[x, y, z], ...]".
std::string FormatArray(const std::array<Vec3, 4>& positions_m);
std::string FormatArray(const std::vector<Vec3>& positions_m);

// "b1x" ... of sensor 0..kMaxRecordingSensors - 1 and axis 0..2.
std::string SensorColumnName(int sensor, int axis);
// Required column names in SPEC order.
const std::array<std::string, 12>& RequiredColumns();

}  // namespace gradcomp
