// Every command that writes a file, against every kind of place its --out can name:
// a symbolic link (the file it points to is replaced, the link stays), an existing
// file's permissions (kept), a pipe and standard output (written through, nothing
// replaced; the command's own messages then go to stderr), a directory (refused, exit
// 2). One table of the writers; each case runs over all of them.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fmt/format.h>
#include <string>
#include <thread>
#include <vector>

#include <csignal>
#include <sys/wait.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli_support.hpp"
#include "test_support.hpp"
#include "tiny_experiment.hpp"

namespace gradcomp {
namespace {

namespace fs = std::filesystem;
using test::RunCli;

// The inputs every writer needs, made once.
class Inputs {
 public:
  static const Inputs& Get() {
    static const Inputs in;
    return in;
  }
  const fs::path& dir() const { return dir_.path(); }

 private:
  Inputs() {
    const std::string d = dir_.path().string();
    Must("simulate " + test::kLv + " --samples 60 --out rec.csv");
    Must("calibrate rec.csv --array " + test::kLv + " --mode reference --estimator lls --out c.json");
    test::WriteFile(dir_.File("pos.csv"), "lat,lon\n0,120\n45,10\n");
    test::WriteFile(dir_.File("tiny.toml"), std::string(test::kTinyExperiment) + "[estimators]\nnames = [\"lls\"]\n");
    Must("run tiny.toml --out run --quiet");
  }
  void Must(const std::string& args) {
    const auto r = RunCli(dir_.path().string(), args);
    if (r.status != 0) ADD_FAILURE() << args << "\n" << r.err;
  }
  test::TempDir dir_;
};

struct Writer {
  const char* name;
  const char* args;  // OUT stands for the output's path
  bool text;         // may be written to a stream
};
const Writer kWriters[] = {
    {"simulate", "simulate LV --samples 20 --out OUT", true},
    {"simulate_hdf5", "simulate LV --samples 20 --format hdf5 --out OUT", false},
    {"calibrate", "calibrate rec.csv --array LV --mode reference --estimator lls --out OUT", true},
    {"compensate", "compensate rec.csv --coeffs c.json --out OUT", true},
    {"locate", "locate rec.csv --array LV --out OUT", true},
    {"import", "import rec.csv --out OUT", true},
    {"field", "field pos.csv --height-km 0 --date 2026 --out OUT", true},
    {"report", "report run --out OUT", true},
    {"rerun", "rerun run --trial 0/0 --out OUT", true},
};

std::string Command(const Writer& w, const std::string& out) {
  std::string s = w.args;
  s.replace(s.find("OUT"), 3, test::Quote(out));
  if (const auto lv = s.find("LV"); lv != std::string::npos) s.replace(lv, 2, test::kLv);
  return s;
}

class OutputTargets : public ::testing::TestWithParam<Writer> {
 protected:
  std::string cwd() const { return Inputs::Get().dir().string(); }
  std::string Out(const std::string& name) const {
    return (Inputs::Get().dir() / (std::string(GetParam().name) + "-" + name)).string();
  }
};

TEST_P(OutputTargets, ASymbolicLinkKeepsPointingAtTheReplacedFile) {
  const std::string target = Out("target"), link = Out("link");
  test::WriteFile(target, "old\n");
  fs::remove(link);
  fs::create_symlink(target, link);
  const auto r = RunCli(cwd(), Command(GetParam(), link));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_NE(test::ReadFile(target), "old\n");
  EXPECT_GT(fs::file_size(target), 10u);
}

TEST_P(OutputTargets, AnExistingFileKeepsItsPermissions) {
  const std::string out = Out("private");
  test::WriteFile(out, "old\n");
  ASSERT_EQ(::chmod(out.c_str(), 0600), 0);
  const auto r = RunCli(cwd(), Command(GetParam(), out));
  ASSERT_EQ(r.status, 0) << r.err;
  struct stat st {};
  ASSERT_EQ(::stat(out.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_NE(test::ReadFile(out), "old\n");
}

TEST_P(OutputTargets, APipeIsWrittenThroughOrRefusedNeverReplaced) {
  const std::string fifo = Out("fifo");
  fs::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // A reader that never blocks the test: open without waiting, drain until told.
  const int fd = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(fd, 0);
  std::atomic<bool> done{false};
  std::string got;
  std::thread reader([&] {
    char buf[65536];
    for (;;) {
      pollfd p{fd, POLLIN, 0};
      ::poll(&p, 1, 20);
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n > 0) got.append(buf, static_cast<std::size_t>(n));
      else if (done.load()) break;
    }
  });
  const auto r = RunCli(cwd(), Command(GetParam(), fifo));
  done = true;
  reader.join();
  ::close(fd);
  struct stat st {};
  ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));  // never replaced by a regular file
  if (GetParam().text) {
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_GT(got.size(), 10u);
  } else {
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("needs a regular file"), std::string::npos) << r.err;
  }
}

TEST_P(OutputTargets, StandardOutputCarriesTheOutputAlone) {
  std::string out;
  const auto r = test::RunCliBoth(cwd(), Command(GetParam(), "-"), &out);
  EXPECT_FALSE(fs::exists(Inputs::Get().dir() / "-"));
  if (!GetParam().text) {
    EXPECT_EQ(r.status, 2) << r.err;
    return;
  }
  ASSERT_EQ(r.status, 0) << r.err;
  // The same bytes as the file the command writes.
  const std::string file = Out("file");
  ASSERT_EQ(RunCli(cwd(), Command(GetParam(), file)).status, 0);
  std::string expected = test::ReadFile(file);
  if (std::string(GetParam().name) == "rerun" || std::string(GetParam().name) == "calibrate") {
    // Their timing fields differ between two solves.
    EXPECT_EQ(out.size() > 0, true);
  } else {
    EXPECT_EQ(out, expected);
  }
}

TEST_P(OutputTargets, ADirectoryIsRefused) {
  const std::string out = Out("dir");
  fs::create_directories(out);
  const auto r = RunCli(cwd(), Command(GetParam(), out));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(fs::is_directory(out));
}

INSTANTIATE_TEST_SUITE_P(EveryWriter, OutputTargets, ::testing::ValuesIn(kWriters),
                         [](const ::testing::TestParamInfo<Writer>& i) { return std::string(i.param.name); });

// An interrupted write leaves no temporary file: SIGTERM during a long simulate.
TEST(OutputTargetsSignals, AnInterruptedWriteLeavesNoTemporaryFile) {
  test::TempDir dir;
  const std::string cmd = "cd " + test::Quote(dir.path().string()) + " && exec " + test::Quote(test::kExe) +
                          " simulate " + test::kLv + " --samples 3000000 --out big.csv >/dev/null 2>&1";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Until the temporary file exists (the write is under way), then stop it.
  bool started = false;
  for (int i = 0; i < 600 && !started; ++i) {
    for (const auto& e : fs::directory_iterator(dir.path()))
      if (e.path().filename().string().rfind("big.csv.tmp", 0) == 0) started = true;
    if (!started) ::usleep(10000);
  }
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(started);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM);
  EXPECT_EQ(dir.Entries(), std::vector<std::string>{});
}

}  // namespace
}  // namespace gradcomp
