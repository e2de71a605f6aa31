"""The deterministic kernel :func:`run_det`: noise-free, adaptive Dormand-Prince 5(4).

The tableau is that of :mod:`drumflow._dopri`, with dense output; onsets (``theta_j`` passes
``theta_m``) and stops (``v_j`` reaches 0) are roots located inside the step and the step is
cut there; the peak C and the fold D of the onset interface, and every interface's maxima,
are roots on the dense output. The drive is :func:`drumflow._kernels.omega_at`.
"""

from __future__ import annotations

import math

import numpy as np

from ... import _dopri as DP
from ..._kernels import next_break, omega_at
from .dense import dder, dense_samples, dval
from .disorder import iface_k, iface_sm
from .episodes import ep_onset, ep_peak, ep_stop, limits
from .equations import chord_angle, drift, geometry, iface_sine
from .events import event_root, event_value
from .layout import (
    C_ATOL,
    C_FLOOR,
    C_HMAX,
    C_MAXSLIP,
    C_RTOL,
    C_SAMPLE,
    C_THR,
    C_TSTOP,
    IV_PEAK,
    PH_CD,
    PH_DA,
    R_H,
    R_INAV,
    R_J_B,
    R_JB_DONE,
    R_N_SAMP,
    R_N_STEPS,
    R_NEXT_SAMPLE,
    R_PH,
    R_T,
    R_T_B,
    R_T_D,
    R_V_PEAK,
    STATUS_VERTICAL,
    _jit,
    iface_mass_offset,
    mass_index,
)

_C, _A, _B, _E, _P = DP.C, DP.A, DP.B, DP.E, DP.P
_SAFETY, _MIN_FACTOR, _MAX_FACTOR, _EXPONENT = DP.SAFETY, DP.MIN_FACTOR, DP.MAX_FACTOR, DP.ERROR_EXPONENT
#: Stop roots this close to the cut (in fractions of the step) are the same stop: mirror-image
#: interfaces share a root to round-off (the roots converge to 4e-16), and a genuinely later stop
#: this close moves by at most 1e-12 of a step.
_TIE = 1e-12


