#!/usr/bin/python3
"""The online calibration study: coefficients that follow a hard iron that moves.

    scripts/online_study.py --gradcomp build/release/experiments/gradcomp [--out results/online]
                            [--experiment experiments/online.toml] [--rows 3000]

Simulates the experiment (experiments/online.toml: the seed's vehicle and array, noise
0.5 nT, 10 rows/s; sensor 2's permanent field steps by (40, -30, 20) nT at 120 s and
sensor 3's drifts by (0.2, -0.1, 0.1) nT/s from 200 s on), calibrates on the first 300
rows (before either, with the covariance at sigma 0.5 nT) in each mode, and compensates
the whole recording with gradcomp's own commands:

  prior only     the calibration as it is (compensate)
  batch          lls on all the rows at once, in hindsight (a constant fit to moving coefficients)
  rls L          compensate --online rls --forgetting L
  kalman Q       compensate --online kalman --drift-rate Q (nT/sqrt(s))

and scores each against the truth it knows: the mean ||G^ - G_ref||_2 (nT/m) on the
stationary stretch (30-120 s), after the step (120-200 s) and during the ramp (from
200 s); the lag after the step (s until b21's drift first reaches 90 % of the step); the
noise of b21's estimate while nothing moves (RMS of its drift over 30-120 s, nT); and
the error of b31's drift against the ramp at the end (nT). b21 = B2h - B1h and
b31 = B3h - B1h in the seed's terms, so their true drift is the step and the ramp.

Writes OUT/table.md, OUT/summary.csv and OUT/online.png, OUT/online.pdf (each to a
temporary name, then renamed). Needs Debian's python3-numpy and python3-matplotlib.
Exit status: 0 success, 2 bad input, 1 a command that failed.
"""

import argparse
import csv
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

CALIBRATION_ROWS = 300
STILL = (30.0, 120.0)  # s: after the calibration, before the step
STEP_S, STEP_NT = 120.0, np.array([40.0, -30.0, 20.0])  # sensor 2
RAMP_S, RAMP_NT_PER_S = 200.0, np.array([0.2, -0.1, 0.1])  # sensor 3
SIGMA_NT = 0.5
SUFFIX = ("xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz")

# (id, label, options of compensate, coefficients: the prior's or the batch's), one row
# each; the id is summary.csv's estimator column (what the README's numbers select).
METHODS = [
    ("prior", "prior only", [], "prior"),
    ("batch", "batch (all rows)", [], "batch"),
    ("rls-1", "rls 1", ["--online", "rls", "--forgetting", "1"], "prior"),
    ("rls-0.999", "rls 0.999", ["--online", "rls", "--forgetting", "0.999"], "prior"),
    ("rls-0.99", "rls 0.99", ["--online", "rls", "--forgetting", "0.99"], "prior"),
    ("rls-0.95", "rls 0.95", ["--online", "rls", "--forgetting", "0.95"], "prior"),
    ("kalman-0.05", "kalman 0.05", ["--online", "kalman", "--drift-rate", "0.05"], "prior"),
    ("kalman-0.5", "kalman 0.5", ["--online", "kalman", "--drift-rate", "0.5"], "prior"),
    ("kalman-2", "kalman 2", ["--online", "kalman", "--drift-rate", "2"], "prior"),
]
# The figure's methods, each with one colour and line style (Okabe-Ito, grey-safe by style).
SHOWN = {
    "prior only": ("#000000", (0, (1, 1))),
    "batch (all rows)": ("#999999", "-"),
    "rls 1": ("#E69F00", (0, (5, 2))),
    "rls 0.99": ("#0072B2", "-"),
    "kalman 0.5": ("#D55E00", (0, (3, 1, 1, 1))),
}


def run(gradcomp, args, cwd):
    r = subprocess.run([gradcomp, *args], cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.stderr.write(f"online_study: gradcomp {' '.join(args)} failed ({r.returncode}):\n{r.stderr}")
        sys.exit(1)
    return r.stdout


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(line for line in f if not line.startswith("#")))
    header = rows[0]
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return {name: data[:, i] for i, name in enumerate(header)}


def tensor(cols, prefix):
    return np.stack([cols[prefix + s] for s in SUFFIX], axis=1).reshape(-1, 3, 3)


