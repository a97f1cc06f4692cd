// Reading a foreign flight-data file of any supported format and writing it as a
// gradcomp recording CSV (gradcomp import).
#pragma once

#include <optional>
#include <string>

#include "model/column_map.hpp"
#include "model/column_table.hpp"
#include "model/csv_table.hpp"
#include "model/recording.hpp"

namespace gradcomp {

enum class FlightFormat { kMat, kHdf5, kXyz, kCsv };

// From the extension (.mat, .h5/.hdf5/.he5, .xyz, .csv/.txt/.tsv), else from the
// first bytes (MATLAB header, HDF5 signature, '/' comment line); InputError when it
// cannot tell.
FlightFormat DetectFlightFormat(const std::string& path);
// "mat", "hdf5", "xyz", "csv" -> format; InputError otherwise.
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
