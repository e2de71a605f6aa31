"""Phase statistics of an avalanche table: the paper's Fig. 3 and the check of the loading time.

:func:`phase_statistics` summarises ``tau_A .. tau_D`` (:class:`PhaseStats`) and checks the
loading time: ``theta`` loads as a Brownian motion with drift ``omega`` from the stop angle, so

    <tau_A> = (theta_m - <theta_A>) / omega,   not the paper's (theta_m - theta_r) / omega.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...avalanches import PHASES
from ...io import to_jsonable as _none_if_nan
from ...model import DrumModel, ParameterError, check_finite


@dataclass(frozen=True)
class PhaseStats:
    """Summary statistics of one phase duration.

    Parameters
    ----------
    name : str
        ``"tau_A"`` .. ``"tau_D"``.
    n : int
        Number of finite values used.
    mean, std, median, p99 : float
        Sample mean, standard deviation (``ddof=1``), median and 99th percentile
        (``numpy.percentile``, linear interpolation).
    sem : float
        Standard error of the mean, ``std / sqrt(n)``. Successive avalanches of the
        model are nearly uncorrelated (the lag-1 autocorrelation is in ``r1``), so
        this is the error bar of the mean.
    r1 : float
        Lag-1 autocorrelation of the sequence (NaN below 3 values).
    min, max : float
        Range of the values.

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"tau_A": [float("nan"), 2.0, 4.0], "tau_B": [1.0, 2.0, 3.0],
    ...                   "tau_C": [1.0, 1.0, 1.0], "tau_D": [3.0, 2.0, 1.0]})
    >>> s = phase_statistics(t)["tau_B"]
    >>> s.n, s.mean, s.std, s.median
    (3, 2.0, 1.0, 2.0)
    """

    name: str
    n: int
    mean: float
    std: float
    sem: float
    median: float
    p99: float
    r1: float
    min: float
    max: float

    def to_dict(self) -> dict:
        """``{"mean", "std", "median", "p99", "n", "sem", "r1", "min", "max"}``, NaN as ``None``.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> import pandas as pd
        >>> t = pd.DataFrame({"tau_A": [float("nan"), 2.0, 4.0], "tau_B": [1.0, 2.0, 3.0],
        ...                   "tau_C": [1.0, 1.0, 1.0], "tau_D": [3.0, 2.0, 1.0]})

        >>> phase_statistics(t)["tau_D"].to_dict()["mean"]
        2.0
        """
        return {
            "mean": _none_if_nan(self.mean),
            "std": _none_if_nan(self.std),
            "median": _none_if_nan(self.median),
            "p99": _none_if_nan(self.p99),
            "n": int(self.n),
            "sem": _none_if_nan(self.sem),
            "r1": _none_if_nan(self.r1),
            "min": _none_if_nan(self.min),
            "max": _none_if_nan(self.max),
        }


def _phase_stats(name: str, x: np.ndarray) -> PhaseStats:
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        nan = float("nan")
        return PhaseStats(name, 0, nan, nan, nan, nan, nan, nan, nan, nan)
    std = float(np.std(x, ddof=1)) if n > 1 else float("nan")
    r1 = float("nan")
    if n > 2:
        d = x - x.mean()
        den = float(np.dot(d, d))
        # a constant sequence (noise-free run) has no defined autocorrelation
        r1 = float(np.dot(d[:-1], d[1:]) / den) if den > 0 else float("nan")
    return PhaseStats(
        name=name,
        n=n,
        mean=float(np.mean(x)),
        std=std,
        sem=std / math.sqrt(n) if n > 1 else float("nan"),
        median=float(np.median(x)),
        p99=float(np.percentile(x, 99)),
        r1=r1,
        min=float(np.min(x)),
        max=float(np.max(x)),
    )


def _check_table(table, columns: Sequence[str] = PHASES) -> pd.DataFrame:
    if not isinstance(table, pd.DataFrame):
        raise ParameterError(f"table must be a pandas DataFrame (the avalanche table), not {type(table).__name__}")
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise ParameterError(
            f"table lacks the column(s) {', '.join(missing)}; an avalanche table has {', '.join(PHASES)}"
        )
    if len(table) == 0:
        raise ParameterError("table is empty: there are no avalanches to analyse")
    return table


def _table_omega(table: pd.DataFrame) -> float | None:
    """The constant drive of a table (its ``omega_B`` column), ``None`` if absent or not constant."""
    if "omega_B" not in table.columns:
        return None
    w = table["omega_B"].to_numpy(dtype=float)
    w = w[np.isfinite(w)]
    if w.size == 0:
        return None
    lo, hi = float(w.min()), float(w.max())
    if hi - lo > 1e-9 * max(abs(hi), 1e-300):
        return None
    return float(w[0])  # constant column: the first value is exact (a mean would round)


def _tau_a_check(table: pd.DataFrame, omega: float, model: DrumModel, tau_a: PhaseStats) -> dict:
    """``<tau_A>`` against ``(theta_m - theta_r)/omega`` and ``(theta_m - <theta_A>)/omega``.

    ``tau_A`` of row ``i`` is the loading that starts at the stop of row ``i - 1``,
    so the stop-angle prediction averages ``theta_A`` over the rows followed by a
    measured ``tau_A``. Its error combines the two standard errors as if independent
    (the correlation of ``tau_A[i]`` with ``theta_A[i-1]`` only makes it smaller);
    the paired difference ``tau_A[i] - (theta_m - theta_A[i-1])/omega`` gives the
    sharper test and is reported too.
    """
    paper = (model.theta_m - model.theta_r) / omega
    out: dict = {
        "omega": omega,
        "measured_mean": tau_a.mean,
        "measured_sem": tau_a.sem,
        "n": tau_a.n,
        "paper": paper,
        "paper_formula": "(theta_m - theta_r) / omega",
        "paper_z": (tau_a.mean - paper) / tau_a.sem if tau_a.sem > 0 else float("nan"),
        "paper_rel_dev": (tau_a.mean - paper) / paper,
    }
    nan = float("nan")
    out.update(stop_angle=nan, stop_angle_err=nan, stop_angle_z=nan, paired_diff=nan, paired_diff_sem=nan, paired_z=nan)
    out["stop_angle_formula"] = "(theta_m - <theta_A>) / omega"
    if "theta_A" not in table.columns or len(table) < 2:
        return out
    ta = table["tau_A"].to_numpy(dtype=float)[1:]
    th_prev = table["theta_A"].to_numpy(dtype=float)[:-1]
    ok = np.isfinite(ta) & np.isfinite(th_prev)
    if ok.sum() < 2:
        return out
    ta, th_prev = ta[ok], th_prev[ok]
    n = ta.size
    pred_i = (model.theta_m - th_prev) / omega
    stop = float(np.mean(pred_i))
    stop_err = float(np.std(pred_i, ddof=1) / math.sqrt(n))
    mean_a = float(np.mean(ta))
    sem_a = float(np.std(ta, ddof=1) / math.sqrt(n))
    err = math.hypot(sem_a, stop_err)
    diff = ta - pred_i
    d_sem = float(np.std(diff, ddof=1) / math.sqrt(n))
    out.update(
        stop_angle=stop,
        stop_angle_err=stop_err,
        stop_angle_z=(mean_a - stop) / err if err > 0 else nan,
        paired_diff=float(np.mean(diff)),
        paired_diff_sem=d_sem,
        paired_z=float(np.mean(diff)) / d_sem if d_sem > 0 else nan,
        theta_A_mean=float(np.mean(th_prev)),
    )
    return out


def phase_statistics(table: pd.DataFrame, *, omega: float | None = None, model: DrumModel | None = None) -> dict:
    """Summary statistics of the four phase durations and the ``<tau_A>`` check.

    Parameters
    ----------
    table : pandas.DataFrame
        An avalanche table (columns ``tau_A .. tau_D``; ``theta_A`` and ``omega_B``
        are used when present). NaN values (the first row's ``tau_A``) are ignored.
    omega : float, optional
        The constant drive. Default: the table's ``omega_B`` when it is constant;
        without either, the ``<tau_A>`` check is left out.
    model : DrumModel, optional
        For ``theta_m`` and ``theta_r`` (default parameters if omitted).

    Returns
    -------
    dict
        ``{"tau_A": PhaseStats, ..., "tau_D": PhaseStats, "tau_A_check": dict | None}``.
        ``tau_A_check`` holds the measured ``<tau_A>`` and its standard error beside
        the paper's ``(theta_m - theta_r)/omega`` and the stop-angle prediction
        ``(theta_m - <theta_A>)/omega`` (keys ``paper``, ``paper_z``, ``stop_angle``,
        ``stop_angle_err``, ``stop_angle_z``, ``paired_diff``, ``paired_diff_sem``,
        ``paired_z``): ``z`` is (measured - predicted) / combined error.

    Raises
    ------
    ParameterError
        If ``table`` is not a non-empty DataFrame with the phase columns.

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"tau_A": [float("nan"), 2.0, 4.0], "tau_B": [1.0, 2.0, 3.0],
    ...                   "tau_C": [1.0, 1.0, 1.0], "tau_D": [3.0, 2.0, 1.0]})
    >>> phase_statistics(t)["tau_A"].mean
    3.0
    """
    table = _check_table(table)
    model = DrumModel() if model is None else model
    if not isinstance(model, DrumModel):
        raise ParameterError("model must be a DrumModel")
    out: dict = {name: _phase_stats(name, table[name].to_numpy(dtype=float)) for name in PHASES}
    if omega is None:
        omega = _table_omega(table)
    else:
        omega = check_finite("omega", omega, positive=True)
    out["tau_A_check"] = None
    if omega is not None and omega > 0 and out["tau_A"].n > 1:
        out["tau_A_check"] = _tau_a_check(table, omega, model, out["tau_A"])
    return out
