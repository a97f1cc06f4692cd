#include "model/io/hdf5_recording.hpp"

#include <optional>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <hdf5.h>
#include <stdexcept>

#include "model/io/atomic_file.hpp"
#include "model/common.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace gradcomp {

namespace {

// The HDF5 library's own clean-up at exit is turned off, before any other call into
// it: after a close that failed (a full disk), HDF5 1.10 still holds the file and its
// clean-up at exit crashes on it. Every file gradcomp opens is closed by its owner (a
// failed output removed), so that nothing is left for that clean-up to do.
[[maybe_unused]] const bool kNoHdf5CleanupAtExit = H5dont_atexit() >= 0;


// Closes an HDF5 handle on scope exit.
class H5Handle {
 public:
  H5Handle() = default;
  H5Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~H5Handle() { Reset(); }
  H5Handle(H5Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  H5Handle& operator=(H5Handle&& o) noexcept {
    if (this != &o) Reset(), id_ = o.id_, close_ = o.close_, o.id_ = -1;
    return *this;
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
  hid_t get() const { return id_; }
  // Closes now; false when the library reports an error.
  bool Reset() {
    const bool ok = id_ < 0 || close_(id_) >= 0;
    id_ = -1;
    return ok;
  }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

void WriteStringAttribute(hid_t obj, const char* name, const std::string& value) {
  H5Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), std::max<std::size_t>(1, value.size()));
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Handle attr(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  std::string buf = value.empty() ? std::string(1, '\0') : value;
  if (attr.get() < 0 || H5Awrite(attr.get(), type.get(), buf.data()) < 0)
    throw std::runtime_error(fmt::format("cannot write HDF5 attribute {}", name));
}

// A string attribute as text, whichever way it is stored: fixed-length or
// variable-length (what h5py writes), a scalar or a 1-D array of strings (joined by
// '\n'). InputError naming the file and the attribute otherwise.
std::string ReadStringsAttribute(hid_t obj, const char* name, const std::string& path) {
  H5Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  H5Handle type(attr.get() >= 0 ? H5Aget_type(attr.get()) : -1, H5Tclose);
  H5Handle space(attr.get() >= 0 ? H5Aget_space(attr.get()) : -1, H5Sclose);
  const auto bad = [&](const char* what) {
    return InputError(fmt::format("{}: attribute '{}': {}; expected text (a string, or a 1-D array of strings)", path,
                                  name, what));
  };
  if (type.get() < 0 || space.get() < 0) throw bad("cannot be read");
  if (H5Tget_class(type.get()) != H5T_STRING) throw bad("not a string");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0 || rank > 1) throw bad("an array of more than one dimension");
  const hssize_t count = H5Sget_simple_extent_npoints(space.get());
  if (count < 0) throw bad("cannot be read");
  std::string text;
  const auto n = static_cast<std::size_t>(count);
  if (H5Tis_variable_str(type.get()) > 0) {
    H5Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), H5T_VARIABLE);
    H5Tset_cset(mem.get(), H5Tget_cset(type.get()));
    std::vector<char*> strings(n, nullptr);
    if (n > 0 && H5Aread(attr.get(), mem.get(), strings.data()) < 0) throw bad("cannot be read");
    for (std::size_t i = 0; i < n; ++i) {
      if (i) text.push_back('\n');
      if (strings[i]) text.append(strings[i]);
    }
#if H5_VERSION_GE(1, 12, 0)
    if (n > 0) H5Treclaim(mem.get(), space.get(), H5P_DEFAULT, strings.data());
#else
    if (n > 0) H5Dvlen_reclaim(mem.get(), space.get(), H5P_DEFAULT, strings.data());
#endif
    return text;
  }
  const std::size_t size = H5Tget_size(type.get());
  std::string buf(size * n, '\0');
  if (n > 0 && H5Aread(attr.get(), type.get(), buf.data()) < 0) throw bad("cannot be read");
  for (std::size_t i = 0; i < n; ++i) {
    std::string one = buf.substr(i * size, size);
    one.resize(std::strlen(one.c_str()));
    if (i) text.push_back('\n');
    text.append(one);
  }
  return text;
}

