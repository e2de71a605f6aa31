"""Compiled kernels of the spatial drum (:func:`drumflow.spatial.simulate_spatial`).

State vector ``y`` (length ``2 N``): ``y[0:N]`` the column heights ``h_i``, ``y[N:2N-1]``
the interface velocities ``v_j``, ``y[2N-1]`` the mass carried so far,
``M = int sum_j q_j dt``. The angles are derived, ``sin(theta_j) = (h_j - h_{j+1}) / l``, so
the equations need no trigonometric call (``cos = sqrt(1 - sin^2)``). Every update of ``h``
is in flux form, so ``sum_i h_i`` is conserved by the schemes to round-off.

* :func:`run_det`: noise-free, adaptive Dormand-Prince 5(4) (tableau of
  :mod:`drumflow._dopri`) with dense output; onsets (``theta_j`` passes ``theta_m``) and
  stops (``v_j`` reaches 0) are roots located inside the step and the step is cut there;
  the peak C and the fold D of the onset interface, and every interface's maxima, are
  roots on the dense output.
* :func:`run_sde`: independent noise on every interface angle, stochastic Heun at a fixed
  step (Stratonovich, as the 0-D kernel), events by linear interpolation inside the step.
* :func:`run_sde_rk4`: the classical Runge-Kutta method on the noise's piecewise-linear path
  (Wong-Zakai) at a fixed step, events on the step's cubic Hermite interpolant, the backward
  flux after a stop inside the step returned.
* :func:`run_sde_adaptive`: the Heun step with its length chosen by an error estimate
  (Heun against Euler) and bounded by the local stability limit; a rejected step's
  Brownian increment is kept and split by Brownian bridges (a Brownian tree), so every
  step samples one Brownian path.

The local drift and friction are :func:`drumflow._equations.accel`; the drive is
:func:`drumflow._kernels.omega_at`. ``docs/spatial.md`` states the model.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .. import _dopri as DP
from .._equations import accel
from .._kernels import illinois_done, illinois_point, illinois_update, next_break, omega_at
from ..friction import Params

# ---------------------------------------------------------------- run record (float vector R)
(R_INAV, R_T_B, R_J_B, R_TH_B, R_OM_B, R_T_C, R_T_D, R_T_AL, R_PH, R_JB_DONE, R_V_PEAK, R_M_B,
 R_T_LASTA, R_N_MICRO, R_N_AV, R_N_ROWS, R_N_MOV, R_T, R_H, R_NEXT_SAMPLE, R_N_SAMP, R_N_STEPS, R_TOP,
 R_N_REJ, R_N_CAPPED) = range(25)  # fmt: skip
NREC = 25

# ---------------------------------------------------------------- controls (float vector Cc)
(C_RTOL, C_ATOL, C_HMAX, C_TSTOP, C_MAXSLIP, C_THR, C_FLOOR, C_SAMPLE, C_NTARGET, C_DT, C_D0, C_TPAUSE,
 C_L, C_LAM, C_KAPPA, C_LTOT, C_HMIN, C_JV, C_VSCALE, C_HPEAK) = range(20)  # fmt: skip
NCTRL = 20
#: Depth of the adaptive kernel's stack of future Brownian increments (a rejected step's
#: increment is kept and split by Brownian bridges; each rejection at least halves the step).
BRIDGE_DEPTH = 64

ROW_COLUMNS = (
    "t_B", "tau_A", "tau_B", "tau_C", "tau_D", "theta_B", "theta_A", "v_peak", "omega_B",
    "duration", "j_B", "j_first", "j_last", "n_slipped", "size",
)  # fmt: skip
NROW = len(ROW_COLUMNS)

STATUS_TARGET, STATUS_TSTOP, STATUS_CONTINUOUS, STATUS_ROWS_FULL, STATUS_SAMPLES_FULL, STATUS_PAUSE, STATUS_VERTICAL = (
    range(7)
)
# phases of the onset interface
PH_BC, PH_CD, PH_DA = 1, 2, 3

_C, _A, _B, _E, _P = DP.C, DP.A, DP.B, DP.E, DP.P
_SAFETY, _MIN_FACTOR, _MAX_FACTOR, _EXPONENT = DP.SAFETY, DP.MIN_FACTOR, DP.MAX_FACTOR, DP.ERROR_EXPONENT

_jit = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy")


# ---------------------------------------------------------------- quenched disorder of the static threshold
# ``dis`` (``m x 4``: alpha_j, theta_m_j, sin(theta_m_j), k_j per interface) or an empty array
# for a uniform surface, which then runs the very operations of the model's own ``p``.
@_jit
def iface_params(p, dis, j):
    """The friction parameters of interface ``j``: ``p`` with ``alpha_j = tan(theta_m_j)`` under disorder."""
    if dis.shape[0] == 0:
        return p
    return Params(dis[j, 0], p.alpha1, p.beta, p.rho, dis[j, 1], dis[j, 3], p.law)


@_jit
def iface_sm(sm, dis, j):
    """``sin(theta_m)`` of interface ``j``."""
    return sm if dis.shape[0] == 0 else dis[j, 2]


@_jit
def iface_k(k, dis, j):
    """The fold constant ``k_j`` (``v_r^2 = k_j cos theta``) of interface ``j``."""
    return k if dis.shape[0] == 0 else dis[j, 3]


# ---------------------------------------------------------------- the equations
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


# ---------------------------------------------------------------- the episode logic
@_jit
def ep_onset(R, ever, j, t, th_chord, w, mass):
    """Interface ``j`` starts sliding at ``t``; it opens an avalanche if all were at rest."""
    if R[R_INAV] == 0.0:
        R[R_INAV] = 1.0
        R[R_T_B] = t
        R[R_J_B] = j
        R[R_TH_B] = th_chord
        R[R_OM_B] = w
        R[R_T_C] = np.nan
        R[R_T_D] = np.nan
        R[R_T_AL] = np.nan
        R[R_PH] = PH_BC
        R[R_JB_DONE] = 0.0
        R[R_V_PEAK] = 0.0
        R[R_M_B] = mass
        ever[:] = 0
    ever[j] = 1
    R[R_N_MOV] += 1.0


@_jit
def ep_peak(R, j, t_c, v_c, thr):
    """A maximum ``v_c`` of interface ``j`` at ``t_c``: C when it is the onset interface's first reaching ``thr``."""
    R[R_V_PEAK] = max(R[R_V_PEAK], v_c)
    if j == int(R[R_J_B]) and R[R_JB_DONE] == 0.0 and R[R_PH] == PH_BC and v_c >= thr:
        R[R_T_C] = t_c
        R[R_PH] = PH_CD


