"""The stopping avalanche cycle at a fixed drive: its extent, and the drive where it ends.

:func:`cycle_extent` measures the last full cycle of a run from rest (:class:`CycleExtent`);
:func:`find_cycle_end` is the largest fixed drive at which the avalanches still stop, the
one ``omega_c`` of :func:`drumflow.analysis.slowdown.omega_c`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...limits import default_max_slip
from ...model import DrumModel, ParameterError, check_count, check_finite
from ...simulation import simulate
from .._checks import check_model as _check_model


@dataclass(frozen=True)
class CycleExtent:
    """Range of ``v`` and ``theta`` over one full avalanche cycle (loading + avalanche).

    The cycle is the last one of a run from rest, from the previous stop to the
    last avalanche's stop. ``v_max`` is the avalanche table's ``v_peak``;
    ``theta_max`` is ``theta_B``; the minima come from the samples.

    Parameters
    ----------
    omega : float
        The fixed drive.
    v_min, v_max : float
        Range of ``v`` over the cycle (``v_min = 0``: the pile stops).
    theta_min, theta_max : float
        Range of ``theta`` over the cycle.
    period : float
        Duration of the cycle (loading + avalanche).

    Examples
    --------
    >>> c = cycle_extent(DrumModel(), 3e-4)
    >>> c.v_min, round(c.theta_max, 4), round(c.period, 1)
    (0.0, 0.7907, 875.9)
    """

    omega: float
    v_min: float
    v_max: float
    theta_min: float
    theta_max: float
    period: float


def cycle_extent(
    model: DrumModel | None,
    omega: float,
    *,
    n_avalanches: int = 3,
    sample_every: float = 0.1,
    max_slip: float | None = None,
) -> CycleExtent | None:
    """The avalanche cycle's extent at fixed ``omega``, or None if the run ends in continuous flow.

    Runs :func:`drumflow.simulate` from rest at ``theta_r`` (deterministic, adaptive)
    for ``n_avalanches`` (``>= 2``: the first avalanche is a transient). The extremes
    of ``theta`` are read off samples every ``sample_every``; near them ``theta' = 0``,
    so the error is ``~ rho |v'| sample_every^2 / 8`` (``~1e-7`` at the default 0.1).

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    omega : float
        The fixed drive, ``> 0``.
    n_avalanches : int
        Avalanches of the run, ``>= 2``.
    sample_every : float
        Sampling interval of the run.
    max_slip : float, optional
        Continuous-flow criterion of :func:`drumflow.simulate`.

    Returns
    -------
    CycleExtent or None
        The extent of the last cycle; None for continuous flow.

    Raises
    ------
    ParameterError
        For a bad model, an ``omega`` that is not finite and positive, or ``n_avalanches < 2``.

    Examples
    --------
    >>> cycle_extent(DrumModel(), 3e-4).v_min, cycle_extent(DrumModel(), 9e-4)
    (0.0, None)
    """
    model = _check_model(model)
    omega = check_finite("omega", omega, positive=True)
    n_avalanches = check_count("n_avalanches", n_avalanches, 2)
    run = simulate(
        model, omega, avalanches=int(n_avalanches), sample_every=sample_every, max_slip=_max_slip(model, max_slip)
    )
    if run.regime != "intermittent" or len(run.avalanches) < n_avalanches:
        return None
    row = run.avalanches.iloc[-1]
    t0 = float(row.t_B - row.tau_A)
    t1 = float(row.t_B + row.tau_B + row.tau_C + row.tau_D)
    s = run.samples
    sel = s[(s.t >= t0) & (s.t <= t1)]
    return CycleExtent(
        omega=omega,
        v_min=0.0,
        v_max=float(row.v_peak),
        theta_min=float(min(sel.theta.min(), row.theta_A)),
        theta_max=float(max(sel.theta.max(), row.theta_B)),
        period=t1 - t0,
    )


def _max_slip(model: DrumModel, max_slip: float | None) -> float:
    """Slip duration beyond which a run counts as continuous flow: ``max_slip``, checked, or
    :func:`drumflow.limits.default_max_slip` (``max(2e4, 20 / rho)``)."""
    if max_slip is None:
        return default_max_slip(model)
    return check_finite("max_slip", max_slip, positive=True)


def find_cycle_end(
    model: DrumModel | None = None,
    lo: float | None = None,
    hi: float | None = None,
    *,
    tol: float | None = None,
    n_avalanches: int | None = None,
    max_slip: float | None = None,
) -> float:
    """Largest fixed ``omega`` at which the noise-free avalanches still stop: ``omega_c``.

    The one computation of :func:`drumflow.analysis.slowdown.omega_c` (bisection to a
    relative ``1e-14`` on the avalanche from stick at ``theta_m``, which at ``D0 = 0`` is
    every avalanche of a run from rest), so that ``drumflow steady``, ``drumflow ramp``
    and ``drumflow slowdown`` report the same number; its absolute uncertainty is
    ``omega_c(model).uncertainty`` (about ``2e-16`` at the defaults).

    Parameters
    ----------
    lo, hi : float, optional
        If given, ``omega_c`` must lie in ``(lo, hi)`` (a check, not a start bracket).
    tol, n_avalanches : optional
        Accepted for compatibility and ignored: the value no longer depends on them.
    max_slip : float, optional
        Continuous-flow criterion, passed to ``omega_c``.
    model : DrumModel or None
        Parameters (the paper's defaults if None).

    Returns
    -------
    float
        ``omega_c``.

    Raises
    ------
    ParameterError
        If ``lo >= hi`` or ``omega_c`` lies outside ``(lo, hi)``.

    Examples
    --------
    >>> round(find_cycle_end(DrumModel()), 10)
    0.0004741227
    """
    from ..slowdown import omega_c

    model = _check_model(model)
    if lo is not None:
        lo = check_finite("lo", lo, positive=True)
    if hi is not None:
        hi = check_finite("hi", hi, positive=True)
    if lo is not None and hi is not None and not lo < hi:
        raise ParameterError(f"need lo < hi, got lo = {lo:g}, hi = {hi:g}")
    if tol is not None:
        check_finite("tol", tol, positive=True)
    wc = omega_c(model, max_slip=max_slip).omega_c
    if (lo is not None and not wc > lo) or (hi is not None and not wc < hi):
        raise ParameterError(
            f"the end of the intermittent regime omega_c = {wc:.6g} lies outside [lo, hi] = "
            f"[{lo if lo is not None else 0:g}, {hi if hi is not None else math.inf:g}]"
        )
    return wc
