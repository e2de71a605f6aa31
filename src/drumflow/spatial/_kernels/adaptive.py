"""The adaptive noisy kernel :func:`run_sde_adaptive`: the Heun step with its length controlled.

The Heun step with its length chosen by an error estimate (Heun against Euler) and bounded by
the local stability limit; a rejected step's Brownian increment is kept and split by Brownian
bridges (a Brownian tree), so every step samples one Brownian path.
"""

from __future__ import annotations

import math

import numpy as np

from ..._kernels import omega_at
from .episodes import limits
from .equations import drift, noise_increment
from .heun import heun_corrector, heun_predictor
from .layout import (
    C_ATOL,
    C_COMMON,
    C_D0,
    C_FLOOR,
    C_HMAX,
    C_HMIN,
    C_HPEAK,
    C_JV,
    C_RTOL,
    C_SAMPLE,
    C_THR,
    C_TSTOP,
    C_VSCALE,
    PH_BC,
    R_H,
    R_INAV,
    R_JB_DONE,
    R_N_CAPPED,
    R_N_REJ,
    R_N_STEPS,
    R_PH,
    R_T,
    R_TOP,
    STATUS_VERTICAL,
    _jit,
)
from .sde import _heun_workspace, sde_events, sde_start


@_jit
def run_sde_adaptive(p, pt, pw, y, slip, ever, R, Cc, rows, samples, rng, stack, dis, surf, iv, ilog):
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
    current state: a bound of the eigenvalues of :func:`~drumflow.spatial._kernels.equations.drift`
    (``kappa = surf.kappa``, ``gamma = surf.coupling`` of the :class:`~drumflow.spatial.surface.Surface`;
    ``J = C_JV``, the bound of ``|d f_v / d v|`` over all states;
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
    n = slip.size + 1
    m = n - 1
    nv = y.size
    d0 = Cc[C_D0]
    common = Cc[C_COMMON] != 0.0
    rtol = Cc[C_RTOL]
    atol = Cc[C_ATOL]
    hmax = Cc[C_HMAX]
    hmin = Cc[C_HMIN]
    tstop = Cc[C_TSTOP]
    thr = Cc[C_THR]
    floor = Cc[C_FLOOR]
    every = Cc[C_SAMPLE]
    ell = surf.ell
    kappa = surf.kappa
    gamma = surf.coupling
    jv = Cc[C_JV]
    inv_vs = 1.0 / Cc[C_VSCALE] if Cc[C_VSCALE] > 0.0 else 0.0
    hpeak = Cc[C_HPEAK] if Cc[C_HPEAK] > 0.0 else math.inf
    sampling = every > 0.0
    cap = samples.shape[0] if sampling else 0
    sm = math.sin(p.theta_m)
    const = pt.size == 1
    w_c = pw[0]
    f0, f1, yp, y1, g0, g1, dw, sa, U, geo, ev_tau, ev_j, ev_kind = _heun_workspace(n, nv)
    s, c = geo.s, geo.c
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
    sde_start(p, dis, surf, y, slip, ever, R, w, f0, geo, sm, iv)
    while True:
        status = limits(R, Cc, t, rows, cap, sampling, ilog, m)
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
                # the noise of the drive: one bridge for every interface (their increments stay equal)
                z = sd * rng.standard_normal() if common else 0.0
                for j in range(m):
                    dw[j] = fr * stack[top - 1, j] + (z if common else sd * rng.standard_normal())
                    stack[top - 1, j] -= dw[j]
                stack[top - 1, m] = hp - hh
        else:
            sq = math.sqrt(d0 * hh)
            z = sq * rng.standard_normal() if common else 0.0
            for j in range(m):
                dw[j] = z if common else sq * rng.standard_normal()
        t1 = t + hh
        w1 = w_c if const else omega_at(t1, pt, pw)
        noise_increment(surf, geo.c, dw, g0, U)
        heun_predictor(y, f0, g0, hh, n, yp)
        bad = drift(yp, slip, w1, p, dis, surf, f1, geo)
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
        h = hh * (2.0 if err == 0.0 else min(2.0, max(0.2, 0.9 / math.sqrt(err))))
        bad |= drift(y, slip, w, p, dis, surf, f0, geo)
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
