#include "model/xyz_file.hpp"

#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <iterator>
#include <limits>

#include "model/common.hpp"

namespace gradcomp {

namespace {

std::string_view TrimWs(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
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

ColumnTable ParseXyz(std::string_view text, const std::string& source) {
  ColumnTable t;
  t.source = source;
  std::string header;        // last comment line with names
  std::size_t header_line = 0;
  std::vector<std::size_t> ends;  // column c spans [ends[c-1], ends[c])
  bool in_data = false;
  std::size_t line_no = 0, pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    std::string_view line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::string_view trimmed = TrimWs(line);
    if (trimmed.empty()) continue;
    if (trimmed.front() == '/') {
      if (in_data) continue;  // comments between data lines
      const auto toks = Tokens(line.substr(line.find('/') + 1));
      if (!toks.empty()) {
        header = std::string(line);
        header_line = line_no;
      }
      continue;
    }
    if (trimmed.substr(0, 5) == "Line " || trimmed.substr(0, 4) == "Tie ") continue;
    if (!in_data) {
      if (header.empty())
        throw InputError(fmt::format("{}: line {}: data before a header; an XYZ file names its columns in a "
                                     "'/' comment line above the data",
                                     source, line_no));
      in_data = true;
      header[header.find('/')] = ' ';
      for (std::size_t i = 0; i < header.size();) {
        while (i < header.size() && (header[i] == ' ' || header[i] == '\t')) ++i;
        const std::size_t b = i;
        while (i < header.size() && header[i] != ' ' && header[i] != '\t') ++i;
        if (i > b) {
          const std::string name = header.substr(b, i - b);
          if (t.Find(name))
            throw InputError(fmt::format("{}: line {}: column name '{}' appears twice", source, header_line, name));
          t.names.push_back(name);
          ends.push_back(i);
        }
      }
      t.columns.assign(t.names.size(), {});
    }
    const std::size_t nc = t.names.size();
    std::vector<std::string_view> fields = Tokens(line);
    if (fields.size() != nc) {
      if (line.size() > ends.back() && !TrimWs(line.substr(ends.back())).empty())
        throw InputError(fmt::format("{}: line {}: {} fields, and text beyond the last column ({}) of the header "
                                     "on line {}; expected {} columns",
                                     source, line_no, fields.size(), t.names.back(), header_line, nc));
      fields.clear();
      for (std::size_t c = 0; c < nc; ++c) {
        const std::size_t b = c == 0 ? 0 : ends[c - 1];
        fields.push_back(b < line.size() ? TrimWs(line.substr(b, ends[c] - b)) : std::string_view());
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
                                       source, line_no, c + 1, t.names[c], f));
      }
      t.columns[c].push_back(v);
    }
    t.line_of_row.push_back(line_no);
  }
  if (header.empty())
    throw InputError(fmt::format("{}: no header: expected a '/' comment line naming the columns", source));
  if (t.line_of_row.empty())
    throw InputError(fmt::format("{}: no data lines after the header (line {})", source, header_line));
  return t;
}

ColumnTable ReadXyzFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open", path));
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return ParseXyz(text, path);
}

}  // namespace gradcomp