@_jit
def ep_stop(R, ever, j, t, th_chord, mass, rows, thr, floor):
    """Interface ``j`` sticks at ``t``; when it was the last one sliding the episode ends.

    An episode whose peak velocity (all interfaces) reached ``thr`` is an avalanche and
    becomes a row; the others are micro-slips, counted when their peak reaches ``floor``.
    """
    R[R_N_MOV] -= 1.0
    if j == int(R[R_J_B]) and R[R_JB_DONE] == 0.0:
        R[R_JB_DONE] = 1.0
        if R[R_PH] == PH_DA:
            R[R_T_AL] = t
    if R[R_N_MOV] > 0.0:
        return
    if R[R_V_PEAK] >= thr:
        i = int(R[R_N_ROWS])
        if i < rows.shape[0]:
            first = -1
            last = -1
            cnt = 0
            for k in range(ever.size):
                if ever[k]:
                    if first < 0:
                        first = k
                    last = k
                    cnt += 1
            rows[i, 0] = R[R_T_B]
            rows[i, 1] = R[R_T_B] - R[R_T_LASTA]
            rows[i, 2] = R[R_T_C] - R[R_T_B]
            if R[R_PH] == PH_DA:
                rows[i, 3] = R[R_T_D] - R[R_T_C]
                rows[i, 4] = R[R_T_AL] - R[R_T_D]
            else:
                rows[i, 3] = np.nan
                rows[i, 4] = np.nan
            rows[i, 5] = R[R_TH_B]
            rows[i, 6] = th_chord
            rows[i, 7] = R[R_V_PEAK]
            rows[i, 8] = R[R_OM_B]
            rows[i, 9] = t - R[R_T_B]
            rows[i, 10] = R[R_J_B]
            rows[i, 11] = first
            rows[i, 12] = last
            rows[i, 13] = cnt
            rows[i, 14] = mass - R[R_M_B]
            R[R_N_ROWS] = i + 1
        R[R_N_AV] += 1.0
        R[R_T_LASTA] = t
    elif R[R_V_PEAK] >= floor:
        R[R_N_MICRO] += 1.0
    R[R_INAV] = 0.0


@_jit
def limits(R, Cc, t, rows, samples_cap, sampling):
    """Status code if the run must return to Python now, else -1."""
    if R[R_N_AV] >= Cc[C_NTARGET]:
        return STATUS_TARGET
    if t >= Cc[C_TSTOP]:
        return STATUS_TSTOP
    if R[R_INAV] != 0.0 and t - R[R_T_B] > Cc[C_MAXSLIP]:
        return STATUS_CONTINUOUS
    if R[R_N_ROWS] >= rows.shape[0]:
        return STATUS_ROWS_FULL
    if sampling and R[R_N_SAMP] >= samples_cap:
        return STATUS_SAMPLES_FULL
    if t >= Cc[C_TPAUSE]:
        return STATUS_PAUSE
    return -1


# ---------------------------------------------------------------- dense output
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


@_jit
def event_value(kind, j, Q, y0, hh, tau, n, ell, sm, k):
    """0: ``v_j`` (stop), 1: ``sin(theta_m) - sin(theta_j)`` (onset), 2: ``dv_j/dt`` (peak), 3: ``v_j - v_r(theta_j)`` (fold)."""
    if kind == 0:
        return dval(Q, y0, hh, n + j, tau)
    if kind == 2:
        return dder(Q, n + j, tau)
    sj = iface_sine(dval(Q, y0, hh, j, tau), dval(Q, y0, hh, j + 1, tau), 1.0 / ell)
    if kind == 1:
        return sm - sj
    return dval(Q, y0, hh, n + j, tau) - math.sqrt(k * math.sqrt(max(1.0 - sj * sj, 0.0)))


