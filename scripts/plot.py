#!/usr/bin/python3
"""Draw the figures of a gradcomp run directory (issue #7).

    scripts/plot.py RUN_DIR [--out DIR] [--format png,pdf]

Reads RUN_DIR/trials.csv (and RUN_DIR/results.sqlite for the per-sample table)
and draws what fits the run's sweep:

  comp_vs_samples   comp_percent against calibration samples      (sweep key calibration.samples)
  time_vs_samples   solve time against calibration samples, log-log (sweep key calibration.samples)
  theta_vs_sigma    identifiable theta error against noise sigma  (sweep key noise.sigma_nT),
                    with the Cramer-Rao bound when trials.csv has a crlb_theta column
  excitation        rank and compensation per trajectory kind     (sweep key trajectory.kind),
                    with achievable compensation when trials.csv has achievable_comp_percent
  loc_vs_distance   target localisation error against target distance (sweep key
                    localisation.target_distance_m): uncompensated, after each
                    calibration, and the Cramer-Rao bound of the position; one row of
                    panels per value of the other sweep keys (e.g. noise), one column per mode
  per_sample        the seed's Table 1: per-sample before/after norms (results.sqlite, per_sample)
  comp_by_estimator comp_percent per estimator and mode (runs without one of the sweeps above)
  f_by_estimator    a model of a scalar magnetometer (tolles-lawson; trials with f_after_nT): std of
                    the residual after compensation per estimator and sweep point, unfiltered and in
                    the pass band, the std before as a dashed line (instead of comp_by_estimator)

Files are NAME.png (1600 x 1000 px: 8 x 5 in at 200 dpi) and/or NAME.pdf (vector), each
written to a temporary name and renamed into place; the paths written are printed.
Lines are medians over repetitions, shaded bands / error bars the 25-75 % quantiles.
Compensation axes are cut at -100 % when an estimator does far worse than no compensation;
the off-scale medians are marked and printed at the cut.
Accuracy figures use only the usable trials (trials.csv column usable = 1: gradcomp's one
definition, the same trials the table averages); solve time uses all trials.

Needs only Debian's python3-matplotlib and python3-numpy: run it with /usr/bin/python3
(or through its shebang). Exit status: 0 success, 2 bad input (missing run directory,
trials.csv, or a required column), 1 internal failure.
"""

import argparse
import csv
import math
import os
import sqlite3
import sys
import tempfile
from pathlib import Path

PROG = "plot.py"

# Fixed figure geometry: 8 x 5 in at 200 dpi = 1600 x 1000 px, never cropped
# (no bbox_inches="tight"), so the pixel size is deterministic.
FIG_SIZE_IN = (8.0, 5.0)
PNG_DPI = 200

SAMPLES_KEY = "calibration.samples"
SIGMA_KEY = "noise.sigma_nT"
KIND_KEY = "trajectory.kind"
DIST_KEY = "localisation.target_distance_m"
# Columns of trials.csv this script reads (beyond the sweep columns).
REQUIRED = ("point", "repetition", "estimator", "mode", "status", "usable", "solve_s", "comp_percent",
            "theta_err_identifiable", "rank")
FORMATS = ("png", "pdf", "svg")
MODE_ORDER = ("constraint", "reference")
MODE_STYLE = {"constraint": "-", "reference": "--"}
BAND_TEXT = "line: median over repetitions; band: 25\u201375 % quantiles"
BAR_TEXT = "bar: median over repetitions; error bar: 25\u201375 % quantiles"
# comp_percent: 100 (1 - sum |G^ - Gref|_2 / sum |G_m - Gref|_2), the spectral norm per
# test sample, summed (the seed's Table 1 metric; comp_frobenius_percent uses |.|_F).
COMP_LABEL = "compensation (%, \u2016\u00b7\u2016\u2082 per sample)"
# Compensation axes are cut here when an estimator is far worse than no compensation
# (comp_percent = -100 %: the residual is twice the uncompensated one); off-scale medians
# are marked and printed at the cut.
COMP_FLOOR = -100.0
CAPTION_WIDTH = 135  # characters of 7.5 pt text across an 8 in figure
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "h", "<", ">")


class InputError(Exception):
    """Bad input: reported on one line, exit status 2."""


# ---------------------------------------------------------------------------- input


def parse_float(s):
    s = (s or "").strip()
    if not s:
        return math.nan
    try:
        return float(s)  # accepts nan, inf
    except ValueError:
        return math.nan


def clean_value(s):
    """A sweep value as written in trials.csv, without TOML quotes."""
    s = (s or "").strip()
    if len(s) >= 2 and s[0] == s[-1] and s[0] in "\"'":
        s = s[1:-1]
    return s


