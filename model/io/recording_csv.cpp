#include "model/io/recording_csv.hpp"

#include "model/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fmt/compile.h>
#include <fmt/format.h>
#include <fstream>
#include <iterator>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <unordered_map>

#include "model/io/atomic_file.hpp"
#include "model/io/csv_table.hpp"
#include "model/io/line_reader.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

namespace gradcomp {

namespace {

// Where a column's values go.
enum class Slot : std::uint8_t { kIgnore, kB, kGref, kGtrue, kT, kAttitude, kF, kFref, kFSensors };
struct Target {
  Slot slot = Slot::kIgnore;
  std::uint8_t index = 0;
};

// Each slot's columns in a Recording (model/recording.hpp's table, in Slot order after
// kIgnore, which has none).
using SlotColumns = RowVectorField;
constexpr SlotColumns kNoColumns{nullptr, nullptr, 0};
const SlotColumns& ColumnsOf(Slot s) {
  return s == Slot::kIgnore ? kNoColumns : kRowVectorFields[static_cast<std::size_t>(s) - 1];
}
// Values per row of the slot in rec: the vector sensors' width grows past four sensors.
std::size_t WidthOf(const Recording& rec, Slot s) { return s == Slot::kB ? rec.BWidth() : ColumnsOf(s).width; }
// The slot's values vector when rec has it, else nullptr.
std::vector<double>* HeldColumns(Recording& rec, Slot s) {
  const SlotColumns& c = ColumnsOf(s);
  return c.values && (!c.has || rec.*c.has) ? &(rec.*c.values) : nullptr;
}
constexpr Slot kSlots[] = {Slot::kB, Slot::kGref, Slot::kGtrue, Slot::kT, Slot::kAttitude,
                           Slot::kF, Slot::kFref, Slot::kFSensors};

// One data row's values by slot, as the text and the column parsers store them; absent
// sensors stay NaN.
struct RowValues {
  double b[3 * kMaxRecordingSensors], gr[9], gt[9], att[3], fi[4] = {0, 0, 0, 0}, t = 0.0, fs = 0.0, fr = 0.0;
  RowValues() { std::fill(std::begin(b), std::end(b), std::numeric_limits<double>::quiet_NaN()); }
  // Field values limited to |x| <= kMaxAbsValue (not t or the attitude).
  static bool Bounded(Slot s) {
    return s == Slot::kB || s == Slot::kGref || s == Slot::kGtrue || s == Slot::kF || s == Slot::kFref ||
           s == Slot::kFSensors;
  }
  // The slot's values (ColumnsOf(s).width of them).
  double* Of(Slot s) {
    switch (s) {
      case Slot::kB: return b;
      case Slot::kGref: return gr;
      case Slot::kGtrue: return gt;
      case Slot::kAttitude: return att;
      case Slot::kT: return &t;
      case Slot::kF: return &fs;
      case Slot::kFref: return &fr;
      case Slot::kFSensors: return fi;
      case Slot::kIgnore: break;
    }
    return nullptr;
  }
  void Set(Target tg, double v) {
    if (double* d = Of(tg.slot)) d[tg.index] = v;
  }
  // The row's values onto the columns rec has (rows and lines are the caller's).
  void AppendTo(Recording& rec) {
    for (Slot s : kSlots)
      if (std::vector<double>* v = HeldColumns(rec, s)) v->insert(v->end(), Of(s), Of(s) + WidthOf(rec, s));
  }
};

// Room for `rows` more rows in every column rec has, through `reserve(vector, size)`.
template <typename Reserve>
void ReserveRows(Recording& rec, std::size_t rows, Reserve reserve) {
  for (Slot s : kSlots)
    if (std::vector<double>* v = HeldColumns(rec, s)) reserve(*v, v->size() + WidthOf(rec, s) * rows);
}

constexpr double kMaxAbsValue = 1e9;

// A bad row left out (ReadOptions::skip_bad_rows): counted, and named while few.
void SkipRow(Recording& rec, const char* message) {
  if (rec.skipped.size() < Recording::kSkippedListed) rec.skipped.emplace_back(message);
  ++rec.skipped_rows;
}

std::string_view Trim(std::string_view s) { return TrimBlanks(s); }

bool IsBlank(std::string_view s) { return Trim(s).empty(); }

// Spreadsheet dialects (';' or tab separators, quoted fields, an empty trailing column,
// decimal commas): rewritten line by line into the plain dialect, so that line numbers
// in messages stay those of the file. Empty when the text is already plain.
std::string NormalizeDialect(std::string_view text, const std::string& source) {
  LineReader reader(text, /*strip_bom=*/true);
  std::string_view line;
  std::size_t header_no = 0;
  std::string_view header, first_data;
  while (reader.Next(line)) {
    if (IsBlank(line) || (header_no == 0 && Trim(line).front() == '#')) continue;
    if (header_no == 0) {
      header = line;
      header_no = reader.line_no();
    } else {
      first_data = line;
      break;
    }
  }
  if (header_no == 0) return {};
  const bool plain = header.find_first_of(";\t\"") == std::string_view::npos && !header.empty() &&
                     header.back() != ',';
  if (plain) return {};
  CsvDialect d;
  try {
    d = DetectCsvDialect(header, first_data, source, header_no);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{} (gradcomp import {} --separator S --decimal D --out REC.csv reads it)",
                                 e.what(), source));
  }
  const std::vector<std::string> names = SplitCsvLine(header, d.separator, source, header_no);
  const bool trailing = names.size() > 1 && names.back().empty();
  std::string out;
  out.reserve(text.size());
  LineReader again(text, /*strip_bom=*/true);
  bool seen_header = false;
  while (again.Next(line)) {
    const std::size_t no = again.line_no();
    if (IsBlank(line) || (!seen_header && Trim(line).front() == '#')) {
      out.append(line).push_back('\n');
      continue;
    }
    seen_header = true;
    std::vector<std::string> f = SplitCsvLine(line, d.separator, source, no);
    if (trailing && f.size() == names.size() && f.back().empty()) f.pop_back();
    for (std::size_t i = 0; i < f.size(); ++i) {
      std::string& v = f[i];
      if (no != header_no && d.decimal == ',')
        for (char& ch : v)
          if (ch == ',') ch = '.';
      if (v.find(',') != std::string::npos)
        throw InputError(fmt::format("{}: line {}, field {}: '{}' holds a comma, which a recording's column "
                                     "names and numbers cannot",
                                     source, no, i + 1, v));
      if (i) out.push_back(',');
      out += v;
    }
    out.push_back('\n');
  }
  return out;
}
constexpr std::size_t kMinArrayComment = 2;  // sensors an array comment gives at least

