"""A recording read from a pipe (standard input as /dev/stdin, or a process
substitution): every command reads it once, whole, with nothing taken by a look at its
format, and gives what it gives from the file itself."""
import json
import subprocess

import numpy as np
import pytest

from conftest import EXE


def run(args, stdin_path=None):
    """gradcomp with args, standard input a pipe fed with the file (or nothing)."""
    data = open(stdin_path, "rb").read() if stdin_path else None
    r = subprocess.run([EXE, *args], input=data, capture_output=True, timeout=60)
    assert r.returncode == 0, (args, r.returncode, r.stderr.decode())
    return r.stdout.decode()


def data_lines(path):
    """A CSV's lines without its comments (which name the input)."""
    return [line for line in open(path) if not line.startswith("#")]


def numbers(x):
    """The numbers of a JSON value, flattened in order."""
    if isinstance(x, dict):
        return [v for k in sorted(x) for v in numbers(x[k])]
    if isinstance(x, list):
        return [v for item in x for v in numbers(item)]
    return [x] if isinstance(x, (int, float)) and not isinstance(x, bool) else []


def same_calibration(a_path, b_path):
    """The same coefficients to the bit (the same sums); the uncertainty, which a file
    streamed takes from the sums and a recording read whole from its rows, to rounding."""
    a, b = json.load(open(a_path)), json.load(open(b_path))
    for key in ("k", "b", "objective", "rank", "samples"):
        assert a[key] == b[key], key
    ua, ub = np.array(numbers(a["uncertainty"])), np.array(numbers(b["uncertainty"]))
    assert ua.shape == ub.shape and ua.size > 0
    assert np.allclose(ua, ub, rtol=1e-9, atol=1e-12 * np.max(np.abs(ub)))


@pytest.mark.parametrize("mode", ["constraint", "reference"])
def test_calibrate_from_a_pipe_is_calibrate_from_the_file(tiny, mode):
    common = ["--array", "e.toml", "--mode", mode, "--estimator", "lls"]
    run(["calibrate", "rec.csv", *common, "--out", "file.json"])
    run(["calibrate", "/dev/stdin", *common, "--out", "pipe.json"], stdin_path="rec.csv")
    same_calibration("pipe.json", "file.json")


def test_compensate_analyze_and_locate_from_a_pipe(tiny):
    run(["calibrate", "rec.csv", "--array", "e.toml", "--mode", "reference", "--estimator", "lls", "--out", "c.json"])
    run(["compensate", "rec.csv", "--coeffs", "c.json", "--out", "file.csv"])
    run(["compensate", "/dev/stdin", "--coeffs", "c.json", "--out", "pipe.csv"], stdin_path="rec.csv")
    assert open("pipe.csv").read() == open("file.csv").read()
    # analyze and locate read a streamed file twice; a pipe they read whole, once.
    from_file = run(["analyze", "rec.csv", "--array", "e.toml", "--mode", "reference"])
    from_pipe = run(["analyze", "/dev/stdin", "--array", "e.toml", "--mode", "reference"], stdin_path="rec.csv")
    assert from_pipe.replace("/dev/stdin", "rec.csv") == from_file
    run(["locate", "rec.csv", "--array", "e.toml", "--out", "file_loc.csv"])
    run(["locate", "/dev/stdin", "--array", "e.toml", "--out", "pipe_loc.csv"], stdin_path="rec.csv")
    assert data_lines("pipe_loc.csv") == data_lines("file_loc.csv")
    assert len(data_lines("pipe_loc.csv")) == 51  # the header and the 50 rows


def test_import_from_a_pipe_needs_its_format_named(tiny):
    r = subprocess.run([EXE, "import", "/dev/stdin", "--out", "x.csv"], input=open("rec.csv", "rb").read(),
                       capture_output=True, timeout=60)
    assert r.returncode == 2
    assert "not a regular file" in r.stderr.decode() and "--format csv" in r.stderr.decode()
    run(["import", "/dev/stdin", "--format", "csv", "--out", "x.csv"], stdin_path="rec.csv")
    run(["import", "rec.csv", "--out", "y.csv"])
    assert data_lines("x.csv") == data_lines("y.csv")
