// gradcomp import a chunk of rows at a time (SPEC "import"): the flight-data file is
// read in chunks (CSV and SGL XYZ text parsed a chunk of lines at a time, HDF5 by
// hyperslabs of only the columns the mapping uses; a MATLAB file is read whole by
// matio and cut into chunks), each chunk mapped as ApplyColumnMap maps a whole table,
// and the rows written as they come to a temporary file renamed into place at the end.
// What ApplyColumnMap checks over all rows (the line selection's "no such line", the
// time's median step for the gap check, which error of several it reports) is carried
// from chunk to chunk, so that the output and the messages are those of the whole path.
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "model/io/column_map.hpp"
#include "model/io/column_table.hpp"
#include "model/io/csv_table.hpp"
#include "model/io/flight_import.hpp"

namespace gradcomp {

inline constexpr std::size_t kImportChunkRows = 65536;

// A flight-data file of any supported format, a chunk of rows at a time.
class FlightChunkReader {
 public:
  // Opens the file and reads what precedes the rows (the header; for text, the first
  // chunk too, as the XYZ header is only known at the first data line). Throws the
  // InputErrors ReadFlightFile throws for them.
  FlightChunkReader(const std::string& path, std::optional<FlightFormat> format, const CsvDialect& dialect = {},
                    std::size_t chunk_rows = kImportChunkRows);
  ~FlightChunkReader();
  FlightChunkReader(const FlightChunkReader&) = delete;
  FlightChunkReader& operator=(const FlightChunkReader&) = delete;

  // Names, scalars, others, row_word, source; no rows.
  const ColumnTable& header() const { return source_->header(); }
  // Rows of each column (binary formats, whose columns may differ in length); empty
  // for text, whose columns are of one length.
  const std::vector<std::size_t>& lengths() const { return source_->lengths(); }
  // Binary formats: read only these columns (the others stay empty in a chunk), rows
  // [0, rows). Text formats parse every column (the checks of a line are on all of it).
  void Select(const std::vector<std::size_t>& columns, std::size_t rows) { source_->Select(columns, rows); }
  // The next chunk: columns as header().names (selected ones filled), line_of_row for
  // text; first_row its first row's index in the file's rows. False at the end.
  bool Next(ColumnTable& chunk, std::size_t& first_row) { return source_->Next(chunk, first_row); }
  // Reads the rest of the file, so that an error in it is reported before one found in
  // the mapping, as when the file is read whole first.
  void Drain() { source_->Drain(); }

  const std::string& path() const { return path_; }
  FlightFormat format() const { return format_; }
  const CsvDialect& dialect() const { return dialect_; }
  std::size_t chunk_rows() const { return chunk_rows_; }

 private:
  std::string path_;
  FlightFormat format_;
  CsvDialect dialect_;
  std::size_t chunk_rows_;
  std::unique_ptr<FlightSource> source_;  // the format's (FlightFormats)
};

struct ImportSummary {
  std::vector<std::string> names;
  std::size_t rows = 0;
  int sensors = 0;
};

// Maps the reader's rows through `map` and writes them to `out` (a recording CSV with
// `comment` as a '#' line first, the bytes WriteImportedCsv writes; or for a .h5/.hdf5
// name an HDF5 recording, the datasets and comment WriteHdf5Columns writes), atomically:
// on any InputError nothing is left at `out`. The errors are ApplyColumnMap's, for the
// same row.
ImportSummary ImportFlightChunks(FlightChunkReader& reader, const ColumnMap& map, const ImportOptions& opt,
                                 const std::string& out, const std::string& comment);

}  // namespace gradcomp