// The "array_positions_m" attribute: N x 3 finite numbers (m), N sensors from 2 to
// kMaxRecordingSensors; InputError naming the file and the attribute otherwise.
std::vector<Vec3> ReadArrayAttribute(hid_t obj, const std::string& path) {
  H5Handle attr(H5Aopen(obj, "array_positions_m", H5P_DEFAULT), H5Aclose);
  H5Handle type(attr.get() >= 0 ? H5Aget_type(attr.get()) : -1, H5Tclose);
  H5Handle space(attr.get() >= 0 ? H5Aget_space(attr.get()) : -1, H5Sclose);
  const auto bad = [&](const std::string& what) {
    return InputError(fmt::format("{}: attribute 'array_positions_m': {}; expected the sensors' positions in m, N x 3 "
                                  "finite numbers for 2 to {} sensors",
                                  path, what, kMaxRecordingSensors));
  };
  if (type.get() < 0 || space.get() < 0) throw bad("cannot be read");
  const H5T_class_t cls = H5Tget_class(type.get());
  if (cls != H5T_FLOAT && cls != H5T_INTEGER) throw bad("not numbers");
  hsize_t dims[2] = {0, 0};
  if (H5Sget_simple_extent_ndims(space.get()) != 2 || H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0 ||
      dims[1] != 3 || dims[0] < 2 || dims[0] > static_cast<hsize_t>(kMaxRecordingSensors)) {
    std::string shape;
    const int rank = H5Sget_simple_extent_ndims(space.get());
    std::vector<hsize_t> d(static_cast<std::size_t>(std::max(rank, 0)));
    if (rank > 0) H5Sget_simple_extent_dims(space.get(), d.data(), nullptr);
    for (std::size_t k = 0; k < d.size(); ++k) shape += fmt::format("{}{}", k ? " x " : "", d[k]);
    throw bad(fmt::format("shape {}", shape.empty() ? std::string("scalar") : shape));
  }
  std::vector<double> v(static_cast<std::size_t>(dims[0] * 3));
  if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, v.data()) < 0) throw bad("cannot be read as numbers");
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < dims[0]; ++i) {
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(v[3 * i + static_cast<std::size_t>(k)]))
        throw bad(fmt::format("sensor {} has a value that is not a finite number", i + 1));
    out.emplace_back(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  }
  return out;
}

}  // namespace

RecordingFormat OutputRecordingFormat(const std::string& format, const std::string& out_path) {
  if (format == "csv") return RecordingFormat::kCsv;
  if (format == "hdf5" || format == "h5") return RecordingFormat::kHdf5;
  if (!format.empty()) throw InputError(fmt::format("--format '{}': expected csv or hdf5", format));
  const auto ends = [&](const char* ext) {
    const std::size_t n = std::strlen(ext);
    if (out_path.size() < n) return false;
    for (std::size_t i = 0; i < n; ++i)
      if (std::tolower(static_cast<unsigned char>(out_path[out_path.size() - n + i])) != ext[i]) return false;
    return true;
  };
  return ends(".h5") || ends(".hdf5") ? RecordingFormat::kHdf5 : RecordingFormat::kCsv;
}

bool HasHdf5Signature(const std::string& path) {
  // Not looked at in a pipe (the bytes would be lost): the HDF5 library reads files only.
  if (!IsRegularFile(path)) return false;
  std::ifstream in(path, std::ios::binary);
  char head[8] = {};
  return in.read(head, 8) && std::memcmp(head, "\x89HDF\r\n\x1a\n", 8) == 0;
}

