"""The stochastic Heun kernel :func:`run_sde`, at a fixed step.

Independent noise on every interface angle, stochastic Heun at a fixed step (Stratonovich, as
the 0-D kernel), events by linear interpolation inside the step. The predictor and corrector
are also the step of :func:`drumflow.spatial._kernels.adaptive.run_sde_adaptive`.
"""

from __future__ import annotations

import math

from ..._kernels import omega_at
from .episodes import limits
from .equations import drift, noise_increment
from .layout import C_COMMON, R_N_STEPS, R_T, STATUS_VERTICAL, _jit
from .sde import _heun_workspace, brownian_increments, sde_controls, sde_events, sde_start


@_jit
def heun_predictor(y, f0, g0, hh, n, yp):
    """Heun's predictor ``yp = y + f(y) h + G(y) dW``: the noise ``g0`` moves the ``n`` heights only."""
    for i in range(y.size):
        yp[i] = y[i] + f0[i] * hh
    for i in range(n):
        yp[i] += g0[i]


@_jit
def heun_corrector(y, f0, f1, g0, g1, hh, n, y1):
    """Heun's corrector ``y1 = y + (f(y) + f(yp)) h / 2 + (G(y) + G(yp)) dW / 2`` (Stratonovich)."""
    for i in range(y.size):
        y1[i] = y[i] + 0.5 * (f0[i] + f1[i]) * hh
    for i in range(n):
        y1[i] += 0.5 * (g0[i] + g1[i])


@_jit
def run_sde(p, pt, pw, y, slip, ever, R, Cc, rows, samples, rng, dis, surf, iv, ilog):
    """Stochastic Heun at fixed step ``dt`` with independent noise ``sqrt(D0 dt) xi_j`` on every interface angle.

    .. math::

        \\tilde y = y_n + f(y_n) h + G(y_n) \\Delta W, \\qquad
        y_{n+1} = y_n + \\tfrac12 [f(y_n) + f(\\tilde y)] h + \\tfrac12 [G(y_n) + G(\\tilde y)] \\Delta W,

    ``G`` the flux-form height increments of :func:`noise_increment` (Stratonovich; the angle
    noise is additive). Onsets and stops are the roots of the linear interpolant inside the
    step, processed in time order; a stop sets ``v_j = 0`` and the interface sticks. ``dis`` and
    ``surf`` are the disorder table and the :class:`~drumflow.spatial.surface.Surface` of the model,
    ``iv`` and ``ilog`` the open slips and the log of finished ones.
    """
    n = slip.size + 1
    m = n - 1
    nv = y.size
    dt, d0, tstop, thr, floor, every = sde_controls(Cc)
    common = Cc[C_COMMON] != 0.0
    sampling = every > 0.0
    cap = samples.shape[0] if sampling else 0
    sm = math.sin(p.theta_m)
    const = pt.size == 1
    w_c = pw[0]
    f0, f1, yp, y1, g0, g1, dw, sa, U, geo, ev_tau, ev_j, ev_kind = _heun_workspace(n, nv)
    t = R[R_T]
    n_steps = 0
    status = -1
    w = w_c if const else omega_at(t, pt, pw)
    sde_start(p, dis, surf, y, slip, ever, R, w, f0, geo, sm, iv)
    while True:
        status = limits(R, Cc, t, rows, cap, sampling, ilog, m)
        if status >= 0:
            break
        hh = min(dt, tstop - t)
        brownian_increments(rng, d0, hh, m, dw, geo.s, sa, common)
        t1 = t + hh
        n_steps += 1
        w1 = w_c if const else omega_at(t1, pt, pw)
        noise_increment(surf, geo.c, dw, g0, U)
        heun_predictor(y, f0, g0, hh, n, yp)
        bad = drift(yp, slip, w1, p, dis, surf, f1, geo)
        noise_increment(surf, geo.c, dw, g1, U)
        heun_corrector(y, f0, f1, g0, g1, hh, n, y1)
        sde_events(
            p, pt, pw, y, y1, sa, f0, slip, ever, R, rows, samples, cap, sampling, every, t, hh, n, surf, sm, thr,
            floor, const, w_c, ev_tau, ev_j, ev_kind, dis, iv, ilog,
        )  # fmt: skip
        for i in range(nv):
            y[i] = y1[i]
        t = t1
        w = w1
        bad |= drift(y, slip, w, p, dis, surf, f0, geo)
        if bad:
            status = STATUS_VERTICAL
            break
    R[R_T] = t
    R[R_N_STEPS] += n_steps
    return status
