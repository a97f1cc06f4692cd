#include <fmt/compile.h>
#include <fmt/format.h>

#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <optional>

#include "experiments/results/coefficients_io.hpp"
#include "experiments/usecase/compensate.hpp"
#include "experiments/results/output_guard.hpp"
#include "experiments/cli/commands.hpp"
#include "experiments/cli/ordered_parts.hpp"
#include "model/atomic_file.hpp"
#include "experiments/config/config.hpp"
#include "model/gradiometer.hpp"
#include "model/hdf5_recording.hpp"
#include "model/flight_import.hpp"
#include "model/recording.hpp"
#include "model/recording_stream.hpp"

namespace gradcomp::cli {

namespace {
struct CompensateArgs {
  RecordingInput recording;
  std::string coeffs, out, array;
};

// The recording's '#' comment lines, kept at the top of the output as they were.
void CopyComments(const Recording& rec, fmt::memory_buffer& out) {
  for (const auto& c : rec.comments) fmt::format_to(std::back_inserter(out), "{}\n", c);
}

// A model with rows of its own appends its columns (CompensationColumns) to every line
// of the whole recording: tolles-lawson f_tl_nT and f_c_nT; array-coefficients the
// fitted tensor of the compensated and of the measured differences.
int CompensateWhole(const CompensateArgs& a, const Compensator& cal) {
  const CalibrationModel& model = cal.model();
  if (OutputRecordingFormat("", a.out) == RecordingFormat::kHdf5)
    throw InputError(fmt::format("--out {}: model '{}' writes a CSV (every input line and its columns); an HDF5 "
                                 "output is for the gradiometer's models",
                                 a.out, model.Name()));
  ReadOptions ro = cal.Reading();
  ro.keep_lines = true;
  ro.skip_bad_rows = a.recording.skip_bad_rows;
  const OpenedRecording opened(a.recording, ro, false, Console());
  const Recording& rec = *opened.whole;
  WarnFieldUnits(FieldLevels(rec, 0, rec.rows), a.recording.path, Console());
  const AppendedColumns added = Compensate(cal, rec);
  cal.CheckRecording(rec, a.recording.path, added.names);
  fmt::memory_buffer out;
  auto it = std::back_inserter(out);
  CopyComments(rec, out);
  fmt::format_to(it, "{},{}\n", rec.header_line, fmt::join(added.names, ","));
  const std::size_t width = added.names.size();
  for (std::size_t s = 0; s < rec.rows; ++s) {
    out.append(rec.lines[s]);
    for (std::size_t k = 0; k < width; ++k) fmt::format_to(it, ",{}", added.values[width * s + k]);
    out.push_back('\n');
  }
  WriteFileAtomically(a.out, std::string_view(out.data(), out.size()));
  fmt::print("wrote {}: {} compensated samples ({} coefficients, model {})\n", a.out, rec.rows,
             cal.file().estimator.empty() ? "unnamed" : cal.file().estimator, model.Name());
  if (!a.array.empty()) Console().Warn(fmt::format("model '{}' uses no array: --array ignored", model.Name()));
  return 0;
}
}  // namespace

Runner AddCompensate(CLI::App& app) {
  auto a = std::make_shared<CompensateArgs>();
  CLI::App* sub = app.add_subcommand(
      "compensate",
      "Apply coefficients to a recording (seed eq. 18): adds gxx..gzz and gm_xx..gm_zz; for a tolles-lawson file "
      "f_tl_nT (the modelled interference) and f_c_nT (f_nT compensated); for an array-coefficients file gxx..gzz "
      "and gm_xx..gm_zz fitted to the N sensors' compensated and measured differences");
  AddRecordingOptions(*sub, a->recording, "; the rows skipped are not written");
  sub->add_option("--coeffs", a->coeffs, "Coefficients JSON from calibrate")->required();
  sub->add_option("--out", a->out, "Compensated CSV to write, or an HDF5 recording for a .h5/.hdf5 name")->required();
  sub->add_option("--array", a->array,
                  "TOML file with the recording's [array] table: refused unless it is the coefficients' array "
                  "(the recording's '# array positions_m' comment, which simulate writes, is checked too)");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    std::vector<NamedPath> inputs = {{"the recording", a->recording.path}, {"--coeffs", a->coeffs}};
    if (!a->recording.map.empty()) inputs.push_back({"--map", a->recording.map});
    if (!a->array.empty()) inputs.push_back({"--array", a->array});
    RefuseOverwrite({"--out", a->out}, inputs);
    const Compensator cal(ReadCoefficients(a->coeffs), a->coeffs);
    const CalibrationModel& model = cal.model();
    if (!cal.PerRow()) return CompensateWhole(*a, cal);
    const CoefficientsFile& c = cal.file();
    // A .h5/.hdf5 --out is an HDF5 recording: the input's columns under gradcomp's names
    // as read, then the 18 tensor columns; a CSV keeps every input line as written.
    const bool hdf5_out = OutputRecordingFormat("", a->out) == RecordingFormat::kHdf5;
    ReadOptions ro = cal.Reading();
    ro.keep_lines = !hdf5_out;
    // For HDF5 every group, carried to the output.
    if (hdf5_out) ro.columns = kAllColumnGroups;
    ro.skip_bad_rows = a->recording.skip_bad_rows;
    const std::vector<std::string>& added = Compensator::TensorColumns();
    // Recordings under gradcomp's names stream chunk by chunk (memory of a few chunks),
    // unless the model's eddy terms need dB1'/dt over the whole series of t.
    // (Skipping bad rows reads whole: the rows kept are counted once the file is read.)
    const bool streaming = a->recording.map.empty() && !model.NeedsRate() && !a->recording.skip_bad_rows &&
                           IsStreamableRecording(a->recording.path);
    OpenedRecording opened(a->recording, ro, streaming, Console());
    std::optional<RecordingStream>& stream = opened.stream;
    const Recording* whole = opened.whole;
    const Recording& header = opened.header();
    std::optional<NamedArray> array;
    if (!a->array.empty()) array = NamedArray{"--array " + a->array, LoadArray(a->array).positions_m()};
    cal.CheckRecording(header, a->recording.path, added, array);
    // Models with eddy terms need dB1'/dt from the recording's t (bad input without).
    const std::vector<Vec3> rate = model.NeedsRate() ? ReferenceRate(*whole) : std::vector<Vec3>();
    // One chunk's output lines, and its ||G_m - G_ref||_2, ||G^ - G_ref||_2 per row.
    struct Part {
      fmt::memory_buffer text;
      Recording rows;                            // HDF5: the chunk's rows as read
      std::vector<std::vector<double>> tensors;  // HDF5: gxx ... gm_zz, a column each
      std::vector<double> before, after;
      double b1_squares_nT2 = 0;  // sum of |B_1|^2, for the recording's field level
    };
    const auto compensate_rows = [&](const Recording& rec, std::size_t row0, Part& part) {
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
    };
    // Written as it comes, in file order; committed only after the last row, so a bad
    // row anywhere leaves no output.
    std::optional<AtomicOutputFile> file;
    std::optional<Hdf5RecordingWriter> h5;
    if (hdf5_out) {
      h5.emplace(a->out, header);
    } else {
      file.emplace(a->out);
      fmt::memory_buffer head;
      CopyComments(header, head);
      fmt::format_to(fmt::appender(head), "{},{}\n", header.header_line, fmt::join(added, ","));
      file->Write(std::string_view(head.data(), head.size()));
    }
    double before = 0, after = 0;  // sums of ||G_m - G_ref||_2 and ||G^ - G_ref||_2 (nT/m), in row order
    double b1_squares_nT2 = 0;
    std::size_t rows = 0;
    const auto emit = [&](const Part& part) {
      if (h5) {
        h5->Append(part.rows);
        h5->AppendNamedRows(added, part.tensors);
      } else {
        file->Write(std::string_view(part.text.data(), part.text.size()));
      }
      for (double v : part.before) before += v;
      for (double v : part.after) after += v;
      b1_squares_nT2 += part.b1_squares_nT2;
    };
    if (streaming) {
      OrderedParts<Part> parts(emit);
      rows = stream->ForEachChunk({}, [&](std::size_t chunk, std::size_t row0, const Recording& part_rows) {
        std::unique_ptr<Part> part = parts.Take();
        part->text.clear(), part->before.clear(), part->after.clear(), part->b1_squares_nT2 = 0;
        compensate_rows(part_rows, row0, *part);
        parts.Done(chunk, std::move(part));
      });
    } else {
      Part part;
      compensate_rows(*whole, 0, part);
      emit(part);
      rows = whole->rows;
    }
    if (h5) h5->Commit();
    else file->Commit();
    RecordingFieldLevels levels;
    levels.sensor1_rms_nT = rows > 0 ? std::sqrt(b1_squares_nT2 / static_cast<double>(rows)) : 0.0;
    levels.f_rms_nT = std::nan("");
    WarnFieldUnits(levels, a->recording.path, Console());
    fmt::print("wrote {}: {} compensated samples ({} coefficients, {} mode)\n", a->out, rows,
               c.estimator.empty() ? "unnamed" : c.estimator, c.mode.empty() ? "unknown" : c.mode);
    if (header.has_gref) {
      const double m = static_cast<double>(rows);
      fmt::print("against gref_*: mean ||G_m - G_ref||_2 {:.4g} nT/m before, mean ||G^ - G_ref||_2 {:.4g} nT/m after\n",
                 before / m, after / m);
      if (after > before)
        Console().Warn(fmt::format("compensation made {} worse against its gref_* columns ({:.4g} nT/m after, "
                                   "{:.4g} before): the coefficients may belong to another vehicle, array or "
                                   "recording",
                                   a->recording.path, after / m, before / m));
    }
    return 0;
  };
}

}  // namespace gradcomp::cli