@_jit
def event_root(kind, j, Q, y0, hh, a, b, ga, gb, n, ell, sm, k):
    """Root of :func:`event_value` between fractions ``a`` and ``b`` (opposite signs): the Illinois
    method of the 0-D kernels (:func:`drumflow._kernels.dense_root`)."""
    side = 0
    for _ in range(200):
        if illinois_done(a, b, gb):
            break
        x = illinois_point(a, b, ga, gb)
        gx = event_value(kind, j, Q, y0, hh, x, n, ell, sm, k)
        a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, x, gx)
    return b


# ---------------------------------------------------------------- deterministic kernel
@_jit
def run_det(p, pt, pw, y, slip, ever, R, Cc, rows, samples, dis):
    """Integrate the noise-free spatial model from ``(y, slip, R)`` until a limit is met; returns a ``STATUS_*``."""
    n = y.size // 2
    m = n - 1
    nv = y.size
    rtol = Cc[C_RTOL]
    atol = Cc[C_ATOL]
    hmax = Cc[C_HMAX]
    tstop = Cc[C_TSTOP]
    thr = Cc[C_THR]
    floor = Cc[C_FLOOR]
    every = Cc[C_SAMPLE]
    ell = Cc[C_L]
    lam = Cc[C_LAM]
    kappa = Cc[C_KAPPA]
    ltot = Cc[C_LTOT]
    sampling = every > 0.0
    cap = samples.shape[0] if sampling else 0
    sm = math.sin(p.theta_m)
    kf = p.k
    inv_ell = 1.0 / ell
    K = np.empty((7, nv))
    Q = np.empty((nv, 4))
    ys = np.empty(nv)
    y1 = np.empty(nv)
    yn = np.empty(nv)
    f0 = np.empty(nv)
    s = np.empty(m)
    c = np.empty(m)
    s0 = np.empty(m)
    X = np.empty(n)
    t = R[R_T]
    h = R[R_H]
    status = -1
    w = omega_at(t, pt, pw)
    drift(y, n, slip, w, p, ell, lam, kappa, dis, f0, s, c, X)
    s0[:] = s
    while True:
        # an interface above theta_m at rest slides now (an initial state above theta_m)
        changed = False
        for j in range(m):
            if not slip[j] and s0[j] > iface_sm(sm, dis, j):
                slip[j] = 1
                ep_onset(R, ever, j, t, chord_angle(y[0], y[m], ltot), omega_at(t, pt, pw), y[nv - 1])
                changed = True
        if changed:
            h = min(h, 1.0)
            drift(y, n, slip, omega_at(t, pt, pw), p, ell, lam, kappa, dis, f0, s, c, X)
        status = limits(R, Cc, t, rows, cap, sampling)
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
            bad |= drift(ys, n, slip, omega_at(t + _C[st] * hh, pt, pw), p, ell, lam, kappa, dis, K[st], s, c, X)
        for i in range(nv):
            acc = y[i]
            for q in range(6):
                acc += hh * _B[q] * K[q, i]
            y1[i] = acc
        bad |= drift(y1, n, slip, omega_at(t + hh, pt, pw), p, ell, lam, kappa, dis, K[6], s, c, X)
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
            smj = iface_sm(sm, dis, j)
            if not slip[j]:
                if s[j] > smj:
                    g0 = smj - s0[j]
                    r = event_root(1, j, Q, y, hh, 0.0, 1.0, g0, smj - s[j], n, ell, smj, kf) if g0 > 0.0 else 0.0
                    if r < tau:
                        tau, jev, kind = r, j, 1
            elif y1[n + j] < 0.0 and y[n + j] > 0.0:
                r = event_root(0, j, Q, y, hh, 0.0, 1.0, y[n + j], y1[n + j], n, ell, smj, kf)
                if r < tau:
                    tau, jev, kind = r, j, 0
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
                rc = event_root(2, j, Q, y, hh, 0.0, tau, d0, d1, n, ell, sm, kf)
                was = R[R_PH]
                ep_peak(R, j, t + rc * hh, dval(Q, y, hh, n + j, rc), thr)
                if R[R_PH] != was:
                    tc = rc
            if j != jev or kind != 0:
                R[R_V_PEAK] = max(R[R_V_PEAK], yn[n + j])
            if j == jb and R[R_JB_DONE] == 0.0 and R[R_PH] == PH_CD:
                kj = iface_k(kf, dis, j)
                g0 = event_value(3, j, Q, y, hh, tc, n, ell, sm, kj)
                g1 = event_value(3, j, Q, y, hh, tau, n, ell, sm, kj)
                if g0 > 0.0 and g1 <= 0.0:
                    rd = event_root(3, j, Q, y, hh, tc, tau, g0, g1, n, ell, sm, kj)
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
            if slip[j] and y[n + j] < 0.0 and not (j == jev and kind == 0):
                y[n + j] = 0.0
                changed = True
                if iface_sine(y[j], y[j + 1], inv_ell) <= iface_sm(sm, dis, j):
                    slip[j] = 0
                    ep_stop(R, ever, j, t, thc, y[nv - 1], rows, thr, floor)
        if kind == 1:
            slip[jev] = 1
            ep_onset(R, ever, jev, t, thc, w1, y[nv - 1])
            h = min(h, 1.0)
        elif kind == 0:
            y[n + jev] = 0.0
            slip[jev] = 0
            ep_stop(R, ever, jev, t, thc, y[nv - 1], rows, thr, floor)
        if changed or kind >= 0:
            drift(y, n, slip, w1, p, ell, lam, kappa, dis, f0, s, c, X)
        else:
            for i in range(nv):
                f0[i] = K[6, i]
        for j in range(m):
            s0[j] = iface_sine(y[j], y[j + 1], inv_ell)
    R[R_T] = t
    R[R_H] = h
    return status


