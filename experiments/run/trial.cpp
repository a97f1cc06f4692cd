#include "experiments/run/trial.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <optional>
#include <stdexcept>

#include "estimators/registry.hpp"
#include "estimators/uncertainty.hpp"
#include "experiments/run/analysis.hpp"
#include "experiments/run/hull_trial.hpp"
#include "experiments/run/localisation_metric.hpp"
#include "experiments/run/mode_evaluation.hpp"
#include "experiments/run/metrics.hpp"
#include "experiments/run/quiet_area_prior.hpp"
#include "model/rng.hpp"

namespace gradcomp {

namespace {

std::uint64_t NameHash(const std::string& s) {  // FNV-1a
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

}  // namespace

std::uint64_t TrialSeed(std::uint64_t experiment_seed, long long point, long long repetition) {
  return DeriveSeed({experiment_seed, static_cast<std::uint64_t>(point), static_cast<std::uint64_t>(repetition)});
}

TrialOutput RunTrial(const SweepPoint& pt, long long rep, const std::vector<EstimatorSpec>& specs,
                     std::size_t per_sample_count) {
  const ExperimentConfig& cfg = pt.config;
  const std::uint64_t seed = TrialSeed(cfg.seed, static_cast<long long>(pt.index), rep);
  const std::size_t ncal = static_cast<std::size_t>(cfg.calibration.samples);
  const std::size_t ntest = static_cast<std::size_t>(cfg.calibration.test_samples);
  // The data: the simulator's (the seed's vehicle, or the hull's array of [[source]]),
  // or the same rows of a file in every trial ([recording]).
  const std::unique_ptr<HullTrial> hull = cfg.hull ? std::make_unique<HullTrial>(cfg, seed) : nullptr;
  const bool seed_vehicle = !cfg.recording && !hull;
  const std::vector<SimulatedSample> simulated =
      seed_vehicle ? Simulate(cfg.scenario, ncal + ntest, seed) : std::vector<SimulatedSample>{};
  Recording simulated_rec = seed_vehicle ? ToRecording(simulated, cfg.name) : Recording{};
  // A survey over the World Magnetic Model: the model's intensity per row for the
  // scalar and integrated modes (ModelForMode gives them no constant then).
  if (seed_vehicle && cfg.scenario.background.wmm && !cfg.scenario.vehicle.scalar)
    SetModelIntensity(simulated_rec, simulated);
  const Recording& all = cfg.recording ? *cfg.recording->data : hull ? hull->recording() : simulated_rec;
  const Recording test = all.Slice(ncal, ntest);
  const CalibrationModel& model = *cfg.calibration.model;
  // The localisation metric: the uncompensated error and the bound once per trial.
  const std::vector<SimulatedSample> test_samples(
      simulated.begin() + static_cast<std::ptrdiff_t>(std::min(ncal, simulated.size())), simulated.end());
  const bool locate = hull ? hull->Locates()
                           : cfg.localisation.enabled && !cfg.scenario.targets.empty() && ntest > 0 &&
                                 seed_vehicle && (model.UsesGradiometer() || model.CarriesArray());
  LocalisationMetricOptions loc_opt;
  loc_opt.window = static_cast<std::size_t>(cfg.localisation.window);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double loc_before = !locate ? nan
                            : hull  ? hull->LocalisationBefore_m()
                                    : MedianLocalisationError(test_samples, cfg.scenario, nullptr, loc_opt).median_m;
  const double loc_crlb = !locate ? nan : hull ? hull->LocalisationCrlb_m() : LocalisationCrlb(test_samples, cfg.scenario, loc_opt);
  const Gradiometer grad = Gradiometer::FromPositions(cfg.scenario.positions_m);
  const EstimatorRegistry& reg = DefaultRegistry();
  const ModeData data{all, test, grad, cfg.scenario.vehicle, ncal, cfg.scenario.noise.sigma_nT,
                      cfg.scenario.noise.f_sigma_nT};

  TrialOutput out;
  for (std::size_t mi = 0; mi < cfg.calibration.modes.size(); ++mi) {
    const TrialMode trial_mode = cfg.calibration.modes[mi];
    const Mode mode = trial_mode.mode;
    // When the mode cannot be evaluated (a "+prior" mode whose quiet-area calibration
    // failed, a mode without equations on the hull's array), every estimator's row of
    // the mode fails, saying why.
    std::string failure;
    // The mode's model outlives its evaluation, which refers to it.
    std::shared_ptr<const CalibrationModel> mode_model;
    std::unique_ptr<ModeEvaluation> eval;
    if (hull) {
      eval = hull->Evaluate(mode, &failure);
    } else {
      mode_model = ModelForMode(model, mode, cfg.scenario);
      // A "+prior" mode: the quiet-area calibration first.
      std::optional<GaussianPrior> prior;
      if (trial_mode.prior) {
        try {
          prior = QuietAreaPrior(cfg, mode, seed);
        } catch (const std::runtime_error& e) {
          failure = e.what();
        }
      }
      if (failure.empty()) eval = EvaluateMode(*mode_model, mode, data, prior ? &*prior : nullptr);
    }
    for (std::size_t ei = 0; ei < specs.size(); ++ei) {
      const EstimatorSpec& spec = specs[ei];
      EstimatorOptions opt = spec.options;
      opt.seed = DeriveSeed({seed, NameHash(spec.name)});
      TrialRow row;
      row.point = static_cast<long long>(pt.index);
      row.repetition = rep;
      row.mode_order = static_cast<int>(mi);
      row.estimator_order = static_cast<int>(ei);
      row.mode = trial_mode;
      row.estimator = spec.name;
      row.seed = fmt::format("{}", seed);
      row.estimator_seed = fmt::format("{}", opt.seed);
      row.samples = static_cast<long long>(ncal);
      if (eval) {
        row.rank = eval->rank;
        row.crlb_theta = eval->crlb_theta;
        row.bias_theta = eval->bias_theta;
        row.achievable_comp_percent = eval->achievable_comp_percent;
      } else {
        row.crlb_theta = row.bias_theta = row.achievable_comp_percent = nan;
      }
      row.loc_before_m = loc_before;
      row.loc_crlb_m = loc_crlb;
      EstimatorSummary sum;
      if (!eval) {
        sum.status = SolveStatus::kFailed;
        sum.message = failure;
      } else {
        try {
          sum = eval->Solve(*reg.Create(spec.name), opt);
        } catch (const std::exception& e) {  // invalid settings found late: record, go on
          sum = EstimatorSummary{};
          sum.status = SolveStatus::kFailed;
          sum.message = e.what();
        }
      }
      row.status = sum.status;
      row.message = sum.message;
      row.iterations = sum.iterations;
      row.evaluations = sum.evaluations;
      row.solve_s = sum.solve_time_s;
      row.objective = sum.objective;
      if (sum.IsUsable()) {
        std::vector<double> before, after;
        eval->Metrics(sum, per_sample_count, row, before, after);
        // Localisation from the readings compensated with the k, b the estimate implies
        // (the hull's: its per-baseline coefficients).
        const Coefficients estimate = Coefficients::FromTheta(sum.theta);
        if (locate)
          row.loc_after_m = hull ? hull->LocalisationAfter_m(sum.parameters)
                                 : MedianLocalisationError(test_samples, cfg.scenario, &estimate, loc_opt).median_m;
        for (std::size_t s = 0; s < before.size(); ++s)
          out.per_sample.push_back(
              {row.mode_order, row.estimator_order, row.mode, row.estimator, static_cast<int>(s), before[s], after[s]});
      } else {
        row.comp_percent = row.comp_frobenius_percent = row.before_nT_m = row.after_nT_m = row.after_true_nT_m = nan;
        row.theta_err = row.theta_err_identifiable = row.efficiency = nan;
      }
      out.rows.push_back(std::move(row));
    }
  }
  return out;
}

}  // namespace gradcomp
