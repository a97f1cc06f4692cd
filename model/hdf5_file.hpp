// HDF5 flight-data files (.h5) through the HDF5 C library, laid out as MagNav.jl's
// flight files are: one dataset per column.
#pragma once

#include <string>

#include "model/column_table.hpp"

namespace gradcomp {

// Every numeric dataset becomes a column (N values, N > 1, rank 1 or N x 1) or a
// scalar (one value); datasets in groups are named by their path without the leading
// "/" ("group/name"). Numeric matrices are kept in `matrices`; they and non-numeric
// datasets are listed in `others`. Throws InputError when the file cannot be read.
ColumnTable ReadHdf5File(const std::string& path);

}  // namespace gradcomp
