// The recording CSV (SPEC "Recording CSV"): the one reader every command uses (whole
// or in parts, for the chunked reader of recording_stream.hpp) and the writers.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "model/io/atomic_file.hpp"
#include "model/recording.hpp"
#include "model/simulator.hpp"

namespace gradcomp {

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
  // scalar: the samples carry the scalar magnetometer (f_nT, fref_nT columns);
  // geographic: their place on the globe (lat, lon, height_km, date columns: a
  // [background] model = "wmm").
  SimulatedCsvWriter(const std::string& path, bool scalar, const std::string& comment = "",
                     const std::array<Vec3, 4>* positions_m = nullptr, bool geographic = false);
  // Checks (CheckRecordable) and appends samples; `first` is the index of samples[0].
  void Append(const std::vector<SimulatedSample>& samples, std::size_t first);
  void Commit();

 private:
  // Rows [from, to) of samples as CSV lines, appended to out.
  void FormatRows(const std::vector<SimulatedSample>& samples, std::size_t from, std::size_t to,
                  fmt::memory_buffer& out) const;
  std::string path_;
  bool scalar_, geographic_;
  AtomicOutputFile file_;
  fmt::memory_buffer buf_;  // the header, until rows are written after it
  std::vector<fmt::memory_buffer> pieces_;  // one per piece of a chunk (Append)
};

}  // namespace gradcomp
