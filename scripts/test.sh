#!/usr/bin/env bash
# Sets up a fresh Debian machine, builds gradcomp with warnings as errors and runs
# every test: the GoogleTest suites, the plot-script test, the benchmark smoke run and
# the single-node Slurm cluster test (ctest, preset ci); then the whole suite again
# built with AddressSanitizer + UndefinedBehaviorSanitizer (preset asan); then the
# libFuzzer targets for a bounded time. This is the README's test command and what CI
# runs.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --slurm
cmake --preset ci >/dev/null
cmake --build --preset ci -j2
ctest --preset ci
cmake --preset asan >/dev/null
cmake --build --preset asan -j2
# The sanitizer pass (CMakePresets.json, test preset asan) leaves out the script tests
# that only drive the binary from outside (the Slurm cluster, the browser, the plot
# script, the documentation's examples), the Monte Carlo tests (hundreds of draws
# through code the other tests run once), two of the three signals of the resume test
# (SIGTERM stays) and the conformance cases of the NLopt algorithms without an accuracy
# class of their own (the same wrapper code as the classed ones it keeps): all run in
# the ci pass above.
ctest --preset asan
FUZZ_SECONDS="${FUZZ_SECONDS:-10}" scripts/fuzz.sh
