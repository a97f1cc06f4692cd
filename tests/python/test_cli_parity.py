"""The module gives the command line's numbers on the same files: simulate, calibrate
(several estimators, modes and models), compensate, analyze and the lists."""
import csv
import json

import numpy as np
import pytest

import gradcomp
from conftest import CUBE_STUDY, cli


def close(a, b, rel=1e-12):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(b))))
    return float(np.max(np.abs(a - b))) <= rel * scale


def test_simulate_matches_the_written_recording(tiny):
    mine = gradcomp.simulate("e.toml")
    theirs = gradcomp.read_recording("rec.csv")
    assert mine.rows == theirs.rows == 50
    # The CSV holds shortest round-trip numbers: the same doubles, bit for bit.
    for col in ("b_nT", "gref", "gtrue", "t_s", "attitude_deg"):
        assert np.array_equal(getattr(mine, col), getattr(theirs, col)), col
    assert theirs.b_nT.shape == (50, 4, 3) and theirs.gref.shape == (50, 3, 3)
    # The first row against the CSV text itself (b1x..b4z in file order).
    with open("rec.csv") as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    header, first = rows[0], rows[1]
    b = [float(first[header.index(f"b{i}{a}")]) for i in range(1, 5) for a in "xyz"]
    assert np.array_equal(theirs.b_nT[0].ravel(), b)
    g = [float(first[header.index(f"gref_{s}")]) for s in ("xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz")]
    assert np.array_equal(theirs.gref[0].ravel(), g)


def test_columns_are_views_not_copies(tiny):
    rec = gradcomp.read_recording("rec.csv")
    b = rec.b_nT
    assert b.base is not None and not b.flags.owndata and not b.flags.writeable
    assert b.ctypes.data == rec.b_nT.ctypes.data  # the same memory every time
    del rec  # the view keeps the recording alive
    assert np.isfinite(b).all()


@pytest.mark.parametrize("mode,estimator,extra", [
    ("constraint", "lls", []),
    ("reference", "lls", []),
    ("reference", "gls", []),
    ("constraint", "ceres", ["--bounds", "paper"]),
    ("reference", "nlopt:LD_LBFGS", ["--bounds", "none"]),
    ("constraint", "ga", ["--seed", "3", "--set", "generations=15", "--set", "population=30"]),
])
def test_calibrate_matches_the_command_line(tiny, mode, estimator, extra):
    cli("calibrate", "rec.csv", "--array", "e.toml", "--mode", mode, "--estimator", estimator,
        "--samples", "30", "--out", "c.json", *extra, cwd=tiny)
    ref = json.loads((tiny / "c.json").read_text())
    kw = {}
    if "--bounds" in extra:
        kw["bounds"] = extra[extra.index("--bounds") + 1]
    if "--seed" in extra:
        kw["seed"] = 3
        kw["settings"] = {"generations": 15, "population": 30}
    cal = gradcomp.calibrate(gradcomp.read_recording("rec.csv"), array="e.toml", mode=mode,
                             estimator=estimator, samples=30, **kw)
    assert close(cal.k, ref["k"]) and close(cal.b, ref["b"])
    assert cal.k.shape == (3, 9) and cal.b.shape == (3, 3)
    assert cal.objective == pytest.approx(ref["objective"], rel=1e-12, abs=1e-12)
    assert cal.rank == ref["rank"] and cal.status == ref["status"] and cal.samples == ref["samples"]
    assert cal.iterations == ref["iterations"] and cal.evaluations == ref["evaluations"]
    assert cal.sigma_nT == pytest.approx(ref["uncertainty"]["sigma_nT"], rel=1e-12)
    assert cal.covariance.shape == (36, 36)
    assert close(cal.covariance, ref["uncertainty"]["theta_covariance"])
    # The module's own file is the command's, but for the timing.
    mine = json.loads(cal.to_json())
    for key in ("solve_time_s",):
        mine.pop(key), ref.pop(key)
    assert mine.keys() == ref.keys()