struct Hdf5RecordingWriter::Impl {
  std::string path;
  std::optional<TemporaryOutput> tmp;  // beside the output (model/io/atomic_file.hpp)
  std::vector<RecordingColumn> columns;
  std::vector<H5Handle> datasets;
  H5Handle file, dcpl;
  std::size_t rows = 0;
  std::vector<std::size_t> named;  // datasets of AppendNamedRows
  std::size_t named_rows = 0;
  bool committed = false;
  H5Handle Create(const std::string& name) {
    const hsize_t zero = 0, unlimited = H5S_UNLIMITED;
    H5Handle space(H5Screate_simple(1, &zero, &unlimited), H5Sclose);
    H5Handle ds(H5Dcreate2(file.get(), name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                H5Dclose);
    if (ds.get() < 0) throw InputError(fmt::format("{}: cannot create dataset {}", path, name));
    return ds;
  }
};

namespace {
// Appends n values to a 1-D extendible dataset holding `start` values.
bool AppendValues(hid_t ds, hsize_t start, hsize_t n, const double* values) {
  const hsize_t total = start + n;
  if (H5Dset_extent(ds, &total) < 0) return false;
  H5Handle space(H5Dget_space(ds), H5Sclose), mem(H5Screate_simple(1, &n, nullptr), H5Sclose);
  return space.get() >= 0 && H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, &start, nullptr, &n, nullptr) >= 0 &&
         H5Dwrite(ds, H5T_NATIVE_DOUBLE, mem.get(), space.get(), H5P_DEFAULT, values) >= 0;
}
}  // namespace

void Hdf5RecordingWriter::AppendNamed(const std::vector<std::string>& names,
                                      const std::vector<std::vector<double>>& columns) {
  Impl& m = *impl_;
  for (std::size_t k = 0; k < names.size() && k < columns.size(); ++k) {
    H5Handle ds = m.Create(names[k]);
    if (!columns[k].empty() && !AppendValues(ds.get(), 0, columns[k].size(), columns[k].data()))
      throw InputError(fmt::format("{}: cannot write dataset {} (disk full?)", m.path, names[k]));
    m.datasets.push_back(std::move(ds));
  }
}

void Hdf5RecordingWriter::AppendNamedRows(const std::vector<std::string>& names,
                                          const std::vector<std::vector<double>>& columns) {
  Impl& m = *impl_;
  // The first call creates the datasets, in the order named (as AppendNamed does).
  if (m.named.empty())
    for (const std::string& name : names) {
      m.named.push_back(m.datasets.size());
      m.datasets.push_back(m.Create(name));
    }
  if (names.size() != m.named.size() || columns.size() != names.size())
    throw std::logic_error("Hdf5RecordingWriter::AppendNamedRows: other columns than the first call's");
  const std::size_t n = columns.empty() ? 0 : columns[0].size();
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (columns[k].size() != n) throw std::logic_error("Hdf5RecordingWriter::AppendNamedRows: columns of different lengths");
    if (n > 0 && !AppendValues(m.datasets[m.named[k]].get(), m.named_rows, n, columns[k].data()))
      throw InputError(fmt::format("{}: cannot write dataset {} (disk full?)", m.path, names[k]));
  }
  m.named_rows += n;
}

