#!/usr/bin/env python3
"""Markdown report of a gradcomp_bench run (issue #6). Standard library only.

Usage: report.py --bench bench.json --e2e e2e.json --machine machine.json --out bench.md
                 [--readme bench/README.md [--readme docs/benchmarks.md]]

bench.json is Google Benchmark's JSON output; e2e.json and machine.json are written by
scripts/bench.sh. With --readme (repeatable), the section between the markers
<!-- bench-table:begin --> and <!-- bench-table:end --> of each file is replaced by the
report, so those pages always show the latest table and the machine it came from.
"""
import argparse
import json
import math
import re
import sys

BEGIN, END = "<!-- bench-table:begin -->", "<!-- bench-table:end -->"
TO_SECONDS = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def key_of(run_name):
    """Benchmark name without the run-setting parts (min_time, iterations, real_time)."""
    parts = [p for p in run_name.split("/")
             if not re.match(r"^(min_time:|iterations:|real_time$|repeats:)", p)]
    return "/".join(parts)


def load(path):
    with open(path) as f:
        data = json.load(f)
    runs, bigo, rms = {}, {}, {}
    for b in data["benchmarks"]:
        if b.get("run_type") == "aggregate":
            k = key_of(b["run_name"])
            if b.get("aggregate_name") == "BigO":
                bigo[k] = b
            elif b.get("aggregate_name") == "RMS":
                rms[k] = b
            continue
        runs[key_of(b["run_name"])] = b
    return data.get("context", {}), runs, bigo, rms


def seconds(b):
    return b["real_time"] * TO_SECONDS[b.get("time_unit", "ns")]


def cpu_seconds(b):
    return b["cpu_time"] * TO_SECONDS[b.get("time_unit", "ns")]


def fmt_time(s):
    if s is None or (isinstance(s, float) and math.isnan(s)):
        return "–"
    if s >= 1:
        return f"{s:.2f} s"
    if s >= 1e-3:
        return f"{s * 1e3:.3g} ms"
    if s >= 1e-6:
        return f"{s * 1e6:.3g} µs"
    return f"{s * 1e9:.3g} ns"


def fmt_rate(x, unit=""):
    if x is None:
        return "–"
    for scale, p in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(x) >= scale:
            return f"{x / scale:.3g} {p}{unit}"
    return f"{x:.3g} {unit}"


def fmt_num(x, digits=3):
    if x is None or (isinstance(x, float) and (math.isnan(x) or math.isinf(x))):
        return "–"
    return f"{x:.{digits}g}"


def verdict(ok):
    return "PASS" if ok else "MISS"


