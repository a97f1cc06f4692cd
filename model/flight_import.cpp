#include "model/flight_import.hpp"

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

#include "model/atomic_file.hpp"
#include "model/common.hpp"
#include "model/hdf5_file.hpp"
#include "model/recording_stream.hpp"
#include "model/mat_file.hpp"
#include "model/xyz_file.hpp"

namespace gradcomp {

FlightFormat FlightFormatFromString(const std::string& s) {
  if (s == "mat") return FlightFormat::kMat;
  if (s == "hdf5" || s == "h5") return FlightFormat::kHdf5;
  if (s == "xyz") return FlightFormat::kXyz;
  if (s == "csv") return FlightFormat::kCsv;
  throw InputError(fmt::format("--format '{}': expected mat, hdf5, xyz or csv", s));
}

FlightFormat DetectFlightFormat(const std::string& path) {
  std::string ext;
  const auto dot = path.find_last_of('.');
  const auto slash = path.find_last_of('/');
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash)) ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == "mat") return FlightFormat::kMat;
  if (ext == "h5" || ext == "hdf5" || ext == "he5") return FlightFormat::kHdf5;
  if (ext == "xyz") return FlightFormat::kXyz;
  if (ext == "csv" || ext == "tsv" || ext == "txt") return FlightFormat::kCsv;
  if (!IsRegularFile(path) && ::access(path.c_str(), R_OK) == 0)
    throw InputError(fmt::format("{}: not a regular file (a pipe?), so its format cannot be told from its first "
                                 "bytes without taking them from the reader: import it with --format csv|xyz, "
                                 "or give a file (MATLAB and HDF5 files are read from files only)",
                                 path));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open", path));
  char head[128] = {};
  in.read(head, sizeof head);
  const std::size_t got = static_cast<std::size_t>(in.gcount());
  if (got >= 6 && std::memcmp(head, "MATLAB", 6) == 0) return FlightFormat::kMat;
  if (got >= 8 && std::memcmp(head, "\x89HDF\r\n\x1a\n", 8) == 0) return FlightFormat::kHdf5;
  for (std::size_t i = 0; i < got; ++i) {
    if (head[i] == ' ' || head[i] == '\t' || head[i] == '\r' || head[i] == '\n') continue;
    if (head[i] == '/') return FlightFormat::kXyz;
    break;
  }
  throw InputError(fmt::format("{}: cannot tell the format from the name or the first bytes; say which with "
                               "--format mat|hdf5|xyz|csv",
                               path));
}

ColumnTable ReadFlightFile(const std::string& path, std::optional<FlightFormat> format, const CsvDialect& dialect) {
  switch (format ? *format : DetectFlightFormat(path)) {
    case FlightFormat::kMat: return ReadMatFile(path);
    case FlightFormat::kHdf5: return ReadHdf5File(path);
    case FlightFormat::kXyz: return ReadXyzFile(path);
    case FlightFormat::kCsv: return ReadCsvTable(path, dialect);
  }
  throw InputError("unknown flight-data format");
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
  // What the format detection cannot tell (no known extension or signature) is read as
  // a recording CSV, whose reader says what is wrong with it.
  std::optional<FlightFormat> format;
  try {
    format = DetectFlightFormat(path);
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
  const ColumnTable table = ReadFlightFile(path);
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
