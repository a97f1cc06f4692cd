#include "model/tolles_lawson.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <Eigen/SVD>
#include <cmath>
#include <complex>
#include <fmt/format.h>
#include <limits>

#include "model/common.hpp"

namespace gradcomp {

namespace {

struct TermName {
  TlTerm term;
  const char* canonical;
  std::vector<const char*> aliases;
  int group;  // variants of one group exclude each other
  int columns;
};

// The one table of term names, aliases and widths (MagNav.jl's create_TL_A).
const std::vector<TermName>& TermTable() {
  static const std::vector<TermName> table = {
      {TlTerm::kPermanent, "permanent", {"permanent", "p", "permanent3", "p3"}, 0, 3},
      {TlTerm::kInduced6, "induced", {"induced", "i", "induced6", "i6"}, 1, 6},
      {TlTerm::kInduced5, "induced5", {"induced5", "i5"}, 1, 5},
      {TlTerm::kInduced3, "induced3", {"induced3", "i3"}, 1, 3},
      {TlTerm::kEddy9, "eddy", {"eddy", "e", "eddy9", "e9"}, 2, 9},
      {TlTerm::kEddy8, "eddy8", {"eddy8", "e8"}, 2, 8},
      {TlTerm::kEddy3, "eddy3", {"eddy3", "e3"}, 2, 3},
      {TlTerm::kFdm3, "fdm", {"fdm", "f", "d", "fdm3", "f3", "d3"}, 3, 3},
      {TlTerm::kBias, "bias", {"bias", "b"}, 4, 1},
  };
  return table;
}

const TermName& Entry(TlTerm t) {
  for (const auto& e : TermTable())
    if (e.term == t) return e;
  throw std::logic_error("unknown Tolles-Lawson term");
}

}  // namespace

std::vector<TlTerm> ParseTlTerms(const std::string& comma_list) {
  std::vector<TlTerm> out;
  std::vector<std::string> names_seen(5);
  std::size_t start = 0;
  while (start <= comma_list.size()) {
    std::size_t comma = comma_list.find(',', start);
    if (comma == std::string::npos) comma = comma_list.size();
    std::string item = comma_list.substr(start, comma - start);
    while (!item.empty() && item.front() == ' ') item.erase(0, 1);
    while (!item.empty() && item.back() == ' ') item.pop_back();
    start = comma + 1;
    if (item.empty())
      throw InputError(fmt::format("terms '{}': empty term name; expected a comma list such as "
                                   "permanent,induced,eddy",
                                   comma_list));
    const TermName* hit = nullptr;
    for (const auto& e : TermTable())
      for (const char* a : e.aliases)
        if (item == a) hit = &e;
    if (!hit)
      throw InputError(fmt::format("terms: unknown Tolles-Lawson term '{}'; known: permanent, induced, "
                                   "induced5, induced3, eddy, eddy8, eddy3, fdm, bias",
                                   item));
    const auto g = static_cast<std::size_t>(hit->group);
    if (!names_seen[g].empty())
      throw InputError(fmt::format("terms: '{}' and '{}' are {} of the same term group; name one",
                                   names_seen[g], item,
                                   names_seen[g] == item ? "repetitions" : "two variants"));
    names_seen[g] = item;
    out.push_back(hit->term);
  }
  std::sort(out.begin(), out.end());  // MagNav.jl's column order
  return out;
}

std::string TlTermName(TlTerm t) { return Entry(t).canonical; }
int TlTermColumns(TlTerm t) { return Entry(t).columns; }

std::vector<std::string> TlColumnNames(const std::vector<TlTerm>& terms) {
  const char* xyz[3] = {"x", "y", "z"};
  std::vector<std::string> n;
  auto cc = [&](int i, int j, bool dot) {
    n.push_back(fmt::format("c{}*{}B{}", xyz[i], dot ? "d" : "", xyz[j]));
  };
  for (TlTerm t : terms) {
    switch (t) {
      case TlTerm::kPermanent:
        for (int i = 0; i < 3; ++i) n.push_back(fmt::format("c{}", xyz[i]));
        break;
      case TlTerm::kInduced6:
      case TlTerm::kInduced5:
        for (int i = 0; i < 3; ++i)
          for (int j = i; j < 3; ++j)
            if (!(t == TlTerm::kInduced5 && i == 2)) cc(i, j, false);
        break;
      case TlTerm::kInduced3:
        for (int i = 0; i < 3; ++i) cc(i, i, false);
        break;
      case TlTerm::kEddy9:
      case TlTerm::kEddy8:
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j)
            if (!(t == TlTerm::kEddy8 && i == 2 && j == 2)) cc(i, j, true);
        break;
      case TlTerm::kEddy3:
        for (int i = 0; i < 3; ++i) cc(i, i, true);
        break;
      case TlTerm::kFdm3:
        for (int i = 0; i < 3; ++i) n.push_back(fmt::format("dc{}", xyz[i]));
        break;
      case TlTerm::kBias: n.push_back("bias"); break;
    }
  }
  return n;
}

