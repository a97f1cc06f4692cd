// CompensateFile (compensate.hpp): a recording file compensated into a new file.
#include <fmt/compile.h>
#include <fmt/format.h>

#include <cmath>
#include <memory>
#include <optional>

#include "experiments/config/config.hpp"
#include "experiments/usecase/compensate.hpp"
#include "experiments/usecase/online.hpp"
#include "experiments/usecase/ordered_parts.hpp"
#include "model/io/atomic_file.hpp"
#include "model/io/hdf5_recording.hpp"

namespace gradcomp {

namespace {

// The recording's '#' comment lines, kept at the top of the output as they were.
void CopyComments(const Recording& rec, fmt::memory_buffer& out) {
  for (const auto& c : rec.comments) fmt::format_to(std::back_inserter(out), "{}\n", c);
}

std::string EstimatorOf(const CoefficientsFile& c) { return c.estimator.empty() ? "unnamed" : c.estimator; }

// What an online compensation prints: how it ran, the largest drift at the end, and
// (with gref_*) the mean tensor error before and after, as the per-row path prints it.
void DescribeOnline(const Recording& rec, const AppendedColumns& added, const OnlineSettings& online,
                    CompensationReport& report) {
  const std::size_t width = added.names.size();
  report.lines.push_back(fmt::format("online: {}; each row compensated with the coefficients known before it",
                                     online.Describe()));
  if (rec.rows > 0) {
    const double* last = added.values.data() + width * (rec.rows - 1);
    std::size_t largest = 18;
    for (std::size_t k = 18; k < width; ++k)
      if (std::abs(last[k]) > std::abs(last[largest])) largest = k;
    if (largest < width)
      report.lines.push_back(fmt::format("largest drift at the last row: {} {:+.4g}", added.names[largest],
                                         last[largest]));
  }
  report.has_gref = rec.has_gref;
  if (!rec.has_gref || rec.rows == 0) return;
  double before = 0, after = 0;
  for (std::size_t s = 0; s < rec.rows; ++s) {
    const double* row = added.values.data() + width * s;
    Mat3 g, gm;
    for (int k = 0; k < 9; ++k) g(k / 3, k % 3) = row[k], gm(k / 3, k % 3) = row[9 + k];
    before += SpectralNorm(gm - rec.Gref(s)), after += SpectralNorm(g - rec.Gref(s));
  }
  const double m = static_cast<double>(rec.rows);
  report.before_nT_m = before / m, report.after_nT_m = after / m;
  report.lines.push_back(fmt::format(
      "against gref_*: mean ||G_m - G_ref||_2 {:.4g} nT/m before, mean ||G^ - G_ref||_2 {:.4g} nT/m after",
      report.before_nT_m, report.after_nT_m));
}

// A model with rows of its own appends its columns (CompensationColumns) to every line
// of the whole recording: tolles-lawson f_tl_nT and f_c_nT; array-coefficients the
// fitted tensor of the compensated and of the measured differences.
// (An HDF5 --out: the recording's columns under gradcomp's names as read, then the
// appended ones, as the gradiometer's models write theirs.)
CompensationReport CompensateWhole(const CompensationRequest& q, const Compensator& cal, Reporter& reporter) {
  const CalibrationModel& model = cal.model();
  const bool hdf5_out = OutputRecordingFormat("", q.out) == RecordingFormat::kHdf5;
  ReadOptions ro = cal.Reading();
  ro.keep_lines = !hdf5_out;
  if (q.online) ro.columns |= kColumnsTime;  // the Kalman filter's time step
  if (hdf5_out) ro.columns = kAllColumnGroups;
  ro.skip_bad_rows = q.recording.skip_bad_rows;
  const OpenedRecording opened(q.recording, ro, false, reporter);
  const Recording& rec = *opened.whole;
  WarnFieldUnits(FieldLevels(rec, 0, rec.rows), q.recording.Name(), reporter);
  const AppendedColumns added = q.online ? CompensateOnline(cal, rec, *q.online) : Compensate(cal, rec);
  cal.CheckRecording(rec, q.recording.Name(), added.names);  // the names it appends
  const std::size_t width = added.names.size();
  if (hdf5_out) {
    std::vector<std::vector<double>> columns(width, std::vector<double>(rec.rows));
    for (std::size_t s = 0; s < rec.rows; ++s)
      for (std::size_t k = 0; k < width; ++k) columns[k][s] = added.values[width * s + k];
    Hdf5WriteOptions sized;
    sized.expected_rows = rec.rows;
    Hdf5RecordingWriter h5(q.out, rec, sized);
    h5.Append(rec);
    h5.AppendNamed(added.names, columns);
    h5.Commit();
  } else {
    fmt::memory_buffer out;
    auto it = std::back_inserter(out);
    CopyComments(rec, out);
    fmt::format_to(it, "{},{}\n", rec.header_line, fmt::join(added.names, ","));
    for (std::size_t s = 0; s < rec.rows; ++s) {
      out.append(rec.lines[s]);
      for (std::size_t k = 0; k < width; ++k) fmt::format_to(it, ",{}", added.values[width * s + k]);
      out.push_back('\n');
    }
    WriteFileAtomically(q.out, std::string_view(out.data(), out.size()));
  }
  CompensationReport report;
  report.rows = rec.rows;
  report.lines.push_back(fmt::format("wrote {}: {} compensated samples ({} coefficients, model {})", q.out, rec.rows,
                                     EstimatorOf(cal.file()), model.Name()));
  report.figures = added.figures;
  if (added.figures) report.lines.push_back(DescribeScalarFigures(*added.figures));
  if (q.online) DescribeOnline(rec, added, *q.online, report);
  if (!q.array.empty()) reporter.Warn(fmt::format("model '{}' uses no array: --array ignored", model.Name()));
  return report;
}

// One chunk's output: its lines (CSV) or rows and tensor columns (HDF5), and its
// ||G_m - G_ref||_2, ||G^ - G_ref||_2 per row.
struct Part {
  fmt::memory_buffer text;
  Recording rows;                            // HDF5: the chunk's rows as read
  std::vector<std::vector<double>> tensors;  // HDF5: gxx ... gm_zz, a column each
  std::vector<double> before, after;
  double b1_squares_nT2 = 0;  // sum of |B_1|^2, for the recording's field level
  void Clear() { text.clear(), before.clear(), after.clear(), b1_squares_nT2 = 0; }
};

// Seed eq. 18 on the rows of one chunk (row0: its first row's index in the recording).
void CompensateRows(const Compensator& cal, const std::vector<Vec3>& rate, bool hdf5_out, const Recording& rec,
                    std::size_t row0, Part& part) {
  auto it = fmt::appender(part.text);
  if (hdf5_out) {
    part.rows = rec;
    part.tensors.assign(18, {});
    for (auto& col : part.tensors) col.reserve(rec.rows);
  }
  std::size_t bytes = 0;  // the lines and 18 numbers of at most 24 characters each
  for (const std::string& line : rec.lines) bytes += line.size() + 18 * 25 + 1;
  part.text.reserve(bytes);
  part.before.reserve(rec.rows), part.after.reserve(rec.rows);
  for (std::size_t s = 0; s < rec.rows; ++s) {
    part.b1_squares_nT2 += rec.B(s, 0).squaredNorm();
    Mat3 g, gm;
    cal.CompensateRow(rec, s, rate.empty() ? Vec3::Zero() : rate[row0 + s], &g, &gm);
    if (rec.has_gref) {
      part.before.push_back(SpectralNorm(gm - rec.Gref(s)));
      part.after.push_back(SpectralNorm(g - rec.Gref(s)));
    }
    if (hdf5_out) {
      for (int k = 0; k < 9; ++k) {
        part.tensors[static_cast<std::size_t>(k)].push_back(g(k / 3, k % 3));
        part.tensors[static_cast<std::size_t>(9 + k)].push_back(gm(k / 3, k % 3));
      }
      continue;
    }
    const std::string& line = rec.lines[s];
    part.text.append(line.data(), line.data() + line.size());
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) part.text.push_back(','), fmt::format_to(it, FMT_COMPILE("{}"), g(r, col));
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) part.text.push_back(','), fmt::format_to(it, FMT_COMPILE("{}"), gm(r, col));
    part.text.push_back('\n');
  }
}

