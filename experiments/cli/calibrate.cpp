#include <fmt/format.h>
#include <cmath>
#include <optional>

#include "estimators/calibration_model.hpp"
#include "estimators/lls.hpp"
#include "estimators/registry.hpp"
#include "estimators/uncertainty.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "experiments/results/output_guard.hpp"
#include "experiments/cli/commands.hpp"
#include "experiments/config/config.hpp"

namespace gradcomp::cli {

namespace {
struct CalibrateArgs {
  std::string recording, array, mode, estimator, bounds = "paper", out, model = "coefficients";
  std::optional<long long> seed, max_iterations, max_evaluations, samples, first;
  std::optional<double> time_budget_s, sigma;
  std::vector<std::string> settings;
};

// Fewest samples that give the 4x4 Gram matrix full rank (both modes).
constexpr long long kMinSamples = 4;

}  // namespace

// calibrate for a model other than the coefficients (calibrate_model.cpp).
int RunModelCalibration(const CalibrationModel& model, Mode mode, const Recording& rec, const Gradiometer& grad,
                        const std::string& recording, const std::string& estimator, const std::string& bounds,
                        const std::string& out, std::optional<double> sigma, Estimator& est, std::size_t first,
                        std::size_t count, EstimatorOptions opt);

Settings ParseSettings(const std::vector<std::string>& kv) {
  Settings s;
  for (const auto& item : kv) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      throw InputError(fmt::format("--set '{}': expected KEY=VALUE", item));
    s.Set(item.substr(0, eq), item.substr(eq + 1));
  }
  return s;
}

