#include "experiments/run/mode_evaluation.hpp"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "estimators/estimator.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/sensor_model.hpp"
#include "estimators/uncertainty.hpp"
#include "experiments/run/analysis.hpp"
#include "experiments/run/metrics.hpp"
#include "experiments/run/quiet_area_prior.hpp"
#include "experiments/run/scalar_evaluation.hpp"

namespace gradcomp {

namespace {

double Efficiency(double crlb, double err) { return err > 0 && crlb > 0 ? crlb * crlb / (err * err) : kNaN; }

// The seed's coefficients: closed forms on the 4x4 Gram and 9x9 Q (uncertainty.hpp).
class CoefficientsEvaluation final : public ModeEvaluation {
 public:
  CoefficientsEvaluation(Mode mode, const ModeData& d)
      : d_(d), problem_(d.all, d.grad, mode, 0, d.ncal), id_(AnalyzeIdentifiability(problem_)),
        truth_(TrueCoefficients(d.vehicle).ToTheta()) {
    rank = id_.rank;
    // The bound on the identifiable coefficients (relative, as theta_err_identifiable)
    // and the best compensation this mode can reach.
    const double truth_id_norm = CalibrationProblem::ToInternal(ProjectTheta(id_, truth_)).norm();
    crlb_theta = truth_id_norm > 0 ? std::sqrt(CramerRaoBound(problem_, d.sigma_nT).mse_internal) / truth_id_norm
                                   : kNaN;
    achievable_comp_percent = AchievableCompPercent(d.test, d.grad, id_, truth_);
    // The model error of the calibration rows: their reference tensor (the simulated
    // external field's difference tensor), which the constraint mode assumes symmetric
    // and traceless.
    if (d.all.has_gref && truth_id_norm > 0) {
      std::vector<Mat3> g_ext(d.ncal);
      for (std::size_t s = 0; s < d.ncal; ++s) g_ext[s] = d.all.Gref(s);
      bias_theta = ModelErrorBias(problem_, g_ext).norm() / truth_id_norm;
    }
  }
  EstimatorSummary Solve(Estimator& est, const EstimatorOptions& opt) const override {
    return est.Solve(problem_, opt);
  }
  void Metrics(const EstimatorSummary& sum, std::size_t keep, TrialRow& row, std::vector<double>& before,
               std::vector<double>& after) const override {
    SetCompensation(EvaluateCompensation(d_.test, d_.grad, Coefficients::FromTheta(sum.theta), keep), row, before,
                    after);
    row.theta_err = ThetaError(sum.theta, truth_);
    row.theta_err_identifiable = ThetaErrorIdentifiable(id_, sum.theta, truth_);
    row.efficiency = Efficiency(crlb_theta, row.theta_err_identifiable);
  }

 private:
  const ModeData& d_;
  const CalibrationProblem problem_;
  const Identifiability id_;
  const Theta truth_;
};

// Any other model: identifiability and bound from its Jacobian at the true parameters
// (model_uncertainty.hpp); parameter errors in its internal coordinates; compensation
// through the model (eddy terms need dB1'/dt of the test rows from their t).
class ModelEvaluation final : public ModeEvaluation {
 public:
  ModelEvaluation(const CalibrationModel& model, Mode mode, const ModeData& d, const GaussianPrior* prior)
      : d_(d), model_(model), problem_(model, d.all, d.grad, mode, 0, d.ncal),
        x_true_(problem_.ToInternal(model.TrueParameters(d.vehicle))) {
    if (prior) AttachPrior(problem_, *prior, PriorSigma_nT(d.sigma_nT));
    id_ = AnalyzeModelIdentifiability(problem_, x_true_);
    if (model.NeedsRate()) rate_ = ReferenceRate(d.test);
    rank = id_.rank;
    crlb_theta = RelativeModelCrlb(problem_, x_true_, id_, d.sigma_nT);
    // The truth projected on the identifiable subspace: what the mode allows, for an
    // affine model. A nonlinear model's projection in its coordinates means nothing
    // of the kind (NaN).
    achievable_comp_percent =
        model.Affine() ? Compensation(problem_.FromInternal(id_.projector * x_true_), 0).comp_percent : kNaN;
  }
  EstimatorSummary Solve(Estimator& est, const EstimatorOptions& opt) const override {
    return est.Solve(problem_, opt);
  }
  void Metrics(const EstimatorSummary& sum, std::size_t keep, TrialRow& row, std::vector<double>& before,
               std::vector<double>& after) const override {
    SetCompensation(Compensation(sum.parameters, keep), row, before, after);
    SetParameterErrors(problem_.ToInternal(sum.parameters), x_true_, id_.projector, crlb_theta, row);
  }

