// gradcomp analyze: the command line of the analysis use case
// (experiments/usecase/analyze.hpp): parse, call, print.
#include <fmt/format.h>
#include <optional>

#include "experiments/cli/commands.hpp"
#include "experiments/usecase/analyze.hpp"

namespace gradcomp::cli {

namespace {
struct AnalyzeArgs {
  RecordingInput recording;
  std::string array, mode, model = "coefficients", prior;
  std::vector<std::string> settings;
  bool json = false, wmm_intensity = false;
  std::optional<double> sigma, rank_tol, intensity_nT;
  std::optional<long long> first, samples;
};
}  // namespace

Runner AddAnalyze(CLI::App& app) {
  auto a = std::make_shared<AnalyzeArgs>();
  CLI::App* sub = app.add_subcommand(
      "analyze", "What a recording lets a mode identify: rank, singular values, unobservable directions, "
                 "excitation, achievable compensation, Cramer-Rao bound");
  AddRecordingOptions(*sub, a->recording);
  sub->add_option("--array", a->array,
                  "TOML file with an [array] table (required for the gradiometer's models; array-coefficients takes "
                  "its array as settings)");
  sub->add_option("--mode", a->mode,
                  "constraint, reference, scalar or integrated (the last two: the sensors' own models); required "
                  "as --array is");
  sub->add_option("--intensity-nT", a->intensity_nT,
                  "Scalar and integrated modes: the field's magnitude (nT) of a quiet area, for recordings without "
                  "f_nT or f1_nT..f4_nT");
  sub->add_flag("--wmm-intensity", a->wmm_intensity, kWmmIntensityHelp);
  sub->add_option("--model", a->model, "Calibration model (see `gradcomp models`)")->capture_default_str();
  sub->add_option("--set", a->settings,
                  "KEY=VALUE, repeatable: a setting of the model (gradcomp models lists them), e.g. --set layout=cube "
                  "--set mode=reference for array-coefficients");
  sub->add_flag("--json", a->json, "Print JSON instead of text");
  sub->add_option("--first", a->first, "First row analysed (0-based, default 0), as calibrate --first");
  sub->add_option("--samples", a->samples, "Number of rows analysed (default: all from --first), as calibrate");
  sub->add_option("--sigma", a->sigma, "Sensor noise sigma in nT (default: estimated from the lls residuals; with --prior: the prior's sigma_nT)");
  sub->add_option("--rank-tol", a->rank_tol, "Relative singular-value tolerance of the rank (default 1e-7)");
  sub->add_option("--prior", a->prior,
                  "Coefficients JSON of an earlier calibration (same model and array, with its uncertainty): rank, "
                  "estimate (MAP) and bound with its information added (sigma: --sigma, else the prior's)");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    AnalysisRequest q;
    q.recording = a->recording;
    q.model = a->model;
    q.settings = ParseSettings(a->settings);
    q.intensity_nT = a->intensity_nT;
    q.intensity_from_wmm = a->wmm_intensity;
    q.mode = a->mode;
    q.array.path = a->array;
    q.first = a->first, q.samples = a->samples;
    q.sigma_nT = a->sigma, q.rank_tol = a->rank_tol;
    q.prior = a->prior;
    const Analysis r = Analyze(q, Console());
    fmt::print("{}", a->json ? r.json : r.text);
    return kExitOk;
  };
}

}  // namespace gradcomp::cli
