// calibrate, compensate and analyze in Python: the use cases of `gradcomp calibrate`,
// `compensate` and `analyze` (experiments/usecase/) with Python's spelling of the
// options, on a recording in memory. Long computations run with the GIL released.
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
#include "experiments/usecase/analyze.hpp"
#include "experiments/usecase/calibrate.hpp"
#include "experiments/usecase/compensate.hpp"
#include "experiments/usecase/online.hpp"
#include "python/bindings.hpp"

namespace gradcomp::python {

namespace {

// Raises a pending KeyboardInterrupt (Ctrl-C while the GIL was released) now.
void CheckSignals() {
  if (PyErr_CheckSignals() != 0) throw py::error_already_set();
}

// The use case's warnings, said by the Python side (warnings.warn) after the call.
py::list Warnings(const CollectingReporter& r) {
  py::list out;
  for (const auto& w : r.warnings) out.append(w);
  return out;
}

// The arguments calibrate and analyze share, as Python passes them.
struct ModelArguments {
  const py::object& array;
  const std::string& mode;
  const std::string& model;
  const std::map<std::string, std::string>& settings;
  std::optional<long long> first, samples;
  std::optional<double> sigma, intensity_nT;
  const std::string& prior;
};

// A use case's shared part of the request from Python's arguments, with Python's names.
void FillModelRequest(ModelRequest& q, const RecordingData& data, const ModelArguments& a) {
  q.names = OptionNames::Python();
  q.recording.in_memory = &data.rec;
  q.model = a.model;
  for (const auto& [k, v] : a.settings) q.settings.Set(k, v);
  q.intensity_nT = a.intensity_nT;
  q.mode = a.mode;
  q.array = ArrayInputOf(a.array, data);
  q.first = a.first, q.samples = a.samples;
  q.sigma_nT = a.sigma;
  q.prior = a.prior;
}

// calibrate: the use case (experiments/usecase/calibrate.hpp) with Python's spelling of
// the options; returns the calibration and the warnings it gave.
py::tuple CalibrateBinding(const RecordingData& data, const py::object& array, const std::string& mode,
                           const std::string& estimator, const std::string& model,
                           std::optional<std::string> bounds, const std::map<std::string, std::string>& settings,
                           std::optional<long long> first, std::optional<long long> samples,
                           const py::object& seed, std::optional<long long> max_iterations,
                           std::optional<long long> max_evaluations, std::optional<double> time_budget_s,
                           std::optional<double> sigma, std::optional<double> function_tolerance,
                           std::optional<double> parameter_tolerance, std::optional<double> intensity_nT,
                           const std::string& prior) {
  CalibrationRequest q;
  FillModelRequest(q, data, {array, mode, model, settings, first, samples, sigma, intensity_nT, prior});
  q.estimator = estimator;
  q.bounds = bounds.value_or("");
  q.seed = SeedArgument(seed, "seed");
  q.max_iterations = max_iterations;
  q.max_evaluations = max_evaluations;
  q.time_budget_s = time_budget_s;
  q.function_tolerance = function_tolerance;
  q.parameter_tolerance = parameter_tolerance;
  CollectingReporter said;
  Calibration c;
  {
    py::gil_scoped_release unlocked;  // no Python object is touched here
    c = Calibrate(q, said);
  }
  CheckSignals();
  return py::make_tuple(c, Warnings(said));
}

Calibration FromFile(const CoefficientsFile& f) {
  Calibration c;
  c.file = f;
  c.usable = true;  // calibrate writes usable estimates only
  const std::shared_ptr<const CalibrationModel> model = ModelOf(f);  // alive through the loop
  for (const auto& p : model->Parameters()) c.parameter_names.push_back(p.name);
  return c;
}

// compensate: the appended columns' names and their values (rows, columns). online:
// "" (the calibration as it is), "rls" or "kalman" (online.hpp), with its settings.
py::tuple CompensateBinding(const RecordingData& data, const Calibration& cal, const std::string& online,
                            double forgetting, double drift_nT_per_sqrt_s) {
  // Messages say "the calibration of REC.csv has sensors at ...".
  const Compensator compensator(cal.file, cal.file.source.empty() ? "its recording" : cal.file.source,
                                "the calibration of");
  // The array a simulated or array-built recording carries (a file's comment is checked
  // by Compensate itself).
  std::optional<NamedArray> array;
  if (data.positions_m && !data.rec.has_array)
    array = NamedArray{"the recording " + data.rec.source + " (its positions_m)", *data.positions_m};
  std::optional<OnlineSettings> settings;
  if (!online.empty()) {
    settings.emplace();
    if (online == "rls") settings->kind = OnlineKind::kRecursiveLeastSquares;
    else if (online == "kalman") settings->kind = OnlineKind::kKalman;
    else throw InputError(fmt::format("online='{}': expected 'rls' or 'kalman'", online));
    settings->forgetting = forgetting, settings->drift_nT_per_sqrt_s = drift_nT_per_sqrt_s;
    settings->Check("forgetting=", "drift_rate_nT_per_sqrt_s=");
    if (array) compensator.CheckRecording(data.rec, data.rec.source, {}, array);
  }
  AppendedColumns cols;
  {
    py::gil_scoped_release unlocked;
    cols = settings ? CompensateOnline(compensator, data.rec, *settings) : Compensate(compensator, data.rec, array);
  }
  CheckSignals();
  const auto width = static_cast<py::ssize_t>(cols.names.size());
  const auto rows = static_cast<py::ssize_t>(data.rec.rows);
  return py::make_tuple(cols.names, Owned(std::move(cols.values), {rows, width}));
}

// A vector as a new 1-d array.
py::array Vector(const Eigen::VectorXd& v) {
  return Owned(std::vector<double>(v.data(), v.data() + v.size()), {static_cast<py::ssize_t>(v.size())});
}

// analyze: the use case (experiments/usecase/analyze.hpp); its JSON and warnings.
py::tuple AnalyzeBinding(const RecordingData& data, const py::object& array, const std::string& mode,
                         const std::string& model, const std::map<std::string, std::string>& settings,
                         std::optional<long long> first, std::optional<long long> samples, std::optional<double> sigma,
                         std::optional<double> rank_tol, std::optional<double> intensity_nT,
                         const std::string& prior) {
  AnalysisRequest q;
  FillModelRequest(q, data, {array, mode, model, settings, first, samples, sigma, intensity_nT, prior});
  q.rank_tol = rank_tol;
  CollectingReporter said;
  Analysis a;
  {
    py::gil_scoped_release unlocked;
    a = Analyze(q, said);
  }
  CheckSignals();
  return py::make_tuple(a.json, Warnings(said));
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
    // The modes a command's mode= takes: none for a model without a gradiometer (the
    // array-coefficients model takes its mode as a setting).
    for (Mode mode : {Mode::kConstraint, Mode::kReference, Mode::kScalar, Mode::kIntegrated})
      if (m->UsesGradiometer() && m->Supports(mode)) modes.append(ToString(mode));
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
    py::list table;
    for (const SettingSpec& spec : m->SettingsTable()) {
      py::dict q;
      q["name"] = spec.name;
      q["type"] = ToString(spec.type);
      q["default"] = spec.default_text;
      q["range"] = RangeText(spec);
      q["description"] = spec.description;
      table.append(q);
    }
    d["settings"] = table;
    out.append(d);
  }
  return out;
}

}  // namespace