 private:
  CompensationMetrics Compensation(const Eigen::VectorXd& p, std::size_t keep) const {
    return EvaluateCompensation(
        d_.test, d_.grad,
        [&](std::size_t s, const Mat3& gm, const Vec3& b1) {
          return model_.Compensate(p, gm, b1, rate_.empty() ? Vec3::Zero() : rate_[s], d_.grad.a());
        },
        keep);
  }
  const ModeData& d_;
  const CalibrationModel& model_;
  ModelProblem problem_;  // the prior attached in the constructor, then not changed
  const Eigen::VectorXd x_true_;
  ModelIdentifiability id_;
  std::vector<Vec3> rate_;
};

}  // namespace

void SetCompensation(const CompensationMetrics& m, TrialRow& row, std::vector<double>& before,
                     std::vector<double>& after) {
  row.comp_percent = m.comp_percent;
  row.comp_frobenius_percent = m.comp_frobenius_percent;
  row.before_nT_m = m.before_nT_m;
  row.after_nT_m = m.after_nT_m;
  row.after_true_nT_m = m.after_true_nT_m;
  before = m.before_each;
  after = m.after_each;
}

double RelativeModelCrlb(const ModelProblem& p, const Eigen::VectorXd& x_true, const ModelIdentifiability& id,
                         double sigma_nT) {
  const double truth_id_norm = (id.projector * x_true).norm();
  return truth_id_norm > 0 ? std::sqrt(ModelCramerRaoBound(p, x_true, sigma_nT).mse_internal) / truth_id_norm : kNaN;
}

void SetParameterErrors(const Eigen::VectorXd& x, const Eigen::VectorXd& x_true, const Eigen::MatrixXd& projector,
                        double crlb_theta, TrialRow& row) {
  const Eigen::VectorXd e = x - x_true;
  const double n = x_true.norm(), np = (projector * x_true).norm();
  row.theta_err = n > 0 ? e.norm() / n : e.norm();
  row.theta_err_identifiable = np > 0 ? (projector * e).norm() / np : (projector * e).norm();
  row.efficiency = Efficiency(crlb_theta, row.theta_err_identifiable);
}

std::shared_ptr<const CalibrationModel> ModelForMode(const CalibrationModel& model, Mode mode,
                                                    const Scenario& scenario) {
  const CalibrationModel& m = ModelForMode(model, mode);
  // Not owned: the registry's models and the configured model outlive every trial.
  std::shared_ptr<const CalibrationModel> out(std::shared_ptr<const CalibrationModel>(), &m);
  if (m.CarriesArray()) {
    // Its mode is a setting: the trial's.
    Settings s;
    for (const auto& [key, value] : m.SettingValues())
      if (key != "mode") s.Set(key, value);
    s.Set("mode", ToString(mode));
    out = m.Configure(s);
  } else if (&m == &SensorModel() && !scenario.vehicle.scalar && !scenario.background.wmm) {
    // No scalar magnetometer: the simulated area's intensity, as in a quiet area (over
    // the World Magnetic Model the trial's rows carry the model's, SetModelIntensity).
    Settings s;
    s.Set("intensity_nT", fmt::format("{}", scenario.background.intensity_nT));
    out = m.Configure(s);
  }
  return out;
}

std::unique_ptr<ModeEvaluation> EvaluateMode(const CalibrationModel& model, Mode mode, const ModeData& data,
                                             const GaussianPrior* prior) {
  if (!model.UsesGradiometer() && !model.CarriesArray()) return EvaluateScalarModel(model, data);
  if (model.ParametersAreTheta() && prior == nullptr)
    return std::make_unique<CoefficientsEvaluation>(mode, data);
  return std::make_unique<ModelEvaluation>(model, mode, data, prior);
}

}  // namespace gradcomp
