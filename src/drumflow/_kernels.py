"""Compiled kernels of :func:`drumflow.simulate` and the avalanche bookkeeping all kernels share.

* :func:`run_det`: noise-free, adaptive Dormand-Prince 5(4) with dense output; the events
  B (onset), C (peak), D (fold), A (stop) are roots located inside the step.
* :func:`run_sde`: additive noise on ``theta``, stochastic Heun at a fixed step, events by
  linear interpolation inside the step.
* The episode logic (:func:`ep_begin`, :func:`ep_peak`, :func:`ep_fold`, :func:`ep_stop`)
  and the location of C and D inside a step (:func:`dense_events`, :func:`linear_events`)
  are written once here and used by these kernels and the fast path
  (:mod:`drumflow._fastkernel`). One onset rule: slip starts when ``theta`` passes
  ``theta_m`` (``theta > theta_m``) while ``v = 0``.

The equations come from :mod:`drumflow._equations`, the tableau from :mod:`drumflow._dopri`.
Both kernels are resumable: the run state lives in the float64 vector ``S`` (layout below),
whose first :data:`NEP` entries are the episode record, so Python can call them in chunks
without changing a number. Schemes and their measured orders: ``docs/theory/integrators.md``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import _dopri as DP
from ._equations import accel, fold_gap, slip_drift
from ._status import (  # re-exported: the callers read K.STATUS_*
    STATUS_CONTINUOUS,
    STATUS_PAUSE,
    STATUS_ROWS_FULL,
    STATUS_SAMPLES_FULL,
    STATUS_TARGET,
    STATUS_TSTOP,
)
from .schema import (
    ROW_OMEGA_B,
    ROW_T_B,
    ROW_TAU_A,
    ROW_TAU_B,
    ROW_TAU_C,
    ROW_TAU_D,
    ROW_THETA_A,
    ROW_THETA_B,
    ROW_V_PEAK,
    TABLE,
)

# ---------------------------------------------------------------- the episode record (first NEP entries of S)
E_PHASE, E_T_B, E_TH_B, E_OM_B, E_T_C, E_T_D, E_V_PEAK = range(7)
E_KNOWN, E_T_LASTA, E_N_MICRO, E_N_AV, E_N_ROWS, E_BURN = range(7, 13)
NEP = 13

# ---------------------------------------------------------------- state layout of the resumable kernels
T, V, TH, H, NEXT_SAMPLE, N_SAMP, N_STEPS = range(NEP, NEP + 7)
NSTATE = NEP + 7
# names the driver reads
N_TOTAL, N_ROWS, N_MICRO, T_LASTA, T_B = E_N_AV, E_N_ROWS, E_N_MICRO, E_T_LASTA, E_T_B

# ---------------------------------------------------------------- controls
C_RTOL, C_ATOL, C_HMAX, C_TSTOP, C_MAXSLIP, C_THR, C_FLOOR, C_SAMPLE, C_NTARGET, C_DT, C_D0, C_TPAUSE = range(12)
# return to Python after this many steps in one call (so that every call is short: Ctrl-C, progress)
C_STEP_PAUSE = 12
NCTRL = 13

# ---------------------------------------------------------------- outputs
# the avalanche rows: the kernel columns of drumflow.schema.TABLE, written by write_row at the offsets ROW_*
ROW_COLUMNS = TABLE.kernel_names
NROW = TABLE.nrow
SAMPLE_COLUMNS = ("t", "v", "theta", "omega")

# the status codes a kernel returns: drumflow._status (one set for every kernel of the package)

# phases of a slip episode
PH_STICK, PH_BC, PH_CD, PH_DA = 0, 1, 2, 3

_C, _A, _B, _E, _P = DP.C, DP.A, DP.B, DP.E, DP.P
_SAFETY, _MIN_FACTOR, _MAX_FACTOR, _EXPONENT = DP.SAFETY, DP.MIN_FACTOR, DP.MAX_FACTOR, DP.ERROR_EXPONENT

_jit = nb.njit(cache=True, fastmath=False, nogil=True)


# ---------------------------------------------------------------- drive and drift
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
def rhs(t, v, th, stuck, p, pt, pw):
    """Drift ``(dv/dt, dtheta/dt)`` at time ``t``; during stick ``v`` is frozen at 0."""
    w = omega_at(t, pt, pw)
    if stuck:
        return 0.0, w
    return slip_drift(v, math.sin(th), math.cos(th), w, p)


@_jit
def drift_w(v, th, stuck, w, p):
    """Drift ``(dv/dt, dtheta/dt)`` with the drive ``w`` already known; during stick ``v`` is frozen at 0."""
    if stuck:
        return 0.0, w
    return slip_drift(v, math.sin(th), math.cos(th), w, p)


@_jit
def event_fn(kind, v, th, p):
    """The functions whose roots are the events.

    0: ``v`` (A, stop), 1: ``theta_m - theta`` (B, onset; positive during loading),
    2: ``dv/dt`` (C, peak), 3: ``v - v_r(theta)`` (D, fold).
    """
    if kind == 0:
        return v
    if kind == 1:
        return p.theta_m - th
    if kind == 2:
        return accel(v, math.sin(th), math.cos(th), p)
    return fold_gap(v, math.cos(th), p)


# ---------------------------------------------------------------- the episode logic (all kernels)
@_jit
def ep_begin(E, t, th, w, known):
    """B: stick -> slip at time ``t``, angle ``th``, drive ``w``; ``known = False`` for a run started sliding."""
    E[E_PHASE] = PH_BC
    E[E_T_B] = t
    E[E_TH_B] = th
    E[E_OM_B] = w
    E[E_V_PEAK] = 0.0
    E[E_KNOWN] = 1.0 if known else 0.0
    E[E_T_C] = np.nan
    E[E_T_D] = np.nan


@_jit
def ep_peak(E, t_c, v_c, thr):
    """A maximum ``v_c`` of ``v`` at ``t_c``: it is C when it reaches the micro-slip threshold ``thr``."""
    E[E_V_PEAK] = max(E[E_V_PEAK], v_c)
    if v_c >= thr:
        E[E_T_C] = t_c
        E[E_PHASE] = PH_CD


@_jit
def ep_fold(E, t_d):
    """D: the first downward crossing of the fold after C."""
    E[E_T_D] = t_d
    E[E_PHASE] = PH_DA


@_jit
def write_row(rows, i, E, t_a, th_a):
    """Row ``i`` of the avalanche table (columns :data:`ROW_COLUMNS`) for the episode ending at ``t_a``.

    The one row writer of the 0-D kernels (dopri5, Heun and the fast path): a column of
    :data:`drumflow.schema.TABLE` is written here, at its offset ``ROW_*``.
    """
    rows[i, ROW_T_B] = E[E_T_B]
    rows[i, ROW_TAU_A] = E[E_T_B] - E[E_T_LASTA]  # NaN for the first avalanche (no previous stop)
    rows[i, ROW_TAU_B] = E[E_T_C] - E[E_T_B]
    if E[E_PHASE] == PH_DA:
        rows[i, ROW_TAU_C] = E[E_T_D] - E[E_T_C]
        rows[i, ROW_TAU_D] = t_a - E[E_T_D]
    else:  # stopped without crossing the fold: no D, the split C/D/A is undefined
        rows[i, ROW_TAU_C] = np.nan
        rows[i, ROW_TAU_D] = np.nan
    rows[i, ROW_THETA_B] = E[E_TH_B]
    rows[i, ROW_THETA_A] = th_a
    rows[i, ROW_V_PEAK] = E[E_V_PEAK]
    rows[i, ROW_OMEGA_B] = E[E_OM_B]


@_jit
def ep_stop(E, t_a, th_a, rows, floor):
    """A: slip -> stick at ``t_a``, angle ``th_a``: commit an avalanche or count a micro-slip.

    An episode whose peak reached the threshold (C was found) is an avalanche: it becomes
    row ``E[E_N_ROWS]`` unless it is one of the first ``E[E_BURN]`` (discarded); one that
    started before the run (``E_KNOWN = 0``) only marks the previous stop; the rest are
    micro-slips, part of the loading (the previous stop is kept), counted when their peak
    reaches ``floor``.
    """
    ph = E[E_PHASE]
    if E[E_KNOWN] == 0.0:
        E[E_PHASE] = PH_STICK
        E[E_T_LASTA] = t_a
        return
    if ph >= PH_CD:
        if E[E_N_AV] >= E[E_BURN]:
            i = int(E[E_N_ROWS])
            write_row(rows, i, E, t_a, th_a)
            E[E_N_ROWS] = i + 1
        elif E[E_N_AV] == E[E_BURN] - 1:
            E[E_N_MICRO] = 0.0  # micro-slips are counted for the kept avalanches only
        E[E_N_AV] += 1
        E[E_T_LASTA] = t_a
    elif E[E_V_PEAK] >= floor:
        E[E_N_MICRO] += 1
    E[E_PHASE] = PH_STICK


# ---------------------------------------------------------------- events inside a step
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
def dense_coeffs(K7, Q):
    """Coefficients ``Q`` of the dense output from the seven stages ``K7`` of a step."""
    for d in range(2):
        for j in range(4):
            acc = 0.0
            for i in range(7):
                acc += K7[i, d] * _P[i, j]
            Q[d, j] = acc


@_jit
def illinois_done(a, b, gb):
    """Whether the Illinois bracket ``[a, b]`` (``g(b) = gb``) has converged to round-off."""
    return gb == 0.0 or b - a <= 4e-16 * max(1.0, abs(b))


@_jit
def illinois_point(a, b, ga, gb):
    """Next trial point: regula falsi on ``[a, b]``, bisection when it falls outside."""
    x = (a * gb - b * ga) / (gb - ga)
    if not (a < x < b):
        x = 0.5 * (a + b)
    return x


@_jit
def illinois_update(a, b, ga, gb, side, x, gx):
    """Shrink the bracket to the side of ``x`` where the sign changes; halve the stale end's value.

    Returns ``(a, b, ga, gb, side)``. The halving of the end kept twice in a row (Illinois)
    keeps regula falsi from stalling on one side.
    """
    if (gx > 0.0) == (ga > 0.0):
        a, ga = x, gx
        if side == -1:
            gb *= 0.5
        side = -1
    else:
        b, gb = x, gx
        if side == 1:
            ga *= 0.5
        side = 1
    return a, b, ga, gb, side


@_jit
def dense_root(kind, Q, y0v, y0t, h, s_lo, s_hi, g_lo, g_hi, p):
    """Root of ``event_fn(kind)`` on the interpolant between ``s_lo`` and ``s_hi``.

    Illinois (modified regula falsi) with a bisection safeguard; ``g_lo`` and ``g_hi``
    have opposite signs (or ``g_hi == 0``). Converges to round-off.
    """
    a, b, ga, gb = s_lo, s_hi, g_lo, g_hi
    side = 0
    for _ in range(200):
        if illinois_done(a, b, gb):
            break
        s = illinois_point(a, b, ga, gb)
        vs, ths = dense(Q, y0v, y0t, h, s)
        a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, s, event_fn(kind, vs, ths, p))
    return b


@_jit
def dense_events(E, Q, K7, have_q, t, v, th, h, s_end, f0, f_end, g0, g_end, thr, p):
    """C and D inside a Dormand-Prince step, on ``[0, s_end]`` of its dense output.

    ``f0, f_end`` are ``dv/dt`` and ``g0, g_end`` the fold gap at the two ends (the caller
    has them, or evaluates them on the dense output); ``Q`` is built from the stages ``K7``
    only when a root is needed (``have_q`` says whether it is already). Returns ``have_q``.
    """
    s0 = 0.0
    if E[E_PHASE] == PH_BC and f0 > 0.0 and f_end <= 0.0:
        if not have_q:
            dense_coeffs(K7, Q)
            have_q = True
        s_c = dense_root(2, Q, v, th, h, 0.0, s_end, f0, f_end, p)
        vc, _ = dense(Q, v, th, h, s_c)
        ep_peak(E, t + s_c * h, vc, thr)
        if E[E_PHASE] == PH_CD:
            s0 = s_c
    if E[E_PHASE] == PH_CD:
        if s0 > 0.0:
            v0_, t0_ = dense(Q, v, th, h, s0)
            g0 = fold_gap(v0_, math.cos(t0_), p)
        if g0 > 0.0 and g_end <= 0.0:
            if not have_q:
                dense_coeffs(K7, Q)
                have_q = True
            s_d = dense_root(3, Q, v, th, h, s0, s_end, g0, g_end, p)
            ep_fold(E, t + s_d * h)
    return have_q


@_jit
def linear_events(E, t, v, th, v1, th1, h, s_end, f0, thr, p):
    """C and D inside a fixed step, on the straight line between its ends up to ``s_end``.

    ``f0`` is ``dv/dt`` at the start. Returns the state ``(v, theta)`` at ``s_end``.
    """
    ve = v + s_end * (v1 - v)
    the = th + s_end * (th1 - th)
    s0 = 0.0
    if E[E_PHASE] == PH_BC and f0 > 0.0:
        ge = accel(ve, math.sin(the), math.cos(the), p)
        if ge <= 0.0:
            s_c = f0 / (f0 - ge)
            ep_peak(E, t + s_c * s_end * h, v + s_c * (ve - v), thr)
            if E[E_PHASE] == PH_CD:
                s0 = s_c * s_end
    if E[E_PHASE] == PH_CD:
        g0 = fold_gap(v + s0 * (v1 - v), math.cos(th + s0 * (th1 - th)), p)
        ge = fold_gap(ve, math.cos(the), p)
        if g0 > 0.0 and ge <= 0.0:
            ep_fold(E, t + (s0 + (s_end - s0) * g0 / (g0 - ge)) * h)
    return ve, the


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


@_jit
def check_limits(S, Cc, t, stuck, rows, samples, steps):
    """Status code if the run must return to Python now, else -1 (``steps``: steps taken in this call)."""
    if S[N_TOTAL] >= Cc[C_NTARGET]:
        return STATUS_TARGET
    if t >= Cc[C_TSTOP]:
        return STATUS_TSTOP
    if not stuck and t - S[E_T_B] > Cc[C_MAXSLIP]:
        return STATUS_CONTINUOUS
    if S[N_ROWS] >= rows.shape[0]:
        return STATUS_ROWS_FULL
    if Cc[C_SAMPLE] > 0.0 and S[N_SAMP] >= samples.shape[0]:
        return STATUS_SAMPLES_FULL
    if t >= Cc[C_TPAUSE] or steps >= Cc[C_STEP_PAUSE]:
        # back to Python (progress bar, Ctrl-C) between two steps: the steps themselves do not change
        return STATUS_PAUSE
    return -1


# ---------------------------------------------------------------- deterministic kernel
@_jit
def run_det(p, pt, pw, S, Cc, rows, samples):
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
    thm = p.theta_m
    E = S[:NEP]
    K = np.empty((7, 2))
    Q = np.empty((2, 4))
    t = S[T]
    v = S[V]
    th = S[TH]
    h = S[H]
    status = -1
    steps0 = S[N_STEPS]
    fv, ft = rhs(t, v, th, E[E_PHASE] == PH_STICK, p, pt, pw)
    while True:
        if E[E_PHASE] == PH_STICK and th > thm:
            # loading already complete (an initial angle above theta_m): slip now
            ep_begin(E, t, th, omega_at(t, pt, pw), True)
            h = min(h, 1.0)
            fv, ft = rhs(t, v, th, False, p, pt, pw)
        stuck = E[E_PHASE] == PH_STICK
        status = check_limits(S, Cc, t, stuck, rows, samples, S[N_STEPS] - steps0)
        if status >= 0:
            break
        hh = min(h, hmax, tstop - t, next_break(t, pt) - t)
        if not stuck:
            hh = min(hh, E[E_T_B] + Cc[C_MAXSLIP] - t + 1e-9)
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
            a_, b_ = rhs(t + _C[i] * hh, sv, st, stuck, p, pt, pw)
            K[i, 0] = a_
            K[i, 1] = b_
        v1 = v
        th1 = th
        for j in range(6):
            v1 += hh * _B[j] * K[j, 0]
            th1 += hh * _B[j] * K[j, 1]
        a_, b_ = rhs(t + hh, v1, th1, stuck, p, pt, pw)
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
            h = hh * max(_MIN_FACTOR, _SAFETY * norm**_EXPONENT)
            continue
        fac = _MAX_FACTOR if norm == 0.0 else min(_MAX_FACTOR, _SAFETY * norm**_EXPONENT)
        h = max(hh * fac, h) if hh < h else hh * fac
        S[N_STEPS] += 1
        dense_coeffs(K, Q)
        t1 = t + hh
        # --- events inside the step
        if stuck:
            if th1 > thm:
                s_b = dense_root(1, Q, v, th, hh, 0.0, 1.0, thm - th, thm - th1, p)
                tb = t + s_b * hh
                if every > 0.0:
                    record_samples(S, samples, t, tb, Q, v, th, hh, pt, pw, every, False, v1, th1)
                t = tb
                v = 0.0
                th = thm
                ep_begin(E, t, th, omega_at(t, pt, pw), True)
                h = min(h, 1.0)
                fv, ft = rhs(t, v, th, False, p, pt, pw)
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
                s_end = dense_root(0, Q, v, th, hh, 0.0, 1.0, v, v1, p)
            else:
                s_end = 0.0
        ve, the = dense(Q, v, th, hh, s_end)
        dense_events(
            E, Q, K, True, t, v, th, hh, s_end, fv, accel(ve, math.sin(the), math.cos(the), p),
            fold_gap(v, math.cos(th), p), fold_gap(ve, math.cos(the), p), thr, p,
        )  # fmt: skip
        if stop:
            ta = t + s_end * hh
            if every > 0.0:
                record_samples(S, samples, t, ta, Q, v, th, hh, pt, pw, every, False, v1, th1)
            ep_stop(E, ta, the, rows, floor)
            t = ta
            v = 0.0
            th = the
            fv, ft = rhs(t, v, th, True, p, pt, pw)
            continue
        E[E_V_PEAK] = max(E[E_V_PEAK], v1)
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
def heun_step(v, th, fv, ft, h, dw, w1, p):
    """One stochastic Heun step in slip.

    ``(fv, ft)`` is the drift at the start, ``dw`` the noise on theta, ``w1`` the drive at the end.
    """
    vp = v + fv * h
    tp = th + ft * h + dw
    gv, gt = drift_w(vp, tp, False, w1, p)
    return v + 0.5 * (fv + gv) * h, th + 0.5 * (ft + gt) * h + dw


@_jit
def heun_path(p, pt, pw, t0, v0, th0, h, dws):
    """Stochastic Heun in slip along given noise increments ``dws`` (no stick, no events).

    The step of :func:`run_sde`; used to measure the strong order on shared Brownian
    paths. Returns the final ``(v, theta)``.
    """
    t = t0
    v = v0
    th = th0
    for i in range(dws.size):
        fv, ft = rhs(t, v, th, False, p, pt, pw)
        v, th = heun_step(v, th, fv, ft, h, dws[i], omega_at(t + h, pt, pw), p)
        t += h
    return v, th


@_jit
def run_sde(p, pt, pw, S, Cc, rows, samples, rng):
    """Integrate the noisy model with stochastic Heun at fixed step ``dt``.

    ``theta`` receives ``sqrt(D0 h) xi`` per step (``xi ~ N(0, 1)`` from ``rng``) in stick
    and in slip alike. In slip

    .. math::

        \\tilde y = y_n + f(t_n, y_n) h + g \\Delta W, \\qquad
        y_{n+1} = y_n + \\tfrac12 [f(t_n, y_n) + f(t_{n+1}, \\tilde y)] h + g \\Delta W,

    with ``g = (0, 1)``; in stick ``theta_{n+1} = theta_n + (omega_n + omega_{n+1}) h / 2 + Delta W``.
    Events are the roots of the linear interpolant between step ends. The loop keeps the
    state in local variables and touches ``S`` only at events and on return; a constant
    drive is read once (``omega_at`` in the loop keeps the compiler from optimising it).
    """
    dt = Cc[C_DT]
    d0 = Cc[C_D0]
    tstop = Cc[C_TSTOP]
    thr = Cc[C_THR]
    floor = Cc[C_FLOOR]
    every = Cc[C_SAMPLE]
    maxslip = Cc[C_MAXSLIP]
    n_target = Cc[C_NTARGET]
    tpause = Cc[C_TPAUSE]
    step_pause = Cc[C_STEP_PAUSE]
    rows_cap = rows.shape[0]
    samples_cap = samples.shape[0] if every > 0.0 else 0
    sampling = every > 0.0
    thm = p.theta_m
    sq_dt = math.sqrt(d0 * dt)
    const = pt.size == 1
    w_c = pw[0]
    E = S[:NEP]
    Q = np.empty((2, 4))  # unused by linear sampling, kept for the shared signature
    t = S[T]
    v = S[V]
    th = S[TH]
    n_steps = 0
    stuck = E[E_PHASE] == PH_STICK
    status = -1
    w = w_c if const else omega_at(t, pt, pw)
    fv, ft = drift_w(v, th, stuck, w, p)
    while True:
        if stuck and th > thm:
            ep_begin(E, t, th, w, True)
            stuck = False
            fv, ft = drift_w(v, th, False, w, p)
        # the limits of check_limits, on local variables
        if E[E_N_AV] >= n_target:
            status = STATUS_TARGET
            break
        if t >= tstop:
            status = STATUS_TSTOP
            break
        if not stuck and t - E[E_T_B] > maxslip:
            status = STATUS_CONTINUOUS
            break
        if E[E_N_ROWS] >= rows_cap:
            status = STATUS_ROWS_FULL
            break
        if sampling and S[N_SAMP] >= samples_cap:
            status = STATUS_SAMPLES_FULL
            break
        if t >= tpause or n_steps >= step_pause:
            status = STATUS_PAUSE
            break
        hh = min(dt, tstop - t)
        dw = (sq_dt if hh == dt else math.sqrt(d0 * hh)) * rng.standard_normal()
        t1 = t + hh
        n_steps += 1
        w1 = w_c if const else omega_at(t1, pt, pw)
        if stuck:
            th1 = th + 0.5 * (ft + w1) * hh + dw
            if th1 > thm:
                tb = t + (thm - th) / (th1 - th) * hh
                if sampling:
                    record_samples(S, samples, t, tb, Q, 0.0, th, hh, pt, pw, every, True, 0.0, th1)
                ep_begin(E, tb, thm, w_c if const else omega_at(tb, pt, pw), True)
                stuck = False
            elif sampling:
                record_samples(S, samples, t, t1, Q, 0.0, th, hh, pt, pw, every, True, 0.0, th1)
            t = t1
            th = th1
            w = w1
            fv, ft = drift_w(0.0, th, stuck, w, p)
            continue
        v1, th1 = heun_step(v, th, fv, ft, hh, dw, w1, p)
        s_end = 1.0
        stop = v1 < 0.0
        if stop:
            s_end = v / (v - v1) if v > 0.0 else 0.0
        _, the = linear_events(E, t, v, th, v1, th1, hh, s_end, fv, thr, p)
        if sampling:
            record_samples(S, samples, t, t1, Q, v, th, hh, pt, pw, every, True, max(v1, 0.0), th1)
        if stop:
            # the pile sticks at the root of v; the rest of the step is loading,
            # whose theta increment (drift and the same noise) the step already holds
            ep_stop(E, t + s_end * hh, the, rows, floor)
            stuck = True
            t = t1
            v = 0.0
            th = th1
            w = w1
            fv, ft = drift_w(0.0, th, True, w, p)
            continue
        E[E_V_PEAK] = max(E[E_V_PEAK], v1)
        t = t1
        v = v1
        th = th1
        w = w1
        fv, ft = drift_w(v, th, False, w, p)
    S[T] = t
    S[V] = v
    S[TH] = th
    S[N_STEPS] += n_steps
    return status
