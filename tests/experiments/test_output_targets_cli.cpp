// Every command that writes a file, against every kind of place its --out can name:
// a symbolic link (the file it points to is replaced, the link stays), an existing
// file's permissions (kept), a pipe and standard output (written through, nothing
// replaced; the command's own messages then go to stderr), a directory (refused, exit
// 2), and each of its own inputs by every kind of alias (the path, another path, a
// symbolic link, a hard link: refused, exit 2, the input byte-identical), and a full
// disk (exit 2 naming the output, nothing left on it). One table of the writers; each
// case runs over all of them.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <cctype>
#include <filesystem>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include <csignal>
#include <sys/wait.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/mount.h>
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
    // A copy of the seed's experiment, so that it can be an input aliased by an output.
    test::WriteFile(dir_.File("lv.toml"), test::ReadFile(test::kLv2013));
    Must("simulate lv.toml --samples 60 --out rec.csv");
    Must("calibrate rec.csv --array lv.toml --mode reference --estimator lls --out c.json");
    Must("calibrate rec.csv --array lv.toml --mode reference --estimator lls --sigma 1 --out prior.json");
    std::string map = "[time]\ncolumn = \"t\"\n[columns]\n";
    for (const char* q : {"roll", "pitch", "yaw"}) map += fmt::format("{0} = \"{0}\"\n", q);
    for (int i = 1; i <= 4; ++i)
      for (char c : {'x', 'y', 'z'}) map += fmt::format("b{0}{1} = \"b{0}{1}\"\n", i, c);
    test::WriteFile(dir_.File("map.toml"), map);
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
  std::vector<const char*> inputs;  // the files it reads (a run directory: the files of its own)
};
const Writer kWriters[] = {
    {"simulate", "simulate lv.toml --samples 20 --out OUT", true, {"lv.toml"}},
    {"simulate_hdf5", "simulate lv.toml --samples 20 --format hdf5 --out OUT", false, {"lv.toml"}},
    {"calibrate", "calibrate rec.csv --array lv.toml --mode reference --estimator lls --out OUT", true,
     {"rec.csv", "lv.toml"}},
    {"calibrate_mapped_prior",
     "calibrate rec.csv --map map.toml --array lv.toml --mode reference --estimator lls --prior prior.json --out OUT",
     true, {"map.toml", "prior.json"}},
    {"compensate", "compensate rec.csv --coeffs c.json --array lv.toml --out OUT", true,
     {"rec.csv", "c.json", "lv.toml"}},
    {"locate", "locate rec.csv --array lv.toml --coeffs c.json --background lv.toml --out OUT", true,
     {"rec.csv", "lv.toml", "c.json"}},
    {"import", "import rec.csv --out OUT", true, {"rec.csv"}},
    {"import_mapped", "import rec.csv --map map.toml --out OUT", true, {"rec.csv", "map.toml"}},
    {"field", "field pos.csv --height-km 0 --date 2026 --out OUT", true, {"pos.csv"}},
    {"report", "report run --out OUT", true,
     {"run/results.sqlite", "run/manifest.json", "run/trials.csv", "run/summary.csv", "run/table.md"}},
    {"rerun", "rerun run --trial 0/0 --out OUT", true, {"run/results.sqlite", "run/manifest.json"}},
};

std::string Command(const Writer& w, const std::string& out) {
  std::string s = w.args;
  s.replace(s.find("OUT"), 3, test::Quote(out));
  return s;
}