# ---------------------------------------------------------------- stochastic kernel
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
    p, pt, pw, y, y1, sa, f0, slip, ever, R, rows, samples, cap, sampling, every, t, hh, n, ell, sm, thr, floor, ltot,
    const, w_c, ev_tau, ev_j, ev_kind, dis,
):  # fmt: skip
    """The events of one noisy step from ``(t, y)`` to ``(t + hh, y1)``, on the straight line between its ends.

    Onsets (``sin theta_j`` passes ``sin theta_m`` while stuck) and stops (``v_j`` passes 0) are
    the roots of the linear interpolant; the peak C and the fold D of the onset interface
    likewise; the profile samples inside the step are interpolated. The events are then
    processed in time order: a stop sets ``y1``'s ``v_j = 0`` and the interface sticks. Shared
    by the fixed-step and the adaptive kernels, so that both keep one bookkeeping.
    """
    m = n - 1
    nv = 2 * n
    t1 = t + hh
    # --- events on the straight line between the step's ends
    ne = 0
    # the onset interface while its phases are still being read (else -1); the run record
    # is read once here, not per interface, and the step's peak is kept in a local
    jb = int(R[R_J_B]) if R[R_INAV] != 0.0 and R[R_JB_DONE] == 0.0 else -1
    vpk = 0.0
    inv_ell = 1.0 / ell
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
                    ep_peak(R, j, t + r * send * hh, v0 + r * (ve - v0), thr)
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
        thc = chord_angle(y[0] + r * (y1[0] - y[0]), y[m] + r * (y1[m] - y[m]), ltot)
        me = y[nv - 1] + r * (y1[nv - 1] - y[nv - 1])
        if ev_kind[e] == 1:
            slip[j] = 1
            ep_onset(R, ever, j, te, thc, w_c if const else omega_at(te, pt, pw), me)
        else:
            y1[n + j] = 0.0
            slip[j] = 0
            ep_stop(R, ever, j, te, thc, me, rows, thr, floor)


@_jit
def sde_controls(Cc):
    """The controls every noisy kernel reads: ``dt, d0, tstop, thr, floor, every, ell, lam, kappa, ltot``."""
    return (
        Cc[C_DT], Cc[C_D0], Cc[C_TSTOP], Cc[C_THR], Cc[C_FLOOR], Cc[C_SAMPLE], Cc[C_L], Cc[C_LAM], Cc[C_KAPPA],
        Cc[C_LTOT],
    )  # fmt: skip


@_jit
def sde_start(p, y, n, slip, ever, R, w, ell, lam, kappa, dis, f0, s, c, X, sm, ltot):
    """The drift at a kernel's start, after the interfaces already above ``theta_m`` at rest started sliding."""
    m = n - 1
    drift(y, n, slip, w, p, ell, lam, kappa, dis, f0, s, c, X)
    for j in range(m):
        if not slip[j] and s[j] > iface_sm(sm, dis, j):
            slip[j] = 1
            ep_onset(R, ever, j, R[R_T], chord_angle(y[0], y[m], ltot), w, y[2 * n - 1])
    drift(y, n, slip, w, p, ell, lam, kappa, dis, f0, s, c, X)


@_jit
def brownian_increments(rng, d0, hh, m, dw, s, sa):
    """Independent increments ``sqrt(D0 h) xi_j`` of the interfaces' angles; ``sa`` keeps the step's start sines."""
    sq = math.sqrt(d0 * hh)
    for j in range(m):
        dw[j] = sq * rng.standard_normal()
        sa[j] = s[j]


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
def _heun_workspace(n):
    """Work arrays of the noisy kernels for ``n`` columns (``m = n - 1`` interfaces, ``2 n`` state entries).

    Returns ``f0, f1, yp, y1`` (drifts, predictor and corrector states), ``g0, g1`` (noise
    increments of the heights), ``dw, s, c, sa`` (per interface: Brownian increments, sine,
    cosine, sine at the step's start), ``X, U`` (per column: abscissae, noise potentials) and
    the event lists ``ev_tau, ev_j, ev_kind`` (at most two events per interface and step).
    """
    m = n - 1
    nv = 2 * n
    return (
        np.empty(nv), np.empty(nv), np.empty(nv), np.empty(nv), np.empty(n), np.empty(n),
        np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(n), np.empty(n),
        np.empty(2 * m), np.empty(2 * m, dtype=np.int64), np.empty(2 * m, dtype=np.int64),
    )  # fmt: skip