def score(method, cols, gref, t):
    err = np.linalg.norm(tensor(cols, "g") - gref, ord=2, axis=(1, 2))
    still = (t >= STILL[0]) & (t < STILL[1])
    stepped = (t >= STEP_S) & (t < RAMP_S)
    ramp = t >= RAMP_S
    out = {"estimator": method, "still_nT_m": err[still].mean(), "after_step_nT_m": err[stepped].mean(),
           "ramp_nT_m": err[ramp].mean(), "lag_s": float("nan"), "still_noise_nT": float("nan"),
           "ramp_error_nT": float("nan")}
    if "drift_b21_x" in cols:
        b21 = np.stack([cols["drift_b21_" + a] for a in "xyz"], axis=1)
        b31 = np.stack([cols["drift_b31_" + a] for a in "xyz"], axis=1)
        reached = (t >= STEP_S) & (b21 @ STEP_NT / (STEP_NT @ STEP_NT) >= 0.9)
        out["lag_s"] = float(t[reached][0] - STEP_S) if reached.any() else float("inf")
        out["still_noise_nT"] = float(np.sqrt((np.linalg.norm(b21[still], axis=1) ** 2).mean()))
        out["ramp_error_nT"] = float(np.linalg.norm(b31[-1] - RAMP_NT_PER_S * (t[-1] - RAMP_S)))
    return out, err


def trailing_mean(x, n):
    """The mean of each row and the n - 1 before it (fewer at the start): causal, as the
    compensation itself, so that a jump shows where it happens."""
    c = np.concatenate(([0.0], np.cumsum(x)))
    i = np.arange(1, len(x) + 1)
    lo = np.maximum(0, i - n)
    return (c[i] - c[lo]) / (i - lo)


