"""Recordings as a researcher makes them in Python: from a flight-data file through a
mapping, from arrays of any number of sensors, from a pandas DataFrame; each checked
against the command line's reading of the same data (gradcomp import, then the reader)."""
import numpy as np
import pandas as pd
import pytest

import gradcomp
from conftest import SOURCE, cli

MAGNAV = SOURCE / "tests/data/magnav/test_data_TL.mat"
COLUMNS = ("b_nT", "t_s", "f_nT", "gref", "attitude_deg")


def same_recording(a, b):
    assert a.rows == b.rows and a.sensors == b.sensors
    for col in COLUMNS:
        x, y = getattr(a, col), getattr(b, col)
        assert (x is None) == (y is None), col
        if x is not None:
            assert np.array_equal(x, y, equal_nan=True), col


def test_import_file_is_what_import_writes(tmp_path):
    cli("import", MAGNAV, "--map", "magnav-tl", "--out", "tl.csv", cwd=tmp_path)
    mine = gradcomp.import_file(MAGNAV, map="magnav-tl")
    theirs = gradcomp.read_recording(tmp_path / "tl.csv", min_sensors=1)
    assert mine.sensors == 1 and mine.rows == 1000
    same_recording(mine, theirs)
    with pytest.raises(gradcomp.InputError, match="no column b1x"):
        gradcomp.import_file(MAGNAV)


def test_a_dataframe_under_the_files_names_reads_as_the_file(tiny):
    rec = gradcomp.read_recording("rec.csv")
    suffix = ("xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz")
    cols = {"t": rec.t_s}
    for i in range(4):
        for j, a in enumerate("xyz"):
            cols[f"b{i + 1}{a}"] = rec.b_nT[:, i, j]
    for k, s in enumerate(suffix):
        cols["gref_" + s] = rec.gref.reshape(-1, 9)[:, k]
    cols.update(roll=rec.attitude_deg[:, 0], pitch=rec.attitude_deg[:, 1], yaw=rec.attitude_deg[:, 2])
    frame = pd.DataFrame(cols)
    same_recording(gradcomp.recording(frame), rec)
    # The calibration of either is the same, to the bit.
    kw = dict(array="e.toml", mode="reference", estimator="lls")
    assert np.array_equal(gradcomp.calibrate(frame, **kw).theta, gradcomp.calibrate(rec, **kw).theta)
    # A column of text is named; a value the reader refuses is refused the same way.
    with pytest.raises(gradcomp.InputError, match="DataFrame column 'note'"):
        gradcomp.recording(frame.assign(note="x"))
    with pytest.raises(gradcomp.InputError, match="b1x"):
        gradcomp.recording(frame.assign(b1x=np.inf))


def test_a_dataframe_through_a_mapping(tmp_path):
    ref = gradcomp.import_file(MAGNAV, map="magnav-tl")
    frame = pd.DataFrame({"TIME": ref.t_s, "FX": ref.b_nT[:, 0, 0], "FY": ref.b_nT[:, 0, 1],
                          "FZ": ref.b_nT[:, 0, 2], "MAG": ref.f_nT, "LINE": np.where(ref.t_s < 50, 1.0, 2.0)})
    m = tmp_path / "m.toml"
    m.write_text('line_column = "LINE"\n[columns]\nb1x = "FX"\nb1y = "FY"\nb1z = "FZ"\nf_nT = "MAG"\n'
                 '[time]\ncolumn = "TIME"\n')
    same_recording(gradcomp.recording(frame, map=m), ref)
    first = gradcomp.recording(frame, map=m, line=1)
    assert first.rows == int(np.sum(ref.t_s < 50)) and np.array_equal(first.f_nT, ref.f_nT[ref.t_s < 50])
    with pytest.raises(gradcomp.InputError, match="give map= too"):
        gradcomp.recording(frame, line=1)


def test_one_sensor_arrays_calibrate_tolles_lawson_as_the_file():
    ref = gradcomp.import_file(MAGNAV, map="magnav-tl")
    arrays = gradcomp.recording(ref.b_nT[:, 0, :].copy(), f_nT=ref.f_nT.copy(), t_s=ref.t_s.copy())
    assert arrays.sensors == 1
    a = gradcomp.calibrate(arrays, model="tolles-lawson", estimator="lls", settings={"ridge": 1e-3})
    b = gradcomp.calibrate(ref, model="tolles-lawson", estimator="lls", settings={"ridge": 1e-3})
    assert np.array_equal(a.parameters, b.parameters) and a.parameter_names == b.parameter_names
    # The model's own parameters, no coefficients of a gradiometer it does not have.
    assert len(a.parameters) == 18 and a.parameter_names[:3] == ["cx", "cy", "cz"]
    assert a.k is None and a.b is None and a.theta is None and a.positions_m is None and a.mode is None
    assert a.model_settings["terms"] == "permanent,induced,eddy"
    # Compensated: f_c = f - f_tl, row by row.
    comp = gradcomp.compensate(arrays, a)
    assert isinstance(comp, gradcomp.ScalarCompensation)
    assert np.array_equal(comp.f_c_nT, arrays.f_nT - comp.f_tl_nT)


def test_python_slicing_is_slice(tiny):
    rec = gradcomp.read_recording("rec.csv")
    same_recording(rec[10:30], rec.slice(10, 20))
    same_recording(rec[-5:], rec.slice(45, 5))
    with pytest.raises(gradcomp.InputError, match="step of 1"):
        rec[::2]
    with pytest.raises(gradcomp.InputError, match="no rows"):
        rec[30:10]


def test_dir_lists_the_api_only():
    assert dir(gradcomp) == sorted(gradcomp.__all__)
    for name in gradcomp.__all__:
        assert hasattr(gradcomp, name), name
