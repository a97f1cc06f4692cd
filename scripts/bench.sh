#!/usr/bin/env bash
# Builds gradcomp in release mode, runs the benchmark suite (bench/, Google Benchmark)
# and writes results/bench/:
#   bench.json    Google Benchmark's JSON output
#   e2e.json      `gradcomp simulate`, `calibrate` (from CSV and from HDF5) and
#                 `compensate` (CSV, and HDF5 in and out) end to end on a 10^6-row
#                 recording, with peak memory
#   machine.json  where it ran
#   bench.md      the Markdown table (also copied into bench/README.md and docs/benchmarks.md)
# Options: BENCH_FILTER=REGEX runs only matching benchmarks; BENCH_E2E_ROWS=N changes
# the end-to-end recording (default 1000000); BENCH_SKIP_E2E=1 skips it. Extra
# arguments go to gradcomp_bench (e.g. --benchmark_repetitions=3).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
out=results/bench
mkdir -p "$out"

cmake --preset release >/dev/null
cmake --build --preset release -j2 --target gradcomp gradcomp_bench
bin=build/release
gradcomp="$bin/experiments/gradcomp"

now() { date +%s.%N; }
elapsed() { python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.3f}')" "$1" "$2"; }

# --- the suite --------------------------------------------------------------------------
args=(--benchmark_out="$out/bench.json" --benchmark_out_format=json --benchmark_counters_tabular=false)
if [[ -n "${BENCH_FILTER:-}" ]]; then args+=(--benchmark_filter="$BENCH_FILTER"); fi
t0=$(now)
"$bin/bench/gradcomp_bench" "${args[@]}" "$@"
suite_s=$(elapsed "$t0" "$(now)")
echo "bench.sh: suite ran in ${suite_s} s"

# --- gradcomp calibrate end to end ------------------------------------------------------
rows=${BENCH_E2E_ROWS:-1000000}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/gradcomp_bench.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
e2e_json="$out/e2e.json"
# Each command timed whole-process (wall clock) with its peak resident memory
# (/usr/bin/time's maximum resident set size, KiB; 0 when /usr/bin/time is absent).
run_timed() {  # command... -> "seconds peak_kib"
  local t rss=0
  t=$(now)
  if [[ -x /usr/bin/time ]]; then
    /usr/bin/time -f %M -o "$tmp/rss.txt" "$@" >"$tmp/cmd.log" 2>&1 || { cat "$tmp/cmd.log" >&2; exit 1; }
    rss=$(tail -n 1 "$tmp/rss.txt")
  else
    "$@" >"$tmp/cmd.log" 2>&1 || { cat "$tmp/cmd.log" >&2; exit 1; }
  fi
  echo "$(elapsed "$t" "$(now)") $rss"
}
if [[ "${BENCH_SKIP_E2E:-0}" != "1" ]]; then
  read -r sim_s sim_rss < <(run_timed "$gradcomp" simulate experiments/lv2013.toml --samples "$rows" --out "$tmp/rec.csv")
  read -r sim_h5_s sim_h5_rss < <(run_timed "$gradcomp" simulate experiments/lv2013.toml --samples "$rows" \
    --format hdf5 --out "$tmp/rec.h5")
  bytes=$(stat -c %s "$tmp/rec.csv")
  h5_bytes=$(stat -c %s "$tmp/rec.h5")
  run_calibrate() {  # recording mode -> "seconds peak_kib"
    rm -f "$tmp/coefficients.json"
    run_timed "$gradcomp" calibrate "$1" --array experiments/lv2013.toml --mode "$2" --estimator lls \
      --out "$tmp/coefficients.json"
  }
  ref=() con=() h5=() ref_rss=() h5_rss=()
  for _ in 1 2 3; do read -r s m < <(run_calibrate "$tmp/rec.csv" reference); ref+=("$s"); ref_rss+=("$m"); done
  read -r s m < <(run_calibrate "$tmp/rec.csv" constraint); con+=("$s")
  for _ in 1 2 3; do read -r s m < <(run_calibrate "$tmp/rec.h5" reference); h5+=("$s"); h5_rss+=("$m"); done
  startup=()
  for _ in 1 2 3; do read -r s m < <(run_timed "$gradcomp" --help); startup+=("$s"); done
  rm -f "$tmp/comp.csv"
  read -r comp_s comp_rss < <(run_timed "$gradcomp" compensate "$tmp/rec.csv" --coeffs "$tmp/coefficients.json" \
    --out "$tmp/comp.csv")
  # compensate with HDF5 in and out: no text to parse or to format (the coefficients of
  # the last calibration, from the HDF5 recording).
  comp_h5=() comp_h5_rss=()
  for _ in 1 2 3; do
    rm -f "$tmp/comp.h5"
    read -r s m < <(run_timed "$gradcomp" compensate "$tmp/rec.h5" --coeffs "$tmp/coefficients.json" --out "$tmp/comp.h5")
    comp_h5+=("$s"); comp_h5_rss+=("$m")
  done
  rm -f "$tmp/comp.h5" "$tmp/comp.csv"
  echo "bench.sh: simulate $rows rows: CSV ${sim_s} s (${sim_rss} KiB), HDF5 ${sim_h5_s} s (${sim_h5_rss} KiB)"
  echo "bench.sh: calibrate $rows rows (lls, reference) from CSV: ${ref[*]} s (${ref_rss[*]} KiB); constraint: ${con[*]} s"
  echo "bench.sh: calibrate $rows rows (lls, reference) from HDF5: ${h5[*]} s (${h5_rss[*]} KiB)"
  echo "bench.sh: compensate $rows rows: ${comp_s} s (${comp_rss} KiB); HDF5 in and out: ${comp_h5[*]} s (${comp_h5_rss[*]} KiB)"
  python3 - "$e2e_json" "$rows" "$bytes" "$sim_s" "${ref[*]}" "${con[*]}" "$h5_bytes" "${h5[*]}" "$sim_h5_s" \
    "$comp_s" "${ref_rss[*]}" "${h5_rss[*]}" "$comp_rss" "$sim_rss" "${startup[*]}" "${comp_h5[*]}" \
    "${comp_h5_rss[*]}" <<'EOF'
