"""``omega_plus`` and ``omega_minus`` over start offsets spread over one avalanche period.

:func:`offset_spread` runs the same ramp from ``n`` phases of the avalanche cycle at
``omega_low``; :class:`OffsetSpread` holds the values, their spread and its bound
``rate x t_cycle``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ... import paper
from ...io import to_jsonable as _json
from ...model import DrumModel, ParameterError, check_count
from ...protocol import check_ramp
from .._checks import check_model as _check_model
from .ramp import ramp_hysteresis
from .references import avalanche_period


@dataclass(frozen=True)
class OffsetSpread:
    """``omega_plus`` and ``omega_minus`` over start offsets spread over one avalanche period.

    Parameters
    ----------
    rate, noise, period : float
        ``period`` is the B-to-B interval at ``omega_low`` (the offsets are ``k period / n``).
    offsets, omega_plus, omega_minus, omega_prev, t_cycle : tuple of float
        Per offset.
    spread : float
        ``max - min`` of ``omega_plus``.
    bound : float
        ``rate x max(t_cycle)``: with ``D0 = 0`` the fate of an avalanche depends on
        ``omega_B`` only, successive ``omega_B`` are ``rate x t_cycle`` apart, so
        ``omega_plus`` lies in ``[omega_*, omega_* + rate t_cycle)`` for every offset.
    threshold_bracket : tuple of float
        ``(max omega_prev, min omega_plus)``: brackets the continuation threshold ``omega_*``
        (consistent when the first is below the second).

    Examples
    --------
    >>> s = offset_spread(rate=1e-8, n_offsets=2)
    >>> len(s.offsets), round(s.period, 1)
    (2, 967.3)
    """

    rate: float
    noise: float
    period: float
    offsets: tuple[float, ...]
    omega_plus: tuple[float, ...]
    omega_minus: tuple[float, ...]
    omega_prev: tuple[float, ...]
    t_cycle: tuple[float, ...]
    spread: float
    bound: float
    threshold_bracket: tuple[float, float]

    def to_dict(self) -> dict:
        """JSON-safe dictionary.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> offset_spread(rate=1e-8, n_offsets=2).to_dict()["offsets"][0]
        0.0
        """
        return _json(dict(self.__dict__))


def offset_spread(
    model: DrumModel | None = None,
    rate: float = 1e-9,
    n_offsets: int = 5,
    noise: float = 0.0,
    seed: int = 0,
    omega_low: float = paper.RAMP_LOW,
    omega_high: float = paper.RAMP_HIGH,
    rtol: float | None = None,
    dt: float | None = None,
) -> OffsetSpread:
    """Run the ramp for ``n_offsets`` start offsets ``k T / n`` (``T`` the period at ``omega_low``).

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    rate : float
        ``|d omega / dt| > 0``.
    n_offsets : int
        Start offsets ``k T / n``, ``k = 0 .. n - 1``.
    noise : float
        ``D0 >= 0``.
    seed : int
        Noise seed.
    omega_low, omega_high : float
        The ramp's ends, ``0 <= omega_low < omega_high``.
    rtol, dt : float, optional
        Solver accuracy (:func:`ramp_hysteresis`).

    Returns
    -------
    OffsetSpread
        ``omega_plus``, ``omega_minus`` per offset and their spread.

    Raises
    ------
    ParameterError
        For bad ramp settings (:func:`ramp_hysteresis`), ``n_offsets < 1``, or an ``omega_low`` in the
        continuous regime (no period).

    Examples
    --------
    >>> s = offset_spread(rate=1e-8, n_offsets=2)
    >>> [round(w, 7) for w in s.omega_minus]
    [0.0004556, 0.0004556]
    """
    model = _check_model(model)
    n_offsets = check_count("n_offsets", n_offsets, 1)
    check_ramp(rate, noise, omega_low, omega_high, 0.0)
    period = avalanche_period(model, omega_low)
    if not math.isfinite(period):
        raise ParameterError(f"omega_low = {omega_low:g} is in the continuous regime: no avalanche period")
    seeds = np.random.SeedSequence(seed).spawn(n_offsets)
    offs = tuple(float(period * k / n_offsets) for k in range(n_offsets))
    res = [
        ramp_hysteresis(model, rate, noise, seeds[k], omega_low, omega_high, offs[k], dt=dt, rtol=rtol)
        for k in range(n_offsets)
    ]
    wp = np.array([r.omega_plus for r in res])
    wm = np.array([r.omega_minus for r in res])
    prev = np.array([r.transitions.omega_prev for r in res])
    cyc = np.array([r.transitions.t_cycle for r in res])
    with np.errstate(invalid="ignore"):
        spread = float(np.nanmax(wp) - np.nanmin(wp)) if np.any(np.isfinite(wp)) else math.nan
        bound = float(rate * np.nanmax(cyc)) if np.any(np.isfinite(cyc)) else math.nan
        brk = (
            float(np.nanmax(prev)) if np.any(np.isfinite(prev)) else math.nan,
            float(np.nanmin(wp)) if np.any(np.isfinite(wp)) else math.nan,
        )
    return OffsetSpread(
        rate=float(rate),
        noise=float(noise),
        period=period,
        offsets=offs,
        omega_plus=tuple(wp.tolist()),
        omega_minus=tuple(wm.tolist()),
        omega_prev=tuple(prev.tolist()),
        t_cycle=tuple(cyc.tolist()),
        spread=spread,
        bound=bound,
        threshold_bracket=brk,
    )
