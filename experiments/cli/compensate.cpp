#include <fmt/format.h>

#include "experiments/results/coefficients_io.hpp"
#include "experiments/results/output_guard.hpp"
#include "experiments/cli/commands.hpp"
#include "model/atomic_file.hpp"
#include "experiments/config/config.hpp"
#include "model/gradiometer.hpp"
#include "model/flight_import.hpp"
#include "model/recording.hpp"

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
      "f_tl_nT (the modelled interference) and f_c_nT (f_nT compensated)");
  sub->add_option("recording", a->recording, "Recording (CSV or HDF5)")->required();
  sub->add_flag("--skip-bad-rows", a->skip_bad_rows,
                std::string(kSkipBadRowsHelp) + "; the rows skipped are not written");
  sub->add_option("--map", a->map,
                  "Column mapping of a flight-data file (a built-in name or a mapping TOML file; see import)");
  sub->add_option("--coeffs", a->coeffs, "Coefficients JSON from calibrate")->required();
  sub->add_option("--out", a->out, "Compensated CSV to write")->required();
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
    if (!model.UsesGradiometer()) {
      // A scalar magnetometer model (tolles-lawson): f_tl_nT = A coef on the unfiltered
      // design of the whole recording, f_c_nT = f_nT - f_tl_nT.
      ReadOptions ro;
      ro.keep_lines = true;
      ro.min_sensors = model.SensorsNeeded();
      ro.columns = model.RecordingColumns(Mode::kReference);
      ro.skip_bad_rows = a->skip_bad_rows;
      const Recording rec = ReadRecording(a->recording, ro, a->map);
      ReportSkippedRows(rec, a->recording);
      WarnFieldUnits(rec, 0, rec.rows, a->recording);
      if (!rec.has_f)
        throw InputError(fmt::format("{}: model '{}' compensates the scalar magnetometer column f_nT, which the "
                                     "recording lacks",
                                     a->recording, model.Name()));
      const std::vector<std::string> added = {"f_tl_nT", "f_c_nT"};
      refuse_duplicates(rec, added);
      const Eigen::VectorXd tl = model.ScalarInterference(c.parameters, rec);
      fmt::memory_buffer out;
      auto it = std::back_inserter(out);
      CopyComments(rec, out);
      fmt::format_to(it, "{},{}\n", rec.header_line, fmt::join(added, ","));
      for (std::size_t s = 0; s < rec.rows; ++s) {
        const double f_tl = tl[static_cast<Eigen::Index>(s)];
        fmt::format_to(it, "{},{},{}\n", rec.lines[s], f_tl, rec.f_nT[s] - f_tl);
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
    ro.keep_lines = true;
    ro.columns = kColumnsGref;  // the before/after figures; every input column is kept as written
    ro.skip_bad_rows = a->skip_bad_rows;
    const Recording rec = ReadRecording(a->recording, ro, a->map);
    ReportSkippedRows(rec, a->recording);
    WarnFieldUnits(rec, 0, rec.rows, a->recording);
    const NamedArray coeffs_array{"--coeffs " + a->coeffs, c.positions_m};
    if (!a->array.empty()) RefuseArrayMismatch({"--array " + a->array, LoadArray(a->array).positions_m()}, coeffs_array);
    if (rec.has_array)
      RefuseArrayMismatch({"the recording " + a->recording + " ('# array positions_m' comment)", rec.array_positions_m},
                          coeffs_array);
    std::vector<std::string> added;
    for (const char* s : kTensorSuffix) added.push_back(std::string("g") + s);
    for (const char* s : kTensorSuffix) added.push_back(std::string("gm_") + s);
    refuse_duplicates(rec, added);
    // Models with eddy terms need dB1'/dt from the recording's t (bad input without).
    const std::vector<Vec3> rate = model.NeedsRate() ? ReferenceRate(rec) : std::vector<Vec3>();
    fmt::memory_buffer out;
    auto it = std::back_inserter(out);
    CopyComments(rec, out);
    fmt::format_to(it, "{},{}\n", rec.header_line, fmt::join(added, ","));
    double before = 0, after = 0;  // sums of ||G_m - G_ref||_2 and ||G^ - G_ref||_2 (nT/m)
    for (std::size_t s = 0; s < rec.rows; ++s) {
      std::array<Vec3, 4> b;
      for (int i = 0; i < 4; ++i) b[i] = rec.B(s, i);
      const Mat3 gm = grad.DifferenceTensor(b);
      const Mat3 g = c.model == "coefficients" ? Compensate(gm, c.coefficients, b[0], grad.a())  // seed eq. 18
                                               : model.Compensate(c.parameters, gm, b[0],
                                                                  rate.empty() ? Vec3::Zero() : rate[s], grad.a());
      if (rec.has_gref) {
        before += SpectralNorm(gm - rec.Gref(s));
        after += SpectralNorm(g - rec.Gref(s));
      }
      fmt::format_to(it, "{}", rec.lines[s]);
      for (int r = 0; r < 3; ++r)
        for (int col = 0; col < 3; ++col) fmt::format_to(it, ",{}", g(r, col));
      for (int r = 0; r < 3; ++r)
        for (int col = 0; col < 3; ++col) fmt::format_to(it, ",{}", gm(r, col));
      fmt::format_to(it, "\n");
    }
    WriteFileAtomically(a->out, std::string_view(out.data(), out.size()));
    fmt::print("wrote {}: {} compensated samples ({} coefficients, {} mode)\n", a->out, rec.rows,
               c.estimator.empty() ? "unnamed" : c.estimator, c.mode.empty() ? "unknown" : c.mode);
    if (rec.has_gref) {
      const double m = static_cast<double>(rec.rows);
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
