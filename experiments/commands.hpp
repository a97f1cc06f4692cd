// The gradcomp subcommands. Each returns the process exit status; InputError
// propagates to main, which prints it and exits with status 2.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "estimators/estimator.hpp"

namespace gradcomp::cli {

// Registers a subcommand on app; the returned function runs it when it was chosen.
using Runner = std::function<int()>;
Runner AddSimulate(CLI::App& app);
Runner AddCalibrate(CLI::App& app);
Runner AddCompensate(CLI::App& app);
Runner AddEstimators(CLI::App& app);
Runner AddModels(CLI::App& app);
Runner AddRun(CLI::App& app);
Runner AddMerge(CLI::App& app);
Runner AddAnalyze(CLI::App& app);
Runner AddTable(CLI::App& app);

// KEY=VALUE items of --set into estimator settings.
Settings ParseSettings(const std::vector<std::string>& kv);

}  // namespace gradcomp::cli
