// The field's figures of merit of a scalar compensation (Tolles-Lawson): the standard
// deviation of the signal before and after, over every row and in the band the
// calibration fitted, and the improvement ratio, std before / std after in band (the
// measure of MagNav.jl and of the aeromagnetic compensation literature). Without a
// truth or a map, "before" is the measured scalar field and "after" the compensated
// one; the band removes the slow variation of the Earth's field and the geology along
// the flight, which the unfiltered figures include.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "model/tolles_lawson.hpp"

namespace gradcomp {

// The band a compensation is scored in: the calibration's band-pass filter, applied
// forward and backward (FiltFilt), and the rows dropped at either end afterwards.
struct FigureBand {
  Butterworth filter;
  double low_hz = 0, high_hz = 0;
  int trim = 0;
};

struct ScalarFigures {
  std::size_t samples = 0;  // rows scored unfiltered
  double std_before_nT = 0, std_after_nT = 0;
  bool has_band = false;
  double band_low_hz = 0, band_high_hz = 0;
  std::size_t band_samples = 0;  // rows scored in band (after the trim)
  double std_before_band_nT = 0, std_after_band_nT = 0;
  // std before / std after: in band when there is one, else unfiltered; infinite for
  // a compensation that leaves nothing.
  double ImprovementRatio() const;
};

// Sample standard deviation (divisor n - 1) of before and after, unfiltered and (with
// band) in band. InputError when the two differ in length or have fewer than 2 rows,
// or when the band leaves fewer than 2 rows after its trim.
ScalarFigures ScoreScalarCompensation(const Eigen::VectorXd& before_nT, const Eigen::VectorXd& after_nT,
                                      const std::optional<FigureBand>& band);

// The figures in one line, as compensate prints them.
std::string DescribeScalarFigures(const ScalarFigures& f);

}  // namespace gradcomp
