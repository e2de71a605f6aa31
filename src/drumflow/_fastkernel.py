"""Compiled kernels of the fast path for noisy avalanche statistics at constant drive.

Many independent chains run in parallel (``numba.prange``), each with its own random
stream, so the results depend on the seed and the number of chains but never on the
threads. The loading A -> B is not stepped: at ``v = 0`` the angle is a Brownian motion
with drift ``omega`` and variance ``D0`` per unit time, whose first passage of
``theta_m`` is inverse Gaussian, ``IG(L / omega, L^2 / D0)`` for a distance ``L``, drawn
exactly (Michael, Schucany & Haas 1976). The slip B -> A is a Strang splitting of the
noise-free flow (a Dormand-Prince 5(4) step with dense output or, on the slow branch,
an exponential Rosenbrock step) and exact Gaussian kicks on ``theta``, kept on one
Brownian path by a Brownian bridge when a step is retried. The equations come from
:mod:`drumflow._equations`, the episode bookkeeping and the location of C and D from
:mod:`drumflow._kernels`. Derivation and step control: ``docs/theory/fast-path.md``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import _dopri as DP
from . import _kernels as K
from ._equations import accel, fold_gap, jacobian, slip_drift
from ._status import STATUS_CONTINUOUS, STATUS_STOPPED, STATUS_TARGET, STATUS_TSTOP

# numpy error model: a division by zero gives inf (guarded where it matters), no Python exception check per division
_jit = nb.njit(cache=True, fastmath={"contract"}, nogil=True, error_model="numpy")
_pjit = nb.njit(cache=True, fastmath={"contract"}, nogil=True, error_model="numpy", parallel=True)

NROW = K.NROW

# ---------------------------------------------------------------- per-chain controls (float64 vector)
(
    F_THR,
    F_FLOOR,
    F_MAXSLIP,
    F_TMAX,
    F_DT,
    F_HMIN,
    F_HMAX,
    F_RTOL,
    F_ATOL,
    F_FASTW,
    F_STAB,
    F_ETA,
    F_HFALL,
    F_SLOWW,
    F_FOLDGAP,
    F_HFOLD,
    F_JEXP,
    F_EXPW,
    F_HEXP,
    F_HRISE,
    F_HSLOW,
) = range(21)
NFCTRL = 21
_GROW = 5.0  # largest growth of the step from one step to the next
_SAFETY = DP.SAFETY

# ---------------------------------------------------------------- per-chain outputs
O_STATUS, O_T, O_V, O_TH, O_NMICRO, O_NSTEPS, O_NDRAWS, O_NROWS, O_NAV = range(9)
O_STEPS_BC, O_STEPS_CD, O_STEPS_DA, O_NREJ, O_REJ_BC, O_REJ_CD, O_STEPS_EXP = range(9, 16)  # cost diagnostics
NOUT = 16
# the status codes it returns: drumflow._status (one set for every kernel of the package)
#: A slip step checks the stop request every this many steps (a power of two; about a millisecond)
_POLL = 4096

# ---------------------------------------------------------------- random numbers: xoshiro256**
# Blackman & Vigna (2018). 256 bits of state per chain, seeded from SeedSequence.spawn:
# each chain's stream is a property of the chain, not of the thread that runs it.
_M53 = 1.0 / 9007199254740992.0  # 2**-53


@_jit
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@_jit
def next_u64(s):
    """Next 64-bit output of xoshiro256** with state ``s`` (four uint64, updated in place)."""
    s0 = s[0]
    s1 = s[1]
    s2 = s[2]
    s3 = s[3]
    result = _rotl(s1 * np.uint64(5), 7) * np.uint64(9)
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    s[0] = s0
    s[1] = s1
    s[2] = s2
    s[3] = s3
    return result


@_jit
def uniform(s):
    """Uniform variate in the open interval ``(0, 1)`` (53 random bits)."""
    return ((next_u64(s) >> np.uint64(11)) + 0.5) * _M53


def _ziggurat_tables(n=128, r=3.442619855899, area=9.91256303526217e-3):
    """The tables of Marsaglia & Tsang's ziggurat for the standard normal (``n`` layers, 32-bit draws)."""
    m1 = 2.0**31
    kn = np.zeros(n, dtype=np.int64)
    wn = np.zeros(n)
    fn = np.zeros(n)
    dn = tn = r
    q = area / math.exp(-0.5 * dn * dn)
    kn[0] = int((dn / q) * m1)
    kn[1] = 0
    wn[0] = q / m1
    wn[n - 1] = dn / m1
    fn[0] = 1.0
    fn[n - 1] = math.exp(-0.5 * dn * dn)
    for i in range(n - 2, 0, -1):
        dn = math.sqrt(-2.0 * math.log(area / dn + math.exp(-0.5 * dn * dn)))
        kn[i + 1] = int((dn / tn) * m1)
        tn = dn
        fn[i] = math.exp(-0.5 * dn * dn)
        wn[i] = dn / m1
    return kn, wn, fn


