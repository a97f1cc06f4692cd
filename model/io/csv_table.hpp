// CSV files of named numeric columns, in the dialects spreadsheets write: ',' ';' or
// tab separators (detected from the header line), RFC 4180 quoting, an empty trailing
// column (a separator at the end of every line), decimal commas with ';' or tab
// separators, CRLF line endings, a UTF-8 byte-order mark, '#' comment lines before
// the header. Where reading would be a guess the reader refuses and names the option
// that reads the file.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "model/io/column_table.hpp"
#include "model/io/flight_source.hpp"

namespace gradcomp {

struct CsvDialect {
  char separator = 0;  // 0: detect from the header line; else ',', ';' or '\t'
  char decimal = 0;    // 0: detect ('.' unless ';'/tab-separated data use ','); else '.' or ','
};

// Separator and decimal mark of a file from its header and first data line; throws
// InputError (naming `source`, the line, the dialect and the --separator / --decimal
// option) when the header mixes separators or the numbers could be read two ways.
CsvDialect DetectCsvDialect(std::string_view header, std::string_view first_data, const std::string& source,
                            std::size_t header_line_no, CsvDialect requested = {});

// Splits one line into fields (RFC 4180: "a ""quoted"" field", separators inside
// quotes); throws InputError for an unterminated quote.
// A header's column names: InputError naming source, the line and the columns (1-based)
// for an empty name or one that appears twice. Linear in the number of names.
void CheckColumnNames(const std::vector<std::string>& names, const std::string& source, std::size_t line_no);

std::vector<std::string> SplitCsvLine(std::string_view line, char separator, const std::string& source,
                                      std::size_t line_no);

// Columns of numbers; an empty field, "nan" or "NA" is missing (NaN) and left to the
// mapping to report when it uses that column. Text that is not a number is NaN too,
// and recorded (ColumnTable::text_fields: file, line and column) for whoever reads that
// column to refuse; a text column no one reads (a note, a label) is no error. Throws
// InputError naming file and line for a row with more or fewer fields than the header,
// an empty or duplicated header name, or no data.
ColumnTable ReadCsvTable(const std::string& path, const CsvDialect& dialect = {});
// The file a chunk of rows at a time (flight_source.hpp).
std::unique_ptr<FlightSource> OpenCsvSource(const std::string& path, const CsvDialect& dialect, std::size_t chunk_rows);
ColumnTable ParseCsvTable(std::string_view text, const std::string& source, const CsvDialect& dialect = {});

// The same table read a chunk of rows at a time (gradcomp import): the constructor
// reads the header (and the first data line, for the dialect) and throws as
// ParseCsvTable does; Next parses the following rows with the same checks and
// messages (exact line numbers), so that the file is never held whole.
class CsvTableReader {
 public:
  CsvTableReader(const std::string& path, const CsvDialect& dialect = {});
  // `text` must outlive the reader.
  CsvTableReader(std::string_view text, const std::string& source, const CsvDialect& dialect = {});
  ~CsvTableReader();
  CsvTableReader(const CsvTableReader&) = delete;
  CsvTableReader& operator=(const CsvTableReader&) = delete;

  const std::vector<std::string>& names() const { return names_; }
  // Replaces chunk's rows (names, columns, line_of_row) with the next 1..max_rows data
  // rows; false when none is left. InputError for a bad row, or when the file has no
  // data row at all.
  bool Next(ColumnTable& chunk, std::size_t max_rows);

 private:
  struct Lines;
  void Begin(const std::string& source, const CsvDialect& requested);
  void ParseRow(std::size_t line_no, std::string_view line, ColumnTable& t) const;
  std::unique_ptr<Lines> lines_;
  std::string source_;
  CsvDialect dialect_;
  std::vector<std::string> names_;
  bool trailing_empty_ = false;
  std::size_t header_line_ = 0, rows_ = 0;
  std::string pending_;
  std::size_t pending_no_ = 0;
  bool has_pending_ = false;
};

}  // namespace gradcomp
