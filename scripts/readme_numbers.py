#!/usr/bin/python3
"""The documentation's research numbers from the committed results, and a check that they agree.

Every number the README quotes from a run is wrapped in a marker that says where it
comes from; the text between the marker and its end is what the script computes:

    <!--= RUN SELECT MODE ESTIMATOR COLUMN [FORMAT [AGG]] -->36.9 ± 1.7<!--/-->

RUN        a directory under the results root (lv2013, noise, ...)
SELECT     sweep values of the run's points, key=v1/v2,key2=v (keys as in summary.csv
           without their table prefix: sigma_nT, samples, bounds, kind, model), or *;
           a value that holds commas (terms=permanent,induced5) is written with ';'
           (terms=permanent;induced5)
MODE       a mode as trials.csv writes it (constraint, reference, scalar, integrated,
           constraint+prior, ...), several separated by /, or *
ESTIMATOR  an estimator name, several separated by /, or *
COLUMN     a summary.csv column (comp_percent_mean, efficiency_ratio_of_means, ...), a
           summary.csv column stem with AGG pm (comp_percent: mean ± std), or
           trials:COLUMN (a trials.csv column, one value per usable trial) or
           per_sample:before / per_sample:after (the first trial's per-sample norms)
FORMAT     a Python format spec (.1f, .2f, .3g, .2e; default .1f)
AGG        one (default: exactly one row must match), pm, range (min–max of the values
           as formatted, i.e. the range the table shows), min, max, median (NaN
           dropped, +inf kept, as the tables' "located" column: trials:loc_after_m)

Negative numbers are written with a minus sign (U+2212), as the README's prose does.

    scripts/readme_numbers.py --check README.md docs/*.md [--results results]   # exit 1 on a mismatch
    scripts/readme_numbers.py --write README.md docs/*.md [--results results]   # rewrite the numbers

The results root defaults to results/ in the nearest folder at or above each page.

Only the standard library (csv, sqlite3), so ctest runs it with /usr/bin/python3.
"""

import argparse
import csv
import math
import re
import sqlite3
import sys
from pathlib import Path

MARKER = re.compile(r"<!--=\s*(?P<spec>[^>]*?)\s*-->(?P<text>.*?)<!--/-->", re.S)
MINUS = "\u2212"
AGGREGATES = ("one", "pm", "range", "min", "max", "median")


class SpecError(Exception):
    pass


def load_csv(path):
    if not path.exists():
        raise SpecError(f"{path}: missing")
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def sweep_key(column):
    """summary.csv names a sweep column by its table path (noise.sigma_nT); a marker by its last part."""
    return column.rsplit(".", 1)[-1]


def parse_select(select):
    if select == "*":
        return {}
    out = {}
    for part in select.split(","):
        if "=" not in part:
            raise SpecError(f"selection {select!r}: expected key=value")
        k, v = part.split("=", 1)
        out[k] = set(v.split("/"))
    return out


def matches(row, select, mode, estimator):
    for k, values in select.items():
        cols = [c for c in row if sweep_key(c) == k]
        if not cols:
            raise SpecError(f"no sweep column {k!r} (columns: {', '.join(row)})")
        if not any(_same_value(row[c], values) for c in cols):
            return False
    if mode != "*" and row.get("mode") not in mode.split("/"):
        return False
    if estimator != "*" and row.get("estimator") not in estimator.split("/"):
        return False
    return True


def _same_value(cell, values):
    for v in values:
        if cell == v or cell.replace(",", ";") == v:
            return True
        try:
            if float(cell) == float(v):
                return True
        except ValueError:
            pass
    return False


def fmt(value, spec):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if math.isinf(value):
        return "not located" if value > 0 else MINUS + "inf"
    text = format(value, spec)
    if text.startswith("-"):
        stripped = text[1:]
        # -0.0 as formatted is 0.0
        text = stripped if float(stripped.replace("e", "E") or 0) == 0 else MINUS + stripped
    return text


def number(text):
    return float(text.replace(MINUS, "-"))


def per_sample_values(run_dir, which, mode, estimator):
    db = run_dir / "results.sqlite"
    if not db.exists():
        raise SpecError(f"{db}: missing")
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        col = {"before": "before_nT_m", "after": "after_nT_m"}.get(which)
        if not col:
            raise SpecError(f"per_sample:{which}: expected before or after")
        sql = f"SELECT {col}, mode, estimator FROM per_sample"
        rows = con.execute(sql).fetchall()
    finally:
        con.close()
    vals = [v for v, m, e in rows
            if (mode == "*" or m in mode.split("/")) and (estimator == "*" or e in estimator.split("/"))]
    return vals