@pytest.mark.parametrize("model", ["physical", "eddy"])
def test_calibrate_other_models_matches_the_command_line(tiny, model):
    cli("calibrate", "rec.csv", "--array", "e.toml", "--mode", "reference", "--estimator", "lls",
        "--model", model, "--out", "c.json", cwd=tiny)
    ref = json.loads((tiny / "c.json").read_text())
    cal = gradcomp.calibrate("rec.csv", array="e.toml", mode="reference", estimator="lls", model=model)
    assert close(cal.k, ref["k"]) and close(cal.b, ref["b"])
    assert cal.objective == pytest.approx(ref["objective"], rel=1e-12)
    assert cal.rank == ref["rank"] and cal.model == model
    assert len(cal.parameters) == len(cal.parameter_names)


def test_compensate_matches_the_command_line(tiny):
    cli("calibrate", "rec.csv", "--array", "e.toml", "--mode", "reference", "--estimator", "lls",
        "--samples", "20", "--out", "c.json", cwd=tiny)
    cli("compensate", "rec.csv", "--coeffs", "c.json", "--out", "comp.csv", cwd=tiny)
    with open("comp.csv") as f:
        rows = list(csv.reader(line for line in f if not line.startswith("#")))
    header, data = rows[0], np.array([[float(x) for x in r] for r in rows[1:]])
    suffix = ("xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz")
    g_cli = data[:, [header.index("g" + s) for s in suffix]].reshape(-1, 3, 3)
    gm_cli = data[:, [header.index("gm_" + s) for s in suffix]].reshape(-1, 3, 3)
    rec = gradcomp.read_recording("rec.csv")
    for coeffs in ("c.json", gradcomp.read_coefficients("c.json")):
        comp = gradcomp.compensate(rec, coeffs)
        assert comp.g.shape == (50, 3, 3)
        assert close(comp.g, g_cli) and close(comp.gm, gm_cli)


@pytest.mark.parametrize("options,kw", [
    (["--online", "rls", "--forgetting", "0.9"], {"online": "rls", "forgetting": 0.9}),
    (["--online", "kalman", "--drift-rate", "0.5"], {"online": "kalman", "drift_rate_nT_per_sqrt_s": 0.5}),
])
def test_online_compensate_matches_the_command_line(tiny, options, kw):
    cli("calibrate", "rec.csv", "--array", "e.toml", "--mode", "reference", "--estimator", "lls",
        "--samples", "20", "--sigma", "0.5", "--out", "c.json", cwd=tiny)
    cli("compensate", "rec.csv", "--coeffs", "c.json", "--out", "on.csv", *options, cwd=tiny)
    with open("on.csv") as f:
        rows = list(csv.reader(line for line in f if not line.startswith("#")))
    header, data = rows[0], np.array([[float(x) for x in r] for r in rows[1:]])
    suffix = ("xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz")
    on = gradcomp.compensate("rec.csv", "c.json", **kw)
    assert close(on.g, data[:, [header.index("g" + s) for s in suffix]].reshape(-1, 3, 3))
    assert on.drift.shape == (50, 36) and len(on.parameter_names) == 36
    assert close(on.drift, data[:, [header.index("drift_" + n) for n in on.parameter_names]])
    # The first row is compensated with the calibration itself (nothing known before it).
    assert close(on.g[0], gradcomp.compensate("rec.csv", "c.json").g[0])


def test_online_options_need_online(tiny):
    with pytest.raises(gradcomp.InputError, match="apply with online= only"):
        gradcomp.compensate("rec.csv", "c.json", forgetting=0.9)
    with pytest.raises(gradcomp.InputError, match="expected 'rls' or 'kalman'"):
        cli("calibrate", "rec.csv", "--array", "e.toml", "--mode", "reference", "--estimator", "lls",
            "--sigma", "0.5", "--out", "c.json", cwd=tiny)
        gradcomp.compensate("rec.csv", "c.json", online="ekf")


def test_analyze_matches_the_command_line(tiny):
    out = cli("analyze", "rec.csv", "--array", "e.toml", "--mode", "constraint", "--json", cwd=tiny).stdout
    assert gradcomp.analyze("rec.csv", array="e.toml", mode="constraint") == json.loads(out)


def test_array_of_a_simulated_recording_is_the_experiments(tiny):
    rec = gradcomp.simulate("e.toml")
    a = gradcomp.calibrate(rec, mode="constraint", estimator="lls")
    b = gradcomp.calibrate(rec, array="e.toml", mode="constraint", estimator="lls")
    c = gradcomp.calibrate(rec, array=rec.positions_m, mode="constraint", estimator="lls")
    assert np.array_equal(a.theta, b.theta) and np.array_equal(a.theta, c.theta)


