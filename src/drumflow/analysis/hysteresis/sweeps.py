"""Tables of ramps: ``omega_plus`` and ``omega_minus`` over rates and noises, and over solver settings.

:func:`ramp_sweep` runs every ``(rate, noise)`` (start offsets at ``D0 = 0``, seeds with
noise); :func:`tolerance_sensitivity` runs the same ramps at several ``rtol`` and ``dt``.
Both return one row per ramp.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from ... import paper
from ...model import DrumModel, ParameterError, check_finite
from .._checks import check_model as _check_model
from .ramp import ramp_hysteresis
from .references import avalanche_period


def ramp_sweep(
    model: DrumModel | None = None,
    rates: Any = (1e-10, 1e-9, 1e-8),
    noises: Any = (0.0, 1e-9, 1e-8),
    n_offsets: int = 3,
    n_seeds: int = 2,
    seed: int = 0,
    omega_low: float = paper.RAMP_LOW,
    omega_high: float = paper.RAMP_HIGH,
    rtol: float | None = None,
    dt: float | None = None,
) -> pd.DataFrame:
    """``omega_plus`` and ``omega_minus`` for every ``(rate, noise)``.

    With ``D0 = 0`` each rate is run for ``n_offsets`` start offsets over one period
    (:func:`offset_spread`); with ``D0 > 0`` for ``n_seeds`` independent seeds at
    offset 0 (the noise randomises the phase).

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    rates : array_like of float
        Ramp rates.
    noises : array_like of float
        Noise intensities ``D0 >= 0``.
    n_offsets : int
        Start offsets per rate at ``D0 = 0``.
    n_seeds : int
        Seeds per ``(rate, noise)`` at ``D0 > 0``.
    seed : int
        Base seed of the noisy ramps.
    omega_low, omega_high : float
        The ramp's ends, ``0 <= omega_low < omega_high``.
    rtol, dt : float, optional
        Solver accuracy (:func:`ramp_hysteresis`).

    Returns
    -------
    DataFrame
        One row per ramp: ``rate, noise, offset, replica, omega_plus, omega_minus,
        omega_prev, t_cycle, omega_plus_seen, omega_plus_frac, omega_minus_frac
        (:func:`stuck_fraction_transitions`), became_continuous, stopped, n_up,
        samples_consistent, straddling, elapsed_s``.

    Raises
    ------
    ParameterError
        For a rate ``<= 0``, a noise ``< 0``, or an ``omega_low`` in the continuous regime.

    Examples
    --------
    >>> sw = ramp_sweep(rates=[1e-8], noises=[0.0], n_offsets=1)
    >>> len(sw), round(float(sw["omega_plus"].iloc[0]), 7)
    (1, 0.0004737)
    """
    model = _check_model(model)
    rates = np.atleast_1d(np.asarray(rates, dtype=float))
    noises = np.atleast_1d(np.asarray(noises, dtype=float))
    for r in rates:
        check_finite("rate", r, positive=True)
    for d in noises:
        check_finite("noise", d, nonneg=True)
    period = avalanche_period(model, omega_low)
    if not math.isfinite(period):
        raise ParameterError(f"omega_low = {omega_low:g} is in the continuous regime: no avalanche period")
    root = np.random.SeedSequence(seed)
    rows = []
    for d in noises:
        for r in rates:
            if d == 0.0:
                jobs = [(period * k / n_offsets, None, k) for k in range(n_offsets)]
            else:
                jobs = [(0.0, ss, k) for k, ss in enumerate(root.spawn(n_seeds))]
            for off, ss, k in jobs:
                res = ramp_hysteresis(model, r, d, ss, omega_low, omega_high, off, dt=dt, rtol=rtol)
                tr = res.transitions
                rows.append(
                    {
                        "rate": float(r),
                        "noise": float(d),
                        "offset": off,
                        "replica": k,
                        "omega_plus": tr.omega_plus,
                        "omega_minus": tr.omega_minus,
                        "omega_prev": tr.omega_prev,
                        "t_cycle": tr.t_cycle,
                        "omega_plus_seen": tr.omega_plus_seen,
                        "omega_plus_frac": res.omega_plus_frac,
                        "omega_minus_frac": res.omega_minus_frac,
                        "became_continuous": tr.became_continuous,
                        "stopped": tr.stopped,
                        "n_up": tr.n_up,
                        "samples_consistent": tr.samples_consistent,
                        "straddling": tr.straddling,
                        "elapsed_s": res.elapsed,
                    }
                )
    return pd.DataFrame(rows)


def tolerance_sensitivity(
    model: DrumModel | None = None,
    rates: Any = (1e-10, 1e-9),
    rtols: Any = (1e-8, 1e-10, 1e-12),
    dts: Any = (0.1, 0.05, 0.025),
    noises: Any = (0.0, 1e-9),
    n_seeds: int = 2,
    seed: int = 0,
    omega_low: float = paper.RAMP_LOW,
    omega_high: float = paper.RAMP_HIGH,
) -> pd.DataFrame:
    """``omega_plus`` and ``omega_minus`` against the solver's accuracy.

    ``D0 = 0``: the adaptive solver at each ``rtol`` (``atol = rtol/100``), and the
    fixed-step Heun scheme without noise at each ``dt``. ``D0 > 0``: Heun at each
    ``dt`` for ``n_seeds`` seeds, the same seeds at every ``dt``.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    rates : array_like of float
        Ramp rates.
    rtols : array_like of float
        Tolerances of the adaptive solver.
    dts : array_like of float
        Steps of the Heun scheme.
    noises : array_like of float
        Noise intensities (``0`` runs both solvers).
    n_seeds : int
        Seeds per noisy setting.
    seed : int
        Base seed.
    omega_low, omega_high : float
        The ramp's ends, ``0 <= omega_low < omega_high``.

    Returns
    -------
    DataFrame
        ``rate, noise, method, rtol, dt, replica, omega_plus, omega_minus, elapsed_s``.

    Raises
    ------
    ParameterError
        If ``model`` is not a DrumModel, or for bad ramp settings.

    Examples
    --------
    >>> t = tolerance_sensitivity(rates=[1e-8], rtols=[1e-8], dts=[0.1], noises=[0.0])
    >>> sorted(t["method"].tolist())
    ['dopri5', 'heun']
    """
    model = _check_model(model)
    rows = []
    for r in np.atleast_1d(np.asarray(rates, float)):
        for d in np.atleast_1d(np.asarray(noises, float)):
            jobs: list[tuple[str, float, float, Any, int]] = []
            if d == 0.0:
                jobs += [("dopri5", float(tol), math.nan, None, 0) for tol in np.atleast_1d(rtols)]
                jobs += [("heun", math.nan, float(h), None, 0) for h in np.atleast_1d(dts)]
            else:
                ss = np.random.SeedSequence(seed).spawn(n_seeds)
                jobs += [("heun", math.nan, float(h), ss[k], k) for h in np.atleast_1d(dts) for k in range(n_seeds)]
            for meth, tol, h, s, k in jobs:
                res = ramp_hysteresis(
                    model,
                    float(r),
                    float(d),
                    s,
                    omega_low,
                    omega_high,
                    rtol=None if meth == "heun" else tol,
                    dt=None if meth == "dopri5" else h,
                    method=meth,
                )
                rows.append(
                    {
                        "rate": float(r),
                        "noise": float(d),
                        "method": meth,
                        "rtol": tol,
                        "dt": h,
                        "replica": k,
                        "omega_plus": res.omega_plus,
                        "omega_minus": res.omega_minus,
                        "elapsed_s": res.elapsed,
                    }
                )
    return pd.DataFrame(rows)
