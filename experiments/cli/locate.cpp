// gradcomp locate: the dipole target's position and moment from the (compensated)
// tensor, per sample (closed form, model/localisation.hpp) or per window of samples
// (the fit of estimators/dipole_fit.hpp), with the tensor invariants.
#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <map>
#include <mutex>
#include <optional>

#include "estimators/array_model.hpp"
#include "estimators/dipole_fit.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "experiments/cli/commands.hpp"
#include "experiments/usecase/ordered_parts.hpp"
#include "experiments/config/config.hpp"
#include "experiments/config/toml_reader.hpp"
#include "model/atomic_file.hpp"
#include "model/background.hpp"
#include "model/compensation.hpp"
#include "model/gradiometer.hpp"
#include "model/localisation.hpp"
#include "model/flight_import.hpp"
#include "model/recording.hpp"
#include "model/recording_stream.hpp"

namespace gradcomp::cli {

namespace {

struct LocateArgs {
  std::string recording, array, coeffs, background, out, map;
  bool skip_bad_rows = false;
  long long window = 1;
  double sigma_nT = 0.0;
  std::string fit_data = "fields";
  LocateOptions lo;
};

// Optional column groups locate reads besides the recording's own.
const std::vector<std::string> kVehicleColumns = {"vehicle_n_m", "vehicle_e_m", "vehicle_d_m"};
const std::vector<std::string> kTruthColumns = {"true_target_x_m", "true_target_y_m", "true_target_z_m"};

std::vector<std::string> SplitHeader(const std::string& h) {
  std::vector<std::string> names;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = std::min(h.find(',', start), h.size());
    std::string n = h.substr(start, comma - start);
    while (!n.empty() && (n.front() == ' ' || n.front() == '\t')) n.erase(0, 1);
    while (!n.empty() && (n.back() == ' ' || n.back() == '\t')) n.pop_back();
    names.push_back(n);
    if (comma >= h.size()) break;
    start = comma + 1;
  }
  return names;
}

// Whether a recording has a group of three columns (all or none: InputError naming the
// missing ones).
bool HasGroup(const Recording& rec, const std::vector<std::string>& header, const std::vector<std::string>& group,
              const std::string& what) {
  std::vector<std::string> absent;
  for (const auto& g : group)
    if (std::find(header.begin(), header.end(), g) == header.end()) absent.push_back(g);
  if (absent.size() == group.size()) return false;
  if (!absent.empty())
    throw InputError(fmt::format("{}: incomplete {} columns: missing {}", rec.source, what, fmt::join(absent, ", ")));
  return true;
}

// The values of a group of three columns that HasGroup found, rows x 3, from the text of
// each row (rec's rows are data rows row0, row0 + 1, ... of the recording).
std::vector<Vec3> ReadGroup(const Recording& rec, std::size_t row0, const std::vector<std::string>& header,
                            const std::vector<std::string>& group) {
  std::vector<std::size_t> idx;
  for (const auto& g : group) idx.push_back(static_cast<std::size_t>(std::find(header.begin(), header.end(), g) - header.begin()));
  std::vector<Vec3> out(rec.rows);
  for (std::size_t s = 0; s < rec.rows; ++s) {
    const std::vector<std::string> f = SplitHeader(rec.lines[s]);
    for (int a = 0; a < 3; ++a) {
      const std::size_t c = idx[static_cast<std::size_t>(a)];
      std::string_view v = c < f.size() ? std::string_view(f[c]) : std::string_view();
      if (!v.empty() && v.front() == '+') v.remove_prefix(1);
      double x = 0;
      const auto res = std::from_chars(v.data(), v.data() + v.size(), x);
      if (v.empty() || res.ec != std::errc() || res.ptr != v.data() + v.size() || !std::isfinite(x))
        throw InputError(fmt::format("{}: data row {}, column {}: expected a finite number, got '{}'", rec.source,
                                     row0 + s + 1, group[static_cast<std::size_t>(a)], c < f.size() ? f[c] : ""));
      out[s][a] = x;
    }
  }
  return out;
}

// The [background] table of a TOML file: all three keys required (a given background
// must be the real one, not a default). Same ranges as the experiment file.
Vec3 LoadBackgroundNed(const std::string& path) {
  const toml::table t = ParseTomlFile(path);
  const toml::table* bg = t["background"].as_table();
  if (!bg) throw InputError(fmt::format("{}: no [background] table; expected intensity_nT, inclination_deg, "
                                        "declination_deg",
                                        path));
  TomlReader r(*bg, path, "background");
  EarthField e;
  for (const char* k : {"intensity_nT", "inclination_deg", "declination_deg"})
    if (!r.Has(k)) r.Fail(k, "a number (locate needs all of intensity_nT, inclination_deg, declination_deg)");
  e.intensity_nT = r.Number("intensity_nT", 0.0);
  if (!(e.intensity_nT >= 0) || e.intensity_nT > 1e6) r.Fail("intensity_nT", "a field intensity from 0 to 1e6 nT");
  e.inclination_deg = r.Number("inclination_deg", 0.0);
  if (std::fabs(e.inclination_deg) > 90) r.Fail("inclination_deg", "an angle from -90 to 90 degrees");
  e.declination_deg = r.Number("declination_deg", 0.0);
  r.RejectUnknown();
  return e.Ned_nT();
}

// Coefficients per baseline apply only to the baselines they were calibrated on: the
// same number of sensors and each p_i - p_1 within a micrometre.
void RefuseGeometryMismatch(const ArrayGeometry& a, const std::string& a_what, const ArrayGeometry& b,
                            const std::string& b_what) {
  const auto baselines = [](const ArrayGeometry& g) {
    std::vector<std::string> out;
    for (const Vec3& p : g.positions_m()) out.push_back(fmt::format("({})", fmt::join(p - g.positions_m()[0], ", ")));
    return fmt::format("{}", fmt::join(out, " "));
  };
  if (a.BaselineMismatch_m(b.positions_m()) > 1e-6)
    throw InputError(fmt::format("array mismatch: {} is the {} array of {} sensors at {} m from sensor 1, {} the {} "
                                 "array of {} at {} m; coefficients apply only to the array they were calibrated on",
                                 a_what, a.layout_name(), a.sensors(), baselines(a), b_what, b.layout_name(),
                                 b.sensors(), baselines(b)));
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

Runner AddLocate(CLI::App& app) {
  auto a = std::make_shared<LocateArgs>();
  CLI::App* sub = app.add_subcommand(
      "locate",
      "Locate a dipole target from the (compensated) tensor: per sample (closed form p = 3 G^-1 B) or per "
      "window (least-squares fit); writes position, moment, status and the tensor invariants");
  sub->add_option("recording", a->recording, "Recording (CSV or HDF5)")->required();
  sub->add_flag("--skip-bad-rows", a->skip_bad_rows,
                std::string(kSkipBadRowsHelp) + "; the rows skipped are not written");
  sub->add_option("--map", a->map,
                  "Column mapping of a flight-data file (a built-in name or a mapping TOML file; see import)");
  sub->add_option("--array", a->array,
                  "TOML file with an [array] table (an experiment file works); a layout preset (cube, cross, ...) or N "
                  "positions reads N sensors")
      ->required();
  sub->add_option("--coeffs", a->coeffs,
                  "Coefficients JSON from calibrate: locate from the compensated tensor (model array-coefficients: "
                  "per baseline, for the array its settings describe)");
  sub->add_option("--window", a->window,
                  "1: closed form per sample (default); N > 1: fit position and moment over consecutive windows "
                  "of N samples");
  sub->add_option("--background", a->background,
                  "TOML file whose [background] table is the earth field (needs roll, pitch, yaw); default: the "
                  "recording's own mean field");
  sub->add_option("--sigma", a->sigma_nT, "Sensor noise (nT) for the fit's covariance; 0: from the residual");
  sub->add_option("--fit-data", a->fit_data,
                  "What the fit matches: fields (the sensors' readings minus the background; default) or differences "
                  "(B_i - B_1: no background needed, blind to sensor 1's own interference; needs a moving window)");
  sub->add_option("--min-gradient", a->lo.min_gradient_nT_m,
                  "Largest eigenvalue magnitude of the symmetric traceless tensor (nT/m) below which a sample has no target in range (default 0)");
  sub->add_option("--max-range", a->lo.max_range_m, "Positions farther than this (m) are out_of_range");
  sub->add_option("--max-condition", a->lo.max_condition,
                  "Tensor eigenvalues below max/this count as zero (default 1e6)");
  sub->add_option("--out", a->out, "Localisation CSV to write")->required();
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    // The options under their command-line names, then the typed checks.
    if (!(a->lo.min_gradient_nT_m >= 0.0) || !std::isfinite(a->lo.min_gradient_nT_m))
      throw InputError(fmt::format("--min-gradient: expected a finite number >= 0 (nT/m), got {}", a->lo.min_gradient_nT_m));
    if (!(a->lo.max_range_m > 0.0))
      throw InputError(fmt::format("--max-range: expected a positive number (m), got {}", a->lo.max_range_m));
    if (!(a->lo.max_condition >= 1.0) || !std::isfinite(a->lo.max_condition))
      throw InputError(fmt::format("--max-condition: expected a finite number >= 1, got {}", a->lo.max_condition));
    if (!(a->sigma_nT >= 0.0) || !std::isfinite(a->sigma_nT))
      throw InputError(fmt::format("--sigma: expected a finite number >= 0 (nT), got {}", a->sigma_nT));
    a->lo.Validate("--");
    if (a->window < 1 || a->window > 1000000)
      throw InputError(fmt::format("--window: expected an integer from 1 to 1e6, got {}", a->window));
    DipoleFitOptions fo;
    fo.sigma_nT = a->sigma_nT;
    if (a->fit_data == "fields") fo.data = DipoleFitData::kFields;
    else if (a->fit_data == "differences") fo.data = DipoleFitData::kDifferences;
    else throw InputError(fmt::format("--fit-data: expected fields or differences, got '{}'", a->fit_data));
    fo.Validate("--");
    // The array: four non-coplanar sensors (the seed's difference algorithm, eq. 4-5,
    // compensated by eq. 18), or any other of model/array_geometry.hpp (a layout preset
    // or N positions) and a four-sensor array with coefficients of model
    // array-coefficients: the fitted symmetric traceless tensor, its N readings for the
    // window fit.
    const ArrayGeometry geometry = ArrayGeometry::Build(ReadArrayFile(a->array));
    std::optional<CoefficientsFile> coeffs;
    std::shared_ptr<const CalibrationModel> coeffs_model;
    if (!a->coeffs.empty()) {
      coeffs = ReadCoefficients(a->coeffs);
      coeffs_model = ModelOf(*coeffs, a->coeffs);
      if (!coeffs_model->UsesGradiometer() && !coeffs_model->CarriesArray())
        throw InputError(fmt::format("{}: key \"model\": '{}' compensates a scalar magnetometer; locate needs "
                                     "coefficients of a gradiometer model",
                                     a->coeffs, coeffs->model));
    }
    const bool per_baseline = coeffs_model && coeffs_model->CarriesArray();
    const bool seed_array = geometry.sensors() == 4 && geometry.dimension() == 3 && !per_baseline;
    const Gradiometer grad = seed_array ? LoadArray(a->array) : Gradiometer::Trirectangular(1.0);
    if (!seed_array) {
      if (const std::vector<std::string> unseen = geometry.Observability().Components(ComponentStatus::kUnobservable);
          !unseen.empty())
        throw InputError(fmt::format("{}: the {} array cannot see {} of the tensor; locating needs all of it (an array "
                                     "whose baselines span a plane or three dimensions)",
                                     a->array, geometry.layout_name(), fmt::join(unseen, " ")));
    }
    if (per_baseline) {
      RefuseGeometryMismatch(dynamic_cast<const ArrayCoefficientsModel&>(*coeffs_model).geometry(),
                             a->coeffs + " (its model_settings)", geometry, a->array);
    } else if (coeffs && !seed_array) {
      throw InputError(fmt::format("{}: key \"model\": '{}' compensates four sensors; the {} array of {} needs "
                                   "coefficients of model array-coefficients",
                                   a->coeffs, coeffs->model, geometry.layout_name(), a->array));
    } else if (coeffs) {
      for (int i = 0; i < 4; ++i)
        if ((coeffs->positions_m[static_cast<std::size_t>(i)] - grad.positions_m()[static_cast<std::size_t>(i)])
                .norm() > 1e-9)
          throw InputError(fmt::format("{}: key \"positions_m\": sensor {} at ({}) differs from the array of {} ({})",
                                       a->coeffs, i + 1, fmt::join(coeffs->positions_m[static_cast<std::size_t>(i)], ", "),
                                       a->array, fmt::join(grad.positions_m()[static_cast<std::size_t>(i)], ", ")));
    }
    std::optional<Vec3> given_ned;
    if (!a->background.empty()) given_ned = LoadBackgroundNed(a->background);

    ReadOptions ro;
    ro.keep_lines = true;  // the header's names; the rows' text only when needed (below)
    ro.min_sensors = geometry.sensors();
    ro.skip_bad_rows = a->skip_bad_rows;
    const std::size_t w = static_cast<std::size_t>(a->window);
    // Chunks of whole windows (windows start at row 0), about kDefaultChunkRows rows.
    const std::size_t chunk_rows = w * std::max<std::size_t>(1, (kDefaultChunkRows + w - 1) / w);
    // A recording under gradcomp's names is read chunk by chunk on every core, twice
    // when the background is the recording's own mean (its first pass sums it); a flight
    // file through --map, and --skip-bad-rows, read it whole (then in the same chunks).
    const bool streaming = a->map.empty() && !a->skip_bad_rows && IsStreamableRecording(a->recording);
    RecordingInput input;
    input.path = a->recording, input.map = a->map, input.skip_bad_rows = a->skip_bad_rows;
    OpenedRecording recording(input, ro, streaming, Console());
    std::optional<RecordingStream>& opened = recording.stream;
    const Recording* whole = recording.whole;
    // (A copy of the stream's header: the stream of each pass is a new one.)
    const Recording header = streaming ? recording.header() : Recording();
    const Recording& head = streaming ? header : *whole;
    using ChunkConsumer = std::function<void(std::size_t chunk, std::size_t row0, const Recording& rows)>;
    const auto pass = [&](const ChunkConsumer& consume) -> std::size_t {
      if (!streaming) {
        const std::size_t n = whole->rows;
        for (std::size_t k = 0; k * chunk_rows < n; ++k)
          consume(k, k * chunk_rows, whole->Slice(k * chunk_rows, std::min(chunk_rows, n - k * chunk_rows)));
        return n;
      }
      if (!opened) opened.emplace(a->recording, ro);
      StreamOptions so;
      so.chunk_rows = chunk_rows;
      const std::size_t n = opened->ForEachChunk(so, consume);
      opened.reset();
      return n;
    };
    const std::vector<std::string> names = SplitHeader(head.header_line);
    const bool has_vehicle = HasGroup(head, names, kVehicleColumns, "vehicle position");
    const bool has_truth = HasGroup(head, names, kTruthColumns, "true target position");
    // The rows' text is read only for those columns (ReadGroup): without them a stream
    // opens again without it (an HDF5 recording's text would be made from its values).
    if (streaming && !has_vehicle && !has_truth) {
      ro.keep_lines = false;
      opened.reset();
    }
    if (given_ned && !head.has_attitude)
      throw InputError(fmt::format("{}: --background needs the attitude columns roll, pitch, yaw to rotate the "
                                   "earth field into the body frame; missing roll, pitch, yaw",
                                   head.source));
    for (const char* added : {"target_x_m", "locate_status"})
      if (std::find(names.begin(), names.end(), added) != names.end())
        throw InputError(fmt::format("{}: already has a column '{}', which locate writes", head.source, added));

    // Per row of a chunk: readings (compensated when --coeffs: seed eq. 17-18 applied
    // to the differences), tensor, field at the centroid, attitude.
    struct ChunkInputs {
      std::vector<std::vector<Vec3>> b;  // the readings, for the window fit
      std::vector<Mat3> g, rot;
      std::vector<Vec3> centroid_field, vehicle, truth;
    };
    const auto prepare = [&](const Recording& rec, std::size_t row0) {
      const std::size_t n = rec.rows;
      ChunkInputs in;
      in.b.resize(n), in.g.resize(n), in.centroid_field.resize(n);
      if (has_vehicle) in.vehicle = ReadGroup(rec, row0, names, kVehicleColumns);
      if (has_truth) in.truth = ReadGroup(rec, row0, names, kTruthColumns);
      if (seed_array) {
        for (std::size_t s = 0; s < n; ++s) {
          std::array<Vec3, 4> four;
          for (int i = 0; i < 4; ++i) four[static_cast<std::size_t>(i)] = rec.B(s, i);
          if (coeffs) {
            in.g[s] = Compensate(grad.DifferenceTensor(four), coeffs->coefficients, four[0], grad.a());  // seed eq. 18
            four = CompensateReadings(four, coeffs->coefficients);
          } else {
            in.g[s] = grad.DifferenceTensor(four);
          }
          in.centroid_field[s] = CentroidField(four);
          in.b[s].assign(four.begin(), four.end());
        }
      } else {
        // N sensors: the differences (compensated per baseline, k_i1 B_1' + b_i1 removed)
        // fitted by the symmetric traceless tensor, and the mean of the readings so
        // corrected as the field at the centroid.
        const int m = geometry.sensors() - 1;
        std::vector<Vec3> bn(static_cast<std::size_t>(m + 1));
        for (std::size_t s = 0; s < n; ++s) {
          for (int i = 0; i <= m; ++i) bn[static_cast<std::size_t>(i)] = rec.B(s, i);
          Eigen::VectorXd d = geometry.Differences(bn);
          if (coeffs) d -= ArrayInterference(m + 1, coeffs->parameters, bn[0]);
          in.g[s] = geometry.FitTensorFromDifferences(d);
          Vec3 mean = Vec3::Zero();
          for (int j = 0; j < 3; ++j) mean[j] = d.segment(m * j, m).sum();
          in.centroid_field[s] = bn[0] + mean / (m + 1);
          for (int i = 1; i <= m; ++i)
            for (int j = 0; j < 3; ++j) bn[static_cast<std::size_t>(i)][j] = bn[0][j] + d[m * j + i - 1];
          in.b[s] = bn;
        }
      }
      if (rec.has_attitude) {
        in.rot.resize(n);
        for (std::size_t s = 0; s < n; ++s) {
          const double* at = rec.attitude.data() + 3 * s;
          in.rot[s] = BodyToNed(Attitude{at[0], at[1], at[2]});
        }
      }
      return in;
    };

    // The background (model/localisation.hpp, BodyBackground): given, or the
    // recording's mean field at the centroid (NED with attitudes, else body), summed
    // per chunk and added in chunk order.
    std::optional<Vec3> mean_field;
    if (!given_ned) {
      std::mutex mu;
      std::map<std::size_t, Vec3> sums;
      const std::size_t n = pass([&](std::size_t chunk, std::size_t row0, const Recording& rows) {
        const ChunkInputs in = prepare(rows, row0);
        Vec3 sum = Vec3::Zero();
        for (std::size_t s = 0; s < rows.rows; ++s)
          sum += BackgroundTerm(in.centroid_field[s], in.rot.empty() ? nullptr : &in.rot[s]);
        const std::lock_guard<std::mutex> lock(mu);
        sums.emplace(chunk, sum);
      });
      Vec3 total = Vec3::Zero();
      for (const auto& [chunk, v] : sums) total += v;
      mean_field = total / static_cast<double>(n);
    }
    const Vec3 c = seed_array ? grad.Centroid_m() : geometry.Centroid_m();
    const std::vector<Vec3> positions = seed_array ? std::vector<Vec3>(grad.positions_m().begin(), grad.positions_m().end())
                                                   : geometry.positions_m();

    // Output columns.
    const bool world = head.has_attitude && has_vehicle;
    std::vector<std::string> cols = {"row"};
    if (head.has_t) cols.push_back("t");
    for (const char* k : {"target_x_m", "target_y_m", "target_z_m", "target_mx_Am2", "target_my_Am2",
                          "target_mz_Am2", "locate_status"})
      cols.emplace_back(k);
    if (world)
      for (const char* k : {"target_n_m", "target_e_m", "target_d_m"}) cols.emplace_back(k);
    if (has_truth) cols.emplace_back("target_error_m");
    if (w == 1) {
      cols.emplace_back("condition");
      cols.emplace_back("euler_residual");
    } else {
      for (const char* k : {"window", "fit_residual_rms_nT", "target_sd_x_m", "target_sd_y_m", "target_sd_z_m"})
        cols.emplace_back(k);
    }
    for (const char* k : {"lambda1_nT_m", "lambda2_nT_m", "lambda3_nT_m", "i1_nT2_m2", "i2_nT3_m3", "nss_nT_m"})
      cols.emplace_back(k);
    for (const char* s : kTensorSuffix) cols.push_back(std::string(coeffs ? "g" : "gm_") + s);

    // One chunk's output lines, the position errors of its located rows and the sum of
    // |B_1|^2 (the field level's warning).
    struct Part {
      fmt::memory_buffer text;
      std::size_t located = 0;
      std::vector<double> errors;
      double b1_squares_nT2 = 0;
    };
    const auto locate_rows = [&](const Recording& rec, std::size_t row0, Part& part) {
      const ChunkInputs in = prepare(rec, row0);
      const std::size_t n = rec.rows;
      std::vector<Vec3> background(n);
      for (std::size_t s = 0; s < n; ++s) {
        background[s] = BodyBackground(given_ned ? *given_ned : *mean_field, in.rot.empty() ? nullptr : &in.rot[s]);
        part.b1_squares_nT2 += rec.B(s, 0).squaredNorm();
      }
      // Per row: position and moment in the body frame, status, and (window mode) the
      // fit's residual and position standard deviations.
      const Vec3 nan3 = Vec3::Constant(std::nan(""));
      std::vector<Vec3> pos(n, nan3), mom(n, nan3), sd(n, nan3);
      std::vector<std::string> status(n);
      std::vector<double> cond(n, std::nan("")), resid(n, std::nan(""));
      if (w == 1) {
        for (std::size_t s = 0; s < n; ++s) {
          const PointFix fix = LocateEuler(in.g[s], in.centroid_field[s] - background[s], a->lo);
          pos[s] = fix.position_m, mom[s] = fix.moment_Am2, status[s] = ToString(fix.status);
          cond[s] = fix.condition, resid[s] = fix.euler_residual;
        }
      } else {
        for (std::size_t first = 0; first < n; first += w) {
          const std::size_t last = std::min(n, first + w);
          std::vector<DipoleFitSample> win;
          for (std::size_t s = first; s < last; ++s) {
            DipoleFitSample f;
            f.b_nT = in.b[s];
            f.background_nT = background[s];
            if (!in.rot.empty()) {
              f.body_to_frame = in.rot[s];
              f.origin_m = (in.vehicle.empty() ? Vec3::Zero() : in.vehicle[s]) + in.rot[s] * c;
            }
            win.push_back(f);
          }
          Vec3 p0, m0;
          if (!ClosedFormStart(win, positions, a->lo, &p0, &m0)) {
            for (std::size_t s = first; s < last; ++s) status[s] = ToString(LocateStatus::kNoSignal);
            continue;
          }
          const DipoleFitResult r = FitDipole(win, positions, p0, m0, fo);
          for (std::size_t s = first; s < last; ++s) {
            const DipoleFitSample& f = win[s - first];
            const Mat3 rt = f.body_to_frame.transpose();
            pos[s] = rt * (r.position_m - f.origin_m);
            mom[s] = rt * r.moment_Am2;
            const Mat3 cov = rt * r.covariance.topLeftCorner<3, 3>() * f.body_to_frame;
            sd[s] = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
            resid[s] = r.residual_rms_nT;
            status[s] = r.converged ? (pos[s].norm() <= a->lo.max_range_m ? "ok" : ToString(LocateStatus::kOutOfRange))
                                    : "not_converged";
            if (status[s] != "ok") pos[s] = mom[s] = nan3;
          }
        }
      }
      auto it = fmt::appender(part.text);
      for (std::size_t s = 0; s < n; ++s) {
        const std::size_t row = row0 + s;
        fmt::format_to(it, "{}", row + 1);
        if (rec.has_t) fmt::format_to(it, ",{}", rec.t_s[s]);
        fmt::format_to(it, ",{},{},{},{},{},{},{}", pos[s][0], pos[s][1], pos[s][2], mom[s][0], mom[s][1], mom[s][2],
                       status[s]);
        const bool ok = pos[s].allFinite();
        part.located += ok ? 1 : 0;
        if (world) {
          const Vec3 p = in.vehicle[s] + in.rot[s] * (c + pos[s]);
          fmt::format_to(it, ",{},{},{}", p[0], p[1], p[2]);
        }
        if (has_truth) {
          const double e = (pos[s] - in.truth[s]).norm();
          if (ok) part.errors.push_back(e);
          fmt::format_to(it, ",{}", e);
        }
        if (w == 1) fmt::format_to(it, ",{},{}", cond[s], resid[s]);
        else fmt::format_to(it, ",{},{},{},{},{}", row / w + 1, resid[s], sd[s][0], sd[s][1], sd[s][2]);
        const TensorInvariants inv = ComputeInvariants(in.g[s]);
        fmt::format_to(it, ",{},{},{},{},{},{}", inv.eigenvalues_nT_m[0], inv.eigenvalues_nT_m[1],
                       inv.eigenvalues_nT_m[2], inv.i1, inv.i2, inv.nss_nT_m);
        for (int r = 0; r < 3; ++r)
          for (int col = 0; col < 3; ++col) fmt::format_to(it, ",{}", in.g[s](r, col));
        fmt::format_to(it, "\n");
      }
    };

    // Written in row order as the chunks are done; committed after the last row, so a
    // bad row anywhere leaves no output.
    AtomicOutputFile file(a->out);
    {
      fmt::memory_buffer top;
      fmt::format_to(fmt::appender(top), "# gradcomp locate {} ({}, {}, background: {})\n", head.source,
                     coeffs ? "compensated tensor" : "uncompensated tensor",
                     w == 1 ? std::string("closed form per sample") : fmt::format("fit over windows of {}", w),
                     given_ned ? "given" : (head.has_attitude ? "recording mean (world frame)" : "recording mean (body frame)"));
      fmt::format_to(fmt::appender(top), "{}\n", fmt::join(cols, ","));
      file.Write(std::string_view(top.data(), top.size()));
    }
    std::size_t located = 0;
    std::vector<double> errors;  // of the located rows, for the median: 8 bytes each
    double b1_squares_nT2 = 0;
    OrderedParts<Part> parts([&](const Part& part) {
      file.Write(std::string_view(part.text.data(), part.text.size()));
      located += part.located;
      errors.insert(errors.end(), part.errors.begin(), part.errors.end());
      b1_squares_nT2 += part.b1_squares_nT2;
    });
    const std::size_t n = pass([&](std::size_t chunk, std::size_t row0, const Recording& rows) {
      std::unique_ptr<Part> part = parts.Take();
      part->text.clear(), part->errors.clear(), part->located = 0, part->b1_squares_nT2 = 0;
      locate_rows(rows, row0, *part);
      parts.Done(chunk, std::move(part));
    });
    RecordingFieldLevels levels;
    levels.sensor1_rms_nT = n > 0 ? std::sqrt(b1_squares_nT2 / static_cast<double>(n)) : 0.0;
    levels.f_rms_nT = std::nan("");
    WarnFieldUnits(levels, a->recording, Console());
    file.Commit();
    fmt::print("wrote {}: {} samples, {} located ({})\n", a->out, n, located,
               coeffs ? "compensated tensor" : "uncompensated tensor");
    if (has_truth) fmt::print("median position error {:.4g} m over the located samples\n", Median(errors));
    return 0;
  };
}

}  // namespace gradcomp::cli