Hdf5RecordingWriter::Hdf5RecordingWriter(const std::string& path, const Recording& header,
                                         const Hdf5WriteOptions& options)
    : impl_(std::make_unique<Impl>()) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Impl& m = *impl_;
  m.path = path;
  // A regular file only (an HDF5 file cannot be streamed): its temporary beside it,
  // with the output's permissions, reopened by name by the HDF5 library.
  m.tmp.emplace(path, PlaceOutput(path, false));
  m.tmp->Close();
  H5Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
  H5Pset_link_creation_order(fcpl.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED);
  m.file = H5Handle(H5Fcreate(m.tmp->path().c_str(), H5F_ACC_TRUNC, fcpl.get(), H5P_DEFAULT), H5Fclose);
  if (m.file.get() < 0) throw InputError(fmt::format("{}: cannot create an HDF5 file", path));
  std::string comments;
  for (const auto& c : header.comments) comments += (comments.empty() ? "" : "\n") + c;
  WriteStringAttribute(m.file.get(), "comments", comments);
  if (header.has_array) {
    std::vector<double> p;
    for (const Vec3& q : header.array_positions_m) p.insert(p.end(), {q[0], q[1], q[2]});
    const hsize_t dims[2] = {header.array_positions_m.size(), 3};
    H5Handle space(H5Screate_simple(2, dims, nullptr), H5Sclose);
    H5Handle attr(H5Acreate2(m.file.get(), "array_positions_m", H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                  H5Aclose);
    if (attr.get() < 0 || H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, p.data()) < 0)
      throw InputError(fmt::format("{}: cannot write the array attribute", path));
  }
  m.columns = RecordingColumnsOf(header);
  const hsize_t chunk = std::max<std::size_t>(
      1, options.expected_rows > 0 ? std::min(options.chunk_rows, options.expected_rows) : options.chunk_rows);
  m.dcpl = H5Handle(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  H5Pset_chunk(m.dcpl.get(), 1, &chunk);
  if (options.deflate_level > 0)
    H5Pset_deflate(m.dcpl.get(), static_cast<unsigned>(std::min(9, options.deflate_level)));
  for (const auto& c : m.columns) m.datasets.push_back(m.Create(c.name));
}

Hdf5RecordingWriter::~Hdf5RecordingWriter() {
  if (!impl_->committed) {
    impl_->datasets.clear();
    impl_->file.Reset();
    impl_->tmp.reset();  // removes the temporary file
  }
}

void Hdf5RecordingWriter::Append(const Recording& rows) {
  Impl& m = *impl_;
  if (rows.rows == 0) return;
  const hsize_t n = rows.rows, start = m.rows, total = m.rows + rows.rows;
  std::vector<double> buf(rows.rows);
  for (std::size_t k = 0; k < m.columns.size(); ++k) {
    const RecordingColumn& c = m.columns[k];
    const std::vector<double>& v = rows.*(c.member);
    if (v.size() < rows.rows * c.width)
      throw std::logic_error(fmt::format("Hdf5RecordingWriter: rows without column {}", c.name));
    for (std::size_t r = 0; r < rows.rows; ++r) buf[r] = v[r * c.width + c.index];
    if (!AppendValues(m.datasets[k].get(), start, n, buf.data())) throw InputError(fmt::format("{}: cannot write dataset {} (disk full?)", m.path, c.name));
  }
  m.rows = total;
}

void Hdf5RecordingWriter::Commit() {
  Impl& m = *impl_;
  bool ok = true;
  for (auto& d : m.datasets) ok = d.Reset() && ok;
  ok = m.dcpl.Reset() && ok;
  ok = m.file.Reset() && ok;
  if (!ok) throw InputError(fmt::format("{}: cannot finish the HDF5 file (disk full?)", m.path));
  m.tmp->Commit();
  m.committed = true;
}

void WriteRecordingHdf5(const std::string& path, const Recording& rec, const Hdf5WriteOptions& options) {
  Hdf5WriteOptions sized = options;
  if (sized.expected_rows == 0) sized.expected_rows = rec.rows;
  Hdf5RecordingWriter w(path, rec, sized);
  w.Append(rec);
  w.Commit();
}

Recording SimulatedRecordingHeader(const std::string& path, bool scalar, const std::string& comment,
                                   const std::array<Vec3, 4>* positions_m) {
  Recording header = ToRecording(std::vector<SimulatedSample>(), path);
  header.has_f = header.has_fref = scalar;
  if (!comment.empty()) header.comments.push_back("# " + comment);
  if (positions_m) SetRecordingArray(header, std::vector<Vec3>(positions_m->begin(), positions_m->end()));
  return header;
}

