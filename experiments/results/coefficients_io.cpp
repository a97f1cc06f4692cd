#include "experiments/results/coefficients_io.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <set>
#include <nlohmann/json.hpp>
#include <utility>

#include "estimators/sensor_model.hpp"
#include "model/io/atomic_file.hpp"

namespace gradcomp {

using nlohmann::json;

std::shared_ptr<const CalibrationModel> ModelOf(const CoefficientsFile& c, const std::string& source) {
  const std::string where = source.empty() ? "" : source + ": ";
  const CalibrationModel* base = nullptr;
  try {
    base = &ModelByName(c.model);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}key \"model\": {}", where, e.what()));
  }
  Settings s;
  for (const auto& [key, value] : c.model_settings) s.Set(key, value);
  try {
    return base->Configure(s);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}key \"model_settings\": {}", where, e.what()));
  }
}

std::string CoefficientsToJson(const CoefficientsFile& c) {
  json j;
  j["format"] = kCoefficientsFormat;
  const std::shared_ptr<const CalibrationModel> model = ModelOf(c);
  if (model->UsesGradiometer()) {
    json pos = json::array();
    for (const auto& p : c.positions_m) pos.push_back({p[0], p[1], p[2]});
    j["positions_m"] = pos;
    json k = json::array(), b = json::array();
    for (int r = 0; r < 3; ++r) {
      json row = json::array();
      for (int i = 0; i < 9; ++i) row.push_back(c.coefficients.k(r, i));
      k.push_back(row);
      b.push_back({c.coefficients.b_nT(r, 0), c.coefficients.b_nT(r, 1), c.coefficients.b_nT(r, 2)});
    }
    j["k"] = k;
    j["b"] = b;
  }
  j["model"] = c.model;
  if (!c.model_settings.empty()) {
    json ms = json::object();
    for (const auto& [key, value] : c.model_settings) ms[key] = value;
    j["model_settings"] = ms;
  }
  if (c.model != "coefficients" && c.parameters.size() > 0) {
    const auto& ps = model->Parameters();
    json params = json::object(), names = json::array(), values = json::array();
    for (int i = 0; i < c.parameters.size(); ++i) {
      const std::string& name = ps[static_cast<std::size_t>(i)].name;
      params[name] = c.parameters[i];
      names.push_back(name);
      values.push_back(c.parameters[i]);
    }
    j["parameters"] = params;
    // The same in the model's order (an object's keys come out sorted).
    j["parameter_names"] = names;
    j["parameter_values"] = values;
    // The scalar mode's sensor models, as matrices: B^_i = W_i (b_i - o_i) (written for
    // reading only; the parameters above are what a reader of the file takes).
    if (dynamic_cast<const SensorModelImpl*>(model.get()) != nullptr) {
      const std::array<Mat3, 4> w = SensorModelImpl::Matrices(c.parameters);
      const std::array<Vec3, 4> o = SensorModelImpl::Offsets(c.parameters);
      json sensors = json::array();
      for (std::size_t i = 0; i < 4; ++i) {
        json m = json::array();
        for (int r = 0; r < 3; ++r) m.push_back({w[i](r, 0), w[i](r, 1), w[i](r, 2)});
        sensors.push_back({{"matrix", m}, {"offset_nT", {o[i][0], o[i][1], o[i][2]}}});
      }
      j["sensors"] = sensors;
    }
  }
  if (c.has_condition_number) {
    j["condition_number"] = std::isfinite(c.condition_number) ? json(c.condition_number) : json("inf");
    j["rows_fitted"] = c.rows_fitted;
    if (!c.warning.empty()) j["warning"] = c.warning;
  }
  if (model->UsesGradiometer()) j["mode"] = c.mode;
  const std::pair<const char*, nlohmann::json> scalars[] = {
      {"estimator", c.estimator},   {"first", c.first}, {"samples", c.samples},
      {"objective", c.objective}, {"rank", c.rank},           {"status", c.status},
      {"iterations", c.iterations}, {"evaluations", c.evaluations}, {"solve_time_s", c.solve_time_s},
      {"bounds", c.bounds},     {"message", c.message},       {"source", c.source}};
  for (const auto& [key, value] : scalars) j[key] = value;
  if (c.has_uncertainty) {
    json u;
    u["sigma_nT"] = c.sigma_nT;
    u["sigma_source"] = c.sigma_source;
    const auto matrix = [](const Eigen::MatrixXd& m, json* se, json* cov) {
      for (Eigen::Index i = 0; i < m.rows(); ++i) {
        se->push_back(std::sqrt(std::max(0.0, m(i, i))));
        json row = json::array();
        for (Eigen::Index k = 0; k < m.cols(); ++k) row.push_back(m(i, k));
        cov->push_back(row);
      }
    };
    json se = json::array(), cov = json::array();
    if (c.model == "coefficients") {
      u["description"] =
          "Cramer-Rao bound of the identifiable combinations: covariance of the projection of theta (k row-major, "
          "then b row-major; b in nT) on the identifiable subspace, for white sensor noise sigma_nT";
      matrix(c.covariance, &se, &cov);
      u["theta_standard_error"] = se;
      u["theta_covariance"] = cov;
    } else {
      u["description"] =
          "Cramer-Rao bound of the identifiable combinations: covariance of the model's parameters "
          "(parameter_names' order and units) on their identifiable subspace, for white sensor noise sigma_nT";
      matrix(c.parameter_covariance, &se, &cov);
      u["parameter_standard_error"] = se;
      u["parameter_covariance"] = cov;
    }
    if (!c.prior_source.empty()) {
      u["prior"] = {{"source", c.prior_source}, {"rank", c.prior_rank}};
      u["description"] = u["description"].get<std::string>() +
                         "; a MAP estimate with a prior: the posterior's bound (the data's and the prior's "
                         "information)";
    }
    j["uncertainty"] = u;
  }
  return j.dump(2) + "\n";
}

