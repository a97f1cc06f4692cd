// gradcomp arrays: what an N-sensor array sees (issue 19). Per layout preset, or for one
// array (--layout or --array FILE): the tensor components it measures, infers and cannot
// see (model/array_geometry.hpp), the rank of the constraint and reference modes of the
// per-baseline coefficients out of their 12 (N - 1) unknowns over a rich seeded
// excitation (estimators/array_identifiability.hpp), and the fused tensor's noise. With
// --experiment STUDY.toml --out DIR: the arrays study (experiments/run/array_study.hpp).
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <memory>
#include <optional>

#include "estimators/array_identifiability.hpp"
#include "experiments/cli/commands.hpp"
#include "experiments/config/array_study_config.hpp"
#include "experiments/results/output_guard.hpp"
#include "experiments/run/array_study.hpp"
#include "experiments/config/toml_reader.hpp"
#include "model/io/atomic_file.hpp"

namespace gradcomp::cli {

namespace {

struct ArraysArgs {
  std::string layout, array, axis = "x";
  std::optional<double> baseline_m;
  std::optional<int> sensors;
  bool centre = false;
  double sigma_nT = 1.0;
  long long samples = 40;
  std::uint64_t seed = 19;
  std::string experiment, out, recordings;  // the arrays study
};

int AxisIndex(const std::string& s, const std::string& where) {
  if (const std::optional<int> axis = ArrayAxisFromString(s)) return *axis;
  throw InputError(fmt::format("{}: expected x, y or z, got '{}'", where, s));
}

std::vector<ArrayOptions> DefaultPresets(double d) {
  std::vector<ArrayOptions> out;
  for (const auto& info : ArrayLayouts()) {
    if (info.layout == ArrayLayout::kPositions) continue;
    ArrayOptions o;
    o.layout = info.layout;
    o.baseline_m = d;
    out.push_back(o);
    if (info.layout == ArrayLayout::kCross) {
      o.centre = true;
      out.push_back(o);
    }
  }
  return out;
}

// sqrt of the mean variance over the components with status in `seen`.
double RmsOver(const Eigen::Matrix<double, 9, 9>& cov, const TensorObservability& o, bool measured_only) {
  double sum = 0;
  int n = 0;
  for (int i = 0; i < 9; ++i) {
    const ComponentStatus s = o.status[static_cast<std::size_t>(i)];
    if (s == ComponentStatus::kUnobservable || (measured_only && s != ComponentStatus::kMeasured)) continue;
    sum += cov(i, i), ++n;
  }
  return n > 0 ? std::sqrt(sum / n) : std::nan("");
}

void Print(const ArrayGeometry& g, const std::vector<Vec3>& b1, double sigma) {
  const char* span = g.dimension() == 3 ? "a volume" : g.dimension() == 2 ? "a plane" : "a line";
  fmt::print("{}: {} sensors, baselines span {} (condition {:.3g})\n", g.layout_name(), g.sensors(), span,
             g.Condition());
  fmt::print("  tensor      {}\n", g.Observability().Describe());
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const ArrayModeAnalysis a = AnalyzeArrayMode(g, mode, b1, sigma);
    if (mode == Mode::kConstraint)
      fmt::print("  constraint  rank {} of {} ({} equations per sample: {} redundancy, {} symmetry and trace)\n",
                 a.rank, a.unknowns, a.equations_per_sample, a.redundancy_equations, a.symmetry_trace_equations);
    else
      fmt::print("  reference   rank {} of {} ({} equations per sample)\n", a.rank, a.unknowns,
                 a.equations_per_sample);
  }
  const double s2 = sigma * sigma;
  fmt::print("  noise       {:g} nT per sensor axis: difference algorithm {:.3g} nT/m (rms over the measured "
             "components), fitted symmetric traceless tensor {:.3g} nT/m (rms over those it sees)\n",
             sigma, RmsOver(g.DifferenceTensorCovariance() * s2, g.Observability(), true),
             RmsOver(g.FitTensorCovariance() * s2, g.Observability(), false));
}

// --experiment FILE --out DIR: the study; the options of the single analysis do not apply.
int RunStudy(const ArraysArgs& a, const CLI::App& sub) {
  if (a.experiment.empty()) throw InputError("--out and --recordings go with --experiment FILE");
  if (a.out.empty()) throw InputError("--experiment: --out DIR is required (where the study's tables go)");
  for (const char* opt : {"--layout", "--array", "--baseline-m", "--sensors", "--centre", "--axis", "--sigma",
                          "--samples", "--seed"})
    if (sub.count(opt) > 0)
      throw InputError(fmt::format("{}: not with --experiment (the study file gives the arrays, noise and seed)", opt));
  const ArrayStudyConfig cfg = LoadArrayStudy(a.experiment);
  for (const char* f : kArrayStudyFiles)
    RefuseOverwrite({"--out", (std::filesystem::path(a.out) / f).string()}, {{"the study file", a.experiment}});
  for (const std::string& w : cfg.warnings) fmt::print(stderr, "warning: {}\n", w);
  PrepareOutputDirectory(a.out);  // before the study, not after it
  const ArrayStudyResult result =
      RunArrayStudy(cfg, [](const std::string& line) { fmt::print(stderr, "{}\n", line); }, a.recordings);
  WriteArrayStudy(cfg, result, a.out);
  fmt::print("{}\nWrote {}/summary.csv, geometries.csv and arrays.md\n", ArrayStudyTable(cfg, result), a.out);
  return 0;
}

}  // namespace

