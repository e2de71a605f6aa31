"""The canard: ``omega_c`` from the canard connection, the repelling slow manifold, the canard law.

The logarithmic slowing down of ``tau_D`` is the passage along the repelling slow manifold (a
canard). :func:`canard_omega_c` finds ``omega_c`` as the drive at which the avalanche orbit meets
it (stable integrations, independent of the stick-slip kernel); :func:`canard_profile` gives its
normal repulsion rate ``lambda_n = tr J - f.J f / |f|^2``, which sets ``a = 1 / lambda_n`` at the
exit; :func:`fit_canard_law` fits ``tau_D`` with the canard's shape and two constants. See
``docs/theory/slowdown.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq, least_squares

from ...limits import default_max_slip
from ...model import DrumModel, ParameterError, check_count, check_finite
from ...numerics.fits import aic as _aic
from ...numerics.fits import least_squares_cov as _lsq
from ...numerics.roots import RTOL
from .._checks import check_model as _check_model
from ._common import _check_rtol
from .field import _field, _fold_gap_event, _on_repelling_branch, _solve
from .laws import LawFit, Space, _check_space, _check_xy


def _forward_to_fold(model: DrumModel, omega: float, rtol: float) -> np.ndarray:
    """State at D: the first downward crossing of ``v = v_r(theta)`` from ``(0, theta_m)``."""
    f, _ = _field(model, omega)
    # from v = 0 the orbit first rises through the fold line (ignored: direction -1)
    sol = _solve(
        f,
        (0.0, default_max_slip(model)),  # the canard takes ~1/rho; an orbit that has not arrived is lost
        [0.0, model.theta_m],
        method="DOP853",
        rtol=rtol,
        atol=rtol * 1e-2,
        events=_fold_gap_event(model, -1),
    )
    if not sol.t_events[0].size:
        raise ParameterError(f"omega = {omega:g}: the slip from theta_m does not cross the fold")
    return sol.y_events[0][0]


def _backward_canard(model: DrumModel, omega: float, v_start: float, rtol: float, dense: bool = False):
    """Integrate back in time from the repelling branch at ``v_start`` to the fold line."""
    f, _ = _field(model, omega)
    th0 = _on_repelling_branch(model, v_start)
    sol = _solve(
        lambda t, y: -f(t, y),
        (0.0, default_max_slip(model)),  # the canard takes ~1/rho; an orbit that has not arrived is lost
        [v_start, th0],
        method="DOP853",
        rtol=rtol,
        atol=rtol * 1e-2,
        events=_fold_gap_event(model, +1),
        dense_output=dense,
    )
    if not sol.t_events[0].size:
        raise ParameterError(f"omega = {omega:g}: the repelling branch does not reach the fold line backward in time")
    return sol


#: Half-widths, relative to ``omega_r``, of the default brackets of :func:`canard_omega_c`.
CANARD_BRACKET_WIDTHS = (0.002, 0.005, 0.01, 0.02, 0.05)


def _canard_bracket(model: DrumModel, gap) -> tuple[float, float]:
    """The narrowest ``(1 -+ d) omega_r`` (``d`` in :data:`CANARD_BRACKET_WIDTHS`) where ``gap`` changes sign."""
    for d in CANARD_BRACKET_WIDTHS:
        lo, hi = (1.0 - d) * model.omega_r, (1.0 + d) * model.omega_r
        try:
            if gap(lo) * gap(hi) < 0:
                return lo, hi
        except ParameterError:  # one orbit misses the fold line there: wider brackets will too
            break
    raise ParameterError(
        f"no default bracket of omega_r = {model.omega_r:g} (+- {CANARD_BRACKET_WIDTHS[0]:g} .. "
        f"{CANARD_BRACKET_WIDTHS[-1]:g} relative) holds the meeting of the orbit with the canard; give bracket="
    )


def canard_omega_c(
    model: DrumModel | None = None,
    bracket: tuple[float, float] | None = None,
    *,
    rtol: float = 1e-13,
) -> float:
    """``omega_c`` as the parameter at which the avalanche orbit meets the repelling slow manifold.

    The forward orbit from ``(v, theta) = (0, theta_m)`` crosses the fold line
    ``v = v_r(theta)`` downward at ``theta_fwd(omega)``; the repelling branch of the
    slow manifold, integrated *backward* in time from ``v = v_r / 2`` (a direction in
    which it attracts, so the start point does not matter), crosses it at
    ``theta_bwd(omega)``. ``omega_c`` is the root of ``theta_fwd - theta_bwd``
    (Brent's method): for smaller ``omega`` the orbit passes on the side that falls
    to ``v = 0``, for larger on the side that jumps back to flowing. Both integrations
    are stable, so the result does not depend on the amplification of errors that
    limits the bisection on the stick-slip kernel; it uses
    :func:`scipy.integrate.solve_ivp` (DOP853), not the kernel.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's if ``None``).
    bracket : (float, float), optional
        Where ``theta_fwd - theta_bwd`` changes sign. By default the narrowest of
        ``(1 -+ d) omega_r``, ``d = 0.002, 0.005, 0.01, 0.02, 0.05``, where it does: ``omega_c``
        lies close below ``omega_r``, and far from it one of the two orbits no longer reaches
        the fold line (for the paper's parameters, outside about ``(0.99, 1.01) omega_r``).
    rtol : float
        Tolerance of both integrations.

    Returns
    -------
    float
        ``omega_c`` from the canard.

    Raises
    ------
    ParameterError
        For a bad model or ``rtol``, a ``bracket`` that is not two numbers ``lo < hi`` around the root,
        or no default bracket found.

    Examples
    --------
    >>> from drumflow.analysis.slowdown import omega_c
    >>> m = DrumModel()
    >>> c = omega_c(m)
    >>> w = canard_omega_c(m, (c.lo * (1 - 1e-6), c.hi * (1 + 1e-6)), rtol=1e-10)
    >>> abs(w - c.omega_c) / c.omega_c < 1e-8
    True
    """
    model = _check_model(model)
    rtol = _check_rtol(rtol)
    v_start = 0.5 * model.v_r

    def gap(w: float) -> float:
        return float(_forward_to_fold(model, w, rtol)[1] - _backward_canard(model, w, v_start, rtol).y_events[0][0][1])

    if bracket is None:
        lo, hi = _canard_bracket(model, gap)
    else:
        try:
            lo, hi = (
                check_finite(n, x, positive=True) for n, x in zip(("bracket[0]", "bracket[1]"), bracket, strict=True)
            )
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"bracket = {bracket!r} must be two numbers (lo, hi)") from exc
        if not lo < hi:
            raise ParameterError(f"bracket = ({lo:g}, {hi:g}) needs lo < hi")
    g_lo, g_hi = gap(lo), gap(hi)
    if not g_lo * g_hi < 0:
        raise ParameterError(f"bracket ({lo:g}, {hi:g}) does not bracket the meeting of the orbit with the canard")
    return float(brentq(gap, lo, hi, xtol=1e-22, rtol=RTOL, maxiter=200))


@dataclass(frozen=True)
class CanardProfile:
    """The repelling slow manifold (canard) from the fold line on, at one ``omega``.

    Parameters
    ----------
    omega : float
        The drive of the canard.
    time : numpy.ndarray
        Time ``s`` since the fold-line crossing, forward along the canard.
    v, theta : numpy.ndarray
        The canard.
    rate : numpy.ndarray
        Normal repulsion rate ``lambda_n = tr J - f.J f / |f|^2``.
    log_growth : numpy.ndarray
        ``Lambda(s) = int_0^s lambda_n`` = ``int tr J - ln(|f(s)| / |f(0)|)``.

    Examples
    --------
    >>> from drumflow.analysis.slowdown import omega_c
    >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
    >>> round(prof.duration, 1)
    919.1
    """

    omega: float
    time: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    theta: np.ndarray = field(repr=False)
    rate: np.ndarray = field(repr=False)
    log_growth: np.ndarray = field(repr=False)

    @property
    def duration(self) -> float:
        """Time along the canard from the fold line to its end point.

        Examples
        --------
        >>> from drumflow.analysis.slowdown import omega_c
        >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
        >>> round(prof.duration, 1)
        919.1
        """
        return float(self.time[-1])

    def exit_time(self, log_growth: Any) -> np.ndarray:
        """``Lambda^-1``: the time at which the growth reaches ``log_growth`` (on its rising part).

        Parameters
        ----------
        log_growth : float or array_like of float
            The logarithm of the growth of a perturbation, ``ln(1 / delta) + C``.

        Returns
        -------
        numpy.ndarray
            The exit times ``Lambda^-1(log_growth)``.

        Examples
        --------
        >>> from drumflow.analysis.slowdown import omega_c
        >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
        >>> bool(prof.exit_time([5.0])[0] < prof.exit_time([10.0])[0])
        True
        """
        i0 = int(np.argmin(self.log_growth))
        return np.interp(np.asarray(log_growth, dtype=float), self.log_growth[i0:], self.time[i0:])

    def rate_at(self, s: Any) -> np.ndarray:
        """``lambda_n`` at time ``s``.

        Parameters
        ----------
        s : float or array_like of float
            Times along the canard (0 at the fold line).

        Returns
        -------
        numpy.ndarray
            ``lambda_n(s)``.

        Examples
        --------
        >>> from drumflow.analysis.slowdown import omega_c
        >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
        >>> bool(prof.rate_at([10.0])[0] > 0)
        True
        """
        return np.interp(np.asarray(s, dtype=float), self.time, self.rate)


def canard_profile(
    model: DrumModel | None,
    omega: float,
    *,
    v_end: float | None = None,
    n: int = 8001,
    rtol: float = 1e-12,
) -> CanardProfile:
    """The canard and its normal repulsion rate, from the fold line down to ``v = v_end``.

    Integrated backward in time from the repelling branch at ``v_end`` (default
    ``v_r / 20``) to the fold line, then read forward.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's if ``None``).
    omega : float
        Use ``omega_c`` (:func:`canard_omega_c`).
    v_end : float, optional
        End of the canard, ``0 < v_end < v_r``.
    n : int
        Points of the profile.
    rtol : float
        Tolerance of the integration.

    Returns
    -------
    CanardProfile
        The canard's path, ``lambda_n`` along it and the growth ``Lambda``.

    Raises
    ------
    ParameterError
        For a bad model, ``omega`` or ``rtol``, ``v_end`` not in ``(0, v_r)``, or ``n < 101``.

    Examples
    --------
    >>> from drumflow.analysis.slowdown import omega_c
    >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
    >>> prof.duration > 0
    True
    """
    model = _check_model(model)
    omega = check_finite("omega", omega, positive=True)
    rtol = _check_rtol(rtol)
    v_end = model.v_r / 20.0 if v_end is None else check_finite("v_end", v_end, positive=True)
    if not v_end < model.v_r:
        raise ParameterError(f"v_end = {v_end:g} must lie below v_r = {model.v_r:g}")
    n = check_count("n", n, 101)
    sol = _backward_canard(model, omega, v_end, rtol, dense=True)
    total = float(sol.t_events[0][0])
    s = np.linspace(0.0, total, int(n))
    y = sol.sol(total - s)
    v, th = y[0], y[1]
    f, jac = _field(model, omega)
    fv = np.array([f(0.0, y[:, i]) for i in range(s.size)]).T
    jvv, jvt, jtv, jtt = jac(v, th)
    trace = jvv + jtt
    fJf = fv[0] * (jvv * fv[0] + jvt * fv[1]) + fv[1] * (jtv * fv[0] + jtt * fv[1])
    norm2 = fv[0] ** 2 + fv[1] ** 2
    rate = trace - fJf / norm2
    # Lambda = int tr J - ln |f| (exact identity for the normal component in the plane)
    int_tr = np.concatenate([[0.0], np.cumsum(0.5 * (trace[1:] + trace[:-1]) * np.diff(s))])
    log_growth = int_tr - 0.5 * np.log(norm2 / norm2[0])
    return CanardProfile(omega=omega, time=s, v=v, theta=th, rate=rate, log_growth=log_growth)


def fit_canard_law(profile: CanardProfile, distance: Any, tau: Any, *, space: Space = "log") -> LawFit:
    """Fit ``tau_D = Lambda^-1(ln(1/delta) + C) + T0``: the canard's shape, two constants.

    ``Lambda`` comes from :func:`canard_profile`, so only the offset ``C`` (how far
    from the canard a distance ``delta`` puts the orbit, and how far the exit is) and
    ``T0`` (the fall from the exit to ``v = 0``) are fitted, as many constants as
    the logarithmic law has.

    Parameters
    ----------
    profile : CanardProfile
        The canard at ``omega_c`` (:func:`canard_profile`).
    distance : array_like of float
        ``delta = omega_c - omega > 0``.
    tau : array_like of float
        ``tau_D`` at those distances.
    space : {"log", "linear"}
        Residuals of ``ln tau`` or of ``tau``.

    Returns
    -------
    LawFit
        ``law = "canard"``, parameters ``C, T0``.

    Raises
    ------
    ParameterError
        For a bad ``space``, fewer than 3 points, a distance ``<= 0``, or distances beyond the profile's growth.

    Examples
    --------
    >>> from drumflow.analysis.slowdown import omega_c
    >>> import numpy as np
    >>> d = np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> tau = 30 - 5 * np.log(d)
    >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
    >>> fit = fit_canard_law(prof, d, tau)
    >>> fit.law, fit.names
    ('canard', ('C', 'T0'))
    """
    _check_space(space)
    d, y = _check_xy(distance, tau, "distance", 3)
    if np.any(d <= 0):
        raise ParameterError("distance must be > 0")
    L = np.log(1.0 / d)
    i0 = int(np.argmin(profile.log_growth))
    g_lo, g_hi = float(profile.log_growth[i0]), float(profile.log_growth[-1])

    def res(q: np.ndarray) -> np.ndarray:
        m = profile.exit_time(L + q[0]) + q[1]
        if space == "linear":
            return m - y
        return np.where(m > 0, np.log(np.where(m > 0, m, 1.0)) - np.log(y), 1e3)

    best = None
    for c0 in np.linspace(g_lo - L.min(), g_hi - L.max(), 9):
        try:
            sol = least_squares(res, np.array([c0, 0.0]), bounds=([g_lo - L.min(), -np.inf], [g_hi - L.max(), np.inf]))
        except ValueError:
            continue
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None:
        raise ParameterError("the distances span more growth than the canard profile holds: lower v_end")
    x, cov, rss = _lsq(res, best.x, bounds=([g_lo - L.min(), -np.inf], [g_hi - L.max(), np.inf]))
    se = np.sqrt(np.abs(np.diag(cov)))
    return LawFit(
        law="canard",
        names=("C", "T0"),
        values=(float(x[0]), float(x[1])),
        stderr=(float(se[0]), float(se[1])),
        bootstrap_stderr=(math.nan, math.nan),
        omega_end=profile.omega,
        rss=rss,
        n=d.size,
        k=2,
        aic=_aic(rss, d.size, 2),
        space=space,
        residuals=res(x),
    )
