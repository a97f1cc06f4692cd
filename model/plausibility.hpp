// Physical plausibility of the numbers a user gives (SPEC "Units and plausible
// values"): every quantity gradcomp takes in a fixed unit has a range of plausible
// values (outside it: a warning that names the unit the number looks like) and a
// range of possible ones (outside it: an InputError). One table holds them all.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace gradcomp {

enum class Quantity {
  kEarthField_nT,       // [background] intensity_nT: the Earth's field (nT)
  kRecordedField_nT,    // RMS |B| of a recording's first vector sensor (nT)
  kScalarField_nT,      // RMS f_nT of a recording's scalar magnetometer (nT)
  kInducedCoefficient,  // an entry of a soft-iron matrix K (dimensionless, seed eq. 6)
  kPermanentField_nT,   // |Bh| of a sensor's hard-iron field (nT, seed eq. 7)
  kEddyTime_s,          // an entry of an eddy-current matrix E_s (s)
  kSensorNoise_nT,      // a fluxgate's white noise (nT)
  kBaseline_m,          // a baseline of the array (m)
  kMoment_Am2,          // |m| of a target dipole (A m^2)
};

struct PhysicalRange {
  const char* name;         // what it is, for messages
  const char* unit;         // the unit the number must be in
  double plausible_lo;      // |value| in [plausible_lo, plausible_hi]: no word
  double plausible_hi;
  double possible_hi;       // |value| above this: refused
  bool field;               // a magnetic field: the unit guess applies
  const char* reason;       // why the plausible range is what it is
};

const PhysicalRange& RangeOf(Quantity q);

// "" when |value| is plausible (or exactly zero, which every quantity may be: "none");
// else a warning naming `where`, the value, the plausible range and, for a field whose
// value times 1e3, 1e5, 1e9 or 1e-3 would be plausible, the unit it looks like (µT,
// gauss, T or pT). Throws InputError naming `where` when |value| is beyond
// possible_hi, or not finite.
std::string CheckPlausible(Quantity q, double value, const std::string& where);

// The unit a field of magnitude `value_nT` looks like when it is not plausible in nT
// for quantity q ("µT: 48 µT is 48000 nT"), or "" when no unit makes it plausible.
std::string FieldUnitGuess(Quantity q, double value_nT);

struct Recording;

// The root-mean-square magnitude (nT) of sensor 1's field over rows [first, first + count)
// of a recording, and of its scalar magnetometer f_nT when it has one (else NaN).
struct RecordingFieldLevels {
  double sensor1_rms_nT = 0;
  double f_rms_nT = 0;
};
RecordingFieldLevels FieldLevels(const Recording& rec, std::size_t first, std::size_t count);

// The warnings (CheckPlausible, kRecordedField_nT and kScalarField_nT) of those levels,
// naming `source`: a recording in µT, gauss or pT read as nT.
std::vector<std::string> FieldLevelWarnings(const RecordingFieldLevels& levels, const std::string& source);

}  // namespace gradcomp
