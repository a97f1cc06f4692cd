"""gradcomp from Python: calibrate and compensate the vehicle's magnetic interference on a
gradient-tensor gradiometer (Lv et al. 2013 model, many estimators), an array of vector
magnetometers or a scalar magnetometer (Tolles-Lawson).

The functions call the same C++ use cases as the ``gradcomp`` command (calibrate,
compensate) and give the same numbers on the same data; bad input raises
:class:`InputError` (a ``ValueError``) with the command line's message, the options
spelled as here (``first=`` for ``--first``).

    >>> import gradcomp
    >>> rec = gradcomp.simulate("experiments/lv2013.toml", samples=150)
    >>> cal = gradcomp.calibrate(rec.slice(0, 50), mode="constraint", estimator="lls")
    >>> comp = gradcomp.compensate(rec.slice(50, 100), cal)

Arrays are numpy arrays of float64: the columns of a recording are read-only views of
the C++ data (no copy), results own their memory. pandas is optional: with it,
:func:`read_results` returns DataFrames.
"""
from __future__ import annotations

import csv
import math
import os
import sqlite3
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Callable, NamedTuple

import numpy as np

from . import _gradcomp
from ._gradcomp import Calibration, InputError, Recording, __version__

__all__ = [
    "Calibration", "Compensation", "InputError", "OnlineCompensation", "Recording", "Run", "ScalarCompensation",
    "SolveError",
    "__version__", "analyze", "calibrate", "compensate", "estimators", "field", "import_file", "models", "plan",
    "read_coefficients", "read_recording", "read_results", "recording", "run", "simulate",
]


def __dir__() -> list[str]:
    return sorted(__all__)

InputError.__doc__ = """Bad input (a file, key, value or argument): the message names what and where.

A subclass of ValueError; the command line prints the same message and exits with status 2."""


class SolveError(RuntimeError):
    """The estimator failed (status failed or numerical_failure, or a non-finite estimate).

    ``gradcomp calibrate`` prints the same message and exits with status 1. The failed
    :class:`Calibration` is in :attr:`calibration`.
    """

    def __init__(self, message: str, calibration: Calibration):
        super().__init__(message)
        self.calibration = calibration


class Compensation(NamedTuple):
    """What :func:`compensate` returns for a model of the gradiometer (and for
    ``array-coefficients``): arrays of shape (rows, 3, 3) in nT/m."""

    g: np.ndarray
    """The compensated tensor G^ = G_m - D of every row (seed eq. 18)."""
    gm: np.ndarray
    """The measured tensor G_m of every row (difference algorithm, seed eq. 5)."""


class OnlineCompensation(NamedTuple):
    """What :func:`compensate` returns with ``online=``: the tensors as
    :class:`Compensation`, each row compensated with the coefficients known before it,
    and the coefficients' drift after each row."""

    g: np.ndarray
    """The compensated tensor of every row (rows, 3, 3), nT/m."""
    gm: np.ndarray
    """The measured tensor G_m of every row (rows, 3, 3), nT/m."""
    drift: np.ndarray
    """(rows, parameters): each parameter's current value minus the calibration's, in
    the model's units, after the row's update (the command's drift_<name> columns)."""
    parameter_names: list[str]
    """The model's parameter names, in the order of ``drift``'s columns."""


class ScalarCompensation(NamedTuple):
    """What :func:`compensate` returns for a scalar magnetometer's model
    (``tolles-lawson``): arrays of shape (rows,) in nT, the command's columns."""

    f_tl_nT: np.ndarray
    """The modelled interference of every row (unfiltered design times the coefficients)."""
    f_c_nT: np.ndarray
    """The compensated scalar field f_nT - f_tl_nT."""


def _warn(messages: list[str], stacklevel: int = 3) -> None:
    if messages:
        import warnings
        for m in messages:
            warnings.warn(m, stacklevel=stacklevel)