Eigen::VectorXd CentralDifference(const Eigen::VectorXd& x) {
  const Eigen::Index n = x.size();
  Eigen::VectorXd d = Eigen::VectorXd::Zero(n);
  if (n < 2) return d;
  d[0] = x[1] - x[0];
  d[n - 1] = x[n - 1] - x[n - 2];
  for (Eigen::Index i = 1; i + 1 < n; ++i) d[i] = (x[i + 1] - x[i - 1]) / 2.0;
  return d;
}

Eigen::MatrixXd TlDesignMatrix(const Eigen::VectorXd& bx, const Eigen::VectorXd& by,
                               const Eigen::VectorXd& bz, const TlDesignOptions& opt) {
  const Eigen::Index n = bx.size();
  if (by.size() != n || bz.size() != n)
    throw InputError(fmt::format("Tolles-Lawson design: the vector components have {}, {} and {} samples",
                                 bx.size(), by.size(), bz.size()));
  if (!(opt.bt_scale_nT > 0.0) || !std::isfinite(opt.bt_scale_nT))
    throw InputError(fmt::format("bt_scale_nT = {}: expected a positive number of nT", opt.bt_scale_nT));
  const Eigen::VectorXd bt = (bx.array().square() + by.array().square() + bz.array().square()).sqrt();
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(bt[i] > 0.0) || !std::isfinite(bt[i]))
      throw InputError(fmt::format("Tolles-Lawson design: sample {}: the vector field magnitude is {}; "
                                   "direction cosines need a finite, non-zero field",
                                   i + 1, bt[i]));
  const Eigen::VectorXd b[3] = {bx, by, bz};
  Eigen::VectorXd c[3], db[3];
  for (int k = 0; k < 3; ++k) {
    c[k] = b[k].array() / bt.array();
    db[k] = CentralDifference(b[k]);
  }
  int cols = 0;
  for (TlTerm t : opt.terms) cols += TlTermColumns(t);
  Eigen::MatrixXd a(n, cols);
  int j = 0;
  const double s = opt.bt_scale_nT;
  auto put = [&](const Eigen::VectorXd& v) { a.col(j++) = v; };
  auto prod = [&](int i, const Eigen::VectorXd& v) {
    put((c[i].array() * v.array() / s).matrix());
  };
  for (TlTerm t : opt.terms) {
    switch (t) {
      case TlTerm::kPermanent:
        for (int i = 0; i < 3; ++i) put(c[i]);
        break;
      case TlTerm::kInduced6:
      case TlTerm::kInduced5:
        for (int i = 0; i < 3; ++i)
          for (int k = i; k < 3; ++k)
            if (!(t == TlTerm::kInduced5 && i == 2)) prod(i, b[k]);
        break;
      case TlTerm::kInduced3:
        for (int i = 0; i < 3; ++i) prod(i, b[i]);
        break;
      case TlTerm::kEddy9:
      case TlTerm::kEddy8:
        for (int i = 0; i < 3; ++i)
          for (int k = 0; k < 3; ++k)
            if (!(t == TlTerm::kEddy8 && i == 2 && k == 2)) prod(i, db[k]);
        break;
      case TlTerm::kEddy3:
        for (int i = 0; i < 3; ++i) prod(i, db[i]);
        break;
      case TlTerm::kFdm3:
        for (int i = 0; i < 3; ++i) put(CentralDifference(c[i]));
        break;
      case TlTerm::kBias: put(Eigen::VectorXd::Ones(n)); break;
    }
  }
  return a;
}

// ---- Butterworth design -------------------------------------------------------------

namespace {
using Cplx = std::complex<double>;

Cplx SectionResponse(const std::array<double, 5>& s, Cplx z) {
  const Cplx zi = 1.0 / z;
  return (s[0] + s[1] * zi + s[2] * zi * zi) / (1.0 + s[3] * zi + s[4] * zi * zi);
}

Cplx Response(const Butterworth& f, Cplx z) {
  Cplx h = 1.0;
  for (const auto& s : f.sections) h *= SectionResponse(s, z);
  return h;
}
}  // namespace

double Butterworth::Magnitude(double f_hz, double fs_hz) const {
  return std::abs(Response(*this, std::polar(1.0, 2.0 * kPi * f_hz / fs_hz)));
}

