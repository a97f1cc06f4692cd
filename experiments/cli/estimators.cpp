#include <fmt/format.h>

#include "estimators/registry.hpp"
#include "experiments/cli/commands.hpp"

namespace gradcomp::cli {

namespace {
std::string AccuracyLabel(const EstimatorInfo& e) {
  switch (e.accuracy) {
    case Accuracy::kExact: return "exact";
    case Accuracy::kLocalOptimum: return "local";
    case Accuracy::kGlobalWithinBudget: return fmt::format("global {:g}", e.objective_ratio);
    case Accuracy::kBestEffort: break;
  }
  return "best effort";
}
}  // namespace

Runner AddEstimators(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("estimators", "List the estimators: what they do with bounds, whether they are seeded, their accuracy class");
  return [sub]() -> int {
    if (!sub->parsed()) return -1;
    const auto list = DefaultRegistry().List();
    std::size_t width = 4;
    for (const auto& e : list) width = std::max(width, e.name.size());
    fmt::print("{:<{}}  {:<10}  {:<7}  {:<13}  {}\n", "name", width, "bounds", "seeded", "accuracy", "description");
    for (const auto& e : list) {
      const char* b = !e.uses_bounds ? "ignored" : e.needs_box ? "box*" : "used";
      fmt::print("{:<{}}  {:<10}  {:<7}  {:<13}  {}\n", e.name, width, b, e.stochastic ? "yes" : "no",
                 AccuracyLabel(e), e.description);
    }
    fmt::print("\nbounds: 'used' = honours --bounds; 'ignored' = unconstrained whatever --bounds says;\n"
               "'box*' = needs a finite box: under --bounds none it uses the model's default box\n"
               "(|k| <= 0.05, |b| <= 200 nT for the coefficients).\n"
               "accuracy: what the estimator promises with its default budget, checked by the test suite\n"
               "against the known optimum:\n"
               "  exact       the least-squares optimum to ~1e-8 (a local optimum to that accuracy on\n"
               "              nonlinear models)\n"
               "  local       a local optimum to ~1e-6 of it, from its start\n"
               "  global R    inside the box, (F - F*) <= R (F(0) - F*): the objective's excess over the\n"
               "              optimum F* cut to the fraction R of the start's, not the optimum itself\n"
               "  best effort finite, within the bounds, F <= F(0); nothing more\n");
    return 0;
  };
}

}  // namespace gradcomp::cli
