#include "experiments/results/plot_script.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <vector>

extern char** environ;

namespace gradcomp {

namespace {

constexpr const char* kPython = "/usr/bin/python3";

// Runs argv[0] with argv; stdout to /dev/null (discard) or to stderr. Exit status, or
// 127 when it could not be started, 128 + signal when it was killed.
int Spawn(std::vector<std::string> args, bool discard_stdout, bool discard_stderr) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (discard_stdout)
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  else
    posix_spawn_file_actions_adddup2(&actions, STDERR_FILENO, STDOUT_FILENO);
  if (discard_stderr) posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int err = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (err != 0) return 127;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return 127;
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 127;
}

}  // namespace

std::string FindPlotScript() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  std::vector<fs::path> candidates = {fs::path("scripts/plot.py")};
  if (!ec)
    for (fs::path d = exe.parent_path(); !d.empty() && d != d.root_path(); d = d.parent_path())
      candidates.push_back(d / "scripts/plot.py");
  for (const auto& c : candidates)
    if (fs::exists(c, ec)) return c.string();
  return "";
}

bool PythonHasMatplotlib() {
  return Spawn({kPython, "-c", "import matplotlib, numpy"}, true, true) == 0;
}

int RunPlotScript(const std::string& script, const std::string& run_dir, const std::string& out_dir,
                  const std::string& formats, bool quiet) {
  return Spawn({kPython, script, run_dir, "--out", out_dir, "--format", formats}, quiet, false);
}

}  // namespace gradcomp