def write_atomically(path, write):
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name, suffix=path.suffix)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def fmt(v, digits=2):
    if np.isnan(v):
        return "–"
    if np.isinf(v):
        return "never"
    return f"{v:.{digits}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gradcomp", required=True)
    ap.add_argument("--experiment", default="experiments/online.toml")
    ap.add_argument("--out", default="results/online")
    ap.add_argument("--rows", type=int, default=3000)
    a = ap.parse_args()
    gradcomp = os.path.abspath(a.gradcomp)
    experiment = os.path.abspath(a.experiment)
    if not os.path.isfile(experiment):
        sys.stderr.write(f"online_study: {a.experiment}: no such file\n")
        return 2
    if a.rows <= CALIBRATION_ROWS + 10 * int(RAMP_S):
        sys.stderr.write(f"online_study: --rows {a.rows}: expected more than {CALIBRATION_ROWS + 10 * int(RAMP_S)} "
                         "(the ramp starts at 200 s, 10 rows/s)\n")
        return 2
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    results, drift_columns = {}, {}
    with tempfile.TemporaryDirectory() as work:
        run(gradcomp, ["simulate", experiment, "--samples", str(a.rows), "--out", "rec.csv"], work)
        rec = read_csv(Path(work) / "rec.csv")
        gref, t = tensor(rec, "gref_"), rec["t"]
        for mode in ("reference", "constraint"):
            common = ["calibrate", "rec.csv", "--array", experiment, "--mode", mode, "--estimator", "lls",
                      "--sigma", str(SIGMA_NT)]
            run(gradcomp, common + ["--samples", str(CALIBRATION_ROWS), "--out", "prior.json"], work)
            run(gradcomp, common + ["--samples", str(a.rows), "--out", "batch.json"], work)
            for method, label, options, coeffs in METHODS:
                run(gradcomp, ["compensate", "rec.csv", "--coeffs", coeffs + ".json", "--out", "c.csv", *options],
                    work)
                cols = read_csv(Path(work) / "c.csv")
                results[(mode, label)] = score(method, cols, gref, t)
                if mode == "reference" and "drift_b21_x" in cols:
                    drift_columns[label] = {"b21_x": cols["drift_b21_x"], "b31_x": cols["drift_b31_x"]}

    columns = ["mode", "estimator", "still_nT_m", "after_step_nT_m", "ramp_nT_m", "lag_s", "still_noise_nT",
               "ramp_error_nT"]

    def write_summary(tmp):
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(columns)
            for (mode, _), (row, _) in results.items():
                w.writerow([mode, row["estimator"]] + [f"{row[c]:.6g}" for c in columns[2:]])

    write_atomically(out / "summary.csv", write_summary)

    lines = [
        "## online — a hard iron that moves, followed row by row",
        "",
        f"`scripts/online_study.py` on `experiments/online.toml`: {a.rows} rows at 10 rows/s, noise {SIGMA_NT} nT; "
        "sensor 2's permanent field steps by (40, −30, 20) nT at 120 s, sensor 3's drifts by (0.2, −0.1, 0.1) nT/s "
        f"from 200 s. Every method starts from lls on the first {CALIBRATION_ROWS} rows (covariance at σ = "
        f"{SIGMA_NT} nT) but the batch, which fits all rows at once. Columns: mean ‖Ĝ − G_ref‖₂ (nT/m) while "
        "nothing moves (30–120 s), after the step (120–200 s) and during the ramp (from 200 s); the lag until "
        "b21's drift first reaches 90 % of the step; the RMS of b21's drift while nothing moves (its noise); "
        "the error of b31's drift against the ramp at the end.",
        "",
    ]
    for mode in ("reference", "constraint"):
        lines += [f"### {mode} mode", "",
                  "| method | still (nT/m) | after step (nT/m) | ramp (nT/m) | lag (s) | b21 noise (nT) | "
                  "b31 error at end (nT) |",
                  "|---|---:|---:|---:|---:|---:|---:|"]
        for _, label, _, _ in METHODS:
            row, _ = results[(mode, label)]
            lines.append(f"| {label} | {fmt(row['still_nT_m'])} | {fmt(row['after_step_nT_m'])} | "
                         f"{fmt(row['ramp_nT_m'])} | {fmt(row['lag_s'], 1)} | {fmt(row['still_noise_nT'])} | "
                         f"{fmt(row['ramp_error_nT'])} |")
        lines.append("")
    write_atomically(out / "table.md", lambda tmp: Path(tmp).write_text("\n".join(lines)))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    fig, axes = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, constrained_layout=True)
    window = 20  # rows: a 2 s running mean
    for label, (colour, style) in SHOWN.items():
        _, err = results[("reference", label)]
        axes[0].plot(t, trailing_mean(err, window), color=colour, linestyle=style, linewidth=1.4, label=label)
    axes[0].set_yscale("log")
    axes[0].set_yticks([1, 2, 5, 10, 20, 50, 100])
    axes[0].yaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    axes[0].yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    axes[0].set_ylabel("‖Ĝ − G_ref‖₂ (nT/m)")
    axes[0].set_title("Reference mode: compensation error over the survey (mean of the last 2 s)", fontsize=11)
    for x, what in ((CALIBRATION_ROWS / 10.0, "calibration ends"), (STEP_S, "step"), (RAMP_S, "ramp starts")):
        for ax in axes:
            ax.axvline(x, color="#BBBBBB", linewidth=0.8, zorder=0)
        axes[0].annotate(what, (x, 0.0), xycoords=("data", "axes fraction"), xytext=(3, 4),
                         textcoords="offset points", fontsize=8, color="#555555")
    axes[0].legend(loc="center left", bbox_to_anchor=(0.0, 0.6), ncol=2, fontsize=8, frameon=False)
    # The true drift of b21_x and b31_x and what each online method estimates.
    truth21 = np.where(t >= STEP_S, STEP_NT[0], 0.0)
    truth31 = RAMP_NT_PER_S[0] * np.maximum(0.0, t - RAMP_S)
    axes[1].plot(t, truth21, color="#009E73", linewidth=3, alpha=0.4, label="truth")
    axes[1].plot(t, truth31, color="#009E73", linewidth=3, alpha=0.4)
    for label, (colour, style) in SHOWN.items():
        if not label.startswith(("rls", "kalman")):
            continue
        cols = drift_columns[label]
        axes[1].plot(t, cols["b21_x"], color=colour, linestyle=style, linewidth=1.2, label=label)
        axes[1].plot(t, cols["b31_x"], color=colour, linestyle=style, linewidth=1.2)
    axes[1].annotate("b21_x: the step of sensor 2", (225, STEP_NT[0] - 3), fontsize=8, color="#555555", va="top")
    axes[1].annotate("b31_x: the ramp of sensor 3", (RAMP_S + 3, -1.5), fontsize=8, color="#555555", va="top")
    axes[1].set_xlabel("time (s)")
    axes[1].set_ylabel("drift (nT)")
    axes[1].set_title("Drift of two permanent coefficients: the online estimates and the truth", fontsize=11)
    axes[1].legend(loc="upper left", fontsize=8, frameon=False)
    for ext in ("png", "pdf"):
        write_atomically(out / f"online.{ext}", lambda tmp, e=ext: fig.savefig(tmp, format=e, dpi=200))
    print(f"wrote {out / 'table.md'}, {out / 'summary.csv'}, {out / 'online.png'}, {out / 'online.pdf'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
