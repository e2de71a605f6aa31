"""Dense output of a step: the quartic Dormand-Prince interpolant, its derivative, and the profile samples.

The cubic Hermite interpolant of :func:`drumflow.spatial._kernels.rk4.hermite` is written in the
same form (``Q[:, 3] = 0``), so both schemes read their samples and events through :func:`dval`.
"""

from __future__ import annotations

from ..._kernels import omega_at
from .layout import R_N_SAMP, R_NEXT_SAMPLE, _jit


@_jit
def dval(Q, y0, hh, i, tau):
    """Component ``i`` of the quartic Dormand-Prince interpolant at fraction ``tau``."""
    return y0[i] + hh * tau * (Q[i, 0] + tau * (Q[i, 1] + tau * (Q[i, 2] + tau * Q[i, 3])))


@_jit
def dder(Q, i, tau):
    """``d y_i / dt`` of the interpolant at fraction ``tau``."""
    return Q[i, 0] + tau * (2.0 * Q[i, 1] + tau * (3.0 * Q[i, 2] + tau * 4.0 * Q[i, 3]))


@_jit
def dense_samples(Q, y0, hh, t, t1, n, slip, R, samples, cap, every, pt, pw):
    """The profile samples due in ``(t, t1]``, from the step's interpolant ``Q`` (a stuck interface's ``v`` is 0)."""
    while R[R_NEXT_SAMPLE] <= t1 and R[R_N_SAMP] < cap:
        ts = R[R_NEXT_SAMPLE]
        r = (ts - t) / hh
        row = int(R[R_N_SAMP])
        samples[row, 0] = ts
        samples[row, 1] = omega_at(ts, pt, pw)
        for i in range(n):
            samples[row, 2 + i] = dval(Q, y0, hh, i, r)
        for j in range(n - 1):
            samples[row, 2 + n + j] = max(dval(Q, y0, hh, n + j, r), 0.0) if slip[j] else 0.0
        R[R_N_SAMP] = row + 1
        R[R_NEXT_SAMPLE] = ts + every
