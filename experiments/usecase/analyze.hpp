// The analysis use case: what a recording lets a model identify (rank, singular values,
// unobservable directions, excitation, achievable compensation, Cramer-Rao bound),
// under `gradcomp analyze` and the Python module's analyze. The same model, mode, array,
// rows and prior as a calibration request; the report as text and as JSON.
#pragma once

#include <optional>
#include <string>

#include "experiments/usecase/request.hpp"

namespace gradcomp {

struct AnalysisRequest {
  RecordingInput recording;
  std::string model = "coefficients";
  Settings settings;  // the model's (a command without an estimator)
  std::optional<double> intensity_nT;
  std::string mode;  // empty: not given
  ArrayInput array;
  std::optional<long long> first, samples;
  std::optional<double> sigma_nT, rank_tol;
  std::string prior;  // a coefficients file; empty: none
  OptionNames names = OptionNames::CommandLine();
};

struct Analysis {
  std::string text, json;  // `analyze` and `analyze --json`
};

// Throws InputError naming file, line, key or option for bad input.
Analysis Analyze(const AnalysisRequest& request, Reporter& reporter);

}  // namespace gradcomp
