"""The equations of the spatial drum: the drift, the noise's height increments, the chord angle.

State vector ``y`` (length ``3 N - 1``, :func:`~.layout.state_size`): ``y[0:N]`` the column
heights ``h_i``, ``y[N:2N-1]`` the interface velocities ``v_j``, ``y[2N-1]`` the mass carried so
far, ``M = int sum_j q_j dt``, and ``y[2N:3N-1]`` the mass each interface has carried,
``M_j = int q_j dt`` (the sizes of the space-time clusters). The angles are derived, ``sin(theta_j) = (h_j - h_{j+1}) / l``, so
the equations need no trigonometric call (``cos = sqrt(1 - sin^2)``). Every update of ``h``
is in flux form, so ``sum_i h_i`` is conserved by the schemes to round-off.

The local drift and friction are :func:`drumflow._equations.accel`; the flux law, the layer
factor and the surface's parameters are :mod:`drumflow.spatial.surface` (its :func:`flux`
registered here, so the drift compiles that text). Every kernel passes the same two objects:
``surf``, the :class:`~drumflow.spatial.surface.Surface` of the model, and ``geo``, the
:class:`Geometry` that :func:`drift` fills with the sines, cosines and abscissae of the state it
evaluates. ``docs/spatial.md`` states the model.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..._equations import _shared, accel
from ..surface import flux as _flux
from .disorder import iface_params
from .layout import _jit, iface_mass_offset, mass_index

#: The flux law ``q_j = lambda v_j sin(theta_j)``: :func:`drumflow.spatial.surface.flux` itself,
#: compiled by the kernels that call it (the options of :mod:`drumflow._equations`).
flux = _shared(_flux)


class Geometry(NamedTuple):
    """The surface of the state :func:`drift` last evaluated: what it fills besides the drift.

    Parameters
    ----------
    s, c : numpy.ndarray
        ``sin(theta_j)`` and ``cos(theta_j)`` of the ``N - 1`` interfaces.
    X : numpy.ndarray
        The horizontal positions ``X_i`` of the ``N`` columns (``X_0 = 0``).
    """

    s: np.ndarray
    c: np.ndarray
    X: np.ndarray


@_jit
def geometry(n):
    """A :class:`Geometry` for ``n`` columns (its arrays uninitialised until a :func:`drift` fills them)."""
    return Geometry(np.empty(n - 1), np.empty(n - 1), np.empty(n))


@_jit
def iface_sine(h_left, h_right, inv_ell):
    """``sin(theta_j) = (h_j - h_{j+1}) / l``, as ``(h_j - h_{j+1}) (1 / l)``: every kernel computes it so, bit for bit."""
    return (h_left - h_right) * inv_ell


@_jit
def drift(y, slip, w, p, dis, surf, out, geo):
    """Drift of the state ``y`` (``3 N - 1`` entries) into ``out`` at drive ``w``; returns True if the surface is vertical somewhere.

    .. math::

        \\frac{dh_i}{dt} = q_{i-1} - q_i - \\omega (X_i - \\overline X), \\qquad
        q_j = \\lambda v_j \\sin\\theta_j, \\qquad q_{-1} = q_{N-1} = 0,

        \\frac{dv_j}{dt} = \\sin\\theta_j - F(\\theta_j, v_j)
        + \\kappa \\sum_{k = j \\pm 1,\\ \\text{sliding}} (v_k - v_j) \\quad \\text{(sliding; 0 stuck)},

    ``dM/dt = sum_j q_j``, ``dM_j/dt = q_j``. ``q_j`` is :func:`flux` (``lambda = surf.lam``), ``F`` the law of
    ``p`` (``dis``: the interfaces' own under disorder, :func:`~.disorder.iface_params`),
    ``kappa = surf.kappa``; the closed walls give ``q_{-1} = q_{N-1} = 0``. ``X_{i+1} = X_i + l c_i``
    is the horizontal position of column ``i``, so the rotation term is the rigid rotation of
    the surface about its centroid (``dtheta_j/dt = omega``, ``sum_i dh_i/dt = 0``).

    Parameters
    ----------
    y : numpy.ndarray
        The state: heights ``h_i``, velocities ``v_j``, carried mass ``M``.
    slip : numpy.ndarray
        Which interfaces slide (``uint8``).
    w : float
        The drive ``omega``.
    p, dis
        The friction parameters (:class:`drumflow.friction.Params`) and the disorder table
        (``SpatialModel.disorder_table``, empty for a uniform surface).
    surf : drumflow.spatial.surface.Surface
        The coupling and geometry (``l``, ``1 / l``, ``lambda``, ``kappa``).
    out : numpy.ndarray
        Receives the drift, ``3 N - 1`` entries.
    geo : Geometry
        Receives ``sin(theta_j)``, ``cos(theta_j)`` and ``X_i`` of ``y``.

    Returns
    -------
    bool
        True if some ``|sin(theta_j)| >= 1`` (a vertical surface: outside the model).
    """
    s, c, X = geo.s, geo.c, geo.X
    n = X.size  # one abscissa per column
    m = n - 1
    jm = iface_mass_offset(n)  # M_j at jm + j
    ell = surf.ell
    lam = surf.lam
    kappa = surf.kappa
    bad = False
    # the interfaces' sines are height differences times 1/l (surf.inv_ell: no division per call)
    inv_ell = surf.inv_ell
    # one pass over the interfaces: sine, cosine, abscissa, flux and Newton's law of each (the
    # rotation term needs the mean abscissa, so it is added in a second pass over the columns;
    # out[i] holds q_{i-1} - q_i meanwhile, and the sums run in the order of the columns)
    X[0] = 0.0
    acc = 0.0
    qprev = 0.0
    msum = 0.0
    for j in range(m):
        sj = iface_sine(y[j], y[j + 1], inv_ell)
        x = 1.0 - sj * sj
        if not x > 0.0:
            bad = True
            x = 1e-300
        cj = math.sqrt(x)
        s[j] = sj
        c[j] = cj
        X[j + 1] = X[j] + ell * cj
        acc += X[j + 1]
        vj = y[n + j]
        qi = flux(vj, sj, lam)
        out[j] = qprev - qi
        out[jm + j] = qi
        msum += qi
        qprev = qi
        if slip[j]:
            a = accel(vj, sj, cj, iface_params(p, dis, j))
            if kappa != 0.0:
                if j > 0 and slip[j - 1]:
                    a += kappa * (y[n + j - 1] - vj)
                if j < m - 1 and slip[j + 1]:
                    a += kappa * (y[n + j + 1] - vj)
            out[n + j] = a
        else:
            out[n + j] = 0.0
    out[m] = qprev - 0.0
    xbar = acc / n
    for i in range(n):
        out[i] = out[i] - w * (X[i] - xbar)
    out[mass_index(n)] = msum
    return bad


@_jit
def noise_increment(surf, c, dw, out, U):
    """Height increments into ``out`` (``N``) that turn each interface by ``dw_j`` and keep ``sum h``.

    ``out_i = -(U_i - mean U)``, ``U_{i+1} = U_i + l c_i dw_i`` (``l = surf.ell``; ``c`` the cosines
    ``geo.c`` of the last :func:`drift`, the array alone: the whole :class:`Geometry` is 14 more
    argument words per call, 1 % of an RK4 step; ``U`` a work array of ``N`` entries).
    """
    n = out.size
    ell = surf.ell
    U[0] = 0.0
    acc = 0.0
    for i in range(1, n):
        U[i] = U[i - 1] + ell * c[i - 1] * dw[i - 1]
        acc += U[i]
    ubar = acc / n
    for i in range(n):
        out[i] = -(U[i] - ubar)


@_jit
def chord_angle(h0, hn, ltot):
    """The mean surface angle ``arcsin((h_0 - h_{N-1}) / L)`` (``theta`` itself at ``N = 2``)."""
    return math.asin(min(1.0, max(-1.0, (h0 - hn) / ltot)))