def evaluate(spec, root):
    parts = spec.split()
    if len(parts) < 5 or len(parts) > 7:
        raise SpecError(f"expected RUN SELECT MODE ESTIMATOR COLUMN [FORMAT [AGG]], got {spec!r}")
    run, select, mode, estimator, column = parts[:5]
    rest = parts[5:]
    agg = rest.pop() if rest and rest[-1] in AGGREGATES else "one"
    form = rest[0] if rest else ".1f"
    if len(rest) > 1:
        raise SpecError(f"expected [FORMAT [AGG]], got {' '.join(parts[5:])!r}")
    run_dir = root / run
    if column.startswith("per_sample:"):
        values = per_sample_values(run_dir, column.split(":", 1)[1], mode, estimator)
        if select != "*":
            raise SpecError("per_sample values are of the first trial: SELECT must be *")
    elif column.startswith("trials:"):
        col = column.split(":", 1)[1]
        sel = parse_select(select)
        rows = [r for r in load_csv(run_dir / "trials.csv") if matches(r, sel, mode, estimator)]
        if rows and col not in rows[0]:
            raise SpecError(f"{run_dir}/trials.csv has no column {col!r}")
        values = [float(r[col]) for r in rows if r.get("usable", "1") == "1"]
    else:
        sel = parse_select(select)
        rows = [r for r in load_csv(run_dir / "summary.csv") if matches(r, sel, mode, estimator)]
        if agg == "pm":
            if len(rows) != 1:
                raise SpecError(f"{len(rows)} summary rows match, pm needs exactly one")
            for c in (column + "_mean", column + "_std"):
                if c not in rows[0]:
                    raise SpecError(f"{run_dir}/summary.csv has no column {c!r}")
            return f"{fmt(float(rows[0][column + '_mean']), form)} ± {fmt(float(rows[0][column + '_std']), form)}"
        if rows and column not in rows[0]:
            raise SpecError(f"{run_dir}/summary.csv has no column {column!r}")
        values = [float(r[column]) for r in rows]
    if not values:
        raise SpecError("no value matches")
    if agg == "one":
        if len(values) != 1:
            raise SpecError(f"{len(values)} values match, expected one (use AGG range, min or max)")
        return fmt(values[0], form)
    if agg in ("min", "max"):
        finite = [v for v in values if math.isfinite(v)]
        return fmt((min if agg == "min" else max)(finite) if finite else float("nan"), form)
    if agg == "median":
        v = sorted(x for x in values if not math.isnan(x))
        if not v:
            return "–"
        m = len(v) // 2
        return fmt(v[m] if len(v) % 2 or v[m - 1] == v[m] else 0.5 * (v[m - 1] + v[m]), form)
    if agg == "range":
        shown = [fmt(v, form) for v in values if math.isfinite(v)]
        if not shown:
            return "–"
        lo, hi = min(shown, key=number), max(shown, key=number)
        return lo if lo == hi else f"{lo}–{hi}"
    raise SpecError(f"unknown AGG {agg!r}")


def process(text, root):
    """(new text, [(line, spec, found, computed)] mismatches, [(line, spec, error)])."""
    mismatches, errors = [], []

    def repl(m):
        line = text.count("\n", 0, m.start()) + 1
        try:
            computed = evaluate(m.group("spec"), root)
        except (SpecError, OSError, ValueError, sqlite3.Error) as e:
            errors.append((line, m.group("spec"), str(e)))
            return m.group(0)
        if computed != m.group("text"):
            mismatches.append((line, m.group("spec"), m.group("text"), computed))
        return m.group(0)[: m.start("text") - m.start()] + computed + "<!--/-->"

    return MARKER.sub(repl, text), mismatches, errors


def results_root_of(page):
    """results/ in the nearest folder at or above the page's (docs/x.md: the repository's)."""
    for d in [page.resolve().parent, *page.resolve().parents]:
        if (d / "results").is_dir():
            return d / "results"
    return page.resolve().parent / "results"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--check", action="store_true", help="exit 1 when a number differs from the results")
    group.add_argument("--write", action="store_true", help="rewrite the numbers from the results")
    ap.add_argument("pages", type=Path, nargs="+", metavar="PAGE.md")
    ap.add_argument("--results", type=Path,
                    help="results root (default: results/ in the nearest folder at or above each page)")
    a = ap.parse_args(argv)
    status = 0
    for page in a.pages:
        status = max(status, one_page(page, a.results or results_root_of(page), a.check))
    return status


def one_page(page, root, check):
    text = page.read_text(encoding="utf-8")
    new, mismatches, errors = process(text, root)
    count = len(MARKER.findall(text))
    for line, spec, err in errors:
        print(f"{page}:{line}: <!--= {spec} -->: {err}", file=sys.stderr)
    if check:
        for line, spec, found, computed in mismatches:
            print(f"{page}:{line}: the page says {found!r}, {root} gives {computed!r} (<!--= {spec} -->)",
                  file=sys.stderr)
        if errors or mismatches:
            print(f"readme_numbers: {page}: {len(mismatches)} of {count} numbers disagree with the results, "
                  f"{len(errors)} cannot be computed; `scripts/readme_numbers.py --write {page}` rewrites them "
                  "from the results", file=sys.stderr)
            return 1
        print(f"readme_numbers: {page}: {count} numbers agree with {root}")
        return 0
    if new != text:
        page.write_text(new, encoding="utf-8")
    print(f"readme_numbers: {page}: {count} numbers, {len(mismatches)} rewritten, {len(errors)} left as they were "
          "(cannot be computed)")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
