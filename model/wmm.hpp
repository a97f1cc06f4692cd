// The World Magnetic Model (WMM2025 and any model in the same COF format): the Earth's
// main (core) field and its secular variation, from a spherical-harmonic expansion of
// the internal potential to degree and order 12.
//
// Reference: "The US/UK World Magnetic Model for 2025-2030: Technical Report" (NOAA NCEI
// and BGS), section 1.2, the model equations. The coefficient file of WMM2025 ships as
// model/data/WMM.COF (provenance in model/data/WMM.md).
//
// Conventions: geodetic coordinates on the WGS-84 ellipsoid; field components in the
// local geodetic frame, X north, Y east, Z down (so Z > 0 in the northern hemisphere);
// declination D east of true north, inclination I positive downwards.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "model/common.hpp"

namespace gradcomp {

// Where and when the field is wanted.
struct GeodeticPoint {
  double latitude_deg = 0.0;   // geodetic (WGS-84), north positive; must lie in [-90, 90]
  double longitude_deg = 0.0;  // east positive; any finite value (wrapped to [-180, 180])
  double height_km = 0.0;      // above the WGS-84 ellipsoid (not above mean sea level)
  double decimal_year = 0.0;   // e.g. 2027.5 for 1 July 2027 (approximately)
};

// The seven magnetic elements and their rates of change (secular variation).
struct FieldElements {
  double x_nT = 0.0;             // north component
  double y_nT = 0.0;             // east component
  double z_nT = 0.0;             // down component
  double h_nT = 0.0;             // horizontal intensity sqrt(X^2 + Y^2)
  double f_nT = 0.0;             // total intensity sqrt(H^2 + Z^2)
  double inclination_deg = 0.0;  // I = atan2(Z, H), positive when the field points down
  double declination_deg = 0.0;  // D = atan2(Y, X), positive east of true north

  double xdot_nT_yr = 0.0;
  double ydot_nT_yr = 0.0;
  double zdot_nT_yr = 0.0;
  double hdot_nT_yr = 0.0;
  double fdot_nT_yr = 0.0;
  double incdot_deg_yr = 0.0;
  double decdot_deg_yr = 0.0;
};

// The elements in one table, in this order (x_nT .. decdot_deg_yr): each one's name as
// files and the Python module spell it (the member's name), its unit, what it is and
// where it is.
struct FieldElementColumn {
  const char* name;
  const char* unit;
  const char* description;
  double FieldElements::*value;
};
const std::array<FieldElementColumn, 14>& FieldElementColumns();

// A main-field model read from a COF coefficient file: Gauss coefficients g, h (nT) at
// the epoch t0 and their secular variation gdot, hdot (nT/yr), each to degree 12.
class MagneticModel {
 public:
  static constexpr int kMaxDegree = 12;
  // The altitude range over which the WMM is specified: from 1 km below the WGS-84
  // ellipsoid to 850 km above it. Evaluate refuses heights outside it.
  static constexpr double kMinHeight_km = -1.0;
  static constexpr double kMaxHeight_km = 850.0;
  // A WMM is valid for five years from its epoch (the linear secular variation is a
  // forecast and degrades beyond that); Evaluate refuses dates outside
  // [epoch, epoch + kValidityYears], both ends included.
  static constexpr double kValidityYears = 5.0;

  // Reads a COF file. Throws InputError when the file cannot be read or is malformed
  // (the message names the file, the line and what was expected).
  static MagneticModel Load(const std::string& path);

  // Parses the text of a COF file; source_name names it in error messages. The layout:
  //   a header line "epoch model-name release-date", e.g. "2025.0 WMM-2025 11/13/2024";
  //   one line "n m g h gdot hdot" for every 1 <= n <= 12, 0 <= m <= n (any order,
  //   each exactly once; h and hdot are 0 for m = 0);
  //   a line of 9s that ends the coefficients (more lines of 9s may follow).
  // Blank lines are ignored; anything else, a non-finite value, a degree or order out of
  // range, a repeated or missing coefficient or a missing end line is an InputError.
  static MagneticModel Parse(std::string_view text, std::string_view source_name);
  // The model shipped with the project (WMM2025, model/data/WMM.COF, embedded in the
  // program at build time), parsed once.
  static const MagneticModel& Builtin();

  // The field and its secular variation at a point. Throws InputError for a non-finite
  // input, a latitude outside [-90, 90], a height outside [kMinHeight_km, kMaxHeight_km]
  // or a date outside [valid_from_year(), valid_until_year()]. At a geographic pole the
  // north and east directions are undefined: X, Y (and so D) are the limits on
  // approaching the pole along the given meridian, while Z, H, F and I do not depend
  // on the longitude there. All are finite, except exactly at a magnetic dip pole
  // (H = 0), where D is undefined and the rates of H, D are not finite.
  FieldElements Evaluate(const GeodeticPoint& point) const;

  double epoch_year() const { return epoch_year_; }
  const std::string& name() const { return name_; }                  // e.g. "WMM-2025"
  const std::string& release_date() const { return release_date_; }  // as in the header
  double valid_from_year() const { return epoch_year_; }
  double valid_until_year() const { return epoch_year_ + kValidityYears; }

  // Gauss coefficient g_n^m, h_n^m (nT) and their rates (nT/yr) at the epoch;
  // 1 <= n <= kMaxDegree, 0 <= m <= n (not range-checked).
  double g_nT(int n, int m) const { return g_nT_[Index(n, m)]; }
  double h_nT(int n, int m) const { return h_nT_[Index(n, m)]; }
  double gdot_nT_yr(int n, int m) const { return gdot_nT_yr_[Index(n, m)]; }
  double hdot_nT_yr(int n, int m) const { return hdot_nT_yr_[Index(n, m)]; }

 private:
  static constexpr int kCoefficientCount = (kMaxDegree + 1) * (kMaxDegree + 2) / 2;
  // Triangular storage, (n, m) at n (n + 1) / 2 + m; the slot (0, 0) stays zero.
  static constexpr int Index(int n, int m) { return n * (n + 1) / 2 + m; }
  using Coefficients = std::array<double, kCoefficientCount>;

  MagneticModel() = default;

  double epoch_year_ = 0.0;
  std::string name_;
  std::string release_date_;
  Coefficients g_nT_{};
  Coefficients h_nT_{};
  Coefficients gdot_nT_yr_{};
  Coefficients hdot_nT_yr_{};
};

}  // namespace gradcomp
