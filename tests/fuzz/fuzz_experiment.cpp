// libFuzzer target: the experiment/scenario TOML loader and sweep expansion.
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <toml++/toml.h>

#include "experiments/config/config.hpp"
#include "experiments/config/sweep.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  toml::table t;
  try {
    t = toml::parse(text, std::string_view("fuzz.toml"));
  } catch (const toml::parse_error&) {
    return 0;  // not TOML: the file reader reports it with its line
  }
  try {
    const gradcomp::ExperimentConfig cfg = gradcomp::ParseExperiment(t, "fuzz.toml");
    if (cfg.sweep.size() <= 3) (void)gradcomp::ExpandSweep(cfg);
    if (const toml::table* a = t["array"].as_table()) (void)gradcomp::ParseArray(*a, "fuzz.toml", "array");
  } catch (const gradcomp::InputError&) {
  }
  return 0;
}