void BindCalibration(py::module_& m) {
  py::class_<Calibration>(
      m, "Calibration",
      "A calibration from gradcomp.calibrate or gradcomp.read_coefficients: the model's parameters with their "
      "names and covariance, the estimator's summary and rank: what the coefficients JSON holds.")
      .def_property_readonly("parameters", [](const Calibration& c) { return Vector(ParameterValues(c.file)); })
      .def_property_readonly("parameter_names", [](const Calibration& c) { return c.parameter_names; })
      .def_property_readonly("named_parameters",
                             [](const Calibration& c) {
                               py::dict d;
                               const Eigen::VectorXd p = ParameterValues(c.file);
                               for (std::size_t i = 0; i < c.parameter_names.size(); ++i)
                                 d[py::str(c.parameter_names[i])] = p[static_cast<Eigen::Index>(i)];
                               return d;
                             })
      .def_property_readonly("covariance",
                             [](const Calibration& c) -> py::object {
                               const Eigen::MatrixXd cov = ParameterCovariance(c.file);
                               if (cov.size() == 0) return py::none();
                               return Matrix(cov);
                             })
      .def_property_readonly("k",
                             [](const Calibration& c) -> py::object {
                               if (!ModelOf(c.file)->UsesGradiometer()) return py::none();
                               return Matrix(c.file.coefficients.k);
                             })
      .def_property_readonly("b",
                             [](const Calibration& c) -> py::object {
                               if (!ModelOf(c.file)->UsesGradiometer()) return py::none();
                               return Matrix(c.file.coefficients.b_nT);
                             })
      .def_property_readonly("theta",
                             [](const Calibration& c) -> py::object {
                               if (!ModelOf(c.file)->UsesGradiometer()) return py::none();
                               return Vector(c.file.coefficients.ToTheta());
                             })
      .def_property_readonly("positions_m",
                             [](const Calibration& c) -> py::object {
                               if (!ModelOf(c.file)->UsesGradiometer()) return py::none();
                               std::vector<double> v;
                               for (const Vec3& p : c.file.positions_m) v.insert(v.end(), {p[0], p[1], p[2]});
                               return Owned(std::move(v), {4, 3});
                             })
      .def_property_readonly("model", [](const Calibration& c) { return c.file.model; })
      .def_property_readonly("model_settings",
                             [](const Calibration& c) {
                               py::dict d;
                               for (const auto& [k, v] : c.file.model_settings) d[py::str(k)] = v;
                               return d;
                             })
      .def_property_readonly("mode",
                             [](const Calibration& c) -> py::object {
                               if (c.file.mode.empty()) return py::none();
                               return py::str(c.file.mode);
                             })
      .def_property_readonly("condition_number",
                             [](const Calibration& c) -> py::object {
                               if (!c.file.has_condition_number) return py::none();
                               return py::float_(c.file.condition_number);
                             })
      .def_property_readonly("estimator", [](const Calibration& c) { return c.file.estimator; })
      .def_property_readonly("bounds", [](const Calibration& c) { return c.file.bounds; })
      .def_property_readonly("source", [](const Calibration& c) { return c.file.source; })
      .def_property_readonly("first", [](const Calibration& c) { return c.file.first; })
      .def_property_readonly("samples", [](const Calibration& c) { return c.file.samples; })
      .def_property_readonly("status", [](const Calibration& c) { return c.file.status; })
      .def_property_readonly("message", [](const Calibration& c) { return c.file.message; })
      .def_property_readonly("objective", [](const Calibration& c) { return c.file.objective; })
      .def_property_readonly("iterations", [](const Calibration& c) { return c.file.iterations; })
      .def_property_readonly("evaluations", [](const Calibration& c) { return c.file.evaluations; })
      .def_property_readonly("solve_time_s", [](const Calibration& c) { return c.file.solve_time_s; })
      .def_property_readonly("rank", [](const Calibration& c) { return c.file.rank; })
      .def_property_readonly("usable", [](const Calibration& c) { return c.usable; })
      .def_property_readonly("report", [](const Calibration& c) { return c.report; })
      .def_property_readonly("failure", [](const Calibration& c) { return c.failure; })
      .def_property_readonly("summary", [](const Calibration& c) { return c.summary; })
      .def_property_readonly("sigma_nT",
                             [](const Calibration& c) -> py::object {
                               if (!c.file.has_uncertainty) return py::none();
                               return py::float_(c.file.sigma_nT);
                             })
      .def("to_json", [](const Calibration& c) { return CoefficientsToJson(c.file); })
      .def("save", [](const Calibration& c, const std::string& path) { WriteCoefficients(path, c.file); },
           py::arg("path"))
      .def("__repr__", [](const Calibration& c) {
        return fmt::format("<gradcomp.Calibration {} {}{}: {} samples, rank {} of {}, F = {:.6g}, {}>",
                           c.file.estimator, c.file.model, c.file.mode.empty() ? "" : " " + c.file.mode,
                           c.file.samples, c.file.rank, c.parameter_names.size(), c.file.objective, c.file.status);
      });

  m.def("_calibrate", &CalibrateBinding, py::arg("recording"), py::arg("array"), py::arg("mode"),
        py::arg("estimator"), py::arg("model"), py::arg("bounds"), py::arg("settings"), py::arg("first"),
        py::arg("samples"), py::arg("seed"), py::arg("max_iterations"), py::arg("max_evaluations"),
        py::arg("time_budget_s"), py::arg("sigma_nT"), py::arg("function_tolerance"),
        py::arg("parameter_tolerance"), py::arg("intensity_nT"), py::arg("prior"));
  m.def("_read_coefficients", [](const std::string& path) { return FromFile(ReadCoefficients(path)); },
        py::arg("path"));
  m.def("_compensate", &CompensateBinding, py::arg("recording"), py::arg("calibration"), py::arg("online") = "",
        py::arg("forgetting") = 1.0, py::arg("drift_rate_nT_per_sqrt_s") = 0.0);
  m.def("_analyze", &AnalyzeBinding, py::arg("recording"), py::arg("array"), py::arg("mode"), py::arg("model"),
        py::arg("settings"), py::arg("first"), py::arg("samples"), py::arg("sigma_nT"), py::arg("rank_tol"),
        py::arg("intensity_nT"), py::arg("prior"));
  m.def("_estimators", &EstimatorList);
  m.def("_models", &ModelList);
}

}  // namespace gradcomp::python