def _path(p: str | os.PathLike) -> str:
    return os.fspath(p)


def read_recording(path: str | os.PathLike, *, min_sensors: int = 4) -> Recording:
    """Read a recording (CSV or HDF5, docs/SPEC.md), as every command does.

    Args:
        path: the CSV or HDF5 file.
        min_sensors: fewest vector sensors required (1 to 16); more than four reads
            ``b1x`` ... ``bNz`` (an N-sensor array: ``b_nT`` is (rows, N, 3)); a
            four-sensor row holds NaN beyond the sensors present.

    Returns:
        A :class:`Recording` whose columns are read-only numpy views (no copy).

    Raises:
        InputError: a missing column, a bad value, ...: the message names file, line
            and column, as ``gradcomp calibrate`` prints it.
    """
    return _gradcomp._read_recording(_path(path), min_sensors)


def _is_dataframe(obj: Any) -> bool:
    return hasattr(obj, "columns") and hasattr(obj, "to_numpy") and hasattr(obj, "dtypes")


def _columns(frame: Any) -> tuple[list[str], list[np.ndarray]]:
    names, columns = [], []
    for name in frame.columns:
        col = frame[name]
        try:
            values = np.ascontiguousarray(col.to_numpy(dtype=np.float64))
        except (TypeError, ValueError):
            raise InputError(f"DataFrame column '{name}': expected numbers, got dtype {col.dtype} "
                             "(drop or convert the column)") from None
        names.append(str(name))
        columns.append(values)
    return names, columns


def recording(b_nT: Any, *, gref: Any = None, gtrue: Any = None, t_s: Any = None,
              attitude_deg: Any = None, f_nT: Any = None, positions_m: Any = None,
              map: str | os.PathLike | None = None, line: float | None = None,
              source: str = "arrays") -> Recording:
    """A recording from numpy arrays, or from a pandas DataFrame (copied once into the
    C++ recording).

    Args:
        b_nT: readings of N vector sensors (1 to 16), nT: float64 of shape (rows, N, 3)
            (sensor, axis) or (rows, 3 N) (b1x, b1y, b1z, b2x, ...); (rows, 3) is one
            sensor (Tolles-Lawson's vector reference). Or a DataFrame: its columns under
            a recording file's names (b1x, ..., gref_xx, ..., t, f_nT, ...), read as
            that file would be; or under a flight-data file's names with ``map``.
        gref: reference tensors, nT/m: (rows, 3, 3) or (rows, 9) row-major (xx, xy,
            ..., zz); reference mode uses them (zero when absent).
        gtrue: true tensors at the array centre (rows, 3, 3), optional.
        t_s: time (rows,), s; needed by models with eddy-current terms.
        attitude_deg: roll, pitch, yaw (rows, 3), degrees.
        f_nT: scalar magnetometer (rows,), nT.
        positions_m: the (4, 3) sensor positions in metres, so that calibrate and
            analyze need no ``array=``.
        map: with a DataFrame, a column mapping (a built-in name such as
            ``"magnav-tl"`` or a mapping TOML file), as ``gradcomp import --map``.
        line: with a DataFrame and a mapping, only the rows of this flight line.
        source: the name used in messages.

    Raises:
        InputError: an array of the wrong dtype (float64 only, nothing is converted
            silently), shape or row count, or a value that is not finite or exceeds
            1e9 in magnitude (the CSV reader's limit): the message names the array;
            for a DataFrame the reader's or the mapping's message.
    """
    if _is_dataframe(b_nT):
        others = {"gref": gref, "gtrue": gtrue, "t_s": t_s, "attitude_deg": attitude_deg, "f_nT": f_nT,
                  "positions_m": positions_m}
        given = [k for k, v in others.items() if v is not None]
        if given:
            raise InputError(f"recording(DataFrame): {', '.join(given)}= given beside a DataFrame; put them in "
                             "its columns")
        if line is not None and map is None:
            raise InputError("line=: selects a flight line through a mapping's line_column; give map= too")
        names, columns = _columns(b_nT)
        return _gradcomp._from_columns(names, columns, _path(map) if map is not None else "",
                                       None if line is None else float(line), source)
    if map is not None or line is not None:
        raise InputError("map= and line= are for a DataFrame (or import_file); arrays are under gradcomp's names")
    return _gradcomp._from_arrays(b_nT, gref, gtrue, t_s, attitude_deg, f_nT, positions_m, source)