class Run:
    def __init__(self, run_dir):
        self.dir = Path(run_dir)
        self.trials_path = self.dir / "trials.csv"
        self.db_path = self.dir / "results.sqlite"
        self.header = []
        self.sweep_keys = []
        self.rows = []

    def load(self):
        if not self.dir.exists():
            raise InputError(f"{self.dir}: run directory does not exist")
        if not self.dir.is_dir():
            raise InputError(f"{self.dir}: not a directory (expected a run directory)")
        if not self.trials_path.is_file():
            raise InputError(f"{self.trials_path}: missing (expected the run's trials.csv)")
        try:
            with open(self.trials_path, newline="", encoding="utf-8") as f:
                reader = csv.reader(f)
                self.header = next(reader, None)
                if not self.header:
                    raise InputError(f"{self.trials_path}: empty file (expected a header row)")
                self.header = [h.strip() for h in self.header]
                missing = [c for c in REQUIRED if c not in self.header]
                if missing:
                    names = ", ".join(f"'{c}'" for c in missing)
                    raise InputError(f"{self.trials_path}: missing required column{'s' if len(missing) > 1 else ''} "
                                     f"{names}")
                # Sweep keys: the columns between 'point' and 'repetition'.
                i0, i1 = self.header.index("point"), self.header.index("repetition")
                self.sweep_keys = self.header[i0 + 1:i1] if i1 > i0 else []
                for lineno, rec in enumerate(reader, start=2):
                    if not rec or all(not x.strip() for x in rec):
                        continue
                    if len(rec) < len(self.header):
                        rec = rec + [""] * (len(self.header) - len(rec))
                    self.rows.append(dict(zip(self.header, rec)))
        except UnicodeDecodeError as e:
            raise InputError(f"{self.trials_path}: not UTF-8 text ({e.reason})") from None
        except csv.Error as e:
            raise InputError(f"{self.trials_path}: malformed CSV ({e})") from None
        except OSError as e:
            raise InputError(f"{self.trials_path}: cannot read ({e.strerror})") from None
        for r in self.rows:
            r["ok"] = r["usable"].strip() == "1"  # written by gradcomp, never re-derived here
            r["estimator"] = r["estimator"].strip()
            r["mode"] = r["mode"].strip()

    def has(self, col):
        return col in self.header

    def scalar(self):
        """A run of a model of a scalar magnetometer: f_before_nT finite in its usable rows."""
        return self.has("f_before_nT") and any(r["ok"] and math.isfinite(parse_float(r["f_before_nT"]))
                                              for r in self.rows)

    def estimators(self):
        out = []
        for r in self.rows:
            if r["estimator"] not in out:
                out.append(r["estimator"])
        return out

    def modes(self):
        present = {r["mode"] for r in self.rows}
        first = [m for m in MODE_ORDER if m in present]
        rest = []
        for r in self.rows:
            if r["mode"] in present and r["mode"] not in first and r["mode"] not in rest:
                rest.append(r["mode"])
        return first + rest

    def per_sample(self):
        """Rows of results.sqlite per_sample, ordered as the table report does; [] when absent."""
        if not self.db_path.is_file():
            return [], f"{self.db_path}: not found, no per-sample figure"
        try:
            # immutable: a finished run's database, read without the -wal/-shm files a
            # read-only connection to a WAL database would create and cannot remove.
            uri = self.db_path.resolve().as_uri() + "?mode=ro&immutable=1"
            con = sqlite3.connect(uri, uri=True)
            try:
                cur = con.execute(
                    "SELECT mode_order, estimator_order, mode, estimator, sample, before_nT_m, after_nT_m "
                    "FROM per_sample ORDER BY mode_order, estimator_order, sample")
                rows = cur.fetchall()
            finally:
                con.close()
        except sqlite3.Error as e:
            return [], f"{self.db_path}: cannot read table per_sample ({e}), no per-sample figure"
        out = []
        for mo, eo, mode, est, s, b, a in rows:
            out.append({"mode_order": mo, "estimator_order": eo, "mode": str(mode), "estimator": str(est),
                        "sample": int(s), "before": _num(b), "after": _num(a)})
        return out, None


def _num(v):
    if v is None:
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


# ---------------------------------------------------------------------------- helpers


def quantiles(values):
    """(q25, median, q75) of the finite values, or None."""
    import numpy as np
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    if v.size == 0:
        return None
    q = np.quantile(v, [0.25, 0.5, 0.75])
    return float(q[0]), float(q[1]), float(q[2])


def other_keys_label(run, row, skip):
    parts = [f"{k}={clean_value(row.get(k, ''))}" for k in run.sweep_keys if k != skip]
    return ", ".join(parts)


def series_by(run, xkey, rows, value_col):
    """{(estimator, mode, other-sweep label): {x: [values]}}, in estimator order."""
    out = {}
    for r in rows:
        x = parse_float(r.get(xkey, ""))
        if not math.isfinite(x):
            continue
        key = (r["estimator"], r["mode"], other_keys_label(run, r, xkey))
        out.setdefault(key, {}).setdefault(x, []).append(parse_float(r[value_col]))
    return out


def color_map(names):
    import matplotlib.pyplot as plt
    cycle = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0"])
    return {n: cycle[i % len(cycle)] for i, n in enumerate(names)}


def new_figure(nrows=1, ncols=1, **kw):
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(nrows, ncols, figsize=FIG_SIZE_IN, dpi=PNG_DPI, squeeze=False,
                             layout="constrained", **kw)
    return fig, axes


def caption(fig, *lines):
    """Caption under the axes, wrapped to the figure width."""
    import textwrap
    wrapped = [w for l in lines if l for w in textwrap.wrap(l, CAPTION_WIDTH)]
    fig.supxlabel("\n".join(wrapped), fontsize=7.5, color="0.25")


