#include "model/io/import_stream.hpp"

#include <algorithm>
#include <filesystem>
#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <fmt/format.h>
#include <iterator>
#include <limits>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "model/io/atomic_file.hpp"
#include "model/common.hpp"
#include "model/io/hdf5_recording.hpp"

namespace gradcomp {

FlightChunkReader::FlightChunkReader(const std::string& path, std::optional<FlightFormat> format,
                                     const CsvDialect& dialect, std::size_t chunk_rows)
    : path_(path),
      format_(format ? *format : DetectFlightFormat(path)),
      dialect_(dialect),
      chunk_rows_(std::max<std::size_t>(1, chunk_rows)),
      source_(FormatInfo(format_).open(path, dialect, chunk_rows_)) {}

FlightChunkReader::~FlightChunkReader() = default;

namespace {

// Where a row is, for messages: "line 12" (text) or "row 7".
struct RowPos {
  std::size_t number = 0;
  bool line = false;
};

std::string WhereText(const RowPos& p, const std::string& row_word) {
  return (p.line ? std::string("line ") : row_word + " ") + std::to_string(p.number);
}

// The first step longer than 1.5 medians: where, and the two times.
struct GapFound {
  RowPos pos;
  double t = 0, t_before = 0;
};

// A positive step's bits, which order as the steps do.
std::uint64_t StepKey(double dt) { return std::bit_cast<std::uint64_t>(dt); }

// The kept rows' times of a file read again (once the first reading found every t
// present and increasing), as ChunkMapper::Map computes them: on_step(dt, pos, t,
// t_before) for each step, until it returns false.
template <typename F>
void WalkSteps(const FlightChunkReader& like, const ColumnPlan& p, const ImportOptions& opt, F&& on_step) {
  // Only a file can be read again: a pipe's rows are gone once read.
  std::error_code ec;
  if (!std::filesystem::is_regular_file(like.path(), ec))
    throw InputError(fmt::format("{}: its time column has more than {} distinct steps (an irregular clock), whose "
                                 "median step (the gap check's) needs the file read again, which a pipe cannot be; "
                                 "import it from a file",
                                 like.path(), std::size_t{1} << 16));
  FlightChunkReader reader(like.path(), like.format(), like.dialect(), like.chunk_rows());
  // A mapped column too, whose length is the chunk's when t comes from the sample rate.
  std::vector<std::size_t> cols = {p.uses[0].index};
  if (p.time_index) cols.push_back(*p.time_index);
  if (p.line_index) cols.push_back(*p.line_index);
  std::sort(cols.begin(), cols.end());
  cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
  reader.Select(cols, p.rows);
  ColumnTable chunk;
  std::size_t first = 0, kept = 0;
  double prev = 0;
  while (reader.Next(chunk, first)) {
    RefuseTextInUsedColumns(chunk, p);
    const std::size_t n =
        chunk.line_of_row.empty() ? chunk.columns[p.uses[0].index].size() : chunk.line_of_row.size();
    for (std::size_t i = 0; i < n; ++i) {
      if (p.line_index && !(chunk.columns[*p.line_index][i] == *opt.line)) continue;
      const std::size_t k = kept++;
      const double t = p.time_index ? chunk.columns[*p.time_index][i] * p.time_factor : static_cast<double>(k) / p.fs_hz;
      const RowPos pos = chunk.line_of_row.empty() ? RowPos{first + i + 1, false} : RowPos{chunk.line_of_row[i], true};
      if (k > 0 && !on_step(t - prev, pos, t, prev)) return;
      prev = t;
    }
  }
}

// The median step (the (m/2)-th smallest of m, as nth_element finds it) by reading the
// times again: a 16-bit digit of the steps' keys per reading, below the top digit the
// first reading counted (`top`), so memory stays a histogram of 65536 counts.
double SelectStep(const FlightChunkReader& like, const ColumnPlan& p, const ImportOptions& opt,
                  const std::vector<std::uint64_t>& top, std::size_t steps) {
  std::uint64_t want = steps / 2, prefix = 0;
  std::vector<std::uint64_t> hist = top;
  for (int shift = 48;; shift -= 16) {
    std::uint64_t digit = 0;
    for (; digit < 0xFFFF && want >= hist[digit]; ++digit) want -= hist[digit];
    prefix = (prefix << 16) | digit;
    if (shift == 0) break;
    std::fill(hist.begin(), hist.end(), 0);
    const int next = shift - 16;
    // prefix holds the key's bits above `next + 16`.
    WalkSteps(like, p, opt, [&](double dt, const RowPos&, double, double) {
      const std::uint64_t key = StepKey(dt);
      if ((key >> (next + 16)) == prefix) ++hist[(key >> next) & 0xFFFF];
      return true;
    });
  }
  return std::bit_cast<double>(prefix);
}

// The checks ApplyColumnMap makes over all rows, made a chunk at a time. ApplyColumnMap
// stops at the first error in the order it checks (the line selection; the sample
// rate; a missing t; a t that does not increase; a gap; a missing value, column by
// column; the attitude), not at the first row: so the first error of each kind is
// kept, the file read to its end, and the first kind reported.
class ChunkMapper {
 public:
  ChunkMapper(const ColumnTable& header, const ColumnMap& map, const ImportOptions& opt, const ColumnPlan& plan)
      : header_(header), map_(map), opt_(opt), plan_(plan), value_errors_(plan.uses.size()) {}

