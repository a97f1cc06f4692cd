#!/usr/bin/env bash
# Sets up a fresh Debian machine, builds gradcomp and runs the seed paper's experiment
# (experiments/lv2013.toml) end to end, printing its comparison table. The run
# directory is build/main-job/lv2013 (made afresh each time).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j2 --target gradcomp
rm -rf build/main-job/lv2013
build/release/experiments/gradcomp run experiments/lv2013.toml --out build/main-job/lv2013
