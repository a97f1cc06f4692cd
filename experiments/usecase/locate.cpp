#include "experiments/usecase/locate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>

#include "estimators/array_model.hpp"
#include "estimators/dipole_fit.hpp"
#include "experiments/config/array_tables.hpp"
#include "experiments/config/config.hpp"
#include "experiments/config/toml_reader.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "experiments/usecase/ordered_parts.hpp"
#include "model/io/atomic_file.hpp"
#include "model/background.hpp"
#include "model/compensation.hpp"

namespace gradcomp {

namespace {

// Optional column groups locate reads besides the recording's own.
const std::vector<std::string> kVehicleColumns = {"vehicle_n_m", "vehicle_e_m", "vehicle_d_m"};
const std::vector<std::string> kTruthColumns = {"true_target_x_m", "true_target_y_m", "true_target_z_m"};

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
  for (const auto& g : group)
    idx.push_back(static_cast<std::size_t>(std::find(header.begin(), header.end(), g) - header.begin()));
  std::vector<Vec3> out(rec.rows);
  for (std::size_t s = 0; s < rec.rows; ++s) {
    const std::vector<std::string> f = SplitFields(rec.lines[s]);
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
  if (!bg)
    throw InputError(fmt::format("{}: no [background] table; expected intensity_nT, inclination_deg, "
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

// The options under their command-line names, checked; the window fit's options.
DipoleFitOptions CheckOptions(const LocateRequest& q) {
  const LocateOptions& lo = q.options;
  if (!(lo.min_gradient_nT_m >= 0.0) || !std::isfinite(lo.min_gradient_nT_m))
    throw InputError(fmt::format("--min-gradient: expected a finite number >= 0 (nT/m), got {}", lo.min_gradient_nT_m));
  if (!(lo.max_range_m > 0.0))
    throw InputError(fmt::format("--max-range: expected a positive number (m), got {}", lo.max_range_m));
  if (!(lo.max_condition >= 1.0) || !std::isfinite(lo.max_condition))
    throw InputError(fmt::format("--max-condition: expected a finite number >= 1, got {}", lo.max_condition));
  if (!(q.sigma_nT >= 0.0) || !std::isfinite(q.sigma_nT))
    throw InputError(fmt::format("--sigma: expected a finite number >= 0 (nT), got {}", q.sigma_nT));
  lo.Validate("--");
  if (q.window < 1 || q.window > 1000000)
    throw InputError(fmt::format("--window: expected an integer from 1 to 1e6, got {}", q.window));
  DipoleFitOptions fo;
  fo.sigma_nT = q.sigma_nT;
  if (q.fit_data == "fields") fo.data = DipoleFitData::kFields;
  else if (q.fit_data == "differences") fo.data = DipoleFitData::kDifferences;
  else throw InputError(fmt::format("--fit-data: expected fields or differences, got '{}'", q.fit_data));
  fo.Validate("--");
  return fo;
}

// The array and what compensates it: four non-coplanar sensors (the seed's difference
// algorithm, eq. 4-5, compensated by eq. 18), or any other of model/array_geometry.hpp
// (a layout preset or N positions) and a four-sensor array with coefficients of model
// array-coefficients: the fitted symmetric traceless tensor, its N readings for the
// window fit.
struct Instrument {
  ArrayGeometry geometry;
  std::optional<CoefficientsFile> coeffs;
  bool seed_array = false;
  Gradiometer grad = Gradiometer::Trirectangular(1.0);
  Vec3 centroid_m = Vec3::Zero();
  std::vector<Vec3> positions_m;
};

// The coefficients against the array: InputError for a model or array they do not fit.
void CheckCoefficients(const LocateRequest& q, const Instrument& ins, const CalibrationModel* model) {
  const CoefficientsFile& c = *ins.coeffs;
  if (model->CarriesArray()) {
    RefuseGeometryMismatch(dynamic_cast<const ArrayCoefficientsModel&>(*model).geometry(),
                           q.coefficients + " (its model_settings)", ins.geometry, q.array);
  } else if (!ins.seed_array) {
    throw InputError(fmt::format("{}: key \"model\": '{}' compensates four sensors; the {} array of {} needs "
                                 "coefficients of model array-coefficients",
                                 q.coefficients, c.model, ins.geometry.layout_name(), q.array));
  } else {
    for (std::size_t i = 0; i < 4; ++i)
      if ((c.positions_m[i] - ins.grad.positions_m()[i]).norm() > 1e-9)
        throw InputError(fmt::format("{}: key \"positions_m\": sensor {} at ({}) differs from the array of {} ({})",
                                     q.coefficients, i + 1, fmt::join(c.positions_m[i], ", "), q.array,
                                     fmt::join(ins.grad.positions_m()[i], ", ")));
  }
}

Instrument ResolveInstrument(const LocateRequest& q) {
  Instrument ins;
  ins.geometry = ArrayGeometry::Build(ReadArrayFile(q.array));
  std::shared_ptr<const CalibrationModel> model;
  if (!q.coefficients.empty()) {
    ins.coeffs = ReadCoefficients(q.coefficients);
    model = ModelOf(*ins.coeffs, q.coefficients);
    if (!model->UsesGradiometer() && !model->CarriesArray())
      throw InputError(fmt::format("{}: key \"model\": '{}' compensates a scalar magnetometer; locate needs "
                                   "coefficients of a gradiometer model",
                                   q.coefficients, ins.coeffs->model));
  }
  const bool per_baseline = model && model->CarriesArray();
  ins.seed_array = ins.geometry.sensors() == 4 && ins.geometry.dimension() == 3 && !per_baseline;
  if (ins.seed_array) ins.grad = LoadArray(q.array);
  if (!ins.seed_array) {
    if (const std::vector<std::string> unseen = ins.geometry.Observability().Components(ComponentStatus::kUnobservable);
        !unseen.empty())
      throw InputError(fmt::format("{}: the {} array cannot see {} of the tensor; locating needs all of it (an array "
                                   "whose baselines span a plane or three dimensions)",
                                   q.array, ins.geometry.layout_name(), fmt::join(unseen, " ")));
  }
  if (ins.coeffs) CheckCoefficients(q, ins, model.get());
  ins.centroid_m = ins.seed_array ? ins.grad.Centroid_m() : ins.geometry.Centroid_m();
  ins.positions_m = ins.seed_array ? std::vector<Vec3>(ins.grad.positions_m().begin(), ins.grad.positions_m().end())
                                   : ins.geometry.positions_m();
  return ins;
}

// The recording's columns as locate reads and writes them.
struct Layout {
  std::vector<std::string> names;  // the recording's header
  bool has_vehicle = false, has_truth = false, has_t = false, has_attitude = false;
  bool world = false;  // positions also in the world frame (attitude and vehicle position)
  std::size_t window = 1;
  bool compensated = false;
};

// Per row of a chunk: readings (compensated with coefficients: seed eq. 17-18 applied
// to the differences), tensor, field at the centroid, attitude.
struct ChunkInputs {
  std::vector<std::vector<Vec3>> b;  // the readings, for the window fit
  std::vector<Mat3> g, rot;
  std::vector<Vec3> centroid_field, vehicle, truth;
};

void PrepareSeedArray(const Instrument& ins, const Recording& rec, ChunkInputs& in) {
  for (std::size_t s = 0; s < rec.rows; ++s) {
    std::array<Vec3, 4> four;
    for (int i = 0; i < 4; ++i) four[static_cast<std::size_t>(i)] = rec.B(s, i);
    if (ins.coeffs) {
      in.g[s] = Compensate(ins.grad.DifferenceTensor(four), ins.coeffs->coefficients, four[0], ins.grad.a());  // eq. 18
      four = CompensateReadings(four, ins.coeffs->coefficients);
    } else {
      in.g[s] = ins.grad.DifferenceTensor(four);
    }
    in.centroid_field[s] = CentroidField(four);
    in.b[s].assign(four.begin(), four.end());
  }
}

// N sensors: the differences (compensated per baseline, k_i1 B_1' + b_i1 removed) fitted
// by the symmetric traceless tensor, and the mean of the readings so corrected as the
// field at the centroid.
void PrepareArray(const Instrument& ins, const Recording& rec, ChunkInputs& in) {
  const int m = ins.geometry.sensors() - 1;
  std::vector<Vec3> bn(static_cast<std::size_t>(m + 1));
  for (std::size_t s = 0; s < rec.rows; ++s) {
    for (int i = 0; i <= m; ++i) bn[static_cast<std::size_t>(i)] = rec.B(s, i);
    Eigen::VectorXd d = ins.geometry.Differences(bn);
    if (ins.coeffs) d -= ArrayInterference(m + 1, ins.coeffs->parameters, bn[0]);
    in.g[s] = ins.geometry.FitTensorFromDifferences(d);
    Vec3 mean = Vec3::Zero();
    for (int j = 0; j < 3; ++j) mean[j] = d.segment(m * j, m).sum();
    in.centroid_field[s] = bn[0] + mean / (m + 1);
    for (int i = 1; i <= m; ++i)
      for (int j = 0; j < 3; ++j) bn[static_cast<std::size_t>(i)][j] = bn[0][j] + d[m * j + i - 1];
    in.b[s] = bn;
  }
}

ChunkInputs Prepare(const Instrument& ins, const Layout& lay, const Recording& rec, std::size_t row0) {
  const std::size_t n = rec.rows;
  ChunkInputs in;
  in.b.resize(n), in.g.resize(n), in.centroid_field.resize(n);
  if (lay.has_vehicle) in.vehicle = ReadGroup(rec, row0, lay.names, kVehicleColumns);
  if (lay.has_truth) in.truth = ReadGroup(rec, row0, lay.names, kTruthColumns);
  ins.seed_array ? PrepareSeedArray(ins, rec, in) : PrepareArray(ins, rec, in);
  if (rec.has_attitude) {
    in.rot.resize(n);
    for (std::size_t s = 0; s < n; ++s) {
      const double* at = rec.attitude.data() + 3 * s;
      in.rot[s] = BodyToNed(Attitude{at[0], at[1], at[2]});
    }
  }
  return in;
}

// Per row: position and moment in the body frame, status, and the closed form's
// condition and residual or the window fit's residual and position deviations.
struct Fixes {
  explicit Fixes(std::size_t n)
      : pos(n, Nan3()), mom(n, Nan3()), sd(n, Nan3()), status(n), cond(n, std::nan("")), resid(n, std::nan("")) {}
  static Vec3 Nan3() { return Vec3::Constant(std::nan("")); }
  std::vector<Vec3> pos, mom, sd;
  std::vector<std::string> status;
  std::vector<double> cond, resid;
};

void FixPerSample(const ChunkInputs& in, const std::vector<Vec3>& background, const LocateOptions& lo, Fixes& f) {
  for (std::size_t s = 0; s < f.pos.size(); ++s) {
    const PointFix fix = LocateEuler(in.g[s], in.centroid_field[s] - background[s], lo);
    f.pos[s] = fix.position_m, f.mom[s] = fix.moment_Am2, f.status[s] = ToString(fix.status);
    f.cond[s] = fix.condition, f.resid[s] = fix.euler_residual;
  }
}

void FixWindows(const Instrument& ins, const ChunkInputs& in, const std::vector<Vec3>& background, std::size_t w,
                const LocateOptions& lo, const DipoleFitOptions& fo, Fixes& f) {
  const std::size_t n = f.pos.size();
  for (std::size_t first = 0; first < n; first += w) {
    const std::size_t last = std::min(n, first + w);
    std::vector<DipoleFitSample> win;
    for (std::size_t s = first; s < last; ++s) {
      DipoleFitSample x;
      x.b_nT = in.b[s];
      x.background_nT = background[s];
      if (!in.rot.empty()) {
        x.body_to_frame = in.rot[s];
        x.origin_m = (in.vehicle.empty() ? Vec3::Zero() : in.vehicle[s]) + in.rot[s] * ins.centroid_m;
      }
      win.push_back(x);
    }
    Vec3 p0, m0;
    if (!ClosedFormStart(win, ins.positions_m, lo, &p0, &m0)) {
      for (std::size_t s = first; s < last; ++s) f.status[s] = ToString(LocateStatus::kNoSignal);
      continue;
    }
    const DipoleFitResult r = FitDipole(win, ins.positions_m, p0, m0, fo);
    for (std::size_t s = first; s < last; ++s) {
      const DipoleFitSample& x = win[s - first];
      const Mat3 rt = x.body_to_frame.transpose();
      f.pos[s] = rt * (r.position_m - x.origin_m);
      f.mom[s] = rt * r.moment_Am2;
      const Mat3 cov = rt * r.covariance.topLeftCorner<3, 3>() * x.body_to_frame;
      f.sd[s] = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
      f.resid[s] = r.residual_rms_nT;
      f.status[s] = r.converged ? (f.pos[s].norm() <= lo.max_range_m ? "ok" : ToString(LocateStatus::kOutOfRange))
                                : "not_converged";
      if (f.status[s] != "ok") f.pos[s] = f.mom[s] = Fixes::Nan3();
    }
  }
}

std::vector<std::string> OutputColumns(const Layout& lay) {
  std::vector<std::string> cols = {"row"};
  if (lay.has_t) cols.push_back("t");
  for (const char* k : {"target_x_m", "target_y_m", "target_z_m", "target_mx_Am2", "target_my_Am2", "target_mz_Am2",
                        "locate_status"})
    cols.emplace_back(k);
  if (lay.world)
    for (const char* k : {"target_n_m", "target_e_m", "target_d_m"}) cols.emplace_back(k);
  if (lay.has_truth) cols.emplace_back("target_error_m");
  if (lay.window == 1) {
    cols.emplace_back("condition");
    cols.emplace_back("euler_residual");
  } else {
    for (const char* k : {"window", "fit_residual_rms_nT", "target_sd_x_m", "target_sd_y_m", "target_sd_z_m"})
      cols.emplace_back(k);
  }
  for (const char* k : {"lambda1_nT_m", "lambda2_nT_m", "lambda3_nT_m", "i1_nT2_m2", "i2_nT3_m3", "nss_nT_m"})
    cols.emplace_back(k);
  for (const char* s : kTensorSuffix) cols.push_back(std::string(lay.compensated ? "g" : "gm_") + s);
  return cols;
}

// One chunk's output lines, the position errors of its located rows and the sum of
// |B_1|^2 (the field level's warning).
struct Part {
  fmt::memory_buffer text;
  std::size_t located = 0;
  std::vector<double> errors;
  double b1_squares_nT2 = 0;
  void Clear() { text.clear(), errors.clear(), located = 0, b1_squares_nT2 = 0; }
};

void FormatRows(const Layout& lay, const Vec3& centroid_m, const Recording& rec, std::size_t row0,
                const ChunkInputs& in, const Fixes& f, Part& part) {
  auto it = fmt::appender(part.text);
  const std::size_t w = lay.window;
  for (std::size_t s = 0; s < rec.rows; ++s) {
    const std::size_t row = row0 + s;
    fmt::format_to(it, "{}", row + 1);
    if (rec.has_t) fmt::format_to(it, ",{}", rec.t_s[s]);
    fmt::format_to(it, ",{},{},{},{},{},{},{}", f.pos[s][0], f.pos[s][1], f.pos[s][2], f.mom[s][0], f.mom[s][1],
                   f.mom[s][2], f.status[s]);
    const bool ok = f.pos[s].allFinite();
    part.located += ok ? 1 : 0;
    if (lay.world) {
      const Vec3 p = in.vehicle[s] + in.rot[s] * (centroid_m + f.pos[s]);
      fmt::format_to(it, ",{},{},{}", p[0], p[1], p[2]);
    }
    if (lay.has_truth) {
      const double e = (f.pos[s] - in.truth[s]).norm();
      if (ok) part.errors.push_back(e);
      fmt::format_to(it, ",{}", e);
    }
    if (w == 1) fmt::format_to(it, ",{},{}", f.cond[s], f.resid[s]);
    else fmt::format_to(it, ",{},{},{},{},{}", row / w + 1, f.resid[s], f.sd[s][0], f.sd[s][1], f.sd[s][2]);
    const TensorInvariants inv = ComputeInvariants(in.g[s]);
    fmt::format_to(it, ",{},{},{},{},{},{}", inv.eigenvalues_nT_m[0], inv.eigenvalues_nT_m[1],
                   inv.eigenvalues_nT_m[2], inv.i1, inv.i2, inv.nss_nT_m);
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) fmt::format_to(it, ",{}", in.g[s](r, col));
    fmt::format_to(it, "\n");
  }
}

using ChunkConsumer = std::function<void(std::size_t chunk, std::size_t row0, const Recording& rows)>;
using Pass = std::function<std::size_t(const ChunkConsumer&)>;

// The recording's mean field at the centroid (NED with attitudes, else body), summed
// per chunk and added in chunk order: the background when none is given
// (model/localisation.hpp, BodyBackground).
Vec3 MeanField(const Pass& pass, const Instrument& ins, const Layout& lay) {
  std::mutex mu;
  std::map<std::size_t, Vec3> sums;
  const std::size_t n = pass([&](std::size_t chunk, std::size_t row0, const Recording& rows) {
    const ChunkInputs in = Prepare(ins, lay, rows, row0);
    Vec3 sum = Vec3::Zero();
    for (std::size_t s = 0; s < rows.rows; ++s)
      sum += BackgroundTerm(in.centroid_field[s], in.rot.empty() ? nullptr : &in.rot[s]);
    const std::lock_guard<std::mutex> lock(mu);
    sums.emplace(chunk, sum);
  });
  Vec3 total = Vec3::Zero();
  for (const auto& [chunk, v] : sums) total += v;
  return total / static_cast<double>(n);
}

// The recording's header against what locate reads and writes.
Layout LayoutOf(const Recording& head, const LocateRequest& q, bool background_given) {
  Layout lay;
  lay.names = SplitFields(head.header_line);
  lay.has_vehicle = HasGroup(head, lay.names, kVehicleColumns, "vehicle position");
  lay.has_truth = HasGroup(head, lay.names, kTruthColumns, "true target position");
  lay.has_t = head.has_t, lay.has_attitude = head.has_attitude;
  lay.world = head.has_attitude && lay.has_vehicle;
  lay.window = static_cast<std::size_t>(q.window);
  lay.compensated = !q.coefficients.empty();
  if (background_given && !head.has_attitude)
    throw InputError(fmt::format("{}: --background needs the attitude columns roll, pitch, yaw to rotate the "
                                 "earth field into the body frame; missing roll, pitch, yaw",
                                 head.source));
  for (const char* added : {"target_x_m", "locate_status"})
    if (std::find(lay.names.begin(), lay.names.end(), added) != lay.names.end())
      throw InputError(fmt::format("{}: already has a column '{}', which locate writes", head.source, added));
  return lay;
}

// One chunk located: its backgrounds, fixes and output lines.
void LocateChunk(const LocateRequest& q, const DipoleFitOptions& fo, const Instrument& ins, const Layout& lay,
                 const Vec3& background_ned, const Recording& rows, std::size_t row0, Part& part) {
  const ChunkInputs in = Prepare(ins, lay, rows, row0);
  std::vector<Vec3> background(rows.rows);
  for (std::size_t s = 0; s < rows.rows; ++s) {
    background[s] = BodyBackground(background_ned, in.rot.empty() ? nullptr : &in.rot[s]);
    part.b1_squares_nT2 += rows.B(s, 0).squaredNorm();
  }
  Fixes fixes(rows.rows);
  if (lay.window == 1) FixPerSample(in, background, q.options, fixes);
  else FixWindows(ins, in, background, lay.window, q.options, fo, fixes);
  FormatRows(lay, ins.centroid_m, rows, row0, in, fixes, part);
}

// The output's comment line (what was located how) and its header.
std::string OutputHead(const Recording& head, const Layout& lay, bool background_given) {
  const std::size_t w = lay.window;
  return fmt::format("# gradcomp locate {} ({}, {}, background: {})\n{}\n", head.source,
                     lay.compensated ? "compensated tensor" : "uncompensated tensor",
                     w == 1 ? std::string("closed form per sample") : fmt::format("fit over windows of {}", w),
                     background_given
                         ? "given"
                         : (head.has_attitude ? "recording mean (world frame)" : "recording mean (body frame)"),
                     fmt::join(OutputColumns(lay), ","));
}

}  // namespace

LocateReport Locate(const LocateRequest& q, Reporter& reporter) {
  const DipoleFitOptions fo = CheckOptions(q);
  const Instrument ins = ResolveInstrument(q);
  std::optional<Vec3> given_ned;
  if (!q.background.empty()) given_ned = LoadBackgroundNed(q.background);
  ReadOptions ro;
  ro.keep_lines = true;  // the header's names; the rows' text only when needed (below)
  ro.min_sensors = ins.geometry.sensors();
  ro.skip_bad_rows = q.recording.skip_bad_rows;
  const std::size_t w = static_cast<std::size_t>(q.window);
  // Chunks of whole windows (windows start at row 0), about kDefaultChunkRows rows.
  const std::size_t chunk_rows = w * std::max<std::size_t>(1, (kDefaultChunkRows + w - 1) / w);
  // A recording under gradcomp's names is read chunk by chunk on every core, twice when
  // the background is the recording's own mean (its first pass sums it); a flight file
  // through a mapping, and skipped bad rows, read it whole (then in the same chunks).
  const bool streaming = !q.recording.in_memory && q.recording.map.empty() && !q.recording.skip_bad_rows &&
                         IsStreamableRecording(q.recording.path);
  OpenedRecording recording(q.recording, ro, streaming, reporter);
  // (A copy of the stream's header: the stream of each pass is a new one.)
  const Recording header = streaming ? recording.header() : Recording();
  const Recording& head = streaming ? header : *recording.whole;
  const Layout lay = LayoutOf(head, q, given_ned.has_value());
  // The rows' text is read only for the vehicle and truth columns (ReadGroup): without
  // them a stream opens again without it (an HDF5 recording's text would be made from
  // its values).
  if (streaming && !lay.has_vehicle && !lay.has_truth) {
    ro.keep_lines = false;
    recording.stream.reset();
  }
  const Pass pass = [&](const ChunkConsumer& consume) -> std::size_t {
    if (!streaming) {
      const Recording& whole = *recording.whole;
      for (std::size_t k = 0; k * chunk_rows < whole.rows; ++k)
        consume(k, k * chunk_rows, whole.Slice(k * chunk_rows, std::min(chunk_rows, whole.rows - k * chunk_rows)));
      return whole.rows;
    }
    if (!recording.stream) recording.stream.emplace(q.recording.path, ro);
    StreamOptions so;
    so.chunk_rows = chunk_rows;
    const std::size_t n = recording.stream->ForEachChunk(so, consume);
    recording.stream.reset();
    return n;
  };
  const Vec3 background_ned = given_ned ? *given_ned : MeanField(pass, ins, lay);
  // Written in row order as the chunks are done; committed after the last row.
  AtomicOutputFile file(q.out);
  const std::string tensor = lay.compensated ? "compensated tensor" : "uncompensated tensor";
  file.Write(OutputHead(head, lay, given_ned.has_value()));
  LocateReport report;
  std::vector<double> errors;  // of the located rows, for the median: 8 bytes each
  double b1_squares_nT2 = 0;
  OrderedParts<Part> parts([&](const Part& part) {
    file.Write(std::string_view(part.text.data(), part.text.size()));
    report.located += part.located;
    errors.insert(errors.end(), part.errors.begin(), part.errors.end());
    b1_squares_nT2 += part.b1_squares_nT2;
  });
  report.rows = pass([&](std::size_t chunk, std::size_t row0, const Recording& rows) {
    std::unique_ptr<Part> part = parts.Take();
    part->Clear();
    LocateChunk(q, fo, ins, lay, background_ned, rows, row0, *part);
    parts.Done(chunk, std::move(part));
  });
  RecordingFieldLevels levels;
  levels.sensor1_rms_nT = report.rows > 0 ? std::sqrt(b1_squares_nT2 / static_cast<double>(report.rows)) : 0.0;
  levels.f_rms_nT = std::nan("");
  WarnFieldUnits(levels, q.recording.Name(), reporter);
  file.Commit();
  report.lines.push_back(fmt::format("wrote {}: {} samples, {} located ({})", q.out, report.rows, report.located, tensor));
  if (lay.has_truth)
    report.lines.push_back(fmt::format("median position error {:.4g} m over the located samples", Median(errors)));
  return report;
}

}  // namespace gradcomp