Target TargetOf(std::uint16_t code) { return {static_cast<Slot>(code >> 8), static_cast<std::uint8_t>(code & 0xFF)}; }
std::uint16_t CodeOf(Target t) { return static_cast<std::uint16_t>((static_cast<unsigned>(t.slot) << 8) | t.index); }

// A comment line "# array positions_m = [[x, y, z], ...]" into rec; other comments
// are kept only.
void ReadComment(std::string_view line, std::size_t line_no, Recording& rec) {
  rec.comments.emplace_back(line);
  std::string_view c = Trim(line);
  c.remove_prefix(1);  // '#'
  c = Trim(c);
  if (c.substr(0, kArrayCommentKey.size()) != kArrayCommentKey) return;
  c.remove_prefix(kArrayCommentKey.size());
  c = Trim(c);
  const auto bad = [&](const char* what) {
    throw InputError(fmt::format("{}: line {}: comment '{}': {}; expected \"# {} = [[x, y, z], [x, y, z], "
                                 "...]\" (the sensors' positions in m, sensor 1 first)",
                                 rec.source, line_no, Trim(line), what, kArrayCommentKey));
  };
  if (c.empty() || c.front() != '=') bad("no '='");
  c.remove_prefix(1);
  std::vector<double> v;
  const char* p = c.data();
  const char* const end = p + c.size();
  while (p < end) {
    if (*p == '[' || *p == ']' || *p == ',' || *p == ' ' || *p == '\t') {
      ++p;
      continue;
    }
    double x = 0;
    const auto res = std::from_chars(p, end, x);
    if (res.ec != std::errc() || !std::isfinite(x)) bad("not a list of numbers");
    v.push_back(x);
    p = res.ptr;
  }
  if (v.size() % 3 != 0 || v.size() < 3 * kMinArrayComment || v.size() > 3 * static_cast<std::size_t>(kMaxRecordingSensors))
    bad(fmt::format("{} numbers instead of 3 per sensor for {} to {} sensors", v.size(), kMinArrayComment,
                    kMaxRecordingSensors)
            .c_str());
  if (rec.has_array) bad("the array is given twice");
  rec.array_positions_m.clear();
  for (std::size_t i = 0; i < v.size() / 3; ++i) rec.array_positions_m.emplace_back(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  rec.has_array = true;
}
}  // namespace

