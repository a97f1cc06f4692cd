#include "experiments/run/hull_trial.hpp"

#include <cmath>
#include <fmt/format.h>
#include <limits>

#include "estimators/array_model.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/registry.hpp"
#include "experiments/run/localisation_metric.hpp"
#include "experiments/run/metrics.hpp"

namespace gradcomp {

namespace {

// Each test sample as the window fit sees it (world frame of the simulated poses), its
// readings compensated with theta when given.
std::vector<DipoleFitSample> FitSamples(const std::vector<ArraySample>& test, const HullArrayConfig& hull,
                                        const EarthField& background, const Eigen::VectorXd* theta) {
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& p : hull.positions_m) centroid += p;
  centroid /= static_cast<double>(hull.positions_m.size());
  std::vector<DipoleFitSample> out;
  out.reserve(test.size());
  for (const ArraySample& smp : test) {
    DipoleFitSample f;
    f.b_nT = theta ? CompensateArrayReadings(smp.b_nT, *theta) : smp.b_nT;
    f.background_nT = smp.pose.body_to_ned.transpose() * background.Ned_nT();
    f.body_to_frame = smp.pose.body_to_ned;
    f.origin_m = smp.pose.position_m + smp.pose.body_to_ned * centroid;
    out.push_back(std::move(f));
  }
  return out;
}

class HullEvaluation final : public ModeEvaluation {
 public:
  HullEvaluation(const HullTrial& trial, Mode mode)
      : trial_(trial), model_(trial.geometry(), mode),
        problem_(model_, trial.recording(), 0, trial.calibration_rows()),
        x_true_(problem_.ToInternal(trial.theta_true())), id_(AnalyzeModelIdentifiability(problem_, x_true_)) {
    rank = id_.rank;
    crlb_theta = RelativeModelCrlb(problem_, x_true_, id_, trial.sigma_nT());
    const double truth_id_norm = (id_.projector * x_true_).norm();
    achievable_comp_percent = Compensation(problem_.FromInternal(id_.projector * x_true_), 0).comp_percent;
    // The model error's bias: the minimum-norm estimate from the same rows without noise
    // (y = A x + e: the reference tensor's and the fitted tensor's finite-baseline error
    // e) minus the identifiable truth.
    if (truth_id_norm > 0) {
      const ModelProblem noise_free(model_, trial.noise_free_recording(), 0, trial.calibration_rows());
      EstimatorOptions lls;
      lls.bounds = Bounds::None();  // lls ignores bounds; the model takes no others
      const EstimatorSummary x0 = DefaultRegistry().Create("lls")->Solve(noise_free, lls);
      if (x0.parameters.allFinite())
        bias_theta = (id_.projector * (noise_free.ToInternal(x0.parameters) - x_true_)).norm() / truth_id_norm;
    }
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
  // The header's metrics of coefficients theta (physical units) on the test samples.
  CompensationMetrics Compensation(const Eigen::VectorXd& theta, std::size_t keep) const {
    const ArrayGeometry& g = trial_.geometry();
    const std::vector<ArraySample>& test = trial_.test();
    const bool sees_all = g.Observability().unobservable_combinations.empty();
    return CompensationMetricsOf(
        test.size(),
        [&](std::size_t s) {
          const ArraySample& smp = test[s];
          const Eigen::VectorXd d = g.Differences(smp.b_nT);
          SampleTensors t;
          t.measured = g.FitTensorFromDifferences(d);
          t.compensated = g.FitTensorFromDifferences(d - ArrayInterference(g.sensors(), theta, smp.b_nT[0]));
          t.reference = g.FitTensor(smp.clean_nT);
          // The true tensor where the array sees it all (else its fit has no value for
          // what the geometry cannot see, and the comparison would count that).
          if (sees_all) t.truth = smp.gtrue;
          return t;
        },
        keep);
  }
  const HullTrial& trial_;
  const ArrayCoefficientsModel model_;
  const ModelProblem problem_;
  const Eigen::VectorXd x_true_;
  const ModelIdentifiability id_;
};

}  // namespace

std::vector<Vec3> CompensateArrayReadings(const std::vector<Vec3>& b_nT, const Eigen::VectorXd& theta) {
  const int n = static_cast<int>(b_nT.size());
  const Eigen::VectorXd m = ArrayInterference(n, theta, b_nT[0]);  // Differences' order
  std::vector<Vec3> out = b_nT;
  for (int i = 1; i < n; ++i)
    for (int j = 0; j < 3; ++j) out[static_cast<std::size_t>(i)][j] -= m[(n - 1) * j + i - 1];
  return out;
}

ArrayScenario HullScenario(const ExperimentConfig& cfg) {
  ArrayScenario sc;
  sc.positions_m = cfg.hull->positions_m;
  sc.vehicle = cfg.hull->vehicle;
  sc.background = cfg.scenario.background;
  sc.targets = cfg.scenario.targets;
  sc.trajectory = cfg.scenario.trajectory;
  sc.sigma_nT = cfg.scenario.noise.sigma_nT;
  return sc;
}

HullTrial::HullTrial(const ExperimentConfig& cfg, std::uint64_t seed)
    : hull_(*cfg.hull), cfg_(cfg), ncal_(static_cast<std::size_t>(cfg.calibration.samples)),
      sigma_nT_(cfg.scenario.noise.sigma_nT), loc_before_m_(kNaN), loc_crlb_m_(kNaN) {
  const ArrayScenario sc = HullScenario(cfg);
  const std::vector<ArraySample> samples = SimulateArray(sc, cfg.TotalSamples(), seed);
  all_ = ToArrayRecording(samples, hull_.geometry, cfg.name);
  if (sigma_nT_ > 0) {
    // The same poses without noise (the noise draws from a stream of its own).
    ArrayScenario quiet = sc;
    quiet.sigma_nT = 0;
    noise_free_ = ToArrayRecording(SimulateArray(quiet, cfg.TotalSamples(), seed), hull_.geometry, cfg.name);
  }
  test_.assign(samples.begin() + static_cast<std::ptrdiff_t>(ncal_), samples.end());
  theta_true_ = TrueArrayCoefficients(hull_.vehicle, hull_.positions_m);
  locate_ = cfg.localisation.enabled && !sc.targets.empty() && !test_.empty();
  if (locate_) {
    LocalisationMetricOptions opt;
    opt.window = static_cast<std::size_t>(cfg.localisation.window);
    loc_before_m_ =
        WindowLocalisationError(FitSamples(test_, hull_, sc.background, nullptr), hull_.positions_m, sc.targets.front(),
                                opt)
            .median_m;
    loc_crlb_m_ = WindowLocalisationCrlb(FitSamples(test_, hull_, sc.background, &theta_true_), hull_.positions_m,
                                         sc.targets.front(), sigma_nT_, opt);
  }
}

std::unique_ptr<ModeEvaluation> HullTrial::Evaluate(Mode mode, std::string* failure) const {
  const ArrayCoefficientsModel model(hull_.geometry, mode);
  if (model.EquationsPerSample() == 0) {
    *failure = fmt::format("no equations: the {} array's differences obey no relation the {} mode uses (it sees {})",
                           hull_.geometry.layout_name(), ToString(mode), hull_.geometry.Observability().Describe());
    return nullptr;
  }
  return std::make_unique<HullEvaluation>(*this, mode);
}

double HullTrial::LocalisationAfter_m(const Eigen::VectorXd& theta) const {
  if (!locate_) return kNaN;
  LocalisationMetricOptions opt;
  opt.window = static_cast<std::size_t>(cfg_.localisation.window);
  return WindowLocalisationError(FitSamples(test_, hull_, cfg_.scenario.background, &theta), hull_.positions_m,
                                 cfg_.scenario.targets.front(), opt)
      .median_m;
}

}  // namespace gradcomp