  // The chunk's kept rows, mapped, into out (the columns of plan.names).
  void Map(const ColumnTable& chunk, std::size_t first_row, std::vector<std::vector<double>>& out) {
    const ColumnPlan& p = plan_;
    const std::string& file = header_.source;
    RefuseTextInUsedColumns(chunk, p);
    out.assign(p.names.size(), {});
    const std::size_t n = chunk.line_of_row.empty() ? (p.uses.empty() ? 0 : chunk.columns[p.uses[0].index].size())
                                                    : chunk.line_of_row.size();
    for (auto& c : out) c.reserve(n);
    const std::size_t t_col = p.has_t ? 1 : 0;  // first value column in out
    for (std::size_t i = 0; i < n; ++i) {
      const RowPos pos = chunk.line_of_row.empty() ? RowPos{first_row + i + 1, false}
                                                   : RowPos{chunk.line_of_row[i], true};
      if (p.line_index) {
        const double v = chunk.columns[*p.line_index][i];
        if (!(v == *opt_.line)) {
          // The lines the file has, for the message when none is the one asked for.
          if (!matched_ && !std::isnan(v) && seen_lines_.insert(v).second) lines_.push_back(v);
          continue;
        }
        if (!matched_) matched_ = true, lines_.clear(), seen_lines_.clear();
      }
      const std::size_t k = kept_++;
      if (p.has_t) {
        double t = 0;
        bool usable = true;
        if (p.time_index) {
          t = chunk.columns[*p.time_index][i] * p.time_factor;
          if (!std::isfinite(t)) {
            usable = false;
            Keep(t_missing_, [&] {
              return fmt::format("{}: {}, column {} (t): missing value", file, WhereText(pos, header_.row_word),
                                 *map_.time_column);
            });
          }
        } else if (p.fs_error.empty()) {
          t = static_cast<double>(k) / p.fs_hz;
        } else {
          usable = false;
        }
        if (usable && have_prev_) {
          const double dt = t - prev_t_;
          if (!(dt > 0))
            Keep(t_order_, [&] {
              return fmt::format("{}: {}: t = {} s does not increase after {} s on the {} before", file,
                                 WhereText(pos, header_.row_word), t, prev_t_, header_.row_word);
            });
          else
            AddStep(dt, k, pos, t, prev_t_);
        }
        have_prev_ = usable;
        prev_t_ = t;
        out[0].push_back(t);
      }
      for (std::size_t j = 0; j < p.uses.size(); ++j) {
        const ColumnPlan::Use& u = p.uses[j];
        const double v = chunk.columns[u.index][i] * u.factor;
        if (!std::isfinite(v))
          Keep(value_errors_[j], [&] {
            return fmt::format("{}: {}, column {} ({}): missing value", file, WhereText(pos, header_.row_word), u.col,
                               u.quantity);
          });
        out[t_col + j].push_back(v);
      }
      // Sensor axes onto the body's.
      for (std::size_t s = 0; s < static_cast<std::size_t>(p.sensors); ++s) {
        const auto& ax = map_.axes[s];
        if (ax == std::array<int, 3>{1, 2, 3}) continue;
        const auto& idx = p.sensor_use[s];
        const double sensor[3] = {out[t_col + idx[0]].back(), out[t_col + idx[1]].back(), out[t_col + idx[2]].back()};
        for (std::size_t a = 0; a < 3; ++a) {
          const int v = ax[a];
          out[t_col + idx[a]].back() = (v < 0 ? -1.0 : 1.0) * sensor[static_cast<std::size_t>(std::abs(v) - 1)];
        }
      }
    }
  }

  // An error is known: no more rows are worth writing.
  bool failed() const { return failed_; }
  std::size_t rows() const { return kept_; }
  // How many steps have each value of a step's top 16 bits (see AddStep).
  const std::vector<std::uint64_t>& top_bits() const { return top_; }