def import_file(path: str | os.PathLike, *, map: str | os.PathLike | None = None, line: float | None = None,
                format: str | None = None) -> Recording:
    """Read a flight-data file (MATLAB .mat, HDF5, SGL .xyz, CSV) through a column
    mapping, as ``gradcomp import`` does, into a recording in memory.

    Args:
        path: the flight-data file.
        map: a built-in mapping (``"magnav-tl"``, ``"sgl"``) or a mapping TOML file;
            default: the file already uses gradcomp's column names.
        line: only the rows of this flight line (the mapping's ``line_column``).
        format: ``"mat"``, ``"hdf5"``, ``"xyz"`` or ``"csv"`` (default: from the name
            or the first bytes).

    Raises:
        InputError: the file, the mapping or a column is wrong (file and key named).
    """
    return _gradcomp._import_file(_path(path), _path(map) if map is not None else "",
                                  None if line is None else float(line), format or "")


def simulate(experiment: str | os.PathLike | Mapping[str, Any], *, samples: int | None = None,
             seed: int | None = None) -> Recording:
    """Simulate a scenario, as ``gradcomp simulate`` writes it (the same numbers).

    Args:
        experiment: an experiment TOML file, or the same content as a dict (e.g. from
            ``tomllib.load`` with a few keys changed).
        samples: number of rows (default: calibration.samples + calibration.test_samples).
        seed: random seed (default: the experiment's seed).

    Returns:
        A :class:`Recording` with the t, attitude, b, gref and gtrue columns, and the
        array (``positions_m``) and the vehicle's true coefficients (``true_k``,
        ``true_b_nT``, seed eq. 14) it was simulated with.

    Raises:
        InputError: a bad experiment (file, line and key named) or argument.
    """
    if not isinstance(experiment, Mapping):
        experiment = _path(experiment)
    return _gradcomp._simulate(experiment, samples, seed)


def _as_recording(data: Any) -> Recording:
    if isinstance(data, Recording):
        return data
    if isinstance(data, (str, os.PathLike)):
        return read_recording(data)
    if isinstance(data, Mapping):
        return recording(**data)
    return recording(data)  # an array or a DataFrame


def _setting_text(key: str, value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, str):
        return value
    raise InputError(f"settings: key '{key}': expected a number, string or bool, got {type(value).__name__}")


