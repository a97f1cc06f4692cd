# Type stubs of the gradcomp package (python/gradcomp/__init__.py and its extension
# gradcomp._gradcomp, python/*.cpp). Docstrings: help(gradcomp.<name>).
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Callable, NamedTuple

import numpy as np
import numpy.typing as npt

__version__: str

_Path = str | os.PathLike[str]
_Data = Recording | Mapping[str, Any] | npt.NDArray[np.float64] | _Path

class InputError(ValueError):
    """Bad input: the message names file, line, key or argument (the command line's)."""

class SolveError(RuntimeError):
    """The estimator failed; the failed calibration is in ``calibration``."""
    calibration: Calibration
    def __init__(self, message: str, calibration: Calibration) -> None: ...

class Recording:
    """A recording: columns as read-only float64 numpy views of the C++ data."""
    @property
    def source(self) -> str:
        """Where it came from (a file name), for messages."""
    @property
    def rows(self) -> int:
        """Number of samples."""
    @property
    def sensors(self) -> int:
        """Vector sensors present (1..16)."""
    @property
    def b_nT(self) -> npt.NDArray[np.float64]:
        """Readings (rows, max(4, sensors), 3), nT: sensor, axis (NaN beyond the sensors present)."""
    @property
    def gref(self) -> npt.NDArray[np.float64] | None:
        """Reference tensors (rows, 3, 3), nT/m, or None."""
    @property
    def gtrue(self) -> npt.NDArray[np.float64] | None:
        """True tensors at the array centre (rows, 3, 3), nT/m, or None."""
    @property
    def t_s(self) -> npt.NDArray[np.float64] | None:
        """Time (rows,), s, or None."""
    @property
    def attitude_deg(self) -> npt.NDArray[np.float64] | None:
        """Roll, pitch, yaw (rows, 3), degrees, or None."""
    @property
    def f_nT(self) -> npt.NDArray[np.float64] | None:
        """Scalar magnetometer (rows,), nT, or None."""
    @property
    def positions_m(self) -> npt.NDArray[np.float64] | None:
        """The sensor positions (4, 3), m, of a simulated or array-built recording."""
    @property
    def true_k(self) -> npt.NDArray[np.float64] | None:
        """The simulated vehicle's k (3, 9) (seed eq. 14), or None."""
    @property
    def true_b_nT(self) -> npt.NDArray[np.float64] | None:
        """The simulated vehicle's b (3, 3), nT (seed eq. 14), or None."""
    def slice(self, first: int, count: int) -> Recording:
        """Rows [first, first + count) as a new recording (copied)."""
    def __getitem__(self, rows: slice) -> Recording:
        """rec[a:b] (negative indices as in Python, step 1): rows a..b-1 as a new recording (copied)."""
    def __len__(self) -> int: ...

