"""Both friction laws through the analyses, against references written here from the formulas.

The references do not use :mod:`drumflow._equations` or :mod:`drumflow.friction`: the
vector fields below are typed from the laws' definitions (``docs/model.md``), the
Jacobians are central differences of them, and steady states come from a 2-D root solve.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import approx_fprime, root

from drumflow import DrumModel, _equations
from drumflow.analysis import slowdown as sd
from drumflow.analysis.statistics import phase_statistics
from drumflow.analysis.steady import flow_exponent, hopf_point, slip_jacobian, steady_branch, vector_field
from drumflow.numerics.hopf import hopf_basis

LAWS = ("paper", "exponential")
EXP = DrumModel(law="exponential")


def _friction(law, alpha, alpha1, beta, theta, v):
    """``F(theta, v)`` typed from the definitions of the two laws."""
    c = math.cos(theta)
    if law == "exponential":
        return beta * v * v + alpha * c * math.exp(-alpha1 * v * v / c)
    return beta * v * v + alpha * c / (1.0 + alpha1 * v * v / c)


def _field(model, omega):
    """``x = (v, theta) -> (dv/dt, dtheta/dt)`` during slip."""

    def f(x):
        v, th = float(x[0]), float(x[1])
        dv = math.sin(th) - _friction(model.law, model.alpha, model.alpha1, model.beta, th, v)
        return np.array([dv, omega - model.rho * v * math.tan(th)])

    return f


#: The Jacobian as a compiled kernel evaluates it (the equations are registered with numba).
_compiled_jacobian = numba.njit(lambda v, s, c, p: _equations.jacobian(v, s, c, p))


def _central_jacobian(f, x, h=1e-6):
    J = np.zeros((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        J[:, j] = (f(x + e) - f(x - e)) / (2 * h)
    return J


def _random_models(rng, law, n):
    out = []
    while len(out) < n:
        alpha, alpha1, beta = rng.uniform(0.4, 2.0), rng.uniform(0.5, 4.0), rng.uniform(0.1, 1.0)
        if alpha * alpha1 / beta > 1.3:
            out.append(DrumModel(alpha, alpha1, beta, rho=10 ** rng.uniform(-4, -2), law=law))
    return out


@pytest.fixture(scope="module")
def exp_hopf():
    return hopf_point(EXP)


# ------------------------------------------------------------------ closed forms of the exponential law
def test_exponential_closed_forms_against_direct_minimisation():
    from scipy.optimize import brentq, minimize_scalar

    m = EXP
    for theta in (0.4, m.theta_r, 0.7):
        res = minimize_scalar(
            lambda v, th=theta: _friction(m.law, m.alpha, m.alpha1, m.beta, th, v),
            bounds=(1e-3, 2.0),
            method="bounded",
            options={"xatol": 1e-12},
        )
        assert float(m.v_r_of(theta)) == pytest.approx(res.x, rel=1e-6)
    # theta_r: sin(theta) touches min_v F(theta, .)
    fmin = _friction(m.law, m.alpha, m.alpha1, m.beta, m.theta_r, m.v_r)
    assert math.sin(m.theta_r) == pytest.approx(fmin, rel=1e-13)
    # v_m: the rising-branch root of sin(theta_m) = F(theta_m, v)
    vm = brentq(
        lambda v: math.sin(m.theta_m) - _friction(m.law, m.alpha, m.alpha1, m.beta, m.theta_m, v),
        m.v_r,
        5.0,
        xtol=1e-15,
    )
    assert m.v_m == pytest.approx(vm, rel=1e-12)


# ------------------------------------------------------------------ the Jacobian, both laws
@pytest.mark.parametrize("law", LAWS)
def test_analytic_jacobian_against_finite_differences(law, rng):
    for model in _random_models(rng, law, 6):
        p = model.kernel_params()
        omega = rng.uniform(1e-4, 1e-3)
        f = _field(model, omega)
        for _ in range(5):
            v, th = rng.uniform(0.01, 1.5), rng.uniform(0.2, 1.2)
            x = np.array([v, th])
            Jfd = _central_jacobian(f, x)
            s, c = math.sin(th), math.cos(th)
            # the compiled equations, their Python twin and the analyses' (..., 2, 2) array
            compiled = np.array(_compiled_jacobian(v, s, c, p)).reshape(2, 2)
            generic = np.array(_equations.jacobian(v, s, c, p)).reshape(2, 2)
            np.testing.assert_allclose(compiled, Jfd, rtol=1e-7, atol=1e-9)
            np.testing.assert_allclose(generic, compiled, rtol=1e-14, atol=1e-16)
            np.testing.assert_allclose(slip_jacobian(model, v, th), compiled, rtol=1e-14, atol=1e-16)
            # scipy's forward differences, row by row, as a second reference
            for i in range(2):
                row = approx_fprime(x, lambda y, i=i, f=f: f(y)[i], 1e-8)
                np.testing.assert_allclose(compiled[i], row, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("law", LAWS)
def test_vector_field_and_fold_gap_match_the_formulas(law, rng):
    for model in _random_models(rng, law, 4):
        omega = rng.uniform(1e-4, 1e-3)
        v, th = rng.uniform(0.01, 1.5), rng.uniform(0.2, 1.2)
        np.testing.assert_allclose(vector_field(model, omega)([v, th]), _field(model, omega)([v, th]), rtol=1e-13)
        # fold gap: zero at the minimiser of F(theta, .)
        vr = float(model.v_r_of(th))
        assert _equations.fold_gap(vr, math.cos(th), model.kernel_params()) == pytest.approx(0.0, abs=1e-15)
        h = 1e-5
        F = [_friction(law, model.alpha, model.alpha1, model.beta, th, vr + d) for d in (-h, 0.0, h)]
        assert (F[2] - F[0]) / (2 * h) == pytest.approx(0.0, abs=1e-8)


# ------------------------------------------------------------------ steady branch and Hopf point, exponential law
@pytest.mark.parametrize("omega", [5e-5, 2e-4, 4.5e-4, 4.7e-4, 8e-4, 1.5e-3])
def test_exponential_branch_matches_2d_root_solve(omega):
    br = steady_branch(EXP, [omega])
    assert br.n_roots.tolist() == [1]
    x = np.array([br.v[0], br.theta[0]])
    sol = root(_field(EXP, omega), x * (1 + 1e-3), method="hybr", tol=1e-14)
    assert sol.success
    np.testing.assert_allclose(sol.x, x, rtol=1e-9)
    np.testing.assert_allclose(_field(EXP, omega)(x), 0.0, atol=1e-13)
    assert bool(br.rising[0]) == (omega > EXP.omega_r)
    np.testing.assert_allclose(br.jacobian[0], _central_jacobian(_field(EXP, omega), x), rtol=1e-6, atol=1e-10)


def test_exponential_branch_passes_through_the_fold():
    br = steady_branch(EXP, [EXP.omega_r])
    assert br.theta[0] == pytest.approx(EXP.theta_r, abs=1e-12)
    assert br.v[0] == pytest.approx(EXP.v_r, rel=1e-9)


def test_exponential_hopf_point_is_where_the_trace_vanishes(exp_hopf):
    h = exp_hopf
    x = np.array([h.v_hopf, h.theta_hopf])
    # a steady state of the typed field ...
    np.testing.assert_allclose(_field(EXP, h.omega_hopf)(x), 0.0, atol=1e-14)
    # ... where the trace of the finite-difference Jacobian vanishes, with det > 0
    Jfd = _central_jacobian(_field(EXP, h.omega_hopf), x)
    assert abs(np.trace(Jfd)) < 1e-7
    assert np.linalg.det(Jfd) == pytest.approx(h.det, rel=1e-6) and h.det > 0
    assert h.frequency == pytest.approx(math.sqrt(h.det), rel=1e-12)
    # the branch changes stability there
    eps = 1e-6 * h.omega_hopf
    br = steady_branch(EXP, [h.omega_hopf - eps, h.omega_hopf + eps])
    assert br.trace[0] > 0 and not br.stable[0]
    assert br.trace[1] < 0 and br.stable[1]
    assert h.omega_hopf < EXP.omega_r and not h.on_rising_branch


def test_exponential_lyapunov_coefficient_against_the_return_map(exp_hopf):
    h = exp_hopf
    l1 = h.lyapunov_coefficient
    assert math.isfinite(l1) and l1 != 0
    assert h.hopf_kind == ("subcritical" if l1 > 0 else "supercritical")
    # one turn from z = r on the section arg z = 0: r' - r = 2 pi l1 r^3 + O(r^4)
    x0 = np.array([h.v_hopf, h.theta_hopf])
    f = _field(EXP, h.omega_hopf)
    _, q, p = hopf_basis(_central_jacobian(f, x0, h=1e-7))

    def section(t, x):
        return np.vdot(p, x - x0).imag

    section.direction = 1
    np.seterr(under="ignore")  # solve_ivp's nextafter(0) underflows; the fixture restores the settings
    for r in (2e-4, 3e-4):
        start = x0 + 2 * (r * q).real
        opts = {"method": "DOP853", "rtol": 1e-13, "atol": 1e-16}
        half = solve_ivp(lambda t, x: f(x), (0, 0.5 * h.period), start, **opts)
        sol = solve_ivp(lambda t, x: f(x), (half.t[-1], 1.5 * h.period), half.y[:, -1], events=section, **opts)
        r1 = abs(np.vdot(p, sol.y_events[0][0] - x0))
        assert (r1 - r) / (2 * math.pi * r**3) == pytest.approx(l1, rel=2e-2)


def test_exponential_flow_exponent_is_one_half():
    f = flow_exponent(EXP)
    assert abs(f.exponent - 0.5) < math.sqrt(f.delta[-1]) / 10
    assert np.all(f.v > EXP.v_r_of(f.theta))


# ------------------------------------------------------------------ slowing down and statistics, exponential law
def test_exponential_canard_starts_on_the_fold_line(exp_hopf):
    prof = sd.canard_profile(EXP, exp_hopf.omega_hopf, n=501)
    assert prof.v[0] == pytest.approx(float(EXP.v_r_of(prof.theta[0])), rel=1e-8)
    assert prof.v[-1] == pytest.approx(EXP.v_r / 20, rel=1e-6)
    # the canard lies on the slow manifold sin(theta) = F(theta, v), up to O(rho)
    g = [
        math.sin(th) - _friction("exponential", EXP.alpha, EXP.alpha1, EXP.beta, th, v)
        for v, th in zip(prof.v[100::100], prof.theta[100::100], strict=True)
    ]
    assert np.max(np.abs(g)) < 10 * EXP.rho
    assert prof.log_growth[-1] > 10 and prof.rate.max() > 0


def test_exponential_omega_c_agrees_with_the_canard():
    """omega_c bisects runs of the compiled kernel; canard_omega_c solves the law's equations in Python.
    A kernel that ignored the law would put the exponential law's omega_c at the paper's: a failure here."""
    crit = sd.omega_c(EXP, rel_tol=1e-10)
    assert crit.omega_c != pytest.approx(sd.omega_c(DrumModel(), rel_tol=1e-10).omega_c, rel=1e-3)
    assert crit.lo < crit.hi and crit.at_lo.tau_D > 0
    wc = sd.canard_omega_c(EXP, (crit.lo * (1 - 1e-6), crit.hi * (1 + 1e-6)))
    assert wc == pytest.approx(crit.omega_c, rel=1e-8)


def test_tau_a_check_uses_the_models_angles():
    th_a = np.array([0.52, 0.53, 0.54, 0.53])
    omega = 3e-4
    tab = pd.DataFrame(
        {
            "tau_A": np.r_[np.nan, (EXP.theta_m - th_a[:-1]) / omega],
            "tau_B": 1.0,
            "tau_C": 1.0,
            "tau_D": 1.0,
            "theta_A": th_a,
        }
    )
    chk = phase_statistics(tab, omega=omega, model=EXP)["tau_A_check"]
    assert chk["paper"] == pytest.approx((EXP.theta_m - EXP.theta_r) / omega, rel=1e-14)
    assert chk["paired_diff"] == pytest.approx(0.0, abs=1e-9)
