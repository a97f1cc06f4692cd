#include "estimators/tolles_lawson_model.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fmt/format.h>

#include "estimators/estimator.hpp"

namespace gradcomp {

namespace {

const char* const kModel = "tolles-lawson";

[[noreturn]] void Bad(const std::string& key, const std::string& value, const std::string& expected) {
  throw InputError(fmt::format("model '{}' setting '{}': expected {}, got '{}'", kModel, key, expected, value));
}

double ParseNumber(const std::string& key, const std::string& text) {
  double v = 0;
  std::string s = text;
  while (!s.empty() && s.front() == ' ') s.erase(0, 1);
  while (!s.empty() && s.back() == ' ') s.pop_back();
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || res.ec != std::errc() || res.ptr != s.data() + s.size() || !std::isfinite(v))
    Bad(key, text, "a finite number");
  return v;
}

long long ParseInteger(const std::string& key, const std::string& text) {
  long long v = 0;
  const auto res = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || res.ec != std::errc() || res.ptr != text.data() + text.size()) Bad(key, text, "an integer");
  return v;
}

// Scale and default box of one column's coefficient (nT); see the header.
struct ColumnScale {
  double scale, box;
};
ColumnScale ScaleOf(TlTerm t, const TlModelSettings& s) {
  const bool earth = !s.filter;  // unfiltered: induced and bias carry the earth's field
  switch (t) {
    case TlTerm::kPermanent: return {10.0, 1000.0};
    case TlTerm::kInduced6:
    case TlTerm::kInduced5:
    case TlTerm::kInduced3:
    case TlTerm::kBias:
      return earth ? ColumnScale{s.bt_scale_nT / 5.0, 2.0 * s.bt_scale_nT} : ColumnScale{10.0, 1000.0};
    case TlTerm::kEddy9:
    case TlTerm::kEddy8:
    case TlTerm::kEddy3:
    case TlTerm::kFdm3: return {100.0, 5000.0};
  }
  return {1.0, 1.0};
}

std::string Join(const std::vector<TlTerm>& terms) {
  std::vector<std::string> n;
  for (TlTerm t : terms) n.push_back(TlTermName(t));
  return fmt::format("{}", fmt::join(n, ","));
}

}  // namespace

const SettingTable& TlModelSettings::Table() {
  static const SettingTable table = {
      {"terms", SettingType::kName, "permanent,induced,eddy", "",
       "the terms of the design, comma-separated: permanent (3), induced (6; or induced5, induced3), eddy (9; or "
       "eddy8, eddy3), fdm (the cosines' derivatives, 3), bias (1)"},
      {"bt_scale_nT", SettingType::kNumber, "50000", "> 0", "the field scale of the induced and eddy terms (nT)"},
      {"band_hz", SettingType::kName, "0.1,0.9", "",
       "the band-pass filter of design and target, LOW,HIGH in Hz (0 <= LOW < HIGH), or none"},
      {"filter_order", SettingType::kInteger, "4", "[1, 20]", "the Butterworth filter's order"},
      {"trim", SettingType::kInteger, "20", ">= 0", "rows left out at either end after filtering"},
  };
  return table;
}

TlModelSettings TlModelSettings::Read(const Settings& s) {
  TlModelSettings t;
  for (const auto& [key, value] : s.values()) {
    if (key == "terms") {
      try {
        t.terms = ParseTlTerms(value);
      } catch (const InputError& e) {
        throw InputError(fmt::format("model '{}' setting 'terms': {}", kModel, e.what()));
      }
    } else if (key == "bt_scale_nT") {
      t.bt_scale_nT = ParseNumber(key, value);
    } else if (key == "band_hz") {
      if (value == "none") {
        t.filter = false;
        continue;
      }
      const auto comma = value.find(',');
      if (comma == std::string::npos || value.find(',', comma + 1) != std::string::npos)
        Bad(key, value, "LOW,HIGH in Hz (e.g. 0.1,0.9) or none");
      t.filter = true;
      t.band_low_hz = ParseNumber(key, value.substr(0, comma));
      t.band_high_hz = ParseNumber(key, value.substr(comma + 1));
    } else if (key == "filter_order") {
      t.filter_order = static_cast<int>(std::clamp<long long>(ParseInteger(key, value), -1, 1000));
    } else if (key == "trim") {
      t.trim = static_cast<int>(std::clamp<long long>(ParseInteger(key, value), -1, 1000000000));
    } else {
      throw std::logic_error("TlModelSettings::Read: a key the table does not know: " + key);
    }
  }
  std::string err;
  if (!t.IsValid(&err)) throw InputError(fmt::format("model '{}' setting {}", kModel, err));
  return t;
}

