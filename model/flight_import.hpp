// Reading a foreign flight-data file of any supported format and writing it as a
// gradcomp recording CSV (gradcomp import).
#pragma once

#include <optional>
#include <string>

#include "model/column_map.hpp"
#include "model/column_table.hpp"
#include "model/csv_table.hpp"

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

}  // namespace gradcomp
