"""Bad input: gradcomp.InputError (a ValueError) with the command line's message, and
numpy arrays of the wrong shape, dtype or content refused with a message naming them."""
import numpy as np
import pytest

import gradcomp
from conftest import cli, cli_error


def test_input_error_is_a_value_error():
    assert issubclass(gradcomp.InputError, ValueError)


def message(call):
    with pytest.raises(gradcomp.InputError) as e:
        call()
    return str(e.value)


def test_bad_recording_file_message_is_the_cli_s(tiny):
    text = (tiny / "rec.csv").read_text().splitlines()
    i = next(n for n, line in enumerate(text) if not line.startswith("#")) + 3
    fields = text[i].split(",")
    fields[5] = "abc"
    text[i] = ",".join(fields)
    (tiny / "bad.csv").write_text("\n".join(text) + "\n")
    want = cli_error("calibrate", "bad.csv", "--array", "e.toml", "--mode", "constraint", "--estimator", "lls",
                     "--out", "c.json", cwd=tiny)
    assert "bad.csv" in want
    assert message(lambda: gradcomp.read_recording("bad.csv")) == want
    assert message(lambda: gradcomp.calibrate("bad.csv", array="e.toml", mode="constraint",
                                              estimator="lls")) == want


@pytest.mark.parametrize("args,kw", [
    (["--mode", "sideways", "--estimator", "lls"], dict(mode="sideways", estimator="lls")),
    (["--mode", "constraint", "--estimator", "nope"], dict(mode="constraint", estimator="nope")),
    (["--mode", "constraint", "--estimator", "lls", "--set", "bogus=1"],
     dict(mode="constraint", estimator="lls", settings={"bogus": 1})),
    (["--mode", "constraint", "--estimator", "ga", "--set", "population=many"],
     dict(mode="constraint", estimator="ga", settings={"population": "many"})),
    (["--mode", "constraint", "--estimator", "lls", "--model", "nope"],
     dict(mode="constraint", estimator="lls", model="nope")),
    (["--mode", "constraint", "--estimator", "lls", "--bounds", "tight"],
     dict(mode="constraint", estimator="lls", bounds="tight")),
])
def test_calibrate_messages_are_the_cli_s(tiny, args, kw):
    want = cli_error("calibrate", "rec.csv", "--array", "e.toml", *args, "--out", "c.json", cwd=tiny)
    assert message(lambda: gradcomp.calibrate("rec.csv", array="e.toml", **kw)) == want


def test_bad_experiment_message_is_the_cli_s(tiny):
    (tiny / "bad.toml").write_text((tiny / "e.toml").read_text().replace("spread_m = 4.0", "spread_m = -4.0"))
    want = cli_error("simulate", "bad.toml", "--out", "x.csv", cwd=tiny)
    assert "bad.toml" in want
    assert message(lambda: gradcomp.simulate("bad.toml")) == want
    (tiny / "typo.toml").write_text((tiny / "e.toml").read_text().replace("[noise]", "[noise]\nsigma = 3"))
    want = cli_error("run", "typo.toml", "--out", "r", "--quiet", cwd=tiny)
    assert message(lambda: gradcomp.run("typo.toml", out="r")) == want
    assert not (tiny / "r").exists()


def test_bad_array_file_and_coefficients_messages_are_the_cli_s(tiny):
    (tiny / "flat.toml").write_text('[array]\npositions_m = [[0,0,0],[1,0,0],[0,1,0],[1,1,0]]\n')
    want = cli_error("analyze", "rec.csv", "--array", "flat.toml", "--mode", "constraint", cwd=tiny)
    assert message(lambda: gradcomp.analyze("rec.csv", array="flat.toml", mode="constraint")) == want
    (tiny / "c.json").write_text('{"format": "gradcomp-coefficients/1"}')
    want = cli_error("compensate", "rec.csv", "--coeffs", "c.json", "--out", "o.csv", cwd=tiny)
    assert message(lambda: gradcomp.compensate("rec.csv", "c.json")) == want


def b(rows=10):
    return np.random.default_rng(1).normal(size=(rows, 4, 3)) * 1000.0


def test_b_of_the_wrong_shape_is_refused():
    m = message(lambda: gradcomp.recording(np.zeros((10, 4))))
    assert m == "b_nT: expected shape (rows, N, 3) or (rows, 3 N) for N = 1 to 16 vector sensors (nT), got shape (10, 4)"
    m = message(lambda: gradcomp.recording(np.zeros((10, 3, 4))))
    assert "got shape (10, 3, 4)" in m
    m = message(lambda: gradcomp.recording(np.zeros(12)))
    assert "got shape (12,)" in m
    m = message(lambda: gradcomp.recording(np.zeros((10, 17, 3))))
    assert "got shape (10, 17, 3)" in m
    # (rows, 12) is the CSV's column order and the same recording.
    x = b()
    assert np.array_equal(gradcomp.recording(x.reshape(10, 12)).b_nT, gradcomp.recording(x).b_nT)