Butterworth DesignButterworth(int order, double low_hz, double high_hz, double fs_hz) {
  if (order < 1 || order > 20)
    throw InputError(fmt::format("filter_order = {}: expected 1..20", order));
  if (!(fs_hz > 0.0) || !std::isfinite(fs_hz))
    throw InputError(fmt::format("sample rate {} Hz: expected a positive number", fs_hz));
  const double nyq = fs_hz / 2.0;
  const bool has_low = low_hz > 0.0 && low_hz < nyq;
  const bool has_high = high_hz > 0.0 && high_hz < nyq;
  if (!has_low && !has_high)
    throw InputError(fmt::format("pass band {}..{} Hz at {} Hz sampling: neither edge lies inside "
                                 "(0, {}) Hz, so there is nothing to filter",
                                 low_hz, high_hz, fs_hz, nyq));
  if (has_low && has_high && !(low_hz < high_hz))
    throw InputError(fmt::format("pass band {}..{} Hz: the lower edge must be below the upper", low_hz, high_hz));
  const double k2 = 2.0 * fs_hz;
  auto warp = [&](double f) { return k2 * std::tan(kPi * f / fs_hz); };
  std::vector<Cplx> proto;
  for (int k = 1; k <= order; ++k)
    proto.push_back(std::polar(1.0, kPi * (2.0 * k + order - 1) / (2.0 * order)));
  std::vector<Cplx> analog;
  double zero_at;   // digital zero location: +1 (high-pass), -1 (low-pass); band-pass both
  Cplx norm_point;  // where |H| = 1
  enum { kLow, kHigh, kBand } kind = has_low && has_high ? kBand : has_high ? kLow : kHigh;
  if (kind == kLow) {
    const double w = warp(high_hz);
    for (Cplx p : proto) analog.push_back(w * p);
    zero_at = -1.0;
    norm_point = 1.0;
  } else if (kind == kHigh) {
    const double w = warp(low_hz);
    for (Cplx p : proto) analog.push_back(w / p);
    zero_at = 1.0;
    norm_point = -1.0;
  } else {
    const double w1 = warp(low_hz), w2 = warp(high_hz);
    const double w0 = std::sqrt(w1 * w2), bw = w2 - w1;
    for (Cplx p : proto) {
      const Cplx h = p * bw / 2.0;
      const Cplx r = std::sqrt(h * h - w0 * w0);
      analog.push_back(h + r);
      analog.push_back(h - r);
    }
    zero_at = 0.0;
    norm_point = std::polar(1.0, 2.0 * std::atan(w0 / k2));
  }
  // Bilinear transform, then conjugate pairs into sections.
  std::vector<Cplx> upper;
  std::vector<double> real;
  for (Cplx s : analog) {
    const Cplx z = (1.0 + s / k2) / (1.0 - s / k2);
    if (std::fabs(z.imag()) <= 1e-12 * std::abs(z)) real.push_back(z.real());
    else if (z.imag() > 0) upper.push_back(z);
  }
  Butterworth f;
  auto zeros2 = [&]() -> std::array<double, 3> {
    if (zero_at == 0.0) return {1.0, 0.0, -1.0};  // one zero at +1, one at -1
    return {1.0, -2.0 * zero_at, 1.0};
  };
  for (Cplx z : upper) {
    const auto b = zeros2();
    f.sections.push_back({b[0], b[1], b[2], -2.0 * z.real(), std::norm(z)});
  }
  for (std::size_t i = 0; i + 1 < real.size(); i += 2) {
    const auto b = zeros2();
    f.sections.push_back({b[0], b[1], b[2], -(real[i] + real[i + 1]), real[i] * real[i + 1]});
  }
  if (real.size() % 2 == 1)  // odd low- or high-pass: one first-order section
    f.sections.push_back({1.0, -zero_at, 0.0, -real.back(), 0.0});
  const double g = std::abs(Response(f, norm_point));
  for (int k = 0; k < 3; ++k) f.sections.front()[static_cast<std::size_t>(k)] /= g;
  return f;
}

