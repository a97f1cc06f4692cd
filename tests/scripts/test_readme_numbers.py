#!/usr/bin/python3
"""Tests of scripts/readme_numbers.py on a hand-made results directory.

    /usr/bin/python3 tests/scripts/test_readme_numbers.py [-v]

Environment: GRADCOMP_README_NUMBERS overrides the script's path.
"""

import csv
import os
import sqlite3
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPT = Path(os.environ.get("GRADCOMP_README_NUMBERS", HERE.parent.parent / "scripts" / "readme_numbers.py"))
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable


def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


class ReadmeNumbers(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.root = Path(self.tmp.name)
        run = self.root / "results" / "noise"
        run.mkdir(parents=True)
        summary = []
        for point, sigma in enumerate(["0.1", "1", "3"]):
            for mode, comp in (("constraint", 36.94 - point), ("reference", 99.4 - 10 * point)):
                summary.append({"point": point, "noise.sigma_nT": sigma, "estimator": "lls", "mode": mode,
                                "comp_percent_mean": comp, "comp_percent_std": 1.75,
                                "efficiency_ratio_of_means": 0.9 + 0.1 * point})
        write_csv(run / "summary.csv", summary)
        write_csv(run / "trials.csv", [
            {"point": 0, "noise.sigma_nT": "0.1", "estimator": "lls", "mode": "reference", "usable": u,
             "comp_percent": c} for u, c in (("1", 50.0), ("1", -698.04), ("0", "nan"))])
        con = sqlite3.connect(run / "results.sqlite")
        con.execute("CREATE TABLE per_sample(mode_order INTEGER, estimator_order INTEGER, mode TEXT, "
                    "estimator TEXT, sample INTEGER, before_nT_m REAL, after_nT_m REAL)")
        for s, (b, a) in enumerate([(86.25, 63.35), (51.31, 36.2)]):
            con.execute("INSERT INTO per_sample VALUES(0, 0, 'constraint', 'lls', ?, ?, ?)", (s, b, a))
        con.commit()
        con.close()
        self.readme = self.root / "README.md"

    def tearDown(self):
        self.tmp.cleanup()

    def run_script(self, mode, text):
        self.readme.write_text(text, encoding="utf-8")
        return subprocess.run([PYTHON, str(SCRIPT), mode, str(self.readme)], capture_output=True, text=True,
                              timeout=60)

    def test_true_numbers_pass(self):
        text = ("lls <!--= noise sigma_nT=1 constraint lls comp_percent pm -->35.9 ± 1.8<!--/--> %, "
                "efficiency <!--= noise * reference lls efficiency_ratio_of_means .2f range -->0.90–1.10<!--/-->, "
                "constraint <!--= noise sigma_nT=0.1/1 constraint lls comp_percent_mean .1f range -->35.9–36.9<!--/-->, "
                "worst trial <!--= noise sigma_nT=0.1 reference lls trials:comp_percent .0f min -->\u2212698<!--/--> %, "
                "after <!--= noise * constraint lls per_sample:after .0f range -->36–63<!--/--> nT/m\n")
        res = self.run_script("--check", text)
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertIn("5 numbers agree", res.stdout)

    def test_a_wrong_number_fails_and_write_fixes_it(self):
        text = "intro\nreference lls <!--= noise sigma_nT=3 reference lls comp_percent_mean -->81.7<!--/--> %\n"
        res = self.run_script("--check", text)
        self.assertEqual(res.returncode, 1)
        self.assertIn("README.md:2:", res.stderr)
        self.assertIn("'81.7'", res.stderr)
        self.assertIn("'79.4'", res.stderr)
        res = self.run_script("--write", text)
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertIn("<!--= noise sigma_nT=3 reference lls comp_percent_mean -->79.4<!--/--> %",
                      self.readme.read_text(encoding="utf-8"))
        res = subprocess.run([PYTHON, str(SCRIPT), "--check", str(self.readme)], capture_output=True, text=True)
        self.assertEqual(res.returncode, 0, res.stderr)

    def test_what_cannot_be_computed_fails(self):
        for spec, why in (("noise * reference lls no_such_column", "no column"),
                          ("noise * reference lls comp_percent_mean", "3 values match"),
                          ("nowhere * reference lls comp_percent_mean", "missing"),
                          ("noise kind=survey reference lls comp_percent_mean", "no sweep column")):
            res = self.run_script("--check", f"x <!--= {spec} -->1<!--/-->\n")
            self.assertEqual(res.returncode, 1, spec)
            self.assertIn(why, res.stderr, spec)


if __name__ == "__main__":
    unittest.main()