@_jit
def run_det(p, pt, pw, y, slip, ever, R, Cc, rows, samples, dis, surf, iv, ilog):
    """Integrate the noise-free spatial model from ``(y, slip, R)`` until a limit is met; returns a ``STATUS_*``.

    ``dis`` and ``surf`` are the disorder table and the :class:`~drumflow.spatial.surface.Surface`
    of the model; ``iv`` and ``ilog`` the open slips and the log of finished ones (:mod:`.layout`).
    """
    m = slip.size
    n = m + 1
    nv = y.size
    im = mass_index(n)
    jm = iface_mass_offset(n)  # M_j at jm + j
    rtol = Cc[C_RTOL]
    atol = Cc[C_ATOL]
    hmax = Cc[C_HMAX]
    tstop = Cc[C_TSTOP]
    thr = Cc[C_THR]
    floor = Cc[C_FLOOR]
    every = Cc[C_SAMPLE]
    ell = surf.ell
    ltot = surf.length
    sampling = every > 0.0
    cap = samples.shape[0] if sampling else 0
    sm = math.sin(p.theta_m)
    kf = p.k
    inv_ell = surf.inv_ell
    K = np.empty((7, nv))
    Q = np.empty((nv, 4))
    ys = np.empty(nv)
    y1 = np.empty(nv)
    yn = np.empty(nv)
    f0 = np.empty(nv)
    geo = geometry(n)
    s, c = geo.s, geo.c
    s0 = np.empty(m)
    rstop = np.empty(m)
    stopping = np.zeros(m, np.uint8)
    t = R[R_T]
    h = R[R_H]
    status = -1
    w = omega_at(t, pt, pw)
    drift(y, slip, w, p, dis, surf, f0, geo)
    s0[:] = s
    while True:
        # an interface above theta_m at rest slides now (an initial state above theta_m)
        changed = False
        for j in range(m):
            if not slip[j] and s0[j] > iface_sm(sm, dis, j):
                slip[j] = 1
                ep_onset(R, ever, j, t, chord_angle(y[0], y[m], ltot), omega_at(t, pt, pw), y[im], iv, y[jm + j])
                changed = True
        if changed:
            h = min(h, 1.0)
            drift(y, slip, omega_at(t, pt, pw), p, dis, surf, f0, geo)
        status = limits(R, Cc, t, rows, cap, sampling, ilog, m)
        if status >= 0:
            break
        hh = min(h, hmax, tstop - t, next_break(t, pt) - t)
        if R[R_INAV] != 0.0:
            hh = min(hh, R[R_T_B] + Cc[C_MAXSLIP] - t + 1e-9)
        if sampling:
            hh = min(hh, R[R_NEXT_SAMPLE] + (cap - R[R_N_SAMP] - 1.0) * every - t)
        hh = max(hh, 1e-12)
        # --- one Dormand-Prince step
        for i in range(nv):
            K[0, i] = f0[i]
        bad = False
        for st in range(1, 6):
            for i in range(nv):
                acc = y[i]
                for q in range(st):
                    acc += hh * _A[st, q] * K[q, i]
                ys[i] = acc
            bad |= drift(ys, slip, omega_at(t + _C[st] * hh, pt, pw), p, dis, surf, K[st], geo)
        for i in range(nv):
            acc = y[i]
            for q in range(6):
                acc += hh * _B[q] * K[q, i]
            y1[i] = acc
        bad |= drift(y1, slip, omega_at(t + hh, pt, pw), p, dis, surf, K[6], geo)
        if bad:
            if hh <= 1e-10:
                status = STATUS_VERTICAL
                break
            h = 0.25 * hh
            continue
        # error norm on (v_j, theta_j), theta's error from the heights' (as the 0-D kernel's)
        acc = 0.0
        for j in range(m):
            ev = 0.0
            ea = 0.0
            eb = 0.0
            for q in range(7):
                ev += K[q, n + j] * _E[q]
                ea += K[q, j] * _E[q]
                eb += K[q, j + 1] * _E[q]
            ev *= hh
            et = hh * (ea - eb) / (ell * c[j])
            scv = atol + rtol * max(abs(y[n + j]), abs(y1[n + j]))
            sct = atol + rtol * max(abs(math.asin(s0[j])), abs(math.asin(s[j])))
            acc += (ev / scv) ** 2 + (et / sct) ** 2
        norm = math.sqrt(acc / (2.0 * m))
        if norm > 1.0:
            h = hh * max(_MIN_FACTOR, _SAFETY * norm**_EXPONENT)
            continue
        fac = _MAX_FACTOR if norm == 0.0 else min(_MAX_FACTOR, _SAFETY * norm**_EXPONENT)
        h = max(hh * fac, h) if hh < h else hh * fac
        R[R_N_STEPS] += 1
        for i in range(nv):
            for q in range(4):
                acc = 0.0
                for r in range(7):
                    acc += K[r, i] * _P[r, q]
                Q[i, q] = acc
        # --- the earliest onset or stop inside the step cuts it
        tau = 1.0
        jev = -1
        kind = -1
        for j in range(m):
            rstop[j] = 2.0
            smj = iface_sm(sm, dis, j)
            if not slip[j]:
                if s[j] > smj:
                    g0 = smj - s0[j]
                    r = event_root(1, j, Q, y, hh, 0.0, 1.0, g0, smj - s[j], n, surf, smj, kf) if g0 > 0.0 else 0.0
                    if r < tau:
                        tau, jev, kind = r, j, 1
            elif y1[n + j] < 0.0 and (y[n + j] > 0.0 or (y[n + j] == 0.0 and f0[n + j] < 0.0)):
                # (v = 0 and falling at the step's start: a stop at its start, missed by nothing before)
                if y[n + j] > 0.0:
                    r = event_root(0, j, Q, y, hh, 0.0, 1.0, y[n + j], y1[n + j], n, surf, smj, kf)
                else:
                    r = 0.0
                rstop[j] = r
                if r < tau:
                    tau, jev, kind = r, j, 0
        # every stop at the cut stops there: interfaces of a mirror-symmetric state share their
        # stop root to round-off, and one left sliding at v = 0 would move backwards for a step
        for j in range(m):
            stopping[j] = 1 if (kind == 0 and rstop[j] <= tau + _TIE) else 0
        if tau < 1.0:
            for i in range(nv):
                yn[i] = dval(Q, y, hh, i, tau)
        else:
            for i in range(nv):
                yn[i] = y1[i]
        # --- maxima of every sliding interface, C and D of the onset interface, on [0, tau]
        jb = int(R[R_J_B])
        for j in range(m):
            if not slip[j]:
                continue
            d0 = Q[n + j, 0]
            d1 = dder(Q, n + j, tau)
            tc = 0.0
            if d0 > 0.0 and d1 <= 0.0:
                rc = event_root(2, j, Q, y, hh, 0.0, tau, d0, d1, n, surf, sm, kf)
                was = R[R_PH]
                ep_peak(R, j, t + rc * hh, dval(Q, y, hh, n + j, rc), thr, iv)
                if R[R_PH] != was:
                    tc = rc
            if not stopping[j]:
                R[R_V_PEAK] = max(R[R_V_PEAK], yn[n + j])
                iv[j, IV_PEAK] = max(iv[j, IV_PEAK], yn[n + j])
            if j == jb and R[R_JB_DONE] == 0.0 and R[R_PH] == PH_CD:
                kj = iface_k(kf, dis, j)
                g0 = event_value(3, j, Q, y, hh, tc, n, surf, sm, kj)
                g1 = event_value(3, j, Q, y, hh, tau, n, surf, sm, kj)
                if g0 > 0.0 and g1 <= 0.0:
                    rd = event_root(3, j, Q, y, hh, tc, tau, g0, g1, n, surf, sm, kj)
                    R[R_T_D] = t + rd * hh
                    R[R_PH] = PH_DA
        t1 = t + tau * hh
        if sampling:
            dense_samples(Q, y, hh, t, t1, n, slip, R, samples, cap, every, pt, pw)
        for i in range(nv):
            y[i] = yn[i]
        t = t1
        w1 = omega_at(t, pt, pw)
        changed = tau < 1.0
        thc = chord_angle(y[0], y[m], ltot)
        # a just-started interface whose v dips below 0 by round-off: v = 0, stuck again if at or below theta_m
        for j in range(m):
            if slip[j] and y[n + j] < 0.0 and not stopping[j]:
                y[n + j] = 0.0
                changed = True
                if iface_sine(y[j], y[j + 1], inv_ell) <= iface_sm(sm, dis, j):
                    slip[j] = 0
                    ep_stop(R, ever, j, t, thc, y[im], rows, thr, floor, iv, ilog, y[jm + j])
        if kind == 1:
            slip[jev] = 1
            ep_onset(R, ever, jev, t, thc, w1, y[im], iv, y[jm + jev])
            h = min(h, 1.0)
        elif kind == 0:
            for j in range(m):
                if stopping[j]:
                    y[n + j] = 0.0
                    slip[j] = 0
                    ep_stop(R, ever, j, t, thc, y[im], rows, thr, floor, iv, ilog, y[jm + j])
        if changed or kind >= 0:
            drift(y, slip, w1, p, dis, surf, f0, geo)
        else:
            for i in range(nv):
                f0[i] = K[6, i]
        for j in range(m):
            s0[j] = iface_sine(y[j], y[j + 1], inv_ell)
    R[R_T] = t
    R[R_H] = h
    return status
