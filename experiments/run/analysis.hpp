// What a recording lets a calibration mode identify, and how well (gradcomp analyze).
#pragma once

#include <optional>
#include <string>

#include "estimators/uncertainty.hpp"
#include "model/recording.hpp"

namespace gradcomp {

struct AnalysisReport {
  std::string source;
  Mode mode = Mode::kConstraint;
  std::size_t samples = 0;
  Identifiability id;
  Eigen::Vector3d direction_spread = Eigen::Vector3d::Zero();  // eigenvalues of Cov(B1'/|B1'|), descending
  bool has_attitude = false;
  Eigen::Vector3d attitude_range_deg = Eigen::Vector3d::Zero();  // max - min of roll, pitch, yaw
  std::optional<double> achievable_comp_percent;  // needs gref_*
  double sigma_nT = 0;                            // given or estimated
  std::string sigma_source;                       // "given" or "estimated from the lls residuals"
  double crlb_rms_internal = 0;                   // sqrt(trace of the bound), internal scaling
  // |bias| of the least-squares optimum from the model error, internal scaling: in
  // constraint mode the asymmetry and trace of gref_* (ModelErrorBias); 0 in reference
  // mode; absent without gref_*. E |P (x^ - x)|^2 = crlb_rms^2 + bias^2.
  std::optional<double> model_error_bias_internal;
  double predicted_residual_rms_nT_m = 0;         // RMS |delta D|_F over the recording from the bound
};

// Throws InputError for too few samples.
AnalysisReport Analyze(const Recording& rec, const Gradiometer& grad, Mode mode, std::optional<double> sigma_nT,
                       double rank_tol = 1e-7);
std::string ToText(const AnalysisReport& r);
std::string ToJson(const AnalysisReport& r);

// The compensation (comp_percent over rec, vs its gref_*) reached by the projection of
// theta on the identifiable subspace of `id`: what a mode can remove at best when
// theta is the truth.
double AchievableCompPercent(const Recording& rec, const Gradiometer& grad, const Identifiability& id,
                             const Theta& truth);

}  // namespace gradcomp