Eigen::VectorXd FiltFilt(const Butterworth& f, const Eigen::VectorXd& x) {
  const Eigen::Index n = x.size();
  const Eigen::Index pad = 6 * static_cast<Eigen::Index>(f.sections.size());
  if (n <= pad)
    throw InputError(fmt::format("band-pass filter: {} samples; forward-backward filtering needs more "
                                 "than {} (the edge extension)",
                                 n, pad));
  // Odd extension at both ends.
  Eigen::VectorXd e(n + 2 * pad);
  for (Eigen::Index i = 0; i < pad; ++i) {
    e[i] = 2.0 * x[0] - x[pad - i];
    e[n + pad + i] = 2.0 * x[n - 1] - x[n - 2 - i];
  }
  e.segment(pad, n) = x;
  // Steady-state section states for a unit step (transposed direct form II).
  const std::size_t ns = f.sections.size();
  std::vector<std::array<double, 2>> zi(ns);
  double u = 1.0;
  for (std::size_t k = 0; k < ns; ++k) {
    const auto& s = f.sections[k];
    const double g = (s[0] + s[1] + s[2]) / (1.0 + s[3] + s[4]);
    zi[k][1] = (s[2] - s[4] * g) * u;
    zi[k][0] = (s[1] - s[3] * g) * u + zi[k][1];
    u *= g;
  }
  auto pass = [&](Eigen::VectorXd& v) {
    const double x0 = v[0];
    for (std::size_t k = 0; k < ns; ++k) {
      const auto& s = f.sections[k];
      double z1 = zi[k][0] * x0, z2 = zi[k][1] * x0;
      for (Eigen::Index i = 0; i < v.size(); ++i) {
        const double in = v[i];
        const double y = s[0] * in + z1;
        z1 = s[1] * in - s[3] * y + z2;
        z2 = s[2] * in - s[4] * y;
        v[i] = y;
      }
    }
  };
  pass(e);
  e.reverseInPlace();
  pass(e);
  e.reverseInPlace();
  return e.segment(pad, n);
}

Eigen::VectorXd DetrendLinear(const Eigen::VectorXd& y) {
  const Eigen::Index n = y.size();
  if (n < 2) return y - Eigen::VectorXd::Constant(n, y.mean());
  Eigen::MatrixXd x(n, 2);
  x.col(0).setOnes();
  for (Eigen::Index i = 0; i < n; ++i) x(i, 1) = static_cast<double>(i + 1);
  const Eigen::Vector2d ab = x.colPivHouseholderQr().solve(y);
  return y - x * ab;
}

double ConditionNumber(const Eigen::MatrixXd& a) {
  if (a.size() == 0) return std::numeric_limits<double>::infinity();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a);
  const auto& s = svd.singularValues();
  const double smin = s[s.size() - 1];
  if (a.rows() < a.cols() || !(smin > 0.0)) return std::numeric_limits<double>::infinity();
  return s[0] / smin;
}

bool TlFitOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (design.terms.empty()) return fail("terms: at least one Tolles-Lawson term is needed");
  if (!(design.bt_scale_nT > 0.0) || !std::isfinite(design.bt_scale_nT))
    return fail(fmt::format("bt_scale_nT = {}: expected a positive number of nT", design.bt_scale_nT));
  if (!(ridge >= 0.0) || !std::isfinite(ridge)) return fail(fmt::format("ridge = {}: expected >= 0", ridge));
  if (trim < 0) return fail(fmt::format("trim = {}: expected >= 0", trim));
  if (!(fs_hz > 0.0) || !std::isfinite(fs_hz)) return fail(fmt::format("fs = {} Hz: expected > 0", fs_hz));
  if (filter) {
    if (filter_order < 1 || filter_order > 20) return fail(fmt::format("filter_order = {}: expected 1..20", filter_order));
    const double nyq = fs_hz / 2.0;
    const bool lo = pass_low_hz > 0.0 && pass_low_hz < nyq, hi = pass_high_hz > 0.0 && pass_high_hz < nyq;
    if (!lo && !hi)
      return fail(fmt::format("band_hz = {},{}: neither edge inside (0, {}) Hz at fs = {} Hz; use band_hz=none "
                              "for no filtering",
                              pass_low_hz, pass_high_hz, nyq, fs_hz));
    if (lo && hi && !(pass_low_hz < pass_high_hz))
      return fail(fmt::format("band_hz = {},{}: the lower edge must be below the upper", pass_low_hz, pass_high_hz));
  }
  if (!(condition_warn > 1.0)) return fail(fmt::format("condition_warn = {}: expected > 1", condition_warn));
  return true;
}

