// The analysis use case: what a recording lets a model identify (rank, singular values,
// unobservable directions, excitation, achievable compensation, Cramer-Rao bound),
// under `gradcomp analyze` and the Python module's analyze. The same model, mode, array,
// rows and prior as a calibration request; the report as text and as JSON.
#pragma once

#include <optional>
#include <string>

#include "experiments/usecase/request.hpp"

namespace gradcomp {

struct AnalysisRequest : ModelRequest {
  std::optional<double> rank_tol;  // relative singular-value tolerance of the rank (default 1e-7)
};

struct Analysis {
  std::string text, json;  // `analyze` and `analyze --json`
};

// Throws InputError naming file, line, key or option for bad input.
Analysis Analyze(const AnalysisRequest& request, Reporter& reporter);

}  // namespace gradcomp
