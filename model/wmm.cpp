// World Magnetic Model: COF parser and field synthesis (model/wmm.hpp).
//
// The synthesis follows section 1.2 of the WMM technical report ("The US/UK World
// Magnetic Model for 2025-2030"); the equations are written out next to the code that
// implements them. Notation: phi geodetic latitude, phi' geocentric latitude,
// theta = 90 deg - phi' geocentric colatitude, lambda longitude, r geocentric radius,
// a = 6371.2 km the geomagnetic reference radius, P_n^m the Schmidt semi-normalised
// associated Legendre functions of sin(phi') = cos(theta).
#include "model/wmm.hpp"
#include "model/io/atomic_file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <exception>
#include <iterator>
#include <string>
#include <system_error>
#include <vector>

namespace gradcomp {
namespace {

// WGS-84 ellipsoid: semi-major axis and flattening; e^2 = f (2 - f) is the square of
// the first eccentricity.
constexpr double kWgs84SemiMajor_km = 6378.137;
constexpr double kWgs84Flattening = 1.0 / 298.257223563;
constexpr double kWgs84EccentricitySq = kWgs84Flattening * (2.0 - kWgs84Flattening);
// Geomagnetic reference radius a of the spherical-harmonic expansion (mean Earth radius).
constexpr double kReferenceRadius_km = 6371.2;

constexpr double kRadToDeg = 1.0 / kDegToRad;

// ---------------------------------------------------------------------------------
// COF text handling

std::string_view Trim(std::string_view s) {
  const auto is_space = [](char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
  };
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> Tokens(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t') ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

// The offending line as quoted in a message, shortened when long.
std::string Quoted(std::string_view line) {
  constexpr std::size_t kMax = 70;
  if (line.size() <= kMax) return fmt::format("'{}'", line);
  return fmt::format("'{}...'", line.substr(0, kMax));
}

bool ParseInt(std::string_view tok, int& out) {
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && ptr == tok.data() + tok.size();
}

enum class NumberParse { kOk, kNotANumber, kNotFinite };

// A decimal number; "nan", "inf" and numbers beyond the double range are not finite.
NumberParse ParseFinite(std::string_view tok, double& out) {
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  if (ptr != tok.data() + tok.size()) return NumberParse::kNotANumber;
  if (ec == std::errc::result_out_of_range) return NumberParse::kNotFinite;
  if (ec != std::errc()) return NumberParse::kNotANumber;
  return std::isfinite(out) ? NumberParse::kOk : NumberParse::kNotFinite;
}

// The end of the coefficients: a line of nothing but 9s.
bool IsEndLine(std::string_view trimmed) {
  return !trimmed.empty() &&
         std::all_of(trimmed.begin(), trimmed.end(), [](char c) { return c == '9'; });
}

// Lines of a text, numbered from 1, with the line terminator ("\n" or "\r\n") removed.
class Lines {
 public:
  explicit Lines(std::string_view text) : text_(text) {}
  bool Next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t end = text_.find('\n', pos_);
    const std::size_t stop = end == std::string_view::npos ? text_.size() : end;
    line = text_.substr(pos_, stop - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end == std::string_view::npos ? text_.size() : end + 1;
    ++number_;
    return true;
  }
  // Number of the line last returned (0 before the first).
  int number() const { return number_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  int number_ = 0;
};

// A year as shown in messages: "2025.0" for a whole year, the shortest exact form else.
std::string Year(double y) {
  return y == std::floor(y) ? fmt::format("{:.1f}", y) : fmt::format("{}", y);
}

}  // namespace

// ---------------------------------------------------------------------------------
// Loading

const MagneticModel& MagneticModel::Builtin() {
  static const MagneticModel model = Parse(
#include "model/builtin_wmm.inc"
      , "the built-in WMM2025 (model/data/WMM.COF)");
  return model;
}

const std::array<FieldElementColumn, 14>& FieldElementColumns() {
  static const std::array<FieldElementColumn, 14> columns = {{
      {"x_nT", "nT", "north component", &FieldElements::x_nT},
      {"y_nT", "nT", "east component", &FieldElements::y_nT},
      {"z_nT", "nT", "down component", &FieldElements::z_nT},
      {"h_nT", "nT", "horizontal intensity", &FieldElements::h_nT},
      {"f_nT", "nT", "total intensity", &FieldElements::f_nT},
      {"inclination_deg", "deg", "inclination (down positive)", &FieldElements::inclination_deg},
      {"declination_deg", "deg", "declination (east of true north)", &FieldElements::declination_deg},
      {"xdot_nT_yr", "nT/yr", "secular variation of X", &FieldElements::xdot_nT_yr},
      {"ydot_nT_yr", "nT/yr", "secular variation of Y", &FieldElements::ydot_nT_yr},
      {"zdot_nT_yr", "nT/yr", "secular variation of Z", &FieldElements::zdot_nT_yr},
      {"hdot_nT_yr", "nT/yr", "secular variation of H", &FieldElements::hdot_nT_yr},
      {"fdot_nT_yr", "nT/yr", "secular variation of F", &FieldElements::fdot_nT_yr},
      {"incdot_deg_yr", "deg/yr", "secular variation of I", &FieldElements::incdot_deg_yr},
      {"decdot_deg_yr", "deg/yr", "secular variation of D", &FieldElements::decdot_deg_yr},
  }};
  return columns;
}

MagneticModel MagneticModel::Load(const std::string& path) {
  return Parse(ReadWholeFile(path, "a magnetic model coefficient file (WMM.COF)"), path);
}

MagneticModel MagneticModel::Parse(std::string_view text, std::string_view source_name) {
  const auto fail = [&](int line_number, const std::string& what) -> InputError {
    return InputError(fmt::format("{}: line {}: {}", source_name, line_number, what));
  };

  Lines lines(text);
  std::string_view line;
  MagneticModel model;

  // Header: "epoch model-name release-date".
  bool have_header = false;
  while (lines.Next(line)) {
    const std::string_view t = Trim(line);
    if (t.empty()) continue;
    const std::vector<std::string_view> tok = Tokens(t);
    double epoch = 0.0;
    if (tok.size() != 3 || ParseFinite(tok[0], epoch) != NumberParse::kOk)
      throw fail(lines.number(), fmt::format("expected the header 'epoch model-name release-date' "
                                             "(e.g. '2025.0 WMM-2025 11/13/2024'), got {}",
                                             Quoted(t)));
    model.epoch_year_ = epoch;
    model.name_ = std::string(tok[1]);
    model.release_date_ = std::string(tok[2]);
    have_header = true;
    break;
  }
  if (!have_header)
    throw fail(lines.number() + 1,
               "expected the header 'epoch model-name release-date', got end of file");

  // Coefficients: "n m g h gdot hdot" until a line of 9s. first_line[i] remembers where
  // coefficient i was given (0: not yet), to report repeats and gaps.
  std::array<int, kCoefficientCount> first_line{};
  int given = 0;
  int end_line = 0;
  while (lines.Next(line)) {
    const std::string_view t = Trim(line);
    if (t.empty()) continue;
    if (IsEndLine(t)) {
      end_line = lines.number();
      break;
    }
    const std::vector<std::string_view> tok = Tokens(t);
    int n = 0;
    int m = 0;
    if (tok.size() != 6 || !ParseInt(tok[0], n) || !ParseInt(tok[1], m))
      throw fail(lines.number(),
                 fmt::format("expected 'n m g h gdot hdot' (two integers and four numbers) "
                             "or a line of 9s ending the coefficients, got {}",
                             Quoted(t)));
    if (n < 1 || n > kMaxDegree)
      throw fail(lines.number(),
                 fmt::format("degree n = {} outside 1..{}, in {}", n, kMaxDegree, Quoted(t)));
    if (m < 0 || m > n)
      throw fail(lines.number(),
                 fmt::format("order m = {} outside 0..n = 0..{}, in {}", m, n, Quoted(t)));
    static constexpr std::array<const char*, 4> kField = {"g", "h", "gdot", "hdot"};
    std::array<double, 4> v{};
    for (std::size_t k = 0; k < 4; ++k) {
      const NumberParse r = ParseFinite(tok[k + 2], v[k]);
      if (r == NumberParse::kNotANumber)
        throw fail(lines.number(),
                   fmt::format("expected 'n m g h gdot hdot': {} = '{}' is not a number, in {}",
                               kField[k], tok[k + 2], Quoted(t)));
      if (r == NumberParse::kNotFinite)
        throw fail(lines.number(), fmt::format("{} = '{}' is not a finite number, in {}", kField[k],
                                               tok[k + 2], Quoted(t)));
    }
    // cos(0 lambda) = 1 and sin(0 lambda) = 0: a zonal term (m = 0) has no h.
    if (m == 0 && (v[1] != 0.0 || v[3] != 0.0))
      throw fail(lines.number(),
                 fmt::format("h and hdot must be 0 for order m = 0 (a zonal term has no sine "
                             "part), in {}",
                             Quoted(t)));
    const auto i = static_cast<std::size_t>(Index(n, m));
    if (first_line[i] != 0)
      throw fail(lines.number(),
                 fmt::format("coefficient n = {}, m = {} given again (first on line {})", n, m,
                             first_line[i]));
    first_line[i] = lines.number();
    ++given;
    model.g_nT_[i] = v[0];
    model.h_nT_[i] = v[1];
    model.gdot_nT_yr_[i] = v[2];
    model.hdot_nT_yr_[i] = v[3];
  }

  constexpr int kExpected = kCoefficientCount - 1;  // every (n, m) but (0, 0)
  if (end_line == 0)
    throw fail(lines.number() + 1,
               fmt::format("expected a line of 9s ending the coefficients, got end of file "
                           "(truncated? {} of the {} coefficients to degree {} were read)",
                           given, kExpected, kMaxDegree));

  if (given != kExpected) {
    std::string missing;
    int listed = 0;
    for (int n = 1; n <= kMaxDegree; ++n)
      for (int m = 0; m <= n; ++m)
        if (first_line[static_cast<std::size_t>(Index(n, m))] == 0) {
          if (listed < 6) missing += fmt::format("{}(n {}, m {})", listed ? ", " : "", n, m);
          ++listed;
        }
    if (listed > 6) missing += fmt::format(" and {} more", listed - 6);
    throw fail(end_line, fmt::format("the coefficients end here but {} of the {} to degree {} are "
                                     "missing: {}",
                                     kExpected - given, kExpected, kMaxDegree, missing));
  }

  // After the end line only further lines of 9s (the standard file has two) or blanks.
  while (lines.Next(line)) {
    const std::string_view t = Trim(line);
    if (!t.empty() && !IsEndLine(t))
      throw fail(lines.number(),
                 fmt::format("expected nothing but lines of 9s after the end of the "
                             "coefficients (line {}), got {}",
                             end_line, Quoted(t)));
  }
  return model;
}

// ---------------------------------------------------------------------------------
// Field synthesis

FieldElements MagneticModel::Evaluate(const GeodeticPoint& point) const {
  const auto fail = [&](const std::string& what) -> InputError {
    return InputError(fmt::format("{}: {}", name_, what));
  };
  if (!std::isfinite(point.latitude_deg))
    throw fail(fmt::format("latitude {} deg is not a finite number", point.latitude_deg));
  if (!std::isfinite(point.longitude_deg))
    throw fail(fmt::format("longitude {} deg is not a finite number", point.longitude_deg));
  if (!std::isfinite(point.height_km))
    throw fail(fmt::format("height {} km is not a finite number", point.height_km));
  if (!std::isfinite(point.decimal_year))
    throw fail(fmt::format("date {} (decimal year) is not a finite number", point.decimal_year));
  if (point.latitude_deg < -90.0 || point.latitude_deg > 90.0)
    throw fail(fmt::format("latitude {} deg outside [-90, 90]", point.latitude_deg));
  if (point.height_km < kMinHeight_km || point.height_km > kMaxHeight_km)
    throw fail(
        fmt::format("height {} km outside the model's range [{}, {}] km above the WGS-84 "
                    "ellipsoid",
                    point.height_km, kMinHeight_km, kMaxHeight_km));
  if (point.decimal_year < valid_from_year() || point.decimal_year > valid_until_year())
    throw fail(fmt::format(
        "date {} outside the model's validity window {} to {} (epoch to epoch + "
        "{} years)",
        point.decimal_year, Year(valid_from_year()), Year(valid_until_year()), kValidityYears));

  // --- Geodetic to geocentric spherical coordinates (report, section 1.2).
  //   R_c = A / sqrt(1 - e^2 sin^2 phi)        radius of curvature in the prime vertical
  //   p   = (R_c + h) cos phi                   distance from the rotation axis
  //   z   = (R_c (1 - e^2) + h) sin phi         distance from the equatorial plane
  //   r   = sqrt(p^2 + z^2),  phi' = arcsin(z / r)
  // (At latitude +-90, cos phi evaluates to 6e-17 rather than 0: a point 0.4 nm from the
  // pole. Nothing below divides by it, so that is harmless.)
  const double phi = point.latitude_deg * kDegToRad;
  const double sin_phi = std::sin(phi);
  const double cos_phi = std::cos(phi);
  const double lambda = std::remainder(point.longitude_deg, 360.0) * kDegToRad;  // exact wrap

  const double rc_km =
      kWgs84SemiMajor_km / std::sqrt(1.0 - kWgs84EccentricitySq * sin_phi * sin_phi);
  const double p_km = (rc_km + point.height_km) * cos_phi;
  const double z_km = (rc_km * (1.0 - kWgs84EccentricitySq) + point.height_km) * sin_phi;
  const double r_km = std::hypot(p_km, z_km);
  const double sin_phic = z_km / r_km;  // sin phi' = cos theta
  const double cos_phic = p_km / r_km;  // cos phi' = sin theta >= 0

  // --- Schmidt semi-normalised associated Legendre functions of mu = sin phi'.
  //   P_n^m(mu) = sqrt(2 (n-m)! / (n+m)!) P_{n,m}(mu) for m > 0, P_{n,0}(mu) for m = 0,
  //   P_{n,m}(mu) = (1 - mu^2)^(m/2) d^m/dmu^m P_n(mu)      (Ferrers, no Condon-Shortley phase)
  // Every P_n^m carries the factor sin^m theta: P_n^m = sin^m(theta) T_n^m(cos theta) with
  // T a polynomial. The recursions run on T, which is regular everywhere:
  //   T_0^0 = 1, T_1^1 = 1, T_m^m = sqrt((2m-1)/(2m)) T_{m-1}^{m-1}            (m >= 2)
  //   T_n^m = [(2n-1) cos(theta) T_{n-1}^m - sqrt((n-1)^2 - m^2) T_{n-2}^m] / sqrt(n^2 - m^2)
  // From T: P_n^m = sin^m T_n^m, and the quotient P_n^m / cos phi' = sin^(m-1) T_n^m that
  // the east component needs (m >= 1), without dividing by cos phi'. At a geographic pole
  // (sin theta = 0) only the m = 1 quotients survive, T_n^1(+-1): this is the report's
  // special treatment of Y at the poles (the limit of P_n^1(sin phi') / cos phi'), here
  // without a separate branch and continuous with the points around the pole.
  // The theta-derivative follows by differentiating the same recursion:
  //   dP_m^m/dtheta = m cos(theta) sin^(m-1)(theta) T_m^m
  //   dP_n^m/dtheta = [(2n-1) (cos(theta) dP_{n-1}^m - sin(theta) P_{n-1}^m)
  //                    - sqrt((n-1)^2 - m^2) dP_{n-2}^m] / sqrt(n^2 - m^2)
  // and dP_n^m/dphi' = -dP_n^m/dtheta.
  const double ct = sin_phic;
  const double st = cos_phic;
  Coefficients p{};       // P_n^m
  Coefficients dp{};      // dP_n^m / dtheta
  Coefficients p_over{};  // P_n^m / cos phi' (m >= 1)
  double t_mm = 1.0;      // T_m^m
  double st_m = 1.0;      // sin^m theta
  double st_m1 = 1.0;     // sin^(m-1) theta (m >= 1)
  for (int m = 0; m <= kMaxDegree; ++m) {
    if (m >= 2) t_mm *= std::sqrt((2.0 * m - 1.0) / (2.0 * m));
    if (m >= 1) st_m *= st;
    if (m >= 2) st_m1 *= st;
    double t1 = t_mm, t2 = 0.0;  // T_{n-1}^m, T_{n-2}^m while stepping n
    double p1 = st_m * t_mm;     // P_{n-1}^m
    double d1 = m >= 1 ? m * ct * st_m1 * t_mm : 0.0, d2 = 0.0;
    const auto mm = static_cast<std::size_t>(Index(m, m));
    p[mm] = p1;
    dp[mm] = d1;
    p_over[mm] = m >= 1 ? st_m1 * t_mm : 0.0;
    for (int n = m + 1; n <= kMaxDegree; ++n) {
      const double inv = 1.0 / std::sqrt(static_cast<double>(n * n - m * m));
      const double c2 = std::sqrt(static_cast<double>((n - 1) * (n - 1) - m * m));
      const double t0 = ((2.0 * n - 1.0) * ct * t1 - c2 * t2) * inv;
      const double d0 = ((2.0 * n - 1.0) * (ct * d1 - st * p1) - c2 * d2) * inv;
      const auto i = static_cast<std::size_t>(Index(n, m));
      p[i] = st_m * t0;
      dp[i] = d0;
      p_over[i] = m >= 1 ? st_m1 * t0 : 0.0;
      t2 = t1;
      t1 = t0;
      p1 = p[i];
      d2 = d1;
      d1 = d0;
    }
  }

  // --- Gauss coefficients at the date (report, section 1.2):
  //   g_n^m(t) = g_n^m(t0) + (t - t0) gdot_n^m(t0),   h_n^m(t) likewise.
  const double dt_yr = point.decimal_year - epoch_year_;

  // --- Field in geocentric spherical components (report, equations 10-12), with
  // V = a sum_n (a/r)^(n+1) sum_m [g cos(m lambda) + h sin(m lambda)] P_n^m(sin phi'),
  // B = -grad V:
  //   X' = -1/r dV/dphi'  = -sum (a/r)^(n+2) sum [g cos + h sin] dP_n^m/dphi'
  //   Y' = -1/(r cos phi') dV/dlambda
  //      =  sum (a/r)^(n+2) sum m [g sin(m lambda) - h cos(m lambda)] P_n^m / cos phi'
  //   Z' =  dV/dr         = -sum (n+1) (a/r)^(n+2) sum [g cos + h sin] P_n^m
  // The secular variation Xdot', Ydot', Zdot' is the same synthesis with gdot, hdot
  // (the position is fixed, only the coefficients move).
  std::array<double, kMaxDegree + 1> cos_ml{};
  std::array<double, kMaxDegree + 1> sin_ml{};
  for (int m = 0; m <= kMaxDegree; ++m) {
    cos_ml[static_cast<std::size_t>(m)] = std::cos(m * lambda);
    sin_ml[static_cast<std::size_t>(m)] = std::sin(m * lambda);
  }
  const double a_over_r = kReferenceRadius_km / r_km;
  double radial = a_over_r * a_over_r;  // (a/r)^(n+2), advanced before use
  double xs = 0.0, ys = 0.0, zs = 0.0;
  double xds = 0.0, yds = 0.0, zds = 0.0;
  for (int n = 1; n <= kMaxDegree; ++n) {
    radial *= a_over_r;
    double sx = 0.0, sy = 0.0, sz = 0.0, sxd = 0.0, syd = 0.0, szd = 0.0;
    for (int m = 0; m <= n; ++m) {
      const auto i = static_cast<std::size_t>(Index(n, m));
      const auto k = static_cast<std::size_t>(m);
      const double g = g_nT_[i] + dt_yr * gdot_nT_yr_[i];
      const double h = h_nT_[i] + dt_yr * hdot_nT_yr_[i];
      const double even = g * cos_ml[k] + h * sin_ml[k];
      const double odd = m * (g * sin_ml[k] - h * cos_ml[k]);
      const double even_dot = gdot_nT_yr_[i] * cos_ml[k] + hdot_nT_yr_[i] * sin_ml[k];
      const double odd_dot = m * (gdot_nT_yr_[i] * sin_ml[k] - hdot_nT_yr_[i] * cos_ml[k]);
      sx += even * dp[i];  // -dP/dphi' = +dP/dtheta
      sy += odd * p_over[i];
      sz += even * p[i];
      sxd += even_dot * dp[i];
      syd += odd_dot * p_over[i];
      szd += even_dot * p[i];
    }
    xs += radial * sx;
    ys += radial * sy;
    zs -= (n + 1) * radial * sz;
    xds += radial * sxd;
    yds += radial * syd;
    zds -= (n + 1) * radial * szd;
  }

  // --- Rotation to the geodetic frame (report, section 1.2): the spherical north/down
  // pair is turned about east by psi = phi' - phi, the angle between the radius and
  // the ellipsoid normal:
  //   X = X' cos psi - Z' sin psi,   Y = Y',   Z = X' sin psi + Z' cos psi
  // and the same for the rates.
  const double cos_psi = cos_phic * cos_phi + sin_phic * sin_phi;
  const double sin_psi = sin_phic * cos_phi - cos_phic * sin_phi;
  FieldElements e;
  e.x_nT = xs * cos_psi - zs * sin_psi;
  e.y_nT = ys;
  e.z_nT = xs * sin_psi + zs * cos_psi;
  e.xdot_nT_yr = xds * cos_psi - zds * sin_psi;
  e.ydot_nT_yr = yds;
  e.zdot_nT_yr = xds * sin_psi + zds * cos_psi;

  // --- Magnetic elements (report, section 1.2):
  //   H = sqrt(X^2 + Y^2),  F = sqrt(H^2 + Z^2),  D = arctan(Y / X),  I = arctan(Z / H)
  // and their secular variation, the time derivatives of the same expressions:
  //   Hdot = (X Xdot + Y Ydot) / H
  //   Fdot = (X Xdot + Y Ydot + Z Zdot) / F
  //   Ddot = (X Ydot - Y Xdot) / H^2      (rad/yr, converted to deg/yr)
  //   Idot = (H Zdot - Z Hdot) / F^2      (rad/yr, converted to deg/yr)
  // D and its rate are undefined where H = 0 (the magnetic dip poles).
  e.h_nT = std::hypot(e.x_nT, e.y_nT);
  e.f_nT = std::hypot(e.h_nT, e.z_nT);
  e.declination_deg = std::atan2(e.y_nT, e.x_nT) * kRadToDeg;
  e.inclination_deg = std::atan2(e.z_nT, e.h_nT) * kRadToDeg;
  e.hdot_nT_yr = (e.x_nT * e.xdot_nT_yr + e.y_nT * e.ydot_nT_yr) / e.h_nT;
  e.fdot_nT_yr = (e.x_nT * e.xdot_nT_yr + e.y_nT * e.ydot_nT_yr + e.z_nT * e.zdot_nT_yr) / e.f_nT;
  e.decdot_deg_yr = (e.x_nT * e.ydot_nT_yr - e.y_nT * e.xdot_nT_yr) / (e.h_nT * e.h_nT) * kRadToDeg;
  e.incdot_deg_yr = (e.h_nT * e.zdot_nT_yr - e.z_nT * e.hdot_nT_yr) / (e.f_nT * e.f_nT) * kRadToDeg;
  return e;
}

}  // namespace gradcomp
