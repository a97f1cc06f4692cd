"""The run report in a real browser: headless Chromium loads the page of a small run,
with no console error, every table and figure present and visible, no horizontal
overflow on a phone-sized viewport, and a screenshot taken.

Environment: GRADCOMP_EXE (the gradcomp binary), GRADCOMP_SOURCE_DIR (the source tree).
"""
import os
import subprocess
import sys
from pathlib import Path

import pytest

SOURCE = Path(os.environ.get("GRADCOMP_SOURCE_DIR", Path(__file__).resolve().parents[2]))
EXE = os.environ.get("GRADCOMP_EXE", str(SOURCE / "build/release/experiments/gradcomp"))
sys.path.insert(0, str(SOURCE / "scripts"))
import browser_check  # noqa: E402

EXPERIMENT = """
name = "browser <b>check</b>"
seed = 11
repetitions = 2
[array]
layout = "trirectangular"
baseline_m = 1.0
[vehicle]
preset = "lv2013"
[[target]]
position_m = [0.0, 0.0, 30.0]
moment_Am2 = [20000.0, 10000.0, 50000.0]
[trajectory]
kind = "random_attitude"
spread_m = 4.0
[noise]
sigma_nT = 0.5
[calibration]
mode = ["constraint", "reference"]
samples = 20
test_samples = 10
bounds = "none"
[estimators]
names = ["lls", "ga"]
[estimators.ga]
generations = 20
"""


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    (d / "e.toml").write_text(EXPERIMENT)
    subprocess.run([EXE, "run", "e.toml", "--out", "run", "--quiet"], cwd=d, check=True)
    subprocess.run([EXE, "report", "run", "--out", "report.html"], cwd=d, check=True, stderr=subprocess.DEVNULL)
    return d / "report.html"


def test_chromium_is_installed():
    assert browser_check.find_chromium(), "chromium is missing: scripts/install-deps.sh installs it"


def test_page_loads_and_shows_tables_and_figures(report, tmp_path):
    shot = tmp_path / "report.png"
    r = browser_check.check_page(report, screenshot=shot, width=1200, height=900)
    assert r["console_errors"] == []
    assert r["scripts"] == 0
    assert r["title"] == "gradcomp run report: browser <b>check</b>"
    # The comparison table, the per-sample table, the status table, the identifiability table.
    assert len(r["tables"]) >= 4, r["tables"]
    assert all(t["visible"] and t["w"] > 100 and t["h"] > 20 for t in r["tables"]), r["tables"]
    assert len(r["figures"]) >= 1, "no inline SVG figure"
    assert all(f["visible"] and f["w"] > 300 and f["h"] > 150 for f in r["figures"]), r["figures"]
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_phone_viewport_does_not_overflow(report):
    r = browser_check.check_page(report, width=390, height=844)
    assert r["console_errors"] == []
    # Wide tables scroll inside their own box; the page itself fits the screen.
    assert r["scroll_width"] <= r["viewport_width"] + 1, (r["scroll_width"], r["viewport_width"])
    assert all(f["w"] <= 390 for f in r["figures"])