// The output of a per-row model: written as it comes, in file order; committed only
// after the last row, so a bad row anywhere leaves no output.
class RowsOutput {
 public:
  RowsOutput(const std::string& out, bool hdf5, const Recording& header) {
    if (hdf5) {
      h5_.emplace(out, header);
      return;
    }
    file_.emplace(out);
    fmt::memory_buffer head;
    CopyComments(header, head);
    fmt::format_to(fmt::appender(head), "{},{}\n", header.header_line, fmt::join(Compensator::TensorColumns(), ","));
    file_->Write(std::string_view(head.data(), head.size()));
  }
  // In chunk order.
  void Emit(const Part& part) {
    if (h5_) {
      h5_->Append(part.rows);
      h5_->AppendNamedRows(Compensator::TensorColumns(), part.tensors);
    } else {
      file_->Write(std::string_view(part.text.data(), part.text.size()));
    }
    for (double v : part.before) before_ += v;
    for (double v : part.after) after_ += v;
    b1_squares_nT2_ += part.b1_squares_nT2;
  }
  void Commit() { h5_ ? h5_->Commit() : file_->Commit(); }
  // Sums of ||G_m - G_ref||_2 and ||G^ - G_ref||_2 (nT/m) and of |B_1|^2, in row order.
  double before() const { return before_; }
  double after() const { return after_; }
  double b1_squares_nT2() const { return b1_squares_nT2_; }

