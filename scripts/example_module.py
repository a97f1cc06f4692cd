#!/usr/bin/env python3
"""Compensation against the number of calibration samples, through the Python module.

Redraws the figure (docs/results.md) results/samples/comp_vs_samples.png for the lls estimator:
every trial of the committed run results/samples is recomputed in Python from its seed
(gradcomp.simulate, calibrate, compensate), its comp_percent computed here with numpy
and compared with the run's, and the medians over repetitions drawn per mode.

    PYTHONPATH=build/release/python python3 scripts/example_module.py OUT.png [--repetitions N]

Needs the built module (docs/guide.md "From Python"), numpy, pandas and matplotlib (Debian's
python3-numpy, python3-pandas, python3-matplotlib). Exit status 1 when a recomputed
trial differs from the committed one. Written as notebook cells (# %%).
"""
# %% Setup: the command line gives the figure's path and how many repetitions to redo.
import argparse
import sys
from pathlib import Path

import numpy as np

import gradcomp

ROOT = Path(__file__).resolve().parents[1]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("out", help="figure to write (.png, .pdf, .svg)")
parser.add_argument("--repetitions", type=int, default=None, help="first N repetitions only (default all)")
args = parser.parse_args()

# %% The committed run: one row per trial, estimator and mode (a pandas DataFrame).
experiment = ROOT / "experiments/samples.toml"
trials = gradcomp.read_results(ROOT / "results/samples")
trials = trials[(trials["estimator"] == "lls") & (trials["usable"] == 1)]
if args.repetitions is not None:
    trials = trials[trials["repetition"] < args.repetitions]
print(f"{len(trials)} lls trials of results/samples to recompute")


# %% The seed's Table 1 metric with numpy: 100 (1 - sum |G^ - G_ref|_2 / sum |G_m - G_ref|_2)
# over the test samples, with the spectral norm.
def comp_percent(test, comp):
    before = np.linalg.norm(comp.gm - test.gref, ord=2, axis=(1, 2))
    after = np.linalg.norm(comp.g - test.gref, ord=2, axis=(1, 2))
    return 100.0 * (1.0 - after.sum() / before.sum())


# %% One trial: the harness simulates calibration + test samples from the trial's seed,
# calibrates on the first `samples` rows and compensates the test rows after them.
test_samples = 100  # experiments/samples.toml, calibration.test_samples
recomputed = []
for row in trials.itertuples(index=False):
    n = int(row.samples)
    rec = gradcomp.simulate(experiment, samples=n + test_samples, seed=int(row.seed))
    cal = gradcomp.calibrate(rec, mode=row.mode, estimator="lls", samples=n)
    test = rec.slice(n, test_samples)
    recomputed.append(comp_percent(test, gradcomp.compensate(test, cal)))
trials = trials.assign(recomputed=recomputed)
worst = float(np.max(np.abs(trials["recomputed"] - trials["comp_percent"])))
print(f"largest difference from the committed comp_percent: {worst:.3g} percentage points")

# %% The figure: medians over repetitions with the 25-75 % band, one panel per mode,
# the committed run's medians as markers on the recomputed lines.
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

modes = sorted(trials["mode"].unique())
fig, axes = plt.subplots(1, len(modes), figsize=(8, 4), sharey=True, squeeze=False)
for ax, mode in zip(axes[0], modes):
    by_n = trials[trials["mode"] == mode].groupby("samples")
    n = np.array(sorted(by_n.groups))
    q = by_n["recomputed"].quantile([0.25, 0.5, 0.75]).unstack()
    ax.plot(n, q[0.5], "-", color="C0", label="lls, recomputed through the module")
    ax.fill_between(n, q[0.25], q[0.75], color="C0", alpha=0.2, lw=0)
    ax.plot(n, by_n["comp_percent"].median(), "o", color="k", ms=4, label="lls, results/samples")
    ax.set_xscale("log")
    ax.set_title(f"{mode} mode")
    ax.set_xlabel("calibration samples")
    ax.grid(alpha=0.3)
axes[0][0].set_ylabel("compensation (%)")
axes[0][-1].legend(loc="lower right", fontsize=8)
fig.tight_layout()
fig.savefig(args.out, dpi=150)
print(f"wrote {args.out}")

# %% The module and the harness must agree (the same C++ library, the same seeds).
sys.exit(0 if worst <= 1e-9 else 1)
