"""Noise-robust ``omega_+`` and ``omega_-`` from the fraction of time the pile is stuck.

:func:`stuck_fraction_transitions` integrates the stuck time of each branch of a ramp,
weighted by the stuck fraction of the noise-free cycle at fixed ``omega``
(:func:`_stuck_reference`, cached and read-only).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pandas as pd

from ...model import DrumModel
from ...simulation import simulate

#: Drives of the deterministic cycle's stuck fraction, as fractions of ``[omega_low, omega_c]``.
_STUCK_GRID = 12


@functools.lru_cache(maxsize=16)
def _stuck_reference(model: DrumModel, omega_low: float) -> tuple[np.ndarray, np.ndarray] | None:
    """``(omega, g)``: the stuck fraction ``tau_A / period`` of the noise-free cycle at fixed ``omega``.

    On ``omega_low ... omega_c`` (the last point from the avalanche at the lower end of
    the ``omega_c`` bracket). ``None`` if ``omega_low`` is not below ``omega_c``. The arrays are
    read-only (cached, shared by every caller).
    """
    from ..slowdown import omega_c

    crit = omega_c(model)
    wc = crit.omega_c
    if not omega_low < wc:
        return None
    ws = omega_low + (wc - omega_low) * (1.0 - np.geomspace(1.0, 1e-6, _STUCK_GRID))
    g = []
    for w in ws[:-1]:
        run = simulate(model, omega=float(w), avalanches=3)
        row = run.avalanches.iloc[-1]
        g.append(row["tau_A"] / (row["tau_A"] + row["tau_B"] + row["tau_C"] + row["tau_D"]))
    a = crit.at_lo
    tau_a = (model.theta_m - a.theta_A) / crit.lo
    g.append(tau_a / (tau_a + a.slip_duration))
    g = np.asarray(g, float)
    # the cache hands the same arrays to every caller: read-only, so that none can change them for the others
    ws.setflags(write=False)
    g.setflags(write=False)
    return ws, g


def stuck_fraction_transitions(
    model: DrumModel,
    samples: pd.DataFrame,
    t0: float,
    t_turn: float,
    t_end: float,
    omega_low: float,
    omega_high: float,
    rate: float,
) -> tuple[float, float]:
    """Noise-robust ``omega_+`` and ``omega_-`` from the fraction of time stuck (``v = 0``).

    With ``s(t) = 1`` while the pile is stuck and ``g(omega)`` the stuck fraction
    ``tau_A / period`` of the noise-free avalanche cycle at fixed ``omega`` (held at its
    value at ``omega_c`` above ``omega_c``)::

        omega_+^f = omega_low + ∫_up   s(t) / g(omega(t)) |d omega|,
        omega_-^f = omega_low + ∫_down s(t) / g(omega(t)) |d omega|.

    A branch that is intermittent below some ``omega_*`` and continuous above gives
    ``omega_low + (omega_* - omega_low)``, i.e. ``omega_*``: at ``D0 = 0`` these are the
    event-based ``omega_+`` and ``omega_-`` to within a period's worth of drive. They use
    every stuck interval of the ramp, not one first event, so with noise they measure
    where the flow is continuous on average; ``omega_+^f - omega_-^f`` is the loop's
    area in the plane (``omega``, stuck fraction / ``g``). A branch with no continuous
    flow gives about ``omega_high`` or more (with strong noise the pile may be stuck a
    larger share of the time than in the noise-free cycle); the values are not clipped,
    so that the width stays the area. The boundary cycles bias both by up to
    ``rate x period`` (the same way, so the width much less).

    Parameters
    ----------
    model : DrumModel
        The parameters.
    samples : pandas.DataFrame
        Trajectory samples ``t, v, theta, omega`` of the ramp.
    t0 : float
        Start of the up ramp.
    t_turn : float
        Time of ``omega_high``.
    t_end : float
        End of the down ramp.
    omega_low, omega_high : float
        The ramp's ends, ``0 <= omega_low < omega_high``.
    rate : float
        ``|d omega / dt|``.

    Returns
    -------
    (float, float)
        ``NaN`` without samples or when ``omega_low`` is not intermittent.

    Examples
    --------
    >>> from drumflow.analysis.hysteresis import ramp_hysteresis
    >>> r = ramp_hysteresis(rate=1e-8)
    >>> w = stuck_fraction_transitions(r.model, r.samples, 0.0, r.t_turn, r.t_end, r.omega_low, r.omega_high, r.rate)
    >>> [round(x, 7) for x in w]
    [0.0004811, 0.0004598]
    """
    ref = _stuck_reference(model, float(omega_low))
    if ref is None or samples is None or len(samples) < 2:
        return math.nan, math.nan
    ws, g = ref
    t = samples["t"].to_numpy(float)
    v = samples["v"].to_numpy(float)
    w = samples["omega"].to_numpy(float)
    # each sample stands for the interval up to the next one (uniform sampling)
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    weight = (v <= 0.0) * dt / np.interp(w, ws, g)
    up = (t >= t0) & (t < t_turn)
    down = (t >= t_turn) & (t < t_end)
    plus = omega_low + rate * float(np.sum(weight[up]))
    minus = omega_low + rate * float(np.sum(weight[down]))
    return plus, minus
