// MATLAB .mat files (v5 and v7.3) through matio, as MagNav.jl's test and flight data
// are stored.
#pragma once

#include <string>

#include "model/io/column_table.hpp"
#include "model/io/flight_source.hpp"

namespace gradcomp {

// Every real numeric variable becomes a column (N x 1 or 1 x N, N > 1) or a scalar
// (1 x 1); fields of structs are named "struct.field" (nested: "a.b.c"). Numeric
// matrices are kept in `matrices`; they and other variables (strings, cell arrays,
// complex numbers) are listed in `others` so that a mapping naming one is told what
// it is. Integer and single classes are
// converted to double. Throws InputError when the file cannot be opened or read.
ColumnTable ReadMatFile(const std::string& path);
// The file as a source of chunks (flight_source.hpp): read whole (matio reads each
// variable whole; a v5 file's compressed variables cannot be read in part), handed out
// a chunk at a time.
std::unique_ptr<FlightSource> OpenMatSource(const std::string& path, const CsvDialect& dialect, std::size_t chunk_rows);

}  // namespace gradcomp
