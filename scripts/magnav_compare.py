#!/usr/bin/python3
"""Every estimator on MagNav.jl's real flight segment with the tolles-lawson model.

Imports tests/data/magnav/test_data_TL.mat (--map magnav-tl), calibrates on the first
70 % of its rows with `gradcomp calibrate --model tolles-lawson` (default settings:
permanent, induced, eddy; 0.1-0.9 Hz band-pass, order 4, trim 20; Bt_scale 50 000 nT)
for every estimator that `gradcomp estimators` lists, plus lls with MagNav.jl's ridge
lambda = 1e-3, compensates the whole segment with `gradcomp compensate` and scores the
held-out last 30 %: the standard deviation of the scalar magnetometer before (f_nT) and
after (f_c_nT) compensation, unfiltered (mean removed) and in the pass band (an FFT
band-limit to 0.1-0.9 Hz of the linearly detrended test rows; a different filter from
the calibration's Butterworth, used only to score). Writes results/magnav/table.csv and
table.md.

Usage: scripts/magnav_compare.py [--gradcomp build/release/experiments/gradcomp]
       [--out results/magnav] [--time-budget 5] [--only REGEX]
"""
import argparse
import csv
import json
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "tests", "data", "magnav", "test_data_TL.mat")
BAND_HZ = (0.1, 0.9)
MAGNAV_LAMBDA = 1e-3  # test_data_params.mat: params.TL.lambda


def run(cmd):
    return subprocess.run(cmd, capture_output=True, text=True, check=False)


def estimators(gradcomp):
    out = run([gradcomp, "estimators"])
    if out.returncode != 0:
        sys.exit(f"magnav_compare: `gradcomp estimators` failed: {out.stderr}")
    names = []
    for line in out.stdout.splitlines()[1:]:
        if not line.strip():
            break  # the table ends at the first blank line (notes follow)
        names.append(line.split()[0])
    return names


def read_csv(path):
    with open(path) as f:
        rows = [line for line in f if not line.startswith("#") and line.strip()]
    header = rows[0].strip().split(",")
    data = np.array([[float(x) for x in r.strip().split(",")] for r in rows[1:]])
    return {name: data[:, i] for i, name in enumerate(header)}


def band_std(x, fs):
    """Standard deviation of x band-limited to BAND_HZ (linear trend removed, FFT mask)."""
    i = np.arange(len(x))
    x = x - np.polyval(np.polyfit(i, x, 1), i)
    spec = np.fft.rfft(x)
    freq = np.fft.rfftfreq(len(x), 1.0 / fs)
    spec[(freq < BAND_HZ[0]) | (freq > BAND_HZ[1])] = 0
    return float(np.std(np.fft.irfft(spec, len(x)), ddof=1))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--gradcomp", default=os.path.join(ROOT, "build", "release", "experiments", "gradcomp"))
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "magnav"))
    ap.add_argument("--time-budget", type=float, default=5.0, help="seconds per solve (default 5)")
    ap.add_argument("--train-fraction", type=float, default=0.7)
    ap.add_argument("--only", default="", help="run only estimators matching this regular expression")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="magnav_compare.") as tmp:
        rec = os.path.join(tmp, "rec.csv")
        r = run([a.gradcomp, "import", DATA, "--map", "magnav-tl", "--out", rec])
        if r.returncode != 0:
            sys.exit(f"magnav_compare: import failed: {r.stderr}")
        full = read_csv(rec)
        n = len(full["t"])
        n_train = int(round(a.train_fraction * n))
        fs = 1.0 / np.median(np.diff(full["t"]))
        test = slice(n_train, n)
        f_test = full["f_nT"][test]
        before = float(np.std(f_test, ddof=1))
        before_band = band_std(f_test, fs)
        runs = [(e, []) for e in estimators(a.gradcomp)]
        runs.insert(1, ("lls", [f"ridge={MAGNAV_LAMBDA:g}"]))
        rows = []
        for name, sets in runs:
            label = name + ("".join(" " + s for s in sets))
            if a.only and not re.search(a.only, label):
                continue
            coeffs, comp = os.path.join(tmp, "c.json"), os.path.join(tmp, "comp.csv")
            for p in (coeffs, comp):
                if os.path.exists(p):
                    os.remove(p)
            cmd = [a.gradcomp, "calibrate", rec, "--model", "tolles-lawson", "--estimator", name, "--first", "0",
                   "--samples", str(n_train), "--time-budget", str(a.time_budget), "--out", coeffs]
            for s in sets:
                cmd += ["--set", s]
            cal = run(cmd)
            row = {"estimator": label, "exit": cal.returncode}
            if cal.returncode == 0:
                c = json.load(open(coeffs))
                r = run([a.gradcomp, "compensate", rec, "--coeffs", coeffs, "--out", comp])
                if r.returncode != 0:
                    sys.exit(f"magnav_compare: compensate failed for {label}: {r.stderr}")
                fc = read_csv(comp)["f_c_nT"][test]
                row.update(status=c["status"], solve_time_s=c["solve_time_s"],
                           condition_number=c["condition_number"], rows_fitted=c["rows_fitted"],
                           fit_rms_nT=(c["objective"] / c["rows_fitted"]) ** 0.5,
                           max_abs_coef_nT=max(abs(v) for v in c["parameter_values"]),
                           test_std_after_nT=float(np.std(fc, ddof=1)), test_band_std_after_nT=band_std(fc, fs))
            else:
                row.update(status="failed: " + cal.stderr.strip().splitlines()[-1] if cal.stderr.strip() else "failed")
            rows.append(row)
            print(f"magnav_compare: {label}: {row.get('status')}", file=sys.stderr)
    cols = ["estimator", "status", "condition_number", "rows_fitted", "fit_rms_nT", "max_abs_coef_nT",
            "test_std_before_nT", "test_std_after_nT", "test_band_std_before_nT", "test_band_std_after_nT",
            "solve_time_s"]
    for row in rows:
        row["test_std_before_nT"], row["test_band_std_before_nT"] = before, before_band
    with open(os.path.join(a.out, "table.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for row in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})

    def fmt(v, spec):
        return format(v, spec) if isinstance(v, (int, float)) else "-"

    lines = [
        "# Tolles-Lawson on MagNav.jl's flight segment: every estimator",
        "",
        f"`scripts/magnav_compare.py`: tests/data/magnav/test_data_TL.mat ({n} rows at {fs:.4g} Hz), "
        f"model `tolles-lawson` with its default settings, trained on rows 1-{n_train}, scored on rows "
        f"{n_train + 1}-{n}; time budget {a.time_budget:g} s per solve. Std before compensation on the test "
        f"rows: {before:.4g} nT unfiltered, {before_band:.4g} nT in 0.1-0.9 Hz.",
        "",
        "| estimator | status | cond | fit rms (nT) | max abs coef (nT) | test std after (nT) | in band (nT) | time (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(f"| {row['estimator']} | {row.get('status')} | {fmt(row.get('condition_number'), '.4g')} | "
                     f"{fmt(row.get('fit_rms_nT'), '.4f')} | {fmt(row.get('max_abs_coef_nT'), '.4g')} | "
                     f"{fmt(row.get('test_std_after_nT'), '.4f')} | {fmt(row.get('test_band_std_after_nT'), '.4f')} | "
                     f"{fmt(row.get('solve_time_s'), '.3g')} |")
    open(os.path.join(a.out, "table.md"), "w").write("\n".join(lines) + "\n")
    print(f"magnav_compare: wrote {a.out}/table.csv and table.md ({len(rows)} runs)", file=sys.stderr)


if __name__ == "__main__":
    main()