std::string NormalizeRecordingDialect(std::string_view text, const std::string& source) {
  return NormalizeDialect(text, source);
}

CsvRecordingParser::CsvRecordingParser(std::string_view text, const std::string& source, const ReadOptions& opt)
    : opt_(opt) {
  Recording& rec = header_;
  rec.source = source;
  LineReader reader(text, /*strip_bom=*/true);
  std::string_view line;
  bool have_header = false;
  while (reader.Next(line)) {
    if (IsBlank(line)) continue;
    if (Trim(line).front() == '#') {
      ReadComment(line, reader.line_no(), rec);
      continue;
    }
    have_header = true;
    break;
  }
  if (!have_header)
    throw InputError(fmt::format(
        "{}: empty file: expected a header row naming at least the columns b1x..b4z", source));
  const std::size_t header_line_no = reader.line_no();
  header_line_no_ = header_line_no;

  // Header.
  std::vector<std::string>& names = names_;
  for (std::size_t start = 0;;) {
    const std::size_t comma = line.find(',', start);
    names.emplace_back(Trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  CheckColumnNames(names, source, header_line_no);
  std::unordered_map<std::string, std::size_t> seen;
  for (std::size_t c = 0; c < names.size(); ++c) seen.emplace(names[c], c);
  std::vector<Target> targets(names.size());
  auto find = [&](const std::string& n) -> long {
    auto it = seen.find(n);
    return it == seen.end() ? -1 : static_cast<long>(it->second);
  };
  std::vector<std::string> missing;
  const int min_sensors = std::clamp(opt.min_sensors, 1, kMaxRecordingSensors);
  // The sensors a command reads: four, or its own count when larger (b5x... of a
  // four-sensor command are unknown columns, ignored).
  const int max_sensors = std::max(4, min_sensors);
  int sensor_cols[kMaxRecordingSensors] = {};
  for (int i = 0; i < 3 * max_sensors; ++i) {
    const long c = find(SensorColumnName(i / 3, i % 3));
    if (c >= 0) {
      targets[static_cast<std::size_t>(c)] = {Slot::kB, static_cast<std::uint8_t>(i)};
      ++sensor_cols[i / 3];
    }
  }
  int last = -1;  // the last sensor with any column
  for (int k = 0; k < max_sensors; ++k)
    if (sensor_cols[k] > 0) last = k;
  // Sensors 1..max(min_sensors, last + 1) must be complete: a command's own sensors,
  // and no sensor after a gap or half present.
  rec.sensors = std::max(min_sensors, last + 1);
  for (int k = 0; k < rec.sensors; ++k)
    for (int axis = 0; axis < 3; ++axis)
      if (find(SensorColumnName(k, axis)) < 0) missing.push_back(SensorColumnName(k, axis));
  if (!missing.empty()) {
    if (min_sensors == 4)
      throw InputError(fmt::format("{}: line {}: missing required column(s) {}; a recording needs "
                                   "b1x,b1y,b1z,b2x,b2y,b2z,b3x,b3y,b3z,b4x,b4y,b4z (nT)",
                                   source, header_line_no, fmt::join(missing, ", ")));
    throw InputError(fmt::format("{}: line {}: missing column(s) {}; this command needs {} complete "
                                 "(bNx,bNy,bNz in nT) and any further sensors complete and numbered without gaps",
                                 source, header_line_no, fmt::join(missing, ", "),
                                 min_sensors == 1 ? std::string("sensor b1")
                                                  : fmt::format("sensors b1..b{}", min_sensors)));
  }
  // Optional groups: all members or none.
  auto group = [&](const std::string& what, const std::vector<std::string>& members, Slot slot) {
    std::vector<std::string> absent;
    std::size_t present = 0;
    for (std::size_t i = 0; i < members.size(); ++i) {
      const long c = find(members[i]);
      if (c < 0) {
        absent.push_back(members[i]);
      } else {
        ++present;
        targets[static_cast<std::size_t>(c)] = {slot, static_cast<std::uint8_t>(i)};
      }
    }
    if (present != 0 && present != members.size())
      throw InputError(fmt::format("{}: line {}: incomplete {} columns: missing {}", source,
                                   header_line_no, what, fmt::join(absent, ", ")));
    return present == members.size();
  };
  std::vector<std::string> gref_names, gtrue_names;
  for (const char* s : kTensorSuffix) {
    gref_names.push_back(std::string("gref_") + s);
    gtrue_names.push_back(std::string("gtrue_") + s);
  }
  // A group the command does not read stays ignored, as an unknown column.
  const auto used = [&](ColumnGroup g, const std::string& what, const std::vector<std::string>& members, Slot slot) {
    return (opt.columns & g) != 0 && group(what, members, slot);
  };
  rec.has_gref = used(kColumnsGref, "gref", gref_names, Slot::kGref);
  rec.has_gtrue = used(kColumnsGtrue, "gtrue", gtrue_names, Slot::kGtrue);
  rec.has_attitude = used(kColumnsAttitude, "attitude", {"roll", "pitch", "yaw"}, Slot::kAttitude);
  rec.has_t = used(kColumnsTime, "time", {"t"}, Slot::kT);
  rec.has_f = used(kColumnsF, "scalar magnetometer", {"f_nT"}, Slot::kF);
  rec.has_fref = used(kColumnsFref, "scalar magnetometer truth", {"fref_nT"}, Slot::kFref);
  rec.has_f_sensors =
      used(kColumnsFSensors, "per-sensor magnitude", {"f1_nT", "f2_nT", "f3_nT", "f4_nT"}, Slot::kFSensors);
  if (opt.keep_lines) rec.header_line = std::string(line);
  targets_.reserve(targets.size());
  for (const Target& t : targets) targets_.push_back(CodeOf(t));
  data_ = reader.rest();
}

void CsvRecordingParser::ParseRows(std::string_view text, std::size_t line_no_before, Recording& rec,
                                   std::size_t rows_hint) const {
  const std::string& source = header_.source;
  const std::vector<std::string>& names = names_;
  const ReadOptions& opt = opt_;
  LineReader reader(text, line_no_before);
  std::string_view line;
  const std::size_t estimate =
      rows_hint > 0 ? rows_hint : static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) + 1;
  ReserveRows(rec, estimate, ReserveLarge);
  if (opt.keep_lines) rec.lines.reserve(rec.lines.size() + estimate);
  const std::size_t ncol = names.size();
  RowValues row;
  while (reader.Next(line)) {
    if (IsBlank(line)) continue;
    try {
      std::size_t col = 0;
      const char* p = line.data();
      const char* const end = p + line.size();
      auto raw_field = [&](const char* from) {  // for messages only
        const void* cp = std::memchr(from, ',', static_cast<std::size_t>(end - from));
        return std::string_view(from, static_cast<std::size_t>((cp ? static_cast<const char*>(cp) : end) - from));
      };
      auto trimmed_field = [&](const char* from) {  // as the number was read: trimmed, no '+'
        std::string_view f = Trim(raw_field(from));
        if (!f.empty() && f.front() == '+') f.remove_prefix(1);
        return f;
      };
      while (true) {
        if (col >= ncol)
          throw InputError(fmt::format("{}: line {}: too many fields: expected {} as in the header",
                                       source, reader.line_no(), ncol));
        const Target tg = TargetOf(targets_[col]);
        if (tg.slot == Slot::kIgnore) {
          const void* cp = std::memchr(p, ',', static_cast<std::size_t>(end - p));
          p = cp ? static_cast<const char*>(cp) : end;
        } else {
          const char* const fstart = p;
          const char* q = p;
          while (q < end && (*q == ' ' || *q == '\t')) ++q;
          if (q < end && *q == '+') ++q;
          double v = 0.0;
          const auto res = std::from_chars(q, end, v);
          const char* r = res.ptr;
          while (r < end && (*r == ' ' || *r == '\t')) ++r;
          if (res.ec == std::errc::invalid_argument || (r < end && *r != ','))
            throw InputError(fmt::format("{}: line {}, column {} ({}): expected a number, got '{}'",
                                         source, reader.line_no(), col + 1, names[col], raw_field(fstart)));
          if (res.ec == std::errc::result_out_of_range || !std::isfinite(v))
            throw InputError(fmt::format("{}: line {}, column {} ({}): expected a finite number, got '{}'",
                                         source, reader.line_no(), col + 1, names[col], trimmed_field(fstart)));
          if (RowValues::Bounded(tg.slot) && std::fabs(v) > kMaxAbsValue)
            throw InputError(fmt::format("{}: line {}, column {} ({}): value {} is out of range (|x| <= {:g})",
                                         source, reader.line_no(), col + 1, names[col], trimmed_field(fstart),
                                         kMaxAbsValue));
          row.Set(tg, v);
          p = r;
        }
        ++col;
        if (p == end) break;
        ++p;  // the comma
      }
      if (col != ncol)
        throw InputError(fmt::format("{}: line {}: too few fields: expected {} as in the header, found {}",
                                     source, reader.line_no(), ncol, col));
    } catch (const InputError& e) {
      if (!opt.skip_bad_rows) throw;
      SkipRow(rec, e.what());
      continue;
    }
    row.AppendTo(rec);
    if (opt.keep_lines) rec.lines.emplace_back(line);
    ++rec.rows;
  }
}

void CsvRecordingParser::AppendColumns(const std::vector<const double*>& columns, std::size_t count,
                                       std::size_t first_row, Recording& rec) const {
  const std::string& source = header_.source;
  const std::size_t ncol = names_.size();
  if (columns.size() != ncol) throw std::logic_error("AppendColumns: one pointer per header column expected");
  ReserveRows(rec, count, ReserveLarge);
  if (!opt_.keep_lines && ScatterColumns(columns, count, rec)) return;
  RowValues row;
  for (std::size_t r = 0; r < count; ++r) {
    try {
      for (std::size_t col = 0; col < ncol; ++col) {
        const Target tg = TargetOf(targets_[col]);
        if (tg.slot == Slot::kIgnore) continue;
        const double v = columns[col][r];
        if (!std::isfinite(v))
          throw InputError(fmt::format("{}: row {}, column {}: expected a finite number, got {}", source,
                                       first_row + r + 1, names_[col], v));
        if (RowValues::Bounded(tg.slot) && std::fabs(v) > kMaxAbsValue)
          throw InputError(fmt::format("{}: row {}, column {}: value {} is out of range (|x| <= {:g})", source,
                                       first_row + r + 1, names_[col], v, kMaxAbsValue));
        row.Set(tg, v);
      }
    } catch (const InputError& e) {
      if (!opt_.skip_bad_rows) throw;
      SkipRow(rec, e.what());
      continue;
    }
    row.AppendTo(rec);
    if (opt_.keep_lines) {
      std::string line;
      for (std::size_t c = 0; c < ncol; ++c)
        fmt::format_to(std::back_inserter(line), "{}{}", c ? "," : "", columns[c] ? columns[c][r] : 0.0);
      rec.lines.push_back(std::move(line));
    }
    ++rec.rows;
  }
}

bool CsvRecordingParser::ScatterColumns(const std::vector<const double*>& columns, std::size_t count,
                                        Recording& rec) const {
  // The checks of the row-by-row loop above, column by column: finite, and bounded
  // where RowValues::Bounded (one comparison: NaN and infinities fail it too).
  const std::size_t ncol = names_.size();
  for (std::size_t col = 0; col < ncol; ++col) {
    const Target tg = TargetOf(targets_[col]);
    if (tg.slot == Slot::kIgnore) continue;
    const double limit = RowValues::Bounded(tg.slot) ? kMaxAbsValue : std::numeric_limits<double>::max();
    const double* v = columns[col];
    bool good = true;
    for (std::size_t r = 0; r < count; ++r) good &= std::fabs(v[r]) <= limit;
    if (!good) return false;
  }
  // Every value good: the rows the loop would append, each column scattered whole.
  const std::size_t r0 = rec.rows;
  for (Slot s : kSlots)
    if (std::vector<double>* v = HeldColumns(rec, s))  // absent sensors NaN
      v->resize(v->size() + WidthOf(rec, s) * count, s == Slot::kB ? std::numeric_limits<double>::quiet_NaN() : 0.0);
  for (std::size_t col = 0; col < ncol; ++col) {
    const Target tg = TargetOf(targets_[col]);
    std::vector<double>* dst = HeldColumns(rec, tg.slot);
    if (!dst) continue;
    const std::size_t width = WidthOf(rec, tg.slot);
    double* out = dst->data() + r0 * width + tg.index;
    const double* v = columns[col];
    for (std::size_t r = 0; r < count; ++r) out[r * width] = v[r];
  }
  rec.rows += count;
  return true;
}

Recording ParseRecordingCsv(std::string_view text, const std::string& source, const ReadOptions& opt) {
  const std::string normalized = NormalizeDialect(text, source);
  if (!normalized.empty()) text = normalized;
  const CsvRecordingParser parser(text, source, opt);
  Recording rec = parser.header();
  parser.ParseRows(parser.data(), parser.header_line_no(), rec);
  if (rec.rows == 0)
    throw InputError(fmt::format("{}: no data rows after the header (line {})", source, parser.header_line_no()));
  return rec;
}

namespace {
// A read-only private mapping of a regular file, unmapped on scope exit.
class MappedFile {
 public:
  MappedFile(void* p, std::size_t n) : p_(p), n_(n) {}
  ~MappedFile() { ::munmap(p_, n_); }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  std::string_view text() const { return {static_cast<const char*>(p_), n_}; }

 private:
  void* p_;
  std::size_t n_;
};
}  // namespace

Recording ReadRecordingCsv(const std::string& path, const ReadOptions& opt) {
  // Regular files are mapped (no copy into fresh memory); anything else is read.
  {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw InputError(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
    struct stat st {};
    if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
      void* p = ::mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
      ::close(fd);
      if (p != MAP_FAILED) {
        ::madvise(p, static_cast<std::size_t>(st.st_size), MADV_SEQUENTIAL);
        const MappedFile file(p, static_cast<std::size_t>(st.st_size));
        return ParseRecordingCsv(file.text(), path, opt);
      }
    } else {
      ::close(fd);
    }
  }
  return ParseRecordingCsv(ReadWholeFile(path), path, opt);
}

void CheckRecordable(const std::string& path, const std::vector<SimulatedSample>& samples, std::size_t first) {
  // Never write what the reader would reject: every field and tensor value finite
  // and within |x| <= kMaxAbsValue. (The column's name is made only for the message.)
  const bool scalar = !samples.empty() && !std::isnan(samples.front().f_nT);
  const auto ok = [](double v) { return std::isfinite(v) && std::fabs(v) <= kMaxAbsValue; };
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto& smp = samples[i];
    auto fail = [&](double v, const std::string& column) {
      throw InputError(fmt::format("{}: sample {}: {} = {:g} is beyond what a recording holds (|x| <= {:g}); "
                                   "the scenario's magnitudes (moments, noise, distances) are out of range",
                                   path, first + i + 1, column, v, kMaxAbsValue));
    };
    for (int k = 0; k < 4; ++k)
      for (int a = 0; a < 3; ++a)
        if (!ok(smp.b_nT[k][a])) fail(smp.b_nT[k][a], fmt::format("b{}{}", k + 1, "xyz"[a]));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        if (!ok(smp.gref(r, c))) fail(smp.gref(r, c), "gref");
        if (!ok(smp.gtrue(r, c))) fail(smp.gtrue(r, c), "gtrue");
      }
    if (scalar) {
      if (!ok(smp.f_nT)) fail(smp.f_nT, "f_nT");
      if (!ok(smp.fref_nT)) fail(smp.fref_nT, "fref_nT");
    }
  }
}