void WriteRecordingHdf5(const std::string& path, const std::vector<SimulatedSample>& samples,
                        const std::string& comment, const std::array<Vec3, 4>* positions_m,
                        const Hdf5WriteOptions& options) {
  CheckRecordable(path, samples);
  const Recording header =
      SimulatedRecordingHeader(path, !samples.empty() && !std::isnan(samples.front().f_nT), comment, positions_m);
  Hdf5WriteOptions sized = options;
  if (sized.expected_rows == 0) sized.expected_rows = samples.size();
  Hdf5RecordingWriter w(path, header, sized);
  const std::size_t step = std::max<std::size_t>(1, options.chunk_rows);
  for (std::size_t i = 0; i < samples.size(); i += step) {
    const std::vector<SimulatedSample> part(samples.begin() + static_cast<std::ptrdiff_t>(i),
                                            samples.begin() + static_cast<std::ptrdiff_t>(std::min(samples.size(), i + step)));
    w.Append(ToRecording(part, path));
  }
  w.Commit();
}

void WriteHdf5Columns(const std::string& path, const std::vector<std::string>& names,
                      const std::vector<std::vector<double>>& columns, const std::vector<std::string>& comments,
                      const Hdf5WriteOptions& options) {
  // Through the writer: each column as a one-column "recording" of its own member.
  Recording header;
  header.comments = comments;
  header.sensors = 0;
  Hdf5WriteOptions sized = options;
  if (sized.expected_rows == 0 && !columns.empty()) sized.expected_rows = columns.front().size();
  Hdf5RecordingWriter w(path, header, sized);
  w.AppendNamed(names, columns);
  w.Commit();
}

// Where a column's doubles lie in the file, when they lie there as the memory holds
// them (little-endian IEEE doubles, no filter, every chunk written): then a row range
// is read with pread, without the library, on any thread.
struct RawColumn {
  bool direct = false;
  std::size_t chunk_rows = 0;       // rows per chunk (contiguous: all the rows)
  std::vector<std::uint64_t> addr;  // file offset of each chunk's first value
};

struct Hdf5RecordingFile::Impl {
  std::string path;
  H5Handle file;
  std::vector<std::string> names, comments;
  std::vector<Vec3> array_positions_m;  // the attribute's (empty when absent)
  std::vector<H5Handle> datasets;
  std::vector<RawColumn> raw;
  int fd = -1;  // the file, for the direct reads
  std::size_t rows = 0;
  ~Impl() {
    if (fd >= 0) ::close(fd);
  }
};

namespace {
// The layout of dataset `ds` of `rows` values, for direct reads (RawColumn).
RawColumn RawLayout(hid_t ds, std::size_t rows) {
  RawColumn raw;
  if constexpr (std::endian::native != std::endian::little) return raw;
  H5Handle type(H5Dget_type(ds), H5Tclose);
  H5Handle dcpl(H5Dget_create_plist(ds), H5Pclose);
  if (type.get() < 0 || dcpl.get() < 0 || H5Tequal(type.get(), H5T_IEEE_F64LE) <= 0 || H5Pget_nfilters(dcpl.get()) != 0)
    return raw;
  if (rows == 0) return raw;
  const H5D_layout_t layout = H5Pget_layout(dcpl.get());
  if (layout == H5D_CONTIGUOUS) {
    const haddr_t a = H5Dget_offset(ds);
    if (a == HADDR_UNDEF) return raw;
    raw.chunk_rows = rows;
    raw.addr.push_back(a);
  } else if (layout == H5D_CHUNKED) {
#if H5_VERSION_GE(1, 10, 5)
    hsize_t cdim = 0;
    if (H5Pget_chunk(dcpl.get(), 1, &cdim) != 1 || cdim == 0) return raw;
    raw.chunk_rows = static_cast<std::size_t>(cdim);
    for (std::size_t first = 0; first < rows; first += raw.chunk_rows) {
      const hsize_t coord = first;
      unsigned mask = 0;
      haddr_t a = HADDR_UNDEF;
      hsize_t size = 0;
      if (H5Dget_chunk_info_by_coord(ds, &coord, &mask, &a, &size) < 0 || a == HADDR_UNDEF || mask != 0 ||
          size != cdim * sizeof(double))
        return {};
      raw.addr.push_back(a);
    }
#else
    return raw;
#endif
  } else {
    return raw;
  }
  raw.direct = true;
  return raw;
}

struct ListState {
  std::vector<std::string> names;
};
#if H5_VERSION_GE(1, 12, 0)
using LinkInfo = H5L_info2_t;
herr_t Iterate(hid_t g, H5_index_t idx, hsize_t* i, H5L_iterate2_t f, void* d) {
  return H5Literate2(g, idx, H5_ITER_INC, i, f, d);
}
#else
using LinkInfo = H5L_info_t;
herr_t Iterate(hid_t g, H5_index_t idx, hsize_t* i, H5L_iterate_t f, void* d) {
  return H5Literate(g, idx, H5_ITER_INC, i, f, d);
}
#endif
// Every link of the root group; what is no dataset fails to open as one and is skipped.
herr_t ListLink(hid_t, const char* name, const LinkInfo*, void* data) {
  static_cast<ListState*>(data)->names.emplace_back(name);
  return 0;
}
}  // namespace

