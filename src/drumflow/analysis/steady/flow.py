"""The flow curve ``v*(theta)`` near the angle of repose and its exponent (Eq. 7).

:func:`flow_exponent` solves for the rising-branch velocity just above ``theta_r`` and fits
``v - v_r = A (theta - theta_r)^x`` (:class:`FlowExponent`), with the leading-order
prefactor from the Taylor coefficients at the fold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ...model import DrumModel, ParameterError, check_count, check_finite
from ...numerics.fits import fit_power_law
from ...numerics.jets import derivative_tensors
from ...numerics.roots import RTOL as _RTOL
from ...numerics.roots import XTOL as _XTOL
from .._checks import check_model as _check_model
from .field import _slip_accel, vector_field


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
