"""The alternative (exponential) friction law: its closed forms, and every method of simulate on it."""

import math

import numpy as np
import pytest
from scipy import stats
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

import drumflow as df
from drumflow.model import ParameterError

EXP = df.DrumModel(law="exponential")


def F_exp(m, th, v):
    """``F = beta v^2 + alpha cos(theta) exp(-alpha1 v^2 / cos(theta))``, written from the definition."""
    c = math.cos(th)
    return m.beta * v * v + m.alpha * c * math.exp(-m.alpha1 * v * v / c)


@pytest.mark.parametrize(("alpha", "alpha1", "beta"), [(1.0, 2.0, 0.5), (0.7, 3.0, 1.2), (1.5, 1.0, 1.2)])
def test_closed_forms_of_the_exponential_law(alpha, alpha1, beta):
    m = df.DrumModel(alpha=alpha, alpha1=alpha1, beta=beta, law="exponential")
    th = 0.6
    # the fold: the minimiser of F(theta, .), numerically
    res = minimize_scalar(lambda v: F_exp(m, th, v), bounds=(1e-6, 5.0), method="bounded", options={"xatol": 1e-12})
    assert float(m.v_r_of(th)) == pytest.approx(res.x, rel=1e-6)
    # theta_r: sin(theta) touches min_v F(theta, v)
    gap = lambda t: math.sin(t) - F_exp(m, t, float(m.v_r_of(t)))  # noqa: E731
    assert m.theta_r == pytest.approx(brentq(gap, 0.05, m.theta_m - 1e-9, xtol=1e-15), abs=1e-13)
    # theta_m: F(theta, 0) = alpha cos(theta) = sin(theta)
    assert m.theta_m == pytest.approx(math.atan(alpha), abs=1e-15)
    # v_m (Lambert W): sin(theta_m) = F(theta_m, v_m) on the rising branch
    lo = float(m.v_r_of(m.theta_m))
    v_m = brentq(lambda v: math.sin(m.theta_m) - F_exp(m, m.theta_m, v), lo, 10.0, xtol=1e-15)
    assert m.v_m == pytest.approx(v_m, rel=1e-12)
    # the paper's law gives different constants from the same parameters
    assert m.theta_r != df.DrumModel(alpha=alpha, alpha1=alpha1, beta=beta).theta_r


def test_bad_law_is_refused():
    with pytest.raises(ParameterError, match="law"):
        df.DrumModel(law="coulomb")
    with pytest.raises(ParameterError, match="c = "):
        df.DrumModel(alpha=1.0, alpha1=0.5, beta=1.0, law="exponential")


def reference_slip(m, omega, theta0):
    """One avalanche by DOP853 at rtol 1e-12 with its own events, from the definition of the law."""
    t_b = (m.theta_m - theta0) / omega

    def f(t, y):
        v, th = y
        return [math.sin(th) - F_exp(m, th, v), -m.rho * v * math.tan(th) + omega]

    def ev_c(t, y):
        return f(t, y)[0]

    def ev_d(t, y):
        # the fold from the closed form k = ln(c) / alpha1, v_r^2 = k cos(theta)
        return y[0] - math.sqrt(math.log(m.c) / m.alpha1 * math.cos(y[1]))

    def ev_a(t, y):
        return y[0]

    for e in (ev_c, ev_d, ev_a):
        e.direction = -1
    ev_a.terminal = True
    with np.errstate(under="ignore"):
        sol = solve_ivp(f, [t_b, t_b + 1e5], [0.0, m.theta_m], method="DOP853", rtol=1e-12, atol=1e-14,
                        events=[ev_c, ev_d, ev_a])  # fmt: skip
    t_c = sol.t_events[0][0]
    t_d = min(t for t in sol.t_events[1] if t > t_c)
    return {"tau_B": t_c - t_b, "tau_C": t_d - t_c, "tau_D": sol.t_events[2][0] - t_d, "theta_A": sol.y_events[2][0][1]}


@pytest.mark.parametrize("omega", [2e-4, 4e-4])
def test_deterministic_run_matches_solve_ivp(omega):
    row = df.simulate(EXP, omega=omega, avalanches=1).avalanches.iloc[0]
    ref = reference_slip(EXP, omega, EXP.theta_r)
    for k in ("tau_B", "tau_C", "tau_D", "theta_A"):
        assert row[k] == pytest.approx(ref[k], rel=1e-6), k
    # the noise-free Heun step converges to it (bias ~ dt^2)
    heun = df.simulate(EXP, omega=omega, avalanches=1, method="heun", dt=0.02).avalanches.iloc[0]
    for k in ("tau_B", "tau_C", "tau_D"):
        assert heun[k] == pytest.approx(ref[k], rel=2e-3, abs=5e-3), k


def test_noisy_methods_agree_on_the_exponential_law():
    """Fast path (default) against fixed-step Heun chains: same means, spreads and distributions."""
    kw = dict(omega=3e-4, noise=1e-8)
    fast = df.simulate(EXP, **kw, avalanches=6000, seed=1)
    heun = df.simulate(EXP, **kw, avalanches=600, seed=2, method="heun", dt=0.01, chains=12)
    assert fast.metadata["method"] == "fast" and fast.metadata["model"]["law"] == "exponential"
    for k in df.PHASES:
        x, y = fast.avalanches[k].dropna().to_numpy(), heun.avalanches[k].dropna().to_numpy()
        se = math.hypot(x.std() / math.sqrt(x.size), y.std() / math.sqrt(y.size))
        assert abs(x.mean() - y.mean()) < 4 * se, k
        assert stats.ks_2samp(x, y).pvalue > 1e-3, k
    # and the law changes the physics: a different loading (theta_r, the stop angle, differ)
    paper = df.simulate(omega=3e-4, noise=1e-8, avalanches=2000, seed=1).avalanches
    assert abs(paper["tau_A"].mean() - fast.avalanches["tau_A"].mean()) > 10 * paper["tau_A"].std() / 40


def test_steady_branch_and_hopf_point_of_the_exponential_law():
    """The analyses take the law from the model: the branch solves Eq. 5 for this law, and the
    Hopf point is where the trace of the Jacobian vanishes on it."""
    from drumflow.analysis import steady

    br = steady.steady_branch(EXP, np.array([2e-4, 4e-4]))
    for th, v, w in zip(br.theta, br.v, br.omega, strict=True):
        assert F_exp(EXP, th, v) == pytest.approx(math.sin(th), abs=1e-12)
        assert EXP.rho * v * math.tan(th) == pytest.approx(w, rel=1e-10)
    h = steady.hopf_point(EXP)
    jac = steady.slip_jacobian(EXP, h.v_hopf, h.theta_hopf)
    assert abs(np.trace(jac)) < 1e-12 and np.linalg.det(jac) > 0
    assert F_exp(EXP, h.theta_hopf, h.v_hopf) == pytest.approx(math.sin(h.theta_hopf), abs=1e-12)
    assert math.isfinite(h.lyapunov_coefficient) and h.hopf_kind in ("subcritical", "supercritical")