_ZK, _ZW, _ZF = _ziggurat_tables()
_ZR = 3.442619855899
_ZMASK = 127
_TWO31 = 1 << 31


@_jit
def normal(s):
    """A standard normal variate: the ziggurat of Marsaglia & Tsang (2000), 128 layers.

    One 64-bit draw gives a signed 32-bit abscissa (upper half) and the layer (7 bits of
    the lower half, independent of it); 98.8 % of the draws end at the first comparison.
    The rest are the wedges (an exponential) and the tail beyond ``r = 3.4426`` (Marsaglia's
    exact method). Exact in distribution up to the 32-bit resolution of the abscissa.
    """
    u = next_u64(s)
    hz = np.int64(u >> np.uint64(32)) - _TWO31
    iz = np.int64(u & np.uint64(_ZMASK))
    if abs(hz) < _ZK[iz]:
        return hz * _ZW[iz]
    while True:
        x = hz * _ZW[iz]
        if iz == 0:
            # the tail beyond r: x = r + E1 / r with E1, E2 exponential, accepted when 2 E2 > E1^2 / r^2
            while True:
                xt = -math.log(uniform(s)) / _ZR
                y = -math.log(uniform(s))
                if y + y >= xt * xt:
                    break
            return _ZR + xt if hz > 0 else -_ZR - xt
        if _ZF[iz] + uniform(s) * (_ZF[iz - 1] - _ZF[iz]) < math.exp(-0.5 * x * x):
            return x
        u = next_u64(s)
        hz = np.int64(u >> np.uint64(32)) - _TWO31
        iz = np.int64(u & np.uint64(_ZMASK))
        if abs(hz) < _ZK[iz]:
            return hz * _ZW[iz]


@_jit
def sample_normal(state, n):
    """``n`` standard normals from :func:`normal` (for tests)."""
    out = np.empty(n)
    for i in range(n):
        out[i] = normal(state)
    return out


@_jit
def inverse_gaussian(s, mu, lam, z):
    """Exact draw from ``IG(mu, lam)`` (Michael, Schucany & Haas 1976) given a standard normal ``z``.

    ``x = mu / (1 + r + sqrt(r (r + 2)))`` with ``r = mu z^2 / (2 lam)`` is the smaller
    root of ``lam (x - mu)^2 / (mu^2 x) = z^2`` in a form without cancellation for any
    ``r``; it is kept with probability ``mu / (mu + x)``, else ``mu^2 / x`` is returned.
    """
    r = mu * z * z / (2.0 * lam)
    x = mu / (1.0 + r + math.sqrt(r * (r + 2.0)))
    if uniform(s) * (mu + x) <= mu:
        return x
    return mu * mu / x


@_jit
def sample_ig(state, mu, lam, n):
    """``n`` inverse Gaussian draws (for tests of the loading sampler)."""
    out = np.empty(n)
    for i in range(n):
        out[i] = inverse_gaussian(state, mu, lam, normal(state))
    return out


# ---------------------------------------------------------------- a cheap power for the step-size controller
@_jit
def _fast_pow(x, e):
    """``x**e`` for ``1e-300 < x < 1e300`` and ``|e| <= 1``, to 0.1 % (a step-size factor, not a result).

    With ``x = (1 + u) 2^n`` (:func:`math.frexp`), ``log2 x = n + log2(1 + u)`` by a cubic in
    ``u``; then ``2**y = 2^floor(y) 2^f`` with ``2^f`` a cubic in the fraction ``f``
    (:func:`math.ldexp`). A few multiplications instead of the library ``pow`` on the
    critical path of every step; ``tests/test_fast.py`` checks the accuracy.
    """
    m, ex = math.frexp(x)  # x = m 2^ex, m in [0.5, 1)
    u = 2.0 * m - 1.0  # x = (1 + u) 2^(ex - 1), u in [0, 1), exact
    y = e * (ex - 1 + u * (1.4208645 + u * (-0.5772507 + u * 0.1563862)))  # log2(1 + u) to 1e-3
    n = math.floor(y)
    f = y - n
    q = 1.0 + f * (0.6959285 + f * (0.2249463 + f * 0.0791252))  # 2**f in [1, 2), to 1.5e-4
    return math.ldexp(q, int(n))


