"""The model's equations, written once and compiled.

Every compiled kernel, the analyses' vector fields and the benchmark baseline evaluate
the model through this module:

.. math::

    \\dot v = \\sin\\theta - F(\\theta, v), \\qquad
    \\dot\\theta = -\\rho v \\tan\\theta + \\omega, \\qquad
    F(\\theta, v) = \\beta v^2 + D(v, \\cos\\theta),

with the dry part ``D`` of the friction law :attr:`~drumflow.friction.Params.law` taken
from :mod:`drumflow.friction` (compiled here, not copied). The functions take
``sin(theta)`` and ``cos(theta)`` rather than ``theta``: the kernels have them at hand.
:data:`generic` holds the same code run by Python, for floats, numpy arrays and Taylor
jets alike.
"""

from __future__ import annotations

import types

import numba as nb
import numpy as np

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
    "generic",
]

_jit = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy")

#: The dry friction of each law and its derivatives, compiled from :mod:`drumflow.friction`.
dry = _jit(_law.dry)
dry_derivatives = _jit(_law.dry_derivatives)


@_jit
def friction(v, c, p):
    """``F = beta v^2 + D(v, cos theta)``."""
    return p.beta * v * v + dry(v, c, p)


@_jit
def accel(v, s, c, p):
    """``dv/dt = sin(theta) - F(theta, v)`` during slip (``s, c`` = sine, cosine of theta)."""
    return s - p.beta * v * v - dry(v, c, p)


@_jit
def slip_drift(v, s, c, omega, p):
    """``(dv/dt, dtheta/dt)`` during slip: ``(sin - F, -rho v tan(theta) + omega)``."""
    return accel(v, s, c, p), -p.rho * v * s / c + omega


@_jit
def jacobian(v, s, c, p):
    """Jacobian ``((d f_v/dv, d f_v/dtheta), (d f_theta/dv, d f_theta/dtheta))`` of :func:`slip_drift`.

    ``d f_v/dv = -2 beta v - dD/dv``, ``d f_v/dtheta = cos(theta) + sin(theta) dD/dc``,
    ``d f_theta/dv = -rho tan(theta)``, ``d f_theta/dtheta = -rho v / cos^2(theta)``.
    """
    dv, dc = dry_derivatives(v, c, p)
    return -2.0 * p.beta * v - dv, c + s * dc, -p.rho * s / c, -p.rho * v / (c * c)


@_jit
def fold_velocity(c, p):
    """``v_r(theta) = sqrt(k cos theta)``, the fold of the fast subsystem."""
    return np.sqrt(p.k * c)


@_jit
def fold_gap(v, c, p):
    """``v - v_r(theta)``: positive above the fold of ``F(theta, .)``."""
    return v - np.sqrt(p.k * c)


# ------------------------------------------------------------------ the same code, run by Python
_COMPOSED = ("friction", "accel", "slip_drift", "jacobian", "fold_velocity", "fold_gap")


def _generic_namespace() -> types.SimpleNamespace:
    """The functions of this module as plain Python functions calling each other.

    The laws are :mod:`drumflow.friction`'s own functions; each composed function is the
    compiled function's code object bound to a copy of this module's globals in which the
    compiled names point to their Python twins. One text of the equations, run on any
    type with ``+ - * /`` (and ``exp`` for the exponential law).
    """
    g = dict(globals())
    ns = {"dry": _law.dry, "dry_derivatives": _law.dry_derivatives}
    for name in _COMPOSED:
        f = g[name].py_func
        ns[name] = types.FunctionType(f.__code__, g, name, f.__defaults__, f.__closure__)
        ns[name].__doc__ = f.__doc__
    g.update(ns)
    return types.SimpleNamespace(**ns)


#: The equations as Python functions (see :func:`_generic_namespace`).
generic = _generic_namespace()