bool TlModelSettings::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (terms.empty()) return fail("'terms': at least one Tolles-Lawson term is needed");
  if (!(bt_scale_nT > 0) || !std::isfinite(bt_scale_nT))
    return fail(fmt::format("'bt_scale_nT': expected a positive number of nT, got {}", bt_scale_nT));
  if (filter) {
    if (!(band_low_hz >= 0) || !(band_high_hz > band_low_hz) || !std::isfinite(band_high_hz))
      return fail(fmt::format("'band_hz': expected LOW,HIGH with 0 <= LOW < HIGH (Hz), got {},{}", band_low_hz,
                              band_high_hz));
    if (filter_order < 1 || filter_order > 20)
      return fail(fmt::format("'filter_order': expected 1..20, got {}", filter_order));
    if (trim < 0) return fail(fmt::format("'trim': expected >= 0 rows, got {}", trim));
  }
  return true;
}

TollesLawsonModelImpl::TollesLawsonModelImpl(TlModelSettings settings) : settings_(std::move(settings)) {
  std::string err;
  if (!settings_.IsValid(&err)) throw InputError(fmt::format("model '{}' setting {}", kModel, err));
  description_ = fmt::format(
      "Tolles-Lawson: a scalar magnetometer's interference (f_nT) from sensor 1's direction cosines, MagNav.jl's "
      "terms (now {}), band-pass filtered design; affine; no array or mode; settings {}",
      Join(settings_.terms), fmt::join(SettingKeys(), ", "));
  const std::vector<std::string> names = TlColumnNames(settings_.terms);
  std::size_t k = 0;
  for (TlTerm t : settings_.terms) {
    const ColumnScale cs = ScaleOf(t, settings_);
    for (int c = 0; c < TlTermColumns(t); ++c, ++k)
      parameters_.push_back({names[k], "nT", cs.scale, -cs.box, cs.box});
  }
}

std::shared_ptr<const CalibrationModel> TollesLawsonModelImpl::Configured(const Settings& settings) const {
  return std::make_shared<TollesLawsonModelImpl>(TlModelSettings::Read(settings));
}

std::vector<std::pair<std::string, std::string>> TollesLawsonModelImpl::SettingValues() const {
  const TlModelSettings& s = settings_;
  return {{"terms", Join(s.terms)},
          {"bt_scale_nT", fmt::format("{}", s.bt_scale_nT)},
          {"band_hz", s.filter ? fmt::format("{},{}", s.band_low_hz, s.band_high_hz) : std::string("none")},
          {"filter_order", fmt::format("{}", s.filter_order)},
          {"trim", fmt::format("{}", s.trim)}};
}

Eigen::VectorXd TollesLawsonModelImpl::TrueParameters(const Vehicle& v) const {
  Eigen::VectorXd p = Eigen::VectorXd::Zero(Dimension());
  if (!v.scalar) return p;
  // The vehicle's columns by name into this model's; a column "ci*Bj" or "ci*dBj" is
  // divided by Bt_scale, so its coefficient scales with this model's S over the
  // vehicle's. Terms the model lacks are its model error (left out here).
  const std::vector<std::string> mine = TlColumnNames(settings_.terms);
  const std::vector<std::string> theirs = TlColumnNames(v.scalar->design.terms);
  const double ratio = settings_.bt_scale_nT / v.scalar->design.bt_scale_nT;
  for (std::size_t j = 0; j < theirs.size(); ++j) {
    const auto it = std::find(mine.begin(), mine.end(), theirs[j]);
    if (it == mine.end()) continue;
    const bool scaled = theirs[j].find('*') != std::string::npos;
    p[it - mine.begin()] = v.scalar->coefficients_nT[j] * (scaled ? ratio : 1.0);
  }
  return p;
}

