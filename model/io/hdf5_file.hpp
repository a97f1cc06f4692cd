// HDF5 flight-data files (.h5) through the HDF5 C library, laid out as MagNav.jl's
// flight files are: one dataset per column.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "model/io/column_table.hpp"
#include "model/io/flight_source.hpp"

namespace gradcomp {

// Every numeric dataset becomes a column (N values, N > 1, rank 1 or N x 1) or a
// scalar (one value); datasets in groups are named by their path without the leading
// "/" ("group/name"). Numeric matrices are kept in `matrices`; they and non-numeric
// datasets are listed in `others`. Throws InputError when the file cannot be read.
ColumnTable ReadHdf5File(const std::string& path);
// The file a chunk of rows of the selected datasets at a time (flight_source.hpp).
std::unique_ptr<FlightSource> OpenHdf5Source(const std::string& path, const CsvDialect& dialect, std::size_t chunk_rows);

// The same file read a chunk of rows at a time (gradcomp import): the constructor lists
// the datasets as ReadHdf5File does (columns by name, scalars read, matrices only
// listed in `others`) without reading a column; Read takes rows of one column by a
// hyperslab, so that only the columns a mapping uses are read, a chunk at a time.
class Hdf5FlightReader {
 public:
  explicit Hdf5FlightReader(const std::string& path);
  ~Hdf5FlightReader();
  Hdf5FlightReader(const Hdf5FlightReader&) = delete;
  Hdf5FlightReader& operator=(const Hdf5FlightReader&) = delete;

  // Names, scalars and others; no rows.
  const ColumnTable& header() const { return header_; }
  // Rows of each column.
  const std::vector<std::size_t>& lengths() const { return lengths_; }
  // Rows [first, first + count) of column c; InputError when the dataset cannot be read.
  void Read(std::size_t c, std::size_t first, std::size_t count, double* out) const;

  struct Layout {
    int row_dim = 0;  // the dimension along the rows (1 for a 1 x N dataset)
  };

 private:
  std::int64_t file_;  // hid_t
  ColumnTable header_;
  std::vector<std::size_t> lengths_;
  std::vector<Layout> layouts_;
};

}  // namespace gradcomp