def report(ctx, runs, bigo, rms, e2e, machine):
    out = []
    w = out.append
    smoke = ctx.get("gradcomp_smoke") == "1"
    w(f"Run of {ctx.get('date', '?')}" + (" (SMOKE RUN: small sizes, one iteration; not a measurement)" if smoke else ""))
    w("")
    w("| Machine | |")
    w("|---|---|")
    for label, value in (("CPU", machine.get("cpu")), ("Cores", machine.get("cores")),
                         ("Memory", machine.get("memory")), ("Kernel", machine.get("kernel")),
                         ("Compiler", machine.get("compiler")), ("Build", machine.get("build")),
                         ("Commit", machine.get("commit")),
                         ("Back-ends", ", ".join(f"{k[8:]} {v}" for k, v in sorted(ctx.items())
                                                  if k.startswith("backend_"))),
                         ("Load average at start", ", ".join(f"{x:.2f}" for x in ctx.get("load_avg", []))),
                         ("Suite runtime", fmt_time(machine.get("suite_seconds"))),
                         ("Simulated block", f"{ctx.get('gradcomp_block_rows', '?')} samples (larger "
                                             "recordings repeat it)")):
        w(f"| {label} | {value if value not in (None, '') else '–'} |")
    w("")

    # --- Targets -------------------------------------------------------------------------
    w("### Targets")
    w("")
    w("| Target | Measured | Goal | Result |")
    w("|---|---|---|---|")

    def get(k):
        return runs.get(k)

    for mode, pass_name, per_row in (("constraint", "b", 96), ("reference", "b_gref", 168)):
        lls = next((v for k, v in runs.items() if k.startswith(f"DataPath/lls/{mode}/")), None)
        ref = next((v for k, v in runs.items() if k.startswith(f"DataPath/read_only_pass/{pass_name}/")), None)
        ref_all = next((v for k, v in runs.items()
                        if k.startswith(f"DataPath/read_only_pass_all_cores/{pass_name}/")), None)
        if lls and ref:
            ratio = lls["items_per_second"] / ref["items_per_second"]
            also = ""
            if ref_all:
                also = (f"; against the pass on every core ({fmt_rate(ref_all['bytes_per_second'], 'B/s')}) "
                        f"{lls['items_per_second'] / ref_all['items_per_second']:.2f}")
            w(f"| lls at m = {lls['run_name'].split('rows:')[1].split('/')[0]} in memory, {mode} "
              f"({per_row} B/sample), statistics on every core: throughput / read-only pass on one core | "
              f"{ratio:.2f} ({fmt_rate(lls['bytes_per_second'], 'B/s')} vs {fmt_rate(ref['bytes_per_second'], 'B/s')}"
              f"{also}) | ≥ 0.50 | {verdict(ratio >= 0.5)} |")
    comp = get("Kernel/compensate_readings")
    comp_f = get("Kernel/compensate")
    if comp:
        extra = f"; eq. 17-18 alone {fmt_rate(comp_f['items_per_second'], 'samples/s')}" if comp_f else ""
        w(f"| Compensation, one core (readings → G_m → G^) | {fmt_rate(comp['items_per_second'], 'samples/s')}"
          f"{extra} | ≥ 20 M samples/s | {verdict(comp['items_per_second'] >= 20e6)} |")
    csv = next((v for k, v in runs.items() if k.startswith("DataPath/csv_read/")), None)
    parse = next((v for k, v in runs.items() if k.startswith("DataPath/csv_parse/")), None)
    if csv:
        extra = f"; parse from memory {fmt_rate(parse['bytes_per_second'], 'B/s')}" if parse else ""
        w(f"| CSV reading (ReadRecordingCsv, file in page cache) | {fmt_rate(csv['bytes_per_second'], 'B/s')}, "
          f"{fmt_rate(csv['items_per_second'], 'rows/s')}{extra} | ≥ 200 MB/s | "
          f"{verdict(csv['bytes_per_second'] >= 200e6)} |")
    # Whole commands, whole process, on the e2e recording (bench.sh): one row each.
    e2e_targets = (
        ("`gradcomp calibrate --estimator lls --mode reference` from CSV", "calibrate_reference_s", "bytes", 0.5),
        ("`gradcomp calibrate --estimator lls --mode reference` from HDF5", "calibrate_hdf5_reference_s",
         "hdf5_bytes", 0.15),
        ("`gradcomp compensate` (CSV in, CSV out)", "compensate_s", "bytes", 1.0),
        ("`gradcomp compensate` (HDF5 in, HDF5 out)", "compensate_hdf5_s", "hdf5_bytes", 1.0),
        ("`gradcomp simulate` to CSV", "simulate_s", "bytes", 2.0),
    )
    for label, key, size_key, goal in e2e_targets if e2e else ():
        times = e2e.get(key)
        if times is None:
            continue
        times = times if isinstance(times, list) else [times]
        med = sorted(times)[len(times) // 2]
        # Three significant digits: a time just over its goal must not print as the goal.
        runs_text = f" (runs: {', '.join(f'{t:.3g}' for t in times)})" if len(times) > 1 else ""
        w(f"| {label}, {e2e.get('rows', '?')} rows ({fmt_rate(e2e.get(size_key), 'B')}), end to end | "
          f"{'median ' if len(times) > 1 else ''}{med:.3g} s{runs_text} | ≤ {goal:g} s | {verdict(med <= goal)} |")
    if e2e and e2e.get("startup_s"):
        times = e2e["startup_s"]
        w(f"| `gradcomp --help`: the process's start, in every command above | median "
          f"{sorted(times)[len(times) // 2]:.3f} s | report | – |")
    obj_fams = {}
    for k, v in runs.items():
        if k.startswith("Objective/"):
            obj_fams.setdefault(k.rsplit("/m:", 1)[0], []).append((int(k.rsplit("/m:", 1)[1]), cpu_seconds(v)))
    if obj_fams:
        # Per evaluation kind and mode: time at the largest m over time at the smallest.
        growth = {f: max(d)[1] / min(d)[1] for f, d in obj_fams.items()}
        worst = max(growth, key=growth.get)
        sizes = sorted({m for d in obj_fams.values() for m, _ in d})
        w(f"| Objective from sufficient statistics: CPU time t(m = {sizes[-1]}) / t(m = {sizes[0]}), worst of "
          f"{len(growth)} (value, value + gradient; both modes) | {growth[worst]:.2f} "
          f"({worst[len('Objective/'):]}) | independent of m (≤ 1.5) | {verdict(growth[worst] <= 1.5)} |")
    for mode in ("constraint", "reference"):
        ga = next((v for k, v in runs.items() if k.startswith(f"GA/seed_settings/{mode}/")), None)
        if ga:
            w(f"| GA, seed's settings, {int(ga.get('generations', 0))} generations, m = 50, {mode}: "
              f"time per calibration; F(ga)/F(lls) − 1 and F(ga)/F(ipopt, same box) − 1, mean of "
              f"{int(ga.get('seeds', 0))} seeds | {fmt_time(seconds(ga))}; gap to lls {fmt_num(ga.get('gap_lls'))}, "
              f"to the box optimum {fmt_num(ga.get('gap_box'))} | report | – |")
    w("")

    # --- Data path -----------------------------------------------------------------------
    w("### Data path")
    w("")
    w("| Benchmark | Time | Bytes/s | Samples/s |")
    w("|---|---|---|---|")
    for k, v in runs.items():
        if k.startswith("DataPath/"):
            w(f"| {k} | {fmt_time(seconds(v))} | {fmt_rate(v.get('bytes_per_second'), 'B/s')} | "
              f"{fmt_rate(v.get('items_per_second'), '/s')} |")
    if e2e:
        for label, key in (("reference", "calibrate_reference_s"), ("constraint", "calibrate_constraint_s")):
            if e2e.get(key):
                t = sorted(e2e[key])[len(e2e[key]) // 2]
                rows = e2e.get("rows", 0)
                w(f"| gradcomp calibrate (lls, {label}), {rows} rows, process end to end | {t:.2f} s | "
                  f"{fmt_rate(e2e.get('bytes', 0) / t, 'B/s')} | {fmt_rate(rows / t, '/s')} |")
        if e2e.get("simulate_s"):
            w(f"| gradcomp simulate, {e2e.get('rows')} rows (setup of the above) | {e2e['simulate_s']:.2f} s | "
              f"{fmt_rate(e2e.get('bytes', 0) / e2e['simulate_s'], 'B/s')} | "
              f"{fmt_rate(e2e.get('rows', 0) / e2e['simulate_s'], '/s')} |")
        rows = e2e.get("rows", 0)
        if e2e.get("calibrate_hdf5_reference_s"):
            t = sorted(e2e["calibrate_hdf5_reference_s"])[len(e2e["calibrate_hdf5_reference_s"]) // 2]
            w(f"| gradcomp calibrate (lls, reference) from HDF5, {rows} rows, process end to end | {t:.2f} s | "
              f"{fmt_rate(e2e.get('hdf5_bytes', 0) / t, 'B/s')} | {fmt_rate(rows / t, '/s')} |")
        if e2e.get("compensate_s"):
            t = e2e["compensate_s"]
            w(f"| gradcomp compensate, {rows} rows, process end to end | {t:.2f} s | "
              f"{fmt_rate(e2e.get('bytes', 0) / t, 'B/s')} | {fmt_rate(rows / t, '/s')} |")
        if e2e.get("compensate_hdf5_s"):
            t = sorted(e2e["compensate_hdf5_s"])[len(e2e["compensate_hdf5_s"]) // 2]
            w(f"| gradcomp compensate, HDF5 in and out, {rows} rows, process end to end | {t:.2f} s | "
              f"{fmt_rate(e2e.get('hdf5_bytes', 0) / t, 'B/s')} | {fmt_rate(rows / t, '/s')} |")
        if e2e.get("simulate_hdf5_s"):
            t = e2e["simulate_hdf5_s"]
            w(f"| gradcomp simulate --format hdf5, {rows} rows | {t:.2f} s | "
              f"{fmt_rate(e2e.get('hdf5_bytes', 0) / t, 'B/s')} | {fmt_rate(rows / t, '/s')} |")
        rss = e2e.get("peak_rss_kib") or {}
        if any(rss.values()):
            w("")
            w("Peak resident memory (whole process): " + ", ".join(
                f"{k.replace('_', ' ')} {v / 1024:.0f} MiB" for k, v in rss.items() if v))
    w("")

    # --- Kernels -------------------------------------------------------------------------
    w("### Model kernels (per sample, data in cache)")
    w("")
    w("| Kernel | Samples/s | Time per sample |")
    w("|---|---|---|")
    for k, v in runs.items():
        if k.startswith("Kernel/"):
            ips = v.get("items_per_second")
            w(f"| {k} | {fmt_rate(ips, '/s')} | {fmt_time(1.0 / ips) if ips else '–'} |")
    w("")

    # --- Objective -----------------------------------------------------------------------
    fams = {}
    for k, v in runs.items():
        if k.startswith("Objective/"):
            fam, m = k.rsplit("/m:", 1)
            fams.setdefault(fam, {})[int(m)] = v
    if fams:
        sizes = sorted({m for d in fams.values() for m in d})
        w("### Objective evaluation from the sufficient statistics, CPU time (must not grow with m)")
        w("")
        w("| Evaluation | " + " | ".join(f"m = {m}" for m in sizes) + " | fit |")
        w("|---|" + "---|" * (len(sizes) + 1))
        for fam, d in fams.items():
            fit = bigo.get(fam)
            fit_txt = (f"{fmt_num(fit['cpu_coefficient'])} {fit['time_unit']} · O{fit['big_o']}, RMS "
                       f"{rms[fam]['rms'] * 100:.0f} %") if fit and fam in rms else "–"
            w(f"| {fam[len('Objective/'):]} | " + " | ".join(fmt_time(cpu_seconds(d[m])) if m in d else "–"
                                                            for m in sizes) + f" | {fit_txt} |")
        w("")

    # --- Estimators ----------------------------------------------------------------------
    ests = {}
    for k, v in runs.items():
        if k.startswith("Estimator/"):
            fam, m = k.rsplit("/m:", 1)
            ests.setdefault(fam, {})[int(m)] = v
    if ests:
        sizes = sorted({m for d in ests.values() for m in d})
        w("### Estimators: time per calibration (problem construction + solve) against m")
        w("")
        w("Default options (paper bounds, default budgets, seed 1). Fit: the oN coefficient "
          "(time per sample) and its RMS error; a large RMS means the time does not grow "
          "linearly (it is dominated by the m-independent iterations). gap = F/F(lls) − 1 "
          "on the same samples, at the smallest and largest m.")
        w("")
        w("| Estimator | Mode | " + " | ".join(f"m = {m}" for m in sizes) +
          " | oN fit | gap (m min) | gap (m max) | status (m max) |")
        w("|---|---|" + "---|" * (len(sizes) + 4))
        for fam, d in ests.items():
            _, name, mode = fam.split("/", 2)
            fit = bigo.get(fam)
            fit_txt = (f"{fmt_time(fit['real_coefficient'] * TO_SECONDS[fit['time_unit']])}/sample, RMS "
                       f"{rms[fam]['rms'] * 100:.0f} %") if fit and fam in rms else "–"
            lo, hi = d[min(d)], d[max(d)]
            w(f"| {name} | {mode} | " + " | ".join(fmt_time(seconds(d[m])) if m in d else "–" for m in sizes) +
              f" | {fit_txt} | {fmt_num(lo.get('gap_lls'))} | {fmt_num(hi.get('gap_lls'))} | "
              f"{hi.get('label', '–')} |")
        w("")
    errors = [k for k, v in runs.items() if v.get("error_occurred")]
    if errors:
        w("### Errors")
        w("")
        for k in errors:
            w(f"- {k}: {runs[k].get('error_message', '')}")
        w("")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", required=True)
    ap.add_argument("--e2e")
    ap.add_argument("--machine")
    ap.add_argument("--out", required=True)
    ap.add_argument("--readme", action="append", default=[])
    a = ap.parse_args()
    ctx, runs, bigo, rms = load(a.bench)
    e2e = json.load(open(a.e2e)) if a.e2e else {}
    machine = json.load(open(a.machine)) if a.machine else {}
    text = report(ctx, runs, bigo, rms, e2e, machine)
    with open(a.out, "w") as f:
        f.write("# gradcomp benchmarks\n\n" + text + "\n")
    for path in a.readme:
        with open(path) as f:
            readme = f.read()
        if BEGIN not in readme or END not in readme:
            sys.exit(f"{path}: markers {BEGIN} / {END} not found")
        head, rest = readme.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
        with open(path, "w") as f:
            f.write(head + BEGIN + "\n" + text + "\n" + END + tail)


if __name__ == "__main__":
    main()