@_jit
def _step_factor(norm2, pw):
    """``SAFETY * norm**pw`` from ``norm2 = norm**2``, clipped to ``[MIN_FACTOR, _GROW]``."""
    if not norm2 < 1e200:  # also NaN: the strongest cut
        return DP.MIN_FACTOR
    if norm2 < 1e-200:  # no error: the largest growth
        return _GROW
    return min(_GROW, max(DP.MIN_FACTOR, _SAFETY * _fast_pow(norm2, 0.5 * pw)))


# ---------------------------------------------------------------- the equations near a known angle
_I6, _I12, _I20, _I30, _I42, _I56 = 1 / 6, 1 / 12, 1 / 20, 1 / 30, 1 / 42, 1 / 56


@_jit
def _sincos_shift(s0, c0, d):
    """``sin`` and ``cos`` of ``theta0 + d`` from those of ``theta0``.

    Inside a step ``|d|`` is tiny (``theta`` drifts by ``O(h rho)``): the addition formulas
    with the Taylor series of ``sin d`` and ``cos d`` (exact to rounding for ``|d| < 0.02``,
    the first omitted term is below ``1e-20``) are several times cheaper than two calls of
    the library functions along the chain of dependent stages; larger ``|d|`` calls them.
    """
    if abs(d) < 0.02:
        d2 = d * d
        # multiplications by reciprocals: a division by a constant is not turned into one
        sd = d * (1.0 - d2 * _I6 * (1.0 - d2 * _I20 * (1.0 - d2 * _I42)))
        cd = 1.0 - d2 * 0.5 * (1.0 - d2 * _I12 * (1.0 - d2 * _I30 * (1.0 - d2 * _I56)))
        return s0 * cd + c0 * sd, c0 * cd - s0 * sd
    th = math.atan2(s0, c0) + d
    return math.sin(th), math.cos(th)


@_jit
def slip_rhs(v, th, omega, p):
    """Drift in slip and its Jacobian: ``f_v, f_theta, df_v/dv, df_v/dtheta, df_theta/dv, df_theta/dtheta, sin, cos``."""
    s = math.sin(th)
    c = math.cos(th)
    fv, ft = slip_drift(v, s, c, omega, p)
    jv, jt, a21, a22 = jacobian(v, s, c, p)
    return fv, ft, jv, jt, a21, a22, s, c


@_jit
def _slip_rhs_near(v, d, s0, c0, omega, p):
    """:func:`slip_rhs` at ``theta0 + d`` from ``sin(theta0), cos(theta0)`` (a kick is tiny)."""
    s, c = _sincos_shift(s0, c0, d)
    fv, ft = slip_drift(v, s, c, omega, p)
    jv, jt, a21, a22 = jacobian(v, s, c, p)
    return fv, ft, jv, jt, a21, a22, s, c


@_jit
def _drift_near(v, d, s0, c0, omega, p):
    """``(f_v, f_theta, sin, cos)`` in slip at ``theta0 + d``, given ``sin(theta0)``, ``cos(theta0)``."""
    s, c = _sincos_shift(s0, c0, d)
    fv, ft = slip_drift(v, s, c, omega, p)
    return fv, ft, s, c


# ---------------------------------------------------------------- Dormand-Prince 5(4), unrolled
# the scalars of the one tableau (drumflow._dopri)
_A21 = DP.A21
_A31, _A32 = DP.A31, DP.A32
_A41, _A42, _A43 = DP.A41, DP.A42, DP.A43
_A51, _A52, _A53, _A54 = DP.A51, DP.A52, DP.A53, DP.A54
_A61, _A62, _A63, _A64, _A65 = DP.A61, DP.A62, DP.A63, DP.A64, DP.A65
_B1, _B3, _B4, _B5, _B6 = DP.B1, DP.B3, DP.B4, DP.B5, DP.B6
_E1, _E3, _E4, _E5, _E6, _E7 = DP.E1, DP.E3, DP.E4, DP.E5, DP.E6, DP.E7


