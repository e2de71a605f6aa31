"""The unstable cycle born at the subcritical Hopf point.

:func:`unstable_cycle` finds it as the fixed point of the return map of the section
``arg z = 0`` in the Hopf coordinate around the stable steady flow (:class:`UnstableCycle`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...model import DrumModel, check_finite
from ...numerics.hopf import hopf_basis
from ...numerics.roots import bisect_predicate
from .._checks import check_model as _check_model
from .branch import steady_branch
from .field import vector_field
from .hopf import HopfPoint, hopf_point


@dataclass(frozen=True)
class UnstableCycle:
    """The unstable periodic orbit born at the subcritical Hopf point (``omega > omega_hopf``).

    Parameters
    ----------
    omega : float
        The fixed drive.
    radius : float
        ``|z|`` where the orbit crosses the section ``arg z = 0``, with
        ``z = <p, x - x*>`` the Hopf coordinate (``<p, q> = 1``, see
        :func:`first_lyapunov_coefficient`).
    radius_normal_form : float
        The normal-form prediction ``sqrt(-mu(omega) / (omega0 l1))``, ``mu = trace / 2``.
    v_min, v_max, theta_min, theta_max : float
        Extent of the orbit.
    period : float
        Period of the cycle.

    Examples
    --------
    >>> m = DrumModel()
    >>> h = hopf_point(m)
    >>> cyc = unstable_cycle(m, h.omega_hopf * (1 + 1e-7), hopf=h)
    >>> cyc.v_min < h.v_hopf < cyc.v_max
    True
    """

    omega: float
    radius: float
    radius_normal_form: float
    v_min: float
    v_max: float
    theta_min: float
    theta_max: float
    period: float


def _return_map(model: DrumModel, omega: float, x0: np.ndarray, q: np.ndarray, p: np.ndarray, period: float):
    """``r -> (r' - r, solution)`` for the first return to the section ``arg z = 0``.

    A trajectory that reaches ``v = 0`` sticks and joins the avalanche cycle: it is
    outside the unstable cycle, so its displacement counts as ``+inf``.
    """
    from scipy.integrate import solve_ivp

    f = vector_field(model, omega)

    def rhs(t, x):
        return f(x)

    def section(t, x):
        return float(np.vdot(p, x - x0).imag)

    section.terminal = True
    section.direction = 1

    def stick(t, x):
        return x[0]

    stick.terminal = True
    opts = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14}

    def disp(r: float, dense: bool = False):
        # solve_ivp's minimum step is nextafter(t) - t, which underflows at t = 0 (harmless)
        with np.errstate(under="ignore"):
            return _disp(r, dense)

    def _disp(r: float, dense: bool):
        start = x0 + 2.0 * (r * q).real  # z = r exactly
        # first half a turn without the section (z starts on it), then up to the next upward crossing
        half = solve_ivp(rhs, (0.0, 0.5 * period), start, events=[stick], **opts)
        if half.t_events[0].size:
            return math.inf, None
        sol = solve_ivp(
            rhs, (half.t[-1], 200.0 * period), half.y[:, -1], events=[section, stick], dense_output=dense, **opts
        )
        if sol.t_events[1].size or not sol.t_events[0].size:
            return math.inf, None
        z1 = np.vdot(p, sol.y_events[0][0] - x0)
        if not z1.real > 0:
            return math.inf, None
        if dense:
            full = solve_ivp(rhs, (0.0, float(sol.t_events[0][0])), start, dense_output=True, **opts)
            return float(z1.real) - r, full
        return float(z1.real) - r, sol

    return disp


def unstable_cycle(model: DrumModel | None, omega: float, *, hopf: HopfPoint | None = None) -> UnstableCycle | None:
    """The unstable (canard) cycle around the stable steady flow, or None where there is none.

    For a subcritical Hopf point the steady flow just above ``omega_hopf`` is a
    stable focus surrounded by an unstable cycle. It is the fixed point ``r*`` of the
    return map of the section ``{arg z = 0}`` (``z`` the Hopf coordinate at this
    ``omega``): the displacement ``P(r) - r`` is negative inside, positive outside
    (orbits outside grow until they stick at ``v = 0``). Bracketed by growing ``r``
    from ``r_nf / 4`` (``r_nf`` the normal-form radius), refined by bisection to
    ``1e-13``, and accepted only if the displacement there is below ``1e-10``
    (otherwise the sign change is the edge of the sticking orbits, not a cycle).
    Orbits are integrated by ``scipy.integrate.solve_ivp`` (DOP853, ``rtol = 1e-12``).

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    omega : float
        The fixed drive, just above ``omega_hopf``.
    hopf : HopfPoint, optional
        The Hopf point (computed if omitted).

    Returns
    -------
    UnstableCycle or None
        The cycle's radius and extent; None where there is none.

    Raises
    ------
    ParameterError
        For a bad model or an ``omega`` that is not finite and positive.

    Examples
    --------
    >>> m = DrumModel()
    >>> h = hopf_point(m)
    >>> cyc = unstable_cycle(m, h.omega_hopf * (1 + 1e-7), hopf=h)
    >>> round(cyc.radius / cyc.radius_normal_form, 3)
    1.0
    """
    model = _check_model(model)
    omega = check_finite("omega", omega, positive=True)
    hopf = hopf_point(model) if hopf is None else hopf
    if omega <= hopf.omega_hopf:
        return None
    br = steady_branch(model, [omega])
    k = int(np.argmax(br.v))
    x0 = np.array([br.v[k], br.theta[k]])
    A = br.jacobian[k]
    if not br.det[k] > 0.25 * br.trace[k] ** 2:
        return None  # not a focus
    lam, q, p = hopf_basis(A)
    if not lam.real < 0:
        return None
    period = 2.0 * math.pi / lam.imag
    r_nf = math.sqrt(-lam.real / (lam.imag * hopf.lyapunov_coefficient)) if hopf.lyapunov_coefficient > 0 else 1e-3
    disp = _return_map(model, omega, x0, q, p, period)
    lo = 0.25 * r_nf
    if not disp(lo)[0] < 0:
        return None
    hi = lo
    while True:
        hi *= 1.5
        if hi > 1.0:
            return None
        d_hi = disp(hi)[0]
        if d_hi >= 0:
            break
        lo = hi
    last = [-1.0]  # the displacement at the inner end of the bracket

    def inside(r: float) -> bool:
        d = disp(r)[0]
        if d < 0:
            last[0] = d
        return d < 0

    lo, hi = bisect_predicate(inside, lo, hi, rtol=1e-13)
    d_lo = last[0]
    if not abs(d_lo) < 1e-10:
        return None
    _, sol = disp(lo, dense=True)
    t1 = float(sol.t[-1])
    tt = np.linspace(0.0, t1, 4001)
    y = sol.sol(tt)
    return UnstableCycle(
        omega=omega,
        radius=float(lo),
        radius_normal_form=float(r_nf),
        v_min=float(y[0].min()),
        v_max=float(y[0].max()),
        theta_min=float(y[1].min()),
        theta_max=float(y[1].max()),
        period=t1,
    )