@_jit
def run_sde(p, pt, pw, y, slip, ever, R, Cc, rows, samples, rng, dis):
    """Stochastic Heun at fixed step ``dt`` with independent noise ``sqrt(D0 dt) xi_j`` on every interface angle.

    .. math::

        \\tilde y = y_n + f(y_n) h + G(y_n) \\Delta W, \\qquad
        y_{n+1} = y_n + \\tfrac12 [f(y_n) + f(\\tilde y)] h + \\tfrac12 [G(y_n) + G(\\tilde y)] \\Delta W,

    ``G`` the flux-form height increments of :func:`noise_increment` (Stratonovich; the angle
    noise is additive). Onsets and stops are the roots of the linear interpolant inside the
    step, processed in time order; a stop sets ``v_j = 0`` and the interface sticks.
    """
    n = y.size // 2
    m = n - 1
    nv = y.size
    dt, d0, tstop, thr, floor, every, ell, lam, kappa, ltot = sde_controls(Cc)
    sampling = every > 0.0
    cap = samples.shape[0] if sampling else 0
    sm = math.sin(p.theta_m)
    const = pt.size == 1
    w_c = pw[0]
    f0, f1, yp, y1, g0, g1, dw, s, c, sa, X, U, ev_tau, ev_j, ev_kind = _heun_workspace(n)
    t = R[R_T]
    n_steps = 0
    status = -1
    w = w_c if const else omega_at(t, pt, pw)
    sde_start(p, y, n, slip, ever, R, w, ell, lam, kappa, dis, f0, s, c, X, sm, ltot)
    while True:
        status = limits(R, Cc, t, rows, cap, sampling)
        if status >= 0:
            break
        hh = min(dt, tstop - t)
        brownian_increments(rng, d0, hh, m, dw, s, sa)
        t1 = t + hh
        n_steps += 1
        w1 = w_c if const else omega_at(t1, pt, pw)
        noise_increment(n, ell, c, dw, g0, U)
        heun_predictor(y, f0, g0, hh, n, yp)
        bad = drift(yp, n, slip, w1, p, ell, lam, kappa, dis, f1, s, c, X)
        noise_increment(n, ell, c, dw, g1, U)
        heun_corrector(y, f0, f1, g0, g1, hh, n, y1)
        sde_events(
            p, pt, pw, y, y1, sa, f0, slip, ever, R, rows, samples, cap, sampling, every, t, hh, n, ell, sm, thr,
            floor, ltot, const, w_c, ev_tau, ev_j, ev_kind, dis,
        )  # fmt: skip
        for i in range(nv):
            y[i] = y1[i]
        t = t1
        w = w1
        bad |= drift(y, n, slip, w, p, ell, lam, kappa, dis, f0, s, c, X)
        if bad:
            status = STATUS_VERTICAL
            break
    R[R_T] = t
    R[R_N_STEPS] += n_steps
    return status


# ---------------------------------------------------------------- classical Runge-Kutta on the noise's linear path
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
    p, pt, pw, y, y1, Q, sa, slip, ever, R, rows, samples, cap, sampling, every, t, hh, n, ell, lam, sm, thr, floor,
    ltot, const, w_c, ev_tau, ev_j, ev_kind, dis,
):  # fmt: skip
    """The events of one step of :func:`run_sde_rk4`, located on its cubic Hermite interpolant ``Q``.

    Onsets, stops, every sliding interface's maximum (``v_peak``, and C of the onset interface)
    and the fold D are the roots of :func:`event_value` on ``Q`` (as in :func:`run_det`, but the
    step is not cut: the events are processed in time order at its end). An interface that stops
    at fraction ``r`` sticks with ``v = 0``, and the mass its negative velocity carried back over
    ``(r, 1]`` (``l q`` with ``v`` linear from 0 to ``v(1)``) is returned to the columns and to
    ``M``: a stop then costs ``O(h^3)``, not ``O(h^2)``. Returns True if an event changed the state.
    """
    m = n - 1
    nv = 2 * n
    t1 = t + hh
    kf = p.k
    inv_ell = 1.0 / ell
    ne = 0
    jb = int(R[R_J_B]) if R[R_INAV] != 0.0 and R[R_JB_DONE] == 0.0 else -1
    vpk = 0.0
    for j in range(m):
        if not slip[j]:
            s1 = iface_sine(y1[j], y1[j + 1], inv_ell)
            smj = iface_sm(sm, dis, j)
            if s1 > smj:
                g0 = smj - sa[j]
                r = event_root(1, j, Q, y, hh, 0.0, 1.0, g0, smj - s1, n, ell, smj, kf) if g0 > 0.0 else 0.0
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
            send = event_root(0, j, Q, y, hh, 0.0, 1.0, v0, v1, n, ell, sm, kf) if v0 > 0.0 else 0.0
            ev_tau[ne] = send
            ev_j[ne] = j
            ev_kind[ne] = 0
            ne += 1
        else:
            vpk = max(vpk, v1)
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
            rc = event_root(2, j, Q, y, hh, 0.0, send, a0, a1, n, ell, sm, kf)
            was = R[R_PH]
            ep_peak(R, j, t + rc * hh, dval(Q, y, hh, n + j, rc), thr)
            if j == jb and R[R_PH] != was:
                tc = rc
        if j == jb and R[R_PH] == PH_CD:
            kj = iface_k(kf, dis, j)
            g0 = event_value(3, j, Q, y, hh, tc, n, ell, sm, kj)
            g1 = event_value(3, j, Q, y, hh, send, n, ell, sm, kj)
            if g0 > 0.0 and g1 <= 0.0:
                R[R_T_D] = t + event_root(3, j, Q, y, hh, tc, send, g0, g1, n, ell, sm, kj) * hh
                R[R_PH] = PH_DA
    R[R_V_PEAK] = max(R[R_V_PEAK], vpk)
    if sampling:
        dense_samples(Q, y, hh, t, t1, n, slip, R, samples, cap, every, pt, pw)
    sort_events(ev_tau, ev_j, ev_kind, ne)
    for e in range(ne):
        r = ev_tau[e]
        j = ev_j[e]
        te = t + r * hh
        thc = chord_angle(dval(Q, y, hh, 0, r), dval(Q, y, hh, m, r), ltot)
        me = dval(Q, y, hh, nv - 1, r)
        if ev_kind[e] == 1:
            slip[j] = 1
            # the step ran the interface stuck: give it the velocity it gained over (r, 1], the
            # acceleration rising linearly from 0 at theta_m (so the onset costs O(h^3) in v)
            s1 = iface_sine(y1[j], y1[j + 1], inv_ell)
            a1 = accel(0.0, s1, math.sqrt(max(1.0 - s1 * s1, 0.0)), iface_params(p, dis, j))
            y1[n + j] = max(0.0, 0.5 * a1 * (1.0 - r) * hh)
            ep_onset(R, ever, j, te, thc, w_c if const else omega_at(te, pt, pw), me)
        else:
            # the flux of v < 0 after the stop, l q = lam v sin over (r, 1] with v linear to v(1), undone
            back = lam * iface_sine(y1[j], y1[j + 1], inv_ell) * 0.5 * y1[n + j] * (1.0 - r) * hh
            y1[j] += back
            y1[j + 1] -= back
            y1[nv - 1] -= back
            y1[n + j] = 0.0
            slip[j] = 0
            ep_stop(R, ever, j, te, thc, me, rows, thr, floor)
    return ne > 0


