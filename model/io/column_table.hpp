// A table of named numeric columns as read from a foreign flight-data file (MATLAB,
// HDF5, SGL XYZ, CSV), before a column mapping turns it into a recording. Missing
// values are NaN; the readers say which rows of which columns they are.
#pragma once

#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "model/common.hpp"

namespace gradcomp {

struct ColumnTable {
  std::string source;  // file name, for messages
  // What a row is called in messages: "row" (1-based data row) or "line" (text line).
  std::string row_word = "row";
  std::vector<std::string> names;
  // columns[c][r]; NaN = missing. Binary formats may hold columns of different
  // lengths (a .mat file's trimmed signals beside the full ones); the mapping checks
  // that the columns it uses agree.
  std::vector<std::vector<double>> columns;
  // Text line of each row (text formats), for messages; empty for binary formats.
  std::vector<std::size_t> line_of_row;
  // Columns holding text somewhere (a note, a label), by column index: the message that
  // names the first such field (file, line, column, what it found). Their values there
  // are NaN. A column that is read (Numeric, RefuseText) is refused then; a column
  // no one reads is no error.
  std::map<std::size_t, std::string> text_fields;
  // Scalars found beside the columns (a .mat file's fs, an HDF5 file's dt, ...).
  std::map<std::string, double> scalars;
  // Numeric matrices (more than one row and column), column-major, by name.
  struct Matrix {
    std::size_t rows = 0, cols = 0;
    std::vector<double> data;  // data[c * rows + r]
    double operator()(std::size_t r, std::size_t c) const { return data[c * rows + r]; }
  };
  std::map<std::string, Matrix> matrices;
  // Variables that are neither a column, a scalar nor a numeric matrix: name -> "1000x18 matrix" etc.,
  // so that a mapping naming one can say what it found.
  std::map<std::string, std::string> others;

  // InputError with the message of column c's first text field, if it has one.
  void RefuseText(std::size_t c) const {
    const auto it = text_fields.find(c);
    if (it != text_fields.end()) throw InputError(it->second);
  }
  // Column c's numbers (RefuseText first).
  const std::vector<double>& Numeric(std::size_t c) const {
    RefuseText(c);
    return columns[c];
  }
  // Index of a column by exact name.
  std::optional<std::size_t> Find(const std::string& name) const {
    for (std::size_t c = 0; c < names.size(); ++c)
      if (names[c] == name) return c;
    return std::nullopt;
  }
  // The table without its rows: source, row_word, names, scalars and others (no
  // columns, lines or matrices), what a chunk reader hands out first.
  ColumnTable Header() const {
    ColumnTable h;
    h.source = source, h.row_word = row_word, h.names = names, h.scalars = scalars, h.others = others;
    return h;
  }
  // "row 12" or "line 15" for row r (0-based).
  std::string WhereRow(std::size_t r) const {
    const std::size_t n = r < line_of_row.size() ? line_of_row[r] : r + 1;
    return (r < line_of_row.size() ? std::string("line ") : row_word + " ") + std::to_string(n);
  }
};

}  // namespace gradcomp
