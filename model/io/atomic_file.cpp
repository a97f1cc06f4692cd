#include "model/io/atomic_file.hpp"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include "model/common.hpp"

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
}  // namespace

AtomicOutputFile::AtomicOutputFile(std::string path) : path_(std::move(path)) {
  std::string templ = path_ + ".tmp.XXXXXX";
  const int fd = mkstemp(templ.data());
  if (fd < 0)
    throw InputError(fmt::format("{}: cannot create output file: {}", path_, std::strerror(errno)));
  tmp_ = templ;
  // mkstemp creates the file 0600; give the output the mode of any newly created file
  // (0666 less the umask). Best effort: where chmod is refused, 0600 stays.
  if (::fchmod(fd, 0666 & ~CurrentUmask()) != 0) {
    // Keep 0600 (e.g. a file system without permissions); the write itself may succeed.
  }
  f_ = fdopen(fd, "wb");
  if (!f_) {
    ::close(fd);
    std::remove(tmp_.c_str());
    throw InputError(fmt::format("{}: cannot open output file: {}", path_, std::strerror(errno)));
  }
  std::setvbuf(f_, nullptr, _IOFBF, 1 << 20);
}

AtomicOutputFile::~AtomicOutputFile() {
  if (f_) std::fclose(f_);
  if (!committed_ && !tmp_.empty()) std::remove(tmp_.c_str());
}

void AtomicOutputFile::Write(std::string_view s) {
  if (s.empty()) return;
  if (std::fwrite(s.data(), 1, s.size(), f_) != s.size())
    throw InputError(fmt::format("{}: write failed: {}", path_, std::strerror(errno)));
}

void AtomicOutputFile::Commit() {
  const bool ok = std::fflush(f_) == 0 && !std::ferror(f_);
  const int close_rc = std::fclose(f_);
  f_ = nullptr;
  if (!ok || close_rc != 0)
    throw InputError(fmt::format("{}: write failed: {}", path_, std::strerror(errno)));
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0)
    throw InputError(fmt::format("{}: cannot rename into place: {}", path_, std::strerror(errno)));
  committed_ = true;
}

std::string ReadWholeFile(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw InputError(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  std::string text;
  char buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
  const bool err = std::ferror(f);
  std::fclose(f);
  if (err) throw InputError(fmt::format("{}: read error", path));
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
