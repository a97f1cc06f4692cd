#include "model/io/hdf5_file.hpp"

#include <fmt/format.h>
#include <hdf5.h>
#include <unistd.h>
#include <cstring>
#include <cerrno>

#include "model/common.hpp"

namespace gradcomp {

namespace {

// Closes an HDF5 handle on scope exit.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

struct VisitState {
  ColumnTable* table;
  std::string error;
  // Header only (the chunked reader): columns are listed with their length, not
  // read, and matrices are listed in `others`, not read.
  bool header_only = false;
  std::vector<std::size_t>* lengths = nullptr;
  std::vector<Hdf5FlightReader::Layout>* layouts = nullptr;
  std::string last;  // the last object visited, for a damaged file's message
};

void ReadDataset(hid_t file, const std::string& name, VisitState& st) {
  Handle ds(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (ds.get() < 0) {
    st.table->others[name] = "unreadable dataset";
    return;
  }
  Handle type(H5Dget_type(ds.get()), H5Tclose);
  const H5T_class_t cls = H5Tget_class(type.get());
  Handle space(H5Dget_space(ds.get()), H5Sclose);
  const int rank = space.get() < 0 ? -1 : H5Sget_simple_extent_ndims(space.get());
  if (type.get() < 0 || rank < 0) {
    st.table->others[name] = "unreadable dataset";
    return;
  }
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank > 0 ? rank : 0));
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  std::string shape;
  hsize_t n = 1;
  for (int k = 0; k < rank; ++k) {
    shape += fmt::format("{}{}", k ? "x" : "", dims[static_cast<std::size_t>(k)]);
    n *= dims[static_cast<std::size_t>(k)];
  }
  if (rank == 0) shape.push_back('1');
  if (cls != H5T_INTEGER && cls != H5T_FLOAT) {
    st.table->others[name] = shape + " non-numeric dataset";
    return;
  }
  const bool is_vector = rank == 1 || (rank == 2 && (dims[0] == 1 || dims[1] == 1));
  if (st.header_only && n != 1) {
    if (is_vector) {
      st.table->names.push_back(name);
      st.lengths->push_back(static_cast<std::size_t>(n));
      // Which dimension runs along the rows: a 1 x N dataset's second.
      st.layouts->push_back({rank == 2 && dims[0] == 1 && dims[1] != 1 ? 1 : 0});
    } else {
      st.table->others[name] = shape + " matrix";
    }
    return;
  }
  std::vector<double> v(static_cast<std::size_t>(n));
  if (n > 0 && H5Dread(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0) {
    st.error = fmt::format("dataset '{}': cannot be read as numbers", name);
    return;
  }
  if (n == 1) {
    st.table->scalars[name] = v[0];
    return;
  }
  if (!is_vector) {
    st.table->others[name] = shape + " matrix";
    if (rank == 2) {  // HDF5 is row-major: transpose into column-major
      ColumnTable::Matrix m;
      m.rows = static_cast<std::size_t>(dims[0]);
      m.cols = static_cast<std::size_t>(dims[1]);
      m.data.resize(v.size());
      for (std::size_t r = 0; r < m.rows; ++r)
        for (std::size_t c = 0; c < m.cols; ++c) m.data[c * m.rows + r] = v[r * m.cols + c];
      st.table->matrices[name] = std::move(m);
    }
    return;
  }
  st.table->names.push_back(name);
  st.table->columns.push_back(std::move(v));
}

#if H5_VERSION_GE(1, 12, 0)
using ObjectInfo = H5O_info2_t;
#else
using ObjectInfo = H5O_info_t;
#endif

herr_t Visit(hid_t obj, const char* name, const ObjectInfo* info, void* data) {
  auto& st = *static_cast<VisitState*>(data);
  if (std::string(name) != ".") st.last = name;
  if (info->type == H5O_TYPE_DATASET && std::string(name) != ".") ReadDataset(obj, name, st);
  return st.error.empty() ? 0 : 1;
}

hid_t OpenFlightFile(const std::string& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are ours to report
  if (::access(path.c_str(), R_OK) != 0)
    throw InputError(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw InputError(fmt::format("{}: not an HDF5 file", path));
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) throw InputError(fmt::format("{}: cannot open as an HDF5 file", path));
  return file;
}

void VisitFile(hid_t file, const std::string& path, VisitState& st) {
#if H5_VERSION_GE(1, 12, 0)
  const herr_t rc = H5Ovisit3(file, H5_INDEX_NAME, H5_ITER_INC, Visit, &st, H5O_INFO_BASIC);
#else
  const herr_t rc = H5Ovisit2(file, H5_INDEX_NAME, H5_ITER_INC, Visit, &st, H5O_INFO_BASIC);
#endif
  if (!st.error.empty()) throw InputError(fmt::format("{}: {}", path, st.error));
  // A damaged object stops the listing: never a file read as if what follows it were
  // not there.
  if (rc < 0)
    throw InputError(fmt::format("{}: the file is damaged: its objects cannot all be listed ({}); expected an "
                                 "intact HDF5 file",
                                 path,
                                 st.last.empty() ? std::string("none could be") : "the last listed is '" + st.last + "'"));
  if (st.table->names.empty() && st.table->scalars.empty())
    throw InputError(fmt::format("{}: no numeric datasets in this HDF5 file", path));
}

}  // namespace

ColumnTable ReadHdf5File(const std::string& path) {
  Handle file(OpenFlightFile(path), H5Fclose);
  ColumnTable t;
  t.source = path;
  VisitState st{&t, {}, false, nullptr, nullptr, {}};
  VisitFile(file.get(), path, st);
  return t;
}

Hdf5FlightReader::Hdf5FlightReader(const std::string& path) : file_(OpenFlightFile(path)) {
  header_.source = path;
  VisitState st{&header_, {}, true, &lengths_, &layouts_, {}};
  try {
    VisitFile(file_, path, st);
  } catch (...) {
    H5Fclose(file_);
    throw;
  }
}

Hdf5FlightReader::~Hdf5FlightReader() { H5Fclose(file_); }

void Hdf5FlightReader::Read(std::size_t c, std::size_t first, std::size_t count, double* out) const {
  const std::string& name = header_.names[c];
  const Layout& lay = layouts_[c];
  Handle ds(H5Dopen2(file_, name.c_str(), H5P_DEFAULT), H5Dclose);
  Handle space(ds.get() >= 0 ? H5Dget_space(ds.get()) : -1, H5Sclose);
  hsize_t start[2] = {0, 0}, n[2] = {1, 1};
  start[lay.row_dim] = first;
  n[lay.row_dim] = count;
  const hsize_t m = count;
  Handle mem(H5Screate_simple(1, &m, nullptr), H5Sclose);
  if (count > 0 &&
      (space.get() < 0 || H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, n, nullptr) < 0 ||
       H5Dread(ds.get(), H5T_NATIVE_DOUBLE, mem.get(), space.get(), H5P_DEFAULT, out) < 0))
    throw InputError(fmt::format("{}: dataset '{}': cannot be read as numbers", header_.source, name));
}

std::unique_ptr<FlightSource> OpenHdf5Source(const std::string& path, const CsvDialect&, std::size_t chunk_rows) {
  auto reader = std::make_shared<const Hdf5FlightReader>(path);
  return std::make_unique<ColumnFlightSource>(
      reader->header(), reader->lengths(),
      [reader](std::size_t c, std::size_t first, std::size_t count, double* out) { reader->Read(c, first, count, out); },
      chunk_rows);
}

}  // namespace gradcomp