TlFitOptions TollesLawsonModelImpl::FitOptions(double fs_hz) const {
  TlFitOptions o;
  o.design.terms = settings_.terms;
  o.design.bt_scale_nT = settings_.bt_scale_nT;
  o.filter = settings_.filter;
  o.pass_low_hz = settings_.band_low_hz;
  o.pass_high_hz = settings_.band_high_hz;
  o.filter_order = settings_.filter_order;
  o.trim = settings_.filter ? settings_.trim : 0;  // MagNav.jl trims only what it filtered
  o.fs_hz = fs_hz;
  return o;
}

bool TollesLawsonModelImpl::BandFits(double fs_hz) const {
  return settings_.band_high_hz <= fs_hz / 2.0 && (settings_.band_low_hz > 0 || settings_.band_high_hz < fs_hz / 2.0);
}

double TollesLawsonModelImpl::SampleRate(const Recording& rec, std::size_t first, std::size_t count) {
  if (!rec.has_t)
    throw InputError(fmt::format("{}: model '{}' needs a t column (s) for the sample rate of its band-pass filter "
                                 "(band_hz); add t or set band_hz=none",
                                 rec.source, kModel));
  if (count < 2) throw InputError(fmt::format("{}: model '{}' needs at least 2 rows", rec.source, kModel));
  std::vector<double> dt(count - 1);
  for (std::size_t i = 0; i + 1 < count; ++i) {
    dt[i] = rec.t_s[first + i + 1] - rec.t_s[first + i];
    if (!(dt[i] > 0))
      throw InputError(fmt::format("{}: data row {}: t = {} does not increase (previous row t = {}); model '{}' "
                                   "needs increasing times",
                                   rec.source, first + i + 2, rec.t_s[first + i + 1], rec.t_s[first + i], kModel));
  }
  std::vector<double> sorted = dt;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (std::size_t i = 0; i < dt.size(); ++i)
    if (std::fabs(dt[i] - median) > 0.01 * median)
      throw InputError(fmt::format("{}: data row {}: t steps by {} s where the median step is {} s; the band-pass "
                                   "filter of model '{}' needs evenly sampled rows (split the recording at gaps "
                                   "with --first/--samples, or set band_hz=none)",
                                   rec.source, first + i + 2, dt[i], median, kModel));
  return 1.0 / median;
}

Eigen::MatrixXd TollesLawsonModelImpl::Design(const Recording& rec, std::size_t first, std::size_t count) const {
  const auto n = static_cast<Eigen::Index>(count);
  Eigen::VectorXd b[3] = {Eigen::VectorXd(n), Eigen::VectorXd(n), Eigen::VectorXd(n)};
  for (Eigen::Index i = 0; i < n; ++i) {
    const Vec3 v = rec.B(first + static_cast<std::size_t>(i), 0);
    for (int k = 0; k < 3; ++k) b[k][i] = v[k];
  }
  TlDesignOptions o;
  o.terms = settings_.terms;
  o.bt_scale_nT = settings_.bt_scale_nT;
  try {
    return TlDesignMatrix(b[0], b[1], b[2], o);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {} (sample 1 is data row {})", rec.source, e.what(), first + 1));
  }
}

