#include "model/io/flight_import.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <iterator>
#include <cmath>
#include <limits>
#include <optional>
#include <unistd.h>

#include "model/io/atomic_file.hpp"
#include "model/common.hpp"
#include "model/io/hdf5_file.hpp"
#include "model/io/recording_stream.hpp"
#include "model/io/mat_file.hpp"
#include "model/io/xyz_file.hpp"

namespace gradcomp {

namespace {

bool MatSignature(std::string_view head) { return head.substr(0, 6) == "MATLAB"; }
bool Hdf5Signature(std::string_view head) { return head.substr(0, 8) == std::string_view("\x89HDF\r\n\x1a\n", 8); }
// An SGL XYZ file starts with a '/' comment line.
bool XyzSignature(std::string_view head) {
  const std::size_t i = head.find_first_not_of(" \t\r\n");
  return i != std::string_view::npos && head[i] == '/';
}
ColumnTable ReadMat(const std::string& path, const CsvDialect&) { return ReadMatFile(path); }
ColumnTable ReadHdf5(const std::string& path, const CsvDialect&) { return ReadHdf5File(path); }
ColumnTable ReadXyz(const std::string& path, const CsvDialect&) { return ReadXyzFile(path); }

std::vector<std::string> Names(bool (*keep)(const FlightFormatInfo&)) {
  std::vector<std::string> out;
  for (const auto& f : FlightFormats())
    if (keep(f)) out.push_back(f.names.front());
  return out;
}

}  // namespace

const std::vector<FlightFormatInfo>& FlightFormats() {
  static const std::vector<FlightFormatInfo> formats = {
      {FlightFormat::kCsv, {"csv"}, "CSV", {"csv", "tsv", "txt"}, nullptr, true, &ReadCsvTable, &OpenCsvSource},
      {FlightFormat::kXyz, {"xyz"}, "SGL XYZ", {"xyz"}, &XyzSignature, true, &ReadXyz, &OpenXyzSource},
      {FlightFormat::kMat, {"mat"}, "MATLAB", {"mat"}, &MatSignature, false, &ReadMat, &OpenMatSource},
      {FlightFormat::kHdf5, {"hdf5", "h5"}, "HDF5", {"h5", "hdf5", "he5"}, &Hdf5Signature, false, &ReadHdf5,
       &OpenHdf5Source},
  };
  return formats;
}

const FlightFormatInfo& FormatInfo(FlightFormat format) {
  for (const auto& f : FlightFormats())
    if (f.format == format) return f;
  throw std::logic_error("FormatInfo: a format without a row in FlightFormats");
}

FlightFormat FlightFormatFromString(const std::string& s) {
  for (const auto& f : FlightFormats())
    if (std::find(f.names.begin(), f.names.end(), s) != f.names.end()) return f.format;
  std::vector<std::string> names = Names([](const FlightFormatInfo&) { return true; });
  const std::string last = names.back();
  names.pop_back();
  throw InputError(fmt::format("--format '{}': expected {} or {}", s, fmt::join(names, ", "), last));
}

namespace {

std::string LowerExtension(const std::string& path) {
  std::string ext;
  const auto dot = path.find_last_of('.');
  const auto slash = path.find_last_of('/');
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash)) ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

bool StartsWith(std::string_view head, std::string_view prefix) { return head.substr(0, prefix.size()) == prefix; }

// Formats told apart but not read: one row each.
struct UnreadableFormat {
  const char* label;
  std::vector<std::string> extensions;
  bool (*signature)(std::string_view head);
  const char* advice;
};
const std::vector<UnreadableFormat>& UnreadableFormats() {
  static const std::vector<UnreadableFormat> formats = {
      {"an Excel workbook", {"xlsx", "xlsm", "xls"},
       [](std::string_view h) { return StartsWith(h, "\xD0\xCF\x11\xE0") || StartsWith(h, "PK\x03\x04"); },
       "export the sheet as CSV"},
      {"an OpenDocument spreadsheet", {"ods"}, nullptr, "export the sheet as CSV"},
      {"a Python pickle", {"pkl", "pickle"}, [](std::string_view h) { return StartsWith(h, "\x80") && h.size() > 1 && h[1] >= 2 && h[1] <= 5; },
       "write it as CSV (DataFrame.to_csv), or pass the DataFrame to the Python module"},
      {"a Parquet file", {"parquet"}, [](std::string_view h) { return StartsWith(h, "PAR1"); },
       "write it as CSV or HDF5"},
      {"an Arrow/Feather file", {"feather", "arrow"}, [](std::string_view h) { return StartsWith(h, "ARROW1"); },
       "write it as CSV or HDF5"},
      {"a NumPy array file", {"npy", "npz"}, [](std::string_view h) { return StartsWith(h, "\x93NUMPY"); },
       "write it as CSV, or pass the array to the Python module"},
      {"a JSON file", {"json"},
       [](std::string_view h) {
         const auto first = h.find_first_not_of(" \t\r\n");
         return first != std::string_view::npos && (h[first] == '{' || h[first] == '[');
       },
       "gradcomp's JSON files are coefficients, for --coeffs or --prior; a recording is CSV or HDF5"},
  };
  return formats;
}

}  // namespace

