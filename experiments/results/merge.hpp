// gradcomp merge: the shards of one experiment (gradcomp run --shard I/N) into one run
// directory whose trials equal those of a single-process run.
#pragma once

#include <string>
#include <vector>

namespace gradcomp {

struct MergeReport {
  int shards = 0;            // N
  long long trials = 0;      // trials merged
  std::string experiment;    // its name
};

// Checks that shard_dirs hold every shard 1..N of one experiment, once each, made by
// the same gradcomp version (git commit and back-end versions included), each
// complete; then writes out_dir/results.sqlite (atomically: a new database renamed
// into place) and regenerates trials.csv, summary.csv, the tables and manifest.json.
// Every problem found is listed in one InputError (nothing is written then). An
// existing out_dir/results.sqlite is replaced only when it holds an earlier merge.
MergeReport MergeShards(const std::vector<std::string>& shard_dirs, const std::string& out_dir);

}  // namespace gradcomp
