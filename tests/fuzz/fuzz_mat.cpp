// libFuzzer target: the MATLAB .mat reader (the structural check of a v5 file, then
// matio). Bad input must end in InputError; anything else (another exception, a crash,
// a sanitizer report, a leak, an allocation beyond what the input holds) is a bug. A
// v7.3 file (header version 0x0200) is HDF5 inside, read by the HDF5 library, whose
// robustness against damaged files is its own: such inputs are left out.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "model/common.hpp"
#include "model/io/mat_file.hpp"

namespace {

// One temporary file for the process (matio reads files by name), removed at exit.
const std::string& InputPath() {
  static const std::string path = [] {
    std::string p = (std::filesystem::temp_directory_path() / "gradcomp-fuzz-mat-XXXXXX").string();
    const int fd = ::mkstemp(p.data());
    if (fd >= 0) ::close(fd);
    std::atexit([] { std::remove(InputPath().c_str()); });
    return p;
  }();
  return path;
}

bool IsV73(const std::uint8_t* data, std::size_t size) {
  if (size < 128) return false;
  const bool little = data[126] == 'I' && data[127] == 'M';
  const unsigned version = little ? data[124] | (data[125] << 8) : (data[124] << 8) | data[125];
  return version == 0x0200;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (IsV73(data, size)) return 0;
  std::FILE* f = std::fopen(InputPath().c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    (void)gradcomp::ReadMatFile(InputPath());
  } catch (const gradcomp::InputError&) {
  }
  return 0;
}