def calibrate(data: Recording | Mapping[str, Any] | np.ndarray | str | os.PathLike, *,
              estimator: str, mode: str | None = None, array: Any = None, model: str = "coefficients",
              bounds: str | None = None, settings: Mapping[str, Any] | None = None,
              first: int | None = None, samples: int | None = None, seed: int | None = None,
              max_iterations: int | None = None, max_evaluations: int | None = None,
              time_budget_s: float | None = None, sigma_nT: float | None = None,
              function_tolerance: float | None = None, parameter_tolerance: float | None = None,
              intensity_nT: float | None = None, prior: str | os.PathLike | None = None
              ) -> Calibration:
    """Estimate the compensation coefficients, as ``gradcomp calibrate`` does.

    Args:
        data: a :class:`Recording`, a Recording CSV path, a dict of arrays for
            :func:`recording`, the ``b_nT`` array alone or a DataFrame.
        mode: ``"constraint"`` (seed eq. 19-21), ``"reference"`` (gref, or zero),
            ``"scalar"`` or ``"integrated"`` (the sensors' own models);
            required for the gradiometer's models, not given for models with rows
            of their own (``tolles-lawson``; ``array-coefficients`` takes it as a
            setting).
        estimator: an estimator name (:func:`estimators`).
        array: a TOML file with an [array] table, the (4, 3) sensor positions in m, or
            None for the array a simulated recording carries.
        model: a calibration model (:func:`models`).
        bounds: ``"none"`` (default), ``"paper"`` (the seed's box, coefficients model)
            or a model's preset; the file records the bounds used (``"none"`` for
            estimators that ignore bounds, ``"box"`` for those that need one).
        settings: the model's settings and the estimator's, e.g. ``{"population": 40}``
            or ``{"layout": "cube", "mode": "reference"}`` for ``array-coefficients``
            (the command line's ``--set KEY=VALUE``; the model's keys configure the
            model, the rest go to the estimator).
        first, samples: the rows used, ``[first, first + samples)`` (default all).
        seed: seed of stochastic estimators (default 1).
        max_iterations, max_evaluations: limits (0: the estimator's default).
        time_budget_s: time budget of the solve (default 60 s).
        sigma_nT: sensor noise for the covariance (default: estimated from the
            residuals; with ``prior``: the prior's).
        function_tolerance, parameter_tolerance: what stops a local solve (defaults
            1e-14 and 1e-12).
        intensity_nT: the scalar and integrated modes: the field's magnitude of a
            quiet area, for recordings without f_nT.
        prior: the coefficients file of an earlier calibration (``Calibration.save``
            writes one) of the same model and array, with its uncertainty: the
            maximum a-posteriori estimate combining it with these rows.

    Returns:
        A :class:`Calibration`: the model's ``parameters`` with their
        ``parameter_names`` and ``covariance``, ``k`` (3, 9) and ``b`` (3, 3, nT) for
        the gradiometer's models (None for ``tolles-lawson``), ``status``,
        ``objective``, ``iterations``, ``evaluations``, ``solve_time_s``, ``rank``,
        ``summary`` (the line ``gradcomp calibrate`` prints) and what the
        coefficients file holds (``save(path)`` writes that file). Warnings the
        command prints on stderr are issued as Python warnings.

    Raises:
        InputError: bad input, with the command line's message.
        SolveError: the estimator failed (``gradcomp calibrate`` exits with status 1).
        KeyboardInterrupt: Ctrl-C during the solve. The solve runs with the GIL
            released, but a single estimator solve cannot be interrupted: the
            interrupt is raised when it returns, at the latest after
            ``time_budget_s``. (``run`` stops between trials.)
    """
    rec = _as_recording(data)
    text = {str(k): _setting_text(str(k), v) for k, v in (settings or {}).items()}
    prior_path = ""
    if isinstance(prior, Calibration):
        raise InputError("prior=: give the file of the earlier calibration (Calibration.save(path) writes it), "
                         "which the coefficients file names as the prior")
    if prior is not None:
        prior_path = _path(prior)
    cal, said = _gradcomp._calibrate(rec, array, mode or "", estimator, model, bounds, text, first, samples, seed,
                                     max_iterations, max_evaluations, time_budget_s, sigma_nT,
                                     function_tolerance, parameter_tolerance, intensity_nT, prior_path)
    _warn(said)
    if not cal.usable:
        raise SolveError(cal.failure, cal)
    return cal


def read_coefficients(path: str | os.PathLike) -> Calibration:
    """Read a coefficients JSON written by ``gradcomp calibrate`` (or ``Calibration.save``).

    Raises:
        InputError: a wrong format, shape or value (file and key named).
    """
    return _gradcomp._read_coefficients(_path(path))