import json, sys
(path, rows, size, sim, ref, con, h5_size, h5, sim_h5, comp, ref_rss, h5_rss, comp_rss, sim_rss,
 startup, comp_h5, comp_h5_rss) = sys.argv[1:]
floats = lambda s: [float(x) for x in s.split()]
json.dump({"rows": int(rows), "bytes": int(size), "simulate_s": float(sim),
           "calibrate_reference_s": floats(ref),
           "calibrate_constraint_s": floats(con),
           "hdf5_bytes": int(h5_size), "simulate_hdf5_s": float(sim_h5),
           "calibrate_hdf5_reference_s": floats(h5),
           "compensate_s": float(comp), "compensate_hdf5_s": floats(comp_h5), "startup_s": floats(startup),
           "peak_rss_kib": {"calibrate_csv": max(floats(ref_rss)), "calibrate_hdf5": max(floats(h5_rss)),
                            "compensate": float(comp_rss), "compensate_hdf5": max(floats(comp_h5_rss)),
                            "simulate": float(sim_rss)},
           "page_cache": "warm (the file was just written)"}, open(path, "w"), indent=1)
EOF
else
  echo '{}' >"$e2e_json"
fi

# --- machine and report -----------------------------------------------------------------
python3 - "$out/machine.json" "$suite_s" <<'EOF'
import json, os, platform, re, subprocess, sys
def run(*cmd):
    try:
        return subprocess.run(cmd, capture_output=True, text=True, check=False).stdout
    except OSError:
        return ""
lscpu = run("lscpu")
def field(name):
    m = re.search(rf"^{name}:\s*(.+)$", lscpu, re.M)
    return m.group(1).strip() if m else "?"
mem_kb = re.search(r"^MemTotal:\s*(\d+)", open("/proc/meminfo").read(), re.M)
cxx = run("c++", "--version").splitlines()
json.dump({
    "cpu": f"{field('Model name')} (family {field('CPU family')}, model {field('Model')}; "
           f"{field('Hypervisor vendor') if 'Hypervisor vendor' in lscpu else 'virtualised' if 'hypervisor' in lscpu else 'bare metal'})",
    "cores": os.cpu_count(),
    "memory": f"{int(mem_kb.group(1)) / 2**20:.1f} GiB" if mem_kb else "?",
    "kernel": platform.release(),
    "compiler": cxx[0] if cxx else "?",
    "build": "CMake preset release (-O3 -DNDEBUG, no -march)",
    # (The run's own outputs under results/bench, written above, are not changes.)
    "commit": run("git", "rev-parse", "--short=12", "HEAD").strip() +
              (" (with uncommitted changes)"
               if run("git", "status", "--porcelain", "--", ".", ":(exclude)results/bench").strip() else ""),
    "suite_seconds": float(sys.argv[2]),
}, open(sys.argv[1], "w"), indent=1)
EOF
# The table goes into bench/README.md, and into docs/benchmarks.md too when it carries the
# markers <!-- bench-table:begin --> / <!-- bench-table:end -->.
readmes=(--readme bench/README.md)
if grep -q -- '<!-- bench-table:begin -->' docs/benchmarks.md 2>/dev/null; then readmes+=(--readme docs/benchmarks.md); fi
python3 bench/report.py --bench "$out/bench.json" --e2e "$e2e_json" --machine "$out/machine.json" \
  --out "$out/bench.md" "${readmes[@]}"
echo "bench.sh: wrote $out/bench.json, $out/bench.md and the table in bench/README.md$([[ ${#readmes[@]} -gt 2 ]] && echo ' and docs/benchmarks.md')"