Hdf5RecordingFile::Hdf5RecordingFile(const std::string& path) : impl_(std::make_unique<Impl>()) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Impl& m = *impl_;
  m.path = path;
  if (::access(path.c_str(), R_OK) != 0)
    throw InputError(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputError(fmt::format("{}: not an HDF5 file", path));
  m.file = H5Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (m.file.get() < 0) throw InputError(fmt::format("{}: cannot open as an HDF5 file", path));
  ListState st;
  hsize_t idx = 0;
  // Creation order (as written) where the file tracks it, else by name.
  if (Iterate(m.file.get(), H5_INDEX_CRT_ORDER, &idx, ListLink, &st) < 0) {
    st.names.clear();
    idx = 0;
    if (Iterate(m.file.get(), H5_INDEX_NAME, &idx, ListLink, &st) < 0)
      throw InputError(fmt::format("{}: the file is damaged: the root group's links cannot all be listed; expected an "
                                   "intact HDF5 file",
                                   path));
  }
  bool have_rows = false;
  std::string first_name;
  for (const auto& name : st.names) {
    // A group or a named type is not a column; an object that cannot be looked at, or a
    // dataset that cannot be opened, is damage, never a column quietly left out.
#if H5_VERSION_GE(1, 12, 0)
    H5O_info2_t info{};
    const herr_t looked = H5Oget_info_by_name3(m.file.get(), name.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT);
#else
    H5O_info_t info{};
    const herr_t looked = H5Oget_info_by_name2(m.file.get(), name.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT);
#endif
    if (looked >= 0 && info.type != H5O_TYPE_DATASET) continue;
    H5Handle ds(looked >= 0 ? H5Dopen2(m.file.get(), name.c_str(), H5P_DEFAULT) : -1, H5Dclose);
    if (ds.get() < 0)
      throw InputError(fmt::format("{}: object '{}' is damaged: it cannot be opened; expected an intact HDF5 file",
                                   path, name));
    H5Handle type(H5Dget_type(ds.get()), H5Tclose);
    const H5T_class_t cls = H5Tget_class(type.get());
    H5Handle space(H5Dget_space(ds.get()), H5Sclose);
    if ((cls != H5T_INTEGER && cls != H5T_FLOAT) || H5Sget_simple_extent_ndims(space.get()) != 1) continue;
    hsize_t n = 0;
    H5Sget_simple_extent_dims(space.get(), &n, nullptr);
    if (!have_rows) {
      m.rows = static_cast<std::size_t>(n), have_rows = true, first_name = name;
    } else if (n != m.rows) {
      throw InputError(fmt::format("{}: dataset '{}' has {} values but '{}' has {}: every column of a recording "
                                   "has one value per row",
                                   path, name, n, first_name, m.rows));
    }
    m.names.push_back(name);
    m.raw.push_back(RawLayout(ds.get(), m.rows));
    m.datasets.push_back(std::move(ds));
  }
  // Direct reads need the file's addresses to be offsets from its start (no user block).
  {
    H5Handle fcpl(H5Fget_create_plist(m.file.get()), H5Pclose);
    hsize_t userblock = 1;
    if (fcpl.get() < 0 || H5Pget_userblock(fcpl.get(), &userblock) < 0 || userblock != 0 ||
        (m.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC)) < 0)
      for (auto& r : m.raw) r.direct = false;
  }
  if (m.names.empty())
    throw InputError(fmt::format("{}: no 1-D numeric datasets in the root group: an HDF5 recording holds one per "
                                 "column (b1x..b4z, ...)",
                                 path));
  if (H5Aexists(m.file.get(), "comments") > 0) {
    const std::string text = ReadStringsAttribute(m.file.get(), "comments", path);
    std::size_t pos = 0;
    while (pos < text.size()) {
      std::size_t nl = text.find('\n', pos);
      if (nl == std::string::npos) nl = text.size();
      m.comments.push_back(text.substr(pos, nl - pos));
      pos = nl + 1;
    }
  }
  if (H5Aexists(m.file.get(), "array_positions_m") > 0) {
    m.array_positions_m = ReadArrayAttribute(m.file.get(), path);
    // Without an array comment, the attribute is the array (the CSV reader's rules
    // then hold for it); with one, the two must agree (RecordingStream checks).
    bool commented = false;
    for (const std::string& c : m.comments) commented = commented || c.find(kArrayCommentKey) != std::string::npos;
    if (!commented) m.comments.push_back("# " + ArrayComment(m.array_positions_m));
  }
}

