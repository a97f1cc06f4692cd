#include <fmt/compile.h>
#include <fmt/format.h>

#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <optional>

#include "experiments/results/coefficients_io.hpp"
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
  std::string recording, coeffs, out, array, map;
  bool skip_bad_rows = false;
};

// The recording's '#' comment lines, kept at the top of the output as they were.
void CopyComments(const Recording& rec, fmt::memory_buffer& out) {
  for (const auto& c : rec.comments) fmt::format_to(std::back_inserter(out), "{}\n", c);
}
}  // namespace

Runner AddCompensate(CLI::App& app) {
  auto a = std::make_shared<CompensateArgs>();
  CLI::App* sub = app.add_subcommand(
      "compensate",
      "Apply coefficients to a recording (seed eq. 18): adds gxx..gzz and gm_xx..gm_zz; for a tolles-lawson file "
      "f_tl_nT (the modelled interference) and f_c_nT (f_nT compensated); for an array-coefficients file gxx..gzz "
      "and gm_xx..gm_zz fitted to the N sensors' compensated and measured differences");
  sub->add_option("recording", a->recording, "Recording (CSV or HDF5)")->required();
  sub->add_flag("--skip-bad-rows", a->skip_bad_rows,
                std::string(kSkipBadRowsHelp) + "; the rows skipped are not written");
  sub->add_option("--map", a->map,
                  "Column mapping of a flight-data file (a built-in name or a mapping TOML file; see import)");
  sub->add_option("--coeffs", a->coeffs, "Coefficients JSON from calibrate")->required();
  sub->add_option("--out", a->out, "Compensated CSV to write, or an HDF5 recording for a .h5/.hdf5 name")->required();
  sub->add_option("--array", a->array,
                  "TOML file with the recording's [array] table: refused unless it is the coefficients' array "
                  "(the recording's '# array positions_m' comment, which simulate writes, is checked too)");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    std::vector<NamedPath> inputs = {{"the recording", a->recording}, {"--coeffs", a->coeffs}};
    if (!a->array.empty()) inputs.push_back({"--array", a->array});
    RefuseOverwrite({"--out", a->out}, inputs);
    const CoefficientsFile c = ReadCoefficients(a->coeffs);
    const std::shared_ptr<const CalibrationModel> configured = ModelOf(c, a->coeffs);
    const CalibrationModel& model = *configured;
    // Refuse to write a file with duplicated column names.
    auto refuse_duplicates = [&](const Recording& rec, const std::vector<std::string>& added) {
      std::size_t start = 0;
      const std::string& h = rec.header_line;
      while (start <= h.size()) {
        const std::size_t comma = std::min(h.find(',', start), h.size());
        std::string name = h.substr(start, comma - start);
        while (!name.empty() && (name.front() == ' ' || name.front() == '\t')) name.erase(0, 1);
        while (!name.empty() && (name.back() == ' ' || name.back() == '\t')) name.pop_back();
        for (const auto& n : added)
          if (n == name)
            throw InputError(fmt::format("{}: already has a column '{}', which compensate writes; "
                                         "remove or rename it",
                                         a->recording, name));
        start = comma + 1;
      }
    };
    // A .h5/.hdf5 --out is an HDF5 recording: the input's columns under gradcomp's names
    // as read, then the 18 tensor columns; a CSV keeps every input line as written.
    const bool hdf5_out = OutputRecordingFormat("", a->out) == RecordingFormat::kHdf5;
    if (!model.UsesGradiometer()) {
      if (hdf5_out)
        throw InputError(fmt::format("--out {}: model '{}' writes a CSV (every input line and its columns); an HDF5 "
                                     "output is for the gradiometer's models",
                                     a->out, model.Name()));
      // A model with its own data appends its own columns (CompensationColumns):
      // tolles-lawson f_tl_nT = A coef on the unfiltered design of the whole recording and
      // f_c_nT = f_nT - f_tl_nT; array-coefficients the fitted tensor of the compensated
      // and of the measured differences.
      ReadOptions ro;
      ro.keep_lines = true;
      ro.min_sensors = model.SensorsNeeded();
      ro.columns = model.RecordingColumns(Mode::kReference);
      ro.skip_bad_rows = a->skip_bad_rows;
      const Recording rec = ReadRecording(a->recording, ro, a->map);
      ReportSkippedRows(rec, a->recording);
      WarnFieldUnits(rec, 0, rec.rows, a->recording);
      const AppendedColumns added = model.CompensationColumns(c.parameters, rec);
      refuse_duplicates(rec, added.names);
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
      WriteFileAtomically(a->out, std::string_view(out.data(), out.size()));
      fmt::print("wrote {}: {} compensated samples ({} coefficients, model {})\n", a->out, rec.rows,
                 c.estimator.empty() ? "unnamed" : c.estimator, model.Name());
      if (!a->array.empty())
        fmt::print(stderr, "gradcomp: warning: model '{}' uses no array: --array ignored\n", model.Name());
      return 0;
    }
    Gradiometer grad = Gradiometer::Trirectangular(1.0);
    try {
      grad = Gradiometer::FromPositions(c.positions_m);
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: key \"positions_m\": {}", a->coeffs, e.what()));
    }
    ReadOptions ro;
    ro.keep_lines = !hdf5_out;
    // The before/after figures' gref_* and what the model reads (t for eddy terms); for
    // HDF5 every group, carried to the output.
    ro.columns = hdf5_out ? kAllColumnGroups : kColumnsGref | model.RecordingColumns(Mode::kReference);
    ro.skip_bad_rows = a->skip_bad_rows;
    std::vector<std::string> added;
    for (const char* s : kTensorSuffix) added.push_back(std::string("g") + s);
    for (const char* s : kTensorSuffix) added.push_back(std::string("gm_") + s);
    // Recordings under gradcomp's names stream chunk by chunk (memory of a few chunks),
    // unless the model's eddy terms need dB1'/dt over the whole series of t.
    // (Skipping bad rows reads whole: the rows kept are counted once the file is read.)
    const bool streaming =
        a->map.empty() && !model.NeedsRate() && !a->skip_bad_rows && IsStreamableRecording(a->recording);
    OpenedRecording opened(a->recording, ro, a->map, streaming);
    std::optional<RecordingStream>& stream = opened.stream;
    std::optional<Recording>& whole = opened.whole;
    const Recording& header = opened.header();
    const NamedArray coeffs_array{"--coeffs " + a->coeffs, c.positions_m};
    if (!a->array.empty()) RefuseArrayMismatch({"--array " + a->array, LoadArray(a->array).positions_m()}, coeffs_array);
    RefuseRecordedArrayMismatch(header, a->recording, coeffs_array);
    refuse_duplicates(header, added);
    // Models with eddy terms need dB1'/dt from the recording's t (bad input without).
    const std::vector<Vec3> rate = model.NeedsRate() ? ReferenceRate(*whole) : std::vector<Vec3>();
    const bool seed_model = c.model == "coefficients";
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
        std::array<Vec3, 4> b;
        for (int i = 0; i < 4; ++i) b[i] = rec.B(s, i);
        part.b1_squares_nT2 += b[0].squaredNorm();
        const Mat3 gm = grad.DifferenceTensor(b);
        const Mat3 g = seed_model ? Compensate(gm, c.coefficients, b[0], grad.a())  // seed eq. 18
                                  : model.Compensate(c.parameters, gm, b[0],
                                                     rate.empty() ? Vec3::Zero() : rate[row0 + s], grad.a());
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
    WarnFieldUnits(levels, a->recording);
    fmt::print("wrote {}: {} compensated samples ({} coefficients, {} mode)\n", a->out, rows,
               c.estimator.empty() ? "unnamed" : c.estimator, c.mode.empty() ? "unknown" : c.mode);
    if (header.has_gref) {
      const double m = static_cast<double>(rows);
      fmt::print("against gref_*: mean ||G_m - G_ref||_2 {:.4g} nT/m before, mean ||G^ - G_ref||_2 {:.4g} nT/m after\n",
                 before / m, after / m);
      if (after > before)
        fmt::print(stderr,
                   "gradcomp: warning: compensation made {} worse against its gref_* columns ({:.4g} nT/m after, "
                   "{:.4g} before): the coefficients may belong to another vehicle, array or recording\n",
                   a->recording, after / m, before / m);
    }
    return 0;
  };
}

}  // namespace gradcomp::cli
