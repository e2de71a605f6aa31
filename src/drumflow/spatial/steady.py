"""The steady continuous-flow profile predicted from the mass balance (independent of the kernels).

In a steady flow every column keeps its height, so the rotation's supply must be carried
away by the surface: ``q_{i-1} - q_i = omega (X_i - mean X)`` with closed walls gives

    q_j = omega * sum_{i <= j} (mean X - X_i),

growing from the walls to the centre (``q(x) ~ omega x (L - x) / (2 l)`` for a straight
surface). Each interface then sits on the rising branch of its own friction curve,
``sin(theta_j) = F(theta_j, v_j)`` with ``v_j = q_j / (lambda sin(theta_j))``: the paper's
Eq. (5) with the local flux in place of ``omega / rho``. ``X`` depends on the angles, so the
two are iterated to a fixed point; with ``kappa > 0`` the coupled steady equations are then
solved by Newton's method (scipy) from that point. ``docs/spatial.md`` has the derivation.

The flux law is the kernels' own (:func:`drumflow.spatial.surface.flux_velocity`, the inverse of
the :func:`~drumflow.spatial.surface.flux` the drift compiles), with ``l``, ``lambda`` and
``kappa`` from :meth:`SpatialModel.surface_params <drumflow.spatial.model.SpatialModel.surface_params>`;
the rotation's supply and the ``kappa`` coupling are the steady state of
:func:`drumflow.spatial._kernels.equations.drift`, written here on whole arrays.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import ParameterError, check_finite
from .model import SpatialModel
from .surface import flux_velocity

__all__ = ["steady_flux", "steady_profile"]


def steady_flux(spatial: SpatialModel, omega: float, theta) -> np.ndarray:
    """``q_j = omega sum_{i <= j} (mean X - X_i)`` for interface angles ``theta`` (``X_{i+1} = X_i + l cos(theta_i)``)."""
    th = np.broadcast_to(np.asarray(theta, dtype=float), (spatial.interfaces,))
    X = np.concatenate([[0.0], np.cumsum(spatial.surface_params().ell * np.cos(th))])
    return omega * np.cumsum(X.mean() - X)[:-1]


def _local_angle(model, q: float, lam: float) -> float:
    """The angle on the rising branch with ``sin = F(theta, v)``, ``v`` the :func:`flux_velocity` of ``q``; NaN if there is none."""
    from scipy.optimize import brentq

    def g(th):
        s = math.sin(th)
        return s - float(model.friction(th, flux_velocity(q, s, lam)))

    def rising(th):
        return flux_velocity(q, math.sin(th), lam) >= float(model.v_r_of(th))

    grid = np.linspace(0.05, math.pi / 2 - 1e-9, 4000)
    vals = np.array([g(x) for x in grid])
    for a, b, ga, gb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:], strict=True):
        if ga == 0.0 or ga * gb < 0:
            r = a if ga == 0.0 else brentq(g, a, b, xtol=1e-15, rtol=1e-15)
            if rising(r):
                return r
    return math.nan


def steady_profile(spatial: SpatialModel, omega: float, *, tol: float = 1e-13, max_iter: int = 200) -> dict:
    """The predicted steady profile at constant ``omega``.

    Parameters
    ----------
    spatial : SpatialModel
        The drum.
    omega : float
        The constant drive, ``> 0``.
    tol : float
        Convergence of the fixed point of angles and flux (radians).
    max_iter : int
        Iterations of that fixed point before it is refused.

    Returns
    -------
    dict
        Numpy arrays: ``theta`` and ``v`` (interfaces), ``q`` (flux), ``h`` (columns, mean 0),
        ``x`` and ``x_if`` (positions). ``theta`` is NaN where the local flux is too small for a
        flowing state (``v_j < v_r``: that interface is in stick-slip).
    """
    if not isinstance(spatial, SpatialModel):
        raise ParameterError("spatial must be a SpatialModel")
    omega = check_finite("omega", omega, positive=True)
    model = spatial.model
    surf = spatial.surface_params()
    lam = surf.lam
    th = np.full(spatial.interfaces, model.theta_m)
    converged = False
    for it in range(max_iter):
        q = steady_flux(spatial, omega, np.where(np.isfinite(th), th, model.theta_m))
        new = np.array([_local_angle(model, float(qj), lam) for qj in q])
        if np.allclose(np.nan_to_num(new), np.nan_to_num(th), rtol=0, atol=tol):
            th = new
            converged = True
            break
        # under-relaxed after a few plain steps: X depends on the angles, the plain map can oscillate
        th = new if it < 5 or not np.all(np.isfinite(new + th)) else 0.5 * (th + new)
    if not converged:
        raise ParameterError(
            f"steady_profile: the fixed point of angles and flux did not converge in {max_iter} iterations "
            f"(omega = {omega:g}, {spatial.cells} cells): the surface may not carry this flux"
        )
    if surf.kappa > 0 and np.all(np.isfinite(th)):
        from scipy.optimize import root

        k = surf.kappa

        def res(t):
            # dv_j/dt of drift with every interface sliding, at the velocities that carry the steady flux
            qq = steady_flux(spatial, omega, t)
            v = flux_velocity(qq, np.sin(t), lam)
            lap = np.zeros_like(v)
            lap[1:] += v[:-1] - v[1:]
            lap[:-1] += v[1:] - v[:-1]
            return np.sin(t) - model.friction(t, v) + k * lap

        sol = root(res, th, tol=1e-14)
        th = sol.x
    q = steady_flux(spatial, omega, np.where(np.isfinite(th), th, model.theta_m))
    v = flux_velocity(q, np.sin(th), lam)
    h = spatial.heights(th) if np.all(np.isfinite(th)) else np.full(spatial.cells, np.nan)
    return {"theta": th, "v": v, "q": q, "h": h, "x": spatial.positions(), "x_if": spatial.interface_positions()}
