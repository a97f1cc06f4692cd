// gradcomp compensate: the command line of the compensation use case
// (experiments/usecase/compensate.hpp): parse, call, print.
#include <fmt/format.h>

#include "experiments/cli/commands.hpp"
#include "experiments/usecase/compensate.hpp"
#include "experiments/usecase/online.hpp"

namespace gradcomp::cli {

namespace {
struct OnlineArgs {
  std::string kind;  // empty: not online
  double forgetting = 1.0, drift_nT_per_sqrt_s = 0.0;
  // The settings of --online, checked; null without it. InputError for an option that
  // does not apply to the estimator chosen.
  std::shared_ptr<const OnlineSettings> Settings(const CLI::App& sub) const {
    const bool forgetting_given = sub.count("--forgetting") > 0, drift_given = sub.count("--drift-rate") > 0;
    if (kind.empty()) {
      if (forgetting_given || drift_given)
        throw InputError(fmt::format("{} applies to --online only", forgetting_given ? "--forgetting" : "--drift-rate"));
      return nullptr;
    }
    auto o = std::make_shared<OnlineSettings>();
    if (kind == "rls") o->kind = OnlineKind::kRecursiveLeastSquares;
    else if (kind == "kalman") o->kind = OnlineKind::kKalman;
    else throw InputError(fmt::format("--online '{}': expected rls or kalman", kind));
    if (o->kind == OnlineKind::kKalman && forgetting_given)
      throw InputError("--forgetting applies to --online rls; the Kalman filter takes --drift-rate");
    if (o->kind == OnlineKind::kRecursiveLeastSquares && drift_given)
      throw InputError("--drift-rate applies to --online kalman; recursive least squares takes --forgetting");
    o->forgetting = forgetting, o->drift_nT_per_sqrt_s = drift_nT_per_sqrt_s;
    o->Check("--forgetting", "--drift-rate");
    return o;
  }
};
}  // namespace

Runner AddCompensate(CLI::App& app) {
  auto q = std::make_shared<CompensationRequest>();
  CLI::App* sub = app.add_subcommand(
      "compensate",
      "Apply coefficients to a recording (seed eq. 18): adds gxx..gzz and gm_xx..gm_zz; for a tolles-lawson file "
      "f_tl_nT (the modelled interference) and f_c_nT (f_nT compensated); for an array-coefficients file gxx..gzz "
      "and gm_xx..gm_zz fitted to the N sensors' compensated and measured differences");
  AddRecordingOptions(*sub, q->recording, "; the rows skipped are not written");
  sub->add_option("--coeffs", q->coefficients, "Coefficients JSON from calibrate")->required();
  sub->add_option("--out", q->out, "Compensated CSV to write, or an HDF5 recording for a .h5/.hdf5 name")->required();
  sub->add_option("--array", q->array,
                  "TOML file with the recording's [array] table: refused unless it is the coefficients' array "
                  "(the recording's '# array positions_m' comment, which simulate writes, is checked too)");
  auto online = std::make_shared<OnlineArgs>();
  sub->add_option("--online", online->kind,
                  "rls | kalman: the coefficients follow the recording row by row from the calibration (which needs "
                  "its covariance: calibrate with a noise sigma); each row is compensated with the coefficients known "
                  "before it and drift_<parameter> columns are added (per-row models: coefficients, eddy)");
  sub->add_option("--forgetting", online->forgetting,
                  "--online rls: forgetting factor in (0, 1] (a window of about 1 / (1 - factor) rows; 1: no forgetting)")
      ->capture_default_str();
  sub->add_option("--drift-rate", online->drift_nT_per_sqrt_s,
                  "--online kalman: random walk of each permanent (nT) coefficient, nT/sqrt(s) (the t column's time; "
                  "one second per row without it)")
      ->capture_default_str();
  return [sub, q, online]() -> int {
    if (!sub->parsed()) return -1;
    q->online = online->Settings(*sub);
    for (const std::string& line : CompensateFile(*q, Console()).lines) fmt::print("{}\n", line);
    return kExitOk;
  };
}

}  // namespace gradcomp::cli
