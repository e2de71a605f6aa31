"""Compiled kernels of the fast path for noisy avalanche statistics at constant drive.

Many independent trajectories ("chains") run in parallel (``numba.prange``), each with
its own random stream, so the results depend on the seed and the number of chains but
never on the number of threads or on which thread runs which chain.

Exact loading
-------------
While the pile sticks (``v = 0``) the angle obeys ``d theta = omega dt + sqrt(D0) dW``
exactly (the ``rho v tan theta`` term vanishes with ``v``): a Brownian motion with constant
drift ``omega > 0`` and variance ``D0`` per unit time. Started at ``theta_A = theta_m - L``
(``L > 0``), it first reaches ``theta_m`` at the first time ``tau`` with
``omega tau + sqrt(D0) W(tau) = L``, whose density is (Schrodinger 1915; Karlin & Taylor,
*A First Course in Stochastic Processes*, ch. 7)

.. math::

    p(\\tau) = \\frac{L}{\\sqrt{2\\pi D_0 \\tau^3}}
              \\exp\\left(-\\frac{(L - \\omega\\tau)^2}{2 D_0 \\tau}\\right),

the inverse Gaussian ``IG(mu, lam)`` with mean ``mu = L / omega`` and shape
``lam = L^2 / D0``. It is sampled exactly by the transformation method of Michael,
Schucany & Haas (1976): with ``y = z^2``, ``z ~ N(0, 1)``,

.. math::

    x = \\frac{\\mu}{1 + r + \\sqrt{r (r + 2)}}, \\qquad r = \\frac{\\mu y}{2 \\lambda},

is the smaller root of ``lam (x - mu)^2 / (mu^2 x) = y`` written without cancellation, and
``tau = x`` with probability ``mu / (mu + x)``, else ``tau = mu^2 / x``. Why it is exact:
``lam (tau - mu)^2 / (mu^2 tau)`` of an ``IG(mu, lam)`` variable is chi-squared with one
degree of freedom, and the two roots are chosen with their exact conditional
probabilities. At ``tau`` the angle is ``theta_m`` exactly and the stick-slip rule starts
a slip episode there (B). So the whole phase A -> B, about half of every avalanche, costs
one normal and one uniform variate however long it lasts, with no discretisation error
at all: a fixed-step scheme also misses the crossings of ``theta_m`` that happen inside
a step, the first-passage law does not.

When a slip episode dies out (a micro-slip: ``v`` back to 0 with a peak below the
threshold), the pile sticks again just below ``theta_m``; by the strong Markov property
the loading restarts there as a fresh Brownian motion, and a new first passage is drawn
(``L`` is then tiny and so is the draw). ``tau_A`` runs from the previous avalanche's stop
to the onset of the slip that becomes the avalanche, micro-slips included, as in the
fixed-step kernel.

Slip
----
The slip B -> A is integrated by Strang splitting of the noise-free flow ``phi_h`` and the
noise, which for additive noise on ``theta`` is an exact Gaussian kick:

.. math::

    y_{n+1} = \\phi_{h_n}\\big(y_n + (0, \\sqrt{D_0}\\,[W(t_n + h_n/2) - W(t_n - h_{n-1}/2)])\\big),

one kick per step, carrying the noise from the middle of the previous step to the middle
of this one (weak order 2; the splitting error is ``O(h^2 D0)``). ``phi_h`` is one
Dormand-Prince 5(4) step with embedded error estimate and quartic dense output (the step
of :func:`drumflow._kernels.run_det`) or, on the slow branch C -> D away from the fold,
one exponential Rosenbrock step ``exprb32`` (:func:`_exprb32_step`), exact on the fast
relaxation of ``v`` and so free of the explicit stability limit there. A step whose error
estimate is too large is retried shorter on the same Brownian path: the kick already drawn
becomes a known increment and the shorter kick is drawn from the Brownian bridge over it
(:func:`_increment`), so every kick is an increment of one Brownian path.

The step size is chosen before the step's noise is drawn, from the present state and the
previous step only (non-anticipating): the smallest of the controller's step, ``h_max``,
the stability limit ``stability / |d f_v/d v|`` of explicit steps, and rules that keep the
steps short where the noise decides an event. Inside a step the noise is felt only through
the kick at its start, so an event function must not be able to cross zero and back
unseen:

* onset and micro-slips, ``v`` near 0: ``h <= (eta v / (k_1 sqrt(D0)))^(2/3)``, since the
  noise moves ``v`` by about ``k_1 sqrt(D0) h^(3/2)`` in a step (``k_1 = d f_v/d theta``
  at ``(theta_m, 0)``), never below ``h_min``;
* approaching the peak C (``dv/dt > 0``): ``h <= (eta (dv/dt) / (|d f_v/d theta| sqrt(D0)))^2``;
* approaching the fold D (``g = v - v_r(theta) > 0``): ``h <= (eta g / (|v_r'(theta)| sqrt(D0)))^2``,
  and ``h <= h_fold`` where ``g < fold_gap``;
* from D to A (the bottleneck after the fold): ``h <= h_fall``.

C, D and A are located on the dense output inside a Dormand-Prince step (as in the
deterministic kernel), or at a kick when the kick changes the sign of the event function.
At the stop A the noise of the part of the last step that was still slip is completed
(or, if the kick carried noise beyond A, cut back by a Brownian bridge), so that
``theta_A`` has received exactly the noise of the time up to A.

Cost at ``omega = 3e-4``, ``D0 = 1e-8``: about 105 steps per avalanche (35 in B -> C, 56 in
C -> D of which 40 exponential, 13 in D -> A) plus 16 retried and 1.5 loading draws,
against about 17 500 steps of the fixed-step scheme at ``dt = 0.05``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import _kernels as K

# numpy error model: a division by zero gives inf (guarded where it matters), no Python exception check per division
_jit = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy")
_pjit = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy", parallel=True)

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
) = range(19)
NFCTRL = 19
_GROW = 5.0  # largest growth of the step from one step to the next
_SAFETY = 0.9  # safety factor of the step-size controller

# ---------------------------------------------------------------- per-chain outputs
O_STATUS, O_T, O_V, O_TH, O_NMICRO, O_NSTEPS, O_NDRAWS, O_NROWS, O_NAV = range(9)
O_STEPS_BC, O_STEPS_CD, O_STEPS_DA, O_NREJ, O_REJ_BC, O_REJ_CD, O_STEPS_EXP = range(9, 16)  # cost diagnostics
NOUT = 16
STATUS_TARGET, STATUS_TSTOP, STATUS_CONTINUOUS = 0, 1, 2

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


@_jit
def normal_pair(s):
    """Two independent standard normal variates (Box-Muller)."""
    u1 = uniform(s)
    u2 = uniform(s)
    r = math.sqrt(-2.0 * math.log(u1))
    a = 2.0 * math.pi * u2
    return r * math.cos(a), r * math.sin(a)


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
        z, _ = normal_pair(state)
        out[i] = inverse_gaussian(state, mu, lam, z)
    return out


# ---------------------------------------------------------------- model pieces
_I6, _I12, _I20, _I30, _I42, _I56 = 1 / 6, 1 / 12, 1 / 20, 1 / 30, 1 / 42, 1 / 56


@_jit
def _sincos_shift(s0, c0, d):
    """``sin`` and ``cos`` of ``theta0 + d`` from those of ``theta0`` (see :func:`_drift_near`)."""
    if abs(d) < 0.02:
        d2 = d * d
        sd = d * (1.0 - d2 * _I6 * (1.0 - d2 * _I20 * (1.0 - d2 * _I42)))
        cd = 1.0 - d2 * 0.5 * (1.0 - d2 * _I12 * (1.0 - d2 * _I30 * (1.0 - d2 * _I56)))
        return s0 * cd + c0 * sd, c0 * cd - s0 * sd
    th = math.atan2(s0, c0) + d
    return math.sin(th), math.cos(th)


@_jit
def slip_rhs(v, th, omega, P):
    """Drift in slip and the two derivatives the step control needs.

    Returns ``f_v = sin(theta) - F(theta, v)``, ``f_theta = -rho v tan(theta) + omega``,
    ``d f_v / d v = -2 beta v + 2 alpha alpha1 v / q^2`` and
    ``d f_v / d theta = cos(theta) + alpha sin(theta) cos(theta) (cos(theta) + 2 alpha1 v^2) / (cos(theta) + alpha1 v^2)^2``,
    with ``q = 1 + alpha1 v^2 / cos(theta)``, then ``sin(theta)`` and ``cos(theta)``.
    """
    c = math.cos(th)
    s = math.sin(th)
    v2 = v * v
    den = c + P[1] * v2
    r = 1.0 / (c * den)
    cr = c * r  # 1 / den
    fv = s - P[2] * v2 - P[0] * c * c * c * r
    ft = -P[3] * v * s * den * r + omega
    jv = -2.0 * P[2] * v + 2.0 * P[0] * P[1] * v * c * c * cr * cr
    jt = c + P[0] * s * c * (c + 2.0 * P[1] * v2) * cr * cr
    return fv, ft, jv, jt, s, c


@_jit
def _slip_rhs_near(v, d, s0, c0, omega, P):
    """:func:`slip_rhs` at ``theta0 + d`` from ``sin(theta0), cos(theta0)`` (a kick is tiny)."""
    s, c = _sincos_shift(s0, c0, d)
    v2 = v * v
    den = c + P[1] * v2
    r = 1.0 / (c * den)
    cr = c * r
    fv = s - P[2] * v2 - P[0] * c * c * c * r
    ft = -P[3] * v * s * den * r + omega
    jv = -2.0 * P[2] * v + 2.0 * P[0] * P[1] * v * c * c * cr * cr
    jt = c + P[0] * s * c * (c + 2.0 * P[1] * v2) * cr * cr
    return fv, ft, jv, jt, s, c


@_jit
def _drift_near(v, d, s0, c0, omega, P):
    """``(f_v, f_theta)`` in slip at ``theta0 + d``, given ``s0 = sin(theta0)``, ``c0 = cos(theta0)``.

    Inside a step ``|d|`` is tiny (``theta`` drifts by ``O(h rho)``): ``sin`` and ``cos`` of
    ``theta0 + d`` come from the addition formulas with the Taylor series of ``sin d`` and
    ``cos d`` (exact to rounding for ``|d| < 0.02``: the first omitted term is below
    ``1e-20``), which is several times cheaper than two calls of the library functions
    along the chain of dependent stages; larger ``|d|`` calls them. One division:
    ``alpha c / q = alpha c^3 r`` and ``tan = s (c + alpha1 v^2) r`` with ``r = 1/(c (c + alpha1 v^2))``.
    """
    if abs(d) < 0.02:
        d2 = d * d
        # multiplications by reciprocals: a division by a constant is not turned into one
        sd = d * (1.0 - d2 * _I6 * (1.0 - d2 * _I20 * (1.0 - d2 * _I42)))
        cd = 1.0 - d2 * 0.5 * (1.0 - d2 * _I12 * (1.0 - d2 * _I30 * (1.0 - d2 * _I56)))
        s = s0 * cd + c0 * sd
        c = c0 * cd - s0 * sd
    else:
        th = math.atan2(s0, c0) + d
        s = math.sin(th)
        c = math.cos(th)
    v2 = v * v
    den = c + P[1] * v2
    r = 1.0 / (c * den)
    return s - P[2] * v2 - P[0] * c * c * c * r, -P[3] * v * s * den * r + omega, s, c


# ---------------------------------------------------------------- Dormand-Prince 5(4), unrolled
# the tableau of drumflow._kernels (scipy's RK45)
_A21 = 1 / 5
_A31, _A32 = 3 / 40, 9 / 40
_A41, _A42, _A43 = 44 / 45, -56 / 15, 32 / 9
_A51, _A52, _A53, _A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
_A61, _A62, _A63, _A64, _A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
_B1, _B3, _B4, _B5, _B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
_E1, _E3, _E4, _E5, _E6, _E7 = -71 / 57600, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40


@_jit
def _dp_step(v, th, fv, ft, s0, c0, h, omega, P, K7):
    """One Dormand-Prince 5(4) step of the noise-free slip dynamics from ``(v, th)``.

    ``(fv, ft)`` is the drift at the start, ``s0, c0`` the sine and cosine of ``th``. Fills
    the stages ``K7`` (for the dense output, built by :func:`_dense_coeffs` only when an
    event needs it) and returns ``(v1, th1, ev, et, s1, c1)``: the 5th-order solution, the
    embedded error estimate, and the sine and cosine of ``th1``.
    """
    k1v, k1t = fv, ft
    k2v, k2t, _, _ = _drift_near(v + h * (_A21 * k1v), h * (_A21 * k1t), s0, c0, omega, P)
    k3v, k3t, _, _ = _drift_near(v + h * (_A31 * k1v + _A32 * k2v), h * (_A31 * k1t + _A32 * k2t), s0, c0, omega, P)
    k4v, k4t, _, _ = _drift_near(
        v + h * (_A41 * k1v + _A42 * k2v + _A43 * k3v), h * (_A41 * k1t + _A42 * k2t + _A43 * k3t), s0, c0, omega, P
    )
    k5v, k5t, _, _ = _drift_near(
        v + h * (_A51 * k1v + _A52 * k2v + _A53 * k3v + _A54 * k4v),
        h * (_A51 * k1t + _A52 * k2t + _A53 * k3t + _A54 * k4t),
        s0,
        c0,
        omega,
        P,
    )
    k6v, k6t, _, _ = _drift_near(
        v + h * (_A61 * k1v + _A62 * k2v + _A63 * k3v + _A64 * k4v + _A65 * k5v),
        h * (_A61 * k1t + _A62 * k2t + _A63 * k3t + _A64 * k4t + _A65 * k5t),
        s0,
        c0,
        omega,
        P,
    )
    v1 = v + h * (_B1 * k1v + _B3 * k3v + _B4 * k4v + _B5 * k5v + _B6 * k6v)
    d1 = h * (_B1 * k1t + _B3 * k3t + _B4 * k4t + _B5 * k5t + _B6 * k6t)
    th1 = th + d1
    k7v, k7t, s1, c1 = _drift_near(v1, d1, s0, c0, omega, P)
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


@_jit
def _dense_coeffs(K7, Q):
    """Coefficients ``Q`` of the quartic dense output of the last step (only where an event needs them)."""
    for d in range(2):
        for j in range(4):
            acc = 0.0
            for i in range(7):
                acc += K7[i, d] * K._P[i, j]
            Q[d, j] = acc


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
def _phi_taylor(m11, m12, m21, m22, a1, a2, k):
    """``phi_k(M) a`` by the matrix Taylor series (Horner, 16 terms) for a 2x2 ``M`` of small spectrum."""
    x1 = _INVFACT[_NTAY + k] * a1
    x2 = _INVFACT[_NTAY + k] * a2
    for j in range(_NTAY - 1, -1, -1):
        x1, x2 = m11 * x1 + m12 * x2 + _INVFACT[j + k] * a1, m21 * x1 + m22 * x2 + _INVFACT[j + k] * a2
    return x1, x2


@_jit
def _exprb32_step(v, th, fv, ft, jv, jt, s0, c0, h, omega, P):
    """One step of the exponential Rosenbrock method ``exprb32`` (Hochbruck, Ostermann & Schweitzer 2009).

    .. math::

        U = y_n + h \\varphi_1(hJ) f(y_n), \\qquad
        y_{n+1} = U + 2h \\varphi_3(hJ) [f(U) - f(y_n) - J (U - y_n)],

    ``J`` the exact Jacobian at ``y_n``; order 3, and ``y_{n+1} - U`` (order 2) is the error
    estimate. The linear part -- the fast relaxation of ``v`` onto the slow branch, and so
    the transient a noise kick starts -- is integrated exactly, which takes away the
    stability limit of explicit steps on the slow branch C -> D: the step is set by the
    curvature of the branch alone. ``phi_k(hJ)`` of the 2x2 ``hJ`` by Sylvester's formula
    over its two real eigenvalues ``z_1, z_2``:
    ``phi(M) w = [phi(z_1)(M w - z_2 w) - phi(z_2)(M w - z_1 w)] / (z_1 - z_2)``, or by the
    Taylor series when the spectrum is small. Returns ``(v1, th1, ev, et, s1, c1, ok)``;
    ``ok = False`` for complex or close eigenvalues (not met on the slow branch).
    """
    a21 = -P[3] * s0 / c0  # d f_theta / d v = -rho tan(theta)
    a22 = -P[3] * v / (c0 * c0)  # d f_theta / d theta
    m11 = h * jv
    m12 = h * jt
    m21 = h * a21
    m22 = h * a22
    taylor = abs(m11) + abs(m22) < 1.0
    if taylor:
        x1, x2 = _phi_taylor(m11, m12, m21, m22, fv, ft, 1)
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
    fuv, fut, _, _ = _drift_near(uv, ud, s0, c0, omega, P)
    dv = fuv - fv - (jv * (uv - v) + jt * ud)
    dt_ = fut - ft - (a21 * (uv - v) + a22 * ud)
    if taylor:
        y1, y2 = _phi_taylor(m11, m12, m21, m22, dv, dt_, 3)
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
def _draw(state, spare, have_spare):
    """A standard normal, using the cached second Box-Muller variate when there is one."""
    if have_spare:
        return spare, 0.0, False
    z, z2 = normal_pair(state)
    return z, z2, True


@_jit
def _increment(state, sq, tc, tf, R, b, spare, have_spare):
    """The Brownian increment ``sqrt(D0) (W(b) - W(tc))`` on a path partly known already.

    ``R`` is the known, not yet used increment over ``[tc, tf]`` (none when ``tf <= tc``).
    For ``b < tf`` the increment is drawn from the Brownian bridge
    ``N(R (b - tc)/(tf - tc), D0 (b - tc)(tf - b)/(tf - tc))``, for ``b >= tf`` it is ``R``
    plus a fresh ``N(0, D0 (b - tf))``. Returns ``(X, tf, R)`` with the known rest over
    ``[b, tf]`` (``tf = b``, ``R = 0`` when nothing is left) and the spare normal.
    """
    if b >= tf:
        X = R
        if b > tf:
            z, spare, have_spare = _draw(state, spare, have_spare)
            X += sq * math.sqrt(b - max(tf, tc)) * z
        return X, b, 0.0, spare, have_spare
    span = tf - tc
    a = b - tc
    z, spare, have_spare = _draw(state, spare, have_spare)
    X = R * (a / span) + sq * math.sqrt(a * (tf - b) / span) * z
    return X, tf, R - X, spare, have_spare


# ---------------------------------------------------------------- avalanche rows
@_jit
def _write_row(rows, i, t_b, t_lasta, t_c, t_d, t_a, ph, th_b, th_a, v_peak, omega):
    rows[i, 0] = t_b
    rows[i, 1] = t_b - t_lasta  # NaN for a chain's first avalanche (no previous stop)
    rows[i, 2] = t_c - t_b
    if ph == K.PH_DA:
        rows[i, 3] = t_d - t_c
        rows[i, 4] = t_a - t_d
    else:  # stopped without crossing the fold: no D, as in the fixed-step kernel
        rows[i, 3] = np.nan
        rows[i, 4] = np.nan
    rows[i, 5] = th_b
    rows[i, 6] = th_a
    rows[i, 7] = v_peak
    rows[i, 8] = omega


# ---------------------------------------------------------------- fast chain
@_jit
def fast_chain(P, omega, d0, Fc, state, rows, n_keep, n_burn, theta0, out):
    """One chain of the fast path (see the module docstring for the scheme).

    Runs from rest at ``theta0`` (``t = 0``) until ``n_keep`` avalanches have been
    written to ``rows`` after ``n_burn`` discarded ones, or a limit is met; fills ``out``.
    """
    thm = P[4]
    kf = P[5]
    thr = Fc[F_THR]
    floor = Fc[F_FLOOR]
    maxslip = Fc[F_MAXSLIP]
    tmax = Fc[F_TMAX]
    h_min = Fc[F_HMIN]
    h_max = Fc[F_HMAX]
    rtol = Fc[F_RTOL]
    atol = Fc[F_ATOL]
    fast_w = Fc[F_FASTW]
    stab = Fc[F_STAB]
    eta = Fc[F_ETA]
    h_fall = Fc[F_HFALL]
    slow_w = Fc[F_SLOWW]
    fold_gap = Fc[F_FOLDGAP]
    h_fold = Fc[F_HFOLD]
    j_exp = Fc[F_JEXP]
    exp_w = Fc[F_EXPW]
    h_exp = Fc[F_HEXP]
    sq = math.sqrt(d0)
    noisy = d0 > 0.0
    K7 = np.empty((7, 2))
    Q = np.empty((2, 4))
    _, _, _, k1, _, _ = slip_rhs(0.0, thm, omega, P)
    # above this velocity the onset rule (eta v / (k1 sqrt D0))^(2/3) exceeds h_max: skip its power there
    v_noise = h_max**1.5 * k1 * sq / eta if noisy else 0.0
    t = 0.0
    th = theta0
    v = 0.0
    t_lasta = np.nan
    n_rows = 0
    n_av = 0
    n_micro = 0
    n_steps = 0
    n_draws = 0
    st_bc = 0
    st_cd = 0
    st_da = 0
    st_exp = 0
    n_rej = 0
    rej_bc = 0
    rej_cd = 0
    have_spare = False
    spare = 0.0
    status = STATUS_TARGET
    while n_rows < n_keep:
        # ---- loading: exact first passage of theta_m (no step, no discretisation error)
        L = thm - th
        if L > 0.0:
            if noisy:
                z, spare, have_spare = _draw(state, spare, have_spare)
                tau = inverse_gaussian(state, L / omega, L * L / d0, z)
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
        t_b = t
        th_b = th
        v = 0.0
        v_peak = 0.0
        ph = K.PH_BC
        t_c = np.nan
        t_d = np.nan
        fv, _, jv, jt, sn, cs = slip_rhs(v, th, omega, P)
        h_ctrl = h_min
        # noise bookkeeping: used up to tc; a known, unused increment R over [tc, tf]
        tc = t
        tf = t
        R = 0.0
        continuous = False
        while True:
            # ---- step size from the present state, before the step's noise is drawn (non-anticipating)
            use_exp = ph == K.PH_CD and jv < -j_exp
            hh = min(h_ctrl, h_max)
            if use_exp:
                hh = min(hh, h_exp)
            elif jv < 0.0:
                # the fast relaxation of v onto the slow branch: explicit stability
                hh = min(hh, stab / -jv)
            if noisy:
                if v < v_noise:
                    # onset and micro-slips: the noise must not carry v through 0 unseen inside a step
                    hh = min(hh, (eta * v / (k1 * sq)) ** (2.0 / 3.0))
                if ph == K.PH_BC and fv > 0.0:
                    # approaching C: dv/dt is rough through theta; resolve its zero
                    hh = min(hh, (eta * fv / (abs(jt) * sq)) ** 2)
                elif ph == K.PH_CD:
                    vr = math.sqrt(kf * cs)
                    gap = v - vr
                    if gap < fold_gap:
                        # near the fold the response of v to the noise decides D: short kicks
                        hh = min(hh, h_fold)
                    if gap > 0.0:
                        # approaching D: the fold v_r(theta) is rough through theta; resolve the crossing
                        hh = min(hh, (eta * gap * vr / (0.5 * kf * sn * sq)) ** 2)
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
                    X, tf1, R1, spare, have_spare = _increment(state, sq, tc0, tf, R, t + 0.5 * hh, spare, have_spare)
                else:
                    X, tf1, R1 = 0.0, tf, 0.0
                th_k = th + X
                fk, ftk, jvk, jtk, sk, ck = _slip_rhs_near(v, X, sn, cs, omega, P)
                if v == 0.0 and fk <= 0.0 and th_k < thm:
                    # at rest below theta_m the pile cannot move: the episode ends at t
                    stop = True
                    v1 = 0.0
                    th1 = th_k
                    norm = 0.0
                    break
                exp_step = False
                if use_exp:
                    v1, th1, ev, et, s1, c1, ok = _exprb32_step(v, th_k, fk, ftk, jvk, jtk, sk, ck, hh, omega, P)
                    # a step that crosses the fold (D) needs the dense output: it is redone below
                    exp_step = ok and v1 > math.sqrt(kf * c1)
                    # on the slow branch v is slaved to theta: its local error relaxes and does not accumulate
                    ev *= exp_w
                if not exp_step:
                    v1, th1, ev, et, s1, c1 = _dp_step(v, th_k, fk, ftk, sk, ck, hh, omega, P, K7)
                    if ph == K.PH_CD:
                        ev *= slow_w
                sc_v = atol + rtol * max(abs(v), abs(v1))
                sc_t = atol + rtol * max(abs(th_k), abs(th1))
                norm = math.sqrt(0.5 * ((ev / sc_v) ** 2 + (et / sc_t) ** 2))
                if ph != K.PH_CD:
                    norm *= fast_w  # B -> C and D -> A: looser tolerances
                stop = v1 < 0.0
                if norm <= 1.0 or hh <= h_min:
                    break
                # rejected: the kick becomes known noise, and a shorter step is retried on the same path
                n_rej += 1
                if ph == K.PH_BC:
                    rej_bc += 1
                elif ph == K.PH_CD:
                    rej_cd += 1
                R = X + R1
                tf = tf1
                hh = max(h_min, hh * max(0.2, _SAFETY * norm ** (-1.0 / 3.0 if exp_step else -0.2)))
            tc = t + 0.5 * hh
            tf = tf1
            R = R1
            # the error estimate is of order 3 for the exponential step, of order 5 for Dormand-Prince
            pw = -1.0 / 3.0 if exp_step else -0.2
            h_ctrl = hh * (_GROW if norm == 0.0 else min(_GROW, _SAFETY * norm**pw))
            if exp_step:
                st_exp += 1
            # ---- events at the kick: an event function that changes sign across it has its root at t
            if ph == K.PH_BC and fv > 0.0 and fk <= 0.0 and v > 0.0:
                v_peak = max(v_peak, v)
                if v >= thr:
                    t_c = t
                    ph = K.PH_CD
            if ph == K.PH_CD and v > math.sqrt(kf * cs) and v <= math.sqrt(kf * ck):
                t_d = t
                ph = K.PH_DA
            fv = fk
            s_end = 1.0
            have_q = False
            if stop and v > 0.0:
                _dense_coeffs(K7, Q)
                have_q = True
                s_end = K.dense_root(0, Q, v, th_k, hh, 0.0, 1.0, v, v1, P)
                _, th1 = K.dense(Q, v, th_k, hh, s_end)
            elif stop:
                s_end = 0.0
                th1 = th_k
            if s_end > 0.0 and not exp_step:
                # ---- events inside the step, on the dense output (as in the deterministic kernel);
                # at the step's ends the dense output is the step itself, so Q is built only for a root
                s0 = 0.0
                if ph == K.PH_BC and fv > 0.0:
                    if have_q:
                        ve, the = K.dense(Q, v, th_k, hh, s_end)
                        ge = K.accel(ve, the, P)
                    else:
                        ge = K7[6, 0]
                    if ge <= 0.0:
                        if not have_q:
                            _dense_coeffs(K7, Q)
                            have_q = True
                        s_c = K.dense_root(2, Q, v, th_k, hh, 0.0, s_end, fv, ge, P)
                        vc, _ = K.dense(Q, v, th_k, hh, s_c)
                        v_peak = max(v_peak, vc)
                        if vc >= thr:
                            t_c = t + s_c * hh
                            ph = K.PH_CD
                            s0 = s_c
                if ph == K.PH_CD:
                    # fold gaps at the ends of the part of the step after C
                    if s0 > 0.0:
                        v0_, t0_ = K.dense(Q, v, th_k, hh, s0)
                        g0 = K.fold_gap(v0_, t0_, P)
                    else:
                        g0 = v - math.sqrt(kf * ck)
                    if have_q:
                        ve, the = K.dense(Q, v, th_k, hh, s_end)
                        ge = K.fold_gap(ve, the, P)
                    else:
                        ge = v1 - math.sqrt(kf * c1)
                    if g0 > 0.0 and ge <= 0.0:
                        if not have_q:
                            _dense_coeffs(K7, Q)
                            have_q = True
                        s_d = K.dense_root(3, Q, v, th_k, hh, s0, s_end, g0, ge, P)
                        t_d = t + s_d * hh
                        ph = K.PH_DA
            if stop:
                # ---- A: the stop
                t_a = t + s_end * hh
                th_a = th1
                if noisy:
                    if t_a > tc:
                        # the kick carried the noise up to t + hh/2: add what the slip lasted beyond
                        X2, _, _, spare, have_spare = _increment(state, sq, tc, tf, R, t_a, spare, have_spare)
                        th_a += X2
                    elif t_a < tc:
                        # the kick carried noise beyond the stop: keep only its part up to t_a (bridge)
                        z, spare, have_spare = _draw(state, spare, have_spare)
                        span = tc - tc0
                        a = t_a - tc0
                        th_a += -X + X * (a / span) + sq * math.sqrt(a * (tc - t_a) / span) * z
                if ph >= K.PH_CD:
                    if n_av >= n_burn:
                        _write_row(rows, n_rows, t_b, t_lasta, t_c, t_d, t_a, ph, th_b, th_a, v_peak, omega)
                        n_rows += 1
                    elif n_av == n_burn - 1:
                        n_micro = 0  # micro-slips are counted for the kept avalanches only
                    n_av += 1
                    t_lasta = t_a
                elif v_peak >= floor:
                    n_micro += 1
                # loading restarts from the stop with a fresh Brownian motion (strong Markov property)
                t = t_a
                th = th_a
                v = 0.0
                break
            t = t + hh
            v_peak = max(v_peak, v1)
            v = v1
            th = th1
            sn = s1
            cs = c1
            # the drift before the kick is used only before C (rules, the kick's C check)
            fv = 0.0 if exp_step else K7[6, 0]
            # the step-size rules use the Jacobian at the start of this step: no extra evaluation
            jv = jvk
            jt = jtk
            if t - t_b > maxslip:
                continuous = True
                break
            if t >= tmax:
                break
        if continuous:
            status = STATUS_CONTINUOUS
            break
        if t >= tmax and v > 0.0:
            status = STATUS_TSTOP
            break
    out[O_STATUS] = status
    out[O_T] = t
    out[O_V] = v
    out[O_TH] = th
    out[O_NMICRO] = n_micro
    out[O_NSTEPS] = n_steps
    out[O_NDRAWS] = n_draws
    out[O_NROWS] = n_rows
    out[O_NAV] = n_av
    out[O_STEPS_BC] = st_bc
    out[O_STEPS_CD] = st_cd
    out[O_STEPS_DA] = st_da
    out[O_NREJ] = n_rej
    out[O_REJ_BC] = rej_bc
    out[O_REJ_CD] = rej_cd
    out[O_STEPS_EXP] = st_exp


@_pjit
def run_fast(P, omega, d0, Fc, states, rows, offsets, n_burn, theta0, outs):
    """All chains in parallel; chain ``i`` writes rows ``offsets[i]:offsets[i+1]``.

    ``n_burn[i]`` avalanches are discarded at the start of chain ``i``.
    """
    n = states.shape[0]
    for i in nb.prange(n):
        st = states[i].copy()  # the chain's own stream; a private copy keeps it in one thread's cache
        a = offsets[i]
        b = offsets[i + 1]
        fast_chain(P, omega, d0, Fc, st, rows[a:b], b - a, n_burn[i], theta0, outs[i])


# ---------------------------------------------------------------- fixed-step reference chain
@_jit
def fixed_chain(P, omega, d0, Fc, state, rows, n_keep, n_burn, theta0, out):
    """One chain of the fixed-step stochastic Heun of :func:`drumflow._kernels.run_sde`.

    The same scheme, event logic and definitions, every step simulated (loading
    included), at constant ``omega``, with the chain's own xoshiro stream: the
    yardstick the fast path is compared with.
    """
    thm = P[4]
    thr = Fc[F_THR]
    floor = Fc[F_FLOOR]
    maxslip = Fc[F_MAXSLIP]
    tmax = Fc[F_TMAX]
    dt = Fc[F_DT]
    sq = math.sqrt(d0 * dt)
    pt = np.zeros(1)
    pw = np.full(1, omega)
    t = 0.0
    v = 0.0
    th = theta0
    stuck = True
    t_lasta = np.nan
    t_b = np.nan
    th_b = np.nan
    t_c = np.nan
    t_d = np.nan
    slip_start = 0.0
    v_peak = 0.0
    ph = K.PH_STICK
    n_rows = 0
    n_av = 0
    n_micro = 0
    n_steps = 0
    have_spare = False
    spare = 0.0
    status = STATUS_TARGET
    fv = 0.0
    ft = omega
    while n_rows < n_keep:
        if stuck and th > thm:
            stuck = False
            ph = K.PH_BC
            slip_start = t
            t_b = t
            th_b = th
            v_peak = 0.0
            t_c = np.nan
            t_d = np.nan
            fv, ft = K.rhs(t, v, th, False, P, pt, pw)
        if t >= tmax:
            status = STATUS_TSTOP
            break
        if not stuck and t - slip_start > maxslip:
            status = STATUS_CONTINUOUS
            break
        if have_spare:
            z = spare
            have_spare = False
        else:
            z, spare = normal_pair(state)
            have_spare = True
        hh = dt
        dw = sq * z
        t1 = t + hh
        n_steps += 1
        if stuck:
            th1 = th + 0.5 * (ft + omega) * hh + dw
            if th1 > thm:
                s_b = (thm - th) / (th1 - th)
                stuck = False
                ph = K.PH_BC
                t_b = t + s_b * hh
                slip_start = t_b
                th_b = thm
                v_peak = 0.0
                t_c = np.nan
                t_d = np.nan
            t = t1
            th = th1
            fv, ft = K.rhs(t, 0.0, th, stuck, P, pt, pw)
            continue
        v1, th1 = K.heun_step(t, v, th, fv, ft, hh, dw, P, pt, pw)
        s_end = 1.0
        stop = v1 < 0.0
        if stop:
            s_end = v / (v - v1) if v > 0.0 else 0.0
        ve = v + s_end * (v1 - v)
        the = th + s_end * (th1 - th)
        s0 = 0.0
        if ph == K.PH_BC and fv > 0.0:
            ge = K.accel(ve, the, P)
            if ge <= 0.0:
                s_c = fv / (fv - ge)
                vc = v + s_c * (ve - v)
                v_peak = max(v_peak, vc, v)
                if vc >= thr:
                    t_c = t + s_c * s_end * hh
                    ph = K.PH_CD
                    s0 = s_c * s_end
        if ph == K.PH_CD:
            g0 = K.fold_gap(v + s0 * (v1 - v), th + s0 * (th1 - th), P)
            ge = K.fold_gap(ve, the, P)
            if g0 > 0.0 and ge <= 0.0:
                s_d = s0 + (s_end - s0) * g0 / (g0 - ge)
                t_d = t + s_d * hh
                ph = K.PH_DA
        if stop:
            t_a = t + s_end * hh
            if ph >= K.PH_CD:
                if n_av >= n_burn:
                    _write_row(rows, n_rows, t_b, t_lasta, t_c, t_d, t_a, ph, th_b, the, v_peak, omega)
                    n_rows += 1
                elif n_av == n_burn - 1:
                    n_micro = 0
                n_av += 1
                t_lasta = t_a
            elif v_peak >= floor:
                n_micro += 1
            stuck = True
            ph = K.PH_STICK
            t = t1
            v = 0.0
            th = th1
            fv, ft = K.rhs(t, 0.0, th, True, P, pt, pw)
            continue
        v_peak = max(v_peak, v1)
        t = t1
        v = v1
        th = th1
        fv, ft = K.rhs(t, v, th, False, P, pt, pw)
    out[O_STATUS] = status
    out[O_T] = t
    out[O_V] = v
    out[O_TH] = th
    out[O_NMICRO] = n_micro
    out[O_NSTEPS] = n_steps
    out[O_NDRAWS] = 0
    out[O_NROWS] = n_rows
    out[O_NAV] = n_av


@_pjit
def run_fixed(P, omega, d0, Fc, states, rows, offsets, n_burn, theta0, outs):
    """All fixed-step chains in parallel (see :func:`run_fast`)."""
    n = states.shape[0]
    for i in nb.prange(n):
        st = states[i].copy()
        a = offsets[i]
        b = offsets[i + 1]
        fixed_chain(P, omega, d0, Fc, st, rows[a:b], b - a, n_burn[i], theta0, outs[i])
