#include "model/io/input_files.hpp"

#include <fmt/format.h>

#include <mutex>
#include <vector>

#include <sys/stat.h>

#include "model/common.hpp"

namespace gradcomp {

namespace {

struct NotedInput {
  std::uint64_t scope;
  dev_t device;
  ino_t inode;
  std::string what, path;
};

// One registry for the process (a writer may run on another thread than the one that
// opened the scope), guarded by a mutex.
std::mutex g_mutex;
std::vector<NotedInput> g_inputs;
std::uint64_t g_next_scope = 1;

}  // namespace

InputFiles::InputFiles() {
  const std::lock_guard<std::mutex> lock(g_mutex);
  id_ = g_next_scope++;
}

InputFiles::~InputFiles() {
  const std::lock_guard<std::mutex> lock(g_mutex);
  std::erase_if(g_inputs, [&](const NotedInput& n) { return n.scope == id_; });
}

void InputFiles::Add(const std::string& what, const std::string& path) {
  struct stat st {};
  if (path.empty() || ::stat(path.c_str(), &st) != 0) return;
  const std::lock_guard<std::mutex> lock(g_mutex);
  g_inputs.push_back({id_, st.st_dev, st.st_ino, what, path});
}

void RefuseNotedInput(const std::string& output, const std::string& target) {
  struct stat st {};
  if (::stat(target.c_str(), &st) != 0) return;
  const std::lock_guard<std::mutex> lock(g_mutex);
  for (const NotedInput& n : g_inputs)
    if (n.device == st.st_dev && n.inode == st.st_ino)
      throw InputError(fmt::format("{} is {} {}: the output would replace an input; choose another output", output,
                                   n.what, n.path));
}

}  // namespace gradcomp
