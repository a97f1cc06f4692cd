// Reading a foreign flight-data file of any supported format and writing it as a
// gradcomp recording CSV (gradcomp import).
#pragma once

#include <memory>
#include <optional>
#include <string_view>
#include <vector>
#include <string>

#include "model/io/column_map.hpp"
#include "model/io/column_table.hpp"
#include "model/io/flight_source.hpp"
#include "model/io/csv_table.hpp"
#include "model/io/recording_csv.hpp"

namespace gradcomp {

enum class FlightFormat { kMat, kHdf5, kXyz, kCsv };

// The formats, one row each: what names and extensions say it, how its first bytes
// tell it, whether a pipe can hold it, and its readers (the whole file, or a chunk at
// a time: flight_source.hpp). A format is its reader file and a row here.
struct FlightFormatInfo {
  FlightFormat format;
  std::vector<std::string> names;       // what --format takes; the first is its name
  std::string label;                    // for messages ("MATLAB")
  std::vector<std::string> extensions;  // lower case, without the dot
  bool (*signature)(std::string_view head);  // the first bytes say it is this format; nullptr: never
  bool from_pipe;                            // text: readable from a stream, without looking first
  ColumnTable (*read)(const std::string& path, const CsvDialect& dialect);
  std::unique_ptr<FlightSource> (*open)(const std::string& path, const CsvDialect& dialect, std::size_t chunk_rows);
};
const std::vector<FlightFormatInfo>& FlightFormats();
const FlightFormatInfo& FormatInfo(FlightFormat format);

// From the extension, else from the first bytes (FlightFormats); InputError when it
// cannot tell.
FlightFormat DetectFlightFormat(const std::string& path);

// InputError saying what the file is and what to do instead, for a file of a format
// gradcomp does not read but can tell (by its extension, or the first bytes of a regular
// file): a spreadsheet, a Python pickle, Parquet, Arrow/Feather, a NumPy array file, or
// JSON (gradcomp's JSON files are coefficients). Nothing for any other file. Every
// reader of flight data and recordings calls this first.
void RefuseUnreadableFormat(const std::string& path);
// A format's name ("mat", "hdf5", "xyz", "csv"; FlightFormats) -> format; InputError
// otherwise.
FlightFormat FlightFormatFromString(const std::string& s);

ColumnTable ReadFlightFile(const std::string& path, std::optional<FlightFormat> format = std::nullopt,
                           const CsvDialect& dialect = {});

// Writes the table as a recording CSV (atomically; `comment` as a '#' line first).
// Numbers in shortest round-trip form.
void WriteImportedCsv(const std::string& path, const ImportedTable& t, const std::string& comment);

// The table as a recording in memory, as WriteImportedCsv then ReadRecordingCsv would
// give it (sensors beyond t.sensors NaN); InputError naming `source` when it has no
// complete vector sensor or a value is not finite.
Recording ToRecording(const ImportedTable& t, const std::string& source);

// Any flight-data file through a mapping (a built-in name or a mapping file; empty:
// the identity mapping), as a recording in memory: what `gradcomp import` would write.
Recording ReadMappedRecording(const std::string& path, const std::string& map);
// The same for a table already in memory (a Python DataFrame, a file read by
// ReadFlightFile), keeping only the rows of flight line `line` when given (the
// mapping's line_column). InputError naming `table.source` for what the mapping lacks.
Recording MappedRecording(const ColumnTable& table, const std::string& map, std::optional<double> line = std::nullopt);

// The recording every command takes: a recording CSV without a mapping is read by
// ReadRecordingCsv (every dialect, exact line numbers); any other file (MATLAB, HDF5,
// SGL XYZ) or a CSV with a mapping goes through ReadMappedRecording. The options hold
// for both: fewer complete sensors than opt.min_sensors is an InputError naming the
// file and the mapping, and with keep_lines the mapped columns become the header and
// the lines (numbers in shortest round-trip form), as import would have written them.
// opt.columns and opt.skip_bad_rows apply to recordings; a mapped file is read whole and
// refuses skip_bad_rows (InputError).
Recording ReadRecording(const std::string& path, const ReadOptions& opt = {}, const std::string& map = "");

}  // namespace gradcomp
