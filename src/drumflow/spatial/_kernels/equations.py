"""The equations of the spatial drum: the drift, the noise's height increments, the chord angle.

State vector ``y`` (length ``2 N``): ``y[0:N]`` the column heights ``h_i``, ``y[N:2N-1]``
the interface velocities ``v_j``, ``y[2N-1]`` the mass carried so far,
``M = int sum_j q_j dt``. The angles are derived, ``sin(theta_j) = (h_j - h_{j+1}) / l``, so
the equations need no trigonometric call (``cos = sqrt(1 - sin^2)``). Every update of ``h``
is in flux form, so ``sum_i h_i`` is conserved by the schemes to round-off.

The local drift and friction are :func:`drumflow._equations.accel`. ``docs/spatial.md``
states the model.
"""

from __future__ import annotations

import math

from ..._equations import accel
from .disorder import iface_params
from .layout import _jit


@_jit
def iface_sine(h_left, h_right, inv_ell):
    """``sin(theta_j) = (h_j - h_{j+1}) / l``, as ``(h_j - h_{j+1}) (1 / l)``: every kernel computes it so, bit for bit."""
    return (h_left - h_right) * inv_ell


@_jit
def drift(y, n, slip, w, p, ell, lam, kappa, dis, out, s, c, X):
    """Drift of ``y`` into ``out``; ``s, c`` receive the interfaces' sine and cosine, ``X`` the columns' abscissae.

    ``dh_i/dt = q_{i-1} - q_i - omega (X_i - mean X)`` with ``q_j = lam v_j s_j`` and
    ``q_{-1} = q_{N-1} = 0`` (closed walls); ``X_{i+1} = X_i + l c_i`` is the horizontal
    position of column ``i``, so the rotation term is the rigid rotation of the surface
    about its centroid (``dtheta_j/dt = omega``, ``sum_i dh_i/dt = 0``).
    ``dv_j/dt = sin - F`` (+ ``kappa`` coupling to sliding neighbours) while sliding, 0 while stuck.
    Returns True if some ``|sin(theta_j)| >= 1`` (a vertical surface: outside the model).
    """
    m = n - 1
    bad = False
    # one division per call: the interfaces' sines are height differences times 1/l
    inv_ell = 1.0 / ell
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
        qi = lam * vj * sj
        out[j] = qprev - qi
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
    out[2 * n - 1] = msum
    return bad


@_jit
def noise_increment(n, ell, c, dw, out, U):
    """Height increments that turn each interface by ``dw_j`` and keep ``sum h``: ``-(U_i - mean U)``, ``U_{i+1} = U_i + l c_i dw_i``."""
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
