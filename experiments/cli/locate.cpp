// gradcomp locate: the command line of the localisation use case
// (experiments/usecase/locate.hpp): parse, call, print.
#include <fmt/format.h>

#include "experiments/cli/commands.hpp"
#include "experiments/usecase/locate.hpp"

namespace gradcomp::cli {

Runner AddLocate(CLI::App& app) {
  auto a = std::make_shared<LocateRequest>();
  CLI::App* sub = app.add_subcommand(
      "locate",
      "Locate a dipole target from the (compensated) tensor: per sample (closed form p = 3 G^-1 B) or per "
      "window (least-squares fit); writes position, moment, status and the tensor invariants");
  AddRecordingOptions(*sub, a->recording, "; the rows skipped are not written");
  sub->add_option("--array", a->array,
                  "TOML file with an [array] table (an experiment file works); a layout preset (cube, cross, ...) or N "
                  "positions reads N sensors")
      ->required();
  sub->add_option("--coeffs", a->coefficients,
                  "Coefficients JSON from calibrate: locate from the compensated tensor (model array-coefficients: "
                  "per baseline, for the array its settings describe)");
  sub->add_option("--window", a->window,
                  "1: closed form per sample (default); N > 1: fit position and moment over consecutive windows "
                  "of N samples");
  sub->add_option("--background", a->background,
                  "TOML file whose [background] table is the earth field (needs roll, pitch, yaw); default: the "
                  "recording's own mean field");
  sub->add_option("--sigma", a->sigma_nT, "Sensor noise (nT) for the fit's covariance; 0: from the residual");
  sub->add_option("--fit-data", a->fit_data,
                  "What the fit matches: fields (the sensors' readings minus the background; default) or differences "
                  "(B_i - B_1: no background needed, blind to sensor 1's own interference; needs a moving window)");
  sub->add_option("--min-gradient", a->options.min_gradient_nT_m,
                  "Largest eigenvalue magnitude of the symmetric traceless tensor (nT/m) below which a sample has no target in range (default 0)");
  sub->add_option("--max-range", a->options.max_range_m, "Positions farther than this (m) are out_of_range");
  sub->add_option("--max-condition", a->options.max_condition,
                  "Tensor eigenvalues below max/this count as zero (default 1e6)");
  sub->add_option("--out", a->out, "Localisation CSV to write")->required();
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    for (const std::string& line : Locate(*a, Console()).lines) fmt::print("{}\n", line);
    return kExitOk;
  };
}

}  // namespace gradcomp::cli