def marker_map(names):
    """(marker, size) per estimator: hollow markers of different shapes and decreasing size
    keep coinciding estimators (e.g. lls and ceres on the same least-squares problem) visible."""
    return {n: (MARKERS[i % len(MARKERS)], max(3.5, 7.5 - 1.5 * i)) for i, n in enumerate(names)}


def line_kw(color, marker):
    m, size = marker
    return dict(color=color, marker=m, ms=size, mfc="none", mew=1.2, lw=1.5)


def shared_legend(axes, **kw):
    """One legend, right of the last axes, with the union of the axes' entries."""
    handles, labels = [], []
    for ax in axes:
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in labels:
                handles.append(h)
                labels.append(l)
    if handles:
        axes[-1].legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def cut_comp_axis(ax, values):
    """Cuts a compensation axis at COMP_FLOOR when values fall below it; returns True if cut."""
    finite = [v for v in values if math.isfinite(v)]
    if not finite or min(finite) >= COMP_FLOOR:
        return False
    top = max(max(finite), 0.0)
    ax.set_ylim(COMP_FLOOR - 8.0, min(100.0, top) + 8.0)
    return True


def mark_off_scale(ax, x, y, color, fmt="{:.0f} %"):
    """A down-pointing marker at the cut for each (x, y) below COMP_FLOOR, with its value."""
    for xi, yi in zip(x, y):
        if math.isfinite(yi) and yi < COMP_FLOOR:
            ax.plot([xi], [COMP_FLOOR], marker="v", ms=6, color=color, ls="none", clip_on=False, zorder=5)
            ax.annotate(fmt.format(yi).replace("-", "\u2212"), (xi, COMP_FLOOR), xytext=(0, 5), textcoords="offset points",
                        ha="center", va="bottom", fontsize=6.5, color=color, rotation=90,
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))


CUT_TEXT = (f"axis cut at \u2212{-COMP_FLOOR:.0f} % (residual twice the uncompensated one); "
            "\u25bc: off-scale median, value printed")


