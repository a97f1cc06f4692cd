// calibrate, compensate and analyze in Python: the same library calls, checks and
// outputs as `gradcomp calibrate`, `compensate` and `analyze` (experiments/cli/), on a
// recording in memory. Long computations run with the GIL released.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <Python.h>
#include <cmath>
#include <map>

#include "estimators/calibration_model.hpp"
#include "estimators/lls.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/registry.hpp"
#include "estimators/uncertainty.hpp"
#include "experiments/config/config.hpp"
#include "experiments/run/analysis.hpp"
#include "python/bindings.hpp"

namespace gradcomp::python {

namespace {

// Fewest samples that give the 4x4 Gram matrix full rank (both modes), as the CLI.
constexpr long long kMinSamples = 4;

// Raises a pending KeyboardInterrupt (Ctrl-C while the GIL was released) now.
void CheckSignals() {
  if (PyErr_CheckSignals() != 0) throw py::error_already_set();
}

CalibrationData Calibrate(const RecordingData& data, const py::object& array, const std::string& mode_name,
                          const std::string& estimator, const std::string& model_name,
                          std::optional<std::string> bounds_arg, const std::map<std::string, std::string>& settings,
                          long long first, std::optional<long long> samples, const py::object& seed_arg,
                          std::optional<long long> max_iterations, std::optional<long long> max_evaluations,
                          std::optional<double> time_budget_s, std::optional<double> sigma) {
  // The order of the checks of experiments/cli/calibrate.cpp, so that the first error
  // is the command line's. mode_name empty: not given (a model with rows of its own).
  const CalibrationModel& named = ModelByName(model_name);
  // settings: the model's own keys configure the model, the rest go to the estimator.
  Settings all, model_settings, estimator_settings;
  for (const auto& [k, v] : settings) all.Set(k, v);
  named.SplitSettings(all, &model_settings, &estimator_settings);
  const std::shared_ptr<const CalibrationModel> configured = named.Configure(model_settings);
  const CalibrationModel& model = *configured;
  const bool gradiometer = model.UsesGradiometer();
  if (gradiometer && mode_name.empty())
    throw InputError(fmt::format("mode=: required for model '{}' (it reads the gradiometer's four sensors)",
                                 model.Name()));
  if (model.CarriesArray() && (!mode_name.empty() || !array.is_none()))
    throw InputError(fmt::format("{}: model '{}' takes its array and mode as settings: settings={{\"layout\": NAME "
                                 "(with baseline_m, centre, axis, sensors), \"mode\": \"constraint\"|\"reference\"}}",
                                 !mode_name.empty() ? "mode=" : "array=", model.Name()));
  const Mode mode = mode_name.empty() ? Mode::kReference : ModeFromString(mode_name);
  const std::string bounds = bounds_arg.value_or("none");
  if (model.Name() != "coefficients") model.BoundsPreset(bounds);  // InputError for an unsupported preset
  const BoundsChoice bounds_choice = BoundsChoiceFromString(bounds);
  auto est = DefaultRegistry().Create(estimator);
  const Gradiometer grad = gradiometer ? ArrayArgument(array, data) : Gradiometer::Trirectangular(1.0);
  const Recording& rec = data.rec;
  if (first < 0 || static_cast<std::size_t>(first) >= rec.rows)
    throw InputError(fmt::format("first={}: expected a row index from 0 to {}", first, rec.rows - 1));
  const long long available = static_cast<long long>(rec.rows) - first;
  const long long count = samples.value_or(available);
  if (count < 1 || count > available)
    throw InputError(fmt::format("samples={}: expected 1 to {} rows", count, available));
  if (count < kMinSamples)
    throw InputError(fmt::format("{}: {} sample(s) given; {} mode needs at least {} samples (4 unknowns per "
                                 "coefficient group: phi = [B1', 1])",
                                 rec.source, count, ToString(mode), kMinSamples));
  if (rec.sensors < model.SensorsNeeded())
    throw InputError(fmt::format("{}: has {} vector sensor(s); model '{}' reads {}{}", rec.source, rec.sensors,
                                 model.Name(), model.SensorsNeeded(),
                                 model.SensorsNeeded() > 4
                                     ? fmt::format(" (read it with read_recording(path, min_sensors={}))",
                                                   model.SensorsNeeded())
                                     : std::string()));
  EstimatorOptions opt;
  opt.bounds = BoundsOf(bounds_choice);
  opt.settings = estimator_settings;
  if (const auto seed = SeedArgument(seed_arg, "seed")) opt.seed = *seed;
  if (max_iterations) opt.max_iterations = *max_iterations;
  if (max_evaluations) opt.max_evaluations = *max_evaluations;
  if (time_budget_s) opt.time_budget_s = *time_budget_s;
  est->CheckOptions(opt);  // every setting typed and checked before solving
  if (sigma && !(*sigma >= 0)) throw InputError("sigma_nT: expected a non-negative number of nT");

  CalibrationData out;
  CoefficientsFile& c = out.file;
  for (const auto& p : model.Parameters()) out.parameter_names.push_back(p.name);
  if (gradiometer) c.positions_m = grad.positions_m();
  c.model = model.Name();
  c.model_settings = model.SettingValues();
  if (gradiometer) c.mode = ToString(mode);
  c.estimator = estimator;
  c.bounds = BoundsUsed(est->Info(), model.Name() == "coefficients" ? ToString(bounds_choice) : bounds);
  c.source = rec.source;
  c.first = first;
  c.samples = count;
  EstimatorSummary sum;
  {
    py::gil_scoped_release unlocked;  // the solve: no Python object is touched here
    if (model.Name() == "coefficients") {
      const CalibrationProblem problem(rec, grad, mode, static_cast<std::size_t>(first),
                                       static_cast<std::size_t>(count));
      sum = est->Solve(problem, opt);
      c.rank = SolveLeastSquaresMinNorm(problem).rank;
      // Uncertainty of the identifiable combinations for white sensor noise.
      c.sigma_nT = sigma ? *sigma : EstimateSigma(problem, sum.theta, c.rank);
      c.sigma_source = sigma ? "given (sigma_nT)" : "estimated from the residuals of these coefficients";
      if (std::isfinite(c.sigma_nT)) {
        c.has_uncertainty = true;
        c.covariance = CramerRaoBound(problem, c.sigma_nT).covariance_theta;
      }
      out.usable = sum.IsUsable();
    } else {
      // experiments/cli/calibrate_model.cpp: the model's problem and its rank at the estimate.
      const ModelProblem problem(model, rec, grad, mode, static_cast<std::size_t>(first),
                                 static_cast<std::size_t>(count));
      opt.parameter_bounds = model.BoundsPreset(bounds);
      sum = est->Solve(problem, opt);
      out.usable = sum.status != SolveStatus::kFailed && sum.status != SolveStatus::kNumericalFailure;
      if (out.usable) c.rank = AnalyzeModelIdentifiability(problem, problem.ToInternal(sum.parameters)).rank;
      c.parameters = sum.parameters;
    }
  }
  CheckSignals();
  c.coefficients = Coefficients::FromTheta(sum.theta);
  c.status = ToString(sum.status);
  c.message = sum.message;
  c.objective = sum.objective;
  c.iterations = sum.iterations;
  c.evaluations = sum.evaluations;
  c.solve_time_s = sum.solve_time_s;
  out.brief = sum.BriefReport();
  return out;
}

CalibrationData FromFile(const CoefficientsFile& f) {
  CalibrationData d;
  d.file = f;
  d.usable = true;  // calibrate writes usable estimates only
  const std::shared_ptr<const CalibrationModel> model = ModelOf(f);  // alive through the loop
  for (const auto& p : model->Parameters()) d.parameter_names.push_back(p.name);
  return d;
}

// G^ and G_m of every row (experiments/cli/compensate.cpp, seed eq. 18), (rows, 3, 3) each.
py::tuple Compensate(const RecordingData& data, const CalibrationData& cal) {
  const CoefficientsFile& c = cal.file;
  const Recording& rec = data.rec;
  const std::shared_ptr<const CalibrationModel> configured = ModelOf(c);
  if (configured->CarriesArray()) {
    // The fitted tensor of the compensated and of the measured differences (the model's
    // CompensationColumns: gxx..gzz, then gm_xx..gm_zz).
    const AppendedColumns cols = configured->CompensationColumns(c.parameters, rec);
    std::vector<double> g(9 * rec.rows), gm(9 * rec.rows);
    for (std::size_t s = 0; s < rec.rows; ++s)
      for (std::size_t k = 0; k < 9; ++k) g[9 * s + k] = cols.values[18 * s + k], gm[9 * s + k] = cols.values[18 * s + 9 + k];
    const auto rows = static_cast<py::ssize_t>(rec.rows);
    return py::make_tuple(Owned(std::move(g), {rows, 3, 3}), Owned(std::move(gm), {rows, 3, 3}));
  }
  Gradiometer grad = Gradiometer::FromPositions(c.positions_m);
  if (rec.sensors < 4)
    throw InputError(fmt::format("{}: has {} vector sensor(s); compensate needs all four", rec.source, rec.sensors));
  const CalibrationModel& model = *configured;
  std::vector<double> g(9 * rec.rows), gm(9 * rec.rows);
  {
    py::gil_scoped_release unlocked;
    // Models with eddy terms need dB1'/dt from the recording's t (bad input without).
    const std::vector<Vec3> rate = model.NeedsRate() ? ReferenceRate(rec) : std::vector<Vec3>();
    for (std::size_t s = 0; s < rec.rows; ++s) {
      std::array<Vec3, 4> b;
      for (int i = 0; i < 4; ++i) b[static_cast<std::size_t>(i)] = rec.B(s, i);
      const Mat3 m = grad.DifferenceTensor(b);
      const Mat3 comp = c.model == "coefficients"
                            ? gradcomp::Compensate(m, c.coefficients, b[0], grad.a())  // seed eq. 18
                            : model.Compensate(c.parameters, m, b[0], rate.empty() ? Vec3::Zero() : rate[s], grad.a());
      for (int r = 0; r < 3; ++r)
        for (int col = 0; col < 3; ++col) {
          g[9 * s + static_cast<std::size_t>(3 * r + col)] = comp(r, col);
          gm[9 * s + static_cast<std::size_t>(3 * r + col)] = m(r, col);
        }
    }
  }
  const auto rows = static_cast<py::ssize_t>(rec.rows);
  return py::make_tuple(Owned(std::move(g), {rows, 3, 3}), Owned(std::move(gm), {rows, 3, 3}));
}

std::string AnalyzeJson(const RecordingData& data, const py::object& array, const std::string& mode_name,
                        std::optional<double> sigma, std::optional<double> rank_tol) {
  // experiments/cli/analyze.cpp
  const Mode mode = ModeFromString(mode_name);
  if (sigma && !(*sigma >= 0)) throw InputError("sigma_nT: expected a non-negative number of nT");
  const double tol = rank_tol.value_or(1e-7);
  if (!(tol > 0 && tol < 1)) throw InputError("rank_tol: expected a number in (0, 1)");
  const Gradiometer grad = ArrayArgument(array, data);
  std::string json;
  {
    py::gil_scoped_release unlocked;
    json = ToJson(Analyze(data.rec, grad, mode, sigma, tol));
  }
  return json;
}

py::list EstimatorList() {
  py::list out;
  for (const auto& e : DefaultRegistry().List()) {
    py::dict d;
    d["name"] = e.name;
    d["description"] = e.description;
    d["bounds"] = !e.uses_bounds ? "ignored" : e.needs_box ? "box*" : "used";
    d["stochastic"] = e.stochastic;
    d["accuracy"] = ToString(e.accuracy);
    out.append(d);
  }
  return out;
}

py::list ModelList() {
  py::list out;
  for (const CalibrationModel* m : Models()) {
    py::dict d;
    d["name"] = m->Name();
    d["description"] = m->Description();
    d["dimension"] = m->Dimension();
    d["affine"] = m->Affine();
    py::list modes;
    for (Mode mode : {Mode::kConstraint, Mode::kReference, Mode::kScalar, Mode::kIntegrated})
      if (m->Supports(mode)) modes.append(ToString(mode));
    d["modes"] = modes;
    py::list params;
    for (const auto& p : m->Parameters()) {
      py::dict q;
      q["name"] = p.name;
      q["unit"] = p.unit;
      q["scale"] = p.scale;
      q["box_lower"] = p.box_lower;
      q["box_upper"] = p.box_upper;
      params.append(q);
    }
    d["parameters"] = params;
    out.append(d);
  }
  return out;
}

}  // namespace

void BindCalibration(py::module_& m) {
  py::class_<CalibrationData>(
      m, "Calibration",
      "A calibration from gradcomp.calibrate or gradcomp.read_coefficients: the coefficients k (3, 9) and b "
      "(3, 3, nT), the estimator's summary, rank and covariance: what the coefficients JSON holds.")
      .def_property_readonly("k", [](const CalibrationData& d) { return Matrix(d.file.coefficients.k); })
      .def_property_readonly("b", [](const CalibrationData& d) { return Matrix(d.file.coefficients.b_nT); })
      .def_property_readonly("theta",
                             [](const CalibrationData& d) {
                               const Theta t = d.file.coefficients.ToTheta();
                               return Owned(std::vector<double>(t.data(), t.data() + kNumTheta), {kNumTheta});
                             })
      .def_property_readonly("parameters",
                             [](const CalibrationData& d) {
                               const Eigen::VectorXd p = d.file.model == "coefficients"
                                                             ? Eigen::VectorXd(d.file.coefficients.ToTheta())
                                                             : d.file.parameters;
                               return Owned(std::vector<double>(p.data(), p.data() + p.size()),
                                            {static_cast<py::ssize_t>(p.size())});
                             })
      .def_property_readonly("parameter_names", [](const CalibrationData& d) { return d.parameter_names; })
      .def_property_readonly("model", [](const CalibrationData& d) { return d.file.model; })
      .def_property_readonly("mode", [](const CalibrationData& d) { return d.file.mode; })
      .def_property_readonly("estimator", [](const CalibrationData& d) { return d.file.estimator; })
      .def_property_readonly("bounds", [](const CalibrationData& d) { return d.file.bounds; })
      .def_property_readonly("source", [](const CalibrationData& d) { return d.file.source; })
      .def_property_readonly("samples", [](const CalibrationData& d) { return d.file.samples; })
      .def_property_readonly("status", [](const CalibrationData& d) { return d.file.status; })
      .def_property_readonly("message", [](const CalibrationData& d) { return d.file.message; })
      .def_property_readonly("objective", [](const CalibrationData& d) { return d.file.objective; })
      .def_property_readonly("iterations", [](const CalibrationData& d) { return d.file.iterations; })
      .def_property_readonly("evaluations", [](const CalibrationData& d) { return d.file.evaluations; })
      .def_property_readonly("solve_time_s", [](const CalibrationData& d) { return d.file.solve_time_s; })
      .def_property_readonly("rank", [](const CalibrationData& d) { return d.file.rank; })
      .def_property_readonly("usable", [](const CalibrationData& d) { return d.usable; })
      .def_property_readonly("report", [](const CalibrationData& d) { return d.brief; })
      .def_property_readonly("sigma_nT",
                             [](const CalibrationData& d) -> py::object {
                               if (!d.file.has_uncertainty) return py::none();
                               return py::float_(d.file.sigma_nT);
                             })
      .def_property_readonly("covariance",
                             [](const CalibrationData& d) -> py::object {
                               if (!d.file.has_uncertainty) return py::none();
                               return Matrix(d.file.covariance);
                             })
      .def_property_readonly("positions_m",
                             [](const CalibrationData& d) {
                               std::vector<double> v;
                               for (const Vec3& p : d.file.positions_m) v.insert(v.end(), {p[0], p[1], p[2]});
                               return Owned(std::move(v), {4, 3});
                             })
      .def("to_json", [](const CalibrationData& d) { return CoefficientsToJson(d.file); })
      .def("save", [](const CalibrationData& d, const std::string& path) { WriteCoefficients(path, d.file); },
           py::arg("path"))
      .def("__repr__", [](const CalibrationData& d) {
        return fmt::format("<gradcomp.Calibration {} {} {}: {} samples, rank {}, F = {:.6g}, {}>", d.file.estimator,
                           d.file.model, d.file.mode, d.file.samples, d.file.rank, d.file.objective, d.file.status);
      });

  m.def("_calibrate", &Calibrate, py::arg("recording"), py::arg("array"), py::arg("mode"), py::arg("estimator"),
        py::arg("model"), py::arg("bounds"), py::arg("settings"), py::arg("first"), py::arg("samples"),
        py::arg("seed"), py::arg("max_iterations"), py::arg("max_evaluations"), py::arg("time_budget_s"),
        py::arg("sigma_nT"));
  m.def("_read_coefficients", [](const std::string& path) { return FromFile(ReadCoefficients(path)); },
        py::arg("path"));
  m.def("_compensate", &Compensate, py::arg("recording"), py::arg("calibration"));
  m.def("_analyze", &AnalyzeJson, py::arg("recording"), py::arg("array"), py::arg("mode"), py::arg("sigma_nT"),
        py::arg("rank_tol"));
  m.def("_estimators", &EstimatorList);
  m.def("_models", &ModelList);
}

}  // namespace gradcomp::python
