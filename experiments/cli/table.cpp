#include <fmt/format.h>
#include <string>

#include "experiments/cli/commands.hpp"
#include "experiments/results/run_dir.hpp"
#include "experiments/results/tables.hpp"

namespace gradcomp::cli {

namespace {
struct TableArgs {
  std::string dir, format = "markdown";
  bool write = false;
};
}  // namespace

Runner AddTable(CLI::App& app) {
  auto a = std::make_shared<TableArgs>();
  CLI::App* sub = app.add_subcommand("table", "Print the comparison table of a run directory");
  sub->add_option("dir", a->dir, "Run directory")->required();
  sub->add_option("--format", a->format, "markdown or latex")->capture_default_str();
  sub->add_flag("--write", a->write,
                "Also rewrite trials.csv, summary.csv, table.md and table.tex of the run directory from its database "
                "(e.g. after an upgrade of gradcomp added a column)");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    TableFormat f;
    if (a->format == "markdown") f = TableFormat::kMarkdown;
    else if (a->format == "latex") f = TableFormat::kLatex;
    else throw InputError(fmt::format("--format '{}': expected markdown or latex", a->format));
    if (a->write) {
      const DirLock lock(a->dir);  // not while a run or merge writes there
      WriteRunOutputs(a->dir);
    }
    fmt::print("{}", RunTable(a->dir, f));
    return 0;
  };
}

}  // namespace gradcomp::cli

