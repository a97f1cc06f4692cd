#include "model/figures_of_merit.hpp"

#include <cmath>
#include <fmt/format.h>
#include <limits>

#include "model/common.hpp"

namespace gradcomp {

namespace {

double SampleStd(const Eigen::VectorXd& x) {
  const double mean = x.mean();
  return std::sqrt((x.array() - mean).square().sum() / static_cast<double>(x.size() - 1));
}

}  // namespace

double ScalarFigures::ImprovementRatio() const {
  const double before = has_band ? std_before_band_nT : std_before_nT;
  const double after = has_band ? std_after_band_nT : std_after_nT;
  return after > 0 ? before / after : std::numeric_limits<double>::infinity();
}

ScalarFigures ScoreScalarCompensation(const Eigen::VectorXd& before_nT, const Eigen::VectorXd& after_nT,
                                      const std::optional<FigureBand>& band) {
  if (before_nT.size() != after_nT.size())
    throw InputError(fmt::format("figures of merit: {} values before and {} after the compensation", before_nT.size(),
                                 after_nT.size()));
  if (before_nT.size() < 2) throw InputError("figures of merit: need at least 2 rows");
  ScalarFigures f;
  f.samples = static_cast<std::size_t>(before_nT.size());
  f.std_before_nT = SampleStd(before_nT);
  f.std_after_nT = SampleStd(after_nT);
  if (!band) return f;
  const Eigen::Index trim = band->trim;
  const Eigen::Index kept = before_nT.size() - 2 * trim;
  if (kept < 2)
    throw InputError(fmt::format("figures of merit: {} rows leave {} after trimming {} at either end of the band-pass "
                                 "filtered signal",
                                 before_nT.size(), std::max<Eigen::Index>(kept, 0), trim));
  const Eigen::VectorXd fb = FiltFilt(band->filter, before_nT), fa = FiltFilt(band->filter, after_nT);
  f.has_band = true;
  f.band_low_hz = band->low_hz, f.band_high_hz = band->high_hz;
  f.band_samples = static_cast<std::size_t>(kept);
  f.std_before_band_nT = SampleStd(fb.segment(trim, kept));
  f.std_after_band_nT = SampleStd(fa.segment(trim, kept));
  return f;
}

std::string DescribeScalarFigures(const ScalarFigures& f) {
  std::string s = fmt::format("std of f_nT over {} rows: {:.4g} nT before, {:.4g} nT after (f_c_nT)", f.samples,
                              f.std_before_nT, f.std_after_nT);
  if (f.has_band)
    s += fmt::format("; in band {}-{} Hz ({} rows after the trim): {:.4g} nT before, {:.4g} nT after; improvement "
                     "ratio {:.4g} (in band)",
                     f.band_low_hz, f.band_high_hz, f.band_samples, f.std_before_band_nT, f.std_after_band_nT,
                     f.ImprovementRatio());
  else
    s += fmt::format("; improvement ratio {:.4g} (unfiltered: the calibration used no band)", f.ImprovementRatio());
  return s;
}

}  // namespace gradcomp
