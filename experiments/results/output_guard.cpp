#include "experiments/results/output_guard.hpp"

#include <filesystem>
#include <fmt/format.h>

#include "model/common.hpp"

namespace gradcomp {

void RefuseOverwrite(const NamedPath& output, const std::vector<NamedPath>& inputs) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(output.path, ec)) return;
  for (const auto& in : inputs) {
    // equivalent(): same device and inode, whatever the path, link or hard link.
    if (fs::exists(in.path, ec) && fs::equivalent(output.path, in.path, ec) && !ec)
      throw InputError(fmt::format("{} {} is {} {}: the output would replace an input; choose another output",
                                   output.what, output.path, in.what, in.path));
  }
}

std::vector<std::string> RunDirectoryStore(const std::string& dir) {
  std::vector<std::string> out = {dir};
  for (const char* f : {"results.sqlite", "results.sqlite-wal", "results.sqlite-shm", ".results.sqlite.merging",
                        "manifest.json", ".lock"})
    out.push_back(dir + "/" + f);
  return out;
}

std::vector<std::string> RunDirectoryTables(const std::string& dir) {
  std::vector<std::string> out;
  for (const char* f : {"trials.csv", "summary.csv", "table.md", "table.tex"}) out.push_back(dir + "/" + f);
  return out;
}

std::vector<std::string> RunDirectoryFiles(const std::string& dir) {
  std::vector<std::string> out = RunDirectoryStore(dir);
  for (std::string& f : RunDirectoryTables(dir)) out.push_back(std::move(f));
  return out;
}

}  // namespace gradcomp
