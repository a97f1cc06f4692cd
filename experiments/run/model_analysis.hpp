// gradcomp analyze --model NAME for the models other than the coefficients: what a
// recording lets a mode identify of the model's own parameters, from its Jacobian
// (estimators/model_uncertainty.hpp) at the least-squares estimate.
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "estimators/model_uncertainty.hpp"
#include "model/gradiometer.hpp"
#include "model/recording.hpp"

namespace gradcomp {

struct ModelAnalysisReport {
  std::string source, model;
  Mode mode = Mode::kConstraint;  // of a gradiometer model; the others say theirs in settings
  bool uses_gradiometer = true;
  std::vector<std::pair<std::string, std::string>> settings;  // the model's (SettingValues)
  std::size_t samples = 0;
  int dimension = 0;
  std::vector<std::string> parameter_names;
  ModelIdentifiability id;     // at the estimate below
  Eigen::VectorXd estimate;    // the model's parameters (physical units) where J is taken
  std::string estimate_note;   // how the estimate was found (Gauss-Newton from zero)
  double objective = 0;        // F at the estimate: (nT/m)^2 for a gradiometer mode, nT^2 for the others
  double sigma_nT = 0;         // given, or estimated from the residuals
  std::string sigma_source;
  double crlb_rms_internal = 0;  // sqrt(trace) of the bound, the model's internal coordinates
  // With a prior (analyze --prior): its file, the rank of its covariance; id.rank is the
  // rank with the prior, id.data_rank the data's alone, the estimate the MAP and the
  // bound the posterior's.
  std::string prior_source;
  int prior_rank = 0;
  // A model with rows of its own (no gradiometer): the condition number of its design
  // as calibrate reports it (the rows it fits, in the coefficients' units) and what
  // those rows are; NaN for the gradiometer's models.
  double design_condition = std::nan("");
  std::string design_note;
};

// Throws InputError for too few samples or a model that needs what the recording lacks.
// With a prior (estimators/prior.hpp), sigma_nT must be given (it weighs the prior).
ModelAnalysisReport AnalyzeModel(const CalibrationModel& model, const Recording& rec, const Gradiometer& grad,
                                 Mode mode, std::optional<double> sigma_nT, double rank_tol = 1e-7,
                                 const GaussianPrior* prior = nullptr);
std::string ToText(const ModelAnalysisReport& r);
std::string ToJson(const ModelAnalysisReport& r);

}  // namespace gradcomp
