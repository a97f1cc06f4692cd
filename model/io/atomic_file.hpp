// Output files that appear whole or not at all: written to a temporary file in the
// same directory, then renamed over the target on Commit().
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace gradcomp {

class AtomicOutputFile {
 public:
  // Throws InputError when the directory cannot be written.
  explicit AtomicOutputFile(std::string path);
  ~AtomicOutputFile();  // removes the temporary file unless committed
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

  void Write(std::string_view s);
  // Flushes, checks for write errors and renames into place. Throws on failure.
  void Commit();
  const std::string& path() const { return path_; }

 private:
  std::string path_, tmp_;
  std::FILE* f_ = nullptr;
  bool committed_ = false;
};

// Writes a whole string atomically.
void WriteFileAtomically(const std::string& path, std::string_view content);

// The whole content of a file (any kind, pipes too); InputError naming the path when it
// cannot be opened or read.
std::string ReadWholeFile(const std::string& path);

// True when path names a regular file (after symbolic links), whose first bytes can be
// looked at and read again; false for a pipe, a terminal, /dev/stdin fed by a pipe, or
// a path that does not exist. What guesses a format from the first bytes asks this
// first: from a pipe, the bytes it looked at would be lost to the reader after it.
bool IsRegularFile(const std::string& path);

}  // namespace gradcomp
