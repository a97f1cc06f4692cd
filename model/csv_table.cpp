#include "model/csv_table.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <iterator>
#include <limits>

#include "model/common.hpp"

namespace gradcomp {

namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

const char* SeparatorName(char c) { return c == ',' ? "','" : c == ';' ? "';'" : "tab"; }
const char* SeparatorOption(char c) { return c == ',' ? "--separator ','" : c == ';' ? "--separator ';'" : "--separator tab"; }

// Counts of each separator outside quotes.
void CountSeparators(std::string_view line, int counts[3]) {
  bool q = false;
  for (char ch : line) {
    if (ch == '"') q = !q;
    else if (!q) counts[0] += ch == ',', counts[1] += ch == ';', counts[2] += ch == '\t';
  }
}

bool LooksLikeDecimalComma(std::string_view f) {
  // digits ',' digits, optionally signed, no '.'
  f = Trim(f);
  if (!f.empty() && (f.front() == '-' || f.front() == '+')) f.remove_prefix(1);
  const std::size_t c = f.find(',');
  if (c == std::string_view::npos || c == 0 || c + 1 >= f.size()) return false;
  for (std::size_t i = 0; i < f.size(); ++i)
    if (i != c && !(f[i] >= '0' && f[i] <= '9') && f[i] != 'e' && f[i] != 'E' && f[i] != '-' && f[i] != '+')
      return false;
  return true;
}

}  // namespace

std::vector<std::string> SplitCsvLine(std::string_view line, char sep, const std::string& source,
                                      std::size_t line_no) {
  std::vector<std::string> out;
  std::string cur;
  std::size_t i = 0;
  while (true) {
    cur.clear();
    // Leading blanks before an opening quote are allowed.
    std::size_t j = i;
    while (j < line.size() && line[j] == ' ') ++j;
    if (j < line.size() && line[j] == '"') {
      i = j + 1;
      while (true) {
        if (i >= line.size())
          throw InputError(fmt::format("{}: line {}: a quoted field is not closed (quotes spanning lines are not "
                                       "read)",
                                       source, line_no));
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') {
            cur += '"';
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        cur += line[i++];
      }
      while (i < line.size() && line[i] != sep) {
        if (line[i] != ' ' && line[i] != '\t')
          throw InputError(fmt::format("{}: line {}, field {}: text after a closing quote", source, line_no,
                                       out.size() + 1));
        ++i;
      }
    } else {
      const std::size_t e = line.find(sep, i);
      cur = std::string(Trim(line.substr(i, e == std::string_view::npos ? line.npos : e - i)));
      i = e == std::string_view::npos ? line.size() : e;
    }
    out.push_back(cur);
    if (i >= line.size()) break;
    ++i;  // the separator
    if (i == line.size()) {
      out.emplace_back();
      break;
    }
  }
  return out;
}

CsvDialect DetectCsvDialect(std::string_view header, std::string_view first_data, const std::string& source,
                            std::size_t header_line_no, CsvDialect requested) {
  CsvDialect d = requested;
  if (d.separator == 0) {
    int counts[3] = {0, 0, 0};
    CountSeparators(header, counts);
    const char seps[3] = {',', ';', '\t'};
    int kinds = 0;
    for (int k = 0; k < 3; ++k)
      if (counts[k] > 0) ++kinds, d.separator = seps[k];
    if (kinds == 0) d.separator = ',';
    if (kinds > 1) {
      std::string found;
      for (int k = 0; k < 3; ++k)
        if (counts[k] > 0) found += fmt::format("{}{} x {}", found.empty() ? "" : ", ", counts[k], SeparatorName(seps[k]));
      throw InputError(fmt::format("{}: line {}: the header holds more than one kind of separator ({}); say which "
                                   "one separates the columns with --separator ',' | ';' | tab",
                                   source, header_line_no, found));
    }
  }
  if (d.decimal == 0) {
    d.decimal = '.';
    if (d.separator != ',' && !first_data.empty()) {
      bool comma = false, point = false;
      for (const auto& f : SplitCsvLine(first_data, d.separator, source, header_line_no + 1)) {
        if (f.find(',') != std::string::npos) {
          if (!LooksLikeDecimalComma(f) || f.find('.') != std::string::npos)
            throw InputError(fmt::format("{}: field '{}' after the header on line {}: with {} separators this could "
                                         "be a decimal comma or a thousands separator; say which with --decimal ',' "
                                         "or --decimal '.'",
                                         source, f, header_line_no, SeparatorName(d.separator)));
          comma = true;
        }
        if (f.find('.') != std::string::npos) point = true;
      }
      if (comma && point)
        throw InputError(fmt::format("{}: the first data row after line {} has numbers with decimal commas and "
                                     "with decimal points; say which with --decimal ',' or --decimal '.'",
                                     source, header_line_no));
      if (comma) d.decimal = ',';
    }
  }
  if (d.decimal == ',' && d.separator == ',')
    throw InputError(fmt::format("{}: decimal commas cannot be read from ','-separated columns; the file needs "
                                 "{} or tab separators",
                                 source, SeparatorOption(';')));
  return d;
}

