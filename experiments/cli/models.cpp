#include <fmt/format.h>

#include "estimators/calibration_model.hpp"
#include "experiments/cli/commands.hpp"

namespace gradcomp::cli {

Runner AddModels(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("models", "List the calibration models and their parameters");
  auto verbose = std::make_shared<bool>(false);
  sub->add_flag("--parameters", *verbose, "Also list every parameter (name, unit, scale, default box)");
  return [sub, verbose]() -> int {
    if (!sub->parsed()) return -1;
    for (const CalibrationModel* m : Models()) {
      std::vector<std::string> modes;
      for (Mode mode : {Mode::kConstraint, Mode::kReference, Mode::kScalar, Mode::kIntegrated})
        if (m->Supports(mode)) modes.push_back(ToString(mode));
      if (m->UsesGradiometer())
        fmt::print("{:<13} {:>2} parameters, {}, modes {}: {}\n", m->Name(), m->Dimension(),
                   m->Affine() ? "affine" : "nonlinear", fmt::join(modes, " "), m->Description());
      else
        fmt::print("{:<13} {:>2} parameters (default settings), {}, no --array or --mode: {}\n", m->Name(),
                   m->Dimension(), m->Affine() ? "affine" : "nonlinear", m->Description());
      if (*verbose)
        for (const auto& p : m->Parameters())
          fmt::print("    {:<8} {:<3} scale {:<7g} box [{:g}, {:g}]\n", p.name, p.unit, p.scale, p.box_lower,
                     p.box_upper);
    }
    return 0;
  };
}

}  // namespace gradcomp::cli
