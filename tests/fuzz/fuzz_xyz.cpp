// libFuzzer target: the SGL XYZ reader, whole (ParseXyz) and a chunk of rows at a time
// (XyzFileReader, as import reads it). Bad input must end in InputError; anything else
// (another exception, a crash, a sanitizer report, a leak) is a bug.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "model/common.hpp"
#include "model/io/xyz_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    (void)gradcomp::ParseXyz(text, "fuzz.xyz");
  } catch (const gradcomp::InputError&) {
  }
  try {
    gradcomp::XyzFileReader reader(text, "fuzz.xyz");
    gradcomp::ColumnTable chunk;
    while (reader.Next(chunk, 1 + size % 7)) {
    }
  } catch (const gradcomp::InputError&) {
  }
  return 0;
}
