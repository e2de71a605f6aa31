"""Event roots on a step's dense output: stops, onsets, peaks and the fold D.

:func:`event_value` is the event function of each kind on the interpolant, :func:`event_root`
its root by the Illinois method of the 0-D kernels.
"""

from __future__ import annotations

import math

from ..._kernels import illinois_done, illinois_point, illinois_update
from .dense import dder, dval
from .equations import iface_sine
from .layout import _jit


@_jit
def event_value(kind, j, Q, y0, hh, tau, n, surf, sm, k):
    """0: ``v_j`` (stop), 1: ``sin(theta_m) - sin(theta_j)`` (onset), 2: ``dv_j/dt`` (peak), 3: ``v_j - v_r(theta_j)`` (fold).

    ``surf`` is the :class:`~drumflow.spatial.surface.Surface` (its ``1 / l`` gives the sine).
    """
    if kind == 0:
        return dval(Q, y0, hh, n + j, tau)
    if kind == 2:
        return dder(Q, n + j, tau)
    sj = iface_sine(dval(Q, y0, hh, j, tau), dval(Q, y0, hh, j + 1, tau), surf.inv_ell)
    if kind == 1:
        return sm - sj
    return dval(Q, y0, hh, n + j, tau) - math.sqrt(k * math.sqrt(max(1.0 - sj * sj, 0.0)))


@_jit
def event_root(kind, j, Q, y0, hh, a, b, ga, gb, n, surf, sm, k):
    """Root of :func:`event_value` between fractions ``a`` and ``b`` (opposite signs): the Illinois
    method of the 0-D kernels (:func:`drumflow._kernels.dense_root`)."""
    side = 0
    for _ in range(200):
        if illinois_done(a, b, gb):
            break
        x = illinois_point(a, b, ga, gb)
        gx = event_value(kind, j, Q, y0, hh, x, n, surf, sm, k)
        a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, x, gx)
    return b
