#include "model/io/atomic_file.hpp"

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <mutex>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "model/common.hpp"
#include "model/io/input_files.hpp"

namespace gradcomp {

namespace {

// The process umask, read without changing it where /proc allows (umask() sets it,
// a race with threads creating files).
mode_t CurrentUmask() {
  if (std::FILE* f = std::fopen("/proc/self/status", "r")) {
    char line[256];
    unsigned mask = 0;
    bool found = false;
    while (!found && std::fgets(line, sizeof line, f)) found = std::sscanf(line, "Umask: %o", &mask) == 1;
    std::fclose(f);
    if (found) return static_cast<mode_t>(mask);
  }
  const mode_t m = ::umask(0);
  ::umask(m);
  return m;
}

// The temporary files alive, for the signal handler: fixed slots (no allocation in the
// handler), each a path and whether it is in use.
constexpr int kTemporarySlots = 64;
// The signals whose default action ends the process and which remove the temporaries.
constexpr int kCleanupSignals[] = {SIGINT, SIGTERM, SIGHUP};
constexpr std::size_t kTemporaryPathMax = 4096;
struct TemporarySlot {
  std::atomic<bool> claimed{false};
  std::atomic<bool> live{false};
  char path[kTemporaryPathMax] = {};
};
TemporarySlot g_temporaries[kTemporarySlots];

extern "C" void RemoveTemporariesAndReraise(int sig) {
  for (TemporarySlot& s : g_temporaries)
    if (s.live.load()) ::unlink(s.path);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

// The handler for each signal left at its default (a command's own, e.g. run's
// graceful stop, or an interpreter's, is kept).
void InstallSignalCleanup() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int sig : kCleanupSignals) {
      struct sigaction old {};
      if (::sigaction(sig, nullptr, &old) != 0 || old.sa_handler != SIG_DFL) continue;
      struct sigaction sa {};
      sa.sa_handler = RemoveTemporariesAndReraise;
      sigemptyset(&sa.sa_mask);
      ::sigaction(sig, &sa, nullptr);
    }
  });
}

int RegisterTemporary(const std::string& path) {
  if (path.size() >= kTemporaryPathMax) return -1;
  InstallSignalCleanup();
  for (int i = 0; i < kTemporarySlots; ++i) {
    bool expected = false;
    if (!g_temporaries[i].claimed.compare_exchange_strong(expected, true)) continue;
    std::memcpy(g_temporaries[i].path, path.c_str(), path.size() + 1);
    g_temporaries[i].live.store(true);
    return i;
  }
  return -1;  // more than kTemporarySlots at once: removed by the destructor only
}

void UnregisterTemporary(const std::string& path) {
  for (TemporarySlot& s : g_temporaries)
    if (s.live.load() && path == s.path) {
      s.live.store(false);
      s.claimed.store(false);
      return;
    }
}

void SyncDirectoryOf(const std::string& file) {
  const std::filesystem::path dir = std::filesystem::path(file).parent_path();
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;  // best effort: the rename is done
  ::fsync(fd);
  ::close(fd);
}

int g_standard_output_fd = 1;

}  // namespace

bool IsStandardOutput(const std::string& path) { return path == "-" || path == "/dev/stdout"; }

void SetStandardOutputForOutputs(int fd) { g_standard_output_fd = fd; }

OutputPlace PlaceOutput(const std::string& path, bool allow_stream) {
  namespace fs = std::filesystem;
  OutputPlace place;
  place.target = path;
  const auto refuse_stream = [&](const char* what) {
    throw InputError(fmt::format("{}: {}: this output is a binary file and needs a regular file (write it to a file, "
                                 "or write CSV to a stream)",
                                 path, what));
  };
  if (IsStandardOutput(path)) {
    if (!allow_stream) refuse_stream("standard output");
    place.stream = true;
    return place;
  }
  std::error_code ec;
  const fs::file_status link = fs::symlink_status(path, ec);
  if (fs::is_symlink(link)) {
    // The file the link points to is the output (a dangling link: the file it names).
    fs::path to = fs::read_symlink(path, ec);
    if (to.is_relative()) to = fs::path(path).parent_path() / to;
    place.target = fs::weakly_canonical(to, ec).string();
    if (ec) place.target = to.string();
  }
  struct stat st {};
  if (::stat(place.target.c_str(), &st) != 0) return place;  // a new file
  if (S_ISREG(st.st_mode)) {
    RefuseNotedInput(path, place.target);
    place.mode = st.st_mode & 07777;
    return place;
  }
  if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode) || S_ISSOCK(st.st_mode)) {
    if (!allow_stream) refuse_stream(S_ISFIFO(st.st_mode) ? "a pipe" : "a device");
    place.stream = true;
    return place;
  }
  throw InputError(fmt::format("{}: {}, not a file: expected the path of a file to write", path,
                               S_ISDIR(st.st_mode) ? "a directory" : "a special file"));
}