AffineRows TollesLawsonModelImpl::BuildRows(const Recording& rec, std::size_t first, std::size_t count) const {
  if (!rec.has_f)
    throw InputError(fmt::format("{}: model '{}' needs the scalar magnetometer column f_nT (nT)", rec.source, kModel));
  if (rec.sensors < 1)
    throw InputError(fmt::format("{}: model '{}' needs the vector sensor columns b1x, b1y, b1z", rec.source, kModel));
  const double fs = settings_.filter ? SampleRate(rec, first, count) : 1.0;
  if (settings_.filter && !BandFits(fs))
    throw InputError(fmt::format("{}: model '{}' setting 'band_hz' = {},{}: expected 0 <= LOW < HIGH <= {:.6g} Hz (the "
                                 "Nyquist frequency of {:.6g} Hz sampling; LOW = 0 is a low-pass, HIGH = Nyquist a "
                                 "high-pass, not both), or none",
                                 rec.source, kModel, settings_.band_low_hz, settings_.band_high_hz, fs / 2.0, fs));
  TlFitOptions o = FitOptions(fs);
  const Eigen::MatrixXd a = Design(rec, first, count);
  const Eigen::VectorXd f = Eigen::Map<const Eigen::VectorXd>(rec.f_nT.data() + first, static_cast<Eigen::Index>(count));
  TlFilteredData d;
  try {
    d = TlFilterAndTrim(a, f, o);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: model '{}' on {} rows from data row {}: {}", rec.source, kModel, count, first + 1,
                                 e.what()));
  }
  AffineRows rows;
  rows.condition_number = ConditionNumber(d.design);
  rows.warning = TlConditionWarning(rows.condition_number, o);
  rows.note = settings_.filter
                  ? fmt::format("{} of {} rows after band-pass filtering ({}-{} Hz at {:.6g} Hz) and trimming {} at "
                                "either end",
                                d.design.rows(), count, settings_.band_low_hz, settings_.band_high_hz, fs,
                                settings_.trim)
                  : fmt::format("{} rows, unfiltered", count);
  // Internal coordinates: coef = scale .* x, so A coef = (A diag(scale)) x.
  rows.a = d.design;
  for (int k = 0; k < Dimension(); ++k) rows.a.col(k) *= parameters_[static_cast<std::size_t>(k)].scale;
  rows.y = std::move(d.scalar_nT);
  return rows;
}

Eigen::VectorXd TollesLawsonModelImpl::ScalarInterference(const Eigen::VectorXd& p, const Recording& rec) const {
  if (p.size() != Dimension())
    throw InputError(fmt::format("model '{}': {} coefficients for {} terms' {} columns", kModel, p.size(),
                                 Join(settings_.terms), Dimension()));
  return TlInterference(Design(rec, 0, rec.rows), p);
}

AppendedColumns TollesLawsonModelImpl::CompensationColumns(const Eigen::VectorXd& p, const Recording& rec) const {
  if (!rec.has_f)
    throw InputError(fmt::format("{}: model '{}' compensates the scalar magnetometer column f_nT, which the "
                                 "recording lacks",
                                 rec.source, Name()));
  const Eigen::VectorXd tl = ScalarInterference(p, rec);
  AppendedColumns out;
  out.names = {"f_tl_nT", "f_c_nT"};
  out.values.reserve(2 * rec.rows);
  for (std::size_t s = 0; s < rec.rows; ++s) {
    const double f_tl = tl[static_cast<Eigen::Index>(s)];
    out.values.insert(out.values.end(), {f_tl, rec.f_nT[s] - f_tl});
  }
  // Scored in the band the calibration fitted (its filter at the recording's rate), where
  // the recording allows it: evenly sampled t, more rows than the trim takes.
  const auto n = static_cast<Eigen::Index>(rec.rows);
  const Eigen::VectorXd before = Eigen::Map<const Eigen::VectorXd>(rec.f_nT.data(), n);
  const Eigen::VectorXd after = before - tl;
  std::optional<FigureBand> band;
  if (settings_.filter && rec.has_t && rec.rows > static_cast<std::size_t>(2 * settings_.trim + 2)) {
    try {
      const double fs = SampleRate(rec, 0, rec.rows);
      if (BandFits(fs))
        band = FigureBand{DesignButterworth(settings_.filter_order, settings_.band_low_hz, settings_.band_high_hz, fs),
                          settings_.band_low_hz, settings_.band_high_hz, settings_.trim};
    } catch (const InputError&) {
      // t unevenly sampled: the figures unfiltered only.
    }
  }
  if (rec.rows >= 2) {
    try {
      out.figures = ScoreScalarCompensation(before, after, band);
    } catch (const InputError&) {
      out.figures = ScoreScalarCompensation(before, after, std::nullopt);
    }
  }
  return out;
}

const CalibrationModel& TollesLawsonModel() {
  static const TollesLawsonModelImpl m;
  return m;
}

}  // namespace gradcomp
