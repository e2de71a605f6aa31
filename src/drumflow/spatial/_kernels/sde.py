"""What the noisy kernels share: their controls, work arrays and start, and the events of a step.

Used by the fixed-step Heun (:mod:`drumflow.spatial._kernels.heun`), the classical Runge-Kutta
(:mod:`drumflow.spatial._kernels.rk4`) and the adaptive (:mod:`drumflow.spatial._kernels.adaptive`)
kernels. :func:`sde_events` locates a step's events on the straight line between its ends (the
bookkeeping of the fixed-step and the adaptive Heun kernels); :func:`sort_events` orders the
events of a step, for it and for :func:`drumflow.spatial._kernels.rk4.rk_events`.
"""

from __future__ import annotations

import math

import numpy as np

from ..._equations import accel
from ..._kernels import omega_at
from .disorder import iface_params, iface_sm
from .episodes import ep_onset, ep_peak, ep_stop
from .equations import chord_angle, drift, geometry, iface_sine
from .layout import (
    C_D0,
    C_DT,
    C_FLOOR,
    C_SAMPLE,
    C_THR,
    C_TSTOP,
    IV_PEAK,
    PH_BC,
    PH_CD,
    PH_DA,
    R_INAV,
    R_J_B,
    R_JB_DONE,
    R_N_SAMP,
    R_NEXT_SAMPLE,
    R_PH,
    R_T,
    R_T_D,
    R_V_PEAK,
    _jit,
    iface_mass_offset,
    mass_index,
)


@_jit
def sde_controls(Cc):
    """The controls every noisy kernel reads: ``dt, d0, tstop, thr, floor, every``."""
    return Cc[C_DT], Cc[C_D0], Cc[C_TSTOP], Cc[C_THR], Cc[C_FLOOR], Cc[C_SAMPLE]


@_jit
def _heun_workspace(n, nv):
    """Work arrays of the noisy kernels for ``n`` columns (``m = n - 1`` interfaces, ``nv`` state entries).

    Returns ``f0, f1, yp, y1`` (drifts, predictor and corrector states), ``g0, g1`` (noise
    increments of the heights), ``dw, sa`` (per interface: Brownian increments, sine at the
    step's start), ``U`` (per column: noise potentials), ``geo`` (the
    :class:`~drumflow.spatial._kernels.equations.Geometry` the drift fills: sines, cosines,
    abscissae) and the event lists ``ev_tau, ev_j, ev_kind`` (at most two events per interface
    and step).
    """
    m = n - 1
    return (
        np.empty(nv), np.empty(nv), np.empty(nv), np.empty(nv), np.empty(n), np.empty(n),
        np.empty(m), np.empty(m), np.empty(n), geometry(n),
        np.empty(2 * m), np.empty(2 * m, dtype=np.int64), np.empty(2 * m, dtype=np.int64),
    )  # fmt: skip


@_jit
def sde_start(p, dis, surf, y, slip, ever, R, w, f0, geo, sm, iv):
    """The drift at a kernel's start, after the interfaces already above ``theta_m`` at rest started sliding."""
    n = slip.size + 1
    m = n - 1
    drift(y, slip, w, p, dis, surf, f0, geo)
    s = geo.s
    for j in range(m):
        if not slip[j] and s[j] > iface_sm(sm, dis, j):
            slip[j] = 1
            ep_onset(
                R,
                ever,
                j,
                R[R_T],
                chord_angle(y[0], y[m], surf.length),
                w,
                y[mass_index(n)],
                iv,
                y[iface_mass_offset(n) + j],
            )
    drift(y, slip, w, p, dis, surf, f0, geo)


@_jit
def brownian_increments(rng, d0, hh, m, dw, s, sa, common):
    """The increments ``sqrt(D0 h) xi_j`` of the interfaces' angles; ``sa`` keeps the step's start sines.

    ``common``: one ``xi`` for every interface (the noise of the drive, a rigid rotation of the
    surface); else one each (independent noise per interface). At ``N = 2`` the two are the same draws.
    """
    sq = math.sqrt(d0 * hh)
    z = sq * rng.standard_normal() if common else 0.0
    for j in range(m):
        dw[j] = z if common else sq * rng.standard_normal()
        sa[j] = s[j]


@_jit
def sort_events(ev_tau, ev_j, ev_kind, ne):
    """Sort the first ``ne`` events of a step by their time ``ev_tau`` (insertion sort: a few per step)."""
    for a in range(1, ne):
        ta, ja, ka = ev_tau[a], ev_j[a], ev_kind[a]
        b = a - 1
        while b >= 0 and ev_tau[b] > ta:
            ev_tau[b + 1], ev_j[b + 1], ev_kind[b + 1] = ev_tau[b], ev_j[b], ev_kind[b]
            b -= 1
        ev_tau[b + 1], ev_j[b + 1], ev_kind[b + 1] = ta, ja, ka