class Calibration:
    """A calibration: what ``gradcomp calibrate`` writes to its coefficients JSON."""
    @property
    def parameters(self) -> npt.NDArray[np.float64]:
        """The model's parameters in its order and units (theta for coefficients)."""
    @property
    def parameter_names(self) -> list[str]:
        """The model's names of the parameters, in their order."""
    @property
    def named_parameters(self) -> dict[str, float]:
        """{name: value} of the parameters."""
    @property
    def k(self) -> npt.NDArray[np.float64] | None:
        """k = [k21 k31 k41] (3, 9), dimensionless (seed eq. 16) the parameters imply; None without a gradiometer."""
    @property
    def b(self) -> npt.NDArray[np.float64] | None:
        """b = [b21 b31 b41] (3, 3), nT; column j is b_(j+2)1 (seed eq. 16); None without a gradiometer."""
    @property
    def theta(self) -> npt.NDArray[np.float64] | None:
        """The 36 coefficients in SPEC order: k row-major, then b row-major; None without a gradiometer."""
    @property
    def model(self) -> str: ...
    @property
    def model_settings(self) -> dict[str, str]:
        """The model's settings (canonical text), e.g. tolles-lawson's terms."""
    @property
    def mode(self) -> str | None:
        """The mode, None for a model without one (tolles-lawson)."""
    @property
    def condition_number(self) -> float | None:
        """The condition number of a model's own design (tolles-lawson), else None."""
    @property
    def first(self) -> int: ...
    @property
    def summary(self) -> str:
        """The line gradcomp calibrate prints after the solve."""
    @property
    def estimator(self) -> str: ...
    @property
    def bounds(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def samples(self) -> int: ...
    @property
    def status(self) -> str:
        """converged, max_iterations, max_evaluations, time_budget, numerical_failure, failed."""
    @property
    def message(self) -> str:
        """The back-end's own words."""
    @property
    def objective(self) -> float:
        """F at the estimate, (nT/m)^2."""
    @property
    def iterations(self) -> int: ...
    @property
    def evaluations(self) -> int: ...
    @property
    def solve_time_s(self) -> float: ...
    @property
    def rank(self) -> int:
        """Identifiable parameters (of len(parameters))."""
    @property
    def usable(self) -> bool: ...
    @property
    def report(self) -> str:
        """The estimator's brief report."""
    @property
    def failure(self) -> str:
        """Why the estimate is not usable (the message of SolveError); empty when it is."""
    @property
    def sigma_nT(self) -> float | None:
        """The noise sigma of the covariance (given or estimated), or None."""
    @property
    def covariance(self) -> npt.NDArray[np.float64] | None:
        """Cramer-Rao covariance of the parameters (their order; theta's identifiable part for coefficients), or None."""
    @property
    def positions_m(self) -> npt.NDArray[np.float64] | None:
        """The array (4, 3), m; None without a gradiometer."""
    def to_json(self) -> str:
        """The coefficients JSON text (docs/SPEC.md)."""
    def save(self, path: str) -> None:
        """Write the coefficients JSON atomically."""

class Compensation(NamedTuple):
    g: npt.NDArray[np.float64]
    gm: npt.NDArray[np.float64]

class ScalarCompensation(NamedTuple):
    f_tl_nT: npt.NDArray[np.float64]
    f_c_nT: npt.NDArray[np.float64]

class OnlineCompensation(NamedTuple):
    g: npt.NDArray[np.float64]
    gm: npt.NDArray[np.float64]
    drift: npt.NDArray[np.float64]
    parameter_names: list[str]

class Run:
    dir: Path
    report: Path | None
    def __init__(self, dir: _Path, report: _Path | None = None) -> None: ...
    def trials(self) -> Any:
        """trials.csv as a pandas DataFrame (a dict of arrays without pandas)."""
    def summary(self) -> Any:
        """summary.csv as a pandas DataFrame (a dict of arrays without pandas)."""
    def table(self, format: str = "markdown") -> str:
        """The comparison table, markdown or latex."""

def read_recording(path: _Path, *, min_sensors: int = 4) -> Recording:
    """Read a Recording CSV."""
def recording(b_nT: npt.ArrayLike | Any, *, gref: npt.ArrayLike | None = None, gtrue: npt.ArrayLike | None = None,
              t_s: npt.ArrayLike | None = None, attitude_deg: npt.ArrayLike | None = None,
              f_nT: npt.ArrayLike | None = None, positions_m: npt.ArrayLike | None = None,
              map: _Path | None = None, line: float | None = None, source: str = "arrays") -> Recording:
    """A recording from float64 arrays (b_nT (rows, N, 3) or (rows, 3 N), ...) or a DataFrame (with map=)."""
def import_file(path: _Path, *, map: _Path | None = None, line: float | None = None,
                format: str | None = None) -> Recording:
    """A flight-data file through a column mapping, as gradcomp import."""
def simulate(experiment: _Path | Mapping[str, Any], *, samples: int | None = None,
             seed: int | None = None) -> Recording:
    """Simulate an experiment (file or dict), as gradcomp simulate."""
def calibrate(data: _Data, *, estimator: str, mode: str | None = None, array: _Path | npt.ArrayLike | None = None,
              model: str = "coefficients", bounds: str | None = None,
              settings: Mapping[str, str | int | float | bool] | None = None, first: int | None = None,
              samples: int | None = None, seed: int | None = None, max_iterations: int | None = None,
              max_evaluations: int | None = None, time_budget_s: float | None = None,
              sigma_nT: float | None = None, function_tolerance: float | None = None,
              parameter_tolerance: float | None = None, intensity_nT: float | None = None,
              prior: _Path | None = None) -> Calibration:
    """Estimate the coefficients, as gradcomp calibrate."""
def read_coefficients(path: _Path) -> Calibration:
    """Read a coefficients JSON."""
def compensate(data: _Data, coefficients: Calibration | _Path, *, online: str | None = None,
               forgetting: float | None = None,
               drift_rate_nT_per_sqrt_s: float | None = None) -> Compensation | ScalarCompensation | OnlineCompensation:
    """Apply a calibration of any model: (g, gm), (rows, 3, 3) each, or (f_tl_nT, f_c_nT) for tolles-lawson;
    online='rls'|'kalman': (g, gm, drift, parameter_names), the coefficients following the rows."""
def analyze(data: _Data, *, mode: str | None = None, array: _Path | npt.ArrayLike | None = None,
            model: str = "coefficients", settings: Mapping[str, str | int | float | bool] | None = None,
            first: int | None = None, samples: int | None = None, sigma_nT: float | None = None,
            rank_tol: float | None = None, intensity_nT: float | None = None,
            prior: _Path | None = None) -> dict[str, Any]:
    """gradcomp analyze --json as a dict."""
def field(lat: npt.ArrayLike, lon: npt.ArrayLike, height_km: npt.ArrayLike, date: npt.ArrayLike, *,
          cof: _Path | None = None) -> dict[str, Any]: ...
def estimators() -> list[dict[str, Any]]:
    """The estimators."""
def models() -> list[dict[str, Any]]:
    """The calibration models and their parameters."""
def plan(experiment: _Path, *, shard: str | None = None) -> str:
    """gradcomp run --dry-run's plan."""
def read_results(run_dir: _Path, table: str = "trials") -> Any:
    """trials.csv or summary.csv: a pandas DataFrame, or a dict of arrays without pandas."""
def run(experiment: _Path, *, out: _Path | None = None, threads: int = 0, resume: bool = False,
        shard: str | None = None, quiet: bool = True, report: bool = False,
        progress: Callable[[int, int], Any] | None = None, poll_s: float = 0.1) -> Run:
    """Run an experiment, as gradcomp run; Ctrl-C stops it between trials (KeyboardInterrupt)."""