SimulatedCsvWriter::SimulatedCsvWriter(const std::string& path, bool scalar, const std::string& comment,
                                       const std::array<Vec3, 4>* positions_m, bool geographic)
    : path_(path), scalar_(scalar), geographic_(geographic), file_(path) {
  auto it = fmt::appender(buf_);
  if (!comment.empty()) fmt::format_to(it, "# {}\n", comment);
  if (positions_m) fmt::format_to(it, "# {}\n", ArrayComment(*positions_m));
  fmt::format_to(it, "t,roll,pitch,yaw,{}", fmt::join(RequiredColumns(), ","));
  for (const char* s : kTensorSuffix) fmt::format_to(it, ",gref_{}", s);
  for (const char* s : kTensorSuffix) fmt::format_to(it, ",gtrue_{}", s);
  if (scalar) fmt::format_to(it, ",f_nT,fref_nT");
  if (geographic) fmt::format_to(it, ",lat,lon,height_km,date");
  buf_.push_back('\n');
}

void SimulatedCsvWriter::Append(const std::vector<SimulatedSample>& samples, std::size_t first) {
  CheckRecordable(path_, samples, first);
  // Pieces of kRowsPerPiece rows, each formatted by whichever thread takes it next and
  // written, in order, by whichever thread finds the next one ready: the same bytes as
  // one thread's, and no thread waits for another's piece before the last. A writer
  // stops only at a piece not yet ready, whose thread then writes on: when the threads
  // are done, every piece is written.
  constexpr std::size_t kRowsPerPiece = 4096;
  const std::size_t pieces = (samples.size() + kRowsPerPiece - 1) / kRowsPerPiece;
  if (pieces_.size() < pieces) pieces_.resize(pieces);
  if (buf_.size() > 0) {  // the header, before the first rows
    file_.Write(std::string_view(buf_.data(), buf_.size()));
    buf_.clear();
  }
  std::atomic<std::size_t> next{0};
  std::mutex mu;  // guards ready, written and writing
  std::vector<char> ready(pieces, 0);
  std::size_t written = 0;
  bool writing = false;
  RunOnThreads(static_cast<std::size_t>(std::max(1, DefaultThreads())), [&](std::size_t) {
    for (std::size_t i; (i = next.fetch_add(1)) < pieces;) {
      pieces_[i].clear();
      FormatRows(samples, i * kRowsPerPiece, std::min(samples.size(), (i + 1) * kRowsPerPiece), pieces_[i]);
      std::unique_lock<std::mutex> lock(mu);
      ready[i] = 1;
      if (writing) continue;  // the thread writing sees it ready when it gets there
      writing = true;
      while (written < pieces && ready[written]) {
        const std::size_t w = written;
        lock.unlock();
        file_.Write(std::string_view(pieces_[w].data(), pieces_[w].size()));
        lock.lock();
        ++written;
      }
      writing = false;
    }
  });
}