// An output less what differs between two solves of the same input: a coefficients
// file's solve_time_s, a trial CSV's solve_s column.
std::string WithoutTiming(const std::string& text) {
  if (!text.empty() && text[0] == '{') {
    nlohmann::json j = nlohmann::json::parse(text);
    j.erase("solve_time_s");
    return j.dump();
  }
  std::size_t start = 0, timing = std::string::npos;
  std::string kept;
  while (start < text.size()) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    std::vector<std::string> cells;
    std::size_t c = start;
    for (;;) {
      const std::size_t comma = text.find(',', c);
      const std::size_t stop = comma < end ? comma : end;
      cells.push_back(text.substr(c, stop - c));
      if (stop == end) break;
      c = stop + 1;
    }
    if (start == 0)
      for (std::size_t i = 0; i < cells.size(); ++i)
        if (cells[i] == "solve_s") timing = i;
    for (std::size_t i = 0; i < cells.size(); ++i)
      if (i != timing) kept += cells[i] + ",";
    kept += "\n";
    start = end + 1;
  }
  return kept;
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
  EXPECT_EQ(WithoutTiming(out), WithoutTiming(test::ReadFile(file)));
}

TEST_P(OutputTargets, ADirectoryIsRefused) {
  const std::string out = Out("dir");
  fs::create_directories(out);
  const auto r = RunCli(cwd(), Command(GetParam(), out));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(fs::is_directory(out));
}

// A file system of 1 MiB, filled up, for as long as the object lives: mounted where the
// process may mount (as root), else the test is skipped with the reason.
class FullDisk {
 public:
  FullDisk() : path_(dir_.File("disk")) {
    fs::create_directories(path_);
    if (::mount("tmpfs", path_.c_str(), "tmpfs", 0, "size=1m") != 0) {
      reason_ = fmt::format("cannot mount a small tmpfs here ({}): the disk-full case needs one", std::strerror(errno));
      return;
    }
    mounted_ = true;
    // Fill it: write until the file system says it is full.
    const int fd = ::open((path_ + "/filler").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const std::string block(4096, 'x');
    while (fd >= 0 && ::write(fd, block.data(), block.size()) > 0) {
    }
    if (fd >= 0) ::close(fd);
  }
  ~FullDisk() {
    if (mounted_) ::umount2(path_.c_str(), MNT_DETACH);
  }
  FullDisk(const FullDisk&) = delete;
  FullDisk& operator=(const FullDisk&) = delete;
  bool mounted() const { return mounted_; }
  const std::string& reason() const { return reason_; }
  const std::string& path() const { return path_; }
  std::vector<std::string> Entries() const {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(path_)) out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  test::TempDir dir_;
  std::string path_, reason_;
  bool mounted_ = false;
};

TEST_P(OutputTargets, AFullDiskIsExitTwoNamingTheOutputAndLeavesNothing) {
  FullDisk disk;
  if (!disk.mounted()) GTEST_SKIP() << disk.reason();
  const std::string out = disk.path() + "/" + GetParam().name + ".out";
  const auto r = RunCli(cwd(), Command(GetParam(), out));
  EXPECT_EQ(r.status, 2) << r.err;  // not a crash (128 + signal), not 0
  EXPECT_NE(r.err.find(out), std::string::npos) << r.err;
  EXPECT_EQ(disk.Entries(), std::vector<std::string>{"filler"});
}

INSTANTIATE_TEST_SUITE_P(EveryWriter, OutputTargets, ::testing::ValuesIn(kWriters),
                         [](const ::testing::TestParamInfo<Writer>& i) { return std::string(i.param.name); });

// Every writer x each of its inputs x every way to name that input as --out.
struct Alias {
  const Writer* writer;
  std::string input, kind;
};
std::vector<Alias> EveryAlias() {
  std::vector<Alias> out;
  for (const Writer& w : kWriters)
    for (const char* in : w.inputs)
      for (const char* kind : {"path", "other_path", "symlink", "hardlink"}) out.push_back({&w, in, kind});
  return out;
}

class InputAliases : public ::testing::TestWithParam<Alias> {};

TEST_P(InputAliases, AnOutputThatIsAnInputIsRefusedAndTheInputKept) {
  const Alias& a = GetParam();
  const fs::path dir = Inputs::Get().dir();
  const fs::path input = dir / a.input;
  std::string out = a.input;
  const fs::path alias = dir / fmt::format("alias-{}-{}", a.writer->name, a.kind);
  fs::remove(alias);
  if (a.kind == "other_path") {
    out = "./" + (input.parent_path().filename().string() == "run" ? std::string("run/../") : std::string()) + a.input;
  } else if (a.kind == "symlink") {
    fs::create_symlink(input, alias);
    out = alias.filename().string();
  } else if (a.kind == "hardlink") {
    fs::create_hard_link(input, alias);
    out = alias.filename().string();
  }
  const std::string before = test::ReadFile(input.string());
  const std::string args = Command(*a.writer, out);
  const auto r = RunCli(dir.string(), args);
  EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
  EXPECT_NE(r.err.find("the output would replace an input"), std::string::npos) << args << "\n" << r.err;
  EXPECT_EQ(test::ReadFile(input.string()), before) << args;
  fs::remove(alias);
}

INSTANTIATE_TEST_SUITE_P(EveryWriterAndInput, InputAliases, ::testing::ValuesIn(EveryAlias()),
                         [](const ::testing::TestParamInfo<Alias>& i) {
                           std::string in = i.param.input;
                           for (char& c : in)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return fmt::format("{}_{}_{}", i.param.writer->name, in, i.param.kind);
                         });

// An interrupted write never replaces its target: every signal x every long writer,
// the output's old content kept. A signal the process handles (SIGINT, SIGTERM,
// SIGHUP) also leaves no temporary file; SIGKILL cannot be handled, so its temporary
// file stays beside the untouched target.
struct Interruption {
  const char* writer;  // a long simulate: CSV or HDF5
  const char* out;
  int signal;
};
std::vector<Interruption> EveryInterruption() {
  std::vector<Interruption> out;
  for (const auto& [writer, file] : {std::pair<const char*, const char*>{"csv", "big.csv"}, {"hdf5", "big.h5"}})
    for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGKILL}) out.push_back({writer, file, sig});
  return out;
}

