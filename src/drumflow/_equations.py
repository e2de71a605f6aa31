"""The model's equations, written once, compiled by the kernels and run by Python.

Every compiled kernel, the analyses' vector fields and the benchmark baseline evaluate
the model through this module:

.. math::

    \\dot v = \\sin\\theta - F(\\theta, v), \\qquad
    \\dot\\theta = -\\rho v \\tan\\theta + \\omega, \\qquad
    F(\\theta, v) = \\beta v^2 + D(v, \\cos\\theta),

with the dry part ``D`` of the friction law :attr:`~drumflow.friction.Params.law` taken
from :mod:`drumflow.friction` (its own functions, not copied). The functions take
``sin(theta)`` and ``cos(theta)`` rather than ``theta``: the kernels have them at hand.

Each function is a plain Python function registered with numba's
:func:`numba.extending.register_jitable`: a kernel that calls one compiles it (with the
kernels' ``error_model="numpy"``), and Python runs the very same function on floats, numpy
arrays and Taylor jets (:mod:`drumflow.numerics.jets`) alike. One text, run both ways.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from . import friction as _law
from .friction import Params

__all__ = [
    "Params",
    "dry",
    "dry_derivatives",
    "friction",
    "accel",
    "slip_drift",
    "jacobian",
    "fold_velocity",
    "fold_gap",
]

#: Registers a Python function for use inside compiled kernels, with the error model of numpy
#: (a division by zero gives inf or NaN instead of raising) and without fast-math: the
#: equations are compiled the same way whatever the calling kernel's own flags (the fast
#: path's kernel contracts its own arithmetic into fused multiply-adds; these stay exact IEEE).
_shared = register_jitable(error_model="numpy", fastmath=False)

#: The dry friction of each law and its derivatives: :mod:`drumflow.friction`'s own functions.
dry = _shared(_law.dry)
dry_derivatives = _shared(_law.dry_derivatives)


@_shared
def friction(v, c, p):
    """``F = beta v^2 + D(v, cos theta)``."""
    return p.beta * v * v + dry(v, c, p)


@_shared
def accel(v, s, c, p):
    """``dv/dt = sin(theta) - F(theta, v)`` during slip (``s, c`` = sine, cosine of theta)."""
    return s - p.beta * v * v - dry(v, c, p)


@_shared
def slip_drift(v, s, c, omega, p):
    """``(dv/dt, dtheta/dt)`` during slip: ``(sin - F, -rho v tan(theta) + omega)``."""
    return accel(v, s, c, p), -p.rho * v * s / c + omega


@_shared
def jacobian(v, s, c, p):
    """Jacobian ``((d f_v/dv, d f_v/dtheta), (d f_theta/dv, d f_theta/dtheta))`` of :func:`slip_drift`.

    ``d f_v/dv = -2 beta v - dD/dv``, ``d f_v/dtheta = cos(theta) + sin(theta) dD/dc``,
    ``d f_theta/dv = -rho tan(theta)``, ``d f_theta/dtheta = -rho v / cos^2(theta)``.
    """
    dv, dc = dry_derivatives(v, c, p)
    return -2.0 * p.beta * v - dv, c + s * dc, -p.rho * s / c, -p.rho * v / (c * c)


@_shared
def fold_velocity(c, p):
    """``v_r(theta) = sqrt(k cos theta)``, the fold of the fast subsystem."""
    return np.sqrt(p.k * c)


@_shared
def fold_gap(v, c, p):
    """``v - v_r(theta)``: positive above the fold of ``F(theta, .)``."""
    return v - np.sqrt(p.k * c)
