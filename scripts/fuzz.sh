#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz/ with clang (AddressSanitizer,
# UndefinedBehaviorSanitizer, leak detection) and runs each for FUZZ_SECONDS
# (default 60) from the committed corpus. Exits non-zero on any crash, sanitizer
# report, leak or unexpected exception. The committed corpus is not modified: new
# inputs go to a temporary directory.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${FUZZ_SECONDS:-60}"
out=build/fuzz
mkdir -p "$out"
CXX="${FUZZ_CXX:-clang++}"
flags=(-std=c++20 -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined
       -fno-sanitize-recover=undefined -I. -isystem /usr/include/eigen3
       -DTOML_HEADER_ONLY=0 -DTOML_SHARED_LIB=1)
model=(model/dipole.cpp model/gradiometer.cpp model/background.cpp model/vehicle.cpp model/compensation.cpp
       model/trajectory.cpp model/simulator.cpp model/recording.cpp model/io/recording_csv.cpp model/io/csv_table.cpp model/io/atomic_file.cpp model/io/input_files.cpp
       model/tolles_lawson.cpp model/sensor_errors.cpp model/hard_iron_drift.cpp model/geographic_field.cpp model/wmm.cpp model/suggest.cpp model/plausibility.cpp model/array_geometry.cpp
       model/array_simulator.cpp model/figures_of_merit.cpp)
# The coefficients reader knows the calibration models (their parameter names).
models=(estimators/calibration_model.cpp estimators/coefficients_model.cpp estimators/physical_model.cpp
        estimators/eddy_model.cpp estimators/tolles_lawson_model.cpp estimators/problem.cpp estimators/statistics_kernel.cpp
        estimators/sensor_model.cpp estimators/prior.cpp estimators/array_model.cpp estimators/array_identifiability.cpp
        estimators/setting_table.cpp estimators/streaming_qr.cpp)
# An experiment's [recording] reads flight-data files (MATLAB through matio, HDF5).
flight=(model/io/flight_import.cpp model/io/column_map.cpp model/io/hdf5_file.cpp model/io/hdf5_recording.cpp model/io/recording_stream.cpp model/io/mat_file.cpp model/io/mat_v5_check.cpp model/io/xyz_file.cpp)
read -r -a flight_cflags <<< "$(pkg-config --cflags matio hdf5 zlib)"
read -r -a flight_libs <<< "$(pkg-config --libs matio hdf5 zlib)"
# The built-in mappings, embedded as model/CMakeLists.txt embeds them.
mkdir -p "$out/generated/model"
{
  echo "// Generated from model/io/maps/*.toml by scripts/fuzz.sh."
  for m in magnav-tl sgl; do printf '{"%s", R"gcmap(%s\n)gcmap"},\n' "$m" "$(cat "model/io/maps/$m.toml")"; done
} > "$out/generated/model/builtin_maps.inc.tmp"
mv "$out/generated/model/builtin_maps.inc.tmp" "$out/generated/model/builtin_maps.inc"
# The built-in World Magnetic Model (the simulator's [background] model = "wmm").
{
  echo "// Generated from model/data/WMM.COF by scripts/fuzz.sh."
  printf 'R"gcwmm(%s\n)gcwmm"\n' "$(cat model/data/WMM.COF)"
} > "$out/generated/model/builtin_wmm.inc.tmp"
mv "$out/generated/model/builtin_wmm.inc.tmp" "$out/generated/model/builtin_wmm.inc"
flags+=(-I"$out/generated")

