#include <fmt/format.h>
#include <string>

#include "experiments/cli/commands.hpp"
#include "experiments/results/tables.hpp"

namespace gradcomp::cli {

namespace {
struct TableArgs {
  std::string dir, format = "markdown";
};
}  // namespace

Runner AddTable(CLI::App& app) {
  auto a = std::make_shared<TableArgs>();
  CLI::App* sub = app.add_subcommand("table", "Print the comparison table of a run directory");
  sub->add_option("dir", a->dir, "Run directory")->required();
  sub->add_option("--format", a->format, "markdown or latex")->capture_default_str();
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    TableFormat f;
    if (a->format == "markdown") f = TableFormat::kMarkdown;
    else if (a->format == "latex") f = TableFormat::kLatex;
    else throw InputError(fmt::format("--format '{}': expected markdown or latex", a->format));
    fmt::print("{}", RunTable(a->dir, f));
    return 0;
  };
}

}  // namespace gradcomp::cli

