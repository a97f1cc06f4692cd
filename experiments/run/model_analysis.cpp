#include "experiments/run/model_analysis.hpp"

#include <cmath>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "estimators/lls.hpp"
#include "estimators/uncertainty.hpp"

namespace gradcomp {

ModelAnalysisReport AnalyzeModel(const CalibrationModel& model, const Recording& rec, const Gradiometer& grad,
                                 Mode mode, std::optional<double> sigma_nT, double rank_tol,
                                 const GaussianPrior* prior) {
  if (rec.rows < 4)
    throw InputError(fmt::format("{}: {} sample(s); analysis needs at least 4", rec.source, rec.rows));
  ModelProblem p(model, rec, grad, mode);
  ModelAnalysisReport r;
  if (prior) {
    if (!sigma_nT) throw std::logic_error("AnalyzeModel: a prior needs the noise sigma");
    AttachPrior(p, *prior, *sigma_nT);
    r.prior_source = prior->source;
    r.prior_rank = p.prior()->rank();
  }
  r.source = rec.source;
  r.model = model.Name();
  r.mode = mode;
  r.uses_gradiometer = model.UsesGradiometer();
  r.settings = model.SettingValues();
  r.samples = rec.rows;
  r.dimension = model.Dimension();
  for (const ModelParameter& q : model.Parameters()) r.parameter_names.push_back(q.name);
  // The least-squares estimate (one normal-equations step for an affine model,
  // Gauss-Newton from zero otherwise): where a nonlinear model's Jacobian is taken.
  const GenericLlsResult fit = SolveModelLeastSquares(p, rank_tol, 100);
  r.estimate = p.FromInternal(fit.x);
  r.estimate_note = fit.message;
  r.objective = p.DataObjective(fit.x.data());
  r.id = AnalyzeModelIdentifiability(p, fit.x, rank_tol);
  if (!model.UsesGradiometer()) {
    r.design_condition = p.rows().condition_number;
    r.design_note = p.rows().note;
  }
  if (sigma_nT) {
    r.sigma_nT = *sigma_nT;
    r.sigma_source = "given";
  } else {
    // E F = sigma^2 (samples tr(Sigma) - rank) for white noise: Sigma the residual
    // covariance per unit sigma^2 (uncertainty.hpp), approximately for a nonlinear model.
    const double dof = ResidualNoiseTrace(p, fit.x) - r.id.rank;
    r.sigma_nT = dof > 0 ? std::sqrt(std::max(0.0, r.objective) / dof) : std::nan("");
    r.sigma_source = "estimated from the least-squares residuals (includes any model error)";
  }
  if (std::isfinite(r.sigma_nT))
    r.crlb_rms_internal = std::sqrt(ModelCramerRaoBound(p, fit.x, r.sigma_nT, rank_tol).mse_internal);
  return r;
}

std::string ToText(const ModelAnalysisReport& r) {
  std::string o;
  auto it = std::back_inserter(o);
  std::vector<std::string> settings;
  for (const auto& [key, value] : r.settings) settings.push_back(key + "=" + value);
  if (r.uses_gradiometer)
    fmt::format_to(it, "{}: {} samples, model {}, {} mode\n", r.source, r.samples, r.model, ToString(r.mode));
  else
    fmt::format_to(it, "{}: {} samples, model {}{}\n", r.source, r.samples, r.model,
                   settings.empty() ? std::string() : fmt::format(" ({})", fmt::join(settings, ", ")));
  fmt::format_to(it, "estimate: {} (F = {:.6g} {})\n", r.estimate_note, r.objective,
                 // The sensors' modes fit fields (nT), the gradiometer's others tensors (nT/m).
                 r.uses_gradiometer && !SensorsMode(r.mode) ? "(nT/m)^2" : "nT^2");
  fmt::format_to(it, "rank {} of {} (tolerance {:g} relative on singular values, Jacobian at the estimate)\n",
                 r.id.rank, r.dimension, r.id.rank_tol);
  if (!r.prior_source.empty())
    fmt::format_to(it, "with the prior {} (its covariance of rank {}): the data alone identify {} of {}; the estimate "
                       "is the MAP, the bound the posterior's\n",
                   r.prior_source, r.prior_rank, r.id.data_rank, r.dimension);
  std::vector<std::string> sv;
  for (double s : r.id.singular_values) sv.push_back(fmt::format("{:.3g}", s));
  fmt::format_to(it, "singular values (scaled Jacobian): {}\n", fmt::join(sv, " "));
  fmt::format_to(it, "condition number (nonzero part) of the scaled Jacobian: {:.4g}\n", r.id.condition);
  // Not the scaled Jacobian's (columns in the model's internal scaling): the design's,
  // in the coefficients' units, as calibrate reports it.
  if (std::isfinite(r.design_condition))
    fmt::format_to(it, "condition number of the design {:.4g} ({}), as calibrate reports it\n", r.design_condition,
                   r.design_note);
  if (r.id.unobservable.empty()) {
    fmt::format_to(it, "unobservable: nothing - all {} parameters are identifiable\n", r.dimension);
  } else {
    fmt::format_to(it, "unobservable:\n");
    for (const auto& u : r.id.unobservable) fmt::format_to(it, "  - {}\n", u);
  }
  fmt::format_to(it, "noise sigma {:.4g} nT ({}): Cramer-Rao bound on the identifiable parameters {:.4g} (RMS, "
                     "the model's internal scaling)\n",
                 r.sigma_nT, r.sigma_source, r.crlb_rms_internal);
  return o;
}

std::string ToJson(const ModelAnalysisReport& r) {
  const auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json j;
  j["source"] = r.source;
  j["model"] = r.model;
  if (r.uses_gradiometer) j["mode"] = ToString(r.mode);
  if (!r.settings.empty()) {
    nlohmann::json settings = nlohmann::json::object();
    for (const auto& [key, value] : r.settings) settings[key] = value;
    j["settings"] = settings;
  }
  j["samples"] = r.samples;
  j["dimension"] = r.dimension;
  j["estimate"] = r.estimate_note;
  nlohmann::json params;
  for (int i = 0; i < r.dimension; ++i) params[r.parameter_names[static_cast<std::size_t>(i)]] = number(r.estimate[i]);
  j["parameters"] = params;
  j["objective"] = number(r.objective);
  j["rank"] = r.id.rank;
  j["rank_tolerance"] = r.id.rank_tol;
  if (!r.prior_source.empty())
    j["prior"] = {{"source", r.prior_source}, {"rank", r.prior_rank}, {"data_rank", r.id.data_rank}};
  j["singular_values"] = r.id.singular_values;
  j["condition_number"] = number(r.id.condition);  // the scaled Jacobian's
  if (std::isfinite(r.design_condition)) j["design_condition_number"] = r.design_condition;
  j["unobservable"] = r.id.unobservable;
  j["sigma_nT"] = number(r.sigma_nT);
  j["sigma_source"] = r.sigma_source;
  j["crlb_rms_internal"] = number(r.crlb_rms_internal);
  return j.dump(2) + "\n";
}

}  // namespace gradcomp