TlFilteredData TlFilterAndTrim(const Eigen::MatrixXd& design, const Eigen::VectorXd& scalar_nT,
                               const TlFitOptions& opt) {
  std::string err;
  if (!opt.IsValid(&err)) throw InputError(err);
  if (design.rows() != scalar_nT.size())
    throw InputError(fmt::format("Tolles-Lawson fit: {} design rows but {} scalar samples", design.rows(),
                                 scalar_nT.size()));
  for (Eigen::Index i = 0; i < scalar_nT.size(); ++i)
    if (!std::isfinite(scalar_nT[i]))
      throw InputError(fmt::format("Tolles-Lawson fit: sample {}: the scalar field is not finite", i + 1));
  Eigen::MatrixXd a = design;
  Eigen::VectorXd y = scalar_nT;
  if (opt.filter) {
    const Butterworth bpf = DesignButterworth(opt.filter_order, opt.pass_low_hz, opt.pass_high_hz, opt.fs_hz);
    // As MagNav.jl's bpf_data: constant columns (the bias) are left unfiltered.
    for (Eigen::Index c = 0; c < a.cols(); ++c) {
      const Eigen::VectorXd col = a.col(c);
      const double sd = a.rows() > 1 ? std::sqrt((col.array() - col.mean()).square().sum() / double(a.rows() - 1)) : 0.0;
      if (sd > std::numeric_limits<double>::epsilon()) a.col(c) = FiltFilt(bpf, col);
    }
    y = FiltFilt(bpf, y);
  }
  const Eigen::Index t = opt.trim, n = a.rows() - 2 * t;
  if (n < a.cols())
    throw InputError(fmt::format("Tolles-Lawson fit: {} samples less 2 x trim ({}) leave {} rows for {} "
                                 "coefficients",
                                 a.rows(), t, n, a.cols()));
  TlFilteredData out;
  out.design = a.middleRows(t, n);
  out.scalar_nT = y.segment(t, n);
  return out;
}

std::string TlConditionWarning(double condition_number, const TlFitOptions& opt) {
  if (condition_number <= opt.condition_warn) return "";
  return fmt::format("condition number of the {}design is {:.3g} (above {:.3g}): the coefficients "
                     "are ill-determined and the compensation may blow up; calibrate on a segment "
                     "with turns in several headings and pitch/roll manoeuvres, use fewer terms or "
                     "a ridge parameter",
                     opt.filter ? "filtered " : "", condition_number, opt.condition_warn);
}

TlFit FitTollesLawson(const Eigen::MatrixXd& design, const Eigen::VectorXd& scalar_nT,
                      const TlFitOptions& opt) {
  const TlFilteredData d = TlFilterAndTrim(design, scalar_nT, opt);
  const Eigen::MatrixXd& af = d.design;
  const Eigen::VectorXd& yf = d.scalar_nT;
  const Eigen::Index n = af.rows();
  TlFit fit;
  fit.rows_used = static_cast<std::size_t>(n);
  fit.condition_number = ConditionNumber(af);
  // Ridge as an augmented least-squares problem: [Af; sqrt(l) I] coef = [yf; 0] has
  // the normal equations (Af'Af + l I) coef = Af'yf without squaring the condition.
  const Eigen::Index p = af.cols();
  Eigen::MatrixXd aug(n + p, p);
  aug.topRows(n) = af;
  aug.bottomRows(p) = std::sqrt(opt.ridge) * Eigen::MatrixXd::Identity(p, p);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + p);
  rhs.head(n) = yf;
  fit.coef = aug.colPivHouseholderQr().solve(rhs);
  const Eigen::VectorXd r = yf - af * fit.coef;
  fit.fit_residual_std_nT = n > 1 ? std::sqrt((r.array() - r.mean()).square().sum() / double(n - 1)) : 0.0;
  fit.warning = TlConditionWarning(fit.condition_number, opt);
  return fit;
}

TlFit FitTollesLawson(const Eigen::VectorXd& bx, const Eigen::VectorXd& by, const Eigen::VectorXd& bz,
                      const Eigen::VectorXd& scalar_nT, const TlFitOptions& opt) {
  std::string err;
  if (!opt.IsValid(&err)) throw InputError(err);
  return FitTollesLawson(TlDesignMatrix(bx, by, bz, opt.design), scalar_nT, opt);
}

Eigen::VectorXd TlInterference(const Eigen::MatrixXd& design, const Eigen::VectorXd& coef) {
  if (design.cols() != coef.size())
    throw InputError(fmt::format("Tolles-Lawson: {} coefficients for a design of {} columns", coef.size(),
                                 design.cols()));
  return design * coef;
}

Eigen::VectorXd TlCompensate(const Eigen::VectorXd& scalar_nT, const Eigen::MatrixXd& design,
                             const Eigen::VectorXd& coef) {
  if (design.rows() != scalar_nT.size())
    throw InputError(fmt::format("Tolles-Lawson: {} design rows but {} scalar samples", design.rows(),
                                 scalar_nT.size()));
  return scalar_nT - TlInterference(design, coef);
}

}  // namespace gradcomp
