// libFuzzer target: the coefficients JSON reader.
#include <cstddef>
#include <cstdint>
#include <string>

#include "experiments/results/coefficients_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const gradcomp::CoefficientsFile c = gradcomp::ParseCoefficients(text, "fuzz.json");
    (void)gradcomp::CoefficientsToJson(c);
  } catch (const gradcomp::InputError&) {
  }
  return 0;
}
