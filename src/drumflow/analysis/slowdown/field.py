"""The slip vector field for :func:`scipy.integrate.solve_ivp`: the canard's integrations and the steady state.

The field ``(dv/dt, dtheta/dt)`` and its Jacobian at fixed ``omega`` (:mod:`drumflow._equations`,
run by Python), the event of the fold line ``v = v_r(theta)``, the repelling branch of the slow
manifold, and the eigenvalues of the steady state nearest the fold.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ... import _equations as _eq
from ...model import DrumModel
from ...numerics.roots import RTOL, XTOL, roots_on_grid


def _field(model: DrumModel, omega: float):
    """Slip vector field ``(dv/dt, dtheta/dt)`` and its Jacobian (state order ``v, theta``).

    Both are :mod:`drumflow._equations`' (run by Python): ``f(t, y)`` for
    :func:`scipy.integrate.solve_ivp`, ``jac(v, theta)`` the four entries (arrays allowed).
    """
    p = model.kernel_params()
    drift, jacobian = _eq.slip_drift, _eq.jacobian

    def f(t: float, y: np.ndarray) -> np.ndarray:
        v, th = y[0], y[1]
        return np.array(drift(v, math.sin(th), math.cos(th), omega, p))

    def jac(v, th):
        return jacobian(v, np.sin(th), np.cos(th), p)

    return f, jac


def _fold_gap_event(model: DrumModel, direction: int):
    """The event ``v - v_r(theta) = 0`` (:func:`drumflow._equations.fold_gap`) for ``solve_ivp``."""
    p = model.kernel_params()
    gap = _eq.fold_gap

    def ev(t: float, y: np.ndarray) -> float:
        return float(gap(y[0], math.cos(y[1]), p))

    ev.terminal = True  # type: ignore[attr-defined]
    ev.direction = direction  # type: ignore[attr-defined]
    return ev


def _on_repelling_branch(model: DrumModel, v: float) -> float:
    """``theta`` in ``(theta_r, theta_m)`` with ``sin(theta) = F(theta, v)`` for ``0 < v < v_r``."""

    p = model.kernel_params()

    def g(th: float) -> float:
        return float(_eq.accel(v, math.sin(th), math.cos(th), p))

    return brentq(g, model.theta_r, model.theta_m, xtol=XTOL, rtol=RTOL)


def _solve(*args, **kwargs):
    """:func:`scipy.integrate.solve_ivp`, tolerant of the harmless underflow of its minimum step at ``t = 0``."""
    with np.errstate(under="ignore"):
        return solve_ivp(*args, **kwargs)


def _steady_eigenvalues(model: DrumModel, omega: float) -> tuple[float, float, float, float]:
    """``(theta*, v*, Re lambda, |Im lambda|)`` of the steady state nearest the fold (Eq. 5)."""

    p = model.kernel_params()

    def g(th: float) -> float:
        return float(_eq.accel(omega / (model.rho * math.tan(th)), math.sin(th), math.cos(th), p))

    grid = np.linspace(max(1e-3, model.theta_r - 0.2), model.theta_m, 4001)
    with np.errstate(under="ignore"):  # the exponential law underflows to 0 at large v: harmless
        roots = roots_on_grid(g, grid, maxiter=100)
    if not roots:
        return (math.nan,) * 4
    th = min(roots, key=lambda t: abs(omega / (model.rho * math.tan(t)) - float(model.v_r_of(t))))
    v = omega / (model.rho * math.tan(th))
    _, jac = _field(model, omega)
    jvv, jvt, jtv, jtt = jac(v, th)
    lam = np.linalg.eigvals(np.array([[jvv, jvt], [jtv, jtt]]))
    return float(th), float(v), float(lam.real.max()), float(abs(lam.imag).max())
