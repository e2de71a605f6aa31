"""Fixed-``omega`` references of the ramps at ``D0 = 0``: the avalanche period, ``omega_c``, the Hopf point.

:func:`avalanche_period` (the B-to-B interval that sets the ``rate x period`` spread of
``omega_plus``), :func:`fixed_omega_limit` (the end of the intermittent regime, from
:func:`drumflow.analysis.slowdown.omega_c`) and :func:`_hopf` (``omega_H`` and the slope
``s`` of the delayed loss of stability, from :func:`drumflow.analysis.steady.hopf_point`).
"""

from __future__ import annotations

import math

from ... import paper
from ...model import DrumModel, ParameterError, check_finite
from ...simulation import simulate
from .._checks import check_model as _check_model


def avalanche_period(model: DrumModel | None, omega: float) -> float:
    """B-to-B interval of the periodic avalanches at fixed ``omega`` (``D0 = 0``).

    Measured on the second cycle (the first starts from ``theta_r``, not from a stop).
    ``NaN`` if the flow is continuous at this ``omega``.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    omega : float
        The fixed drive, ``> 0``.

    Returns
    -------
    float
        The period (time from one onset B to the next); ``NaN`` for continuous flow.

    Raises
    ------
    ParameterError
        If ``model`` is not a DrumModel or ``omega`` is not finite and positive.

    Examples
    --------
    >>> round(avalanche_period(DrumModel(), 3e-4), 2)
    875.94
    """
    model = _check_model(model)
    omega = check_finite("omega", omega, positive=True)
    run = simulate(model, omega=omega, avalanches=3)
    if run.regime == "continuous" or len(run.avalanches) < 3:
        return math.nan
    tb = run.avalanches["t_B"].to_numpy(float)
    return float(tb[2] - tb[1])


def fixed_omega_limit(
    model: DrumModel | None = None,
    lo: float = paper.RAMP_LOW,
    hi: float = paper.RAMP_HIGH,
    xtol: float | None = None,
) -> tuple[float, float]:
    """Bracket ``(w_lo, w_hi)`` of the end of the intermittent regime at fixed ``omega``, ``D0 = 0``.

    The bisection bracket of :func:`drumflow.analysis.slowdown.omega_c`, the one
    computation of this end in the package (its midpoint is the ``omega_c`` of
    ``drumflow slowdown`` and ``drumflow steady``; its uncertainty, ``~2e-16``, is
    ``omega_c(model).uncertainty``). ``xtol`` is accepted for compatibility and ignored.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    lo, hi : float
        Where ``omega_c`` must lie (a check).
    xtol : float, optional
        Ignored (compatibility).

    Returns
    -------
    tuple of float
        ``(w_lo, w_hi)``, intermittent at ``w_lo``, continuous at ``w_hi``.

    Raises
    ------
    ParameterError
        If ``omega_c`` does not lie in ``[lo, hi]``.

    Examples
    --------
    >>> lo, hi = fixed_omega_limit(DrumModel())
    >>> round(lo, 10), hi - lo < 1e-14
    (0.0004741227, True)
    """
    from ..slowdown import omega_c

    model = _check_model(model)
    lo = check_finite("lo", lo, positive=True)
    hi = check_finite("hi", hi, positive=True)
    if xtol is not None:
        check_finite("xtol", xtol, positive=True)
    crit = omega_c(model)
    if not (hi > lo and lo < crit.lo and crit.hi < hi):
        raise ParameterError(f"[lo, hi] = [{lo:g}, {hi:g}] does not bracket the end of the intermittent regime")
    return float(crit.lo), float(crit.hi)


def _hopf(model: DrumModel) -> tuple[float, float]:
    """Hopf point and the slope ``s = -d Re(lambda)/d omega`` there (from :func:`.steady.hopf_point`)."""
    from ..steady import hopf_point

    h = hopf_point(model)
    return float(h.omega_hopf), float(-h.trace_slope / 2.0)