void WriteCoefficients(const std::string& path, const CoefficientsFile& c) {
  WriteFileAtomically(path, CoefficientsToJson(c));
}

namespace {

[[noreturn]] void Bad(const std::string& source, const std::string& key, const std::string& expected) {
  throw InputError(fmt::format("{}: key \"{}\": expected {}", source, key, expected));
}

double Finite(const json& v, const std::string& source, const std::string& key) {
  if (!v.is_number()) Bad(source, key, "a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) Bad(source, key, "a finite number");
  return d;
}

// rows x cols matrix of finite numbers, each within +-limit.
std::vector<double> Matrix(const json& j, const std::string& source, const std::string& key, int rows,
                           int cols, double limit) {
  const std::string expected = fmt::format("{} rows of {} numbers", rows, cols);
  if (!j.contains(key)) Bad(source, key, expected + " (key missing)");
  const json& m = j.at(key);
  if (!m.is_array() || m.size() != static_cast<std::size_t>(rows)) Bad(source, key, expected);
  std::vector<double> out;
  for (int r = 0; r < rows; ++r) {
    const json& row = m[static_cast<std::size_t>(r)];
    if (!row.is_array() || row.size() != static_cast<std::size_t>(cols)) Bad(source, key, expected);
    for (int c = 0; c < cols; ++c) {
      const std::string where = fmt::format("{}[{}][{}]", key, r, c);
      const double v = Finite(row[static_cast<std::size_t>(c)], source, where);
      if (std::fabs(v) > limit) Bad(source, where, fmt::format("a number within +-{:g}, got {:g}", limit, v));
      out.push_back(v);
    }
  }
  return out;
}

std::string Str(const json& j, const std::string& key, const std::string& source, bool required) {
  if (!j.contains(key)) {
    if (required) Bad(source, key, "a string (key missing)");
    return "";
  }
  if (!j.at(key).is_string()) Bad(source, key, "a string");
  return j.at(key).get<std::string>();
}

}  // namespace

CoefficientsFile ParseCoefficients(const std::string& text, const std::string& source) {
  json j;
  // A key given twice in one object is ambiguous (the JSON parser would keep the
  // last): refused, naming it.
  std::vector<std::set<std::string>> open_objects;
  std::string duplicate;
  const json::parser_callback_t no_duplicates = [&](int, json::parse_event_t event, json& parsed) {
    if (event == json::parse_event_t::object_start) {
      open_objects.emplace_back();
    } else if (event == json::parse_event_t::object_end) {
      if (!open_objects.empty()) open_objects.pop_back();
    } else if (event == json::parse_event_t::key && !open_objects.empty() && duplicate.empty()) {
      const std::string key = parsed.get<std::string>();
      if (!open_objects.back().insert(key).second) duplicate = key;
    }
    return true;
  };
  try {
    j = json::parse(text, no_duplicates);
  } catch (const json::parse_error& e) {
    throw InputError(fmt::format("{}: not valid JSON (byte {}): expected a gradcomp coefficients file", source,
                                 e.byte));
  } catch (const json::exception& e) {  // e.g. a number too large for a double
    throw InputError(fmt::format("{}: not a valid gradcomp coefficients file: {}", source, e.what()));
  }
  if (!duplicate.empty())
    throw InputError(fmt::format("{}: key \"{}\" appears twice in one object: expected each key once", source,
                                 duplicate));
  if (!j.is_object()) throw InputError(fmt::format("{}: expected a JSON object (gradcomp coefficients)", source));
  const std::string format = Str(j, "format", source, true);
  if (format != kCoefficientsFormat)
    throw InputError(fmt::format("{}: key \"format\" is \"{}\", expected \"{}\"", source, format,
                                 kCoefficientsFormat));
  CoefficientsFile c;
  if (j.contains("model")) c.model = Str(j, "model", source, false);
  if (j.contains("model_settings")) {
    const json& ms = j.at("model_settings");
    if (!ms.is_object()) Bad(source, "model_settings", "an object of KEY: \"VALUE\" strings");
    for (const auto& [key, value] : ms.items()) {
      if (!value.is_string()) Bad(source, "model_settings." + key, "a string");
      c.model_settings.emplace_back(key, value.get<std::string>());
    }
  }
  const std::shared_ptr<const CalibrationModel> model = ModelOf(c, source);
  if (model->UsesGradiometer()) {
    // Limits far beyond any physical value, so that compensation stays finite.
    const auto pos = Matrix(j, source, "positions_m", 4, 3, 100.0);
    for (int i = 0; i < 4; ++i) c.positions_m[i] = Vec3(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
    const auto k = Matrix(j, source, "k", 3, 9, 1e6);
    const auto b = Matrix(j, source, "b", 3, 3, 1e15);
    for (int r = 0; r < 3; ++r) {
      for (int i = 0; i < 9; ++i) c.coefficients.k(r, i) = k[9 * r + i];
      for (int i = 0; i < 3; ++i) c.coefficients.b_nT(r, i) = b[3 * r + i];
    }
  }
  if (c.model != "coefficients") {
    const CalibrationModel& m = *model;
    if (!j.contains("parameters") || !j["parameters"].is_object())
      Bad(source, "parameters", fmt::format("an object with the {} parameters of model '{}'", m.Dimension(), c.model));
    c.parameters.resize(m.Dimension());
    for (int i = 0; i < m.Dimension(); ++i) {
      const std::string& name = m.Parameters()[static_cast<std::size_t>(i)].name;
      if (!j["parameters"].contains(name)) Bad(source, "parameters." + name, "a number (missing)");
      c.parameters[i] = Finite(j["parameters"][name], source, "parameters." + name);
    }
  }
  c.mode = Str(j, "mode", source, false);
  c.estimator = Str(j, "estimator", source, false);
  c.status = Str(j, "status", source, false);
  c.message = Str(j, "message", source, false);
  c.bounds = Str(j, "bounds", source, false);
  c.source = Str(j, "source", source, false);
  if (j.contains("first")) {
    const double f = Finite(j["first"], source, "first");
    if (f < 0 || f != std::floor(f)) Bad(source, "first", "a non-negative integer (the first calibration row)");
    c.first = static_cast<long long>(f);
  }
  if (j.contains("samples")) c.samples = static_cast<long long>(Finite(j["samples"], source, "samples"));
  if (j.contains("objective")) c.objective = Finite(j["objective"], source, "objective");
  if (j.contains("rank")) {
    const double r = Finite(j["rank"], source, "rank");
    const int dim = model->Dimension();
    if (r < 0 || r > dim || r != std::floor(r)) Bad(source, "rank", fmt::format("an integer from 0 to {}", dim));
    c.rank = static_cast<int>(r);
  }
  if (j.contains("condition_number")) {
    const json& v = j["condition_number"];
    c.has_condition_number = true;
    if (v.is_string() && v.get<std::string>() == "inf") {
      c.condition_number = std::numeric_limits<double>::infinity();
    } else {
      c.condition_number = Finite(v, source, "condition_number");
      if (!(c.condition_number >= 1)) Bad(source, "condition_number", "a number >= 1 or \"inf\"");
    }
  }
  // The uncertainty is read back for --prior only: other readers accept any content
  // there (keys beyond the SPEC's are ignored), so a malformed one is remembered, not
  // refused, and said when a prior needs it.
  if (j.contains("uncertainty")) {
    try {
      const json& u = j.at("uncertainty");
      if (!u.is_object()) Bad(source, "uncertainty", "an object (sigma_nT, theta_covariance, ...)");
      if (!u.contains("sigma_nT")) Bad(source, "uncertainty.sigma_nT", "a number of nT (key missing)");
      c.sigma_nT = Finite(u.at("sigma_nT"), source, "uncertainty.sigma_nT");
      if (c.sigma_nT < 0) Bad(source, "uncertainty.sigma_nT", "a non-negative number of nT");
      c.sigma_source = Str(u, "sigma_source", source, false);
      if (c.model == "coefficients" && u.contains("theta_covariance")) {
        const auto cov = Matrix(u, source + ": key \"uncertainty\"", "theta_covariance", 36, 36, 1e30);
        for (int r = 0; r < 36; ++r)
          for (int m = 0; m < 36; ++m) c.covariance(r, m) = cov[static_cast<std::size_t>(36 * r + m)];
        c.has_uncertainty = true;
      }
      if (c.model != "coefficients" && u.contains("parameter_covariance")) {
        const int d = model->Dimension();
        const auto cov = Matrix(u, source + ": key \"uncertainty\"", "parameter_covariance", d, d, 1e30);
        c.parameter_covariance = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            cov.data(), d, d);
        c.has_uncertainty = true;
      }
      if (u.contains("prior") && u.at("prior").is_object()) {
        c.prior_source = Str(u.at("prior"), "source", source, false);
        if (u.at("prior").contains("rank"))
          c.prior_rank = static_cast<int>(Finite(u.at("prior").at("rank"), source, "uncertainty.prior.rank"));
      }
    } catch (const InputError& e) {
      c.has_uncertainty = false;
      c.parameter_covariance.resize(0, 0);
      c.uncertainty_error = e.what();
    }
  }
  if (j.contains("rows_fitted")) c.rows_fitted = static_cast<long long>(Finite(j["rows_fitted"], source, "rows_fitted"));
  c.warning = Str(j, "warning", source, false);
  return c;
}

GaussianPrior PriorOf(const CoefficientsFile& c, const CalibrationModel& model, const std::string& path) {
  if (c.model != model.Name())
    throw InputError(fmt::format("{}: key \"model\": the prior was calibrated with model '{}', this calibration "
                                 "uses model '{}'; a prior applies only to the same model",
                                 path, c.model, model.Name()));
  // The same parameters (settings that shape them, e.g. tolles-lawson's terms, agree;
  // others, e.g. the scalar mode's intensity_nT, may differ).
  const std::shared_ptr<const CalibrationModel> own = ModelOf(c, path);
  std::vector<std::string> mine, theirs;
  for (const ModelParameter& q : model.Parameters()) mine.push_back(q.name);
  for (const ModelParameter& q : own->Parameters()) theirs.push_back(q.name);
  if (mine != theirs)
    throw InputError(fmt::format("{}: key \"model_settings\": the prior's model has {} parameters, this "
                                 "calibration's {} (other settings): a prior needs the same parameters",
                                 path, theirs.size(), mine.size()));
  GaussianPrior p;
  p.source = path;
  p.model = c.model;
  p.sigma_nT = c.sigma_nT;
  if (!c.uncertainty_error.empty())
    throw InputError(fmt::format("{} (a prior needs the earlier calibration's covariance)", c.uncertainty_error));
  if (model.ParametersAreTheta()) {
    if (!c.has_uncertainty)
      throw InputError(fmt::format("{}: key \"uncertainty\" (with \"theta_covariance\") missing: a prior needs the "
                                   "earlier calibration's covariance, which calibrate writes when the noise sigma "
                                   "is known (--sigma, or estimated from the residuals)",
                                   path));
    p.mean = c.coefficients.ToTheta();
    p.covariance = c.covariance;
  } else {
    if (c.parameter_covariance.rows() == 0)
      throw InputError(fmt::format("{}: key \"uncertainty.parameter_covariance\" missing: a prior needs the earlier "
                                   "calibration's covariance of the model's parameters, which calibrate writes "
                                   "when the noise sigma is known (--sigma, or estimated from the residuals)",
                                   path));
    p.mean = c.parameters;
    p.covariance = c.parameter_covariance;
  }
  CheckPrior(p, model);
  return p;
}

CoefficientsFile ReadCoefficients(const std::string& path) {
  return ParseCoefficients(ReadWholeFile(path, "a coefficients file (JSON, from calibrate)"), path);
}

}  // namespace gradcomp
