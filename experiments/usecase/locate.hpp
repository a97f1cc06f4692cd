// The localisation use case (`gradcomp locate`): the dipole target's position and
// moment from the (compensated) tensor, per sample (closed form, model/localisation.hpp)
// or per window of samples (the fit of estimators/dipole_fit.hpp), with the tensor
// invariants, written as a CSV. A recording under gradcomp's names is read chunk by
// chunk on every core (twice when the background is its own mean); the output is
// written in row order and committed after the last row, so a bad row anywhere leaves
// no output.
#pragma once

#include <string>
#include <vector>

#include "experiments/usecase/request.hpp"
#include "model/localisation.hpp"

namespace gradcomp {

struct LocateRequest {
  RecordingInput recording;
  std::string array;         // a TOML file with an [array] table (a preset or N positions)
  std::string coefficients;  // a coefficients file: locate from the compensated tensor; empty: none
  std::string background;    // a TOML file with a [background] table; empty: the recording's mean
  std::string out;
  long long window = 1;      // 1: closed form per sample; N > 1: a fit over windows of N
  double sigma_nT = 0.0;     // the fit's noise for its covariance; 0: from the residual
  std::string fit_data = "fields";  // fields | differences
  LocateOptions options;
};

struct LocateReport {
  std::size_t rows = 0, located = 0;
  std::vector<std::string> lines;  // what the command prints
};

// Throws InputError naming the option (as the command line spells it), file or key.
LocateReport Locate(const LocateRequest& request, Reporter& reporter);

}  // namespace gradcomp
