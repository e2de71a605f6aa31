"""The classical Runge-Kutta kernel :func:`run_sde_rk4`, on the noise's piecewise-linear path.

The classical Runge-Kutta method on the noise's piecewise-linear path (Wong-Zakai) at a fixed
step, events on the step's cubic Hermite interpolant, the backward flux after a stop inside the
step returned.
"""

from __future__ import annotations

import math

import numpy as np

from ..._equations import accel
from ..._kernels import omega_at
from .dense import dder, dense_samples, dval
from .disorder import iface_k, iface_params, iface_sm
from .episodes import ep_onset, ep_peak, ep_stop, limits
from .equations import chord_angle, drift, iface_sine, noise_increment
from .events import event_root, event_value
from .layout import (
    C_COMMON,
    IV_PEAK,
    PH_BC,
    PH_CD,
    PH_DA,
    R_INAV,
    R_J_B,
    R_JB_DONE,
    R_N_STEPS,
    R_PH,
    R_T,
    R_T_D,
    R_V_PEAK,
    STATUS_VERTICAL,
    _jit,
    iface_mass_offset,
    mass_index,
)
from .sde import _heun_workspace, brownian_increments, sde_controls, sde_start, sort_events


@_jit
def hermite(y, y1, k0, k1, hh, Q):
    """The cubic Hermite interpolant of a step in the form of :func:`dval`, from the ends and their derivatives.

    ``y(tau) = y_0 + h tau (Q_0 + tau (Q_1 + tau Q_2))``, ``Q_3 = 0``, with ``y(1) = y_1`` and
    ``y'(0) = k_0``, ``y'(1) = k_1``. Every coefficient of the heights is a difference of fluxes, so
    the interpolated ``sum_i h_i`` is the conserved one.
    """
    inv_h = 1.0 / hh
    for i in range(y.size):
        d = (y1[i] - y[i]) * inv_h
        Q[i, 0] = k0[i]
        Q[i, 1] = 3.0 * d - 2.0 * k0[i] - k1[i]
        Q[i, 2] = k0[i] + k1[i] - 2.0 * d
        Q[i, 3] = 0.0


