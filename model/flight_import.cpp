#include "model/flight_import.hpp"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <iterator>

#include "model/atomic_file.hpp"
#include "model/common.hpp"
#include "model/hdf5_file.hpp"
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

}  // namespace gradcomp
