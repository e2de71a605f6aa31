"""The Hopf point of the steady branch and its first Lyapunov coefficient.

:func:`hopf_point` parametrises the branch by ``v`` through the fold, finds where the trace
of the Jacobian vanishes on its falling side and decides the kind of the bifurcation from
``l1`` (:class:`HopfPoint`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq

from ...model import DrumModel, ParameterError
from ...numerics.hopf import first_lyapunov_coefficient
from ...numerics.jets import derivative_tensors
from ...numerics.roots import RTOL as _RTOL
from ...numerics.roots import XTOL as _XTOL
from .._checks import check_model as _check_model
from .field import _slip_accel, slip_jacobian, vector_field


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
    J = slip_jacobian(model, v, th)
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
    J = slip_jacobian(model, vh, th)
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