Runner AddArrays(CLI::App& app) {
  auto a = std::make_shared<ArraysArgs>();
  CLI::App* sub = app.add_subcommand(
      "arrays", "What an array of 2 to 16 sensors sees: tensor components measured, inferred and unobservable, the "
                "rank of each mode of the per-baseline coefficients, the fused tensor's noise (every layout preset, "
                "or one array); or, with --experiment, an arrays study calibrating each array");
  sub->add_option("--layout", a->layout, "One layout preset: trirectangular, cross, cube, axial or line");
  sub->add_option("--array", a->array,
                  "TOML file with an [array] table: positions_m = [[x, y, z], ...] (2 to 16 sensors, sensor 1 the "
                  "reference; dimension = 1|2|3 optional) or layout = NAME with baseline_m, sensors, centre, axis");
  sub->add_option("--baseline-m", a->baseline_m, "Edge, arm span or spacing of the presets in m (default 1)");
  sub->add_option("--sensors", a->sensors, "--layout line: number of sensors (2 to 16, default 3)");
  sub->add_flag("--centre", a->centre, "--layout cross: a fifth sensor at the centre (then sensor 1)");
  sub->add_option("--axis", a->axis, "--layout axial or line: x, y or z")->capture_default_str();
  sub->add_option("--sigma", a->sigma_nT, "Sensor noise sigma in nT per axis")->capture_default_str();
  sub->add_option("--samples", a->samples, "Random attitudes of the excitation the ranks are computed over")
      ->capture_default_str();
  sub->add_option("--seed", a->seed, "Seed of the excitation")->capture_default_str();
  sub->add_option("--experiment", a->experiment,
                  "Run an arrays study (experiments/arrays.toml): one vehicle and target seen by each [[geometry]], "
                  "the per-baseline coefficients calibrated per mode, noise level and estimator; needs --out");
  sub->add_option("--out", a->out, "--experiment: directory for summary.csv, geometries.csv and arrays.md");
  sub->add_option("--recordings", a->recordings,
                  "--experiment: also write each array's calibration recording per noise level there "
                  "(GEOMETRY_NOISEnT.h5, b1x..bNz: N-sensor HDF5 recordings)");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    if (!a->experiment.empty() || !a->out.empty() || !a->recordings.empty()) return RunStudy(*a, *sub);
    if (!a->layout.empty() && !a->array.empty()) throw InputError("--layout and --array: give at most one");
    if (!(a->sigma_nT >= 0) || !std::isfinite(a->sigma_nT)) throw InputError("--sigma: expected a non-negative number of nT");
    if (a->samples < 4 || a->samples > 100000)
      throw InputError(fmt::format("--samples: expected 4 to 100000 attitudes, got {}", a->samples));
    if (a->layout.empty() && (a->sensors || a->centre || a->axis != "x"))
      throw InputError("--sensors, --centre and --axis go with --layout");
    if (!a->array.empty() && a->baseline_m) throw InputError("--baseline-m: the array file gives the geometry");
    std::vector<ArrayGeometry> arrays;
    if (!a->array.empty()) {
      const ArrayOptions o = ReadArrayFile(a->array);
      try {
        arrays.push_back(ArrayGeometry::Build(o));
      } catch (const InputError& e) {
        throw InputError(fmt::format("{}: {}", a->array, e.what()));
      }
    } else if (!a->layout.empty()) {
      ArrayOptions o;
      o.layout = ArrayLayoutFromString(a->layout);
      o.baseline_m = a->baseline_m.value_or(1.0);
      o.sensors = a->sensors.value_or(0);
      o.centre = a->centre;
      o.axis = AxisIndex(a->axis, "--axis");
      if (o.axis != 0 && o.layout != ArrayLayout::kAxial && o.layout != ArrayLayout::kLine)
        throw InputError(fmt::format("--axis: for --layout axial or line, not {}", a->layout));
      arrays.push_back(ArrayGeometry::Build(o));
    } else {
      for (const ArrayOptions& o : DefaultPresets(a->baseline_m.value_or(1.0))) arrays.push_back(ArrayGeometry::Build(o));
    }
    const std::vector<Vec3> b1 = RandomAttitudeExcitation(static_cast<std::size_t>(a->samples), a->seed);
    fmt::print("Ranks over {} random attitudes (seed {}) in a 50000 nT field; unknowns 12 (N - 1): k_i1, b_i1 "
               "for i = 2 ... N\n\n",
               a->samples, a->seed);
    for (std::size_t i = 0; i < arrays.size(); ++i) {
      if (i > 0) fmt::print("\n");
      Print(arrays[i], b1, a->sigma_nT);
    }
    return 0;
  };
}

}  // namespace gradcomp::cli