def compensate(data: Recording | Mapping[str, Any] | np.ndarray | str | os.PathLike,
               coefficients: Calibration | str | os.PathLike, *, online: str | None = None,
               forgetting: float | None = None,
               drift_rate_nT_per_sqrt_s: float | None = None) -> Compensation | ScalarCompensation | OnlineCompensation:
    """Apply a calibration to every row, as ``gradcomp compensate`` does, for every model.

    Args:
        data: the recording (as for :func:`calibrate`).
        coefficients: a :class:`Calibration` or a coefficients JSON file; for the
            gradiometer's models its array (``positions_m``) gives the difference
            algorithm.
        online: ``"rls"`` or ``"kalman"``: the coefficients follow the recording row by
            row from the calibration and its covariance, as ``compensate --online``
            (the per-row models: coefficients, eddy).
        forgetting: ``online="rls"``: the forgetting factor in (0, 1] (default 1).
        drift_rate_nT_per_sqrt_s: ``online="kalman"``: the permanent coefficients'
            random walk, nT/sqrt(s) (default 0).

    Returns:
        The columns the command appends: :class:`Compensation` ``(g, gm)`` for the
        gradiometer's models and ``array-coefficients``, the compensated and the
        measured tensors (rows, 3, 3) in nT/m (gxx..gzz and gm_xx..gm_zz);
        :class:`ScalarCompensation` ``(f_tl_nT, f_c_nT)`` for ``tolles-lawson``;
        :class:`OnlineCompensation` with ``online``.
    """
    if online is None and (forgetting is not None or drift_rate_nT_per_sqrt_s is not None):
        raise InputError("forgetting= and drift_rate_nT_per_sqrt_s= apply with online= only")
    if online == "kalman" and forgetting is not None:
        raise InputError("forgetting= applies to online='rls'; the Kalman filter takes drift_rate_nT_per_sqrt_s=")
    if online == "rls" and drift_rate_nT_per_sqrt_s is not None:
        raise InputError("drift_rate_nT_per_sqrt_s= applies to online='kalman'; recursive least squares takes "
                         "forgetting=")
    if not isinstance(coefficients, Calibration):
        coefficients = read_coefficients(coefficients)
    names, values = _gradcomp._compensate(_as_recording(data), coefficients, online or "",
                                          1.0 if forgetting is None else float(forgetting),
                                          0.0 if drift_rate_nT_per_sqrt_s is None else float(drift_rate_nT_per_sqrt_s))
    if online is not None:
        rows = values.shape[0]
        return OnlineCompensation(np.ascontiguousarray(values[:, :9]).reshape(rows, 3, 3),
                                  np.ascontiguousarray(values[:, 9:18]).reshape(rows, 3, 3),
                                  np.ascontiguousarray(values[:, 18:]), [n[len("drift_"):] for n in names[18:]])
    if list(names) == list(ScalarCompensation._fields):
        return ScalarCompensation(*(np.ascontiguousarray(values[:, j]) for j in range(len(names))))
    rows = values.shape[0]
    return Compensation(np.ascontiguousarray(values[:, :9]).reshape(rows, 3, 3),
                        np.ascontiguousarray(values[:, 9:18]).reshape(rows, 3, 3))


def analyze(data: Recording | Mapping[str, Any] | np.ndarray | str | os.PathLike, *, mode: str | None = None,
            array: Any = None, model: str = "coefficients", settings: Mapping[str, Any] | None = None,
            first: int | None = None, samples: int | None = None, sigma_nT: float | None = None,
            rank_tol: float | None = None, intensity_nT: float | None = None,
            prior: str | os.PathLike | None = None) -> dict:
    """What a recording lets a model identify, as ``gradcomp analyze --json`` prints it
    (the same use case: the model, mode, array, rows and prior as for :func:`calibrate`).

    Returns:
        The JSON object as a dict: rank, singular values, unobservable directions,
        excitation, achievable compensation (with gref), the Cramer-Rao bound.
    """
    import json
    text = {str(k): _setting_text(str(k), v) for k, v in (settings or {}).items()}
    out, said = _gradcomp._analyze(_as_recording(data), array, mode or "", model, text, first, samples, sigma_nT,
                                   rank_tol, intensity_nT, _path(prior) if prior is not None else "")
    _warn(said)
    return json.loads(out)


