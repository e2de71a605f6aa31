"""The slip field at a fixed drive and its analytic Jacobian.

The deterministic slip equations ``x = (v, theta) -> (dv/dt, dtheta/dt)`` at fixed ``omega``
(:func:`vector_field`), their Jacobian with respect to ``(v, theta)`` (:func:`slip_jacobian`;
:func:`jacobian` is its deprecated form with the arguments ``(theta, v)``), and the float
slip acceleration ``sin(theta) - F(theta, v)`` whose roots the other modules solve for.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from ... import _equations as _eq
from ...model import DrumModel
from ...numerics.jets import sincos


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
    drift = _eq.slip_drift

    def f(x: Sequence) -> list:
        v, th = x
        s, c = sincos(th)
        return list(drift(v, s, c, omega, p))

    return f


def slip_jacobian(model: DrumModel, v, theta) -> np.ndarray:
    """Analytic Jacobian of ``(dv/dt, dtheta/dt)`` with respect to ``(v, theta)``, shape ``(..., 2, 2)``.

    The entries are :func:`drumflow._equations.jacobian`'s.

    Parameters
    ----------
    model : DrumModel
        The parameters.
    v : float or array of float
        Avalanche velocity.
    theta : float or array of float
        Surface angle.

    Returns
    -------
    numpy.ndarray
        ``J[..., i, j] = d f_i / d x_j`` with ``f = (dv/dt, dtheta/dt)``, ``x = (v, theta)``.

    Examples
    --------
    >>> J = slip_jacobian(DrumModel(), 0.5, 0.7)
    >>> J.shape, round(float(J[0, 0]), 4)
    ((2, 2), 0.2313)
    """
    theta = np.asarray(theta, dtype=float)
    v = np.asarray(v, dtype=float)
    with np.errstate(under="ignore"):  # the exponential law underflows to 0 far out: harmless
        jvv, jvt, jtv, jtt = _eq.jacobian(v, np.sin(theta), np.cos(theta), model.kernel_params())
    J = np.empty((*np.broadcast(theta, v).shape, 2, 2))
    J[..., 0, 0] = jvv
    J[..., 0, 1] = jvt
    J[..., 1, 0] = jtv
    J[..., 1, 1] = jtt
    return J


def jacobian(model: DrumModel, theta, v) -> np.ndarray:
    """Deprecated: :func:`slip_jacobian` with the arguments in the order ``(theta, v)``.

    .. deprecated:: 0.1.0
        ``jacobian(model, theta, v)`` will be removed in the next release: use
        ``slip_jacobian(model, v, theta)``, which takes ``(v, theta)`` like the rest of
        :mod:`drumflow.analysis.steady`. The matrix is the same.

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
        ``slip_jacobian(model, v, theta)``.

    Warns
    -----
    DeprecationWarning
        Always, naming :func:`slip_jacobian`.

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore", DeprecationWarning)
    ...     J = jacobian(DrumModel(), 0.7, 0.5)
    >>> bool((J == slip_jacobian(DrumModel(), 0.5, 0.7)).all())
    True
    """
    warnings.warn(
        "drumflow.analysis.steady.jacobian(model, theta, v) is deprecated and will be removed in the next "
        "release; use drumflow.analysis.steady.slip_jacobian(model, v, theta) (the same matrix)",
        DeprecationWarning,
        stacklevel=2,
    )
    return slip_jacobian(model, v, theta)


def _slip_accel(p, theta: float, v: float) -> float:
    """``sin(theta) - F(theta, v)`` for floats."""
    return float(_eq.accel(v, math.sin(theta), math.cos(theta), p))