Runner AddCalibrate(CLI::App& app) {
  auto a = std::make_shared<CalibrateArgs>();
  CLI::App* sub = app.add_subcommand("calibrate", "Estimate the compensation coefficients k, b from a recording");
  sub->add_option("recording", a->recording, "Recording CSV")->required();
  sub->add_option("--array", a->array, "TOML file with an [array] table (an experiment file works)")->required();
  sub->add_option("--mode", a->mode, "constraint (seed eq. 19-21) or reference (gref_* or zero)")->required();
  sub->add_option("--estimator", a->estimator, "Estimator name (see `gradcomp estimators`)")->required();
  sub->add_option("--bounds", a->bounds,
                  "paper (0<=k<=0.01, 0<=b<=10 nT; coefficients model only) or none (default for other models)")
      ->capture_default_str();
  sub->add_option("--model", a->model, "Calibration model (see `gradcomp models`)")->capture_default_str();
  sub->add_option("--out", a->out, "Coefficients JSON to write")->required();
  sub->add_option("--seed", a->seed, "Seed of stochastic estimators (default 1)");
  sub->add_option("--max-iterations", a->max_iterations, "Iteration/generation limit (0: estimator default)");
  sub->add_option("--max-evaluations", a->max_evaluations, "Evaluation limit (0: estimator default)");
  sub->add_option("--time-budget", a->time_budget_s, "Time budget of the solve in seconds (default 60)");
  sub->add_option("--first", a->first, "First row used (0-based, default 0)");
  sub->add_option("--samples", a->samples, "Number of rows used (default: all from --first)");
  sub->add_option("--set", a->settings, "Estimator setting KEY=VALUE (repeatable)");
  sub->add_option("--sigma", a->sigma,
                  "Sensor noise sigma (nT) for the coefficient uncertainty (default: estimated from the residuals)");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    RefuseOverwrite({"--out", a->out}, {{"the recording", a->recording}, {"--array", a->array}});
    const Mode mode = ModeFromString(a->mode);
    const CalibrationModel& model = ModelByName(a->model);
    if (model.Name() != "coefficients" && sub->count("--bounds") == 0) a->bounds = "none";
    if (model.Name() != "coefficients") model.BoundsPreset(a->bounds);  // InputError for an unsupported preset
    const BoundsChoice bounds_choice = BoundsChoiceFromString(a->bounds);
    const EstimatorRegistry& reg = DefaultRegistry();
    auto est = reg.Create(a->estimator);
    const Gradiometer grad = LoadArray(a->array);
    const Recording rec = ReadRecordingCsv(a->recording);
    const long long first = a->first.value_or(0);
    if (first < 0 || static_cast<std::size_t>(first) >= rec.rows)
      throw InputError(fmt::format("--first {}: expected a row index from 0 to {}", first, rec.rows - 1));
    const long long available = static_cast<long long>(rec.rows) - first;
    const long long count = a->samples.value_or(available);
    if (count < 1 || count > available)
      throw InputError(fmt::format("--samples {}: expected 1 to {} rows", count, available));
    if (count < kMinSamples)
      throw InputError(fmt::format("{}: {} sample(s) given; {} mode needs at least {} samples (4 unknowns per "
                                   "coefficient group: phi = [B1', 1])",
                                   a->recording, count, ToString(mode), kMinSamples));
    if (mode == Mode::kReference && !rec.has_gref)
      fmt::print(stderr,
                 "gradcomp: warning: {} has no gref_* columns: reference mode assumes a zero reference "
                 "tensor (a magnetically quiet area)\n",
                 a->recording);
    const CalibrationProblem problem(rec, grad, mode, static_cast<std::size_t>(first),
                                     static_cast<std::size_t>(count));
    EstimatorOptions opt;
    opt.bounds = BoundsOf(bounds_choice);
    opt.settings = ParseSettings(a->settings);
    if (a->seed) {
      if (*a->seed < 0) throw InputError("--seed: expected a non-negative integer");
      opt.seed = static_cast<std::uint64_t>(*a->seed);
    }
    if (a->max_iterations) opt.max_iterations = *a->max_iterations;
    if (a->max_evaluations) opt.max_evaluations = *a->max_evaluations;
    if (a->time_budget_s) opt.time_budget_s = *a->time_budget_s;
    est->CheckOptions(opt);  // every setting typed and checked before solving
    if (model.Name() != "coefficients")
      return RunModelCalibration(model, mode, rec, grad, a->recording, a->estimator, a->bounds, a->out, a->sigma, *est,
                                 static_cast<std::size_t>(first), static_cast<std::size_t>(count), opt);
    const EstimatorSummary sum = est->Solve(problem, opt);
    const int rank = SolveLeastSquaresMinNorm(problem).rank;
    if (a->sigma && !(*a->sigma >= 0)) throw InputError("--sigma: expected a non-negative number of nT");

    CoefficientsFile c;
    c.positions_m = grad.positions_m();
    c.coefficients = Coefficients::FromTheta(sum.theta);
    c.mode = ToString(mode);
    c.estimator = a->estimator;
    c.status = ToString(sum.status);
    c.message = sum.message;
    c.bounds = ToString(bounds_choice);
    c.source = a->recording;
    c.samples = count;
    c.objective = sum.objective;
    c.rank = rank;
    c.iterations = sum.iterations;
    c.evaluations = sum.evaluations;
    c.solve_time_s = sum.solve_time_s;
    // Uncertainty of the identifiable combinations for white sensor noise.
    c.sigma_nT = a->sigma ? *a->sigma : EstimateSigma(problem, sum.theta, rank);
    c.sigma_source = a->sigma ? "given (--sigma)" : "estimated from the residuals of these coefficients";
    if (std::isfinite(c.sigma_nT)) {
      c.has_uncertainty = true;
      c.covariance = CramerRaoBound(problem, c.sigma_nT).covariance_theta;
    }
    if (!sum.IsUsable()) {
      fmt::print(stderr, "gradcomp: estimator {} failed: {}\n", a->estimator, sum.BriefReport());
      return 1;
    }
    WriteCoefficients(a->out, c);
    fmt::print("{} {}: {} samples, rank {} of 36, F = {:.6g}, {} iterations, {:.3g} s, {}\n", a->estimator,
               ToString(mode), count, rank, sum.objective, sum.iterations, sum.solve_time_s, ToString(sum.status));
    return 0;
  };
}

}  // namespace gradcomp::cli
