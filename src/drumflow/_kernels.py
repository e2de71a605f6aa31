"""Compiled kernels: the only hot loops of drumflow.

Two integrators share one piece of stick-slip and avalanche bookkeeping:

* :func:`run_det` -- noise-free, adaptive Dormand-Prince 5(4) with its quartic
  dense output (Shampine 1986, the coefficients of ``scipy.integrate.RK45``).
  Every event (B: stick->slip, C: peak, D: fold crossing, A: stop) is a root of
  a smooth function of the dense output, found by the Illinois method inside the
  step in which its sign changes. During stick ``v = 0`` exactly and
  ``dtheta/dt = omega(t)`` is a polynomial in ``t`` that the 5th-order scheme
  integrates exactly, so the loading phase costs a handful of steps.
* :func:`run_sde` -- additive noise on ``theta``, fixed step ``dt``, stochastic
  Heun (trapezoidal predictor-corrector). For additive noise its strong order is
  1 (Kloeden & Platen; Ruemelin 1982); during stick ``theta`` is
  ``theta + int omega dt + sqrt(D0 dt) xi`` -- exact for constant and linear
  ``omega``. Events are located by linear interpolation inside the step (error
  ``O(dt^2)``).

Both kernels are resumable: the whole run state lives in the float64 vector
``S`` (indices below) so Python can call them in chunks (progress bars, growing
output buffers) without changing a single number.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# ---------------------------------------------------------------- state layout
T, V, TH, STUCK, PHASE, T_LASTA, T_B, T_C, T_D, TH_B, V_PEAK, OM_B = range(12)
H, N_MICRO, N_TOTAL, NEXT_SAMPLE, N_ROWS, N_SAMP, EP_KNOWN, SLIP_START = range(12, 20)
V_C, N_STEPS = 20, 21
NSTATE = 22

# ---------------------------------------------------------------- controls
C_RTOL, C_ATOL, C_HMAX, C_TSTOP, C_MAXSLIP, C_THR, C_FLOOR, C_SAMPLE, C_NTARGET, C_DT, C_D0, C_TPAUSE = range(12)
NCTRL = 12

# ---------------------------------------------------------------- outputs
ROW_COLUMNS = ("t_B", "tau_A", "tau_B", "tau_C", "tau_D", "theta_B", "theta_A", "v_peak", "omega_B")
NROW = len(ROW_COLUMNS)
SAMPLE_COLUMNS = ("t", "v", "theta", "omega")

STATUS_TARGET, STATUS_TSTOP, STATUS_CONTINUOUS, STATUS_ROWS_FULL, STATUS_SAMPLES_FULL, STATUS_PAUSE = range(6)

# phases of a slip episode
PH_STICK, PH_BC, PH_CD, PH_DA = 0, 1, 2, 3

# ---------------------------------------------------------------- Dormand-Prince 5(4)
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1 / 5, 0.0, 0.0, 0.0, 0.0],
        [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
        [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ]
)
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array(
    [
        [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)

_jit = nb.njit(cache=True, fastmath=False, nogil=True)


# ---------------------------------------------------------------- model pieces
@_jit
def omega_at(t, pt, pw):
    """Piecewise-linear ``omega(t)``, constant outside the breakpoints."""
    n = pt.size
    if n == 1 or t <= pt[0]:
        return pw[0]
    if t >= pt[n - 1]:
        return pw[n - 1]
    k = np.searchsorted(pt, t, side="right") - 1
    s = (t - pt[k]) / (pt[k + 1] - pt[k])
    return pw[k] + s * (pw[k + 1] - pw[k])


@_jit
def next_break(t, pt):
    """The first breakpoint strictly after ``t`` (``inf`` if none)."""
    k = np.searchsorted(pt, t, side="right")
    if k >= pt.size:
        return np.inf
    return pt[k]


@_jit
def accel(v, th, P):
    """``dv/dt = sin(theta) - F(theta, v)`` during slip."""
    c = math.cos(th)
    return math.sin(th) - P[2] * v * v - P[0] * c / (1.0 + P[1] * v * v / c)


@_jit
def rhs(t, v, th, stuck, P, pt, pw):
    """Drift ``(dv/dt, dtheta/dt)``; during stick ``v`` is frozen at 0."""
    w = omega_at(t, pt, pw)
    if stuck:
        return 0.0, w
    c = math.cos(th)
    s = math.sin(th)
    fv = s - P[2] * v * v - P[0] * c / (1.0 + P[1] * v * v / c)
    return fv, -P[3] * v * s / c + w


@_jit
def fold_gap(v, th, P):
    """``v - v_r(theta)``: positive above the fold of ``F(theta, .)``."""
    return v - math.sqrt(P[5] * math.cos(th))


@_jit
def event_fn(kind, v, th, P):
    """The functions whose roots are the events.

    0: ``v`` (A, stop), 1: ``theta_m - theta`` (B, onset; positive during
    loading), 2: ``dv/dt`` (C, peak), 3: ``v - v_r(theta)`` (D, fold).
    """
    if kind == 0:
        return v
    if kind == 1:
        return P[4] - th
    if kind == 2:
        return accel(v, th, P)
    return fold_gap(v, th, P)


# ---------------------------------------------------------------- bookkeeping
@_jit
def begin_slip(S, t, th, w, known):
    """Stick -> slip at time ``t`` (event B when ``known``)."""
    S[STUCK] = 0.0
    S[PHASE] = PH_BC
    S[SLIP_START] = t
    S[T_B] = t
    S[TH_B] = th
    S[OM_B] = w
    S[V_PEAK] = 0.0
    S[EP_KNOWN] = 1.0 if known else 0.0
    S[T_C] = np.nan
    S[T_D] = np.nan


@_jit
def end_micro_or_row(S, t, th, rows, floor):
    """Slip -> stick at time ``t`` (event A): commit an avalanche or count a micro-slip.

    A slip episode whose peak reached the micro-slip threshold (so that C was
    found) is an avalanche and becomes a row; one that started before the run
    (``EP_KNOWN = 0``) only marks the previous stop; the rest are micro-slips:
    they belong to the loading phase (the previous stop is kept) and are counted
    when their peak reaches ``floor``.
    """
    S[STUCK] = 1.0
    ph = S[PHASE]
    S[PHASE] = PH_STICK
    if S[EP_KNOWN] == 0.0:
        S[T_LASTA] = t
        return
    if ph >= PH_CD:
        i = int(S[N_ROWS])
        rows[i, 0] = S[T_B]
        rows[i, 1] = S[T_B] - S[T_LASTA]  # NaN for the first avalanche
        rows[i, 2] = S[T_C] - S[T_B]
        if ph == PH_DA:
            rows[i, 3] = S[T_D] - S[T_C]
            rows[i, 4] = t - S[T_D]
        else:  # stopped without crossing the fold: no D, the split C/D/A is undefined
            rows[i, 3] = np.nan
            rows[i, 4] = np.nan
        rows[i, 5] = S[TH_B]
        rows[i, 6] = th
        rows[i, 7] = S[V_PEAK]
        rows[i, 8] = S[OM_B]
        S[N_ROWS] = i + 1
        S[N_TOTAL] += 1
        S[T_LASTA] = t
    elif S[V_PEAK] >= floor:
        S[N_MICRO] += 1


@_jit
def check_limits(S, Cc, rows, samples):
    """Status code if the run must return to Python now, else -1."""
    if S[N_TOTAL] >= Cc[C_NTARGET]:
        return STATUS_TARGET
    if S[T] >= Cc[C_TSTOP]:
        return STATUS_TSTOP
    if S[STUCK] == 0.0 and S[T] - S[SLIP_START] > Cc[C_MAXSLIP]:
        return STATUS_CONTINUOUS
    if S[N_ROWS] >= rows.shape[0]:
        return STATUS_ROWS_FULL
    if Cc[C_SAMPLE] > 0.0 and S[N_SAMP] >= samples.shape[0]:
        return STATUS_SAMPLES_FULL
    if S[T] >= Cc[C_TPAUSE]:
        # back to Python (progress bar) between two steps: the steps themselves do not change
        return STATUS_PAUSE
    return -1


# ---------------------------------------------------------------- dense output
@_jit
def dense(Q, y0v, y0t, h, s):
    """Quartic Dormand-Prince interpolant at fraction ``s`` of the step."""
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    v = y0v + h * (Q[0, 0] * s + Q[0, 1] * s2 + Q[0, 2] * s3 + Q[0, 3] * s4)
    th = y0t + h * (Q[1, 0] * s + Q[1, 1] * s2 + Q[1, 2] * s3 + Q[1, 3] * s4)
    return v, th


@_jit
def dense_root(kind, Q, y0v, y0t, h, s_lo, s_hi, g_lo, g_hi, P):
    """Root of ``event_fn(kind)`` on the interpolant between ``s_lo`` and ``s_hi``.

    Illinois (modified regula falsi) with a bisection safeguard; ``g_lo`` and
    ``g_hi`` have opposite signs (or ``g_hi == 0``). Converges to round-off.
    """
    a, b, ga, gb = s_lo, s_hi, g_lo, g_hi
    side = 0
    for _ in range(200):
        if gb == 0.0:
            return b
        if b - a <= 4e-16 * max(1.0, abs(b)):
            break
        s = (a * gb - b * ga) / (gb - ga)
        if not (a < s < b):
            s = 0.5 * (a + b)
        vs, ths = dense(Q, y0v, y0t, h, s)
        gs = event_fn(kind, vs, ths, P)
        if (gs > 0.0) == (ga > 0.0):
            a, ga = s, gs
            if side == -1:
                gb *= 0.5
            side = -1
        else:
            b, gb = s, gs
            if side == 1:
                ga *= 0.5
            side = 1
    return b


@_jit
def record_samples(S, samples, t0, t1, Q, y0v, y0t, h, pt, pw, every, linear, v1, th1):
    """Store trajectory samples at the grid times in ``(t0, t1]``."""
    while S[NEXT_SAMPLE] <= t1 and S[N_SAMP] < samples.shape[0]:
        ts = S[NEXT_SAMPLE]
        s = (ts - t0) / h if h > 0 else 1.0
        if linear:
            vs = y0v + s * (v1 - y0v)
            ths = y0t + s * (th1 - y0t)
        else:
            vs, ths = dense(Q, y0v, y0t, h, s)
        j = int(S[N_SAMP])
        samples[j, 0] = ts
        samples[j, 1] = max(vs, 0.0)
        samples[j, 2] = ths
        samples[j, 3] = omega_at(ts, pt, pw)
        S[N_SAMP] = j + 1
        S[NEXT_SAMPLE] = ts + every


# ---------------------------------------------------------------- deterministic kernel
@_jit
def run_det(P, pt, pw, S, Cc, rows, samples):
    """Integrate the noise-free model from state ``S`` until a limit is met.

    Returns a ``STATUS_*`` code; ``S`` holds the state to resume from.
    """
    rtol = Cc[C_RTOL]
    atol = Cc[C_ATOL]
    hmax = Cc[C_HMAX]
    tstop = Cc[C_TSTOP]
    thr = Cc[C_THR]
    floor = Cc[C_FLOOR]
    every = Cc[C_SAMPLE]
    thm = P[4]
    K = np.empty((7, 2))
    Q = np.empty((2, 4))
    t = S[T]
    v = S[V]
    th = S[TH]
    h = S[H]
    status = -1
    fv, ft = rhs(t, v, th, S[STUCK] != 0.0, P, pt, pw)
    while True:
        S[T] = t
        S[V] = v
        S[TH] = th
        S[H] = h
        if S[STUCK] != 0.0 and th >= thm:
            # loading already complete (e.g. an initial angle above theta_m): slip now
            begin_slip(S, t, th, omega_at(t, pt, pw), True)
            h = min(h, 1.0)
            fv, ft = rhs(t, v, th, False, P, pt, pw)
        status = check_limits(S, Cc, rows, samples)
        if status >= 0:
            break
        stuck = S[STUCK] != 0.0
        hh = min(h, hmax, tstop - t, next_break(t, pt) - t)
        if S[STUCK] == 0.0:
            hh = min(hh, S[SLIP_START] + Cc[C_MAXSLIP] - t + 1e-9)
        if every > 0.0:
            room = samples.shape[0] - S[N_SAMP]
            hh = min(hh, S[NEXT_SAMPLE] + (room - 1.0) * every - t)
        hh = max(hh, 1e-12)
        # --- one Dormand-Prince step
        K[0, 0] = fv
        K[0, 1] = ft
        for i in range(1, 6):
            sv = v
            st = th
            for j in range(i):
                sv += hh * _A[i, j] * K[j, 0]
                st += hh * _A[i, j] * K[j, 1]
            a_, b_ = rhs(t + _C[i] * hh, sv, st, stuck, P, pt, pw)
            K[i, 0] = a_
            K[i, 1] = b_
        v1 = v
        th1 = th
        for j in range(6):
            v1 += hh * _B[j] * K[j, 0]
            th1 += hh * _B[j] * K[j, 1]
        a_, b_ = rhs(t + hh, v1, th1, stuck, P, pt, pw)
        K[6, 0] = a_
        K[6, 1] = b_
        ev = 0.0
        et = 0.0
        for j in range(7):
            ev += hh * _E[j] * K[j, 0]
            et += hh * _E[j] * K[j, 1]
        sc_v = atol + rtol * max(abs(v), abs(v1))
        sc_t = atol + rtol * max(abs(th), abs(th1))
        norm = math.sqrt(0.5 * ((ev / sc_v) ** 2 + (et / sc_t) ** 2))
        if norm > 1.0:
            h = hh * max(0.2, 0.9 * norm**-0.2)
            continue
        fac = 10.0 if norm == 0.0 else min(10.0, 0.9 * norm**-0.2)
        h = max(hh * fac, h) if hh < h else hh * fac
        S[N_STEPS] += 1
        for d in range(2):
            for j in range(4):
                acc = 0.0
                for i in range(7):
                    acc += K[i, d] * _P[i, j]
                Q[d, j] = acc
        t1 = t + hh
        # --- events inside the step
        if stuck:
            if th1 >= thm:
                s_b = dense_root(1, Q, v, th, hh, 0.0, 1.0, thm - th, thm - th1, P)
                tb = t + s_b * hh
                if every > 0.0:
                    record_samples(S, samples, t, tb, Q, v, th, hh, pt, pw, every, False, v1, th1)
                t = tb
                v = 0.0
                th = thm
                begin_slip(S, t, th, omega_at(t, pt, pw), True)
                h = min(h, 1.0)
                fv, ft = rhs(t, v, th, False, P, pt, pw)
                continue
            if every > 0.0:
                record_samples(S, samples, t, t1, Q, v, th, hh, pt, pw, every, False, v1, th1)
            t = t1
            th = th1
            fv, ft = a_, b_
            continue
        s_end = 1.0
        stop = False
        if v1 < 0.0:
            stop = True
            if v > 0.0:
                s_end = dense_root(0, Q, v, th, hh, 0.0, 1.0, v, v1, P)
            else:
                s_end = 0.0
        s0 = 0.0
        if S[PHASE] == PH_BC and fv > 0.0:
            ve, the = dense(Q, v, th, hh, s_end)
            ge = accel(ve, the, P)
            if ge <= 0.0:
                s_c = dense_root(2, Q, v, th, hh, 0.0, s_end, fv, ge, P)
                vc, thc = dense(Q, v, th, hh, s_c)
                S[V_PEAK] = max(S[V_PEAK], vc)
                if vc >= thr:
                    S[T_C] = t + s_c * hh
                    S[V_C] = vc
                    S[PHASE] = PH_CD
                    s0 = s_c
        if S[PHASE] == PH_CD:
            v0_, t0_ = dense(Q, v, th, hh, s0)
            g0 = fold_gap(v0_, t0_, P)
            ve, the = dense(Q, v, th, hh, s_end)
            ge = fold_gap(ve, the, P)
            if g0 > 0.0 and ge <= 0.0:
                s_d = dense_root(3, Q, v, th, hh, s0, s_end, g0, ge, P)
                S[T_D] = t + s_d * hh
                S[PHASE] = PH_DA
        if stop:
            ta = t + s_end * hh
            va, tha = dense(Q, v, th, hh, s_end)
            if every > 0.0:
                record_samples(S, samples, t, ta, Q, v, th, hh, pt, pw, every, False, v1, th1)
            end_micro_or_row(S, ta, tha, rows, floor)
            t = ta
            v = 0.0
            th = tha
            fv, ft = rhs(t, v, th, True, P, pt, pw)
            continue
        S[V_PEAK] = max(S[V_PEAK], v1)
        if every > 0.0:
            record_samples(S, samples, t, t1, Q, v, th, hh, pt, pw, every, False, v1, th1)
        t = t1
        v = v1
        th = th1
        fv, ft = a_, b_
    S[T] = t
    S[V] = v
    S[TH] = th
    S[H] = h
    return status


# ---------------------------------------------------------------- stochastic kernel
@_jit
def heun_step(t, v, th, fv, ft, h, dw, P, pt, pw):
    """One stochastic Heun step in slip; ``(fv, ft)`` is the drift at ``(t, v, th)``, ``dw`` the noise on theta."""
    vp = v + fv * h
    tp = th + ft * h + dw
    gv, gt = rhs(t + h, vp, tp, False, P, pt, pw)
    return v + 0.5 * (fv + gv) * h, th + 0.5 * (ft + gt) * h + dw


@_jit
def heun_path(P, pt, pw, t0, v0, th0, h, dws):
    """Stochastic Heun in slip along given noise increments ``dws`` (no stick, no events).

    The same step as :func:`run_sde`; used to measure the strong order on shared
    Brownian paths. Returns the final ``(v, theta)``.
    """
    t = t0
    v = v0
    th = th0
    for i in range(dws.size):
        fv, ft = rhs(t, v, th, False, P, pt, pw)
        v, th = heun_step(t, v, th, fv, ft, h, dws[i], P, pt, pw)
        t += h
    return v, th


@_jit
def run_sde(P, pt, pw, S, Cc, rows, samples, rng):
    """Integrate the noisy model with stochastic Heun at fixed step ``dt``.

    ``theta`` receives ``sqrt(D0 h) xi`` per step (``xi ~ N(0, 1)`` from ``rng``)
    in stick and in slip alike. In slip the scheme is

    .. math::

        \\tilde y = y_n + f(t_n, y_n) h + g \\Delta W, \\qquad
        y_{n+1} = y_n + \\tfrac12 [f(t_n, y_n) + f(t_{n+1}, \\tilde y)] h + g \\Delta W,

    with ``g = (0, 1)``; in stick ``theta_{n+1} = theta_n + (omega_n + omega_{n+1}) h / 2 + Delta W``.
    Events are the roots of the linear interpolant between step ends.
    """
    dt = Cc[C_DT]
    d0 = Cc[C_D0]
    tstop = Cc[C_TSTOP]
    thr = Cc[C_THR]
    floor = Cc[C_FLOOR]
    every = Cc[C_SAMPLE]
    thm = P[4]
    Q = np.empty((2, 4))  # unused by linear sampling, kept for the shared signature
    t = S[T]
    v = S[V]
    th = S[TH]
    status = -1
    fv, ft = rhs(t, v, th, S[STUCK] != 0.0, P, pt, pw)
    while True:
        S[T] = t
        S[V] = v
        S[TH] = th
        if S[STUCK] != 0.0 and th > thm:
            begin_slip(S, t, th, omega_at(t, pt, pw), True)
            fv, ft = rhs(t, v, th, False, P, pt, pw)
        status = check_limits(S, Cc, rows, samples)
        if status >= 0:
            break
        hh = min(dt, tstop - t)
        dw = math.sqrt(d0 * hh) * rng.standard_normal()
        t1 = t + hh
        S[N_STEPS] += 1
        if S[STUCK] != 0.0:
            w1 = omega_at(t1, pt, pw)
            th1 = th + 0.5 * (ft + w1) * hh + dw
            if th1 > thm:
                s_b = (thm - th) / (th1 - th)
                tb = t + s_b * hh
                if every > 0.0:
                    record_samples(S, samples, t, tb, Q, 0.0, th, hh, pt, pw, every, True, 0.0, th1)
                begin_slip(S, tb, thm, omega_at(tb, pt, pw), True)
            elif every > 0.0:
                record_samples(S, samples, t, t1, Q, 0.0, th, hh, pt, pw, every, True, 0.0, th1)
            t = t1
            th = th1
            fv, ft = rhs(t, 0.0, th, S[STUCK] != 0.0, P, pt, pw)
            continue
        v1, th1 = heun_step(t, v, th, fv, ft, hh, dw, P, pt, pw)
        s_end = 1.0
        stop = v1 < 0.0
        if stop:
            s_end = v / (v - v1) if v > 0.0 else 0.0
        ve = v + s_end * (v1 - v)
        the = th + s_end * (th1 - th)
        s0 = 0.0
        if S[PHASE] == PH_BC and fv > 0.0:
            ge = accel(ve, the, P)
            if ge <= 0.0:
                s_c = fv / (fv - ge)
                vc = v + s_c * (ve - v)
                S[V_PEAK] = max(S[V_PEAK], vc, v)
                if vc >= thr:
                    S[T_C] = t + s_c * s_end * hh
                    S[PHASE] = PH_CD
                    s0 = s_c * s_end
        if S[PHASE] == PH_CD:
            v0_ = v + s0 * (v1 - v)
            t0_ = th + s0 * (th1 - th)
            g0 = fold_gap(v0_, t0_, P)
            ge = fold_gap(ve, the, P)
            if g0 > 0.0 and ge <= 0.0:
                s_d = s0 + (s_end - s0) * g0 / (g0 - ge)
                S[T_D] = t + s_d * hh
                S[PHASE] = PH_DA
        if every > 0.0:
            record_samples(S, samples, t, t1, Q, v, th, hh, pt, pw, every, True, max(v1, 0.0), th1)
        if stop:
            # the pile sticks at the root of v; the rest of the step is loading,
            # whose theta increment (drift and the same noise) the step already holds
            end_micro_or_row(S, t + s_end * hh, the, rows, floor)
            t = t1
            v = 0.0
            th = th1
            fv, ft = rhs(t, 0.0, th, True, P, pt, pw)
            continue
        S[V_PEAK] = max(S[V_PEAK], v1)
        t = t1
        v = v1
        th = th1
        fv, ft = rhs(t, v, th, False, P, pt, pw)
    S[T] = t
    S[V] = v
    S[TH] = th
    return status
