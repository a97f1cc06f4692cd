#include <fmt/format.h>

#include <algorithm>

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

// What each accuracy class promises (the list, the detailed view and the page say it alike).
std::string AccuracyMeaning(const EstimatorInfo& e) {
  switch (e.accuracy) {
    case Accuracy::kExact:
      return "the least-squares optimum to ~1e-8 (a local optimum to that accuracy on nonlinear models)";
    case Accuracy::kLocalOptimum: return "a local optimum to ~1e-6 of it, from its start";
    case Accuracy::kGlobalWithinBudget:
      return fmt::format("inside the box, (F - F*) <= {:g} (F(0) - F*): the objective's excess over the optimum F* "
                         "cut to that fraction of the start's, not the optimum itself",
                         e.objective_ratio);
    case Accuracy::kBestEffort: break;
  }
  return "finite, within the bounds, F <= F(0); nothing more";
}

const char* BoundsLabel(const EstimatorInfo& e) { return !e.uses_bounds ? "ignored" : e.needs_box ? "box*" : "used"; }

const char* BoundsMeaning(const EstimatorInfo& e) {
  if (!e.uses_bounds) return "ignored: unconstrained whatever --bounds says";
  if (e.needs_box) return "box*: needs a finite box; under --bounds none it uses the model's default box";
  return "used: honours --bounds";
}

std::string BackendName(const std::string& key) {
  if (key == "eigen") return "Eigen";
  if (key == "ceres") return "Ceres Solver";
  if (key == "nlopt") return "NLopt";
  if (key == "ipopt") return "Ipopt";
  if (key == "pagmo") return "pagmo2";
  return "gradcomp's own implementation";
}

std::string BackendWithVersion(const std::string& key) {
  for (const auto& [name, version] : BackendVersions())
    if (name == key) return BackendName(key) + " " + version;
  return BackendName(key);
}

constexpr const char* kLegend =
    "bounds: 'used' = honours --bounds; 'ignored' = unconstrained whatever --bounds says;\n"
    "'box*' = needs a finite box: under --bounds none it uses the model's default box\n"
    "(|k| <= 0.05, |b| <= 200 nT for the coefficients).\n"
    "accuracy: what the estimator promises with its default budget, checked by the test suite\n"
    "against the known optimum:\n"
    "  exact       the least-squares optimum to ~1e-8 (a local optimum to that accuracy on\n"
    "              nonlinear models)\n"
    "  local       a local optimum to ~1e-6 of it, from its start\n"
    "  global R    inside the box, (F - F*) <= R (F(0) - F*): the objective's excess over the\n"
    "              optimum F* cut to the fraction R of the start's, not the optimum itself\n"
    "  best effort finite, within the bounds, F <= F(0); nothing more\n";

constexpr const char* kGeneric =
    "max_iterations, max_evaluations (0: the estimator's default), time_budget_s (default 60), "
    "function_tolerance (default 1e-14), parameter_tolerance (default 1e-12)";

int List() {
  const auto list = DefaultRegistry().List();
  std::size_t width = 4;
  for (const auto& e : list) width = std::max(width, e.name.size());
  fmt::print("{:<{}}  {:<10}  {:<7}  {:<13}  {}\n", "name", width, "bounds", "seeded", "accuracy", "description");
  for (const auto& e : list)
    fmt::print("{:<{}}  {:<10}  {:<7}  {:<13}  {}\n", e.name, width, BoundsLabel(e), e.stochastic ? "yes" : "no",
               AccuracyLabel(e), e.description);
  fmt::print("\n{}\n`gradcomp estimators NAME` shows one estimator's settings with their defaults and ranges.\n",
             kLegend);
  return 0;
}

int Detail(const std::string& name) {
  const auto estimator = DefaultRegistry().Create(name);  // InputError with the nearest name
  const EstimatorInfo& e = estimator->Info();
  fmt::print("{}: {}\n", e.name, e.description);
  fmt::print("  accuracy  {}: {}\n", AccuracyLabel(e), AccuracyMeaning(e));
  fmt::print("  bounds    {}\n", BoundsMeaning(e));
  fmt::print("  seeded    {}\n", e.stochastic ? "yes: the result depends on --seed" : "no");
  fmt::print("  back-end  {}\n", BackendWithVersion(e.backend));
  if (e.settings.empty()) {
    fmt::print("settings: none\n");
  } else {
    fmt::print("settings (--set KEY=VALUE on calibrate, or [estimators.\"{}\"] in an experiment):\n", e.name);
    std::size_t w = 4;
    for (const auto& s : e.settings) w = std::max(w, s.name.size());
    for (const auto& s : e.settings)
      fmt::print("  {:<{}}  {}, default {}, range {}\n  {:<{}}  {}\n", s.name, w, ToString(s.type), s.default_text,
                 RangeText(s), "", w, s.description);
  }
  fmt::print("generic options of every estimator (command-line options of calibrate, and keys of\n"
             "[estimators.\"{}\"]): {}\n",
             e.name, kGeneric);
  return 0;
}