@_jit
def run_sde_rk4(p, pt, pw, y, slip, ever, R, Cc, rows, samples, rng, dis):
    """Classical Runge-Kutta at fixed step ``dt`` on the piecewise-linear path of the noise (``method="rk4"``).

    .. math::

        y' = f(y) + G(y) \\Delta W / h \\quad \\text{on } [t_n, t_n + h],

    the Wong-Zakai equation of the Stratonovich SDE for the Brownian path interpolated linearly
    between the grid points, solved by RK4: ``k_1 = F(y_n)``, ``k_2 = F(y_n + h k_1 / 2)``,
    ``k_3 = F(y_n + h k_2 / 2)``, ``k_4 = F(y_n + h k_3)``, ``y_{n+1} = y_n + h (k_1 + 2 k_2 + 2 k_3 + k_4) / 6``,
    ``F = f + G \\Delta W / h``. ``G`` is the flux form of :func:`noise_increment`, evaluated at every
    stage, so ``sum h`` is conserved and the Ito-Stratonovich drift ``G' G D0 / 2`` is produced.
    Fourth order in the drift, where Heun is second; the events are located on the step's cubic
    Hermite interpolant (:func:`rk_events`). The slip set is that of the step's start.
    """
    n = y.size // 2
    m = n - 1
    nv = y.size
    dt, d0, tstop, thr, floor, every, ell, lam, kappa, ltot = sde_controls(Cc)
    sampling = every > 0.0
    cap = samples.shape[0] if sampling else 0
    sm = math.sin(p.theta_m)
    const = pt.size == 1
    w_c = pw[0]
    f0, f1, yp, y1, g0, g1, dw, s, c, sa, X, U, ev_tau, ev_j, ev_kind = _heun_workspace(n)
    inc = np.empty(nv)
    fe = np.empty(nv)
    k1 = np.empty(nv)
    Q = np.empty((nv, 4))
    t = R[R_T]
    n_steps = 0
    status = -1
    w = w_c if const else omega_at(t, pt, pw)
    sde_start(p, y, n, slip, ever, R, w, ell, lam, kappa, dis, f0, s, c, X, sm, ltot)
    while True:
        status = limits(R, Cc, t, rows, cap, sampling)
        if status >= 0:
            break
        hh = min(dt, tstop - t)
        brownian_increments(rng, d0, hh, m, dw, s, sa)
        t1 = t + hh
        n_steps += 1
        wm = w_c if const else omega_at(t + 0.5 * hh, pt, pw)
        w1 = w_c if const else omega_at(t1, pt, pw)
        # h k_1 = h f(y) + G(y) dW (the start's drift f0 is at hand); inc accumulates
        # h (k_1 + 2 k_2 + 2 k_3 + k_4) and yp is the next stage's state, y + a h k (a = 1/2, 1/2, 1)
        noise_increment(n, ell, c, dw, g0, U)
        for i in range(n):
            hk = hh * f0[i] + g0[i]
            inc[i] = hk
            yp[i] = y[i] + 0.5 * hk
        for i in range(n, nv):
            hk = hh * f0[i]
            inc[i] = hk
            yp[i] = y[i] + 0.5 * hk
        bad = False
        for stage in range(3):
            bad |= drift(yp, n, slip, wm if stage < 2 else w1, p, ell, lam, kappa, dis, f1, s, c, X)
            noise_increment(n, ell, c, dw, g1, U)
            if stage < 2:
                a = 0.5 if stage == 0 else 1.0
                for i in range(n):
                    hk = hh * f1[i] + g1[i]
                    inc[i] += 2.0 * hk
                    yp[i] = y[i] + a * hk
                for i in range(n, nv):
                    hk = hh * f1[i]
                    inc[i] += 2.0 * hk
                    yp[i] = y[i] + a * hk
            else:
                for i in range(n):
                    y1[i] = y[i] + (inc[i] + (hh * f1[i] + g1[i])) / 6.0
                for i in range(n, nv):
                    y1[i] = y[i] + (inc[i] + hh * f1[i]) / 6.0
        # the end's derivative with the step's slip set: the Hermite interpolant's, and the next
        # step's drift unless an event changes the state
        bad |= drift(y1, n, slip, w1, p, ell, lam, kappa, dis, fe, s, c, X)
        noise_increment(n, ell, c, dw, g1, U)
        inv_h = 1.0 / hh
        for i in range(n):
            k1[i] = fe[i] + g1[i] * inv_h
            yp[i] = f0[i] + g0[i] * inv_h
        for i in range(n, nv):
            k1[i] = fe[i]
            yp[i] = f0[i]
        hermite(y, y1, yp, k1, hh, Q)
        changed = rk_events(
            p, pt, pw, y, y1, Q, sa, slip, ever, R, rows, samples, cap, sampling, every, t, hh, n, ell, lam, sm, thr,
            floor, ltot, const, w_c, ev_tau, ev_j, ev_kind, dis,
        )  # fmt: skip
        for i in range(nv):
            y[i] = y1[i]
        t = t1
        if changed:
            bad |= drift(y, n, slip, w1, p, ell, lam, kappa, dis, f0, s, c, X)
        else:
            for i in range(nv):
                f0[i] = fe[i]
        if bad:
            status = STATUS_VERTICAL
            break
    R[R_T] = t
    R[R_N_STEPS] += n_steps
    return status


