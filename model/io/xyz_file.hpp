// SGL-style XYZ flight files (the format of the public Flt1002..Flt1007 survey
// files): '/' comment lines, the last of which before the data names the columns;
// numbers in fixed-width, right-aligned columns; '*' or an empty field is missing.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "model/io/column_table.hpp"
#include "model/io/flight_source.hpp"

namespace gradcomp {

// Each data line becomes a row; line_of_row keeps its line number. A line splits
// into whitespace-separated fields when it has exactly as many as the header names,
// otherwise at the header's column boundaries (each column ends where its name ends),
// so that empty fields are seen. Lines starting with "Line " or "Tie " (Geosoft line
// statements) are skipped. Throws InputError naming file, line and column for a field
// that is neither a number nor missing, a line longer than the header's columns, no
// header or no data.
ColumnTable ReadXyzFile(const std::string& path);
// The file a chunk of rows at a time (flight_source.hpp); the dialect is CSV's, unused.
std::unique_ptr<FlightSource> OpenXyzSource(const std::string& path, const CsvDialect& dialect, std::size_t chunk_rows);
ColumnTable ParseXyz(std::string_view text, const std::string& source);

// The same file read a chunk of rows at a time (gradcomp import), with the same checks
// and messages (exact line numbers): the file is never held whole. The names are
// known once the first chunk is read (the header is the last comment line before
// the data).
class XyzFileReader {
 public:
  explicit XyzFileReader(const std::string& path);
  // `text` must outlive the reader.
  XyzFileReader(std::string_view text, const std::string& source);
  ~XyzFileReader();
  XyzFileReader(const XyzFileReader&) = delete;
  XyzFileReader& operator=(const XyzFileReader&) = delete;

  // Replaces chunk's rows (names, columns, line_of_row) with the next 1..max_rows data
  // rows; false when none is left. InputError for a bad line, no header or no data.
  bool Next(ColumnTable& chunk, std::size_t max_rows);
  const std::vector<std::string>& names() const { return names_; }

 private:
  struct Lines;
  std::unique_ptr<Lines> lines_;
  std::string source_, header_;
  std::size_t header_line_ = 0, rows_ = 0;
  std::vector<std::string> names_;
  std::vector<std::size_t> ends_;
  bool in_data_ = false;
};

}  // namespace gradcomp
