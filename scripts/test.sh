#!/usr/bin/env bash
# Sets up a fresh Debian machine, builds gradcomp with warnings as errors and runs
# every test: the GoogleTest suites, the plot-script test and the benchmark smoke run
# (ctest), then the libFuzzer targets for a bounded time. This is the README's test
# command and what CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset ci >/dev/null
cmake --build --preset ci -j2
ctest --preset ci
FUZZ_SECONDS="${FUZZ_SECONDS:-45}" scripts/fuzz.sh
