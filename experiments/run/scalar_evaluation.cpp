#include "experiments/run/scalar_evaluation.hpp"

#include <cmath>
#include <limits>

#include "estimators/model_uncertainty.hpp"
#include "estimators/tolles_lawson_model.hpp"

namespace gradcomp {

namespace {

double StdDev(const Eigen::VectorXd& x) {
  if (x.size() < 2) return kNaN;
  return std::sqrt((x.array() - x.mean()).square().sum() / static_cast<double>(x.size() - 1));
}

class ScalarEvaluation final : public ModeEvaluation {
 public:
  ScalarEvaluation(const CalibrationModel& model, const ModeData& d)
      : d_(d), model_(model), problem_(model, d.all, 0, d.ncal), truth_(d.test.has_fref),
        x_true_(problem_.ToInternal(model.TrueParameters(d.vehicle))),
        id_(AnalyzeModelIdentifiability(problem_, x_true_)) {
    rank = id_.rank;
    condition_number = problem_.rows().condition_number;
    const auto* tl = dynamic_cast<const TollesLawsonModelImpl*>(&model);
    // No bound: the filtered fit sees coloured noise and its design carries the noise
    // of b1'; unfiltered, the fit carries the earth's field (no truth to compare with).
    crlb_theta = kNaN;
    if (tl && tl->settings().filter) {
      const TlModelSettings& s = tl->settings();
      const double fs = TollesLawsonModelImpl::SampleRate(d.test, 0, d.test.rows);
      band_ = DesignButterworth(s.filter_order, s.band_low_hz, s.band_high_hz, fs);
      trim_ = static_cast<Eigen::Index>(s.trim);
    }
    f_ = Eigen::Map<const Eigen::VectorXd>(d.test.f_nT.data(), static_cast<Eigen::Index>(d.test.rows));
    if (truth_) f_ -= Eigen::Map<const Eigen::VectorXd>(d.test.fref_nT.data(), f_.size());
    before_nT = StdDev(f_);
    before_band_nT = BandStd(f_);
    achievable_comp_percent =
        truth_ ? CompPercent(model_.ScalarInterference(problem_.FromInternal(id_.projector * x_true_), d.test))
               : kNaN;
  }
  EstimatorSummary Solve(Estimator& est, const EstimatorOptions& opt) const override {
    return est.Solve(problem_, opt);
  }
  void Metrics(const EstimatorSummary& sum, std::size_t keep, TrialRow& row, std::vector<double>& before,
               std::vector<double>& after) const override {
    const Eigen::VectorXd after_f = f_ - model_.ScalarInterference(sum.parameters, d_.test);
    row.f_before_nT = before_nT;
    row.f_before_band_nT = before_band_nT;
    row.f_after_nT = StdDev(after_f);
    row.f_after_band_nT = BandStd(after_f);
    row.condition_number = condition_number;
    row.comp_percent = truth_ ? 100.0 * (1.0 - row.f_after_nT / before_nT) : kNaN;
    row.before_nT_m = row.after_nT_m = row.after_true_nT_m = kNaN;  // no tensor
    if (truth_) {
      const Eigen::VectorXd e = problem_.ToInternal(sum.parameters) - x_true_;
      const double n = x_true_.norm(), np = (id_.projector * x_true_).norm();
      row.theta_err = n > 0 ? e.norm() / n : e.norm();
      row.theta_err_identifiable = np > 0 ? (id_.projector * e).norm() / np : (id_.projector * e).norm();
      row.efficiency = crlb_theta > 0 && row.theta_err_identifiable > 0
                           ? crlb_theta * crlb_theta / (row.theta_err_identifiable * row.theta_err_identifiable)
                           : kNaN;
    } else {
      row.theta_err = row.theta_err_identifiable = row.efficiency = kNaN;
    }
    // Per sample: |f - fref| (or f) and the compensated value, means removed.
    const std::size_t n = std::min<std::size_t>(keep, static_cast<std::size_t>(f_.size()));
    const double mb = f_.mean(), ma = after_f.mean();
    for (std::size_t s = 0; s < n; ++s) {
      before.push_back(std::fabs(f_[static_cast<Eigen::Index>(s)] - mb));
      after.push_back(std::fabs(after_f[static_cast<Eigen::Index>(s)] - ma));
    }
  }

 private:
  double CompPercent(const Eigen::VectorXd& interference) const {
    return 100.0 * (1.0 - StdDev(f_ - interference) / before_nT);
  }
  // Std of x in the model's pass band (NaN for an unfiltered model or too short a test set).
  double BandStd(const Eigen::VectorXd& x) const {
    if (band_.sections.empty() || x.size() <= 2 * trim_ + 2) return kNaN;
    try {
      const Eigen::VectorXd y = FiltFilt(band_, x);
      return StdDev(y.segment(trim_, y.size() - 2 * trim_));
    } catch (const InputError&) {  // shorter than the filter's extension
      return kNaN;
    }
  }
  const ModeData& d_;
  const CalibrationModel& model_;
  const ModelProblem problem_;
  const bool truth_;
  const Eigen::VectorXd x_true_;
  const ModelIdentifiability id_;
  Butterworth band_;
  Eigen::Index trim_ = 0;
  Eigen::VectorXd f_;  // f - fref (truth) or f, on the test rows
  double condition_number = kNaN, before_nT = kNaN, before_band_nT = kNaN;
};

}  // namespace

std::unique_ptr<ModeEvaluation> EvaluateScalarModel(const CalibrationModel& model, const ModeData& data) {
  return std::make_unique<ScalarEvaluation>(model, data);
}

}  // namespace gradcomp