void RefuseUnreadableFormat(const std::string& path) {
  const std::string ext = LowerExtension(path);
  std::string head;
  if (IsRegularFile(path)) {
    if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
      char buf[64];
      head.assign(buf, std::fread(buf, 1, sizeof buf, f));
      std::fclose(f);
    }
  }
  for (const UnreadableFormat& u : UnreadableFormats()) {
    const bool by_name = std::find(u.extensions.begin(), u.extensions.end(), ext) != u.extensions.end();
    if (by_name || (u.signature && !head.empty() && u.signature(head)))
      throw InputError(fmt::format("{}: {} is not a format gradcomp reads; {} (gradcomp reads CSV, SGL XYZ, MATLAB "
                                   ".mat and HDF5)",
                                   path, u.label, u.advice));
  }
}

namespace {
// DetectFlightFormat once the file is known not to be of a format told apart but not read.
FlightFormat DetectReadableFormat(const std::string& path) {
  const std::string ext = LowerExtension(path);
  for (const auto& f : FlightFormats())
    if (std::find(f.extensions.begin(), f.extensions.end(), ext) != f.extensions.end()) return f.format;
  if (!IsRegularFile(path) && ::access(path.c_str(), R_OK) == 0) {
    std::vector<std::string> files_only;
    for (const auto& f : FlightFormats())
      if (!f.from_pipe) files_only.push_back(f.label);
    throw InputError(fmt::format("{}: not a regular file (a pipe?), so its format cannot be told from its first "
                                 "bytes without taking them from the reader: import it with --format {}, or give a "
                                 "file ({} files are read from files only)",
                                 path, fmt::join(Names([](const FlightFormatInfo& f) { return f.from_pipe; }), "|"),
                                 fmt::join(files_only, " and ")));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open", path));
  char head[128] = {};
  in.read(head, sizeof head);
  const std::string_view got(head, static_cast<std::size_t>(in.gcount()));
  for (const auto& f : FlightFormats())
    if (f.signature && f.signature(got)) return f.format;
  throw InputError(fmt::format("{}: cannot tell the format from the name or the first bytes; say which with "
                               "--format {}",
                               path, fmt::join(Names([](const FlightFormatInfo&) { return true; }), "|")));
}
}  // namespace

FlightFormat DetectFlightFormat(const std::string& path) {
  RefuseUnreadableFormat(path);
  return DetectReadableFormat(path);
}

ColumnTable ReadFlightFile(const std::string& path, std::optional<FlightFormat> format, const CsvDialect& dialect) {
  return FormatInfo(format ? *format : DetectFlightFormat(path)).read(path, dialect);
}

void WriteImportedCsv(const std::string& path, const ImportedTable& t, const std::string& comment) {
  fmt::memory_buffer out;
  auto it = std::back_inserter(out);
  if (!comment.empty()) fmt::format_to(it, "# {}\n", comment);
  fmt::format_to(it, "{}\n", fmt::join(t.names, ","));
  for (std::size_t r = 0; r < t.rows; ++r) {
    for (std::size_t c = 0; c < t.columns.size(); ++c) fmt::format_to(it, "{}{}", c ? "," : "", t.columns[c][r]);
    fmt::format_to(it, "\n");
  }
  WriteFileAtomically(path, std::string_view(out.data(), out.size()));
}

Recording ToRecording(const ImportedTable& t, const std::string& source) {
  if (t.sensors < 1)
    throw InputError(fmt::format("{}: no complete vector sensor (b1x, b1y, b1z) in the mapped columns", source));
  Recording rec;
  rec.source = source;
  rec.rows = t.rows;
  rec.sensors = t.sensors;
  rec.b_nT.assign(rec.BWidth() * t.rows, std::numeric_limits<double>::quiet_NaN());
  const auto column = [&](const std::string& name) -> const std::vector<double>* {
    const auto it = std::find(t.names.begin(), t.names.end(), name);
    return it == t.names.end() ? nullptr : &t.columns[static_cast<std::size_t>(it - t.names.begin())];
  };
  const auto finite = [&](const std::vector<double>& v, const std::string& name) {
    for (std::size_t r = 0; r < v.size(); ++r)
      if (!std::isfinite(v[r]))
        throw InputError(fmt::format("{}: row {}: column {} is not a finite number", source, r + 1, name));
  };
  for (int k = 0; k < t.sensors; ++k)
    for (int a = 0; a < 3; ++a) {
      const std::string name = fmt::format("b{}{}", k + 1, "xyz"[a]);
      const std::vector<double>* v = column(name);
      if (!v) throw InputError(fmt::format("{}: sensor {} is incomplete: no {}", source, k + 1, name));
      finite(*v, name);
      for (std::size_t r = 0; r < t.rows; ++r) rec.b_nT[rec.BWidth() * r + static_cast<std::size_t>(3 * k + a)] = (*v)[r];
    }
  if (const std::vector<double>* v = column("t")) finite(*v, "t"), rec.t_s = *v, rec.has_t = true;
  if (const std::vector<double>* v = column("f_nT")) finite(*v, "f_nT"), rec.f_nT = *v, rec.has_f = true;
  {
    // The magnitude at each sensor: all four columns or none.
    std::array<const std::vector<double>*, 4> fi{};
    std::vector<std::string> missing;
    for (int i = 0; i < 4; ++i) {
      const std::string name = fmt::format("f{}_nT", i + 1);
      fi[static_cast<std::size_t>(i)] = column(name);
      if (!fi[static_cast<std::size_t>(i)]) missing.push_back(name);
    }
    if (!missing.empty() && missing.size() < 4)
      throw InputError(fmt::format("{}: incomplete per-sensor magnitude columns: missing {}", source,
                                   fmt::join(missing, ", ")));
    if (missing.empty()) {
      rec.has_f_sensors = true;
      rec.f_sensors_nT.resize(4 * t.rows);
      for (int i = 0; i < 4; ++i) {
        const std::vector<double>& v = *fi[static_cast<std::size_t>(i)];
        finite(v, fmt::format("f{}_nT", i + 1));
        for (std::size_t r = 0; r < t.rows; ++r) rec.f_sensors_nT[4 * r + static_cast<std::size_t>(i)] = v[r];
      }
    }
  }
  const std::vector<double>*roll = column("roll"), *pitch = column("pitch"), *yaw = column("yaw");
  if (roll && pitch && yaw) {
    rec.has_attitude = true;
    rec.attitude.reserve(3 * t.rows);
    for (std::size_t r = 0; r < t.rows; ++r) rec.attitude.insert(rec.attitude.end(), {(*roll)[r], (*pitch)[r], (*yaw)[r]});
  }
  return rec;
}

Recording ReadMappedRecording(const std::string& path, const std::string& map) {
  ColumnTable table = ReadFlightFile(path);
  table.source = path;
  return MappedRecording(table, map);
}

Recording MappedRecording(const ColumnTable& table, const std::string& map, std::optional<double> line) {
  ImportOptions opt;
  opt.line = line;
  return ToRecording(ApplyColumnMap(table, map.empty() ? IdentityMap(table) : LoadColumnMap(map), opt), table.source);
}

Recording ReadRecording(const std::string& path, const ReadOptions& opt, const std::string& map) {
  RefuseUnreadableFormat(path);
  // What the format detection cannot tell (no known extension or signature) is read as
  // a recording CSV, whose reader says what is wrong with it.
  std::optional<FlightFormat> format;
  try {
    format = DetectReadableFormat(path);
  } catch (const InputError&) {
  }
  // An HDF5 recording under gradcomp's own names (simulate --format hdf5, import),
  // told by its signature whatever its extension.
  if (map.empty() && IsHdf5Recording(path)) return ReadRecordingChunked(path, opt);
  if (map.empty() && (!format || *format == FlightFormat::kCsv)) return ReadRecordingCsv(path, opt);
  if (opt.skip_bad_rows)
    throw InputError(fmt::format("{}: --skip-bad-rows reads recordings (CSV, or HDF5 under gradcomp's column names); "
                                 "a file read through a column mapping has every row checked and cannot skip rows",
                                 path));
  const ColumnTable table = ReadFlightFile(path, format);
  ImportedTable t;
  try {
    t = ApplyColumnMap(table, map.empty() ? IdentityMap(table) : LoadColumnMap(map));
  } catch (const InputError& e) {
    if (!map.empty()) throw;
    throw InputError(fmt::format("{} (name the file's columns with a mapping: --map NAME|MAP.toml; `gradcomp import "
                                 "--print-map sgl` shows one)",
                                 e.what()));
  }
  const int needed = std::clamp(opt.min_sensors, 1, 4);
  if (t.sensors < needed)
    throw InputError(fmt::format("{}: {} complete vector sensor(s) (b1x..b{}z) {}; this command needs b1..b{} "
                                 "(name them in a mapping: --map, see gradcomp import --print-map sgl)",
                                 path, t.sensors, std::max(1, t.sensors),
                                 map.empty() ? "under gradcomp's own names" : "through mapping " + map, needed));
  Recording rec = ToRecording(t, path);
  if (opt.keep_lines) {
    rec.header_line = fmt::format("{}", fmt::join(t.names, ","));
    rec.lines.reserve(t.rows);
    for (std::size_t r = 0; r < t.rows; ++r) {
      std::string line;
      for (std::size_t c = 0; c < t.columns.size(); ++c) fmt::format_to(std::back_inserter(line), "{}{}", c ? "," : "", t.columns[c][r]);
      rec.lines.push_back(std::move(line));
    }
  }
  return rec;
}

}  // namespace gradcomp