void SimulatedCsvWriter::FormatRows(const std::vector<SimulatedSample>& samples, std::size_t from, std::size_t to,
                                    fmt::memory_buffer& out) const {
  // Each row straight into the buffer's reserved room: at most 40 numbers of at most
  // 24 characters each (as "{}" formats them, the shortest round-trip form, without
  // parsing a format string), their separators and the line end.
  constexpr std::size_t kRowRoom = 40 * 25 + 1;
  for (std::size_t row = from; row < to; ++row) {
    const SimulatedSample& smp = samples[row];
    const std::size_t at = out.size();
    out.resize(at + kRowRoom);
    char* p = out.data() + at;
    const auto number = [&p](double v) { p = fmt::format_to(p, FMT_COMPILE("{}"), v); };
    const auto next = [&p, &number](double v) { *p++ = ',', number(v); };
    number(smp.pose.t_s);
    next(smp.pose.attitude.roll_deg), next(smp.pose.attitude.pitch_deg), next(smp.pose.attitude.yaw_deg);
    for (const auto& b : smp.b_nT)
      for (int c = 0; c < 3; ++c) next(b[c]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) next(smp.gref(r, c));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) next(smp.gtrue(r, c));
    if (scalar_) next(smp.f_nT), next(smp.fref_nT);
    if (geographic_) next(smp.latitude_deg), next(smp.longitude_deg), next(smp.height_km), next(smp.decimal_year);
    *p++ = '\n';
    out.resize(static_cast<std::size_t>(p - out.data()));
  }
}