def field(lat: Any, lon: Any, height_km: Any, date: Any, *, cof: str | os.PathLike | None = None) -> dict:
    """The Earth's main field from the World Magnetic Model 2025, as ``gradcomp field``
    computes it (the same use case).

    Args:
        lat, lon: geodetic latitude and longitude in degrees (WGS-84; north, east positive).
        height_km: height above the WGS-84 ellipsoid in km (-1 to 850).
        date: decimal year (e.g. 2026.5), within the model's five years.
        cof: a COF coefficient file in place of the built-in WMM2025.

    Numbers or arrays, broadcast together (numpy's rules).

    Returns:
        A dict of the positions (``lat``, ``lon``, ``height_km``, ``date``) and the
        elements ``x_nT``, ``y_nT``, ``z_nT`` (north, east, down), ``h_nT``, ``f_nT``,
        ``inclination_deg``, ``declination_deg`` and their secular variation
        (``xdot_nT_yr`` .. ``decdot_deg_yr``): floats for numbers, arrays of the broadcast
        shape for arrays.
    """
    names = ("lat", "lon", "height_km", "date")
    values = []
    for name, v in zip(names, (lat, lon, height_km, date)):
        try:
            values.append(np.asarray(v, dtype=np.float64))
        except (TypeError, ValueError):
            raise InputError(f"field: {name}=: expected numbers, got {v!r}") from None
    try:
        arrays = np.broadcast_arrays(*values)
    except ValueError:
        raise InputError("field: lat, lon, height_km and date have shapes that do not broadcast: "
                         + ", ".join(f"{n}={a.shape}" for n, a in zip(names, values))) from None
    shape = arrays[0].shape
    out = _gradcomp._field(*(np.ascontiguousarray(a).reshape(-1) for a in arrays),
                           _path(cof) if cof is not None else "")
    if shape == ():
        return {k: float(v[0]) for k, v in out.items()}
    return {k: v.reshape(shape) for k, v in out.items()}


def estimators() -> list[dict]:
    """The estimators (``gradcomp estimators``): name, description, bounds ("used",
    "ignored" or "box*"), stochastic, accuracy."""
    return _gradcomp._estimators()


def models() -> list[dict]:
    """The calibration models (``gradcomp models --parameters``): name, description,
    dimension, affine, modes (those ``mode=`` takes; none for a model without a
    gradiometer), parameters (name, unit, scale, box_lower, box_upper) and settings
    (name, type, default, range, description: what ``settings=`` takes)."""
    return _gradcomp._models()


def plan(experiment: str | os.PathLike, *, shard: str | None = None) -> str:
    """The plan of a run as ``gradcomp run --dry-run`` prints it; checks every setting."""
    return _gradcomp._plan(_path(experiment), shard or "")


def _read_csv(path: Path):
    try:
        import pandas
    except ImportError:
        pandas = None
    if pandas is not None:
        return pandas.read_csv(path)
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    out = {}
    for j, name in enumerate(rows[0]):
        values = [r[j] for r in rows[1:]]
        try:
            out[name] = np.array([float(v) for v in values])
        except ValueError:
            out[name] = np.array(values, dtype=object)
    return out


def read_results(run_dir: str | os.PathLike, table: str = "trials"):
    """A table of a run directory: ``"trials"`` (trials.csv, one row per trial,
    estimator and mode) or ``"summary"`` (summary.csv, per point, estimator and mode).

    Returns:
        A pandas DataFrame when pandas is installed (Debian's python3-pandas), else a
        dict of column name -> numpy array (float where every value is a number).
    """
    if table not in ("trials", "summary"):
        raise InputError(f"table '{table}': expected trials or summary")
    path = Path(run_dir) / f"{table}.csv"
    if not path.is_file():
        raise InputError(f"{run_dir}: holds no run ({path.name} not found)")
    return _read_csv(path)


