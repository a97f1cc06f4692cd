#include "model/io/xyz_file.hpp"
#include "model/io/csv_table.hpp"
#include "model/io/line_reader.hpp"

#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <algorithm>

#include "model/common.hpp"

namespace gradcomp {

namespace {

// Blanks and a trailing carriage return.
std::string_view TrimWs(std::string_view s) {
  s = TrimBlanks(s);
  while (!s.empty() && s.back() == '\r') s = TrimBlanks(s.substr(0, s.size() - 1));
  return s;
}

std::vector<std::string_view> Tokens(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
    const std::size_t b = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t' && s[i] != '\r') ++i;
    if (i > b) out.push_back(s.substr(b, i - b));
  }
  return out;
}

}  // namespace

// The lines of the file (model/io/line_reader.hpp).
struct XyzFileReader::Lines : LineReader {
  using LineReader::LineReader;
};

XyzFileReader::XyzFileReader(std::string_view text, const std::string& source) : lines_(std::make_unique<Lines>(text, false)) {
  source_ = source;
}

XyzFileReader::XyzFileReader(const std::string& path) : lines_(std::make_unique<Lines>(path, false)) {
  source_ = path;
}

XyzFileReader::~XyzFileReader() = default;

bool XyzFileReader::Next(ColumnTable& t, std::size_t max_rows) {
  const std::string& source = source_;
  t.source = source;
  t.columns.assign(names_.size(), {});
  t.line_of_row.clear();
  std::string_view line;
  while (t.line_of_row.size() < std::max<std::size_t>(1, max_rows) && lines_->Next(line)) {
    const std::size_t line_no = lines_->line_no();
    const std::string_view trimmed = TrimWs(line);
    if (trimmed.empty()) continue;
    if (trimmed.front() == '/') {
      if (in_data_) continue;  // comments between data lines
      const auto toks = Tokens(line.substr(line.find('/') + 1));
      if (!toks.empty()) {
        header_ = std::string(line);
        header_line_ = line_no;
      }
      continue;
    }
    if (trimmed.substr(0, 5) == "Line " || trimmed.substr(0, 4) == "Tie ") continue;
    if (!in_data_) {
      if (header_.empty())
        throw InputError(fmt::format("{}: line {}: data before a header; an XYZ file names its columns in a "
                                     "'/' comment line above the data",
                                     source, line_no));
      in_data_ = true;
      header_[header_.find('/')] = ' ';
      for (std::size_t i = 0; i < header_.size();) {
        while (i < header_.size() && (header_[i] == ' ' || header_[i] == '\t')) ++i;
        const std::size_t b = i;
        while (i < header_.size() && header_[i] != ' ' && header_[i] != '\t') ++i;
        if (i > b) {
          names_.push_back(header_.substr(b, i - b));
          ends_.push_back(i);
        }
      }
      CheckColumnNames(names_, source, header_line_);
      t.columns.assign(names_.size(), {});
    }
    const std::size_t nc = names_.size();
    std::vector<std::string_view> fields = Tokens(line);
    if (fields.size() != nc) {
      if (line.size() > ends_.back() && !TrimWs(line.substr(ends_.back())).empty())
        throw InputError(fmt::format("{}: line {}: {} fields, and text beyond the last column ({}) of the header "
                                     "on line {}; expected {} columns",
                                     source, line_no, fields.size(), names_.back(), header_line_, nc));
      fields.clear();
      for (std::size_t c = 0; c < nc; ++c) {
        const std::size_t b = c == 0 ? 0 : ends_[c - 1];
        fields.push_back(b < line.size() ? TrimWs(line.substr(b, ends_[c] - b)) : std::string_view());
      }
    }
    for (std::size_t c = 0; c < nc; ++c) {
      const std::string_view f = fields[c];
      double v = std::numeric_limits<double>::quiet_NaN();
      if (!f.empty() && f != "*") {
        const char* b = f.data();
        if (*b == '+') ++b;
        const auto res = std::from_chars(b, f.data() + f.size(), v);
        if (res.ec != std::errc() || res.ptr != f.data() + f.size() || !std::isfinite(v))
          throw InputError(fmt::format("{}: line {}, column {} ({}): expected a number, '*' or nothing, got '{}'",
                                       source, line_no, c + 1, names_[c], f));
      }
      t.columns[c].push_back(v);
    }
    t.line_of_row.push_back(line_no);
  }
  t.names = names_;
  rows_ += t.line_of_row.size();
  if (!t.line_of_row.empty()) return true;
  if (header_.empty())
    throw InputError(fmt::format("{}: no header: expected a '/' comment line naming the columns", source));
  if (rows_ == 0)
    throw InputError(fmt::format("{}: no data lines after the header (line {})", source, header_line_));
  return false;
}

ColumnTable ParseXyz(std::string_view text, const std::string& source) {
  XyzFileReader reader(text, source);
  ColumnTable t;
  reader.Next(t, std::numeric_limits<std::size_t>::max());
  return t;
}

ColumnTable ReadXyzFile(const std::string& path) {
  XyzFileReader reader(path);
  ColumnTable t;
  reader.Next(t, std::numeric_limits<std::size_t>::max());
  return t;
}

std::unique_ptr<FlightSource> OpenXyzSource(const std::string& path, const CsvDialect&, std::size_t chunk_rows) {
  return std::make_unique<TextFlightSource<XyzFileReader>>(std::make_unique<XyzFileReader>(path), chunk_rows);
}

}  // namespace gradcomp