ColumnTable ParseCsvTable(std::string_view text, const std::string& source, const CsvDialect& requested) {
  if (text.size() >= 3 && std::memcmp(text.data(), "\xEF\xBB\xBF", 3) == 0) text.remove_prefix(3);
  std::vector<std::pair<std::size_t, std::string_view>> lines;
  std::size_t pos = 0, no = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    std::string_view l = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++no;
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    if (Trim(l).empty()) continue;
    if (lines.empty() && Trim(l).front() == '#') continue;
    lines.emplace_back(no, l);
  }
  if (lines.empty()) throw InputError(fmt::format("{}: empty file: expected a header row of column names", source));
  const CsvDialect d = DetectCsvDialect(lines[0].second, lines.size() > 1 ? lines[1].second : std::string_view(),
                                        source, lines[0].first, requested);
  ColumnTable t;
  t.source = source;
  t.names = SplitCsvLine(lines[0].second, d.separator, source, lines[0].first);
  bool trailing_empty = false;
  if (t.names.size() > 1 && t.names.back().empty()) {  // what spreadsheets write
    t.names.pop_back();
    trailing_empty = true;
  }
  for (std::size_t c = 0; c < t.names.size(); ++c) {
    if (t.names[c].empty())
      throw InputError(fmt::format("{}: line {}, column {}: empty column name in the header", source,
                                   lines[0].first, c + 1));
    for (std::size_t k = 0; k < c; ++k)
      if (t.names[k] == t.names[c])
        throw InputError(fmt::format("{}: line {}: column name '{}' appears twice (columns {} and {})", source,
                                     lines[0].first, t.names[c], k + 1, c + 1));
  }
  t.columns.assign(t.names.size(), {});
  for (std::size_t li = 1; li < lines.size(); ++li) {
    const auto [line_no, l] = lines[li];
    auto f = SplitCsvLine(l, d.separator, source, line_no);
    if (trailing_empty && f.size() == t.names.size() + 1 && f.back().empty()) f.pop_back();
    if (f.size() != t.names.size())
      throw InputError(fmt::format("{}: line {}: {} fields, expected {} as in the header (separator {})", source,
                                   line_no, f.size(), t.names.size(), SeparatorName(d.separator)));
    for (std::size_t c = 0; c < f.size(); ++c) {
      std::string s = f[c];
      double v = std::numeric_limits<double>::quiet_NaN();
      if (!(s.empty() || s == "nan" || s == "NaN" || s == "NAN" || s == "NA")) {
        if (d.decimal == ',')
          for (char& ch : s)
            if (ch == ',') ch = '.';
        const char* b = s.data();
        if (*b == '+') ++b;
        const auto res = std::from_chars(b, s.data() + s.size(), v);
        if (res.ec != std::errc() || res.ptr != s.data() + s.size() || !std::isfinite(v))
          throw InputError(fmt::format("{}: line {}, column {} ({}): expected a number, got '{}'{}", source, line_no,
                                       c + 1, t.names[c], f[c],
                                       d.decimal == '.' && f[c].find(',') != std::string::npos
                                           ? " (a decimal comma? read with --decimal ',')"
                                           : ""));
      }
      t.columns[c].push_back(v);
    }
    t.line_of_row.push_back(line_no);
  }
  if (t.line_of_row.empty())
    throw InputError(fmt::format("{}: no data rows after the header (line {})", source, lines[0].first));
  return t;
}

ColumnTable ReadCsvTable(const std::string& path, const CsvDialect& dialect) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open", path));
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return ParseCsvTable(text, path, dialect);
}

}  // namespace gradcomp
