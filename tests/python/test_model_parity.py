"""Every registered model, in every mode it supports, through both front ends on the
same recording: ``gradcomp calibrate``, ``compensate`` and ``analyze`` on files, the
module's calibrate, compensate and analyze in memory. Both call one use case, so the coefficients file and
the compensated columns agree to the bit (floats to 1e-12 of their scale: the file's
shortest round-trip text is the double itself, so equality is what is checked).

A model added to the registry without a recording here fails this test."""
import csv
import json

import numpy as np
import pytest

import gradcomp
from conftest import CUBE_STUDY, SOURCE, TINY, cli

MAGNAV = SOURCE / "tests/data/magnav/test_data_TL.mat"


def seed_case(d, mode, model):
    """The tiny experiment's recording (four fluxgates, t, gref) and its array."""
    (d / "e.toml").write_text(TINY)
    cli("simulate", "e.toml", "--out", "rec.csv", cwd=d)
    args = ["rec.csv", "--array", "e.toml", "--mode", mode, "--model", model]
    kw = dict(array=str(d / "e.toml"), mode=mode, model=model)
    if mode in ("scalar", "integrated"):
        args += ["--intensity-nT", "50000"]
        kw["intensity_nT"] = 50000.0
    return args, kw, lambda: gradcomp.read_recording(d / "rec.csv")


def magnav_case(d, mode, model):
    """MagNav's Tolles-Lawson test flight: one fluxgate and a scalar magnetometer."""
    args = [str(MAGNAV), "--map", "magnav-tl", "--model", model]
    return args, dict(model=model), lambda: gradcomp.import_file(MAGNAV, map="magnav-tl")


def cube_case(d, mode, model):
    (d / "s.toml").write_text(CUBE_STUDY)
    cli("simulate", "s.toml", "--out", "cube.h5", cwd=d)
    args = ["cube.h5", "--model", model, "--set", "layout=cube", "--set", f"mode={mode}"]
    kw = dict(model=model, settings={"layout": "cube", "mode": mode})
    return args, kw, lambda: gradcomp.read_recording(d / "cube.h5", min_sensors=8)


# model -> (recording recipe, the modes to run: the model's own, or its settings' for a
# model that carries its array and mode).
CASES = {
    "coefficients": (seed_case, ["constraint", "reference"]),
    "sensors": (seed_case, ["scalar", "integrated"]),
    "physical": (seed_case, ["constraint", "reference"]),
    "eddy": (seed_case, ["constraint", "reference"]),
    "tolles-lawson": (magnav_case, [None]),
    "array-coefficients": (cube_case, ["constraint", "reference"]),
}


def test_every_registered_model_has_a_case():
    registered = {m["name"] for m in gradcomp.models()}
    assert registered == set(CASES), "add a recording for the new model to CASES"
    for m in gradcomp.models():
        for mode in m["modes"]:
            assert mode in CASES[m["name"]][1], (m["name"], mode)


def close(a, b, rel=1e-12):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    scale = max(1.0, float(np.max(np.abs(b)))) if b.size else 1.0
    return b.size == 0 or float(np.max(np.abs(a - b))) <= rel * scale


def same_json(mine, theirs, path=""):
    """The two coefficients files hold the same keys and values (floats to 1e-12)."""
    assert type(mine) is type(theirs) or {type(mine), type(theirs)} <= {int, float}, path
    if isinstance(theirs, dict):
        assert mine.keys() == theirs.keys(), (path, set(mine) ^ set(theirs))
        for k in theirs:
            same_json(mine[k], theirs[k], f"{path}.{k}")
    elif isinstance(theirs, list) and theirs and isinstance(theirs[0], (dict, list)):
        assert len(mine) == len(theirs), path
        for i, (a, b) in enumerate(zip(mine, theirs)):
            same_json(a, b, f"{path}[{i}]")
    elif isinstance(theirs, list) and theirs and not isinstance(theirs[0], str):
        assert close(mine, theirs), path
    elif isinstance(theirs, float):
        assert mine == pytest.approx(theirs, rel=1e-12, abs=1e-300), path
    else:
        assert mine == theirs, path


