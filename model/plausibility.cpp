#include "model/plausibility.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fmt/format.h>
#include <utility>

#include "model/common.hpp"
#include "model/recording.hpp"

namespace gradcomp {

namespace {

// Indexed by Quantity, in its order.
constexpr std::array<PhysicalRange, 9> kRanges = {{
    {"the Earth's field", "nT", 20000, 70000, 1e6, true,
     "the Earth's surface field is about 22000 to 67000 nT"},
    {"the RMS field of the first sensor", "nT", 10000, 200000, 1e10, true,
     "the Earth's field plus a vehicle's interference within a fluxgate's usual range"},
    {"the RMS scalar field", "nT", 10000, 200000, 1e10, true,
     "the Earth's field plus a vehicle's interference"},
    {"an induced coefficient K_ij", "1 (dimensionless)", 0, 1, 10, false,
     "a vehicle's induced field at a sensor is at most about the inducing field (the seed's vehicle: 0.5)"},
    {"a permanent field |Bh|", "nT", 0, 100000, 1e6, true, "a fluxgate's usual range is +-100000 nT"},
    {"an eddy-current time constant", "s", 0, 1, 100, false,
     "eddy currents in a hull decay within milliseconds to a fraction of a second"},
    {"a sensor noise sigma", "nT", 0, 100, 1e6, false, "fluxgates have 0.01 to 1 nT of white noise"},
    {"a baseline", "m", 0.05, 10, 100, false, "gradiometer baselines are centimetres to metres"},
    {"a dipole moment |m|", "A m^2", 0, 1e7, 2e12, false, "a large ship's moment is about 1e6 A m^2"},
}};

// Units a field may have been written in, and what one of them is in nT.
constexpr std::array<std::pair<const char*, double>, 5> kFieldUnits = {{
    {"µT", 1e3}, {"mT", 1e6}, {"gauss", 1e5}, {"T", 1e9}, {"pT", 1e-3}}};

bool Plausible(const PhysicalRange& r, double magnitude) {
  return magnitude >= r.plausible_lo && magnitude <= r.plausible_hi;
}

}  // namespace

const PhysicalRange& RangeOf(Quantity q) { return kRanges[static_cast<std::size_t>(q)]; }

std::string FieldUnitGuess(Quantity q, double value_nT) {
  const PhysicalRange& r = RangeOf(q);
  const double m = std::fabs(value_nT);
  if (!r.field || m == 0 || Plausible(r, m)) return "";
  for (const auto& [unit, nT] : kFieldUnits)
    if (Plausible(r, m * nT)) return fmt::format("{}: {:.6g} {} is {:.6g} nT", unit, value_nT, unit, value_nT * nT);
  return "";
}

std::string CheckPlausible(Quantity q, double value, const std::string& where) {
  const PhysicalRange& r = RangeOf(q);
  const double m = std::fabs(value);
  if (!std::isfinite(value))
    throw InputError(fmt::format("{}: {} must be a finite number ({})", where, r.name, r.unit));
  if (m > r.possible_hi)
    throw InputError(fmt::format("{}: {} of {:.6g} {} is not possible: at most {:.6g} {} ({})", where, r.name, value,
                                 r.unit, r.possible_hi, r.unit, r.reason));
  if (m == 0 || Plausible(r, m)) return "";
  const std::string guess = FieldUnitGuess(q, value);
  return fmt::format("{}: {} of {:.6g} {} is outside the plausible {:.6g} to {:.6g} {} ({}){}", where, r.name, value,
                     r.unit, r.plausible_lo, r.plausible_hi, r.unit, r.reason,
                     guess.empty() ? "" : fmt::format("; the number looks like {}: every field in gradcomp is in nT",
                                                      guess));
}

RecordingFieldLevels FieldLevels(const Recording& rec, std::size_t first, std::size_t count) {
  RecordingFieldLevels l;
  const std::size_t end = std::min(rec.rows, first + count);
  double sum_b = 0, sum_f = 0;
  for (std::size_t s = first; s < end; ++s) {
    sum_b += rec.B(s, 0).squaredNorm();
    if (rec.has_f) sum_f += rec.f_nT[s] * rec.f_nT[s];
  }
  const double n = static_cast<double>(end > first ? end - first : 0);
  l.sensor1_rms_nT = n > 0 ? std::sqrt(sum_b / n) : 0.0;
  l.f_rms_nT = n > 0 && rec.has_f ? std::sqrt(sum_f / n) : std::nan("");
  return l;
}

std::vector<std::string> FieldLevelWarnings(const RecordingFieldLevels& levels, const std::string& source) {
  std::vector<std::string> out;
  // Not throwing: a recording's values are bounded by its reader already (|x| <= 1e9).
  for (const auto& [q, v] : {std::pair{Quantity::kRecordedField_nT, levels.sensor1_rms_nT},
                             std::pair{Quantity::kScalarField_nT, levels.f_rms_nT}}) {
    if (!std::isfinite(v)) continue;
    std::string w = CheckPlausible(q, v, source);
    if (!w.empty()) out.push_back(std::move(w));
  }
  return out;
}

}  // namespace gradcomp
