// The gradcomp subcommands. Each returns the process exit status; InputError
// propagates to main, which prints it and exits with status 2.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace gradcomp::cli {

// Registers a subcommand on app; the returned function runs it when it was chosen.
using Runner = std::function<int()>;
Runner AddSimulate(CLI::App& app);

}  // namespace gradcomp::cli
