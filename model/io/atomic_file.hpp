// Output files that appear whole or not at all, and never replace what is not a
// regular file. Every writer goes through here: a text output (AtomicOutputFile) or
// a binary one (TemporaryOutput, the HDF5 writer's).
//
// Where an output goes (PlaceOutput):
// - a regular file, new or existing: written to a temporary file beside it, flushed to
//   the disk (fsync) and renamed over it, its directory synced; an existing file keeps
//   its permissions (a 0600 file stays 0600), a new one gets 0666 less the umask;
// - a symbolic link: the file it points to is replaced, the link stays;
// - "-" (standard output), a pipe, a terminal or a character device such as /dev/null:
//   a stream, written through (text outputs only; nothing is replaced);
// - a directory or any other kind of file: refused (InputError), nothing written;
// - a file the command reads (noted in an InputFiles scope, model/io/input_files.hpp),
//   by whatever path or link: refused (InputError), the input untouched.
// A temporary file is removed when its writer is destroyed uncommitted, and by SIGINT,
// SIGTERM or SIGHUP (a handler installed where the signal's disposition is the default,
// which then re-raises the signal), so that no X.tmp.* file outlives an interruption.
#pragma once

#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

#include <sys/types.h>

namespace gradcomp {

struct OutputPlace {
  std::string target;          // the file replaced (path, or what a symbolic link points to)
  bool stream = false;         // written through: "-", a pipe, a terminal, a character device
  std::optional<mode_t> mode;  // an existing regular file's permissions
};
// InputError naming path for a directory or other non-file, and for a stream where
// !allow_stream (a binary output). "-" and "/dev/stdout" are standard output.
OutputPlace PlaceOutput(const std::string& path, bool allow_stream);
bool IsStandardOutput(const std::string& path);

// The descriptor standard output's outputs are written to: 1, unless the command line
// moved its own messages off standard output (to stderr) and kept the real one here.
void SetStandardOutputForOutputs(int fd);

// A temporary file beside a regular output (PlaceOutput, not a stream), with the
// output's permissions, removed unless committed (and by the signals above). Commit
// syncs it to the disk, renames it over the target and syncs the directory.
class TemporaryOutput {
 public:
  // `what`: the output's path for messages. Throws InputError when the directory cannot
  // be written.
  TemporaryOutput(const std::string& what, const OutputPlace& place);
  ~TemporaryOutput();
  TemporaryOutput(const TemporaryOutput&) = delete;
  TemporaryOutput& operator=(const TemporaryOutput&) = delete;
  const std::string& path() const { return tmp_; }
  // The open descriptor (ownership stays here until Close or Commit).
  int fd() const { return fd_; }
  // Closes the descriptor (for a writer that reopens the file by name).
  void Close();
  void Commit();

 private:
  std::string what_, target_, tmp_;
  int fd_ = -1;
  bool committed_ = false;
};

class AtomicOutputFile {
 public:
  // Throws InputError when the output cannot be placed or the directory written.
  explicit AtomicOutputFile(std::string path);
  ~AtomicOutputFile();  // removes the temporary file unless committed
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

  void Write(std::string_view s);
  // Flushes, checks for write errors and puts the file in place (a stream: flushed).
  // Throws on failure.
  void Commit();
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::optional<TemporaryOutput> tmp_;
  std::FILE* f_ = nullptr;
  bool stream_ = false;
};

// Creates the output directory `dir` (and its parents) and checks that files can be
// written in it; InputError naming dir otherwise. What writes into a directory calls
// this before its work, so that a directory it cannot write is refused at once.
void PrepareOutputDirectory(const std::string& dir);

// Writes a whole string atomically (or through, to a stream).
void WriteFileAtomically(const std::string& path, std::string_view content);

// The whole content of a file (any kind, pipes too): every reader of a whole file goes
// through here. InputError naming the path and `what` was expected (e.g. "a column
// mapping (TOML)") for a directory, and when it cannot be opened or read.
std::string ReadWholeFile(const std::string& path, std::string_view what = "a file");

// True when path names a regular file (after symbolic links), whose first bytes can be
// looked at and read again; false for a pipe, a terminal, /dev/stdin fed by a pipe, or
// a path that does not exist. What guesses a format from the first bytes asks this
// first: from a pipe, the bytes it looked at would be lost to the reader after it.
bool IsRegularFile(const std::string& path);

}  // namespace gradcomp