  // Throws the error ApplyColumnMap would have thrown for the whole table, if any.
  // When the steps were too many to keep (see AddStep), `rescan` finds the median
  // step and the first gap by reading the times again.
  void Finish(const std::function<std::pair<double, std::optional<GapFound>>()>& rescan) {
    const ColumnPlan& p = plan_;
    const std::string& file = header_.source;
    if (p.line_index && !matched_)
      throw InputError(fmt::format("{}: --line {}: no rows with {} = {} (the file has lines {})", file, *opt_.line,
                                   *map_.line_column, *opt_.line, fmt::join(lines_, ", ")));
    if (p.has_t && !p.time_index && !p.fs_error.empty()) throw InputError(p.fs_error);
    if (!t_missing_.empty()) throw InputError(t_missing_);
    if (!t_order_.empty()) throw InputError(t_order_);
    if (p.has_t && kept_ > 1) {
      if (overflow_) {
        const auto [med, gap] = rescan();
        if (gap) throw InputError(GapMessage(file, WhereText(gap->pos, header_.row_word), gap->t, gap->t_before, med, map_));
      } else {
      // The median step, as nth_element over all steps finds it: the (m/2)-th smallest.
      std::vector<std::pair<double, const Step*>> sorted;
      sorted.reserve(steps_.size());
      for (const auto& [dt, s] : steps_) sorted.emplace_back(dt, &s);
      std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
      const std::size_t m = kept_ - 1, want = m / 2;
      std::size_t below = 0;
      double med = sorted.back().first;
      for (const auto& [dt, s] : sorted) {
        if (below + s->count > want) {
          med = dt;
          break;
        }
        below += s->count;
      }
      // The first step of those longer than 1.5 medians.
      const Step* gap = nullptr;
      for (const auto& [dt, s] : sorted)
        if (dt > 1.5 * med && (!gap || s->kept < gap->kept)) gap = s;
      if (gap)
        throw InputError(GapMessage(file, WhereText(gap->pos, header_.row_word), gap->t, gap->t_before, med, map_));
      }
    }
    for (const std::string& e : value_errors_)
      if (!e.empty()) throw InputError(e);
    if (!p.attitude_error.empty()) throw InputError(p.attitude_error);
  }

 private:
  // Each distinct step between kept times: how often, and where first. A survey's
  // clock gives few distinct steps (the sample interval, a few rounding variants, the
  // gaps); beyond kMaxSteps of them (an irregular clock) the table is dropped, and the
  // median is found from a histogram of the steps' top 16 bits, kept always, by
  // reading the times again (SelectStep).
  static constexpr std::size_t kMaxSteps = std::size_t{1} << 16;
  struct Step {
    std::size_t count = 0;
    std::size_t kept = 0;  // kept index of the later row, where first seen
    RowPos pos;
    double t = 0, t_before = 0;
  };
  void AddStep(double dt, std::size_t kept, const RowPos& pos, double t, double t_before) {
    ++top_[StepKey(dt) >> 48];
    if (overflow_) return;
    auto [it, fresh] = steps_.try_emplace(dt);
    if (fresh) {
      if (steps_.size() > kMaxSteps) {
        overflow_ = true;
        steps_ = {};
        return;
      }
      it->second = Step{0, kept, pos, t, t_before};
    }
    ++it->second.count;
  }
  template <typename F>
  void Keep(std::string& slot, F&& message) {
    failed_ = true;
    if (slot.empty()) slot = message();
  }

  const ColumnTable& header_;
  const ColumnMap& map_;
  const ImportOptions& opt_;
  const ColumnPlan& plan_;
  std::size_t kept_ = 0;
  bool matched_ = false;
  std::vector<double> lines_;
  std::unordered_set<double> seen_lines_;
  bool have_prev_ = false;
  double prev_t_ = 0;
  std::unordered_map<double, Step> steps_;
  std::vector<std::uint64_t> top_ = std::vector<std::uint64_t>(std::size_t{1} << 16);
  bool overflow_ = false, failed_ = false;
  std::string t_missing_, t_order_;
  std::vector<std::string> value_errors_;
};

// The output, created at the first rows (so that an error found before any row is
// written leaves no temporary file behind either). An HDF5 output holds back its first
// rows, up to one chunk (Hdf5WriteOptions::chunk_rows), so that a short import gets
// chunks of its own size: when fewer rows than a chunk come, they are all there are.
class ImportOutput {
 public:
  ImportOutput(const std::string& path, const std::vector<std::string>& names, const std::string& comment)
      : path_(path), names_(names), comment_(comment), hdf5_(OutputRecordingFormat("", path) == RecordingFormat::kHdf5),
        pending_(names.size()) {}

