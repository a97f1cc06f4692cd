"""gradcomp.field: the World Magnetic Model through the same use case as `gradcomp
field`, against the model's official test values (WMM2025 report table, printed to
0.1 nT and 0.01 deg) and the command's own output."""
import json

import numpy as np
import pytest

import gradcomp
from conftest import cli

# 2025.0 and 2027.5 at 0 km, latitude 0, longitude 120 (official table).
OFFICIAL = [
    (2025.0, {"x_nT": 39677.8, "y_nT": -109.6, "z_nT": -10580.2, "f_nT": 41064.3, "inclination_deg": -14.93}),
    (2027.5, {"x_nT": 39701.6, "y_nT": -167.4, "z_nT": -10381.8, "f_nT": 41036.9, "inclination_deg": -14.65}),
]
HALF = {"x_nT": 0.05, "y_nT": 0.05, "z_nT": 0.05, "f_nT": 0.05, "inclination_deg": 0.005}


@pytest.mark.parametrize("date,values", OFFICIAL)
def test_a_point_matches_the_official_values(date, values):
    f = gradcomp.field(0.0, 120.0, 0.0, date)
    for name, want in values.items():
        assert isinstance(f[name], float)
        assert abs(f[name] - want) <= HALF[name] * 1.001, name


def test_arrays_broadcast_and_equal_the_command(tmp_path):
    lat = np.array([[0.0], [45.0]])
    f = gradcomp.field(lat, np.array([120.0, -60.0, 10.0]), 0.5, 2026.5)
    assert f["f_nT"].shape == (2, 3)
    assert f["lat"][1, 2] == 45.0 and f["lon"][1, 2] == 10.0
    out = json.loads(cli("field", "--lat", "45", "--lon", "10", "--height-km", "0.5", "--date", "2026.5", "--json",
                         cwd=tmp_path).stdout)
    for name in ("x_nT", "y_nT", "z_nT", "f_nT", "declination_deg", "fdot_nT_yr"):
        assert f[name][1, 2] == out[name], name


def test_bad_positions_are_named():
    with pytest.raises(gradcomp.InputError, match=r"position \[1\].*latitude"):
        gradcomp.field([0.0, 91.0], 0.0, 0.0, 2026.0)
    with pytest.raises(gradcomp.InputError, match="do not broadcast"):
        gradcomp.field([0.0, 1.0], [0.0, 1.0, 2.0], 0.0, 2026.0)
    with pytest.raises(gradcomp.InputError, match="lat=: expected numbers"):
        gradcomp.field("north", 0.0, 0.0, 2026.0)
    with pytest.raises(gradcomp.InputError, match="column 'date'"):
        gradcomp.field(0.0, 0.0, 0.0, float("nan"))
