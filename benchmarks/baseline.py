"""The yardstick: a straightforward compiled loop for noisy avalanche statistics.

One trajectory at a time, one thread, stochastic Heun at a fixed step ``dt`` on
every step (loading included), events by linear interpolation inside the step,
numba-compiled, noise from a ``numpy.random.Generator``. It is what one would
write first, and it is the scheme of ``drumflow.simulate(..., method="heun")``:
with the same seed it returns the same avalanche table to the last bit (checked
in ``tests/test_fast.py``), so it measures the cost of that scheme, not of a
strawman.

The state during stick is ``theta_{n+1} = theta_n + omega dt + sqrt(D0 dt) xi``;
during slip

.. math::

    \\tilde y = y_n + f(y_n) dt + (0, \\Delta W), \\qquad
    y_{n+1} = y_n + \\tfrac12 [f(y_n) + f(\\tilde y)] dt + (0, \\Delta W),

``f = (sin(theta) - F(theta, v), -rho v tan(theta) + omega)``, evaluated by the package's one
definition of the equations (``drumflow._equations``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from drumflow._equations import accel, fold_gap, slip_drift
from drumflow.schema import (
    NROW,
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

#: The columns of the table :func:`heun_avalanches` returns: the kernel columns of
#: :data:`drumflow.schema.TABLE`, at their offsets ``ROW_*``.
COLUMNS = TABLE.kernel_names


@nb.njit(cache=True)
def _drift(v, th, omega, p):
    return slip_drift(v, math.sin(th), math.cos(th), omega, p)


@nb.njit(cache=True)
def heun_avalanches(p, omega, d0, dt, n_avalanches, theta0, rng, thr=0.1):
    """Run one trajectory from rest at ``theta0`` until ``n_avalanches`` avalanches have stopped.

    ``p`` holds the parameters (``DrumModel.kernel_params()``). Returns the
    ``(n_avalanches, NROW)`` table (columns :data:`COLUMNS`) and the number of steps.
    """
    thm = p.theta_m
    rows = np.full((n_avalanches, NROW), np.nan)
    sq = math.sqrt(d0 * dt)
    t = 0.0
    v = 0.0
    th = theta0
    stuck = True
    phase = 0  # 0 stick, 1 B->C, 2 C->D, 3 D->A
    t_lasta = np.nan
    t_b = t_c = t_d = th_b = np.nan
    v_peak = 0.0
    n = 0
    steps = 0
    fv, ft = 0.0, omega
    while n < n_avalanches:
        if stuck and th > thm:
            stuck = False
            phase = 1
            t_b = t
            th_b = th
            v_peak = 0.0
            fv, ft = _drift(v, th, omega, p)
        dw = sq * rng.standard_normal()
        steps += 1
        t1 = t + dt
        if stuck:
            th1 = th + 0.5 * (ft + omega) * dt + dw
            if th1 > thm:  # B: stick -> slip, located on the straight line between the step ends
                t_b = t + (thm - th) / (th1 - th) * dt
                th_b = thm
                stuck = False
                phase = 1
                v_peak = 0.0
            t = t1
            th = th1
            if stuck:
                fv, ft = 0.0, omega
            else:
                fv, ft = _drift(0.0, th, omega, p)
            continue
        vp = v + fv * dt
        tp = th + ft * dt + dw
        gv, gt = _drift(vp, tp, omega, p)
        v1 = v + 0.5 * (fv + gv) * dt
        th1 = th + 0.5 * (ft + gt) * dt + dw
        s_end = 1.0
        stop = v1 < 0.0
        if stop:
            s_end = v / (v - v1) if v > 0.0 else 0.0
        ve = v + s_end * (v1 - v)
        the = th + s_end * (th1 - th)
        s0 = 0.0
        if phase == 1 and fv > 0.0:  # C: first maximum of v reaching the threshold
            ge = accel(ve, math.sin(the), math.cos(the), p)
            if ge <= 0.0:
                s_c = fv / (fv - ge)
                vc = v + s_c * (ve - v)
                v_peak = max(v_peak, vc, v)
                if vc >= thr:
                    t_c = t + s_c * s_end * dt
                    phase = 2
                    s0 = s_c * s_end
        if phase == 2:  # D: first downward crossing of the fold v = v_r(theta)
            g0 = fold_gap(v + s0 * (v1 - v), math.cos(th + s0 * (th1 - th)), p)
            ge = fold_gap(ve, math.cos(the), p)
            if g0 > 0.0 and ge <= 0.0:
                t_d = t + (s0 + (s_end - s0) * g0 / (g0 - ge)) * dt
                phase = 3
        if stop:  # A: the stop; an avalanche if it reached C, else a micro-slip (part of loading)
            t_a = t + s_end * dt
            if phase >= 2:  # a row of drumflow.schema.TABLE, as write_row of drumflow._kernels writes it
                rows[n, ROW_T_B] = t_b
                rows[n, ROW_TAU_A] = t_b - t_lasta
                rows[n, ROW_TAU_B] = t_c - t_b
                if phase == 3:
                    rows[n, ROW_TAU_C] = t_d - t_c
                    rows[n, ROW_TAU_D] = t_a - t_d
                rows[n, ROW_THETA_B] = th_b
                rows[n, ROW_THETA_A] = the
                rows[n, ROW_V_PEAK] = v_peak
                rows[n, ROW_OMEGA_B] = omega
                n += 1
                t_lasta = t_a
            stuck = True
            phase = 0
            t = t1
            v = 0.0
            th = th1
            fv, ft = 0.0, omega
            continue
        v_peak = max(v_peak, v1)
        t = t1
        v = v1
        th = th1
        fv, ft = _drift(v, th, omega, p)
    return rows, steps


def run_baseline(omega: float, noise: float, avalanches: int, seed: int, dt: float = 0.05, model=None):
    """The baseline on a :class:`drumflow.DrumModel` (defaults if ``None``), seeded like ``simulate``.

    Returns ``(rows, steps)``.
    """
    from drumflow import DrumModel

    m = DrumModel() if model is None else model
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))
    return heun_avalanches(m.kernel_params(), omega, noise, dt, avalanches, m.theta_r, rng)