def appended(path, names):
    with open(path) as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    header, data = rows[0], rows[1:]
    return np.array([[float(r[header.index(n)]) for n in names] for r in data])


PARAMS = [(model, mode) for model, (_, modes) in CASES.items() for mode in modes]


@pytest.mark.parametrize("model,mode", PARAMS, ids=[f"{m}-{o}" for m, o in PARAMS])
def test_calibrate_and_compensate_agree_through_both_front_ends(tmp_path, model, mode):
    recipe = CASES[model][0]
    args, kw, load = recipe(tmp_path, mode, model)
    cli("calibrate", *args, "--estimator", "lls", "--out", "c.json", cwd=tmp_path)
    theirs = json.loads((tmp_path / "c.json").read_text())
    rec = load()
    cal = gradcomp.calibrate(rec, estimator="lls", **kw)
    mine = json.loads(cal.to_json())
    for doc in (mine, theirs):
        doc.pop("solve_time_s")
        doc.pop("source")  # the file's name on the command line, the recording's in memory
    same_json(mine, theirs)
    # The model's own parameters, names and covariance, as the file holds them.
    assert len(cal.parameters) == len(cal.parameter_names) >= cal.rank > 0
    assert list(cal.named_parameters) == cal.parameter_names
    if model == "tolles-lawson":
        assert cal.k is None and cal.theta is None and cal.mode is None
        assert cal.parameter_names == theirs["parameter_names"]
        assert close(cal.parameters, theirs["parameter_values"])
        assert cal.condition_number == pytest.approx(theirs["condition_number"], rel=1e-12)
    # compensate: the columns the command appends, from the same calibration file.
    cli("compensate", args[0], *args[1:3] if "--map" in args else [], "--coeffs", "c.json",
        "--out", "comp.csv", cwd=tmp_path)
    comp = gradcomp.compensate(rec, tmp_path / "c.json")
    if isinstance(comp, gradcomp.ScalarCompensation):
        names = list(comp._fields)
        ours = np.column_stack(comp)
    else:
        suffix = ("xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz")
        names = ["g" + s for s in suffix] + ["gm_" + s for s in suffix]
        ours = np.hstack([comp.g.reshape(-1, 9), comp.gm.reshape(-1, 9)])
    assert np.array_equal(ours, appended(tmp_path / "comp.csv", names))
    # analyze: the same report, to the last digit of its JSON.
    theirs = json.loads(cli("analyze", *args, "--json", cwd=tmp_path).stdout)
    mine = gradcomp.analyze(rec, **kw)
    for doc in (mine, theirs):
        doc.pop("source", None)  # the file's name as typed, the recording's as read
    same_json(mine, theirs)



def test_models_list_the_settings_the_command_documents(tmp_path):
    # Python's models() and `gradcomp models` read one table per model.
    text = cli("models", cwd=tmp_path).stdout
    for m in gradcomp.models():
        for s in m["settings"]:
            assert f"--set {s['name']}=  {s['type']} (default {s['default']}; {s['range']})" in text, s
    tl = next(m for m in gradcomp.models() if m["name"] == "tolles-lawson")
    assert [s["name"] for s in tl["settings"]] == ["terms", "bt_scale_nT", "band_hz", "filter_order", "trim"]
    # Each setting is checked against its row before the model reads it.
    rec = gradcomp.import_file(MAGNAV, map="magnav-tl")
    with pytest.raises(gradcomp.InputError, match=r"setting 'filter_order': expected an integer in \[1, 20\]"):
        gradcomp.calibrate(rec, model="tolles-lawson", estimator="lls", settings={"filter_order": 0})
    # A key of neither the model nor the estimator: both lists are named.
    with pytest.raises(gradcomp.InputError, match="unknown setting 'trimm'.*model 'tolles-lawson' settings: terms"):
        gradcomp.calibrate(rec, model="tolles-lawson", estimator="lls", settings={"trimm": 3})
