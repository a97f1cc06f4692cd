"""Shared fixtures of the Python module's tests (tests/python/).

Environment (set by ctest, python/CMakeLists.txt): PYTHONPATH (build/<preset>/python),
GRADCOMP_EXE (the gradcomp binary), GRADCOMP_SOURCE_DIR, GRADCOMP_BUILD_DIR.
Run by hand: PYTHONPATH=build/release/python python3 -m pytest tests/python
"""
import os
import subprocess
from pathlib import Path

import pytest

SOURCE = Path(os.environ.get("GRADCOMP_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BUILD = Path(os.environ.get("GRADCOMP_BUILD_DIR", SOURCE / "build/release"))
EXE = os.environ.get("GRADCOMP_EXE", str(BUILD / "experiments/gradcomp"))

# A tiny experiment: the lv2013 vehicle and array, 1 nT noise, 20 + 30 samples.
TINY = """
name = "tiny"
seed = 7
repetitions = 3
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
sigma_nT = 1.0
[calibration]
mode = ["constraint", "reference"]
samples = 20
test_samples = 30
bounds = "none"
[estimators]
names = ["lls", "ceres"]
[sweep]
"noise.sigma_nT" = [0.0, 1.0]
"""


# An arrays study of one cube (gradcomp arrays; experiments/arrays.toml) at 0.1 nT.
CUBE_STUDY = """
name = "cube"
seed = 3
samples = 60
validation_samples = 20
noise_nT = [0.1]
[[geometry]]
layout = "cube"
[[source]]
position_m = [-2.5, 0.2, 0.3]
polarisability_m3 = 0.3
moment_Am2 = [0.6, 0.2, -0.3]
[[target]]
position_m = [0.0, 0.0, 20.0]
moment_Am2 = [20000.0, 10000.0, 50000.0]
[trajectory]
kind = "random_attitude"
[estimators]
names = ["lls"]
"""


def cli(*args, cwd, check=True):
    """Runs the gradcomp binary; returns the CompletedProcess (text)."""
    r = subprocess.run([EXE, *map(str, args)], cwd=cwd, capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"gradcomp {' '.join(map(str, args))} exited {r.returncode}:\n{r.stderr}")
    return r


def cli_error(*args, cwd):
    """The message of a command that fails with bad input (exit status 2)."""
    r = cli(*args, cwd=cwd, check=False)
    assert r.returncode == 2, (r.returncode, r.stderr)
    prefix = "gradcomp: error: "
    lines = [line for line in r.stderr.splitlines() if line.startswith(prefix)]
    assert len(lines) == 1, r.stderr
    return lines[0][len(prefix):]


@pytest.fixture
def tiny(tmp_path):
    """A directory with the tiny experiment (e.toml) and its recording (rec.csv, 50 rows)
    simulated by the command line; cwd-relative names, as a user would type them."""
    (tmp_path / "e.toml").write_text(TINY)
    cli("simulate", "e.toml", "--out", "rec.csv", cwd=tmp_path)
    old = os.getcwd()
    os.chdir(tmp_path)
    yield tmp_path
    os.chdir(old)