@_jit
def _dp_step(v, th, fv, ft, s0, c0, h, omega, p, K7):
    """One Dormand-Prince 5(4) step of the noise-free slip dynamics from ``(v, th)``.

    ``(fv, ft)`` is the drift at the start, ``s0, c0`` the sine and cosine of ``th``. Fills
    the stages ``K7`` (for the dense output, built by :func:`_dense_coeffs` only when an
    event needs it) and returns ``(v1, th1, ev, et, s1, c1)``: the 5th-order solution, the
    embedded error estimate, and the sine and cosine of ``th1``.
    """
    k1v, k1t = fv, ft
    k2v, k2t, _, _ = _drift_near(v + h * (_A21 * k1v), h * (_A21 * k1t), s0, c0, omega, p)
    k3v, k3t, _, _ = _drift_near(v + h * (_A31 * k1v + _A32 * k2v), h * (_A31 * k1t + _A32 * k2t), s0, c0, omega, p)
    k4v, k4t, _, _ = _drift_near(
        v + h * (_A41 * k1v + _A42 * k2v + _A43 * k3v), h * (_A41 * k1t + _A42 * k2t + _A43 * k3t), s0, c0, omega, p
    )
    k5v, k5t, _, _ = _drift_near(
        v + h * (_A51 * k1v + _A52 * k2v + _A53 * k3v + _A54 * k4v),
        h * (_A51 * k1t + _A52 * k2t + _A53 * k3t + _A54 * k4t),
        s0,
        c0,
        omega,
        p,
    )
    k6v, k6t, _, _ = _drift_near(
        v + h * (_A61 * k1v + _A62 * k2v + _A63 * k3v + _A64 * k4v + _A65 * k5v),
        h * (_A61 * k1t + _A62 * k2t + _A63 * k3t + _A64 * k4t + _A65 * k5t),
        s0,
        c0,
        omega,
        p,
    )
    v1 = v + h * (_B1 * k1v + _B3 * k3v + _B4 * k4v + _B5 * k5v + _B6 * k6v)
    d1 = h * (_B1 * k1t + _B3 * k3t + _B4 * k4t + _B5 * k5t + _B6 * k6t)
    th1 = th + d1
    k7v, k7t, s1, c1 = _drift_near(v1, d1, s0, c0, omega, p)
    ev = h * (_E1 * k1v + _E3 * k3v + _E4 * k4v + _E5 * k5v + _E6 * k6v + _E7 * k7v)
    et = h * (_E1 * k1t + _E3 * k3t + _E4 * k4t + _E5 * k5t + _E6 * k6t + _E7 * k7t)
    K7[0, 0] = k1v
    K7[0, 1] = k1t
    K7[1, 0] = k2v
    K7[1, 1] = k2t
    K7[2, 0] = k3v
    K7[2, 1] = k3t
    K7[3, 0] = k4v
    K7[3, 1] = k4t
    K7[4, 0] = k5v
    K7[4, 1] = k5t
    K7[5, 0] = k6v
    K7[5, 1] = k6t
    K7[6, 0] = k7v
    K7[6, 1] = k7t
    return v1, th1, ev, et, s1, c1


# ---------------------------------------------------------------- exponential Rosenbrock step (slow branch)
_NTAY = 16
_INVFACT = np.array([1.0 / math.factorial(j) for j in range(_NTAY + 4)])


@_jit
def _phi13_scalar(z):
    """``phi_1(z) = (e^z - 1)/z`` and ``phi_3(z) = (e^z - 1 - z - z^2/2)/z^3`` without cancellation."""
    az = abs(z)
    if az < 1.0:
        n = 8 if az < 0.05 else _NTAY  # Taylor terms: the first omitted one is below 1e-17
        p1 = _INVFACT[n + 1]
        p3 = _INVFACT[n + 3]
        for j in range(n - 1, -1, -1):
            p1 = p1 * z + _INVFACT[j + 1]
            p3 = p3 * z + _INVFACT[j + 3]
        return p1, p3
    e = math.expm1(z)
    return e / z, (e - z - 0.5 * z * z) / (z * z * z)


@_jit
def _phi_taylor(m11, m12, m21, m22, a1, a2, k, n):
    """``phi_k(M) a`` by the matrix Taylor series (Horner, ``n <= 16`` terms) for a 2x2 ``M`` of small spectrum."""
    x1 = _INVFACT[n + k] * a1
    x2 = _INVFACT[n + k] * a2
    for j in range(n - 1, -1, -1):
        x1, x2 = m11 * x1 + m12 * x2 + _INVFACT[j + k] * a1, m21 * x1 + m22 * x2 + _INVFACT[j + k] * a2
    return x1, x2


