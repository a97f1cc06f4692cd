#include "experiments/config/trial_mode.hpp"

#include <fmt/format.h>

#include "model/common.hpp"

namespace gradcomp {

namespace {
constexpr const char* kPriorSuffix = "+prior";
}

std::string ToString(TrialMode m) { return std::string(ToString(m.mode)) + (m.prior ? kPriorSuffix : ""); }

TrialMode TrialModeFromString(const std::string& s) {
  const std::string suffix(kPriorSuffix);
  const bool prior = s.size() > suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
  const std::string base = prior ? s.substr(0, s.size() - suffix.size()) : s;
  for (Mode m : {Mode::kConstraint, Mode::kReference, Mode::kScalar, Mode::kIntegrated})
    if (base == ToString(m)) return {m, prior};
  throw InputError(fmt::format("\"constraint\", \"reference\", \"scalar\" or \"integrated\", each also with "
                               "\"+prior\" (a [prior] calibration updated), got \"{}\"",
                               s));
}

}  // namespace gradcomp
