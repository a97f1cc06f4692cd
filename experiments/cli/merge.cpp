#include <fmt/format.h>
#include <string>
#include <vector>

#include "experiments/cli/commands.hpp"
#include "experiments/results/merge.hpp"
#include "experiments/results/tables.hpp"

namespace gradcomp::cli {

Runner AddMerge(CLI::App& app) {
  struct MergeArgs {
    std::vector<std::string> dirs;
    std::string out;
    bool quiet = false;
  };
  auto a = std::make_shared<MergeArgs>();
  CLI::App* sub = app.add_subcommand(
      "merge", "Combine the shard directories of `gradcomp run --shard I/N` into one run directory; prints the table");
  sub->add_option("dirs", a->dirs, "Shard directories (all N shards of one experiment)")->required();
  sub->add_option("--out", a->out, "Output run directory")->required();
  sub->add_flag("--quiet", a->quiet, "No summary line and no table on stdout");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    const MergeReport rep = MergeShards(a->dirs, a->out);
    if (!a->quiet) {
      fmt::print(stderr, "gradcomp merge {}: {} shard(s), {} trials -> {}\n", rep.experiment, rep.shards, rep.trials,
                 a->out);
      fmt::print("{}", RunTable(a->out, TableFormat::kMarkdown));
    }
    return 0;
  };
}

}  // namespace gradcomp::cli