# Every source is compiled once, both cores at a time, into $out/obj; the targets
# link the objects they need.
objdir="$out/obj"
mkdir -p "$objdir"
object_of() { local o=${1//\//_}; echo "$objdir/${o%.cpp}.o"; }
compile_all() {  # sources...
  local stale=() src
  for src in $(printf '%s\n' "$@" | sort -u); do
    local obj; obj=$(object_of "$src")
    if [ ! -f "$obj" ] || [ -n "$(find "$src" model estimators experiments -name '*.hpp' -newer "$obj" -print -quit)" ] \
       || [ "$src" -nt "$obj" ]; then stale+=("$src"); fi
  done
  [ ${#stale[@]} -eq 0 ] && return 0
  echo "fuzz: compiling ${#stale[@]} source(s)" >&2
  export CXX objdir; export -f object_of
  printf '%s\n' "${stale[@]}" | xargs -P "${FUZZ_JOBS:-2}" -I{} bash -c \
    'obj=$(object_of "$1"); "$CXX" "${@:2}" -c "$1" -o "$obj.tmp" && mv "$obj.tmp" "$obj"' _ {} \
    "${flags[@]}" "${flight_cflags[@]}"
}
link() {  # name, sources..., then -- libraries
  local name=$1; shift
  local objs=() libs=()
  while [ $# -gt 0 ] && [ "$1" != "--" ]; do objs+=("$(object_of "$1")"); shift; done
  [ $# -gt 0 ] && shift && libs=("$@")
  "$CXX" "${flags[@]}" "${objs[@]}" -o "$out/$name.tmp" -lfmt "${libs[@]}"
  mv "$out/$name.tmp" "$out/$name"
}

recording_srcs=(tests/fuzz/fuzz_recording.cpp "${model[@]}")
experiment_srcs=(tests/fuzz/fuzz_experiment.cpp experiments/config/config.cpp experiments/config/toml_reader.cpp
                 experiments/config/array_tables.cpp
                 experiments/config/trial_mode.cpp
                 experiments/config/sweep.cpp "${models[@]}" "${model[@]}" "${flight[@]}")
# The calibration problem streams recordings (model/io/recording_stream.cpp, HDF5 too).
coefficients_srcs=(tests/fuzz/fuzz_coefficients.cpp experiments/results/coefficients_io.cpp "${models[@]}" "${model[@]}"
                   "${flight[@]}")
# The MATLAB and SGL XYZ readers of import.
mat_srcs=(tests/fuzz/fuzz_mat.cpp "${model[@]}" "${flight[@]}")
xyz_srcs=(tests/fuzz/fuzz_xyz.cpp "${model[@]}" "${flight[@]}")
compile_all "${recording_srcs[@]}" "${experiment_srcs[@]}" "${coefficients_srcs[@]}" tests/fuzz/fuzz_mat.cpp \
  tests/fuzz/fuzz_xyz.cpp
link fuzz_recording "${recording_srcs[@]}"
link fuzz_mat "${mat_srcs[@]}" -- -ltomlplusplus "${flight_libs[@]}"
link fuzz_xyz "${xyz_srcs[@]}" -- -ltomlplusplus "${flight_libs[@]}"
link fuzz_experiment "${experiment_srcs[@]}" -- -ltomlplusplus "${flight_libs[@]}"
link fuzz_coefficients "${coefficients_srcs[@]}" -- -ltomlplusplus "${flight_libs[@]}"

status=0
for target in recording experiment coefficients mat xyz; do
  work=$(mktemp -d)
  echo "fuzz: fuzz_$target for ${seconds} s" >&2
  if ! ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 "$out/fuzz_$target" -max_total_time="$seconds" \
       -print_final_stats=1 -artifact_prefix="$out/crash-$target-" "$work" "tests/fuzz/corpus/$target" \
       > "$out/fuzz_$target.log" 2>&1; then
    echo "fuzz: fuzz_$target FAILED (see $out/fuzz_$target.log and $out/crash-$target-*)" >&2
    tail -40 "$out/fuzz_$target.log" >&2
    status=1
  else
    grep -E '^stat::number_of_executed_units' "$out/fuzz_$target.log" | sed "s/^/fuzz: fuzz_$target /" >&2 || true
  fi
  rm -rf "$work"
done
exit $status
