// libFuzzer target: the Recording CSV reader. Bad input must end in InputError;
// anything else (another exception, a crash, a sanitizer report, a leak) is a bug.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "model/io/recording_csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    gradcomp::ReadOptions opt;
    opt.keep_lines = size % 2 == 0;
    const gradcomp::Recording rec = gradcomp::ParseRecordingCsv(text, "fuzz.csv", opt);
    if (rec.rows > 0) (void)rec.Slice(0, rec.rows);
  } catch (const gradcomp::InputError&) {
  }
  return 0;
}
