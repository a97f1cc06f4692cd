// No command writes its output over one of its own inputs: the same file reached by
// the same path, another path, a symbolic link or a hard link (same device and inode).
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace gradcomp {

struct NamedPath {
  std::string what;  // how the command calls it: "the recording", "--coeffs"
  std::string path;
};

// Throws InputError (exit 2) when `output` (what the command calls `output_what`) is
// one of the inputs; nothing has been written then. An output that does not exist yet
// is no input.
void RefuseOverwrite(const NamedPath& output, const std::vector<NamedPath>& inputs);

// The files a run or a merge writes into its output directory: the store (the database,
// its journal, the manifest, the lock) and the tables derived from the database
// (trials.csv, summary.csv, table.md, table.tex), which `table --write` rewrites.
std::vector<std::string> RunDirectoryFiles(const std::string& dir);
std::vector<std::string> RunDirectoryStore(const std::string& dir);
std::vector<std::string> RunDirectoryTables(const std::string& dir);

}  // namespace gradcomp
