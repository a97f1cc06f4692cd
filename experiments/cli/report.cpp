#include <fmt/format.h>

#include <filesystem>

#include "experiments/cli/commands.hpp"
#include "experiments/results/html_report.hpp"

namespace gradcomp::cli {

Runner AddReport(CLI::App& app) {
  struct ReportArgs {
    std::string dir, out;
  };
  auto a = std::make_shared<ReportArgs>();
  CLI::App* sub = app.add_subcommand(
      "report", "Write a run directory's report: one self-contained HTML page (tables, figures, status, manifest)");
  sub->add_option("dir", a->dir, "Run directory")->required();
  sub->add_option("--out", a->out, "Output HTML file (default DIR/report.html)");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    const std::string out =
        a->out.empty() ? (std::filesystem::path(a->dir) / "report.html").string() : a->out;
    fmt::print(stderr, "gradcomp report: wrote {}\n", WriteRunReport(a->dir, out));
    return 0;
  };
}

}  // namespace gradcomp::cli