@_jit
def _exprb32_step(v, th, fv, ft, jv, jt, a21, a22, s0, c0, h, omega, p):
    """One step of the exponential Rosenbrock method ``exprb32`` (Hochbruck, Ostermann & Schweitzer 2009).

    .. math::

        U = y_n + h \\varphi_1(hJ) f(y_n), \\qquad
        y_{n+1} = U + 2h \\varphi_3(hJ) [f(U) - f(y_n) - J (U - y_n)],

    ``J = ((jv, jt), (a21, a22))`` the exact Jacobian at ``y_n``; order 3, and ``y_{n+1} - U`` (order 2) is the error
    estimate. The linear part -- the fast relaxation of ``v`` onto the slow branch, and so
    the transient a noise kick starts -- is integrated exactly, which takes away the
    stability limit of explicit steps on the slow branch C -> D: the step is set by the
    curvature of the branch alone. ``phi_k(hJ)`` of the 2x2 ``hJ`` by Sylvester's formula
    over its two real eigenvalues ``z_1, z_2``:
    ``phi(M) w = [phi(z_1)(M w - z_2 w) - phi(z_2)(M w - z_1 w)] / (z_1 - z_2)``, or by the
    Taylor series when the spectrum is small. Returns ``(v1, th1, ev, et, s1, c1, ok)``;
    ``ok = False`` for complex or close eigenvalues (not met on the slow branch).
    """
    m11 = h * jv
    m12 = h * jt
    m21 = h * a21
    m22 = h * a22
    sm = abs(m11) + abs(m22)
    taylor = sm < 1.0
    if taylor:
        # terms for a truncation error below 1e-13 relative: sm^n / (n + 1)!
        nt = 8 if sm < 0.1 else (11 if sm < 0.3 else _NTAY)
        x1, x2 = _phi_taylor(m11, m12, m21, m22, fv, ft, 1, nt)
    else:
        tr = m11 + m22
        disc = tr * tr - 4.0 * (m11 * m22 - m12 * m21)
        if disc <= 0.0:
            return v, th, 0.0, 0.0, s0, c0, False
        sd = math.sqrt(disc)
        z1 = 0.5 * (tr - sd) if tr < 0.0 else 0.5 * (tr + sd)
        z2 = (m11 * m22 - m12 * m21) / z1
        if abs(z1 - z2) < 0.5:
            return v, th, 0.0, 0.0, s0, c0, False
        p1a, p3a = _phi13_scalar(z1)
        p1b, p3b = _phi13_scalar(z2)
        inv = 1.0 / (z1 - z2)
        w1 = m11 * fv + m12 * ft
        w2 = m21 * fv + m22 * ft
        x1 = (p1a * (w1 - z2 * fv) - p1b * (w1 - z1 * fv)) * inv
        x2 = (p1a * (w2 - z2 * ft) - p1b * (w2 - z1 * ft)) * inv
    uv = v + h * x1
    ud = h * x2
    fuv, fut, _, _ = _drift_near(uv, ud, s0, c0, omega, p)
    dv = fuv - fv - (jv * (uv - v) + jt * ud)
    dt_ = fut - ft - (a21 * (uv - v) + a22 * ud)
    if taylor:
        y1, y2 = _phi_taylor(m11, m12, m21, m22, dv, dt_, 3, nt)
    else:
        w1 = m11 * dv + m12 * dt_
        w2 = m21 * dv + m22 * dt_
        y1 = (p3a * (w1 - z2 * dv) - p3b * (w1 - z1 * dv)) * inv
        y2 = (p3a * (w2 - z2 * dt_) - p3b * (w2 - z1 * dt_)) * inv
    ev = 2.0 * h * y1
    et = 2.0 * h * y2
    d1 = ud + et
    s1, c1 = _sincos_shift(s0, c0, d1)
    return uv + ev, th + d1, ev, et, s1, c1, True


# ---------------------------------------------------------------- noise on one Brownian path
@_jit
def _increment(state, sq, tc, tf, R, b):
    """The Brownian increment ``sqrt(D0) (W(b) - W(tc))`` on a path partly known already.

    ``R`` is the known, not yet used increment over ``[tc, tf]`` (none when ``tf <= tc``).
    For ``b < tf`` the increment is drawn from the Brownian bridge
    ``N(R (b - tc)/(tf - tc), D0 (b - tc)(tf - b)/(tf - tc))``, for ``b >= tf`` it is ``R``
    plus a fresh ``N(0, D0 (b - tf))``. Returns ``(X, tf, R)`` with the known rest over
    ``[b, tf]`` (``tf = b``, ``R = 0`` when nothing is left).
    """
    if b >= tf:
        X = R
        if b > tf:
            X += sq * math.sqrt(b - max(tf, tc)) * normal(state)
        return X, b, 0.0
    span = tf - tc
    a = b - tc
    X = R * (a / span) + sq * math.sqrt(a * (tf - b) / span) * normal(state)
    return X, tf, R - X