class OutputTargetsSignals : public ::testing::TestWithParam<Interruption> {};

TEST_P(OutputTargetsSignals, AnInterruptedWriteKeepsTheTargetAndLeavesNoTemporaryFile) {
  const Interruption& c = GetParam();
  test::TempDir dir;
  test::WriteFile(dir.File(c.out), "old\n");
  const std::string cmd = "cd " + test::Quote(dir.path().string()) + " && exec " + test::Quote(test::kExe) +
                          " simulate " + test::kLv + " --samples 3000000 --format " + c.writer + " --out " + c.out +
                          " >/dev/null 2>&1";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // The signals at their defaults, whatever the test runner ignores (nohup: SIGHUP).
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::signal(sig, SIG_DFL);
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Until the temporary file exists (the write is under way), then stop it.
  const std::string tmp_prefix = std::string(c.out) + ".tmp";
  bool started = false;
  for (int i = 0; i < 600 && !started; ++i) {
    for (const auto& e : fs::directory_iterator(dir.path()))
      if (e.path().filename().string().rfind(tmp_prefix, 0) == 0) started = true;
    if (!started) ::usleep(10000);
  }
  ::kill(pid, c.signal);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(started);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == c.signal) << status;
  EXPECT_EQ(test::ReadFile(dir.File(c.out)), "old\n");
  std::vector<std::string> left;
  for (const std::string& e : dir.Entries())
    if (e != c.out) left.push_back(e);
  if (c.signal == SIGKILL) {
    EXPECT_LE(left.size(), 1u);
  } else {
    EXPECT_EQ(left, std::vector<std::string>{});
  }
}

INSTANTIATE_TEST_SUITE_P(EveryLongWriter, OutputTargetsSignals, ::testing::ValuesIn(EveryInterruption()),
                         [](const ::testing::TestParamInfo<Interruption>& i) {
                           return fmt::format("{}_signal{}", i.param.writer, i.param.signal);
                         });

}  // namespace
}  // namespace gradcomp
