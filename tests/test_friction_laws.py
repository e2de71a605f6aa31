"""Every friction law of :data:`drumflow.friction.LAWS` against numerics on its own dry part.

These tests are parametrized over the registry of laws, so that a new law (see
``docs/howto/adding-a-friction-law.md``) is checked as soon as it is registered: its closed
forms (the fold ``k``, ``tan theta_r``, ``v_m^2``) against direct minimisation and root
finding on ``F = beta v^2 + D(v, cos theta)``, its derivatives against finite differences, the
static threshold that every law shares, and a run of the compiled kernels against a scipy
solve of the same equations. The definitions of the laws themselves are checked against
formulas written from scratch in ``tests/test_equations.py`` (``reference``).
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

import drumflow as df
from drumflow import friction

#: Parameter sets with c = alpha alpha1 / beta in (1.2, 6), all laws.
PARAMS = [(1.0, 2.0, 0.5), (0.7, 3.0, 1.2), (1.5, 1.0, 1.2), (0.9, 1.5, 0.3)]


def F(m, th, v):
    """``F(theta, v)`` from the law's own dry part, in Python."""
    c = math.cos(th)
    return m.beta * v * v + float(friction.dry(v, c, m.kernel_params()))


@pytest.mark.parametrize("law", friction.LAWS)
@pytest.mark.parametrize(("alpha", "alpha1", "beta"), PARAMS)
def test_closed_forms_against_direct_numerics(law, alpha, alpha1, beta):
    m = df.DrumModel(alpha=alpha, alpha1=alpha1, beta=beta, law=law)
    # the static threshold is the same for every law: D(0, c) = alpha c, so tan(theta_m) = alpha
    for c in (0.3, 0.7, 1.0):
        assert float(friction.dry(0.0, c, m.kernel_params())) == pytest.approx(alpha * c, rel=1e-15)
    assert m.theta_m == pytest.approx(math.atan(alpha), abs=1e-15)
    # the fold v_r(theta) = sqrt(k cos theta) is the minimiser of F(theta, .)
    for th in (0.3, 0.6, 0.9):
        res = minimize_scalar(lambda v, th=th: F(m, th, v), bounds=(1e-6, 10.0), method="bounded",
                              options={"xatol": 1e-12})  # fmt: skip
        assert float(m.v_r_of(th)) == pytest.approx(res.x, rel=1e-5), th
    # theta_r: sin(theta) touches min_v F(theta, v)
    gap = lambda t: math.sin(t) - F(m, t, float(m.v_r_of(t)))  # noqa: E731
    assert m.theta_r == pytest.approx(brentq(gap, 1e-3, m.theta_m - 1e-9, xtol=1e-15), abs=1e-12)
    # v_m: sin(theta_m) = F(theta_m, v_m) on the rising branch (above the fold)
    lo = float(m.v_r_of(m.theta_m))
    with np.errstate(under="ignore"):  # exp(-x) of a fast law underflows far up the bracket
        v_m = brentq(lambda v: math.sin(m.theta_m) - F(m, m.theta_m, v), lo, 100.0, xtol=1e-15)
    assert m.v_m == pytest.approx(v_m, rel=1e-11)


@pytest.mark.parametrize("law", friction.LAWS)
def test_derivatives_against_finite_differences_and_weakening(law, rng):
    m = df.DrumModel(law=law)
    p = m.kernel_params()
    h = 1e-6
    for _ in range(20):
        v, c = rng.uniform(0.0, 3.0), rng.uniform(0.2, 1.0)
        dv, dc = friction.dry_derivatives(v, c, p)
        fd_v = (friction.dry(v + h, c, p) - friction.dry(v - h, c, p)) / (2 * h)
        fd_c = (friction.dry(v, c + h, p) - friction.dry(v, c - h, p)) / (2 * h)
        assert dv == pytest.approx(fd_v, rel=1e-7, abs=1e-9)
        assert dc == pytest.approx(fd_c, rel=1e-7, abs=1e-9)
        # velocity weakening: the dry part falls with v (the origin of stick-slip)
        assert dv <= 0.0
    # arrays broadcast, as the analyses need
    vv = np.linspace(0, 2, 5)
    assert np.asarray(friction.dry(vv, 0.8, p)).shape == (5,)


@pytest.mark.parametrize("law", friction.LAWS)
def test_the_kernels_run_the_law_as_scipy_does(law):
    """One noise-free avalanche by the package's dopri5 kernel and by scipy's DOP853 on the same law."""
    m = df.DrumModel(law=law)
    omega = 3e-4
    row = df.simulate(m, omega=omega, avalanches=1).avalanches.iloc[0]
    t_b = (m.theta_m - m.theta_r) / omega

    def f(t, y):
        v, th = y
        return [math.sin(th) - F(m, th, v), -m.rho * v * math.tan(th) + omega]

    def stop(t, y):
        return y[0]

    stop.terminal, stop.direction = True, -1
    with np.errstate(under="ignore"):
        sol = solve_ivp(f, [t_b, t_b + 1e5], [0.0, m.theta_m], method="DOP853", rtol=1e-12, atol=1e-14,
                        events=[stop], dense_output=True)  # fmt: skip
    duration = sol.t_events[0][0] - t_b
    assert row["tau_B"] + row["tau_C"] + row["tau_D"] == pytest.approx(duration, rel=1e-7)
    assert row["theta_A"] == pytest.approx(sol.y_events[0][0][1], rel=1e-9)
    ts = np.linspace(t_b, sol.t_events[0][0], 2001)
    assert row["v_peak"] == pytest.approx(sol.sol(ts)[0].max(), rel=1e-5)