void SimulatedCsvWriter::Commit() {
  file_.Write(std::string_view(buf_.data(), buf_.size()));
  buf_.clear();
  file_.Commit();
}

void WriteRecordingCsv(const std::string& path, const std::vector<SimulatedSample>& samples,
                       const std::string& comment, const std::array<Vec3, 4>* positions_m) {
  CheckRecordable(path, samples);
  const bool scalar = !samples.empty() && !std::isnan(samples.front().f_nT);
  const bool geographic = !samples.empty() && !std::isnan(samples.front().latitude_deg);
  SimulatedCsvWriter w(path, scalar, comment, positions_m, geographic);
  w.Append(samples, 0);
  w.Commit();
}

std::vector<RecordingColumn> RecordingColumnsOf(const Recording& h) {
  std::vector<RecordingColumn> c;
  if (h.has_t) c.push_back({"t", &Recording::t_s, 1, 0});
  if (h.has_attitude)
    for (std::size_t i = 0; i < 3; ++i)
      c.push_back({std::string(i == 0 ? "roll" : i == 1 ? "pitch" : "yaw"), &Recording::attitude, 3, i});
  for (std::size_t i = 0; i < 3 * static_cast<std::size_t>(h.sensors); ++i)
    c.push_back({SensorColumnName(static_cast<int>(i / 3), static_cast<int>(i % 3)), &Recording::b_nT, h.BWidth(), i});
  if (h.has_gref)
    for (std::size_t i = 0; i < 9; ++i) c.push_back({std::string("gref_") + kTensorSuffix[i], &Recording::gref, 9, i});
  if (h.has_gtrue)
    for (std::size_t i = 0; i < 9; ++i) c.push_back({std::string("gtrue_") + kTensorSuffix[i], &Recording::gtrue, 9, i});
  if (h.has_f) c.push_back({"f_nT", &Recording::f_nT, 1, 0});
  if (h.has_fref) c.push_back({"fref_nT", &Recording::fref_nT, 1, 0});
  if (h.has_f_sensors)
    for (std::size_t i = 0; i < 4; ++i) c.push_back({fmt::format("f{}_nT", i + 1), &Recording::f_sensors_nT, 4, i});
  return c;
}

void WriteRecordingCsv(const std::string& path, const Recording& rec) {
  const std::vector<RecordingColumn> cols = RecordingColumnsOf(rec);
  fmt::memory_buffer out;
  auto it = std::back_inserter(out);
  for (const std::string& c : rec.comments) fmt::format_to(it, "{}\n", c);
  for (std::size_t k = 0; k < cols.size(); ++k) fmt::format_to(it, "{}{}", k ? "," : "", cols[k].name);
  out.push_back('\n');
  for (std::size_t r = 0; r < rec.rows; ++r) {
    for (std::size_t k = 0; k < cols.size(); ++k) {
      const RecordingColumn& c = cols[k];
      fmt::format_to(it, "{}{}", k ? "," : "", (rec.*(c.member))[r * c.width + c.index]);
    }
    out.push_back('\n');
  }
  WriteFileAtomically(path, std::string_view(out.data(), out.size()));
}

}  // namespace gradcomp
