// What one trial needs of a calibration model on one mode: the data's rank, the bound,
// the best compensation the mode allows, the solve, and the metrics of an estimate.
// The coefficients model keeps the seed's closed forms (uncertainty.hpp) and is
// bit-identical to the harness before models; every other model goes through the
// model interface (model_uncertainty.hpp).
#pragma once

#include <limits>
#include <memory>
#include <vector>

#include "estimators/calibration_model.hpp"
#include "estimators/estimator.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/prior.hpp"
#include "experiments/results/columns.hpp"
#include "experiments/run/metrics.hpp"
#include "model/compensation.hpp"
#include "model/gradiometer.hpp"
#include "model/recording.hpp"
#include "model/simulator.hpp"
#include "model/vehicle.hpp"

namespace gradcomp {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();  // a metric without a value

struct ModeData {
  const Recording& all;   // calibration rows [0, ncal), then the test rows
  const Recording& test;  // the test rows
  const Gradiometer& grad;
  const Vehicle& vehicle;  // the truth
  std::size_t ncal = 0;
  double sigma_nT = 0;
  double f_sigma_nT = 0;  // the scalar magnetometer's noise (models without a gradiometer)
};

class ModeEvaluation {
 public:
  virtual ~ModeEvaluation() = default;
  int rank = -1;
  double crlb_theta = 0, achievable_comp_percent = 0;
  double bias_theta = std::numeric_limits<double>::quiet_NaN();  // TrialRow::bias_theta
  virtual EstimatorSummary Solve(Estimator& est, const EstimatorOptions& opt) const = 0;
  // Fills the compensation and parameter-error columns of a usable estimate and keeps
  // the first `keep` per-sample norms.
  virtual void Metrics(const EstimatorSummary& sum, std::size_t keep, TrialRow& row, std::vector<double>& before,
                       std::vector<double>& after) const = 0;
};

// The compensation columns of a row and the per-sample norms (metrics.hpp).
void SetCompensation(const CompensationMetrics& m, TrialRow& row, std::vector<double>& before,
                     std::vector<double>& after);
// theta_err, theta_err_identifiable (on the range of `projector`) and efficiency of an
// estimate x against x_true, both in a model's internal coordinates.
void SetParameterErrors(const Eigen::VectorXd& x, const Eigen::VectorXd& x_true, const Eigen::MatrixXd& projector,
                        double crlb_theta, TrialRow& row);

// The bound on the identifiable part of the truth, relative as theta_err_identifiable:
// sqrt(trace of the model's Cramer-Rao bound at x_true) / |P x_true| (NaN when the truth
// has no identifiable part). P: id.projector.
double RelativeModelCrlb(const ModelProblem& p, const Eigen::VectorXd& x_true, const ModelIdentifiability& id,
                         double sigma_nT);

// The model a trial's mode calibrates (estimators/sensor_model.hpp's ModelForMode): in
// the scalar mode the sensors' own models, reading the simulated scalar magnetometer's
// f_nT, or without one the scenario's intensity (a quiet area of known intensity).
std::shared_ptr<const CalibrationModel> ModelForMode(const CalibrationModel& model, Mode mode,
                                                    const Scenario& scenario);

// Models without a gradiometer (tolles-lawson) go to run/scalar_evaluation.hpp; `mode`
// is then not used. With a prior (a "+prior" mode, run/quiet_area_prior.hpp) every
// model, the coefficients too, goes through the model interface with the prior attached
// (weighed at PriorSigma_nT of the data's sigma): the solve is the MAP, rank and bound
// are the posterior's, and bias_theta is NaN.
std::unique_ptr<ModeEvaluation> EvaluateMode(const CalibrationModel& model, Mode mode, const ModeData& data,
                                             const GaussianPrior* prior = nullptr);

}  // namespace gradcomp
