// gradcomp calibrate: the command line of the calibration use case
// (experiments/usecase/calibrate.hpp): parse, call, write, print.
#include <fmt/format.h>

#include <optional>

#include "experiments/cli/commands.hpp"
#include "experiments/config/config.hpp"
#include "experiments/usecase/calibrate.hpp"

namespace gradcomp::cli {

namespace {
struct CalibrateArgs {
  RecordingInput recording;
  std::string array, mode, estimator, bounds, out, model = "coefficients", prior;
  std::optional<std::string> seed;
  std::optional<long long> max_iterations, max_evaluations, samples, first;
  std::optional<double> time_budget_s, sigma, intensity_nT, function_tolerance, parameter_tolerance;
  std::vector<std::string> settings;
  bool wmm_intensity = false;
};

CalibrationRequest RequestOf(const CalibrateArgs& a) {
  CalibrationRequest q;
  q.recording = a.recording;
  q.model = a.model;
  q.settings = ParseSettings(a.settings);
  q.intensity_nT = a.intensity_nT;
  q.intensity_from_wmm = a.wmm_intensity;
  q.mode = a.mode;
  q.array.path = a.array;
  q.estimator = a.estimator;
  q.bounds = a.bounds;
  if (a.seed) q.seed = ParseSeed(*a.seed, "--seed");
  q.max_iterations = a.max_iterations;
  q.max_evaluations = a.max_evaluations;
  q.first = a.first;
  q.samples = a.samples;
  q.time_budget_s = a.time_budget_s;
  q.function_tolerance = a.function_tolerance;
  q.parameter_tolerance = a.parameter_tolerance;
  q.sigma_nT = a.sigma;
  q.prior = a.prior;
  return q;
}
}  // namespace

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
  AddRecordingOptions(*sub, a->recording);
  sub->add_option("--array", a->array,
                  "TOML file with an [array] table (an experiment file works); required unless the model uses no "
                  "array (tolles-lawson)");
  sub->add_option("--mode", a->mode,
                  "constraint (seed eq. 19-21), reference (gref_* or zero), scalar (the field's magnitude: "
                  "f1_nT..f4_nT, f_nT or --intensity-nT, and vector matching) or integrated (the magnitude and the "
                  "seed's eq. 19-20 on the corrected fields); the last two calibrate the sensors' own models; "
                  "required unless the model uses no gradiometer (tolles-lawson)");
  sub->add_option("--intensity-nT", a->intensity_nT,
                  "Scalar and integrated modes: the field's magnitude (nT) of a quiet area, for recordings without "
                  "f_nT or f1_nT..f4_nT");
  sub->add_flag("--wmm-intensity", a->wmm_intensity, kWmmIntensityHelp);
  sub->add_option("--estimator", a->estimator, "Estimator name (see `gradcomp estimators`)")->required();
  sub->add_option("--bounds", a->bounds,
                  "none (default) or paper (the seed's eq. 21 box 0<=k<=0.01, 0<=b<=10 nT; coefficients model only); the "
                  "bounds used (none for estimators that ignore bounds, box for those that need one) are printed and "
                  "recorded");
  sub->add_option("--model", a->model, "Calibration model (see `gradcomp models`)")->capture_default_str();
  sub->add_option("--out", a->out, "Coefficients JSON to write")->required();
  sub->add_option("--seed", a->seed, "Seed of stochastic estimators, 0 to 2^64 - 1 (default 1)");
  sub->add_option("--max-iterations", a->max_iterations, "Iteration/generation limit (0: estimator default)");
  sub->add_option("--max-evaluations", a->max_evaluations, "Evaluation limit (0: estimator default)");
  sub->add_option("--time-budget", a->time_budget_s, "Time budget of the solve in seconds (default 60)");
  sub->add_option("--function-tolerance", a->function_tolerance,
                  "Relative change of F that stops a local solve (default 1e-14; experiment key function_tolerance)");
  sub->add_option("--parameter-tolerance", a->parameter_tolerance,
                  "Relative change of the parameters that stops a local solve (default 1e-12; experiment key "
                  "parameter_tolerance)");
  sub->add_option("--first", a->first, "First row used (0-based, default 0)");
  sub->add_option("--samples", a->samples, "Number of rows used (default: all from --first)");
  sub->add_option("--set", a->settings,
                  "Estimator or model setting KEY=VALUE (repeatable; the model's keys, e.g. tolles-lawson's terms, "
                  "go to the model, the rest to the estimator)");
  sub->add_option("--sigma", a->sigma,
                  "Sensor noise sigma (nT) for the coefficient uncertainty (default: estimated from the residuals; "
                  "with --prior: the prior's sigma_nT)");
  sub->add_option("--prior", a->prior,
                  "Coefficients JSON of an earlier calibration (same model and array, with its uncertainty): the "
                  "maximum a-posteriori estimate combining it with this recording (the data's noise sigma weighs "
                  "them: --sigma, else the prior's)");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    const Calibration c = Calibrate(RequestOf(*a), Console());
    if (!c.usable) {
      fmt::print(stderr, "gradcomp: {}\n", c.failure);
      return kExitInternal;
    }
    WriteCoefficients(a->out, c.file);
    fmt::print("{}\n", c.summary);
    return kExitOk;
  };
}

}  // namespace gradcomp::cli
