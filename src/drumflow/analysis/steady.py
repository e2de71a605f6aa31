"""The continuous-flow branch: steady states, their stability, the Hopf point, the flow curve.

Steady continuous flow (Eq. 5 of the paper) solves ``dv/dt = dtheta/dt = 0``:

    v* = omega / (rho tan theta*),    sin(theta*) = F(theta*, v*).

Its stability is read from the Jacobian of the slip field (:func:`drumflow._equations.jacobian`);
the trace vanishes just on the falling side of the fold ``(theta_r, v_r)``: a Hopf point,
whose first Lyapunov coefficient decides whether it is sub- or supercritical. Near the
fold the branch is the flow curve ``v - v_r ~ (theta - theta_r)^(1/2)`` (Eq. 7). Every
closed form comes from the model (:class:`drumflow.DrumModel`), so any friction law of
:mod:`drumflow.friction` works. See ``docs/theory/hopf.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq

from .. import _equations as _eq
from ..model import DrumModel, ParameterError, check_count, check_finite
from ..numerics.fits import fit_power_law
from ..numerics.hopf import first_lyapunov_coefficient, hopf_basis
from ..numerics.jets import derivative_tensors, sincos
from ..numerics.roots import RTOL as _RTOL
from ..numerics.roots import XTOL as _XTOL
from ..numerics.roots import bisect_predicate, roots_on_grid
from ..simulation import DEFAULT_MAX_SLIP, simulate
from ._checks import check_model as _check_model
from ._checks import check_omegas as _check_omegas

__all__ = [
    "SteadyBranch",
    "HopfPoint",
    "FlowExponent",
    "CycleExtent",
    "UnstableCycle",
    "BifurcationDiagram",
    "SteadyResult",
    "vector_field",
    "jacobian",
    "steady_branch",
    "hopf_point",
    "flow_exponent",
    "cycle_extent",
    "unstable_cycle",
    "find_cycle_end",
    "bifurcation_diagram",
    "analyse_steady",
]

_HALF_PI = 0.5 * math.pi


def vector_field(model: DrumModel, omega: float) -> Callable[[Sequence], list]:
    """The deterministic slip field ``x = (v, theta) -> [dv/dt, dtheta/dt]`` at fixed ``omega``.

    :func:`drumflow._equations.slip_drift` run by Python: it accepts floats, arrays and
    :class:`~drumflow.numerics.jets.Jet` alike.

    Parameters
    ----------
    model : DrumModel
        The parameters.
    omega : float
        The fixed drive.

    Returns
    -------
    callable
        ``f(x) -> [dv/dt, dtheta/dt]`` for ``x = (v, theta)``.

    Examples
    --------
    >>> f = vector_field(DrumModel(), 3e-4)
    >>> [round(float(y), 6) for y in f([0.5, 0.7])]
    [0.056722, -0.000121]
    """
    p = model.kernel_params()
    drift = _eq.generic.slip_drift

    def f(x: Sequence) -> list:
        v, th = x
        s, c = sincos(th)
        return list(drift(v, s, c, omega, p))

    return f


def jacobian(model: DrumModel, theta, v) -> np.ndarray:
    """Analytic Jacobian of ``(dv/dt, dtheta/dt)`` with respect to ``(v, theta)``, shape ``(..., 2, 2)``.

    The entries are :func:`drumflow._equations.jacobian`'s.

    Parameters
    ----------
    model : DrumModel
        The parameters.
    theta : float or array of float
        Surface angle.
    v : float or array of float
        Avalanche velocity.

    Returns
    -------
    numpy.ndarray
        ``J[..., i, j] = d f_i / d x_j`` with ``f = (dv/dt, dtheta/dt)``, ``x = (v, theta)``.

    Examples
    --------
    >>> J = jacobian(DrumModel(), 0.7, 0.5)
    >>> J.shape, round(float(J[0, 0]), 4)
    ((2, 2), 0.2313)
    """
    theta = np.asarray(theta, dtype=float)
    v = np.asarray(v, dtype=float)
    with np.errstate(under="ignore"):  # the exponential law underflows to 0 far out: harmless
        jvv, jvt, jtv, jtt = _eq.generic.jacobian(v, np.sin(theta), np.cos(theta), model.kernel_params())
    J = np.empty((*np.broadcast(theta, v).shape, 2, 2))
    J[..., 0, 0] = jvv
    J[..., 0, 1] = jvt
    J[..., 1, 0] = jtv
    J[..., 1, 1] = jtt
    return J


def _slip_accel(p, theta: float, v: float) -> float:
    """``sin(theta) - F(theta, v)`` for floats."""
    return float(_eq.generic.accel(v, math.sin(theta), math.cos(theta), p))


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
            hv = _eq.generic.accel(vv, s, c, p)
            roots = roots_on_grid(_eq5(model, float(om)), th, hv)
        for r in roots:
            rows.append((float(om), r, float(om) / (model.rho * math.tan(r))))
        counts[i] = len(roots)
    arr = np.array(rows, dtype=float).reshape(-1, 3)
    om_, th_, v_ = arr[:, 0], arr[:, 1], arr[:, 2]
    J = jacobian(model, th_, v_)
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


# =====================================================================================
# Hopf point
# =====================================================================================
def _theta_on_curve(model: DrumModel, v: float) -> float:
    """``theta`` in ``[theta_r, theta_m]`` with ``sin(theta) = F(theta, v)``, for ``0 < v < v_m``.

    ``sin - F`` is ``<= 0`` at ``theta_r`` (the minimum of ``F(theta_r, .)`` is
    ``sin(theta_r)``) and ``> 0`` at ``theta_m`` for ``0 < v < v_m`` (``F(theta_m, .)`` is
    below ``sin(theta_m)`` there), so the bracket is valid.
    """

    p = model.kernel_params()
    return brentq(lambda th: _slip_accel(p, th, v), model.theta_r, model.theta_m, xtol=_XTOL, rtol=_RTOL, maxiter=200)


def _trace_on_curve(model: DrumModel, v: float) -> float:
    th = _theta_on_curve(model, v)
    J = jacobian(model, th, v)
    return float(J[0, 0] + J[1, 1])


@dataclass(frozen=True)
class HopfPoint:
    """The Hopf bifurcation of the steady continuous flow.

    Parameters
    ----------
    omega_hopf, theta_hopf, v_hopf : float
        Where the trace of the Jacobian vanishes on the branch.
    frequency : float
        ``Im`` of the critical eigenvalues, ``sqrt(det J)``.
    period : float
        ``2 pi / frequency``.
    det : float
        ``det J`` there (``> 0``: a Hopf point, not a neutral saddle).
    trace_slope : float
        ``d trace / d omega`` along the branch (transversality: ``!= 0``; ``< 0`` means
        stable above ``omega_hopf``).
    lyapunov_coefficient : float
        First Lyapunov coefficient ``l1 = Re(c1)/omega0`` (:func:`first_lyapunov_coefficient`).
    hopf_kind : {"subcritical", "supercritical"}
        ``l1 > 0``: subcritical, an unstable cycle surrounds the stable flow above ``omega_hopf``.
    on_rising_branch : bool
        ``v_hopf > v_r(theta_hopf)``. It is False: the trace vanishes where ``F_v < 0``.
    omega_r_minus_hopf : float
        The paper's bound ``omega_r = rho v_r tan(theta_r)`` minus ``omega_hopf``.

    Examples
    --------
    >>> h = hopf_point(DrumModel())
    >>> round(h.omega_hopf, 10), h.hopf_kind
    (0.0004739715, 'subcritical')
    """

    omega_hopf: float
    theta_hopf: float
    v_hopf: float
    frequency: float
    period: float
    det: float
    trace_slope: float
    lyapunov_coefficient: float
    hopf_kind: str
    on_rising_branch: bool
    omega_r_minus_hopf: float

    def to_dict(self) -> dict:
        """Plain dictionary.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> round(hopf_point(DrumModel()).to_dict()["period"], 2)
        205.3
        """
        return dict(self.__dict__)


def hopf_point(model: DrumModel | None = None) -> HopfPoint:
    """Locate the Hopf point of the steady branch and compute its first Lyapunov coefficient.

    The steady states form one curve through the fold ``(theta_r, v_r)``; it is
    parametrised by ``v``: ``theta_S(v)`` solves ``sin(theta) = F(theta, v)``
    in ``[theta_r, theta_m]`` and ``omega(v) = rho v tan(theta_S(v))``. The trace of
    the Jacobian is ``-rho v_r sec^2(theta_r) < 0`` at the fold and grows as ``v``
    goes down the falling branch; the nearest sign change below ``v_r`` is bracketed
    by doubling steps and polished by Brent's method in ``v`` (to ``1e-15``), which
    gives ``omega_hopf`` to rounding error. The derivative tensors at that point come
    from :func:`derivative_tensors` and ``l1`` from :func:`first_lyapunov_coefficient`.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).

    Returns
    -------
    HopfPoint
        ``omega_hopf``, the state there, its frequency, ``l1`` and the kind.

    Raises
    ------
    ParameterError
        If no sign change is found, or if ``det J <= 0`` there (not a Hopf point).

    Examples
    --------
    >>> h = hopf_point(DrumModel())
    >>> h.hopf_kind, h.omega_hopf < DrumModel().omega_r
    ('subcritical', True)
    """
    model = _check_model(model)
    vr = model.v_r
    hi = vr
    step = 1e-7 * vr
    lo = None
    while step < vr:
        if _trace_on_curve(model, vr - step) > 0:
            lo = vr - step
            break
        hi = vr - step
        step *= 2.0
    if lo is None:
        raise ParameterError(f"no Hopf point: the trace of the steady branch stays < 0 below v_r = {vr:.6g}")
    vh = brentq(lambda v: _trace_on_curve(model, v), lo, hi, xtol=_XTOL, rtol=_RTOL, maxiter=200)
    th = _theta_on_curve(model, vh)
    om = model.rho * vh * math.tan(th)
    J = jacobian(model, th, vh)
    det = float(J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0])
    if not det > 0:
        raise ParameterError(f"the trace vanishes at omega = {om:.6g} with det J = {det:.3g} <= 0: not a Hopf point")
    Jj, H, T = derivative_tensors(vector_field(model, om), (vh, th))
    l1, w0 = first_lyapunov_coefficient(J, H, T)
    # transversality: the trace's slope along the branch, by a central difference in v
    dv = 1e-6 * vh
    t_p, t_m = _trace_on_curve(model, vh + dv), _trace_on_curve(model, vh - dv)
    o_p = model.rho * (vh + dv) * math.tan(_theta_on_curve(model, vh + dv))
    o_m = model.rho * (vh - dv) * math.tan(_theta_on_curve(model, vh - dv))
    return HopfPoint(
        omega_hopf=float(om),
        theta_hopf=float(th),
        v_hopf=float(vh),
        frequency=float(w0),
        period=float(2.0 * math.pi / w0),
        det=det,
        trace_slope=float((t_p - t_m) / (o_p - o_m)),
        lyapunov_coefficient=float(l1),
        hopf_kind="subcritical" if l1 > 0 else "supercritical",
        on_rising_branch=bool(vh > float(model.v_r_of(th))),
        omega_r_minus_hopf=float(model.omega_r - om),
    )


# =====================================================================================
# Flow curve and its exponent
# =====================================================================================
@dataclass(frozen=True, eq=False)
class FlowExponent:
    """The flow curve ``v*(theta)`` near the angle of repose and its power law.

    Parameters
    ----------
    exponent, stderr : float
        ``x`` of ``v - v_r = A (theta - theta_r)^x`` (least squares in log-log) and its
        standard error.
    prefactor : float
        ``A`` of the fit.
    prefactor_theory : float
        The leading-order prediction ``sqrt(2 G_theta / F_vv)`` at the fold, with
        ``G = sin(theta) - F``: from ``G_theta delta - F_vv u^2 / 2 = 0``.
    delta, theta, v : arrays
        ``theta - theta_r``, ``theta`` and the rising-branch ``v`` (``v > v_r(theta)``).
    v_r : float
        ``v_r(theta_r)``, the fold velocity that is subtracted.
    theta_r : float
        The angle of repose ``theta_r``, the origin of ``delta``.

    Examples
    --------
    >>> f = flow_exponent(DrumModel())
    >>> round(f.exponent, 3), round(f.prefactor_theory, 4)
    (0.499, 1.118)
    """

    exponent: float
    stderr: float
    prefactor: float
    prefactor_theory: float
    delta: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    v_r: float
    theta_r: float

    def to_dict(self) -> dict:
        """Plain dictionary.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> round(flow_exponent(DrumModel()).to_dict()["exponent"], 3)
        0.499
        """
        return {
            "exponent": self.exponent,
            "stderr": self.stderr,
            "prefactor": self.prefactor,
            "prefactor_theory": self.prefactor_theory,
            "delta": self.delta.tolist(),
            "theta": self.theta.tolist(),
            "v": self.v.tolist(),
            "v_r": self.v_r,
            "theta_r": self.theta_r,
        }


def _v_rising(model: DrumModel, theta: float) -> float:
    """``v > v_r(theta)`` with ``sin(theta) = F(theta, v)`` (``theta > theta_r``).

    ``sin - F`` is ``> 0`` at ``v_r(theta)`` (the minimum of ``F`` lies below
    ``sin(theta)`` for ``theta > theta_r``) and ``< 0`` once ``beta v^2 > sin(theta)``.
    """
    lo = float(model.v_r_of(theta))
    hi = math.sqrt(math.sin(theta) / model.beta) + lo + 1.0
    p = model.kernel_params()
    with np.errstate(under="ignore"):  # the exponential law's dry part underflows at large v: it is 0 there
        return brentq(lambda v: _slip_accel(p, theta, v), lo, hi, xtol=_XTOL, rtol=_RTOL, maxiter=200)


def flow_exponent(
    model: DrumModel | None = None, *, delta_min: float = 1e-6, delta_max: float = 1e-3, n: int = 25
) -> FlowExponent:
    """Fit ``v - v_r = A (theta - theta_r)^x`` on the rising branch (Eq. 7: ``x = 1/2``).

    ``theta - theta_r`` takes ``n`` log-spaced values in ``[delta_min, delta_max]``; for
    each, ``v`` is the root of ``sin(theta) = F(theta, v)`` with ``v > v_r(theta)``; the
    fit subtracts the fold velocity ``v_r = v_r(theta_r)``. Expanding ``G = sin - F``
    at the fold (``G_v = 0``) gives ``v - v_r = A delta^(1/2) + O(delta)``, so the
    fitted exponent exceeds 1/2 by ``O(sqrt(delta_max))``.

    Parameters
    ----------
    model : DrumModel, optional
        Parameters (the paper's defaults if omitted).
    delta_min, delta_max : float
        The window of ``theta - theta_r``, ``0 < delta_min < delta_max <= theta_m - theta_r``.
    n : int
        Number of points (``>= 3``).

    Returns
    -------
    FlowExponent
        The fit and the points.

    Raises
    ------
    ParameterError
        For a window outside ``(0, theta_m - theta_r]`` or ``n < 3``.

    Examples
    --------
    >>> round(flow_exponent(DrumModel()).exponent, 3)
    0.499
    """
    model = _check_model(model)
    dmin = check_finite("delta_min", delta_min, positive=True)
    dmax = check_finite("delta_max", delta_max, positive=True)
    if not dmin < dmax <= model.theta_m - model.theta_r:
        raise ParameterError(
            f"need 0 < delta_min < delta_max <= theta_m - theta_r = {model.theta_m - model.theta_r:.4g}, "
            f"got {dmin:g}, {dmax:g}"
        )
    n = check_count("n", n, 3)
    d = np.geomspace(dmin, dmax, int(n))
    th = model.theta_r + d
    v = np.array([_v_rising(model, float(t)) for t in th])
    vr = model.v_r
    x, se, A = fit_power_law(d, v - vr)
    # leading order from the exact Taylor coefficients of G at the fold
    J, H, _ = derivative_tensors(vector_field(model, 0.0), (vr, model.theta_r))
    G_th, F_vv = J[0, 1], -H[0, 0, 0]
    return FlowExponent(
        exponent=x,
        stderr=se,
        prefactor=A,
        prefactor_theory=float(math.sqrt(2.0 * G_th / F_vv)),
        delta=d,
        theta=th,
        v=v,
        v_r=vr,
        theta_r=model.theta_r,
    )


# =====================================================================================
# Avalanche cycle at fixed omega and the bifurcation diagram
# =====================================================================================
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


def _max_slip(model: DrumModel, max_slip: float | None) -> float:
    """Slip duration beyond which a run counts as continuous flow.

    Default: ``max(DEFAULT_MAX_SLIP, 20 / rho)``. The slow phases of an avalanche
    last ``O(1/rho)``, so a fixed limit would call the long avalanches of a model
    with a small ``rho`` continuous.
    """
    if max_slip is None:
        return max(DEFAULT_MAX_SLIP, 20.0 / model.rho)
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
    from .slowdown import omega_c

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


@dataclass(frozen=True, eq=False)
class BifurcationDiagram:
    """Steady branch and avalanche cycle against a fixed drive ``omega``.

    Parameters
    ----------
    omega : array
        The drives (sorted).
    theta_star, v_star, stable : arrays
        The steady state (the one with the largest ``v*`` where several exist).
    cycle : bool array
        Whether the run from rest settles on a stopping avalanche cycle.
    cycle_v_min, cycle_v_max, cycle_theta_min, cycle_theta_max : arrays
        The cycle's extent (NaN where there is no cycle).
    ucycle_v_min, ucycle_v_max, ucycle_theta_min, ucycle_theta_max : arrays
        Extent of the unstable cycle of :func:`unstable_cycle` (NaN where none, or
        where it was not computed: only for ``omega_hopf < omega <= 2 omega_cycle_end - omega_hopf``).
    omega_hopf, omega_cycle_end : float
        Where the steady flow turns stable, and the largest drive at which the
        cycle still stops (to ``tol``).
    window : (float, float) or None
        ``(omega_hopf, omega_cycle_end)``, the coexistence of a stable steady flow with
        the avalanche cycle (bistability); None if empty.

    Examples
    --------
    >>> d = bifurcation_diagram(DrumModel(), [3e-4, 9e-4], unstable=False)
    >>> d.omega.tolist(), round(float(d.cycle_v_max[0]), 4)
    ([0.0003, 0.0009], 1.0294)
    """

    omega: np.ndarray
    theta_star: np.ndarray
    v_star: np.ndarray
    stable: np.ndarray
    cycle: np.ndarray
    cycle_v_min: np.ndarray
    cycle_v_max: np.ndarray
    cycle_theta_min: np.ndarray
    cycle_theta_max: np.ndarray
    ucycle_v_min: np.ndarray
    ucycle_v_max: np.ndarray
    ucycle_theta_min: np.ndarray
    ucycle_theta_max: np.ndarray
    omega_hopf: float
    omega_cycle_end: float
    window: tuple[float, float] | None

    def to_dict(self) -> dict:
        """Plain lists (None where there is no cycle).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> d = bifurcation_diagram(DrumModel(), [3e-4, 9e-4], unstable=False).to_dict()
        >>> d["cycle_v_max"][1] is None
        True
        """

        def nan_to_none(a: np.ndarray) -> list:
            return [None if not math.isfinite(x) else float(x) for x in a]

        return {
            "omega": self.omega.tolist(),
            "theta_star": self.theta_star.tolist(),
            "v_star": self.v_star.tolist(),
            "stable": self.stable.tolist(),
            "cycle": self.cycle.tolist(),
            "cycle_v_min": nan_to_none(self.cycle_v_min),
            "cycle_v_max": nan_to_none(self.cycle_v_max),
            "cycle_theta_min": nan_to_none(self.cycle_theta_min),
            "cycle_theta_max": nan_to_none(self.cycle_theta_max),
            "ucycle_v_min": nan_to_none(self.ucycle_v_min),
            "ucycle_v_max": nan_to_none(self.ucycle_v_max),
            "ucycle_theta_min": nan_to_none(self.ucycle_theta_min),
            "ucycle_theta_max": nan_to_none(self.ucycle_theta_max),
            "omega_hopf": self.omega_hopf,
            "omega_cycle_end": self.omega_cycle_end,
            "window": None if self.window is None else list(self.window),
        }


def _primary(branch: SteadyBranch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per input drive, the root with the largest ``v*`` (the continuous-flow one)."""
    th = np.full(branch.omega_in.size, np.nan)
    v = np.full(branch.omega_in.size, np.nan)
    st = np.zeros(branch.omega_in.size, dtype=bool)
    start = np.concatenate([[0], np.cumsum(branch.n_roots)])
    for i in range(branch.omega_in.size):
        a, b = start[i], start[i + 1]
        if b > a:
            k = a + int(np.argmax(branch.v[a:b]))
            th[i], v[i], st[i] = branch.theta[k], branch.v[k], branch.stable[k]
    return th, v, st


def bifurcation_diagram(
    model: DrumModel | None,
    omegas: Any,
    *,
    n_avalanches: int = 3,
    sample_every: float = 0.1,
    omega_hopf: float | None = None,
    omega_cycle_end: float | None = None,
    tol: float = 1e-9,
    dense: int = 0,
    unstable: bool = True,
) -> BifurcationDiagram:
    """Steady branch and avalanche cycle for each fixed ``omega``.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    omegas : array_like
        Drives (sorted on output).
    n_avalanches : int
        Avalanches per run (the last full cycle is measured).
    sample_every : float
        Sampling interval of the runs (for the cycle's minimum angle).
    omega_hopf, omega_cycle_end : float, optional
        Computed (:func:`hopf_point`, :func:`find_cycle_end` to ``tol``) if omitted.
    dense : int
        Extra drives placed evenly across ``[omega_hopf, omega_cycle_end]`` (the
        window is a few ``1e-7`` wide at the defaults and would fall between the points).
    unstable : bool
        Also trace the unstable cycle (:func:`unstable_cycle`) for
        ``omega_hopf < omega <= 2 omega_cycle_end - omega_hopf``.
    tol : float
        Tolerance of :func:`find_cycle_end` when ``omega_cycle_end`` is computed.

    Returns
    -------
    BifurcationDiagram
        Per drive: the steady state, its stability, and the cycle's extent (NaN where none).

    Raises
    ------
    ParameterError
        For a bad model, a drive that is not finite and positive, or ``dense < 0``.

    Examples
    --------
    >>> d = bifurcation_diagram(DrumModel(), [3e-4, 9e-4], unstable=False)
    >>> d.stable.tolist(), d.cycle.tolist()
    ([False, True], [True, False])
    """
    model = _check_model(model)
    w = _check_omegas(omegas)
    dense = check_count("dense", dense, 0)
    hopf = hopf_point(model)
    oh = hopf.omega_hopf if omega_hopf is None else check_finite("omega_hopf", omega_hopf, positive=True)
    if omega_cycle_end is None:
        oc = find_cycle_end(model, 0.999 * oh, 1.01 * model.omega_r, tol=tol, n_avalanches=n_avalanches)
    else:
        oc = check_finite("omega_cycle_end", omega_cycle_end, positive=True)
    if dense and oc > oh:
        w = np.concatenate([w, np.linspace(oh, oc, int(dense) + 2)[1:-1]])
    w = np.unique(w)
    th, v, st = _primary(steady_branch(model, w))
    ext = np.full((w.size, 4), np.nan)
    has = np.zeros(w.size, dtype=bool)
    for i, om in enumerate(w):
        e = cycle_extent(model, float(om), n_avalanches=n_avalanches, sample_every=sample_every)
        if e is not None:
            has[i] = True
            ext[i] = (e.v_min, e.v_max, e.theta_min, e.theta_max)
    uext = np.full((w.size, 4), np.nan)
    if unstable and hopf.hopf_kind == "subcritical":
        for i, om in enumerate(w):
            if oh < om <= oc + (oc - oh):
                u = unstable_cycle(model, float(om), hopf=hopf)
                if u is not None:
                    uext[i] = (u.v_min, u.v_max, u.theta_min, u.theta_max)
    return BifurcationDiagram(
        omega=w,
        theta_star=th,
        v_star=v,
        stable=st,
        cycle=has,
        cycle_v_min=ext[:, 0],
        cycle_v_max=ext[:, 1],
        cycle_theta_min=ext[:, 2],
        cycle_theta_max=ext[:, 3],
        ucycle_v_min=uext[:, 0],
        ucycle_v_max=uext[:, 1],
        ucycle_theta_min=uext[:, 2],
        ucycle_theta_max=uext[:, 3],
        omega_hopf=float(oh),
        omega_cycle_end=float(oc),
        window=(float(oh), float(oc)) if oc > oh else None,
    )


# =====================================================================================
# Everything for `drumflow steady`
# =====================================================================================
@dataclass(frozen=True, eq=False)
class SteadyResult:
    """Steady continuous flow: branch, Hopf point, flow exponent, bifurcation diagram.

    See :meth:`to_dict` for the JSON contract.

    Parameters
    ----------
    model : DrumModel
        The parameters.
    branch : SteadyBranch
        The steady states (:func:`steady_branch`).
    hopf : HopfPoint
        The Hopf point (:func:`hopf_point`).
    flow : FlowExponent
        The flow curve near ``theta_r`` (:func:`flow_exponent`).
    diagram : BifurcationDiagram
        Steady flow and cycles against ``omega`` (:func:`bifurcation_diagram`).
    quick : bool
        Whether the reduced grids of ``analyse_steady(quick=True)`` were used.
    meta : dict
        Provenance (package version, elapsed time).

    Examples
    --------
    >>> r = analyse_steady(quick=True)  # doctest: +SKIP
    >>> r.hopf.hopf_kind  # doctest: +SKIP
    'subcritical'

    (Skipped: the full analysis runs many simulations, a minute or more; the parts are
    shown in the examples of :func:`hopf_point`, :func:`flow_exponent` and
    :func:`bifurcation_diagram`.)
    """

    model: DrumModel
    branch: SteadyBranch
    hopf: HopfPoint
    flow: FlowExponent
    diagram: BifurcationDiagram
    quick: bool
    meta: dict = field(default_factory=dict)

    @property
    def omega_cycle_end(self) -> float:
        """Largest fixed drive at which a run from rest still stops.

        Examples
        --------
        >>> m = DrumModel()
        >>> res = SteadyResult(m, steady_branch(m, [3e-4, 6e-4]), hopf_point(m), flow_exponent(m),
        ...                    bifurcation_diagram(m, [3e-4, 6e-4], unstable=False), quick=True)

        >>> round(res.omega_cycle_end, 10)
        0.0004741227
        """
        return self.diagram.omega_cycle_end

    @property
    def window(self) -> tuple[float, float] | None:
        """The bistable window ``(omega_hopf, omega_cycle_end)`` or None.

        Examples
        --------
        >>> m = DrumModel()
        >>> res = SteadyResult(m, steady_branch(m, [3e-4, 6e-4]), hopf_point(m), flow_exponent(m),
        ...                    bifurcation_diagram(m, [3e-4, 6e-4], unstable=False), quick=True)

        >>> lo, hi = res.window
        >>> round(hi - lo, 10)
        1.511e-07
        """
        return self.diagram.window

    def to_dict(self) -> dict:
        """JSON-ready dictionary.

        Keys: ``omega_hopf, theta_hopf, v_hopf, hopf_frequency, hopf_period, hopf_det,
        hopf_trace_slope, hopf_on_rising_branch, omega_r_minus_hopf, lyapunov_coefficient,
        hopf_kind, flow_exponent, flow_exponent_stderr, flow_prefactor,
        flow_prefactor_theory, flow_window, omega_cycle_end, omega_cycle_end_uncertainty
        (absolute, from :func:`drumflow.analysis.slowdown.omega_c`), coexistence_window,
        coexistence_width, omega_r, omega_m, theta_r, v_r, branch_omega, branch_theta,
        branch_v, branch_stable, branch_rising, branch_trace, branch_det, diagram,
        model, quick``.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> m = DrumModel()
        >>> res = SteadyResult(m, steady_branch(m, [3e-4, 6e-4]), hopf_point(m), flow_exponent(m),
        ...                    bifurcation_diagram(m, [3e-4, 6e-4], unstable=False), quick=True)

        >>> res.to_dict()["hopf_kind"]
        'subcritical'
        """
        h, f, d, b = self.hopf, self.flow, self.diagram, self.branch
        return {
            "omega_hopf": h.omega_hopf,
            "theta_hopf": h.theta_hopf,
            "v_hopf": h.v_hopf,
            "hopf_frequency": h.frequency,
            "hopf_period": h.period,
            "hopf_det": h.det,
            "hopf_trace_slope": h.trace_slope,
            "hopf_on_rising_branch": h.on_rising_branch,
            "omega_r_minus_hopf": h.omega_r_minus_hopf,
            "lyapunov_coefficient": h.lyapunov_coefficient,
            "hopf_kind": h.hopf_kind,
            "flow_exponent": f.exponent,
            "flow_exponent_stderr": f.stderr,
            "flow_prefactor": f.prefactor,
            "flow_prefactor_theory": f.prefactor_theory,
            "flow_window": [float(f.delta[0]), float(f.delta[-1])],
            "omega_cycle_end": d.omega_cycle_end,
            "omega_cycle_end_uncertainty": self.meta.get("cycle_end_uncertainty"),
            "coexistence_window": None if d.window is None else list(d.window),
            "coexistence_width": 0.0 if d.window is None else d.window[1] - d.window[0],
            "omega_r": self.model.omega_r,
            "omega_m": self.model.omega_m,
            "theta_r": self.model.theta_r,
            "v_r": self.model.v_r,
            "branch_omega": b.omega.tolist(),
            "branch_theta": b.theta.tolist(),
            "branch_v": b.v.tolist(),
            "branch_stable": b.stable.tolist(),
            "branch_rising": b.rising.tolist(),
            "branch_trace": b.trace.tolist(),
            "branch_det": b.det.tolist(),
            "diagram": d.to_dict(),
            "model": self.model.params(),
            "quick": self.quick,
        }


def analyse_steady(model: DrumModel | None = None, quick: bool = False) -> SteadyResult:
    """Compute the steady branch, the Hopf point, the flow exponent and the bifurcation diagram.

    Parameters
    ----------
    model : DrumModel, optional
        Parameters (the paper's defaults if omitted).
    quick : bool
        Fewer drives in the diagram and branch. The end of the cycle is
        :func:`drumflow.analysis.slowdown.omega_c` either way (the same number as
        ``drumflow slowdown``, to its uncertainty of about ``2e-16``).

    Returns
    -------
    SteadyResult
        The branch, the Hopf point, the flow exponent and the diagram.

    Raises
    ------
    ParameterError
        If ``model`` is not a DrumModel or ``quick`` not a bool.

    Examples
    --------
    >>> res = analyse_steady(quick=True)  # doctest: +SKIP
    >>> res.hopf.hopf_kind, res.to_dict()["flow_exponent"] < 0.5  # doctest: +SKIP
    ('subcritical', True)

    (Skipped: a few seconds, the runs of the bifurcation diagram; a smaller
    :class:`SteadyResult` is built in the examples of its methods.)
    """
    model = _check_model(model)
    if not isinstance(quick, (bool, np.bool_)):
        raise ParameterError(f"quick = {quick!r} must be True or False")
    hopf = hopf_point(model)
    flow = flow_exponent(model, n=13 if quick else 25)
    lo_w, hi_w = 0.2 * model.omega_r, 1.2 * model.omega_m
    n_branch = 120 if quick else 600
    w_branch = np.unique(
        np.concatenate(
            [
                np.geomspace(lo_w, hi_w, n_branch),
                # resolve the Hopf point and the window, both O(omega_r - omega_hopf) wide
                hopf.omega_hopf + np.linspace(-1, 1, 41 if quick else 201) * 5.0 * max(hopf.omega_r_minus_hopf, 1e-12),
            ]
        )
    )
    branch = steady_branch(model, w_branch)
    # the end of the cycle: the one omega_c of the package (slowdown.omega_c), to ~2e-16
    from .slowdown import omega_c as _omega_c

    crit = _omega_c(model)
    oc = crit.omega_c
    n_diag = 12 if quick else 40
    w_diag = np.concatenate(
        [
            np.linspace(lo_w, hi_w, n_diag),
            hopf.omega_hopf + np.linspace(-3, 3, 7 if quick else 25) * max(oc - hopf.omega_hopf, 1e-8),
        ]
    )
    diagram = bifurcation_diagram(
        model, w_diag, omega_hopf=hopf.omega_hopf, omega_cycle_end=oc, dense=4 if quick else 16
    )
    return SteadyResult(
        model=model,
        branch=branch,
        hopf=hopf,
        flow=flow,
        diagram=diagram,
        quick=bool(quick),
        meta={"cycle_end_uncertainty": crit.uncertainty},
    )
