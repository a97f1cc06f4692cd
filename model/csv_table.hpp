// CSV files of named numeric columns, in the dialects spreadsheets write: ',' ';' or
// tab separators (detected from the header line), RFC 4180 quoting, an empty trailing
// column (a separator at the end of every line), decimal commas with ';' or tab
// separators, CRLF line endings, a UTF-8 byte-order mark, '#' comment lines before
// the header. Where reading would be a guess the reader refuses and names the option
// that reads the file.
#pragma once

#include <string>
#include <string_view>

#include "model/column_table.hpp"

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
std::vector<std::string> SplitCsvLine(std::string_view line, char separator, const std::string& source,
                                      std::size_t line_no);

// Every column is numeric; an empty field, "nan" or "NA" is missing (NaN) and left to
// the mapping to report when it uses that column. Throws InputError naming file, line
// and column for text that is not a number, a row with more or fewer fields than the
// header, an empty or duplicated header name, or no data.
ColumnTable ReadCsvTable(const std::string& path, const CsvDialect& dialect = {});
ColumnTable ParseCsvTable(std::string_view text, const std::string& source, const CsvDialect& dialect = {});

}  // namespace gradcomp
