"""The scan of the ramp rate at ``D0 = 0`` for the paper's ``omega_+`` and ``omega_-``.

:func:`paper_match` averages a deterministic :func:`.sweeps.ramp_sweep` over start offsets
per rate and finds the rate closest to :data:`drumflow.paper.OMEGA_PLUS` and
:data:`drumflow.paper.OMEGA_MINUS`; :class:`PaperMatch` is the result. (Named ``paper_scan``,
not ``paper``: :mod:`drumflow.paper`, the paper's numbers, is imported here as ``paper``.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from ... import paper
from ...io import to_jsonable as _json
from ...model import DrumModel, ParameterError
from .._checks import check_model as _check_model
from .sweeps import ramp_sweep


@dataclass(frozen=True)
class PaperMatch:
    """How well some ramp rate reproduces the paper's ``omega_+`` and ``omega_-`` (:mod:`drumflow.paper`) at ``D0 = 0``.

    Two readings of ``omega_+`` are scored against the paper: the project's
    definition (``omega`` at B of the continuous episode) and ``omega_plus_seen``
    (``omega`` when that episode has outlasted every earlier avalanche, where a plot of
    ``v(t)`` first shows the flow not stopping). ``omega_-`` is the first stop on the
    way down in both. Values are averaged over the start offsets of each rate.

    Parameters
    ----------
    rate, omega_plus, omega_minus, residual_plus, residual_minus : float
        Best rate of the grid for the definition (least ``d_plus^2 + d_minus^2``,
        ``d`` = model minus paper), its values and residuals.
    seen_rate, seen_omega_plus, seen_omega_minus, seen_residual_plus, seen_residual_minus : float
        The same for the ``omega_plus_seen`` reading.
    rate_minus_only : float
        Rate at which ``omega_minus`` alone equals the paper's value (log-interpolated
        on the grid; ``NaN`` if not bracketed).
    omega_plus_at_rate_minus, seen_at_rate_minus : float
        Both readings of ``omega_+`` at ``rate_minus_only`` (interpolated).
    omega_plus_max : float
        Largest ``omega_plus`` of any single ramp of the scan (any offset).
    rates : tuple of float
        The scanned grid (rates with at least one avalanche before the transition).
    table : DataFrame
        Per rate: mean, min and max of ``omega_plus``, mean ``omega_minus`` and ``omega_plus_seen``.

    Examples
    --------
    >>> pm = paper_match(rates=[1e-8], n_offsets=1)
    >>> pm.rate, len(pm.table)
    (1e-08, 1)
    """

    rate: float
    omega_plus: float
    omega_minus: float
    residual_plus: float
    residual_minus: float
    seen_rate: float
    seen_omega_plus: float
    seen_omega_minus: float
    seen_residual_plus: float
    seen_residual_minus: float
    rate_minus_only: float
    omega_plus_at_rate_minus: float
    seen_at_rate_minus: float
    omega_plus_max: float
    rates: tuple[float, ...]
    table: pd.DataFrame = field(repr=False)

    def to_dict(self) -> dict:
        """JSON-safe dictionary (the per-rate table as a list of records).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> paper_match(rates=[1e-8], n_offsets=1).to_dict()["rate"]
        1e-08
        """
        d = dict(self.__dict__)
        d["paper_omega_plus"] = paper.OMEGA_PLUS
        d["paper_omega_minus"] = paper.OMEGA_MINUS
        return _json(d)


def _best(rates: np.ndarray, plus: np.ndarray, minus: np.ndarray) -> tuple[float, float, float, float, float]:
    """Grid point minimising the squared residuals to the paper: ``(rate, plus, minus, d_plus, d_minus)``."""
    dp, dm = plus - paper.OMEGA_PLUS, minus - paper.OMEGA_MINUS
    cost = np.where(np.isfinite(dp + dm), dp**2 + dm**2, np.inf)
    if not np.any(np.isfinite(cost)):
        return (math.nan,) * 5
    i = int(np.argmin(cost))
    return float(rates[i]), float(plus[i]), float(minus[i]), float(dp[i]), float(dm[i])


def paper_match(
    model: DrumModel | None = None,
    rates: Any = None,
    n_offsets: int = 3,
    omega_low: float = paper.RAMP_LOW,
    omega_high: float = paper.RAMP_HIGH,
    sweep: pd.DataFrame | None = None,
) -> PaperMatch:
    """Scan the ramp rate at ``D0 = 0`` for the paper's ``omega_+`` and ``omega_-``.

    Parameters
    ----------
    rates : array_like, optional
        Grid of rates (default 12 log-spaced in ``[1e-10, 3e-8]``).
    n_offsets : int
        Start offsets per rate.
    sweep : DataFrame, optional
        Reuse :func:`ramp_sweep` rows (those with ``noise == 0``) instead of running.
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    omega_low, omega_high : float
        The ramp's ends, ``0 <= omega_low < omega_high``.

    Returns
    -------
    PaperMatch
        The best-matching rate and the per-rate table.

    Raises
    ------
    ParameterError
        If ``model`` is not a DrumModel or no ramp had an avalanche before its transition.

    Examples
    --------
    >>> pm = paper_match(rates=[1e-8], n_offsets=1)
    >>> pm.table["rate"].tolist()
    [1e-08]
    """
    model = _check_model(model)
    if sweep is None:
        rates = np.geomspace(1e-10, 3e-8, 12) if rates is None else np.asarray(rates, float)
        sweep = ramp_sweep(model, rates, (0.0,), n_offsets=n_offsets, omega_low=omega_low, omega_high=omega_high)
    d = sweep[(sweep["noise"] == 0.0) & (sweep["n_up"] > 0)]
    if d.empty:
        raise ParameterError("paper_match: no deterministic ramp with an avalanche before the transition")
    g = d.groupby("rate")
    tab = pd.DataFrame(
        {
            "omega_plus": g["omega_plus"].mean(),
            "omega_plus_min": g["omega_plus"].min(),
            "omega_plus_max": g["omega_plus"].max(),
            "omega_minus": g["omega_minus"].mean(),
            "omega_plus_seen": g["omega_plus_seen"].mean(),
        }
    ).reset_index()
    r = tab["rate"].to_numpy(float)
    wp, wm, ws = (tab[c].to_numpy(float) for c in ("omega_plus", "omega_minus", "omega_plus_seen"))
    best = _best(r, wp, wm)
    seen = _best(r, ws, wm)
    # omega_minus falls with the rate: bracket the paper's value and interpolate in log rate
    rm = wpm = wsm = math.nan
    dm = wm - paper.OMEGA_MINUS
    lr = np.log(r)
    for j in range(len(tab) - 1):
        a, b = dm[j], dm[j + 1]
        if np.isfinite(a) and np.isfinite(b) and a * b <= 0 and a != b:
            x = a / (a - b)
            rm = float(np.exp(lr[j] + x * (lr[j + 1] - lr[j])))
            wpm = float(wp[j] + x * (wp[j + 1] - wp[j]))
            wsm = float(ws[j] + x * (ws[j + 1] - ws[j]))
            break
    return PaperMatch(
        rate=best[0],
        omega_plus=best[1],
        omega_minus=best[2],
        residual_plus=best[3],
        residual_minus=best[4],
        seen_rate=seen[0],
        seen_omega_plus=seen[1],
        seen_omega_minus=seen[2],
        seen_residual_plus=seen[3],
        seen_residual_minus=seen[4],
        rate_minus_only=rm,
        omega_plus_at_rate_minus=wpm,
        seen_at_rate_minus=wsm,
        omega_plus_max=float(d["omega_plus"].max()),
        rates=tuple(r.tolist()),
        table=tab,
    )