 private:
  std::optional<AtomicOutputFile> file_;
  std::optional<Hdf5RecordingWriter> h5_;
  double before_ = 0, after_ = 0, b1_squares_nT2_ = 0;
};

}  // namespace

CompensationReport CompensateFile(const CompensationRequest& q, Reporter& reporter) {
  const Compensator cal(ReadCoefficients(q.coefficients), q.coefficients);
  if (!cal.PerRow() || q.online) return CompensateWhole(q, cal, reporter);
  const CalibrationModel& model = cal.model();
  // A .h5/.hdf5 out is an HDF5 recording: the input's columns under gradcomp's names
  // as read (every group), then the 18 tensor columns; a CSV keeps every input line.
  const bool hdf5_out = OutputRecordingFormat("", q.out) == RecordingFormat::kHdf5;
  ReadOptions ro = cal.Reading();
  ro.keep_lines = !hdf5_out;
  if (hdf5_out) ro.columns = kAllColumnGroups;
  ro.skip_bad_rows = q.recording.skip_bad_rows;
  // Recordings under gradcomp's names stream chunk by chunk, unless the model's eddy
  // terms need dB1'/dt over the whole series of t. (Skipping bad rows reads whole: the
  // rows kept are counted once the file is read.)
  const bool streaming = !q.recording.in_memory && q.recording.map.empty() && !model.NeedsRate() &&
                         !q.recording.skip_bad_rows && IsStreamableRecording(q.recording.path);
  OpenedRecording opened(q.recording, ro, streaming, reporter);
  const Recording& header = opened.header();
  std::optional<NamedArray> array;
  if (!q.array.empty()) array = NamedArray{"--array " + q.array, LoadArray(q.array).positions_m()};
  cal.CheckRecording(header, q.recording.Name(), Compensator::TensorColumns(), array);
  // Models with eddy terms need dB1'/dt from the recording's t (bad input without).
  const std::vector<Vec3> rate = model.NeedsRate() ? ReferenceRate(*opened.whole) : std::vector<Vec3>();
  RowsOutput output(q.out, hdf5_out, header);
  CompensationReport report;
  if (streaming) {
    OrderedParts<Part> parts([&](const Part& part) { output.Emit(part); });
    report.rows = opened.stream->ForEachChunk({}, [&](std::size_t chunk, std::size_t row0, const Recording& rows) {
      std::unique_ptr<Part> part = parts.Take();
      part->Clear();
      CompensateRows(cal, rate, hdf5_out, rows, row0, *part);
      parts.Done(chunk, std::move(part));
    });
  } else {
    Part part;
    CompensateRows(cal, rate, hdf5_out, *opened.whole, 0, part);
    output.Emit(part);
    report.rows = opened.whole->rows;
  }
  output.Commit();
  RecordingFieldLevels levels;
  levels.sensor1_rms_nT = report.rows > 0 ? std::sqrt(output.b1_squares_nT2() / static_cast<double>(report.rows)) : 0;
  levels.f_rms_nT = std::nan("");
  WarnFieldUnits(levels, q.recording.Name(), reporter);
  const CoefficientsFile& c = cal.file();
  report.lines.push_back(fmt::format("wrote {}: {} compensated samples ({} coefficients, {} mode)", q.out, report.rows,
                                     EstimatorOf(c), c.mode.empty() ? "unknown" : c.mode));
  report.has_gref = header.has_gref;
  if (!header.has_gref) return report;
  const double m = static_cast<double>(report.rows);
  report.before_nT_m = output.before() / m, report.after_nT_m = output.after() / m;
  report.lines.push_back(fmt::format(
      "against gref_*: mean ||G_m - G_ref||_2 {:.4g} nT/m before, mean ||G^ - G_ref||_2 {:.4g} nT/m after",
      report.before_nT_m, report.after_nT_m));
  if (output.after() > output.before())
    reporter.Warn(fmt::format("compensation made {} worse against its gref_* columns ({:.4g} nT/m after, {:.4g} "
                              "before): the coefficients may belong to another vehicle, array or recording",
                              q.recording.Name(), report.after_nT_m, report.before_nT_m));
  return report;
}

}  // namespace gradcomp