def test_any_number_of_sensors_makes_a_recording():
    # One sensor, (rows, 3): b1x, b1y, b1z; the others NaN in the (rows, 4, 3) layout.
    one = np.arange(30, dtype=float).reshape(10, 3) + 40000.0
    rec = gradcomp.recording(one)
    assert rec.sensors == 1 and rec.b_nT.shape == (10, 4, 3)
    assert np.array_equal(rec.b_nT[:, 0, :], one) and np.isnan(rec.b_nT[:, 1:, :]).all()
    # Six sensors in either layout.
    six = np.arange(180, dtype=float).reshape(10, 6, 3)
    r6 = gradcomp.recording(six)
    assert r6.sensors == 6 and np.array_equal(r6.b_nT, six)
    assert np.array_equal(gradcomp.recording(six.reshape(10, 18)).b_nT, six)


@pytest.mark.parametrize("dtype", [np.float32, np.int64, np.complex128, ">f8"])
def test_b_of_the_wrong_dtype_is_refused(dtype):
    m = message(lambda: gradcomp.recording(np.zeros((10, 4, 3), dtype=dtype)))
    assert m.startswith("b_nT: expected dtype float64 in native byte order, got ") and "astype(float)" in m
    # The dtype as numpy spells it, so that a big-endian float64 is told apart.
    assert f"({np.dtype(dtype).str};" in m


def test_not_an_array_is_refused():
    m = message(lambda: gradcomp.recording([[0.0] * 12] * 5))
    assert m == "b_nT: expected a numpy array of shape (rows, N, 3) or (rows, 3 N) (nT), got list"


def test_other_columns_are_checked_too():
    x = b()
    assert message(lambda: gradcomp.recording(x, gref=np.zeros((9, 3, 3)))) == "gref: 9 rows, but b_nT has 10"
    assert "gref: expected shape (rows, 3, 3) or (rows, 9)" in message(
        lambda: gradcomp.recording(x, gref=np.zeros((10, 3))))
    assert "t_s: expected shape (rows,)" in message(lambda: gradcomp.recording(x, t_s=np.zeros((10, 1))))
    assert "positions_m: expected shape (rows, 3)" in message(
        lambda: gradcomp.recording(x, positions_m=np.zeros((4, 2))))
    y = x.copy()
    y[3, 2, 1] = np.nan
    assert message(lambda: gradcomp.recording(y)) == \
        "b_nT: row 3, entry 7: nan is not a finite number of at most 1e9 in magnitude"
    assert message(lambda: gradcomp.calibrate({"b_nT": y}, array=np.eye(4, 3), mode="reference",
                                              estimator="lls")).startswith("b_nT: row 3")


def test_strided_arrays_are_read_correctly():
    x = b(20)
    strided = x[::2]  # not contiguous: copied once, values intact
    assert np.array_equal(gradcomp.recording(strided).b_nT, strided)
    fortran = np.asfortranarray(x)
    assert np.array_equal(gradcomp.recording(fortran).b_nT, x)


def test_arrays_in_calibrate_like_the_file(tiny):
    rec = gradcomp.read_recording("rec.csv")
    from_file = gradcomp.calibrate(rec, array="e.toml", mode="reference", estimator="lls")
    arrays = {"b_nT": np.array(rec.b_nT), "gref": np.array(rec.gref)}
    from_arrays = gradcomp.calibrate(arrays, array="e.toml", mode="reference", estimator="lls")
    assert np.array_equal(from_file.theta, from_arrays.theta)
    m = message(lambda: gradcomp.calibrate(arrays, mode="reference", estimator="lls"))
    assert "array=" in m and "[array]" in m


def test_argument_errors_name_the_argument(tiny):
    rec = gradcomp.read_recording("rec.csv")
    kw = dict(array="e.toml", mode="constraint", estimator="lls")
    assert message(lambda: gradcomp.calibrate(rec, samples=3, **kw)).endswith(
        "3 sample(s) given; constraint mode needs at least 4 samples (4 unknowns per coefficient group: "
        "phi = [B1', 1])")
    assert message(lambda: gradcomp.calibrate(rec, first=50, **kw)) == "first=50: expected a row index from 0 to 49"
    assert message(lambda: gradcomp.calibrate(rec, settings={"x": [1]}, **kw)).startswith("settings: key 'x'")
    assert message(lambda: gradcomp.simulate("e.toml", samples=0)) == \
        "samples: expected an integer from 1 to 1e8, got 0"
    assert "experiment dict: key 'noise.sigma_nT'" in message(
        lambda: gradcomp.simulate({"noise": {"sigma_nT": object()}}))



def test_compensate_refuses_a_recording_of_another_array(tiny):
    # As `gradcomp compensate` does: coefficients belong to the array they were fitted on.
    import tomllib
    from conftest import TINY
    cal = gradcomp.calibrate(gradcomp.simulate("e.toml"), mode="reference", estimator="lls")
    other = tomllib.loads(TINY)
    other["array"]["baseline_m"] = 1.5
    m = message(lambda: gradcomp.compensate(gradcomp.simulate(other), cal))
    assert m.startswith("array mismatch: ") and "(its positions_m)" in m
    # The same recording written and read back: its '# array positions_m' comment.
    cli("simulate", "e.toml", "--out", "same.csv", cwd=tiny)
    g, _ = gradcomp.compensate("same.csv", cal)
    assert g.shape == (50, 3, 3)


def test_sigma_must_be_finite(tiny):
    for bad in (float("inf"), float("nan"), -1.0):
        m = message(lambda: gradcomp.calibrate("rec.csv", array="e.toml", mode="reference", estimator="lls",
                                               sigma_nT=bad))
        assert m.startswith("sigma_nT ") and "expected a finite, non-negative number of nT" in m
