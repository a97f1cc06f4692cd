#include "experiments/run/quiet_area_prior.hpp"

#include <fmt/format.h>
#include <stdexcept>

#include "estimators/model_uncertainty.hpp"
#include "estimators/registry.hpp"
#include "estimators/sensor_model.hpp"
#include "experiments/run/mode_evaluation.hpp"
#include "model/gradiometer.hpp"
#include "model/recording.hpp"
#include "model/rng.hpp"
#include "model/simulator.hpp"

namespace gradcomp {

namespace {
// The prior's data stream of a trial: apart from the mission's (DeriveSeed of the trial
// seed alone) and from every estimator's (DeriveSeed with the hash of its name).
constexpr std::uint64_t kPriorStream = 0x7072696f72ULL;  // "prior"

// The mode of the quiet-area calibration of `model` (the model a "+prior" mode
// calibrates): reference where the model has it (the quiet area's tensor is known: the
// background's, zero for a uniform field), else integrated (its intensity is known).
Mode QuietAreaMode(const CalibrationModel& model) {
  return model.Supports(Mode::kReference) ? Mode::kReference : Mode::kIntegrated;
}

}  // namespace

double PriorSigma_nT(double sigma_nT) { return sigma_nT > 0 ? sigma_nT : 1.0; }

GaussianPrior QuietAreaPrior(const ExperimentConfig& cfg, Mode mode, std::uint64_t trial_seed) {
  if (!cfg.prior) throw std::logic_error("QuietAreaPrior: the experiment has no [prior]");
  const PriorConfig& pc = *cfg.prior;
  Scenario quiet = cfg.scenario;
  quiet.targets.clear();
  for (std::size_t i = 0; i < 4; ++i) quiet.vehicle.Bh_nT[i] -= pc.hard_iron_drift_nT[i];
  const auto n = static_cast<std::size_t>(pc.samples);
  const std::vector<SimulatedSample> samples = Simulate(quiet, n, DeriveSeed({trial_seed, kPriorStream}));
  Recording rec = ToRecording(samples, cfg.name + " [prior]");
  if (quiet.background.wmm && !quiet.vehicle.scalar) SetModelIntensity(rec, samples);
  const Gradiometer grad = Gradiometer::FromPositions(quiet.positions_m);

  const Mode qmode = QuietAreaMode(ModelForMode(*cfg.calibration.model, mode));
  const std::shared_ptr<const CalibrationModel> model = ModelForMode(*cfg.calibration.model, qmode, quiet);
  const ModelProblem problem(*model, rec, grad, qmode, 0, n);
  EstimatorOptions opt;
  opt.bounds = Bounds::None();
  opt.time_budget_s = cfg.time_budget_s;
  opt.seed = DeriveSeed({trial_seed, kPriorStream, 1});
  const EstimatorSummary sum = DefaultRegistry().Create(pc.estimator)->Solve(problem, opt);
  if (!sum.IsUsable())
    throw std::runtime_error(fmt::format("the [prior] calibration ({} {} on {} quiet-area rows) failed: {}",
                                         pc.estimator, ToString(qmode), n, sum.BriefReport()));
  GaussianPrior prior;
  prior.source = fmt::format("[prior] ({} {} in a quiet area)", pc.estimator, ToString(qmode));
  prior.model = model->Name();
  prior.mean = sum.parameters;
  prior.sigma_nT = PriorSigma_nT(cfg.scenario.noise.sigma_nT);
  prior.covariance = ModelCramerRaoBound(problem, problem.ToInternal(sum.parameters), prior.sigma_nT).covariance;
  return prior;
}

}  // namespace gradcomp