TemporaryOutput::TemporaryOutput(const std::string& what, const OutputPlace& place)
    : what_(what), target_(place.target) {
  std::string templ = target_ + ".tmp.XXXXXX";
  // The file is created and registered for the signal handler with the cleanup
  // signals blocked, so that no signal lands between the two (one that arrives
  // meanwhile is delivered at the unblock, and removes the file).
  InstallSignalCleanup();
  sigset_t cleanup_signals, previous;
  sigemptyset(&cleanup_signals);
  for (int sig : kCleanupSignals) sigaddset(&cleanup_signals, sig);
  ::pthread_sigmask(SIG_BLOCK, &cleanup_signals, &previous);
  fd_ = ::mkstemp(templ.data());
  const int create_errno = errno;
  if (fd_ >= 0) {
    tmp_ = templ;
    RegisterTemporary(tmp_);
  }
  ::pthread_sigmask(SIG_SETMASK, &previous, nullptr);
  if (fd_ < 0) throw InputError(fmt::format("{}: cannot create output file: {}", what_, std::strerror(create_errno)));
  // mkstemp creates the file 0600: give it the output's permissions (an existing
  // file's, else those of a newly created file, 0666 less the umask). Best effort:
  // where chmod is refused, 0600 stays.
  if (::fchmod(fd_, place.mode ? *place.mode : (0666 & ~CurrentUmask())) != 0) {
  }
}

TemporaryOutput::~TemporaryOutput() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_ && !tmp_.empty()) {
    std::remove(tmp_.c_str());
    UnregisterTemporary(tmp_);
  }
}

void TemporaryOutput::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void TemporaryOutput::Commit() {
  // On the disk before it replaces the output, so that a crash leaves the old file or
  // the new one, never an empty one.
  const int fd = fd_ >= 0 ? fd_ : ::open(tmp_.c_str(), O_RDONLY);
  const bool synced = fd >= 0 && ::fsync(fd) == 0;
  if (fd >= 0 && fd != fd_) ::close(fd);
  Close();
  if (!synced) throw InputError(fmt::format("{}: cannot write to the disk: {}", what_, std::strerror(errno)));
  if (std::rename(tmp_.c_str(), target_.c_str()) != 0)
    throw InputError(fmt::format("{}: cannot rename into place: {}", what_, std::strerror(errno)));
  committed_ = true;
  UnregisterTemporary(tmp_);
  SyncDirectoryOf(target_);
}

AtomicOutputFile::AtomicOutputFile(std::string path) : path_(std::move(path)) {
  const OutputPlace place = PlaceOutput(path_, true);
  if (place.stream) {
    stream_ = true;
    f_ = IsStandardOutput(path_) ? ::fdopen(::dup(g_standard_output_fd), "wb") : std::fopen(place.target.c_str(), "wb");
    if (!f_) throw InputError(fmt::format("{}: cannot open for writing: {}", path_, std::strerror(errno)));
    return;
  }
  tmp_.emplace(path_, place);
  f_ = ::fdopen(::dup(tmp_->fd()), "wb");
  if (!f_) throw InputError(fmt::format("{}: cannot open output file: {}", path_, std::strerror(errno)));
  std::setvbuf(f_, nullptr, _IOFBF, 1 << 20);
}

AtomicOutputFile::~AtomicOutputFile() {
  if (f_) std::fclose(f_);
}

void AtomicOutputFile::Write(std::string_view s) {
  if (s.empty()) return;
  if (std::fwrite(s.data(), 1, s.size(), f_) != s.size())
    throw InputError(fmt::format("{}: write failed: {}", path_, std::strerror(errno)));
}

void AtomicOutputFile::Commit() {
  const bool ok = std::fflush(f_) == 0 && !std::ferror(f_);
  if (stream_) {
    const int close_rc = std::fclose(f_);
    f_ = nullptr;
    if (!ok || close_rc != 0) throw InputError(fmt::format("{}: write failed: {}", path_, std::strerror(errno)));
    return;
  }
  const int close_rc = std::fclose(f_);
  f_ = nullptr;
  if (!ok || close_rc != 0) throw InputError(fmt::format("{}: write failed: {}", path_, std::strerror(errno)));
  tmp_->Commit();
}

void PrepareOutputDirectory(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create the output directory: {}", dir, ec.message()));
  if (!std::filesystem::is_directory(dir, ec))
    throw InputError(fmt::format("{}: not a directory: expected the output directory", dir));
  std::string probe = (std::filesystem::path(dir) / ".gradcomp-write-check.XXXXXX").string();
  const int fd = ::mkstemp(probe.data());
  if (fd < 0)
    throw InputError(fmt::format("{}: cannot write in the output directory: {}", dir, std::strerror(errno)));
  ::close(fd);
  ::unlink(probe.c_str());
}

std::string ReadWholeFile(const std::string& path, std::string_view what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
    throw InputError(fmt::format("{}: a directory, not a file: expected {}", path, what));
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw InputError(fmt::format("{}: cannot open {}: {}", path, what, std::strerror(errno)));
  std::string text;
  char buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
  const bool err = std::ferror(f);
  std::fclose(f);
  if (err) throw InputError(fmt::format("{}: read error (expected {})", path, what));
  return text;
}

bool IsRegularFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

void WriteFileAtomically(const std::string& path, std::string_view content) {
  AtomicOutputFile f(path);
  f.Write(content);
  f.Commit();
}

}  // namespace gradcomp