  void Write(const std::vector<std::vector<double>>& cols) {
    if (hdf5_) {
      if (h5_) {
        h5_->AppendNamedRows(names_, cols);
        return;
      }
      for (std::size_t c = 0; c < cols.size(); ++c) pending_[c].insert(pending_[c].end(), cols[c].begin(), cols[c].end());
      if (!pending_.empty() && pending_[0].size() >= Hdf5WriteOptions{}.chunk_rows) OpenHdf5();
      return;
    }
    OpenCsv();
    fmt::memory_buffer out;
    auto it = std::back_inserter(out);
    const std::size_t rows = cols.empty() ? 0 : cols[0].size();
    for (std::size_t r = 0; r < rows; ++r) {
      for (std::size_t c = 0; c < cols.size(); ++c) fmt::format_to(it, "{}{}", c ? "," : "", cols[c][r]);
      fmt::format_to(it, "\n");
      // Written a megabyte at a time: a chunk's text would be several times its doubles.
      if (out.size() >= (std::size_t{1} << 20)) {
        csv_->Write(std::string_view(out.data(), out.size()));
        out.clear();
      }
    }
    csv_->Write(std::string_view(out.data(), out.size()));
  }
  void Commit() {
    if (hdf5_) {
      OpenHdf5();
      h5_->Commit();
    } else {
      OpenCsv();
      csv_->Commit();
    }
  }

 private:
  // The HDF5 file with the rows held back: chunks of their number when they are all
  // (fewer than a chunk), else whole chunks.
  void OpenHdf5() {
    if (h5_) return;
    Recording header;
    header.comments = {"# " + comment_};
    header.sensors = 0;
    Hdf5WriteOptions sized;
    const std::size_t held = pending_.empty() ? 0 : pending_[0].size();
    if (held < sized.chunk_rows) sized.expected_rows = std::max<std::size_t>(held, 1);
    h5_ = std::make_unique<Hdf5RecordingWriter>(path_, header, sized);
    h5_->AppendNamedRows(names_, pending_);
    pending_.assign(names_.size(), {});
  }
  void OpenCsv() {
    if (csv_) return;
    csv_ = std::make_unique<AtomicOutputFile>(path_);
    std::string head;
    if (!comment_.empty()) head = fmt::format("# {}\n", comment_);
    head += fmt::format("{}\n", fmt::join(names_, ","));
    csv_->Write(head);
  }
  std::string path_;
  std::vector<std::string> names_;
  std::string comment_;
  bool hdf5_;
  std::vector<std::vector<double>> pending_;  // HDF5: the rows held back, a column each
  std::unique_ptr<AtomicOutputFile> csv_;
  std::unique_ptr<Hdf5RecordingWriter> h5_;
};

}  // namespace

ImportSummary ImportFlightChunks(FlightChunkReader& reader, const ColumnMap& map, const ImportOptions& opt,
                                 const std::string& out, const std::string& comment) {
  ColumnPlan plan;
  try {
    plan = PlanColumnMap(reader.header(), map, opt, reader.lengths());
  } catch (const InputError&) {
    reader.Drain();  // an error in the file comes first, as when it is read whole
    throw;
  }
  std::vector<std::size_t> needed;
  for (const auto& u : plan.uses) needed.push_back(u.index);
  if (plan.time_index) needed.push_back(*plan.time_index);
  if (plan.line_index) needed.push_back(*plan.line_index);
  std::sort(needed.begin(), needed.end());
  needed.erase(std::unique(needed.begin(), needed.end()), needed.end());
  reader.Select(needed, plan.rows);

  ChunkMapper mapper(reader.header(), map, opt, plan);
  ImportSummary summary;
  summary.names = plan.names;
  summary.sensors = plan.sensors;
  {
    ImportOutput output(out, plan.names, comment);
    ColumnTable chunk;
    std::vector<std::vector<double>> cols;
    std::size_t first = 0;
    while (reader.Next(chunk, first)) {
      mapper.Map(chunk, first, cols);
      if (!mapper.failed()) output.Write(cols);
    }
    mapper.Finish([&] {
      // More distinct steps than the mapper keeps: the times are read again.
      const double med = SelectStep(reader, plan, opt, mapper.top_bits(), mapper.rows() - 1);
      std::optional<GapFound> gap;
      WalkSteps(reader, plan, opt, [&](double dt, const RowPos& pos, double t, double t_before) {
        if (!(dt > 1.5 * med)) return true;
        gap = GapFound{pos, t, t_before};
        return false;
      });
      return std::make_pair(med, gap);
    });
    output.Commit();
  }
  summary.rows = mapper.rows();
  return summary;
}

}  // namespace gradcomp
