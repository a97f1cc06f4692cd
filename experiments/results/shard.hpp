// --shard I/N: which slice of an experiment's trial list a run directory holds.
#pragma once

#include <string>

namespace gradcomp {

struct ShardSpec {
  int index = 0, count = 0;  // 1-based index of count slices; count 0: not sharded
  bool active() const { return count > 0; }
  std::string Text() const;  // "I/N"
};

// Reads "I/N" with 1 <= I <= N; throws InputError naming `what` otherwise.
ShardSpec ParseShard(const std::string& text, const std::string& what = "--shard");

}  // namespace gradcomp