def test_noise_free_reference_calibration_recovers_the_truth(tmp_path):
    # Independent truth: with sigma = 0, reference mode identifies all 36 coefficients,
    # and the least-squares estimate is the vehicle's (seed eq. 14).
    import tomllib
    from conftest import TINY
    exp = tomllib.loads(TINY)
    exp["noise"]["sigma_nT"] = 0.0
    rec = gradcomp.simulate(exp, samples=60)
    cal = gradcomp.calibrate(rec, mode="reference", estimator="lls")
    assert cal.rank == 36
    assert np.allclose(cal.k, rec.true_k, rtol=0, atol=1e-9)
    assert np.allclose(cal.b, rec.true_b_nT, rtol=0, atol=1e-6)


def test_lists_match_the_command_line(tiny):
    names = [line.split()[0] for line in cli("estimators", cwd=tiny).stdout.splitlines()[1:] if line.strip()]
    names = names[:names.index("bounds:")] if "bounds:" in names else names
    assert [e["name"] for e in gradcomp.estimators()] == names
    lines = [line for line in cli("models", cwd=tiny).stdout.splitlines() if line and not line.startswith(" ")]
    assert [m["name"] for m in gradcomp.models()] == [line.split()[0] for line in lines]
    assert [m["dimension"] for m in gradcomp.models()] == [int(line.split()[1]) for line in lines]




def test_array_coefficients_of_eight_sensors_match_the_command_line(tmp_path):
    (tmp_path / "s.toml").write_text(CUBE_STUDY)
    cli("simulate", "s.toml", "--out", "cube.h5", cwd=tmp_path)
    cli("calibrate", "cube.h5", "--model", "array-coefficients", "--set", "layout=cube", "--set", "mode=reference",
        "--estimator", "lls", "--out", "c.json", cwd=tmp_path)
    cli("compensate", "cube.h5", "--coeffs", "c.json", "--out", "comp.csv", cwd=tmp_path)
    rec = gradcomp.read_recording(tmp_path / "cube.h5", min_sensors=8)
    assert rec.sensors == 8 and rec.b_nT.shape == (60, 8, 3)
    cal = gradcomp.calibrate(rec, model="array-coefficients", estimator="lls",
                             settings={"layout": "cube", "mode": "reference"})
    ref = json.loads((tmp_path / "c.json").read_text())
    assert cal.rank == ref["rank"] == 84 and len(cal.parameter_names) == 84
    assert cal.parameter_names == ref["parameter_names"]
    assert close(cal.parameters, ref["parameter_values"])
    # Saved and read back: the model's settings travel with the file.
    cal.save(str(tmp_path / "py.json"))
    back = gradcomp.read_coefficients(tmp_path / "py.json")
    assert back.parameter_names == cal.parameter_names
    # compensate: the command's gxx..gzz and gm_xx..gm_zz, and against the truth gtrue_*
    # (the analytic tensor at the centroid) 2 % of the uncompensated error at most.
    g, gm = gradcomp.compensate(rec, back)
    with open(tmp_path / "comp.csv") as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    header, data = rows[0], np.array(rows[1:], dtype=float)
    suffix = ("xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz")
    assert close(g.reshape(60, 9), data[:, [header.index("g" + s) for s in suffix]])
    assert close(gm.reshape(60, 9), data[:, [header.index("gm_" + s) for s in suffix]])
    truth = rec.gtrue
    assert np.linalg.norm(g - truth) < 0.02 * np.linalg.norm(gm - truth)
    # Its array and mode are settings; a four-sensor read of the file is too few.
    with pytest.raises(gradcomp.InputError, match="takes its array and mode as settings"):
        gradcomp.calibrate(rec, model="array-coefficients", mode="reference", estimator="lls",
                           settings={"layout": "cube"})
    with pytest.raises(gradcomp.InputError, match="min_sensors=8"):
        gradcomp.calibrate(gradcomp.read_recording(tmp_path / "cube.h5"), model="array-coefficients",
                           estimator="lls", settings={"layout": "cube"})
    with pytest.raises(gradcomp.InputError, match="array= is required for model"):
        gradcomp.calibrate(rec, estimator="lls")