std::string Anchor(const std::string& name) {
  std::string out;
  for (char c : name)
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')
      out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// docs/estimators.md, from the registry alone (nothing of this machine: no versions).
int Markdown() {
  const auto list = DefaultRegistry().List();
  fmt::print(
      "# Estimators\n\n"
      "<!-- Generated by `gradcomp estimators --markdown > docs/estimators.md` from the estimator registry: do not "
      "edit. The estimators_doc test fails when this page and the code differ. -->\n\n"
      "Every estimator gradcomp has: what it promises (its accuracy class), what it does with\n"
      "bounds, whether it is seeded, the library that solves, and every setting it accepts with its\n"
      "type, default and allowed range. This page is generated from the code, so it cannot drift;\n"
      "`gradcomp estimators NAME` prints the same for one estimator.\n\n"
      "Neighbours: [README](../README.md) · [guide](guide.md) (choosing an estimator) ·\n"
      "[SPEC](SPEC.md) (the reference) · [models](models.md) (what the estimators fit) ·\n"
      "[benchmarks](benchmarks.md) (how fast they are) · [results](results.md) (how they do).\n\n"
      "Settings are given as `--set KEY=VALUE` on `gradcomp calibrate` or as `KEY = value` in an\n"
      "experiment's `[estimators.\"NAME\"]` table; each is checked for its type and range before\n"
      "anything is solved, and an unknown key is refused with the nearest known one. Every\n"
      "estimator also takes the generic options {}.\n\n"
      "## Accuracy classes\n\n"
      "What an estimator promises with its default budget, checked by the conformance suite\n"
      "(`tests/estimators/test_conformance.cpp`) against the known optimum F* of noise-free and\n"
      "noisy problems on a trirectangular and a skewed array:\n\n"
      "| class | promise |\n|---|---|\n"
      "| exact | the least-squares optimum to ~1e-8 (a local optimum to that accuracy on nonlinear models) |\n"
      "| local | a local optimum to ~1e-6 of it, from its start |\n"
      "| global R | inside the box, (F − F*) ≤ R (F(0) − F*): the objective's excess over the optimum cut to the "
      "fraction R of the start's, not the optimum itself |\n"
      "| best effort | finite, within the bounds, F ≤ F(0); nothing more |\n\n"
      "Bounds: *used* honours `--bounds`; *ignored* is unconstrained whatever `--bounds` says;\n"
      "*box\\** needs a finite box and under `--bounds none` uses the model's default box\n"
      "(|k| ≤ 0.05, |b| ≤ 200 nT for the coefficients).\n\n"
      "## All estimators\n\n"
      "| name | accuracy | bounds | seeded | back-end | settings | description |\n|---|---|---|---|---|---|---|\n",
      kGeneric);
  for (const auto& e : list) {
    std::vector<std::string> names;
    for (const auto& s : e.settings) names.push_back("`" + s.name + "`");
    fmt::print("| [`{}`](#{}) | {} | {} | {} | {} | {} | {} |\n", e.name, Anchor(e.name), AccuracyLabel(e),
               Cell(BoundsLabel(e)), e.stochastic ? "yes" : "no", BackendName(e.backend),
               names.empty() ? "–" : fmt::format("{}", fmt::join(names, ", ")), Cell(e.description));
  }
  for (const auto& e : list) {
    fmt::print("\n## {}\n\n{}.\n\n", e.name, e.description);
    fmt::print("- accuracy: **{}**: {}\n- bounds: {}\n- seeded: {}\n- back-end: {}\n", AccuracyLabel(e),
               AccuracyMeaning(e), BoundsMeaning(e), e.stochastic ? "yes" : "no", BackendName(e.backend));
    if (e.settings.empty()) {
      fmt::print("\nNo settings of its own.\n");
      continue;
    }
    fmt::print("\n{}", MarkdownSettingTable(e.settings));
  }
  return 0;
}

}  // namespace

std::string Cell(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += '\\';
    out += c;
  }
  return out;
}

std::string MarkdownSettingTable(const SettingTable& table) {
  std::string out = "| setting | type | default | range | description |\n|---|---|---|---|---|\n";
  for (const auto& s : table)
    out += fmt::format("| `{}` | {} | {} | {} | {} |\n", s.name, ToString(s.type), Cell(s.default_text),
                       Cell(RangeText(s)), Cell(s.description));
  return out;
}

Runner AddEstimators(CLI::App& app) {
  CLI::App* sub = app.add_subcommand(
      "estimators",
      "List the estimators (bounds, seeded, accuracy class); with NAME, one estimator's settings with type, default "
      "and range");
  auto name = std::make_shared<std::string>();
  auto markdown = std::make_shared<bool>(false);
  sub->add_option("NAME", *name, "An estimator name (lls, ga, nlopt:LN_BOBYQA, ...): show its details and settings");
  sub->add_flag("--markdown", *markdown, "Print docs/estimators.md: every estimator and setting, from the registry");
  return [sub, name, markdown]() -> int {
    if (!sub->parsed()) return -1;
    if (*markdown && !name->empty()) throw InputError("estimators: give NAME or --markdown, not both");
    if (*markdown) return Markdown();
    if (!name->empty()) return Detail(*name);
    return List();
  };
}

}  // namespace gradcomp::cli
