#include "model/io/mat_file.hpp"

#include <algorithm>
#include <cstdint>
#include <fmt/format.h>
#include <matio.h>
#include <memory>

#include "model/common.hpp"
#include "model/io/mat_v5_check.hpp"

namespace gradcomp {

namespace {

struct MatCloser {
  void operator()(mat_t* m) const { Mat_Close(m); }
};
struct VarFreer {
  void operator()(matvar_t* v) const { Mat_VarFree(v); }
};

// Element i of a numeric variable as double; false for a class we do not convert.
bool ElementAsDouble(const matvar_t* v, std::size_t i, double* out) {
  const void* d = v->data;
  switch (v->class_type) {
    case MAT_C_DOUBLE: *out = static_cast<const double*>(d)[i]; return true;
    case MAT_C_SINGLE: *out = static_cast<const float*>(d)[i]; return true;
    case MAT_C_INT8: *out = static_cast<const std::int8_t*>(d)[i]; return true;
    case MAT_C_UINT8: *out = static_cast<const std::uint8_t*>(d)[i]; return true;
    case MAT_C_INT16: *out = static_cast<const std::int16_t*>(d)[i]; return true;
    case MAT_C_UINT16: *out = static_cast<const std::uint16_t*>(d)[i]; return true;
    case MAT_C_INT32: *out = static_cast<const std::int32_t*>(d)[i]; return true;
    case MAT_C_UINT32: *out = static_cast<const std::uint32_t*>(d)[i]; return true;
    case MAT_C_INT64: *out = static_cast<double>(static_cast<const std::int64_t*>(d)[i]); return true;
    case MAT_C_UINT64: *out = static_cast<double>(static_cast<const std::uint64_t*>(d)[i]); return true;
    default: return false;
  }
}

std::string Shape(const matvar_t* v) {
  std::string s;
  for (int k = 0; k < v->rank; ++k) s += fmt::format("{}{}", k ? "x" : "", v->dims[k]);
  return s;
}

void Collect(matvar_t* v, const std::string& name, ColumnTable& t) {
  if (v == nullptr) return;
  if (v->rank < 0 || (v->rank > 0 && v->dims == nullptr)) {
    t.others[name] = "unreadable variable";
    return;
  }
  if (v->class_type == MAT_C_STRUCT) {
    std::size_t n = 1;
    for (int k = 0; k < v->rank; ++k) n *= v->dims[k];
    if (n != 1) {
      t.others[name] = Shape(v) + " struct array";
      return;
    }
    const unsigned nf = Mat_VarGetNumberOfFields(v);
    char* const* fields = Mat_VarGetStructFieldnames(v);
    for (unsigned f = 0; f < nf; ++f)
      Collect(Mat_VarGetStructFieldByIndex(v, f, 0),
              name + "." + (fields && fields[f] ? std::string(fields[f]) : fmt::format("field{}", f + 1)), t);
    return;
  }
  std::size_t n = 1;
  for (int k = 0; k < v->rank; ++k) n *= v->dims[k];
  double probe = 0.0;
  const bool numeric = v->data != nullptr && n > 0 && !v->isComplex && ElementAsDouble(v, 0, &probe);
  if (!numeric) {
    const char* what = v->isComplex ? "complex" : v->class_type == MAT_C_CHAR ? "text" :
                       v->class_type == MAT_C_CELL ? "cell array" : "non-numeric";
    t.others[name] = Shape(v) + " " + what;
    return;
  }
  if (n == 1) {
    t.scalars[name] = probe;
    return;
  }
  const bool vector = v->rank == 2 && (v->dims[0] == 1 || v->dims[1] == 1);
  if (!vector) {
    t.others[name] = Shape(v) + " matrix";
    if (v->rank == 2) {
      ColumnTable::Matrix m;
      m.rows = v->dims[0];
      m.cols = v->dims[1];
      m.data.resize(n);
      for (std::size_t i = 0; i < n; ++i) ElementAsDouble(v, i, &m.data[i]);
      t.matrices[name] = std::move(m);
    }
    return;
  }
  std::vector<double> col(n);
  for (std::size_t i = 0; i < n; ++i) ElementAsDouble(v, i, &col[i]);
  t.names.push_back(name);
  t.columns.push_back(std::move(col));
}

}  // namespace

ColumnTable ReadMatFile(const std::string& path) {
  // Every size the file declares against its bytes, first: matio would read a truncated
  // file's missing samples as zeros, crash inside a cut header and allocate what a
  // damaged dimension claims.
  CheckMatV5Structure(path);
  std::unique_ptr<mat_t, MatCloser> mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  if (!mat)
    throw InputError(fmt::format("{}: cannot open as a MATLAB .mat file (v5 or v7.3)", path));
  ColumnTable t;
  t.source = path;
  while (true) {
    std::unique_ptr<matvar_t, VarFreer> v(Mat_VarReadNext(mat.get()));
    if (!v) break;
    Collect(v.get(), v->name ? v->name : "", t);
  }
  if (t.names.empty() && t.scalars.empty())
    throw InputError(fmt::format("{}: no numeric variables in this .mat file", path));
  return t;
}

std::unique_ptr<FlightSource> OpenMatSource(const std::string& path, const CsvDialect&, std::size_t chunk_rows) {
  auto whole = std::make_shared<ColumnTable>(ReadMatFile(path));
  whole->matrices.clear();  // no mapping reads them
  std::vector<std::size_t> lengths;
  for (const auto& c : whole->columns) lengths.push_back(c.size());
  return std::make_unique<ColumnFlightSource>(
      whole->Header(), std::move(lengths),
      [whole](std::size_t c, std::size_t first, std::size_t count, double* out) {
        std::copy_n(whole->columns[c].begin() + static_cast<std::ptrdiff_t>(first), count, out);
      },
      chunk_rows);
}

}  // namespace gradcomp