class Run:
    """A run directory written by :func:`run` (docs/SPEC.md "Run directory")."""

    def __init__(self, dir: str | os.PathLike, report: str | os.PathLike | None = None):
        self.dir = Path(dir)
        """The run directory."""
        self.report = Path(report) if report else None
        """The run report (report.html) when ``run(report=True)``."""

    def trials(self):
        """trials.csv as a DataFrame (see :func:`read_results`)."""
        return read_results(self.dir, "trials")

    def summary(self):
        """summary.csv as a DataFrame (see :func:`read_results`)."""
        return read_results(self.dir, "summary")

    def table(self, format: str = "markdown") -> str:
        """The comparison table (``gradcomp table``), ``"markdown"`` or ``"latex"``."""
        return _gradcomp._run_table(os.fspath(self.dir), format)

    def __repr__(self) -> str:
        return f"gradcomp.Run({os.fspath(self.dir)!r})"


def _progress(run_dir: str) -> tuple[int, int] | None:
    """(done, total) trials from the run database, read-only; None before it exists."""
    db = Path(run_dir) / "results.sqlite"
    if not db.is_file():
        return None
    try:
        con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True, timeout=0.05)
        try:
            total = con.execute("SELECT value FROM meta WHERE key = 'trials_total'").fetchone()
            done = con.execute("SELECT count(*) FROM done").fetchone()
        finally:
            con.close()
    except sqlite3.Error:
        return None
    if not total or not done:
        return None
    return int(done[0]), int(total[0])


def run(experiment: str | os.PathLike, *, out: str | os.PathLike | None = None, threads: int = 0,
        resume: bool = False, shard: str | None = None, quiet: bool = True, report: bool = False,
        progress: Callable[[int, int], Any] | None = None, poll_s: float = 0.1) -> Run:
    """Run an experiment, as ``gradcomp run`` does (the same run directory).

    Args:
        experiment: the experiment TOML file.
        out: the output directory (default results/<name>).
        threads: worker threads (0: all cores); results do not depend on it.
        resume: continue the run in ``out``, skipping finished trials.
        shard: ``"I/N"``: only the I-th of N slices of the trials.
        quiet: no progress lines on stderr (the command's default is to print them).
        report: also write the run report, DIR/report.html.
        progress: called as ``progress(done, total)`` (trials) from this thread while
            the run proceeds, whenever the count changed; an exception it raises stops
            the run and propagates.
        poll_s: how often progress is checked, seconds.

    Returns:
        The :class:`Run` (its directory, tables as DataFrames).

    Raises:
        InputError: bad input; nothing was run.
        KeyboardInterrupt: Ctrl-C (or SIGTERM, or a progress callback raising it): the
            trials in flight finish and are kept, as with ``gradcomp run``; continue
            with ``resume=True``. The interpreter stays usable.
        RuntimeError: a trial failed internally (the finished trials are kept).
    """
    handle = _gradcomp._RunHandle(_path(experiment), _path(out) if out is not None else "", threads,
                                  resume, shard or "", quiet, report)
    last = None
    try:
        while not handle.wait(poll_s):
            if progress is not None:
                now = _progress(handle.dir)
                if now is not None and now != last:
                    last = now
                    progress(*now)
    except BaseException:
        handle.stop()  # the trials in flight finish; then the run returns
        try:
            handle.finish()
        except Exception:
            pass  # the first exception is the one to see
        raise
    run_dir, status, page = handle.finish()
    if status != 0:
        sig = status - 128
        raise KeyboardInterrupt(f"gradcomp.run: interrupted by signal {sig}: the finished trials are kept in "
                                f"{run_dir}; continue with resume=True")
    if progress is not None:
        now = _progress(run_dir)
        if now is not None and now != last:
            progress(*now)
    return Run(run_dir, page or None)
