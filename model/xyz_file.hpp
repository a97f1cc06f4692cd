// SGL-style XYZ flight files (the format of the public Flt1002..Flt1007 survey
// files): '/' comment lines, the last of which before the data names the columns;
// numbers in fixed-width, right-aligned columns; '*' or an empty field is missing.
#pragma once

#include <string>
#include <string_view>

#include "model/column_table.hpp"

namespace gradcomp {

// Each data line becomes a row; line_of_row keeps its line number. A line splits
// into whitespace-separated fields when it has exactly as many as the header names,
// otherwise at the header's column boundaries (each column ends where its name ends),
// so that empty fields are seen. Lines starting with "Line " or "Tie " (Geosoft line
// statements) are skipped. Throws InputError naming file, line and column for a field
// that is neither a number nor missing, a line longer than the header's columns, no
// header or no data.
ColumnTable ReadXyzFile(const std::string& path);
ColumnTable ParseXyz(std::string_view text, const std::string& source);

}  // namespace gradcomp
