"""Tests of the continuous-flow branch, its Hopf point, the flow curve and the bifurcation diagram.

Every check is against something computed independently: a 2-D root solve of the
vector field, finite differences, closed forms at the fold, textbook normal forms,
the Guckenheimer-Holmes formula, direct integration of the return map, synthetic
power laws and direct runs of ``simulate``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from matplotlib.figure import Figure
from scipy.integrate import solve_ivp
from scipy.optimize import root

from drumflow import DrumModel, ParameterError, simulate
from drumflow.analysis import steady
from drumflow.analysis.steady import (
    SteadyResult,
    analyse_steady,
    bifurcation_diagram,
    cycle_extent,
    find_cycle_end,
    flow_exponent,
    hopf_point,
    jacobian,
    slip_jacobian,
    steady_branch,
    unstable_cycle,
    vector_field,
)
from drumflow.numerics.fits import fit_power_law
from drumflow.numerics.hopf import first_lyapunov_coefficient, hopf_basis
from drumflow.numerics.jets import Jet, derivative_tensors
from drumflow.plotting.steady import plot_bifurcation, plot_flow_curve, plot_friction_loop

MODEL = DrumModel()


@pytest.fixture(scope="module")
def hopf():
    return hopf_point(MODEL)


@pytest.fixture(scope="module")
def quick_result():
    return analyse_steady(MODEL, quick=True)


def _field(model, omega):
    def f(x):
        dv, dth = model.drift(x[1], x[0], omega)
        return np.array([float(dv), float(dth)])

    return f


def _fd_jacobian(f, x, h=1e-6):
    J = np.zeros((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        J[:, j] = (f(x + e) - f(x - e)) / (2 * h)
    return J


# ------------------------------------------------------------------ steady branch
@pytest.mark.parametrize("omega", [5e-5, 2e-4, 3e-4, 4.6e-4, 5e-4, 8e-4, 1.5e-3])
def test_branch_matches_2d_root_solve(omega):
    br = steady_branch(MODEL, [omega])
    assert br.n_roots.tolist() == [1]  # one steady state for every omega at the paper's parameters
    x = np.array([br.v[0], br.theta[0]])
    sol = root(_field(MODEL, omega), x * (1 + 1e-3), method="hybr", tol=1e-14)
    assert sol.success
    np.testing.assert_allclose(sol.x, x, rtol=1e-9)
    assert br.v[0] == pytest.approx(omega / (MODEL.rho * math.tan(br.theta[0])), rel=1e-14)
    # the steady state is on the rising branch exactly when omega exceeds omega_r (omega(v) is increasing)
    assert bool(br.rising[0]) == (omega > MODEL.omega_r)


def test_branch_passes_through_the_fold_at_omega_r():
    # closed form: at omega_r = rho v_r tan(theta_r) the steady state is the fold (theta_r, v_r)
    br = steady_branch(MODEL, [MODEL.omega_r])
    assert br.theta[0] == pytest.approx(MODEL.theta_r, abs=1e-12)
    assert br.v[0] == pytest.approx(MODEL.v_r, rel=1e-10)
    # there F_v = 0, so the trace is -rho v_r sec^2(theta_r)
    assert br.trace[0] == pytest.approx(-MODEL.rho * MODEL.v_r / math.cos(MODEL.theta_r) ** 2, rel=1e-6)


def test_branch_finds_every_root_of_a_sampled_h():
    # independent count: sign changes of h(theta) on a much finer uniform grid
    omegas = [1e-4, 4.7e-4, 7e-4, 2e-3]
    br = steady_branch(MODEL, omegas, grid=256)
    th = np.linspace(1e-5, math.pi / 2 - 1e-7, 400001)
    for k, w in enumerate(omegas):
        h = np.sin(th) - MODEL.friction(th, w / (MODEL.rho * np.tan(th)))
        assert br.n_roots[k] == np.count_nonzero(np.sign(h[:-1]) != np.sign(h[1:]))


def test_jacobian_and_eigenvalues_against_finite_differences():
    br = steady_branch(MODEL, [2e-4, 4.6e-4, 6e-4, 1e-3])
    for k in range(len(br)):
        x = np.array([br.v[k], br.theta[k]])
        Jfd = _fd_jacobian(_field(MODEL, br.omega[k]), x)
        np.testing.assert_allclose(br.jacobian[k], Jfd, rtol=1e-7, atol=1e-11)
        ev_fd = np.sort_complex(np.linalg.eigvals(Jfd))
        np.testing.assert_allclose(np.sort_complex(br.eigenvalues[k]), ev_fd, rtol=1e-6, atol=1e-9)
        assert br.trace[k] == pytest.approx(np.trace(Jfd), rel=1e-6, abs=1e-10)
        assert br.det[k] == pytest.approx(np.linalg.det(Jfd), rel=1e-6)
        assert bool(br.stable[k]) == bool(np.all(ev_fd.real < 0))
    # and off the branch, at arbitrary points
    for th, v in [(0.5, 0.1), (0.7, 0.9), (1.2, 1.3)]:
        Jfd = _fd_jacobian(_field(MODEL, 3e-4), np.array([v, th]))
        np.testing.assert_allclose(slip_jacobian(MODEL, v, th), Jfd, rtol=1e-7, atol=1e-11)


def test_jacobian_is_a_deprecated_alias_of_slip_jacobian():
    # jacobian(model, theta, v) stays for one release: it warns, naming slip_jacobian, and returns the same matrix
    th = np.array([0.5, 0.66, 0.7, 1.2])
    v = np.array([0.1, 0.7, 0.5, 1.3])
    with pytest.warns(DeprecationWarning, match=r"slip_jacobian\(model, v, theta\)") as rec:
        J = jacobian(MODEL, th, v)
    assert rec[0].filename == __file__  # the warning points at the caller
    assert np.array_equal(J, slip_jacobian(MODEL, v, th))
    assert {"jacobian", "slip_jacobian"} <= set(steady.__all__)
    with pytest.warns(DeprecationWarning, match="slip_jacobian"):
        J0 = jacobian(MODEL, 0.7, 0.5)
    assert J0.shape == (2, 2) and np.array_equal(J0, slip_jacobian(MODEL, 0.5, 0.7))
    # broadcasting follows the arguments whichever their order
    assert slip_jacobian(MODEL, v[:, None], th[None, :]).shape == (4, 4, 2, 2)


def test_derivative_tensors_against_finite_differences():
    th, v, w = 0.66, 0.7, 5e-4
    J, H, T = derivative_tensors(vector_field(MODEL, w), (v, th))
    np.testing.assert_allclose(J, slip_jacobian(MODEL, v, th), rtol=1e-13, atol=1e-16)
    # second derivatives: central differences of the analytic Jacobian
    h = 1e-5
    Hfd = np.zeros((2, 2, 2))
    Tfd = np.zeros((2, 2, 2, 2))
    for k in range(2):
        e = np.zeros(2)
        e[k] = h

        def jac(x):
            return slip_jacobian(MODEL, x[0], x[1])

        x0 = np.array([v, th])
        Hfd[:, :, k] = (jac(x0 + e) - jac(x0 - e)) / (2 * h)
        for m in range(2):
            f2 = np.zeros(2)
            f2[m] = h
            Tfd[:, :, k, m] = (jac(x0 + e + f2) - jac(x0 + e - f2) - jac(x0 - e + f2) + jac(x0 - e - f2)) / (4 * h * h)
    np.testing.assert_allclose(H, Hfd, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(T, Tfd, rtol=1e-4, atol=1e-5)
    # symmetry of the tensors
    np.testing.assert_allclose(H, H.transpose(0, 2, 1))
    np.testing.assert_allclose(T, T.transpose(0, 2, 1, 3))
    np.testing.assert_allclose(T, T.transpose(0, 1, 3, 2))


def test_jet_taylor_coefficients_of_known_functions():
    x = Jet.variable(0.3, 1.0, 3)
    # tan = sin/cos: tan' = sec^2, tan'' = 2 sec^2 tan, tan''' = 2 sec^2 (sec^2 + 2 tan^2)
    s, c = x.sincos()
    t = (s / c).c
    sec2, tn = 1 / math.cos(0.3) ** 2, math.tan(0.3)
    np.testing.assert_allclose(t, [tn, sec2, sec2 * tn, sec2 * (sec2 + 2 * tn**2) / 3], rtol=1e-14)
    # a rational function: 1/(1 - x) at 0 has all coefficients 1
    y = 1.0 / (1.0 - Jet.variable(0.0, 1.0, 3))
    np.testing.assert_allclose(y.c, [1, 1, 1, 1])


# ------------------------------------------------------------------ Hopf point
def test_hopf_point_brackets_a_change_of_stability(hopf):
    assert hopf.det > 0
    assert hopf.omega_hopf < MODEL.omega_r
    assert not hopf.on_rising_branch  # the trace vanishes where F_v < 0
    eps = 1e-6 * hopf.omega_hopf  # the required relative accuracy
    br = steady_branch(MODEL, [hopf.omega_hopf - eps, hopf.omega_hopf, hopf.omega_hopf + eps])
    assert br.trace[0] > 0 and not br.stable[0]
    assert br.trace[2] < 0 and br.stable[2]
    assert np.all(br.det > 0)
    # at the located omega the trace is zero to rounding, far below its change over +-eps
    assert abs(br.trace[1]) < 1e-6 * abs(br.trace[0])
    assert br.eigenvalues[1].imag.max() == pytest.approx(hopf.frequency, rel=1e-6)
    assert hopf.frequency == pytest.approx(math.sqrt(hopf.det), rel=1e-12)
    assert hopf.trace_slope == pytest.approx((br.trace[2] - br.trace[0]) / (2 * eps), rel=1e-3)


def test_hopf_offset_from_omega_r_matches_the_fold_expansion(hopf):
    # F_v = -rho v sec^2(theta) at the Hopf point and F_v ~ F_vv (v - v_r) near the fold give
    # omega_r - omega_H ~ rho tan(theta_r) (v_r - v_H) = rho^2 v_r tan(theta_r) sec^2(theta_r) / F_vv,
    # with F_vv = 8 alpha alpha1^2 v_r^2 cos^2 / (cos + alpha1 v_r^2)^3 at the fold (closed form)
    m = MODEL
    c = math.cos(m.theta_r)
    F_vv = 8 * m.alpha * m.alpha1**2 * m.v_r**2 * c**2 / (c + m.alpha1 * m.v_r**2) ** 3
    predicted = m.rho**2 * m.v_r * math.tan(m.theta_r) / c**2 / F_vv
    # relative corrections are O(rho) and O(sqrt(theta_H - theta_r))
    assert hopf.omega_r_minus_hopf == pytest.approx(predicted, rel=1e-2)


@pytest.mark.parametrize("a, w", [(1.0, 1.0), (-0.5, 2.0), (0.3, 0.1)])
def test_lyapunov_coefficient_of_the_normal_form(a, w):
    def f(x):
        X, Y = x
        r2 = X * X + Y * Y
        return [-w * Y + a * X * r2, w * X + a * Y * r2]

    l1, w0 = first_lyapunov_coefficient(*derivative_tensors(f, (0.0, 0.0)))
    assert w0 == pytest.approx(w, rel=1e-14)
    assert l1 == pytest.approx(a / w, rel=1e-12)  # normalisation <q, q> = 1/2


def test_lyapunov_coefficient_of_van_der_pol():
    # x'' + (x^2 - mu) x' + x = 0 at mu = 0: Re c1 = -1/8 (limit cycle radius 2 sqrt(mu))
    def f(x):
        X, Y = x
        return [Y, -X - X * X * Y]

    l1, w0 = first_lyapunov_coefficient(*derivative_tensors(f, (0.0, 0.0)))
    assert w0 == pytest.approx(1.0)
    assert l1 == pytest.approx(-1.0 / 8.0, rel=1e-12)


def _guckenheimer_holmes(A, H, T):
    """GH eq. 3.4.11 after bringing the linear part to [[0, -w], [w, 0]]: returns a / w."""
    lam, q, _ = hopf_basis(A)
    w = lam.imag
    # x - x* = z q + conj(z q) = P (Re z, Im z): the coordinates in which the normal form has z = x + i y
    P = 2.0 * np.column_stack([q.real, -q.imag])
    Pi = np.linalg.inv(P)
    np.testing.assert_allclose(Pi @ A @ P, [[0, -w], [w, 0]], atol=1e-10 * w)
    H2 = np.einsum("il,lmn,mj,nk->ijk", Pi, H, P, P)
    T2 = np.einsum("il,lmno,mj,nk,op->ijkp", Pi, T, P, P, P)
    fxx, fxy, fyy = H2[0, 0, 0], H2[0, 0, 1], H2[0, 1, 1]
    gxx, gxy, gyy = H2[1, 0, 0], H2[1, 0, 1], H2[1, 1, 1]
    fxxx, fxyy = T2[0, 0, 0, 0], T2[0, 0, 1, 1]
    gxxy, gyyy = T2[1, 0, 0, 1], T2[1, 1, 1, 1]
    a = (fxxx + fxyy + gxxy + gyyy) / 16 + (fxy * (fxx + fyy) - gxy * (gxx + gyy) - fxx * gxx + fyy * gyy) / (16 * w)
    return a / w


def test_lyapunov_coefficient_against_guckenheimer_holmes_on_random_systems(rng):
    # non-normal-form systems: a rotation with a random linear change of coordinates and random
    # quadratic and cubic terms; two different formulas must agree
    for _ in range(5):
        S = rng.normal(size=(2, 2)) + 2 * np.eye(2)
        w = rng.uniform(0.5, 2.0)
        A = S @ np.array([[0.0, -w], [w, 0.0]]) @ np.linalg.inv(S)
        Q = rng.normal(size=(2, 3))
        Cc = rng.normal(size=(2, 4))

        def f(x, A=A, Q=Q, Cc=Cc):
            X, Y = x
            quad = [X * X, X * Y, Y * Y]
            cub = [X * X * X, X * X * Y, X * Y * Y, Y * Y * Y]
            return [
                A[i, 0] * X
                + A[i, 1] * Y
                + sum(Q[i, k] * quad[k] for k in range(3))
                + sum(Cc[i, k] * cub[k] for k in range(4))
                for i in range(2)
            ]

        J, H, T = derivative_tensors(f, (0.0, 0.0))
        l1, _ = first_lyapunov_coefficient(J, H, T)
        assert l1 == pytest.approx(_guckenheimer_holmes(J, H, T), rel=1e-9, abs=1e-12)


def test_drum_lyapunov_coefficient_against_the_return_map(hopf):
    # integrate one turn from z = r on the section arg z = 0 at omega_hopf: r' - r = 2 pi l1 r^3 + O(r^4)
    assert hopf.hopf_kind == "subcritical" and hopf.lyapunov_coefficient > 0
    x0 = np.array([hopf.v_hopf, hopf.theta_hopf])
    f = vector_field(MODEL, hopf.omega_hopf)
    J = slip_jacobian(MODEL, hopf.v_hopf, hopf.theta_hopf)
    _, q, p = hopf_basis(J)

    def section(t, x):
        return np.vdot(p, x - x0).imag

    section.direction = 1
    measured = []
    np.seterr(under="ignore")  # solve_ivp's nextafter(0) underflows; the fixture restores the settings
    for r in (2e-4, 3e-4):
        start = x0 + 2 * (r * q).real
        half = solve_ivp(lambda t, x: f(x), (0, 0.5 * hopf.period), start, method="DOP853", rtol=1e-13, atol=1e-16)
        sol = solve_ivp(
            lambda t, x: f(x),
            (half.t[-1], 1.5 * hopf.period),
            half.y[:, -1],
            method="DOP853",
            rtol=1e-13,
            atol=1e-16,
            events=section,
        )
        r1 = abs(np.vdot(p, sol.y_events[0][0] - x0))
        measured.append((r1 - r) / (2 * math.pi * r**3))
    for value in measured:
        assert value == pytest.approx(hopf.lyapunov_coefficient, rel=1e-2)


def test_unstable_cycle_radius_matches_the_normal_form(hopf):
    # subcritical: the unstable cycle lives on the stable side, with r^2 = -mu / (omega0 l1)
    u = unstable_cycle(MODEL, hopf.omega_hopf + 1e-10, hopf=hopf)
    assert u is not None
    assert u.radius == pytest.approx(u.radius_normal_form, rel=5e-3)
    assert u.period == pytest.approx(hopf.period, rel=1e-3)
    assert u.v_min < hopf.v_hopf < u.v_max
    # none on the unstable side of the Hopf point
    assert unstable_cycle(MODEL, hopf.omega_hopf * (1 - 1e-6), hopf=hopf) is None


# ------------------------------------------------------------------ flow exponent
def test_fit_power_law_recovers_synthetic_exponents(rng):
    x = np.geomspace(1e-6, 1e-2, 30)
    p, se, A = fit_power_law(x, 2.5 * x**0.37)
    assert p == pytest.approx(0.37, abs=1e-12)
    assert A == pytest.approx(2.5, rel=1e-10)
    assert se < 1e-10
    sigma = 0.02
    hits = 0
    for _ in range(200):
        y = 2.5 * x**0.37 * np.exp(sigma * rng.normal(size=x.size))
        p, se, _ = fit_power_law(x, y)
        hits += abs(p - 0.37) < 2 * se
    # the standard error is honest: ~95% of 2-sigma intervals cover the truth
    assert 170 <= hits <= 200
    lx = np.log(x)
    assert se == pytest.approx(sigma / math.sqrt(np.sum((lx - lx.mean()) ** 2)), rel=0.4)


def test_flow_exponent_is_one_half_and_converges():
    f = flow_exponent(MODEL)
    # v - v_r = A delta^(1/2) (1 + O(delta^(1/2))): the fitted slope differs from 1/2 by O(sqrt(1e-3))
    assert abs(f.exponent - 0.5) < math.sqrt(f.delta[-1]) / 10
    assert f.stderr < 1e-3
    assert np.all(f.v > MODEL.v_r_of(f.theta))  # rising branch
    near = flow_exponent(MODEL, delta_min=1e-9, delta_max=1e-6)
    # measured convergence: three decades closer, the deviation shrinks by ~sqrt(1000) = 32
    ratio = abs(f.exponent - 0.5) / abs(near.exponent - 0.5)
    assert 10 < ratio < 100
    # and the prefactor approaches the leading order sqrt(2 G_theta / F_vv)
    assert near.prefactor == pytest.approx(near.prefactor_theory, rel=2e-3)
    # closed form at the defaults: G_theta = cos + alpha sin cos (cos + 2 a1 v^2)/(cos + a1 v^2)^2
    c, s, u = math.cos(MODEL.theta_r), math.sin(MODEL.theta_r), MODEL.alpha1 * MODEL.v_r**2
    g_th = c + MODEL.alpha * s * c * (c + 2 * u) / (c + u) ** 2
    F_vv = 8 * MODEL.alpha * MODEL.alpha1 * u * c**2 / (c + u) ** 3
    assert f.prefactor_theory == pytest.approx(math.sqrt(2 * g_th / F_vv), rel=1e-12)


# ------------------------------------------------------------------ cycle and diagram
def test_cycle_extent_against_the_avalanche_table():
    e = cycle_extent(MODEL, 3e-4)
    run = simulate(MODEL, 3e-4, avalanches=3)
    row = run.avalanches.iloc[-1]
    assert e.v_max == pytest.approx(row.v_peak, rel=1e-12)
    # theta keeps rising after B until v reaches omega / (rho tan theta): the maximum is above theta_m;
    # compare with a finer-sampled independent run (theta' = 0 there, so sampling errors are tiny)
    fine = simulate(MODEL, 3e-4, avalanches=3, sample_every=0.01).samples
    last = fine[fine.t >= row.t_B - row.tau_A]
    assert e.theta_max > MODEL.theta_m
    assert e.theta_max == pytest.approx(last.theta.max(), abs=2e-7)
    # theta falls while v > omega / (rho tan theta) and rises again before the stop: min below theta_A
    assert e.theta_min < row.theta_A
    assert e.theta_min == pytest.approx(last.theta.min(), abs=2e-7)
    assert e.period == pytest.approx(row.tau_A + row.tau_B + row.tau_C + row.tau_D, rel=1e-12)
    assert cycle_extent(MODEL, 4.8e-4) is None


def test_cycle_end_brackets_the_change_of_regime(hopf):
    oc = find_cycle_end(MODEL, 4.73e-4, 4.76e-4, tol=1e-9)
    assert hopf.omega_hopf < oc < MODEL.omega_r  # the cycle ends below the paper's bound omega_r
    assert simulate(MODEL, oc - 2e-9, avalanches=3).regime == "intermittent"
    assert simulate(MODEL, oc + 2e-9, avalanches=3).regime == "continuous"


def test_bifurcation_diagram_small(hopf):
    d = bifurcation_diagram(
        MODEL, [3e-4, 6e-4], omega_hopf=hopf.omega_hopf, omega_cycle_end=4.7412e-4, unstable=False, dense=2
    )
    assert d.omega.size == 4
    assert d.cycle.tolist() == [True, True, True, False]
    assert d.stable.tolist() == [False, True, True, True]
    assert d.window == (hopf.omega_hopf, 4.7412e-4)
    assert np.isnan(d.cycle_v_max[-1]) and d.to_dict()["cycle_v_max"][-1] is None


def test_analyse_steady_quick(quick_result):
    r = quick_result
    assert isinstance(r, SteadyResult)
    d = r.to_dict()
    for key in (
        "omega_hopf",
        "theta_hopf",
        "v_hopf",
        "flow_exponent",
        "flow_exponent_stderr",
        "lyapunov_coefficient",
        "hopf_kind",
        "branch_omega",
        "branch_theta",
        "branch_v",
        "branch_stable",
        "coexistence_window",
        "omega_cycle_end",
    ):
        assert key in d
    json.dumps(d)  # JSON-ready
    assert d["hopf_kind"] == "subcritical"
    lo, hi = d["coexistence_window"]
    assert lo == d["omega_hopf"] < hi == d["omega_cycle_end"]
    assert isinstance(d["flow_exponent"], float)
    assert len(d["branch_omega"]) == len(d["branch_stable"]) == len(d["branch_v"])
    # the stable part of the branch is exactly omega > omega_hopf; at omega_hopf itself the
    # trace is zero to rounding and its sign (hence "stable") is round-off
    w, st = np.array(d["branch_omega"]), np.array(d["branch_stable"])
    off = w != d["omega_hopf"]
    assert np.array_equal(st[off], w[off] > d["omega_hopf"])
    at = np.flatnonzero(~off)
    assert np.all(np.abs(np.array(d["branch_trace"])[at]) < 1e-12)
    # in the window the diagram has both a stable flow and a stopping cycle
    dg = r.diagram
    inside = (dg.omega > lo) & (dg.omega < hi)
    assert inside.any() and np.all(dg.cycle[inside]) and np.all(dg.stable[inside])
    assert np.any(np.isfinite(dg.ucycle_v_max[inside]))


# ------------------------------------------------------------------ figures
def test_figures(quick_result):
    fig = plot_flow_curve(quick_result)
    assert isinstance(fig, Figure) and fig.axes[0].get_xlabel()
    fig = plot_bifurcation(quick_result)
    assert len(fig.axes) == 4 and all(ax.get_ylabel() for ax in fig.axes)
    fig = Figure()
    ax = fig.add_subplot()
    assert plot_friction_loop(MODEL, 3e-4, ax=ax) is fig
    assert len(ax.lines) >= 9 and ax.get_legend() is not None


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "call",
    [
        lambda: steady_branch(MODEL, [-1e-4]),
        lambda: steady_branch(MODEL, [float("nan")]),
        lambda: steady_branch(MODEL, []),
        lambda: steady_branch(MODEL, "abc"),
        lambda: steady_branch(MODEL, [3e-4], grid=10),
        lambda: steady_branch("model", [3e-4]),
        lambda: flow_exponent(MODEL, delta_min=1e-3, delta_max=1e-6),
        lambda: flow_exponent(MODEL, delta_max=1.0),
        lambda: flow_exponent(MODEL, n=2),
        lambda: fit_power_law([1, 2, 3], [1, -2, 3]),
        lambda: fit_power_law([1, 2], [1, 2]),
        lambda: find_cycle_end(MODEL, 4.8e-4, 4.9e-4),
        lambda: find_cycle_end(MODEL, 4.9e-4, 4.8e-4),
        lambda: cycle_extent(MODEL, 3e-4, n_avalanches=1),
        lambda: cycle_extent(MODEL, 0.0),
        lambda: bifurcation_diagram(MODEL, [3e-4], omega_hopf=4.7e-4, omega_cycle_end=4.71e-4, dense=-1),
        lambda: analyse_steady(MODEL, quick="yes"),
        lambda: first_lyapunov_coefficient(np.eye(2), np.zeros((2, 2, 2)), np.zeros((2, 2, 2, 2))),
        lambda: plot_flow_curve("result"),
        lambda: plot_bifurcation("result"),
        lambda: plot_friction_loop(MODEL, omega=6e-4),
        lambda: plot_friction_loop(MODEL, omega=-1.0),
    ],
)
def test_bad_input_raises_parameter_error(call):
    with pytest.raises(ParameterError):
        call()