@_jit
def sde_events(
    p, pt, pw, y, y1, sa, f0, slip, ever, R, rows, samples, cap, sampling, every, t, hh, n, surf, sm, thr, floor,
    const, w_c, ev_tau, ev_j, ev_kind, dis, iv, ilog,
):  # fmt: skip
    """The events of one noisy step from ``(t, y)`` to ``(t + hh, y1)``, on the straight line between its ends.

    Onsets (``sin theta_j`` passes ``sin theta_m`` while stuck) and stops (``v_j`` passes 0) are
    the roots of the linear interpolant; the peak C and the fold D of the onset interface
    likewise; the profile samples inside the step are interpolated. The events are then
    processed in time order: a stop sets ``y1``'s ``v_j = 0`` and the interface sticks. Shared
    by the fixed-step and the adaptive kernels, so that both keep one bookkeeping.
    """
    m = n - 1
    im = mass_index(n)
    jm = iface_mass_offset(n)  # M_j at jm + j
    t1 = t + hh
    # --- events on the straight line between the step's ends
    ne = 0
    # the onset interface while its phases are still being read (else -1); the run record
    # is read once here, not per interface, and the step's peak is kept in a local
    jb = int(R[R_J_B]) if R[R_INAV] != 0.0 and R[R_JB_DONE] == 0.0 else -1
    vpk = 0.0
    inv_ell = surf.inv_ell
    for j in range(m):
        if not slip[j]:
            # the end sine is needed only where an onset can happen, and at the onset interface
            s1 = iface_sine(y1[j], y1[j + 1], inv_ell)
            smj = iface_sm(sm, dis, j)
            if s1 > smj:
                r = (smj - sa[j]) / (s1 - sa[j]) if sa[j] < smj else 0.0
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
            send = v0 / (v0 - v1) if v0 > 0.0 else 0.0
            ev_tau[ne] = send
            ev_j[ne] = j
            ev_kind[ne] = 0
            ne += 1
        if j == jb:
            s1 = iface_sine(y1[j], y1[j + 1], inv_ell)
            ve = v0 + send * (v1 - v0)
            se = sa[j] + send * (s1 - sa[j])
            ce = math.sqrt(max(1.0 - se * se, 0.0))
            fv = f0[n + j]
            sc0 = 0.0
            pj = iface_params(p, dis, j)
            if R[R_PH] == PH_BC and fv > 0.0:
                ge = accel(ve, se, ce, pj)
                if ge <= 0.0:
                    r = fv / (fv - ge)
                    ep_peak(R, j, t + r * send * hh, v0 + r * (ve - v0), thr, iv)
                    if R[R_PH] == PH_CD:
                        sc0 = r * send
            if R[R_PH] == PH_CD:
                sx = sa[j] + sc0 * (s1 - sa[j])
                ga = v0 + sc0 * (v1 - v0) - math.sqrt(pj.k * math.sqrt(max(1.0 - sx * sx, 0.0)))
                gb = ve - math.sqrt(pj.k * ce)
                if ga > 0.0 and gb <= 0.0:
                    R[R_T_D] = t + (sc0 + (send - sc0) * ga / (ga - gb)) * hh
                    R[R_PH] = PH_DA
        if not stop:
            vpk = max(vpk, v1)
            iv[j, IV_PEAK] = max(iv[j, IV_PEAK], v1)
    R[R_V_PEAK] = max(R[R_V_PEAK], vpk)
    if sampling:
        while R[R_NEXT_SAMPLE] <= t1 and R[R_N_SAMP] < cap:
            ts = R[R_NEXT_SAMPLE]
            r = (ts - t) / hh
            row = int(R[R_N_SAMP])
            samples[row, 0] = ts
            samples[row, 1] = w_c if const else omega_at(ts, pt, pw)
            for i in range(n):
                samples[row, 2 + i] = y[i] + r * (y1[i] - y[i])
            for j in range(m):
                samples[row, 2 + n + j] = max(y[n + j] + r * (y1[n + j] - y[n + j]), 0.0) if slip[j] else 0.0
            R[R_N_SAMP] = row + 1
            R[R_NEXT_SAMPLE] = ts + every
    # --- process the events in time order
    sort_events(ev_tau, ev_j, ev_kind, ne)
    for e in range(ne):
        r = ev_tau[e]
        j = ev_j[e]
        te = t + r * hh
        thc = chord_angle(y[0] + r * (y1[0] - y[0]), y[m] + r * (y1[m] - y[m]), surf.length)
        me = y[im] + r * (y1[im] - y[im])
        mj = y[jm + j] + r * (y1[jm + j] - y[jm + j])
        if ev_kind[e] == 1:
            slip[j] = 1
            ep_onset(R, ever, j, te, thc, w_c if const else omega_at(te, pt, pw), me, iv, mj)
        else:
            y1[n + j] = 0.0
            slip[j] = 0
            ep_stop(R, ever, j, te, thc, me, rows, thr, floor, iv, ilog, mj)
