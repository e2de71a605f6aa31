"""The steady branch: every steady state of Eq. 5 for a set of drives, with its linear stability.

:func:`steady_branch` brackets the roots of ``h(theta) = sin(theta) - F(theta, omega/(rho tan theta))``
on a grid clustered at ``theta_r`` and ``theta_m`` and reads the stability of each off the
Jacobian (:class:`SteadyBranch`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import _equations as _eq
from ...model import DrumModel, check_count
from ...numerics.roots import roots_on_grid
from .._checks import check_model as _check_model
from .._checks import check_omegas as _check_omegas
from .field import _slip_accel, slip_jacobian

_HALF_PI = 0.5 * math.pi


@dataclass(frozen=True, eq=False)
class SteadyBranch:
    """Steady states of Eq. 5 for a set of drives; one entry per root.

    Parameters
    ----------
    omega, theta, v : arrays
        The drive and the steady state ``(theta*, v* = omega / (rho tan theta*))``.
    rising : bool array
        ``v* > v_r(theta*)``: on the rising branch of ``F(theta*, .)``.
    jacobian : (n, 2, 2) array
        Jacobian in the order ``(v, theta)`` (analytic).
    eigenvalues : (n, 2) complex array
        Its eigenvalues (sorted by real part).
    trace, det : arrays
        Trace and determinant of the Jacobian.
    stable : bool array
        ``trace < 0`` and ``det > 0``.
    n_roots : int array
        Number of roots found for each input ``omega`` (in input order).
    omega_in : array
        The drives asked for.

    Examples
    --------
    >>> br = steady_branch(DrumModel(), [3e-4, 6e-4])
    >>> len(br), br.stable.tolist()
    (2, [False, True])
    """

    omega: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    rising: np.ndarray
    jacobian: np.ndarray
    eigenvalues: np.ndarray
    trace: np.ndarray
    det: np.ndarray
    stable: np.ndarray
    n_roots: np.ndarray
    omega_in: np.ndarray

    def __len__(self) -> int:
        return int(self.omega.size)

    def to_dict(self) -> dict:
        """Plain lists, JSON-ready.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> d = steady_branch(DrumModel(), [3e-4]).to_dict()
        >>> d["omega"], d["stable"]
        ([0.0003], [False])
        """
        return {
            "omega": self.omega.tolist(),
            "theta": self.theta.tolist(),
            "v": self.v.tolist(),
            "rising": self.rising.tolist(),
            "trace": self.trace.tolist(),
            "det": self.det.tolist(),
            "eigenvalues_real": self.eigenvalues.real.tolist(),
            "eigenvalues_imag": self.eigenvalues.imag.tolist(),
            "stable": self.stable.tolist(),
        }


def _theta_grid(model: DrumModel, n: int) -> np.ndarray:
    """A grid on ``(0, pi/2)``: uniform, plus geometric clusters at ``theta_r`` and ``theta_m``.

    Roots of Eq. 5 near the fold lie within ``~1e-8`` of ``theta_r`` for drives close
    to ``omega_r``; the clusters keep two roots that close apart.
    """
    base = np.linspace(1e-6, _HALF_PI - 1e-9, n)
    d = np.geomspace(1e-12, 0.1, n // 8)
    extra = np.concatenate([model.theta_r + d, model.theta_r - d, model.theta_m + d, model.theta_m - d])
    g = np.unique(np.concatenate([base, extra, [model.theta_r, model.theta_m]]))
    return g[(g > 0) & (g < _HALF_PI)]


def _eq5(model: DrumModel, omega: float) -> Callable[[float], float]:
    """``h(theta) = sin(theta) - F(theta, omega / (rho tan theta))``: its roots are the steady states."""
    p = model.kernel_params()

    def h(th: float) -> float:
        return _slip_accel(p, th, omega / (model.rho * math.tan(th)))

    return h


def steady_branch(model: DrumModel | None, omegas: Any, *, grid: int = 4096) -> SteadyBranch:
    """All steady continuous-flow states of Eq. 5, with their linear stability.

    For each ``omega`` the roots of ``h(theta) = sin(theta) - F(theta, omega/(rho tan theta))``
    in ``(0, pi/2)`` are bracketed by sign changes on a fine grid (see
    :func:`_theta_grid`) and polished by Brent's method to ``1e-15``;
    ``v* = omega/(rho tan theta*)``. At the paper's parameters there is exactly one
    root for every ``omega > 0``: on the falling branch of ``F`` (``v* < v_r(theta*)``)
    for ``omega < omega_r``, on the rising branch above.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (defaults if None).
    omegas : array_like
        Drives, each finite and ``> 0``.
    grid : int
        Number of uniform grid points (``>= 64``).

    Returns
    -------
    SteadyBranch
        One entry per root, ordered by ``omega`` (input order) then ``theta``.

    Raises
    ------
    ParameterError
        For a bad model, a drive that is not finite and positive, or ``grid < 64``.

    Examples
    --------
    >>> br = steady_branch(DrumModel(), [3e-4, 6e-4])
    >>> br.rising.tolist(), br.stable.tolist()
    ([False, True], [False, True])
    """
    model = _check_model(model)
    w = _check_omegas(omegas)
    grid = check_count("grid", grid, 64)
    th = _theta_grid(model, int(grid))
    s, c = np.sin(th), np.cos(th)
    p = model.kernel_params()
    rows: list[tuple[float, float, float]] = []
    counts = np.zeros(w.size, dtype=int)
    for i, om in enumerate(w):
        vv = om / (model.rho * np.tan(th))
        # near theta = 0 the drive needs huge v: the exponential law underflows to 0 there, as it should
        with np.errstate(under="ignore"):
            hv = _eq.accel(vv, s, c, p)
            roots = roots_on_grid(_eq5(model, float(om)), th, hv)
        for r in roots:
            rows.append((float(om), r, float(om) / (model.rho * math.tan(r))))
        counts[i] = len(roots)
    arr = np.array(rows, dtype=float).reshape(-1, 3)
    om_, th_, v_ = arr[:, 0], arr[:, 1], arr[:, 2]
    J = slip_jacobian(model, v_, th_)
    tr = J[..., 0, 0] + J[..., 1, 1]
    det = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
    eig = np.linalg.eigvals(J) if len(arr) else np.empty((0, 2), complex)
    eig = np.take_along_axis(eig, np.argsort(eig.real, axis=-1), axis=-1).astype(complex)
    return SteadyBranch(
        omega=om_,
        theta=th_,
        v=v_,
        rising=v_ > model.v_r_of(th_),
        jacobian=J,
        eigenvalues=eig,
        trace=tr,
        det=det,
        stable=(tr < 0) & (det > 0),
        n_roots=counts,
        omega_in=w,
    )
