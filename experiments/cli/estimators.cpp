#include <fmt/format.h>

#include "estimators/registry.hpp"
#include "experiments/cli/commands.hpp"

namespace gradcomp::cli {

Runner AddEstimators(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("estimators", "List the estimators and what they do with bounds");
  return [sub]() -> int {
    if (!sub->parsed()) return -1;
    const auto list = DefaultRegistry().List();
    std::size_t width = 4;
    for (const auto& e : list) width = std::max(width, e.name.size());
    fmt::print("{:<{}}  {:<10}  {:<10}  {}\n", "name", width, "bounds", "seeded", "description");
    for (const auto& e : list) {
      const char* b = !e.uses_bounds ? "ignored" : e.needs_box ? "box*" : "used";
      fmt::print("{:<{}}  {:<10}  {:<10}  {}\n", e.name, width, b, e.stochastic ? "yes" : "no", e.description);
    }
    fmt::print("\nbounds: 'used' = honours --bounds; 'ignored' = unconstrained whatever --bounds says;\n"
               "'box*' = needs a finite box: under --bounds none it uses |k| <= 0.05, |b| <= 200 nT.\n");
    return 0;
  };
}

}  // namespace gradcomp::cli
