// The files a command reads, so that no output replaces one of them. A front end opens
// an InputFiles scope for the command and notes every file it was given (the command
// line notes every argument that names a file; see experiments/cli/main.cpp); every
// output goes through PlaceOutput (model/io/atomic_file.hpp), which refuses a target
// that is one of the noted files of a live scope, whatever the path that names it
// (the same file by another path, a symbolic link or a hard link: the same device and
// inode).
#pragma once

#include <cstdint>
#include <string>

namespace gradcomp {

class InputFiles {
 public:
  InputFiles();
  ~InputFiles();  // the files noted here are outputs again
  InputFiles(const InputFiles&) = delete;
  InputFiles& operator=(const InputFiles&) = delete;

  // Notes path as read, named `what` in messages (e.g. "--map", "the recording"). A
  // path that names no existing file is ignored (it may be a built-in name or a value).
  void Add(const std::string& what, const std::string& path);

 private:
  std::uint64_t id_;
};

// Throws InputError naming both when `output` (as given) and `target` (the file it
// replaces) is a noted input of a live scope. Nothing when target does not exist.
void RefuseNotedInput(const std::string& output, const std::string& target);

}  // namespace gradcomp
