#!/usr/bin/python3
"""Tests of scripts/plot.py (issue #7) on synthetic run directories.

Builds its run directories itself (trials.csv + results.sqlite, no gradcomp binary),
runs the script with /usr/bin/python3 and checks the files it writes and its errors.

    /usr/bin/python3 tests/scripts/test_plot.py [-v]

Environment: GRADCOMP_PLOT_SCRIPT overrides the script's path (default: ../../scripts/plot.py
from this file). Exit status 0 pass, 1 fail, 77 skipped (/usr/bin/python3 lacks matplotlib or
numpy; ctest: SKIP_RETURN_CODE 77).
"""

import csv
import math
import os
import shutil
import sqlite3
import struct
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPT = Path(os.environ.get("GRADCOMP_PLOT_SCRIPT", HERE.parent.parent / "scripts" / "plot.py"))
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
PNG_SIZE = (1600, 1000)
TIMEOUT_S = 120
SKIP = 77

BASE_COLUMNS = ["repetition", "seed", "estimator", "mode", "samples", "status", "usable", "iterations", "evaluations",
                "solve_s", "objective", "comp_percent", "before_nT_m", "after_nT_m", "after_true_nT_m", "theta_err",
                "theta_err_identifiable", "rank", "message"]
ESTIMATORS = ["lls", "ceres"]
MODES = ["constraint", "reference"]


def png_size(path):
    """(width, height) from the PNG signature and IHDR chunk."""
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise AssertionError(f"{path}: not a PNG file")
    return struct.unpack(">II", head[16:24])


def trial_row(point, sweep, rep, est, mode, samples, extra=None, status="converged"):
    """A plausible trials.csv row; the numbers only need to be finite and distinct."""
    x = 1.0 + 0.1 * rep + (0.3 if est == "ceres" else 0.0) + (0.5 if mode == "reference" else 0.0)
    row = {"point": point, **sweep, "repetition": rep, "seed": 1000 + 10 * point + rep, "estimator": est,
           "mode": mode, "samples": samples, "status": status,
           "usable": 0 if status in ("failed", "numerical_failure") else 1, "iterations": 3, "evaluations": 7,
           "solve_s": 1e-4 * x * samples, "objective": 12.5 * x, "comp_percent": 60.0 + 10.0 * x - 100.0 / samples,
           "before_nT_m": 60.0, "after_nT_m": 20.0 / x, "after_true_nT_m": 20.5 / x, "theta_err": 0.7 / x,
           "theta_err_identifiable": 0.01 / (x * math.sqrt(samples)), "rank": 16 if mode == "constraint" else 36,
           "message": 'tolerance reached, "ftol" 1e-14' if est == "ceres" else "rank(Phi) 4 x rank(Q) 4"}
    row.update(extra or {})
    return row