@_jit
def run_sde_adaptive(p, pt, pw, y, slip, ever, R, Cc, rows, samples, rng, stack, dis):
    """Stochastic Heun with adaptive steps on one Brownian path (``method="adaptive"``).

    The step is that of :func:`run_sde`. Its length ``h`` is controlled by the local error
    of the drift, the difference between the Heun and the Euler step,

    .. math::

        e = \\tfrac12 h \\,[f(\\tilde y) - f(y_n)], \\qquad
        \\mathrm{err} = \\max_j \\max\\left(\\frac{|e_{v_j}|}{a + r |v_j|},
        \\frac{|e_{\\theta_j}|}{a + r |\\sin\\theta_j|}\\right),

    (``e_theta`` from the heights' errors, ``a, r`` = ``atol, rtol``; ``theta_j`` is scaled by
    its sine, which saves an arcsine per interface and step), accepted when ``err <= 1``;
    the next step is ``h min(2, max(0.2, 0.9 err^{-1/2}))``. A step never exceeds
    ``1.8 / (J + 4 kappa + 4 gamma max_j v_j)``, 0.9 of the explicit stability limit at the
    current state (``J = C_JV``, the bound of ``|d f_v / d v|`` over all states;
    :func:`drumflow.spatial.simulate.heun_step_limit` takes the worst case over all states),
    nor ``C_HMAX``, and never falls below ``C_HMIN``. While an interface slides slowly, the step is at most ``(v_j / v_s)^{2/3}``
    (``v_s = C_VSCALE``, :data:`drumflow.spatial.simulate.ADAPTIVE_ETA`): its growth from rest
    integrates the angle's noise, which the error estimate of the drift does not see (the
    onset rule of the 0-D fast path, ``docs/theory/fast-path.md``). From the onset to the peak C of
    the onset interface the step is at most ``C_HPEAK``: C is located on the straight line between
    step ends, so ``tau_B`` is only as fine as the step. The noise of a rejected step is not
    redrawn: its increment ``Delta W`` over ``H`` is pushed on a stack, and a shorter step ``h`` takes
    ``Delta W' ~ N(Delta W h / H, D0 h (H - h) / H)`` from it, leaving ``Delta W - Delta W'``
    for the rest of the interval (Brownian bridge), so that rejection does not bias the
    noise (Gaines & Lyons, SIAM J. Appl. Math. 57, 1455 (1997)). The stack (``stack[k, :m]``
    the increments, ``stack[k, m]`` the length of interval ``k``; ``R[R_TOP]`` entries) lives
    in the caller, so a run cut into several calls samples the same path.
    """
    n = y.size // 2
    m = n - 1
    nv = y.size
    d0 = Cc[C_D0]
    rtol = Cc[C_RTOL]
    atol = Cc[C_ATOL]
    hmax = Cc[C_HMAX]
    hmin = Cc[C_HMIN]
    tstop = Cc[C_TSTOP]
    thr = Cc[C_THR]
    floor = Cc[C_FLOOR]
    every = Cc[C_SAMPLE]
    ell = Cc[C_L]
    lam = Cc[C_LAM]
    kappa = Cc[C_KAPPA]
    ltot = Cc[C_LTOT]
    gamma = lam / ell
    jv = Cc[C_JV]
    inv_vs = 1.0 / Cc[C_VSCALE] if Cc[C_VSCALE] > 0.0 else 0.0
    hpeak = Cc[C_HPEAK] if Cc[C_HPEAK] > 0.0 else math.inf
    sampling = every > 0.0
    cap = samples.shape[0] if sampling else 0
    sm = math.sin(p.theta_m)
    const = pt.size == 1
    w_c = pw[0]
    f0, f1, yp, y1, g0, g1, dw, s, c, sa, X, U, ev_tau, ev_j, ev_kind = _heun_workspace(n)
    ca = np.empty(m)
    depth = stack.shape[0]
    top = int(R[R_TOP])
    n_rej = 0
    n_capped = 0
    t = R[R_T]
    h = R[R_H]
    n_steps = 0
    status = -1
    w = w_c if const else omega_at(t, pt, pw)
    sde_start(p, y, n, slip, ever, R, w, ell, lam, kappa, dis, f0, s, c, X, sm, ltot)
    while True:
        status = limits(R, Cc, t, rows, cap, sampling)
        if status >= 0:
            break
        # the explicit stability limit at the current state: the friction's rate (its bound over
        # all states, C_JV), the lateral viscosity, and the angles' diffusion at the fastest v
        vmax = 0.0
        vmin = math.inf
        for j in range(m):
            sa[j] = s[j]
            ca[j] = c[j]
            if slip[j]:
                vmax = max(vmax, y[n + j])
                vmin = min(vmin, y[n + j])
        hcap = 1.8 / (jv + 4.0 * kappa + 4.0 * gamma * vmax)
        # the onset rule of the 0-D fast path: while v_j is small its growth integrates the
        # angle's noise, so the noise inside a step, k1 sqrt(D0) h^(3/2), stays below v_j
        if inv_vs > 0.0 and vmin < math.inf:
            hcap = min(hcap, max(vmin * inv_vs, 0.0) ** (2.0 / 3.0))
        # from the onset to the peak C of the onset interface: C is located on the straight line
        # between step ends, so its time (tau_B) is only as fine as the step
        if R[R_INAV] != 0.0 and R[R_JB_DONE] == 0.0 and R[R_PH] == PH_BC:
            hcap = min(hcap, hpeak)
        if hcap < min(h, hmax):
            n_capped += 1
        hh = min(h, hmax, hcap)
        hh = max(hh, hmin)
        hh = min(hh, tstop - t)
        # --- the Brownian increments of [t, t + hh]: from the stack of a rejected step, or fresh
        if top > 0:
            hp = stack[top - 1, m]
            if hh >= hp * (1.0 - 1e-12):
                hh = hp
                for j in range(m):
                    dw[j] = stack[top - 1, j]
                top -= 1
            else:
                fr = hh / hp
                sd = math.sqrt(d0 * hh * (1.0 - fr))
                for j in range(m):
                    dw[j] = fr * stack[top - 1, j] + sd * rng.standard_normal()
                    stack[top - 1, j] -= dw[j]
                stack[top - 1, m] = hp - hh
        else:
            sq = math.sqrt(d0 * hh)
            for j in range(m):
                dw[j] = sq * rng.standard_normal()
        t1 = t + hh
        w1 = w_c if const else omega_at(t1, pt, pw)
        noise_increment(n, ell, c, dw, g0, U)
        heun_predictor(y, f0, g0, hh, n, yp)
        bad = drift(yp, n, slip, w1, p, ell, lam, kappa, dis, f1, s, c, X)
        # --- local error of the drift: Heun minus Euler
        err = 0.0
        for j in range(m):
            if slip[j]:
                ev = 0.5 * hh * (f1[n + j] - f0[n + j])
                err = max(err, abs(ev) / (atol + rtol * abs(y[n + j])))
            eth = 0.5 * hh * ((f1[j] - f0[j]) - (f1[j + 1] - f0[j + 1])) / (ell * ca[j])
            # (the scale of theta by its sine: no arcsine per interface and step)
            err = max(err, abs(eth) / (atol + rtol * abs(sa[j])))
        if (err > 1.0 or bad) and hh > hmin * (1.0 + 1e-12) and top < depth:
            # rejected: keep its noise for the interval, retry shorter
            for j in range(m):
                stack[top, j] = dw[j]
                s[j] = sa[j]
                c[j] = ca[j]
            stack[top, m] = hh
            top += 1
            n_rej += 1
            h = max(hmin, hh * (0.25 if bad else max(0.2, 0.9 / math.sqrt(err))))
            continue
        n_steps += 1
        noise_increment(n, ell, c, dw, g1, U)
        heun_corrector(y, f0, f1, g0, g1, hh, n, y1)
        sde_events(
            p, pt, pw, y, y1, sa, f0, slip, ever, R, rows, samples, cap, sampling, every, t, hh, n, ell, sm, thr,
            floor, ltot, const, w_c, ev_tau, ev_j, ev_kind, dis,
        )  # fmt: skip
        for i in range(nv):
            y[i] = y1[i]
        t = t1
        w = w1
        h = hh * (2.0 if err == 0.0 else min(2.0, max(0.2, 0.9 / math.sqrt(err))))
        bad |= drift(y, n, slip, w, p, ell, lam, kappa, dis, f0, s, c, X)
        if bad:
            status = STATUS_VERTICAL
            break
    R[R_T] = t
    R[R_H] = h
    R[R_TOP] = top
    R[R_N_REJ] += n_rej
    R[R_N_CAPPED] += n_capped
    R[R_N_STEPS] += n_steps
    return status