# ---------------------------------------------------------------- fast chain
@_jit
def fast_chain(p, omega, d0, Fc, state, rows, n_keep, n_burn, theta0, out, stop_req):
    """One chain of the fast path (``docs/theory/fast-path.md``).

    Runs from rest at ``theta0`` (``t = 0``) until ``n_keep`` avalanches have been
    written to ``rows`` after ``n_burn`` discarded ones, or a limit is met; fills ``out``.
    The episode record ``E`` is that of the resumable kernels (:mod:`drumflow._kernels`).

    ``stop_req[0] != 0`` (set by another thread: Ctrl-C) ends the chain at its next episode
    or within :data:`_POLL` slip steps, with ``STATUS_STOPPED``; the rows written so far are
    complete avalanches. ``out[O_NROWS]`` is kept up to date after every episode, so that
    another thread can show the progress.
    """
    thm = p.theta_m
    kf = p.k
    thr = Fc[F_THR]
    floor = Fc[F_FLOOR]
    maxslip = Fc[F_MAXSLIP]
    tmax = Fc[F_TMAX]
    h_min = Fc[F_HMIN]
    h_max = Fc[F_HMAX]
    rtol = Fc[F_RTOL]
    atol = Fc[F_ATOL]
    fast_w2 = Fc[F_FASTW] ** 2
    stab = Fc[F_STAB]
    eta = Fc[F_ETA]
    h_fall = Fc[F_HFALL]
    slow_w = Fc[F_SLOWW]
    fold_gap_w = Fc[F_FOLDGAP]
    h_fold = Fc[F_HFOLD]
    j_exp = Fc[F_JEXP]
    exp_w = Fc[F_EXPW]
    h_exp = Fc[F_HEXP]
    h_rise = Fc[F_HRISE]
    h_slow = Fc[F_HSLOW]
    sq = math.sqrt(d0)
    noisy = d0 > 0.0
    K7 = np.empty((7, 2))
    Q = np.empty((2, 4))
    E = np.zeros(K.NEP)
    E[K.E_PHASE] = K.PH_STICK
    E[K.E_T_LASTA] = np.nan
    E[K.E_BURN] = n_burn
    E[K.E_KNOWN] = 1.0
    _, _, _, k1, _, _, _, _ = slip_rhs(0.0, thm, omega, p)
    # the onset rule h <= (v / v_scale)^(2/3), v_scale = k1 sqrt(D0) / eta
    inv_vs = eta / (k1 * sq) if noisy else 0.0
    inv_jsq = eta / sq if noisy else 0.0
    t = 0.0
    th = theta0
    v = 0.0
    n_steps = 0
    n_draws = 0
    st_bc = 0
    st_cd = 0
    st_da = 0
    st_exp = 0
    n_rej = 0
    rej_bc = 0
    rej_cd = 0
    status = STATUS_TARGET
    while E[K.E_N_ROWS] < n_keep:
        if stop_req[0] != 0:
            status = STATUS_STOPPED
            break
        # ---- loading: exact first passage of theta_m (no step, no discretisation error)
        L = thm - th
        if L > 0.0:
            if noisy:
                tau = inverse_gaussian(state, L / omega, L * L / d0, normal(state))
            else:
                tau = L / omega
            n_draws += 1
            if t + tau > tmax:
                t = tmax
                status = STATUS_TSTOP
                break
            t += tau
            th = thm
        # ---- slip episode from (t, v = 0, th): B
        v = 0.0
        K.ep_begin(E, t, th, omega, True)
        fv, _, jv, jt, _, _, sn, cs = slip_rhs(v, th, omega, p)
        h_ctrl = h_min
        # noise bookkeeping: used up to tc; a known, unused increment R over [tc, tf]
        tc = t
        tf = t
        R = 0.0
        continuous = False
        while True:
            ph = E[K.E_PHASE]
            # ---- step size from the present state, before the step's noise is drawn (non-anticipating)
            use_exp = ph == K.PH_CD and jv < -j_exp
            hh = min(h_ctrl, h_max)
            if use_exp:
                hh = min(hh, h_exp)
            elif jv < 0.0:
                # the fast relaxation of v onto the slow branch: explicit stability
                if hh * -jv > stab:
                    hh = stab / -jv
            if noisy:
                x = v * inv_vs
                if hh * hh * hh > x * x:
                    # onset and micro-slips: the noise must not carry v through 0 unseen inside a step
                    hh = _fast_pow(x, 2.0 / 3.0) if x > 0.0 else 0.0
                if ph == K.PH_BC:
                    # the rise: the kick lumps a step's noise at its start; v's growth integrates it
                    hh = min(hh, h_rise)
                    if fv > 0.0:
                        # approaching C: dv/dt is rough through theta; resolve its zero
                        x = fv * inv_jsq
                        if hh * jt * jt > x * x:
                            hh = x * x / (jt * jt)
                elif ph == K.PH_CD:
                    vr = math.sqrt(kf * cs)
                    gap = v - vr
                    if not use_exp:
                        # towards the fold v relaxes slowly onto the branch: long kicks spread tau_D
                        hh = min(hh, h_slow)
                    if gap < fold_gap_w:
                        # near the fold the response of v to the noise decides D: short kicks
                        hh = min(hh, h_fold)
                    if gap > 0.0:
                        # approaching D: the fold v_r(theta) is rough through theta; resolve the crossing
                        x = eta * gap * vr
                        den = 0.5 * kf * sn * sq
                        if hh * den * den > x * x:
                            hh = x * x / (den * den)
                elif ph == K.PH_DA:
                    # the bottleneck after the fold: its passage time is sensitive to the noise
                    hh = min(hh, h_fall)
            hh = max(hh, h_min)
            if ph == K.PH_BC:
                st_bc += 1
            elif ph == K.PH_CD:
                st_cd += 1
            else:
                st_da += 1
            n_steps += 1
            tc0 = tc
            exp_step = False
            while True:
                # ---- Strang splitting: the noise over [tc, t + hh/2] as one kick at t, then the flow
                if noisy:
                    X, tf1, R1 = _increment(state, sq, tc0, tf, R, t + 0.5 * hh)
                else:
                    X, tf1, R1 = 0.0, tf, 0.0
                th_k = th + X
                fk, ftk, jvk, jtk, a21k, a22k, sk, ck = _slip_rhs_near(v, X, sn, cs, omega, p)
                if v == 0.0 and fk <= 0.0 and th_k < thm:
                    # at rest below theta_m the pile cannot move: the episode ends at t
                    stop = True
                    v1 = 0.0
                    th1 = th_k
                    norm2 = 0.0
                    break
                exp_step = False
                if use_exp:
                    v1, th1, ev, et, s1, c1, ok = _exprb32_step(
                        v, th_k, fk, ftk, jvk, jtk, a21k, a22k, sk, ck, hh, omega, p
                    )
                    # a step that crosses the fold (D) needs the dense output: it is redone below
                    exp_step = ok and v1 > math.sqrt(kf * c1)
                    # on the slow branch v is slaved to theta: its local error relaxes and does not accumulate
                    ev *= exp_w
                if not exp_step:
                    v1, th1, ev, et, s1, c1 = _dp_step(v, th_k, fk, ftk, sk, ck, hh, omega, p, K7)
                    if ph == K.PH_CD:
                        ev *= slow_w
                sc_v = atol + rtol * max(abs(v), abs(v1))
                sc_t = atol + rtol * max(abs(th_k), abs(th1))
                # the squared error norm (no square root): accept when <= 1
                ev *= sc_t
                et *= sc_v
                norm2 = (0.5 * (ev * ev + et * et)) / ((sc_v * sc_t) * (sc_v * sc_t))
                if ph != K.PH_CD:
                    norm2 *= fast_w2  # B -> C and D -> A: looser tolerances
                stop = v1 < 0.0
                if norm2 <= 1.0 or hh <= h_min:
                    break
                # rejected: the kick becomes known noise, and a shorter step is retried on the same path
                n_rej += 1
                if ph == K.PH_BC:
                    rej_bc += 1
                elif ph == K.PH_CD:
                    rej_cd += 1
                R = X + R1
                tf = tf1
                hh = max(h_min, hh * _step_factor(norm2, -1.0 / 3.0 if exp_step else DP.ERROR_EXPONENT))
            tc = t + 0.5 * hh
            tf = tf1
            R = R1
            # the error estimate is of order 3 for the exponential step, of order 5 for Dormand-Prince
            pw = -1.0 / 3.0 if exp_step else DP.ERROR_EXPONENT
            h_ctrl = hh * _step_factor(norm2, pw)
            if exp_step:
                st_exp += 1
            # ---- events at the kick: an event function that changes sign across it has its root at t
            if ph == K.PH_BC and fv > 0.0 and fk <= 0.0 and v > 0.0:
                K.ep_peak(E, t, v, thr)
            if E[K.E_PHASE] == K.PH_CD and v > 0.0 and v * v > kf * cs and v * v <= kf * ck:
                K.ep_fold(E, t)
            fv = fk
            s_end = 1.0
            have_q = False
            if stop and v > 0.0:
                K.dense_coeffs(K7, Q)
                have_q = True
                s_end = K.dense_root(0, Q, v, th_k, hh, 0.0, 1.0, v, v1, p)
                _, th1 = K.dense(Q, v, th_k, hh, s_end)
            elif stop:
                s_end = 0.0
                th1 = th_k
            if s_end > 0.0 and not exp_step:
                # ---- events inside the step, on the dense output (as in the deterministic kernel);
                # at the step's ends the dense output is the step itself, so Q is built only for a root
                if have_q:
                    ve, the = K.dense(Q, v, th_k, hh, s_end)
                    f_end = accel(ve, math.sin(the), math.cos(the), p)
                    g_end = fold_gap(ve, math.cos(the), p)
                else:
                    f_end = K7[6, 0]
                    g_end = 0.0
                ph_now = E[K.E_PHASE]
                # only a peak (dv/dt from > 0 to <= 0 before C) or the fold (after C) can lie inside
                if ph_now == K.PH_CD or (ph_now == K.PH_BC and fv > 0.0 and f_end <= 0.0):
                    if not have_q:
                        g_end = v1 - math.sqrt(kf * c1)
                    K.dense_events(
                        E, Q, K7, have_q, t, v, th_k, hh, s_end, fv, f_end, v - math.sqrt(kf * ck), g_end, thr, p
                    )
            if stop:
                # ---- A: the stop
                t_a = t + s_end * hh
                th_a = th1
                if noisy:
                    if t_a > tc:
                        # the kick carried the noise up to t + hh/2: add what the slip lasted beyond
                        X2, _, _ = _increment(state, sq, tc, tf, R, t_a)
                        th_a += X2
                    elif t_a < tc:
                        # the kick carried noise beyond the stop: keep only its part up to t_a (bridge)
                        z = normal(state)
                        span = tc - tc0
                        a = t_a - tc0
                        th_a += -X + X * (a / span) + sq * math.sqrt(a * (tc - t_a) / span) * z
                K.ep_stop(E, t_a, th_a, rows, floor)
                # loading restarts from the stop with a fresh Brownian motion (strong Markov property)
                t = t_a
                th = th_a
                v = 0.0
                break
            t = t + hh
            E[K.E_V_PEAK] = max(E[K.E_V_PEAK], v1)
            v = v1
            th = th1
            sn = s1
            cs = c1
            # the drift before the kick is used only before C (rules, the kick's C check)
            fv = 0.0 if exp_step else K7[6, 0]
            # the step-size rules use the Jacobian at the start of this step: no extra evaluation
            jv = jvk
            jt = jtk
            if t - E[K.E_T_B] > maxslip:
                continuous = True
                break
            if t >= tmax:
                break
            if (n_steps & (_POLL - 1)) == 0 and stop_req[0] != 0:
                break
        out[O_NROWS] = E[K.E_N_ROWS]
        if continuous:
            status = STATUS_CONTINUOUS
            break
        if t >= tmax and v > 0.0:
            status = STATUS_TSTOP
            break
        if v > 0.0:  # a stop request inside a slip: the avalanche in progress is not written
            status = STATUS_STOPPED
            break
    out[O_STATUS] = status
    out[O_T] = t
    out[O_V] = v
    out[O_TH] = th
    out[O_NMICRO] = E[K.E_N_MICRO]
    out[O_NSTEPS] = n_steps
    out[O_NDRAWS] = n_draws
    out[O_NROWS] = E[K.E_N_ROWS]
    out[O_NAV] = E[K.E_N_AV]
    out[O_STEPS_BC] = st_bc
    out[O_STEPS_CD] = st_cd
    out[O_STEPS_DA] = st_da
    out[O_NREJ] = n_rej
    out[O_REJ_BC] = rej_bc
    out[O_REJ_CD] = rej_cd
    out[O_STEPS_EXP] = st_exp


@_pjit
def run_fast(p, omega, d0, Fc, states, rows, offsets, n_burn, theta0, outs, stop_req):
    """All chains in parallel; chain ``i`` writes rows ``offsets[i]:offsets[i+1]``.

    ``n_burn[i]`` avalanches are discarded at the start of chain ``i``; ``stop_req`` as
    :func:`fast_chain` (one int64, shared by all chains).
    """
    n = states.shape[0]
    for i in nb.prange(n):
        st = states[i].copy()  # the chain's own stream; a private copy keeps it in one thread's cache
        a = offsets[i]
        b = offsets[i + 1]
        fast_chain(p, omega, d0, Fc, st, rows[a:b], b - a, n_burn[i], theta0, outs[i], stop_req)
