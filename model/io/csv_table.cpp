#include "model/io/csv_table.hpp"
#include "model/io/line_reader.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <fmt/format.h>
#include <unordered_map>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <algorithm>

#include "model/common.hpp"

namespace gradcomp {

namespace {

std::string_view Trim(std::string_view s) { return TrimBlanks(s); }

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

// The lines of the table (model/io/line_reader.hpp), a byte-order mark dropped.
struct CsvTableReader::Lines : LineReader {
  using LineReader::LineReader;
  // The next line that is not blank (data lines and the header).
  bool NextNonBlank(std::string_view& line) {
    while (Next(line))
      if (!Trim(line).empty()) return true;
    return false;
  }
};

CsvTableReader::CsvTableReader(std::string_view text, const std::string& source, const CsvDialect& requested)
    : lines_(std::make_unique<Lines>(text, true)) {
  Begin(source, requested);
}

CsvTableReader::CsvTableReader(const std::string& path, const CsvDialect& requested)
    : lines_(std::make_unique<Lines>(path, true)) {
  Begin(path, requested);
}

CsvTableReader::~CsvTableReader() = default;

void CsvTableReader::Begin(const std::string& source, const CsvDialect& requested) {
  source_ = source;
  std::string_view l;
  bool found = false;
  while (lines_->NextNonBlank(l))
    if (Trim(l).front() != '#') {  // '#' comment lines before the header
      found = true;
      break;
    }
  if (!found) throw InputError(fmt::format("{}: empty file: expected a header row of column names", source));
  const std::string header(l);
  header_line_ = lines_->line_no();
  // The first data line decides the decimal mark; it is kept to be read as data.
  has_pending_ = lines_->NextNonBlank(l);
  if (has_pending_) pending_ = std::string(l), pending_no_ = lines_->line_no();
  dialect_ = DetectCsvDialect(header, has_pending_ ? std::string_view(pending_) : std::string_view(), source,
                              header_line_, requested);
  names_ = SplitCsvLine(header, dialect_.separator, source, header_line_);
  if (names_.size() > 1 && names_.back().empty()) {  // what spreadsheets write
    names_.pop_back();
    trailing_empty_ = true;
  }
  CheckColumnNames(names_, source, header_line_);
}

void CheckColumnNames(const std::vector<std::string>& names, const std::string& source, std::size_t line_no) {
  std::unordered_map<std::string_view, std::size_t> seen;
  seen.reserve(names.size());
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (names[c].empty())
      throw InputError(fmt::format("{}: line {}, column {}: empty column name in the header", source, line_no, c + 1));
    const auto [it, fresh] = seen.emplace(names[c], c);
    if (!fresh)
      throw InputError(fmt::format("{}: line {}: column name '{}' appears twice (columns {} and {})", source, line_no,
                                   names[c], it->second + 1, c + 1));
  }
}

void CsvTableReader::ParseRow(std::size_t line_no, std::string_view l, ColumnTable& t) const {
  const CsvDialect& d = dialect_;
  const std::string& source = source_;
  auto f = SplitCsvLine(l, d.separator, source, line_no);
  if (trailing_empty_ && f.size() == names_.size() + 1 && f.back().empty()) f.pop_back();
  if (f.size() != names_.size())
    throw InputError(fmt::format("{}: line {}: {} fields, expected {} as in the header (separator {})", source,
                                 line_no, f.size(), names_.size(), SeparatorName(d.separator)));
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
      if (res.ec != std::errc() || res.ptr != s.data() + s.size() || !std::isfinite(v)) {
        // Text: an error where the column is read (ColumnTable::text_fields), not here.
        v = std::numeric_limits<double>::quiet_NaN();
        if (!t.text_fields.count(c))
          t.text_fields[c] = fmt::format("{}: line {}, column {} ({}): expected a number, got '{}'{}", source, line_no,
                                         c + 1, names_[c], f[c],
                                         d.decimal == '.' && f[c].find(',') != std::string::npos
                                             ? " (a decimal comma? read with --decimal ',')"
                                             : "");
      }
    }
    t.columns[c].push_back(v);
  }
  t.line_of_row.push_back(line_no);
}

bool CsvTableReader::Next(ColumnTable& chunk, std::size_t max_rows) {
  chunk.source = source_;
  chunk.names = names_;
  chunk.columns.assign(names_.size(), {});
  chunk.line_of_row.clear();
  chunk.text_fields.clear();
  if (has_pending_) {
    has_pending_ = false;
    ParseRow(pending_no_, pending_, chunk);
    pending_.clear();
    pending_.shrink_to_fit();
  }
  std::string_view l;
  while (chunk.line_of_row.size() < std::max<std::size_t>(1, max_rows) && lines_->NextNonBlank(l))
    ParseRow(lines_->line_no(), l, chunk);
  rows_ += chunk.line_of_row.size();
  if (chunk.line_of_row.empty()) {
    if (rows_ == 0)
      throw InputError(fmt::format("{}: no data rows after the header (line {})", source_, header_line_));
    return false;
  }
  return true;
}

ColumnTable ParseCsvTable(std::string_view text, const std::string& source, const CsvDialect& requested) {
  CsvTableReader reader(text, source, requested);
  ColumnTable t;
  reader.Next(t, std::numeric_limits<std::size_t>::max());
  return t;
}

ColumnTable ReadCsvTable(const std::string& path, const CsvDialect& dialect) {
  CsvTableReader reader(path, dialect);
  ColumnTable t;
  reader.Next(t, std::numeric_limits<std::size_t>::max());
  return t;
}

std::unique_ptr<FlightSource> OpenCsvSource(const std::string& path, const CsvDialect& dialect, std::size_t chunk_rows) {
  return std::make_unique<TextFlightSource<CsvTableReader>>(std::make_unique<CsvTableReader>(path, dialect),
                                                            chunk_rows);
}

}  // namespace gradcomp