@_jit
def rk_events(
    p, pt, pw, y, y1, Q, sa, slip, ever, R, rows, samples, cap, sampling, every, t, hh, n, surf, sm, thr, floor,
    const, w_c, ev_tau, ev_j, ev_kind, dis, iv, ilog,
):  # fmt: skip
    """The events of one step of :func:`run_sde_rk4`, located on its cubic Hermite interpolant ``Q``.

    Onsets, stops, every sliding interface's maximum (``v_peak``, and C of the onset interface)
    and the fold D are the roots of :func:`event_value` on ``Q`` (as in :func:`run_det`, but the
    step is not cut: the events are processed in time order at its end). An interface that stops
    at fraction ``r`` sticks with ``v = 0``, and the mass its negative velocity carried back over
    ``(r, 1]`` (``l q`` with ``v`` linear from 0 to ``v(1)``) is returned to the columns, to
    ``M`` and to its ``M_j``: a stop then costs ``O(h^3)``, not ``O(h^2)``. Returns True if an event
    changed the state.
    """
    m = n - 1
    im = mass_index(n)
    jm = iface_mass_offset(n)  # M_j at jm + j
    t1 = t + hh
    kf = p.k
    inv_ell = surf.inv_ell
    ne = 0
    jb = int(R[R_J_B]) if R[R_INAV] != 0.0 and R[R_JB_DONE] == 0.0 else -1
    vpk = 0.0
    for j in range(m):
        if not slip[j]:
            s1 = iface_sine(y1[j], y1[j + 1], inv_ell)
            smj = iface_sm(sm, dis, j)
            if s1 > smj:
                g0 = smj - sa[j]
                r = event_root(1, j, Q, y, hh, 0.0, 1.0, g0, smj - s1, n, surf, smj, kf) if g0 > 0.0 else 0.0
                ev_tau[ne] = r
                ev_j[ne] = j
                ev_kind[ne] = 1
                ne += 1
            continue
        v0 = y[n + j]
        v1 = y1[n + j]
        send = 1.0
        stop = v1 < 0.0
        if stop:
            send = event_root(0, j, Q, y, hh, 0.0, 1.0, v0, v1, n, surf, sm, kf) if v0 > 0.0 else 0.0
            ev_tau[ne] = send
            ev_j[ne] = j
            ev_kind[ne] = 0
            ne += 1
        else:
            vpk = max(vpk, v1)
            iv[j, IV_PEAK] = max(iv[j, IV_PEAK], v1)
        # a maximum of v_j inside [0, send]: v_peak, and C when it is the onset interface's
        tc = 0.0
        a0 = Q[n + j, 0]
        a1 = dder(Q, n + j, send)
        # located only where it can matter: C of the onset interface, or a maximum that may pass the
        # episode's peak (the Hermite cubic exceeds max(v0, v1) by at most 4/27 h (|v'(0)| + |v'(1)|))
        if (
            a0 > 0.0
            and a1 <= 0.0
            and send > 0.0
            and (
                (j == jb and R[R_PH] == PH_BC)
                or max(v0, v1) + 4.0 / 27.0 * hh * (a0 + abs(dder(Q, n + j, 1.0))) > R[R_V_PEAK]
            )
        ):
            rc = event_root(2, j, Q, y, hh, 0.0, send, a0, a1, n, surf, sm, kf)
            was = R[R_PH]
            ep_peak(R, j, t + rc * hh, dval(Q, y, hh, n + j, rc), thr, iv)
            if j == jb and R[R_PH] != was:
                tc = rc
        if j == jb and R[R_PH] == PH_CD:
            kj = iface_k(kf, dis, j)
            g0 = event_value(3, j, Q, y, hh, tc, n, surf, sm, kj)
            g1 = event_value(3, j, Q, y, hh, send, n, surf, sm, kj)
            if g0 > 0.0 and g1 <= 0.0:
                R[R_T_D] = t + event_root(3, j, Q, y, hh, tc, send, g0, g1, n, surf, sm, kj) * hh
                R[R_PH] = PH_DA
    R[R_V_PEAK] = max(R[R_V_PEAK], vpk)
    if sampling:
        dense_samples(Q, y, hh, t, t1, n, slip, R, samples, cap, every, pt, pw)
    sort_events(ev_tau, ev_j, ev_kind, ne)
    for e in range(ne):
        r = ev_tau[e]
        j = ev_j[e]
        te = t + r * hh
        thc = chord_angle(dval(Q, y, hh, 0, r), dval(Q, y, hh, m, r), surf.length)
        me = dval(Q, y, hh, im, r)
        mj = dval(Q, y, hh, jm + j, r)
        if ev_kind[e] == 1:
            slip[j] = 1
            # the step ran the interface stuck: give it the velocity it gained over (r, 1], the
            # acceleration rising linearly from 0 at theta_m (so the onset costs O(h^3) in v)
            s1 = iface_sine(y1[j], y1[j + 1], inv_ell)
            a1 = accel(0.0, s1, math.sqrt(max(1.0 - s1 * s1, 0.0)), iface_params(p, dis, j))
            y1[n + j] = max(0.0, 0.5 * a1 * (1.0 - r) * hh)
            ep_onset(R, ever, j, te, thc, w_c if const else omega_at(te, pt, pw), me, iv, mj)
        else:
            # the flux of v < 0 after the stop, l q = lam v sin over (r, 1] with v linear to v(1), undone:
            # (the law of equations.flux integrated; its product in the order lam, sin, v, which a
            # reordering would change in the last bit)
            back = surf.lam * iface_sine(y1[j], y1[j + 1], inv_ell) * 0.5 * y1[n + j] * (1.0 - r) * hh
            y1[j] += back
            y1[j + 1] -= back
            y1[im] -= back
            y1[jm + j] -= back
            y1[n + j] = 0.0
            slip[j] = 0
            ep_stop(R, ever, j, te, thc, me, rows, thr, floor, iv, ilog, mj)
    return ne > 0