def legend_outside(ax, **kw):
    """Legend to the right of the axes (constrained layout makes room for it)."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def empty_panel(ax, text):
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=9, color="0.4")


def label_of(est, mode, other, with_mode):
    s = est
    if with_mode:
        s += f" ({mode})"
    if other:
        s += f" [{other}]"
    return s


# ---------------------------------------------------------------------------- figures

OK_TEXT = "usable trials"


def series_keys(run, series):
    """(estimator, other-sweep label) pairs in estimator order."""
    ests = run.estimators()
    return sorted({(e, o) for (e, _, o) in series}, key=lambda t: (ests.index(t[0]), t[1]))


def plot_series(ax, data, label, positive=False, **kw):
    """Median line and 25-75 % band of {x: [values]}; returns (x, median) lists or None."""
    import numpy as np
    pts = []
    for x, vals in sorted(data.items()):
        if positive and x <= 0:
            continue
        q = quantiles([v for v in vals if v > 0] if positive else vals)
        if q is not None:
            pts.append((x, q))
    if not pts:
        return None
    x = np.array([p[0] for p in pts])
    lo, med, hi = (np.array([p[1][i] for p in pts]) for i in range(3))
    ax.plot(x, med, label=label, **kw)
    ax.fill_between(x, lo, hi, color=kw.get("color"), alpha=0.18, lw=0)
    return list(x), list(med), list(lo)


def fig_comp_vs_samples(run):
    modes = run.modes()
    fig, axes = new_figure(1, max(1, len(modes)), sharey=True)
    series = series_by(run, SAMPLES_KEY, [r for r in run.rows if r["ok"]], "comp_percent")
    keys = series_keys(run, series)
    colors, markers = color_map(keys), marker_map(run.estimators())
    xs_all = sorted({x for d in series.values() for x in d})
    drawn_lines = []
    for ax, mode in zip(axes[0], modes or ["(none)"]):
        drawn = 0
        for (est, other) in keys:
            data = series.get((est, mode, other))
            if not data:
                continue
            res = plot_series(ax, data, label_of(est, mode, other, False),
                              **line_kw(colors[(est, other)], markers[est]))
            if res:
                drawn_lines.append((ax, res, colors[(est, other)]))
                drawn += 1
        if not drawn:
            empty_panel(ax, "no converged trials")
        ax.set_title(f"{mode} mode")
        ax.set_xlabel("calibration samples")
        if xs_all and min(xs_all) > 0 and max(xs_all) / min(xs_all) >= 10:
            ax.set_xscale("log")
        ax.axhline(0, color="0.3", lw=0.6)
        ax.grid(True, which="major", alpha=0.35)
        ax.grid(True, which="minor", alpha=0.12)
    axes[0][0].set_ylabel(COMP_LABEL)
    shared_legend(list(axes[0]), fontsize=8, title="estimator", title_fontsize=8)
    cut = cut_comp_axis(axes[0][0], [v for _, (x, med, lo), _ in drawn_lines for v in med + lo])
    if cut:
        for ax, (x, med, _), c in drawn_lines:
            mark_off_scale(ax, x, med, c)
    caption(fig, f"{BAND_TEXT}; {OK_TEXT}", CUT_TEXT if cut else "")
    return fig


def fig_time_vs_samples(run):
    fig, axes = new_figure()
    ax = axes[0][0]
    series = series_by(run, SAMPLES_KEY, run.rows, "solve_s")  # solve time counts for all trials
    keys = series_keys(run, series)
    colors, markers = color_map(keys), marker_map(run.estimators())
    modes = run.modes()
    with_mode = len(modes) > 1
    drawn = 0
    for (est, other) in keys:
        for mode in modes:
            data = series.get((est, mode, other))
            if not data:
                continue
            kw = line_kw(colors[(est, other)], markers[est])
            kw["ls"] = MODE_STYLE.get(mode, ":")
            if plot_series(ax, data, label_of(est, mode, other, with_mode), positive=True, **kw):
                drawn += 1
    if drawn:
        ax.set_xscale("log")
        ax.set_yscale("log")
        legend_outside(ax, fontsize=8)
    else:
        empty_panel(ax, "no positive solve times")
    ax.set_xlabel("calibration samples")
    ax.set_ylabel("solve time (s)")
    ax.set_title("solve time")
    ax.grid(True, which="major", alpha=0.35)
    ax.grid(True, which="minor", alpha=0.12)
    styles = "; line style: solid constraint, dashed reference" if with_mode else ""
    caption(fig, f"{BAND_TEXT}; all trials, whatever their status{styles}")
    return fig


def fig_theta_vs_sigma(run):
    modes = run.modes()
    fig, axes = new_figure(1, max(1, len(modes)), sharey=True)
    series = series_by(run, SIGMA_KEY, [r for r in run.rows if r["ok"]], "theta_err_identifiable")
    keys = series_keys(run, series)
    colors, markers = color_map(keys), marker_map(run.estimators())
    has_crlb = run.has("crlb_theta")
    xs_all = sorted({x for d in series.values() for x in d})
    pos = [x for x in xs_all if x > 0]
    any_pos_y = False
    for ax, mode in zip(axes[0], modes or ["(none)"]):
        drawn = 0
        for (est, other) in keys:
            data = series.get((est, mode, other))
            if not data:
                continue
            res = plot_series(ax, data, label_of(est, mode, other, False),
                              **line_kw(colors[(est, other)], markers[est]))
            if res:
                any_pos_y = any_pos_y or any(v > 0 for v in res[1])
                drawn += 1
        if has_crlb:
            # The bound belongs to the design (trajectory, noise, mode), not to the estimator:
            # the median over the rows of each sigma.
            bound = {}
            for r in run.rows:
                x = parse_float(r.get(SIGMA_KEY, ""))
                if r["mode"] == mode and math.isfinite(x):
                    bound.setdefault(x, []).append(parse_float(r["crlb_theta"]))
            pts = [(x, quantiles(v)) for x, v in sorted(bound.items())]
            pts = [(x, q[1]) for x, q in pts if q is not None]
            if pts:
                ax.plot([p[0] for p in pts], [p[1] for p in pts], color="k", ls="--", lw=1.5,
                        label="Cram\u00e9r\u2013Rao bound")
                drawn += 1
        if not drawn:
            empty_panel(ax, "no converged trials")
        ax.set_title(f"{mode} mode")
        ax.set_xlabel("noise \u03c3 (nT, per axis per sensor)")
        if pos:
            if len(pos) < len(xs_all):
                ax.set_xscale("symlog", linthresh=min(pos), linscale=0.5)  # keeps sigma = 0 on the axis
            elif max(pos) / min(pos) >= 10:
                ax.set_xscale("log")
        ax.grid(True, which="major", alpha=0.35)
        ax.grid(True, which="minor", alpha=0.12)
    shared_legend(list(axes[0]), fontsize=8, title="estimator", title_fontsize=8)
    if any_pos_y:
        axes[0][0].set_yscale("log")
    axes[0][0].set_ylabel("relative \u03b8 error, identifiable part (1)")
    caption(fig, f"{BAND_TEXT}; \u2016\u0394\u03b8\u2016/\u2016\u03b8\u2016 on the identifiable subspace"
                 f" (k in 1e-3, b in 10 nT); {OK_TEXT}",
            "" if has_crlb else "Cram\u00e9r\u2013Rao bound not drawn: trials.csv has no crlb_theta column")
    return fig


def grouped_bars(ax, groups, bars, value, colors, hatches=None, width_total=0.8, labels=None, alphas=None):
    """Bars for each group (x position) and bar key; value(group, bar) -> (q25, med, q75) or None.
    Returns [(x, median, color)] of the drawn bars."""
    import numpy as np
    n = max(1, len(bars))
    w = width_total / n
    x0 = np.arange(len(groups))
    drawn = []
    for j, b in enumerate(bars):
        meds, errlo, errhi, xs = [], [], [], []
        for i, g in enumerate(groups):
            q = value(g, b)
            if q is None:
                continue
            lo, med, hi = q
            xs.append(x0[i] - width_total / 2 + (j + 0.5) * w)
            meds.append(med)
            errlo.append(max(0.0, med - lo))
            errhi.append(max(0.0, hi - med))
        lbl = labels[j] if labels else str(b)
        ax.bar(xs, meds, width=w * 0.92, color=colors[b], edgecolor="0.2", linewidth=0.4,
               hatch=(hatches or {}).get(b), alpha=(alphas or {}).get(b), label=lbl,
               yerr=[errlo, errhi] if any(errlo) or any(errhi) else None,
               error_kw=dict(elinewidth=0.8, capsize=2, ecolor="0.15"))
        drawn += [(x, m, colors[b]) for x, m in zip(xs, meds)]
    ax.set_xticks(x0)
    return drawn


def fig_excitation(run):
    kind_of = lambda r: clean_value(r.get(KIND_KEY, ""))
    kinds = []
    for r in run.rows:
        if kind_of(r) not in kinds:
            kinds.append(kind_of(r))
    modes = run.modes()
    ests = run.estimators()
    has_ach = run.has("achievable_comp_percent")
    ncomp = max(1, len(modes))
    fig, axes = new_figure(1, 1 + ncomp, gridspec_kw=dict(width_ratios=[0.85] + [1.0] * ncomp))
    ticks = [k.replace("_", "\n") for k in kinds]

    # Rank: a property of the data (trajectory, mode), the same for every estimator.
    ax = axes[0][0]
    grouped_bars(ax, kinds, modes,
                 lambda k, m: quantiles([parse_float(r["rank"]) for r in run.rows
                                         if kind_of(r) == k and r["mode"] == m]),
                 color_map(modes))
    ax.axhline(36, color="0.4", lw=0.8, ls=":")
    ax.text(0.02, 36.3, "36 unknowns", va="bottom", fontsize=7, color="0.4", transform=ax.get_yaxis_transform())
    ax.set_ylim(0, 46)
    ax.set_yticks(range(0, 37, 4))
    ax.set_xticklabels(ticks, fontsize=7.5)
    ax.set_xlabel("trajectory kind")
    ax.set_ylabel("rank (identifiable parameters)")
    ax.set_title("rank", fontsize=9.5)
    ax.legend(fontsize=7, loc="upper center", ncol=2, title="mode", title_fontsize=7)
    ax.grid(True, axis="y", alpha=0.3)

    # Compensation per estimator (measured) and achievable when trials.csv has it.
    ecol = color_map(ests)
    ok_rows = [r for r in run.rows if r["ok"]]

    def q_of(col, k, m, e=None):
        return quantiles([parse_float(r[col]) for r in ok_rows
                          if kind_of(r) == k and r["mode"] == m and (e is None or r["estimator"] == e)])

    per_est_ach = has_ach and _achievable_depends_on_estimator(run)
    all_bars = []
    comp_axes = list(axes[0][1:])
    for ax, mode in zip(comp_axes, modes or ["(none)"]):
        alphas = None
        if has_ach and not per_est_ach:
            bars = ["__achievable__"] + ests
            colors = dict(ecol, __achievable__="0.8")
            labels = ["achievable"] + [f"{e} measured" for e in ests]
            hatches = {"__achievable__": "//"}
            val = lambda k, b, mode=mode: (q_of("achievable_comp_percent", k, mode) if b == "__achievable__"
                                           else q_of("comp_percent", k, mode, b))
        elif per_est_ach:
            bars = [(e, w) for e in ests for w in ("measured", "achievable")]
            colors = {(e, w): ecol[e] for e, w in bars}
            labels = [f"{e} {w}" for e, w in bars]
            hatches = {(e, "achievable"): "//" for e in ests}
            alphas = {(e, "achievable"): 0.45 for e in ests}
            val = lambda k, b, mode=mode: q_of("comp_percent" if b[1] == "measured" else "achievable_comp_percent",
                                               k, mode, b[0])
        else:
            bars, colors, labels, hatches = ests, ecol, ests, None
            val = lambda k, b, mode=mode: q_of("comp_percent", k, mode, b)
        all_bars.append((ax, grouped_bars(ax, kinds, bars, val, colors, hatches=hatches, labels=labels,
                                          alphas=alphas)))
        ax.set_xticklabels(ticks, fontsize=8)
        ax.set_xlabel("trajectory kind")
        ax.set_title(f"compensation, {mode}", fontsize=9.5)
        ax.axhline(0, color="0.3", lw=0.6)
        ax.grid(True, axis="y", alpha=0.3)
    for ax in comp_axes[1:]:
        ax.sharey(comp_axes[0])
        ax.tick_params(labelleft=False)
    comp_axes[0].set_ylabel(COMP_LABEL)
    legend_outside(comp_axes[-1], fontsize=7, title="estimator", title_fontsize=7)
    cut = cut_comp_axis(comp_axes[0], [m for _, bl in all_bars for _, m, _ in bl])
    if cut:
        for ax, bl in all_bars:
            mark_off_scale(ax, [x for x, _, _ in bl], [m for _, m, _ in bl], "0.15")
    caption(fig, f"{BAR_TEXT}; compensation from {OK_TEXT}", CUT_TEXT if cut else "",
            "" if has_ach else "achievable compensation not drawn: trials.csv has no achievable_comp_percent "
                               "column (measured comp_percent only)")
    return fig


def _achievable_depends_on_estimator(run):
    seen = {}
    for r in run.rows:
        v = parse_float(r["achievable_comp_percent"])
        if not math.isfinite(v):
            continue
        key = (r["point"], r["repetition"], r["mode"])
        if key in seen and abs(seen[key] - v) > 1e-9 * max(1.0, abs(v)):
            return True
        seen.setdefault(key, v)
    return False


def fig_per_sample(run, rows):
    cols = []  # (estimator, mode) in the table report's order
    before, after = {}, {}
    for r in rows:
        key = (r["estimator"], r["mode"])
        if key not in cols:
            cols.append(key)
        after.setdefault(key, {})[r["sample"]] = r["after"]
        before[r["sample"]] = r["before"]
    samples = sorted(before)
    shown = 10  # bars per sample a reader can tell apart
    left_out = cols[shown:]
    cols = cols[:shown]
    fig, axes = new_figure()
    ax = axes[0][0]
    bars = ["__before__"] + cols
    ests = []
    for e, _ in cols:
        if e not in ests:
            ests.append(e)
    ecol = color_map(ests)
    colors = {"__before__": "0.6"}
    hatches = {}
    for e, m in cols:
        colors[(e, m)] = ecol[e]
        if m == "reference":
            hatches[(e, m)] = "///"
        elif m != "constraint":
            hatches[(e, m)] = ".."
    labels = ["before"] + [f"after, {e} ({m})" for e, m in cols]

    def val(s, b):
        v = before.get(s, math.nan) if b == "__before__" else after[b].get(s, math.nan)
        return (v, v, v) if math.isfinite(v) else None

    grouped_bars(ax, samples, bars, val, colors, hatches=hatches, width_total=0.85, labels=labels)
    vals = [v for v in before.values() if math.isfinite(v) and v > 0]
    vals += [v for d in after.values() for v in d.values() if math.isfinite(v) and v > 0]
    logy = bool(vals) and max(vals) / min(vals) > 30
    if logy:
        ax.set_yscale("log")
    ax.set_xticks(range(len(samples)))
    ax.set_xticklabels([str(s + 1) for s in samples])
    ax.set_xlabel("test sample i")
    scalar = run.scalar()
    ax.set_ylabel(("|f \u2212 fref| (nT), means removed" if scalar else "\u2016G \u2212 G_ref\u2016\u2082 (nT/m)")
                  + (", log scale" if logy else ""))
    first = next((r for r in run.rows if r["point"].strip() == "0"), None)
    where = other_keys_label(run, first, None) if first else ""
    ax.set_title("per-sample compensation, first trial" + (f" ({where})" if where else ""))
    ax.grid(True, axis="y", which="both", alpha=0.3)
    legend_outside(ax, fontsize=7.5)
    if scalar:
        caption(fig, "scalar magnetometer: before = |f \u2212 fref| (without truth: |f|), after = the same "
                     "compensated, means removed, first test samples of sweep point 0, repetition 0",
                f"{len(left_out)} further estimators not drawn (see table.md)" if left_out else "")
    else:
        caption(fig, "seed Table 1 style: before = \u2016G_m \u2212 G_ref\u2016\u2082 uncompensated, "
                     "after = \u2016\u011c \u2212 G_ref\u2016\u2082 compensated, first test samples of sweep point 0, "
                     "repetition 0; hatched: reference mode",
                f"{len(left_out)} further estimator columns not drawn (see table.md)" if left_out else "")
    return fig


def fig_comp_by_estimator(run):
    modes = run.modes()
    ests = run.estimators()
    ok_rows = [r for r in run.rows if r["ok"]]
    points = []
    for r in run.rows:
        if r["point"] not in points:
            points.append(r["point"])
    fig, axes = new_figure()
    ax = axes[0][0]
    if len(points) <= 1 or not run.sweep_keys:
        val = lambda e, m: quantiles([parse_float(r["comp_percent"]) for r in ok_rows
                                      if r["estimator"] == e and r["mode"] == m])
        drawn = grouped_bars(ax, ests, modes, val, color_map(modes))
        ax.set_xticklabels(ests)
        ax.set_xlabel("estimator")
        legend_outside(ax, fontsize=8, title="mode", title_fontsize=8)
    else:
        # A sweep this script has no dedicated figure for: one group of bars per sweep point.
        first = {}
        for r in run.rows:
            first.setdefault(r["point"], r)
        bars = [(e, m) for e in ests for m in modes]
        ecol = color_map(ests)
        colors = {(e, m): ecol[e] for e, m in bars}
        hatches = {(e, m): "///" for e, m in bars if m == "reference"}
        val = lambda p, b: quantiles([parse_float(r["comp_percent"]) for r in ok_rows
                                      if r["point"] == p and r["estimator"] == b[0] and r["mode"] == b[1]])
        drawn = grouped_bars(ax, points, bars, val, colors, hatches=hatches, labels=[f"{e} ({m})" for e, m in bars])
        ax.set_xticklabels([other_keys_label(run, first[p], None).replace(", ", "\n") for p in points],
                           fontsize=7)
        ax.set_xlabel("sweep point")
        legend_outside(ax, fontsize=7.5)
    ax.axhline(0, color="0.3", lw=0.6)
    ax.set_ylabel(COMP_LABEL)
    ax.set_title("compensation per estimator and mode")
    ax.grid(True, axis="y", alpha=0.3)
    cut = cut_comp_axis(ax, [m for _, m, _ in drawn])
    if cut:
        mark_off_scale(ax, [x for x, _, _ in drawn], [m for _, m, _ in drawn], "0.15")
    caption(fig, f"{BAR_TEXT}; {OK_TEXT}", CUT_TEXT if cut else "")
    return fig


def fig_f_by_estimator(run):
    """Scalar-magnetometer models: residual std after compensation per estimator (log)."""
    ests = run.estimators()
    ok_rows = [r for r in run.rows if r["ok"]]
    points, first = [], {}
    for r in run.rows:
        if r["point"] not in points:
            points.append(r["point"])
        first.setdefault(r["point"], r)
    panels = [("f_after_nT", "f_before_nT", "unfiltered")]
    if any(math.isfinite(parse_float(r.get("f_after_band_nT", "nan"))) for r in ok_rows):
        panels.append(("f_after_band_nT", "f_before_band_nT", "in the pass band"))
    fig, axes = new_figure(nrows=len(panels), sharex=True)
    if len(ests) > 12:  # room for many rotated names
        fig.set_size_inches(max(8.0, 0.22 * len(ests) + 3.0), 7.5)
    pcol = color_map(points)
    # Sweep values by their last key component: "terms=..., sigma_nT=0.1".
    labels = [", ".join(part.split("=", 1)[0].split(".")[-1] + "=" + part.split("=", 1)[1]
                        for part in other_keys_label(run, first[p], None).split(", ") if "=" in part)
              or f"point {p}" for p in points]
    for (col, before_col, what), row in zip(panels, axes):
        ax = row[0]
        val = lambda e, p, col=col: quantiles([parse_float(r[col]) for r in ok_rows
                                               if r["point"] == p and r["estimator"] == e])
        grouped_bars(ax, ests, points, val, pcol, labels=labels)
        for p in points:
            b = quantiles([parse_float(r[before_col]) for r in ok_rows if r["point"] == p])
            if b:
                ax.axhline(b[1], color=pcol[p], ls="--", lw=1.0)
        ax.set_yscale("log")
        ax.set_ylabel(f"std after (nT), {what}")
        ax.set_xticklabels(ests, rotation=90, fontsize=6.5)
        ax.grid(True, axis="y", which="both", alpha=0.3)
    axes[0][0].set_title("scalar magnetometer: residual after compensation per estimator")
    legend_outside(axes[0][0], fontsize=7)
    caption(fig, "std of f \u2212 fref (without truth: of f) on the test rows after compensation, median over the "
                 "repetitions (bars: quartiles); dashed: before compensation")
    return fig


# ---------------------------------------------------------------------------- output


def fig_loc_vs_distance(run):
    """Median localisation error (m) against the target distance, log-log."""
    import matplotlib.ticker  # noqa: F401 -- matplotlib.ticker below
    import matplotlib
    modes = run.modes() or ["(none)"]
    others = sorted({other_keys_label(run, r, DIST_KEY) for r in run.rows},
                    key=lambda o: [parse_float(v.split("=")[-1]) for v in o.split(", ")] if o else [])
    others = others or [""]
    fig, axes = new_figure(len(others), len(modes), sharex=True, sharey=True)
    ests = run.estimators()
    colors, markers = color_map(ests), marker_map(ests)
    finite = lambda v: [x for x in v if math.isfinite(x)]
    not_located = 0
    for row_i, other in enumerate(others):
        rows = [r for r in run.rows if other_keys_label(run, r, DIST_KEY) == other]
        for col_i, mode in enumerate(modes):
            ax = axes[row_i][col_i]
            in_mode = [r for r in rows if r["mode"] == mode]
            # Uncompensated error and the bound belong to the trial, not to the estimator.
            for col, label, style in (("loc_before_m", "uncompensated", dict(color="k", lw=2.0, marker="x")),
                                      ("loc_crlb_m", "Cram\u00e9r\u2013Rao bound", dict(color="k", ls="--", lw=1.2))):
                per_x = {}
                for r in in_mode:
                    per_x.setdefault(parse_float(r.get(DIST_KEY, "")), []).append(parse_float(r.get(col, "")))
                data = {x: finite(v) for x, v in per_x.items() if math.isfinite(x) and finite(v)}
                if any(q > 0 for v in data.values() for q in v):
                    plot_series(ax, data, label, positive=True, **style)
            series = series_by(run, DIST_KEY, [r for r in in_mode if r["ok"]], "loc_after_m")
            for est in ests:
                data = series.get((est, mode, other))
                if not data:
                    continue
                not_located += sum(1 for v in data.values() for x in v if math.isinf(x))
                plot_series(ax, {x: finite(v) for x, v in data.items()}, est, positive=True,
                            **line_kw(colors[est], markers[est]))
            ax.set_xscale("log")
            ax.set_yscale("log")
            distances = sorted({x for x in (parse_float(r.get(DIST_KEY, "")) for r in run.rows) if x > 0})
            ax.set_xticks(distances, [f"{x:g}" for x in distances])
            ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
            ax.grid(True, which="major", alpha=0.35)
            ax.grid(True, which="minor", alpha=0.12)
            ax.set_title(f"{mode} mode" + (f"  [{other}]" if other else ""), fontsize=9)
            if row_i == len(others) - 1:
                ax.set_xlabel("target distance (m)")
            if col_i == 0:
                ax.set_ylabel("position error (m)")
    shared_legend([a for row in axes for a in row], fontsize=8, title="localisation", title_fontsize=8)
    caption(fig, f"{BAND_TEXT}; median error over the fit windows of each trial's test samples; "
                 f"calibrated lines: {OK_TEXT}",
            f"{not_located} trial(s) whose target was not located are left out" if not_located else "")
    return fig


def save(fig, out_dir, name, formats):
    """Writes name.<fmt> for each format via a temporary file and os.replace; returns the paths."""
    written = []
    for fmt in formats:
        final = out_dir / f"{name}.{fmt}"
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=f".{fmt}.tmp", dir=out_dir)
        try:
            with os.fdopen(fd, "wb") as f:
                kw = {"metadata": {"CreationDate": None} if fmt == "pdf"
                      else {"Date": None} if fmt == "svg" else {"Software": None}}
                fig.savefig(f, format=fmt, dpi=PNG_DPI, **kw)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
            os.replace(tmp, final)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
        if fmt == "png":
            size_in = fig.get_size_inches()
            w, h = round(size_in[0] * PNG_DPI), round(size_in[1] * PNG_DPI)
            print(f"wrote {final} ({w}x{h} px)")
        else:
            print(f"wrote {final} ({fig.get_size_inches()[0]:g}x{fig.get_size_inches()[1]:g} in, vector)")
        written.append(final)
    return written


def parse_formats(text):
    fmts = []
    for f in text.split(","):
        f = f.strip().lower()
        if not f:
            continue
        if f not in FORMATS:
            raise InputError(f"--format: unknown format '{f}' (expected a comma-separated list of png, pdf, svg)")
        if f not in fmts:
            fmts.append(f)
    if not fmts:
        raise InputError("--format: empty (expected png, pdf, svg or a comma-separated list of them)")
    return fmts


def main(argv):
    ap = argparse.ArgumentParser(prog=PROG, description="Draw the figures of a gradcomp run directory.")
    ap.add_argument("run_dir", metavar="RUN_DIR", help="a run directory (with trials.csv, results.sqlite)")
    ap.add_argument("--out", metavar="DIR", help="output directory (default: RUN_DIR)")
    ap.add_argument("--format", default="png", metavar="FMT[,FMT]", help="png, pdf, svg or a comma-separated list (default: png)")
    args = ap.parse_args(argv)
    formats = parse_formats(args.format)

    run = Run(args.run_dir)
    run.load()
    out_dir = Path(args.out) if args.out else run.dir
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"{out_dir}: cannot create output directory ({e.strerror})") from None
    if not out_dir.is_dir():
        raise InputError(f"{out_dir}: not a directory (--out)")
    if not os.access(out_dir, os.W_OK):
        raise InputError(f"{out_dir}: output directory is not writable")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"svg.hashsalt": "gradcomp", "svg.fonttype": "path", "pdf.fonttype": 42, "ps.fonttype": 42, "font.size": 9, "axes.titlesize": 10,
                         "axes.labelsize": 9, "legend.frameon": True, "savefig.dpi": PNG_DPI})

    if not run.rows:
        print(f"{run.trials_path}: no trial rows", file=sys.stderr)
    plan = []
    cols = set(run.header)
    if SAMPLES_KEY in cols:
        plan += [("comp_vs_samples", fig_comp_vs_samples), ("time_vs_samples", fig_time_vs_samples)]
    if SIGMA_KEY in cols:
        plan.append(("theta_vs_sigma", fig_theta_vs_sigma))
        if not run.has("crlb_theta"):
            print(f"note: {run.trials_path} has no crlb_theta column: theta_vs_sigma drawn without the "
                  "Cram\u00e9r\u2013Rao bound")
    if DIST_KEY in cols:
        if not run.has("loc_after_m"):
            raise InputError(f"{run.trials_path}: sweep key {DIST_KEY} but no loc_after_m column "
                             "(a run of an older gradcomp: run it again)")
        plan.append(("loc_vs_distance", fig_loc_vs_distance))
    if KIND_KEY in cols:
        plan.append(("excitation", fig_excitation))
        if not run.has("achievable_comp_percent"):
            print(f"note: {run.trials_path} has no achievable_comp_percent column: excitation shows measured "
                  "comp_percent only")
    dedicated = bool(plan)
    if not dedicated and run.rows:
        plan.append(("f_by_estimator", fig_f_by_estimator) if run.scalar() else
                    ("comp_by_estimator", fig_comp_by_estimator))
    if plan and not run.rows:
        plan = []

    written = []
    for name, fn in plan:
        fig = fn(run)
        try:
            written += save(fig, out_dir, name, formats)
        finally:
            plt.close(fig)

    ps_rows, ps_note = run.per_sample()
    if ps_note:
        print(f"note: {ps_note}")
    if ps_rows:
        fig = fig_per_sample(run, ps_rows)
        try:
            written += save(fig, out_dir, "per_sample", formats)
        finally:
            plt.close(fig)
    elif not ps_note:
        print(f"note: {run.db_path}: table per_sample has no rows, no per-sample figure")
    if not written:
        print(f"{PROG}: nothing to draw for {run.dir}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except InputError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        sys.exit(130)
    except SystemExit:
        raise
    except BaseException as e:  # noqa: BLE001 -- one line, no traceback
        print(f"{PROG}: internal error: {type(e).__name__}: {e}", file=sys.stderr)
        sys.exit(1)