def write_trials(run_dir, sweep_keys, rows, drop=()):
    header = ["point"] + list(sweep_keys) + BASE_COLUMNS
    extra = [k for r in rows for k in r if k not in header]
    header += list(dict.fromkeys(extra))
    header = [h for h in header if h not in drop]
    with open(run_dir / "trials.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, header, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()})


def write_per_sample(run_dir, n=8):
    con = sqlite3.connect(run_dir / "results.sqlite")
    try:
        con.execute("PRAGMA journal_mode=WAL")  # as gradcomp run writes it
        con.execute("CREATE TABLE per_sample(mode_order INTEGER, estimator_order INTEGER, mode TEXT, "
                    "estimator TEXT, sample INTEGER, before_nT_m REAL, after_nT_m REAL, "
                    "PRIMARY KEY(mode, estimator, sample))")
        for mo, mode in enumerate(MODES):
            for eo, est in enumerate(ESTIMATORS):
                for s in range(n):
                    before = 50.0 + 5.0 * s
                    after = before * (0.6 if mode == "constraint" else 0.05) * (1.0 + 0.01 * eo)
                    con.execute("INSERT INTO per_sample VALUES(?,?,?,?,?,?,?)", (mo, eo, mode, est, s, before, after))
        con.commit()
    finally:
        con.close()


def samples_run(run_dir, drop=()):
    """calibration.samples sweep: 3 values x 2 estimators x 2 modes x 3 repetitions."""
    rows = []
    for p, n in enumerate([10, 100, 1000]):
        for rep in range(3):
            for mode in MODES:
                for est in ESTIMATORS:
                    status = "converged"
                    extra = None
                    if p == 0 and rep == 2 and est == "ceres":
                        status, extra = "failed", {"comp_percent": float("nan"), "theta_err_identifiable": float("nan")}
                    rows.append(trial_row(p, {"calibration.samples": n}, rep, est, mode, n, extra, status))
    write_trials(run_dir, ["calibration.samples"], rows, drop)
    write_per_sample(run_dir)


def noise_kind_run(run_dir):
    """noise.sigma_nT x trajectory.kind sweep, with the (future) crlb_theta and achievable_comp_percent."""
    rows = []
    p = 0
    for sigma in [0.0, 0.1, 1.0]:
        for kind in ["random_attitude", "maneuver"]:
            for rep in range(2):
                for mode in MODES:
                    for est in ESTIMATORS:
                        rows.append(trial_row(p, {"noise.sigma_nT": sigma, "trajectory.kind": kind}, rep, est, mode,
                                              50, {"crlb_theta": 0.001 * sigma + 1e-9,
                                                   "achievable_comp_percent": 90.0}))
            p += 1
    write_trials(run_dir, ["noise.sigma_nT", "trajectory.kind"], rows)
    write_per_sample(run_dir, n=4)


def no_sweep_run(run_dir):
    rows = [trial_row(0, {}, rep, est, mode, 50) for rep in range(3) for mode in MODES for est in ESTIMATORS]
    write_trials(run_dir, [], rows)
    write_per_sample(run_dir)


def run_plot(*args):
    return subprocess.run([PYTHON, str(SCRIPT), *map(str, args)], capture_output=True, text=True,
                          timeout=TIMEOUT_S, env=dict(os.environ, MPLBACKEND="Agg"))


class PlotScriptTest(unittest.TestCase):
    def setUp(self):
        self.tmp = Path(tempfile.mkdtemp(prefix="gradcomp-test-plot-"))

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def make(self, name, builder, **kw):
        d = self.tmp / name
        d.mkdir()
        builder(d, **kw)
        return d

    def assert_png(self, path):
        self.assertTrue(path.is_file(), f"{path} not written")
        self.assertGreater(path.stat().st_size, 1000, f"{path} is (nearly) empty")
        self.assertEqual(png_size(path), PNG_SIZE, f"{path}: pixel size")

    def assert_pdf(self, path):
        self.assertTrue(path.is_file(), f"{path} not written")
        self.assertGreater(path.stat().st_size, 1000, f"{path} is (nearly) empty")
        with open(path, "rb") as f:
            self.assertEqual(f.read(5), b"%PDF-", f"{path}: not a PDF")

    def assert_ok(self, res):
        self.assertEqual(res.returncode, 0, f"exit status {res.returncode}\nstdout:\n{res.stdout}\nstderr:\n{res.stderr}")
        self.assertNotIn("Traceback", res.stderr)

    def assert_no_temp_files(self, d):
        left = [p.name for p in d.iterdir() if p.name.startswith(".") or p.name.endswith(".tmp")]
        self.assertEqual(left, [], f"temporary files left in {d}")

    def test_samples_sweep_png_and_pdf(self):
        run = self.make("run", samples_run)
        out = self.tmp / "figures" / "sub"  # created by the script
        res = run_plot(run, "--out", out, "--format", "png,pdf")
        self.assert_ok(res)
        for name in ("comp_vs_samples", "time_vs_samples", "per_sample"):
            self.assert_png(out / f"{name}.png")
            self.assert_pdf(out / f"{name}.pdf")
            self.assertIn(str(out / f"{name}.png"), res.stdout, "written files are printed")
        for name in ("theta_vs_sigma", "excitation", "comp_by_estimator"):
            self.assertFalse((out / f"{name}.png").exists(), f"{name}.png drawn for a samples sweep")
        self.assertFalse(any(p.suffix in (".png", ".pdf") for p in run.iterdir()), "wrote into RUN_DIR despite --out")
        self.assert_no_temp_files(out)

    def test_noise_and_kind_sweep_with_bound_and_achievable(self):
        run = self.make("run", noise_kind_run)
        res = run_plot(run)  # defaults: --out RUN_DIR --format png
        self.assert_ok(res)
        for name in ("theta_vs_sigma", "excitation", "per_sample"):
            self.assert_png(run / f"{name}.png")
            self.assertFalse((run / f"{name}.pdf").exists(), "pdf written without --format pdf")
        for name in ("comp_vs_samples", "time_vs_samples", "comp_by_estimator"):
            self.assertFalse((run / f"{name}.png").exists(), f"{name}.png drawn for a noise/kind sweep")
        self.assertNotIn("no crlb_theta", res.stdout)
        self.assert_no_temp_files(run)

    def test_no_sweep(self):
        run = self.make("run", no_sweep_run)
        res = run_plot(run, "--format", "png")
        self.assert_ok(res)
        self.assert_png(run / "comp_by_estimator.png")
        self.assert_png(run / "per_sample.png")
        for name in ("comp_vs_samples", "time_vs_samples", "theta_vs_sigma", "excitation"):
            self.assertFalse((run / f"{name}.png").exists(), f"{name}.png drawn without a sweep")
        # Reading the WAL-mode database leaves no -wal/-shm files behind (run --quiet --plots).
        for suffix in ("-wal", "-shm"):
            self.assertFalse((run / f"results.sqlite{suffix}").exists(), f"results.sqlite{suffix} left behind")

    def test_missing_column(self):
        run = self.make("run", samples_run, drop=("comp_percent",))
        res = run_plot(run)
        self.assertEqual(res.returncode, 2, res.stderr)
        self.assertIn("comp_percent", res.stderr)
        self.assertIn("trials.csv", res.stderr)
        self.assertNotIn("Traceback", res.stderr)
        self.assertEqual(len(res.stderr.strip().splitlines()), 1, f"one-line message expected:\n{res.stderr}")
        self.assertFalse(any(p.suffix == ".png" for p in run.iterdir()), "figures written from a bad trials.csv")

    def test_missing_run_dir_and_trials(self):
        res = run_plot(self.tmp / "does-not-exist")
        self.assertEqual(res.returncode, 2, res.stderr)
        self.assertIn("does-not-exist", res.stderr)
        self.assertNotIn("Traceback", res.stderr)
        empty = self.tmp / "empty"
        empty.mkdir()
        res = run_plot(empty)
        self.assertEqual(res.returncode, 2, res.stderr)
        self.assertIn("trials.csv", res.stderr)
        self.assertNotIn("Traceback", res.stderr)


def main():
    if not SCRIPT.is_file():
        print(f"test_plot: FAIL: {SCRIPT} not found")
        return 1
    probe = subprocess.run([PYTHON, "-c", "import matplotlib, numpy"], capture_output=True, text=True)
    if probe.returncode != 0:
        print(f"test_plot: SKIPPED: {PYTHON} lacks matplotlib/numpy (apt install python3-matplotlib python3-numpy)")
        return SKIP
    verbosity = 2 if "-v" in sys.argv[1:] else 1
    result = unittest.TextTestRunner(stream=sys.stdout, verbosity=verbosity).run(
        unittest.defaultTestLoader.loadTestsFromTestCase(PlotScriptTest))
    ok = result.wasSuccessful()
    print(f"test_plot: {'PASS' if ok else 'FAIL'} ({result.testsRun} tests, {len(result.failures)} failures, "
          f"{len(result.errors)} errors)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