Hdf5RecordingFile::~Hdf5RecordingFile() = default;

const std::vector<std::string>& Hdf5RecordingFile::names() const { return impl_->names; }
std::size_t Hdf5RecordingFile::rows() const { return impl_->rows; }
const std::vector<std::string>& Hdf5RecordingFile::comments() const { return impl_->comments; }
const std::vector<Vec3>& Hdf5RecordingFile::array_positions_m() const { return impl_->array_positions_m; }

bool Hdf5RecordingFile::ReadsDirectly(std::size_t c) const { return impl_->raw.at(c).direct; }

void Hdf5RecordingFile::Read(std::size_t c, std::size_t first, std::size_t count, double* out) const {
  const Impl& m = *impl_;
  if (count == 0) return;
  if (m.raw.at(c).direct) {
    const RawColumn& raw = m.raw[c];
    if (first + count > m.rows) throw std::logic_error("Hdf5RecordingFile::Read: rows beyond the dataset");
    for (std::size_t row = first; row < first + count;) {
      const std::size_t k = row / raw.chunk_rows, in = row - k * raw.chunk_rows;
      const std::size_t n = std::min(first + count - row, raw.chunk_rows - in);
      char* dst = reinterpret_cast<char*>(out + (row - first));
      const std::size_t want = n * sizeof(double);
      std::size_t done = 0;
      const auto offset = static_cast<off_t>(raw.addr[k] + in * sizeof(double));
      while (done < want) {
        const ssize_t got = ::pread(m.fd, dst + done, want - done, offset + static_cast<off_t>(done));
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0)
          throw InputError(fmt::format("{}: dataset '{}': rows {} to {} cannot be read{}", m.path, m.names[c], row + 1,
                                       row + n, got < 0 ? std::string(": ") + std::strerror(errno) : " (file truncated)"));
        done += static_cast<std::size_t>(got);
      }
      row += n;
    }
    return;
  }
  const hid_t ds = m.datasets.at(c).get();
  const hsize_t start = first, n = count;
  H5Handle space(H5Dget_space(ds), H5Sclose);
  H5Handle mem(H5Screate_simple(1, &n, nullptr), H5Sclose);
  if (space.get() < 0 || H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, &start, nullptr, &n, nullptr) < 0 ||
      H5Dread(ds, H5T_NATIVE_DOUBLE, mem.get(), space.get(), H5P_DEFAULT, out) < 0)
    throw InputError(fmt::format("{}: dataset '{}': rows {} to {} cannot be read as numbers", m.path, m.names[c],
                                 first + 1, first + count));
}

}  // namespace gradcomp
