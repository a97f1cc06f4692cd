#include "experiments/run/analysis.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "experiments/run/metrics.hpp"

namespace gradcomp {

double AchievableCompPercent(const Recording& rec, const Gradiometer& grad, const Identifiability& id,
                             const Theta& truth) {
  return EvaluateCompensation(rec, grad, Coefficients::FromTheta(ProjectTheta(id, truth))).comp_percent;
}

AnalysisReport Analyze(const Recording& rec, const Gradiometer& grad, Mode mode, std::optional<double> sigma_nT,
                       double rank_tol) {
  if (rec.rows < 4)
    throw InputError(fmt::format("{}: {} sample(s); analysis needs at least 4", rec.source, rec.rows));
  AnalysisReport r;
  r.source = rec.source;
  r.mode = mode;
  r.samples = rec.rows;
  const CalibrationProblem p(rec, grad, mode);
  r.id = AnalyzeIdentifiability(p, rank_tol);

  // Attitude excitation: how B1' turns in the body frame.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<Vec3> dirs(rec.rows);
  for (std::size_t s = 0; s < rec.rows; ++s) {
    const Vec3 b = rec.B(s, 0);
    dirs[s] = b.norm() > 0 ? Vec3(b / b.norm()) : Vec3::Zero();
    mean += dirs[s];
  }
  mean /= static_cast<double>(rec.rows);
  Mat3 cov = Mat3::Zero();
  for (const auto& d : dirs) cov += (d - mean) * (d - mean).transpose();
  cov /= static_cast<double>(rec.rows);
  Eigen::SelfAdjointEigenSolver<Mat3> es(cov);
  r.direction_spread = es.eigenvalues().reverse();
  r.has_attitude = rec.has_attitude;
  if (rec.has_attitude) {
    for (int c = 0; c < 3; ++c) {
      double lo = 1e300, hi = -1e300;
      for (std::size_t s = 0; s < rec.rows; ++s) lo = std::min(lo, rec.attitude[3 * s + c]), hi = std::max(hi, rec.attitude[3 * s + c]);
      r.attitude_range_deg[c] = hi - lo;
    }
  }

  // Achievable compensation: the reference fit on this recording (the truth, when it
  // is noise-free and excited) projected on what this mode identifies.
  if (rec.has_gref) {
    const CalibrationProblem ref(rec, grad, Mode::kReference);
    const Theta best = CalibrationProblem::FromInternal(SolveLeastSquaresMinNorm(ref, rank_tol).x);
    r.achievable_comp_percent = AchievableCompPercent(rec, grad, r.id, best);
  }

  const LlsSolution fit = SolveLeastSquaresMinNorm(p, rank_tol);
  if (sigma_nT) {
    r.sigma_nT = *sigma_nT;
    r.sigma_source = "given";
  } else {
    r.sigma_nT = EstimateSigma(p, CalibrationProblem::FromInternal(fit.x), fit.rank);
    r.sigma_source = "estimated from the lls residuals (includes any model error)";
  }
  const CramerRao crlb = CramerRaoBound(p, std::isfinite(r.sigma_nT) ? r.sigma_nT : 0.0, rank_tol);
  r.crlb_rms_internal = std::sqrt(crlb.mse_internal);
  if (rec.has_gref) {
    std::vector<Mat3> g_ext(rec.rows);
    for (std::size_t s = 0; s < rec.rows; ++s) g_ext[s] = rec.Gref(s);
    r.model_error_bias_internal = ModelErrorBias(p, g_ext, rank_tol).norm();
  }
  double mse = 0;
  for (std::size_t s = 0; s < p.samples(); ++s) mse += PredictedCompensationMse(p, crlb, p.Phi(s));
  r.predicted_residual_rms_nT_m = std::sqrt(mse / static_cast<double>(p.samples()));
  return r;
}

std::string ToText(const AnalysisReport& r) {
  std::string o;
  auto it = std::back_inserter(o);
  fmt::format_to(it, "{}: {} samples, {} mode ({} residuals per sample)\n", r.source, r.samples, ToString(r.mode),
                 ResidualsPerSample(r.mode));
  fmt::format_to(it, "rank {} of 36 (tolerance {:g} relative on singular values): rank[B1';1] {} x rank(mode) {}\n",
                 r.id.rank, r.id.rank_tol, r.id.rank_phi, r.id.rank_q);
  std::vector<std::string> sv;
  for (double s : r.id.singular_values) sv.push_back(fmt::format("{:.3g}", s));
  fmt::format_to(it, "singular values (scaled design): {}\n", fmt::join(sv, " "));
  fmt::format_to(it, "condition number (nonzero part): {:.4g}\n", r.id.condition);
  if (r.id.unobservable.empty()) {
    fmt::format_to(it, "unobservable: nothing - all 36 coefficients are identifiable\n");
  } else {
    fmt::format_to(it, "unobservable:\n");
    for (const auto& u : r.id.unobservable) fmt::format_to(it, "  - {}\n", u);
  }
  fmt::format_to(it, "attitude excitation: B1' direction spread (eigenvalues) {:.3g} {:.3g} {:.3g}",
                 r.direction_spread[0], r.direction_spread[1], r.direction_spread[2]);
  if (r.has_attitude)
    fmt::format_to(it, "; roll/pitch/yaw ranges {:.1f}/{:.1f}/{:.1f} deg", r.attitude_range_deg[0],
                   r.attitude_range_deg[1], r.attitude_range_deg[2]);
  fmt::format_to(it, "\n");
  if (r.achievable_comp_percent)
    fmt::format_to(it, "achievable compensation in this mode (vs gref_*): {:.4f} % of the interference\n",
                   *r.achievable_comp_percent);
  else
    fmt::format_to(it, "achievable compensation: needs gref_* columns\n");
  fmt::format_to(it, "noise sigma {:.4g} nT ({}): Cramer-Rao bound on the identifiable coefficients {:.4g} "
                     "(RMS, internal scaling k/1e-3, b/10 nT); predicted RMS |delta D|_F {:.4g} nT/m\n",
                 r.sigma_nT, r.sigma_source, r.crlb_rms_internal, r.predicted_residual_rms_nT_m);
  if (r.model_error_bias_internal)
    fmt::format_to(it, "model-error bias of the least-squares optimum (from gref_*: {}) {:.4g} (internal scaling); "
                       "expected squared error = bound^2 + bias^2\n",
                   r.mode == Mode::kConstraint ? "its asymmetry and trace, which this mode assumes zero"
                                               : "subtracted in this mode",
                   *r.model_error_bias_internal);
  return o;
}

std::string ToJson(const AnalysisReport& r) {
  nlohmann::json j;
  j["source"] = r.source;
  j["mode"] = ToString(r.mode);
  j["samples"] = r.samples;
  j["rank"] = r.id.rank;
  j["rank_tolerance"] = r.id.rank_tol;
  j["rank_phi"] = r.id.rank_phi;
  j["rank_mode"] = r.id.rank_q;
  j["singular_values"] = r.id.singular_values;
  j["condition_number"] = std::isfinite(r.id.condition) ? nlohmann::json(r.id.condition) : nlohmann::json(nullptr);
  j["unobservable"] = r.id.unobservable;
  j["direction_spread"] = {r.direction_spread[0], r.direction_spread[1], r.direction_spread[2]};
  if (r.has_attitude)
    j["attitude_range_deg"] = {r.attitude_range_deg[0], r.attitude_range_deg[1], r.attitude_range_deg[2]};
  j["achievable_comp_percent"] = r.achievable_comp_percent ? nlohmann::json(*r.achievable_comp_percent) : nlohmann::json(nullptr);
  j["sigma_nT"] = std::isfinite(r.sigma_nT) ? nlohmann::json(r.sigma_nT) : nlohmann::json(nullptr);
  j["sigma_source"] = r.sigma_source;
  j["crlb_rms_internal"] = r.crlb_rms_internal;
  j["model_error_bias_internal"] =
      r.model_error_bias_internal ? nlohmann::json(*r.model_error_bias_internal) : nlohmann::json(nullptr);
  j["predicted_residual_rms_nT_m"] = r.predicted_residual_rms_nT_m;
  return j.dump(2) + "\n";
}

}  // namespace gradcomp