@_jit
def run_sde_rk4(p, pt, pw, y, slip, ever, R, Cc, rows, samples, rng, dis, surf, iv, ilog):
    """Classical Runge-Kutta at fixed step ``dt`` on the piecewise-linear path of the noise (``method="rk4"``).

    .. math::

        y' = f(y) + G(y) \\Delta W / h \\quad \\text{on } [t_n, t_n + h],

    the Wong-Zakai equation of the Stratonovich SDE for the Brownian path interpolated linearly
    between the grid points, solved by RK4: ``k_1 = F(y_n)``, ``k_2 = F(y_n + h k_1 / 2)``,
    ``k_3 = F(y_n + h k_2 / 2)``, ``k_4 = F(y_n + h k_3)``, ``y_{n+1} = y_n + h (k_1 + 2 k_2 + 2 k_3 + k_4) / 6``,
    ``F = f + G \\Delta W / h``. ``G`` is the flux form of :func:`noise_increment`, evaluated at every
    stage, so ``sum h`` is conserved and the Ito-Stratonovich drift ``G' G D0 / 2`` is produced.
    Fourth order in the drift, where Heun is second; the events are located on the step's cubic
    Hermite interpolant (:func:`rk_events`). The slip set is that of the step's start. ``dis`` and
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
    inc = np.empty(nv)
    nmv = mass_index(n)  # below it the heights and velocities: the entries the drift reads
    fe = np.empty(nv)
    k1 = np.empty(nv)
    Q = np.empty((nv, 4))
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
        wm = w_c if const else omega_at(t + 0.5 * hh, pt, pw)
        w1 = w_c if const else omega_at(t1, pt, pw)
        # h k_1 = h f(y) + G(y) dW (the start's drift f0 is at hand); inc accumulates
        # h (k_1 + 2 k_2 + 2 k_3 + k_4) and yp is the next stage's state, y + a h k (a = 1/2, 1/2, 1)
        noise_increment(surf, geo.c, dw, g0, U)
        for i in range(n):
            hk = hh * f0[i] + g0[i]
            inc[i] = hk
            yp[i] = y[i] + 0.5 * hk
        for i in range(n, nmv):
            hk = hh * f0[i]
            inc[i] = hk
            yp[i] = y[i] + 0.5 * hk
        # the carried masses M, M_j: integrated, never read by the drift (no stage states)
        for i in range(nmv, nv):
            inc[i] = hh * f0[i]
        bad = False
        for stage in range(3):
            bad |= drift(yp, slip, wm if stage < 2 else w1, p, dis, surf, f1, geo)
            noise_increment(surf, geo.c, dw, g1, U)
            if stage < 2:
                a = 0.5 if stage == 0 else 1.0
                for i in range(n):
                    hk = hh * f1[i] + g1[i]
                    inc[i] += 2.0 * hk
                    yp[i] = y[i] + a * hk
                for i in range(n, nmv):
                    hk = hh * f1[i]
                    inc[i] += 2.0 * hk
                    yp[i] = y[i] + a * hk
                for i in range(nmv, nv):
                    inc[i] += 2.0 * hh * f1[i]
            else:
                for i in range(n):
                    y1[i] = y[i] + (inc[i] + (hh * f1[i] + g1[i])) / 6.0
                for i in range(n, nv):
                    y1[i] = y[i] + (inc[i] + hh * f1[i]) / 6.0
        # the end's derivative with the step's slip set: the Hermite interpolant's, and the next
        # step's drift unless an event changes the state
        bad |= drift(y1, slip, w1, p, dis, surf, fe, geo)
        noise_increment(surf, geo.c, dw, g1, U)
        inv_h = 1.0 / hh
        for i in range(n):
            k1[i] = fe[i] + g1[i] * inv_h
            yp[i] = f0[i] + g0[i] * inv_h
        for i in range(n, nv):
            k1[i] = fe[i]
            yp[i] = f0[i]
        hermite(y, y1, yp, k1, hh, Q)
        changed = rk_events(
            p, pt, pw, y, y1, Q, sa, slip, ever, R, rows, samples, cap, sampling, every, t, hh, n, surf, sm, thr,
            floor, const, w_c, ev_tau, ev_j, ev_kind, dis, iv, ilog,
        )  # fmt: skip
        for i in range(nv):
            y[i] = y1[i]
        t = t1
        if changed:
            bad |= drift(y, slip, w1, p, dis, surf, f0, geo)
        else:
            for i in range(nv):
                f0[i] = fe[i]
        if bad:
            status = STATUS_VERTICAL
            break
    R[R_T] = t
    R[R_N_STEPS] += n_steps
    return status
