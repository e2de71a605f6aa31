"""The limits of a run (drumflow.limits): no input runs without end, and the bounds they rest on hold."""

import ast
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import drumflow as df
from drumflow.analysis import slowdown as sd
from drumflow.limits import (
    MAX_FIXED_STEPS,
    T_MAX_CAP,
    check_fixed_step,
    check_noise_range,
    default_max_slip,
    default_t_max,
    drive_warning,
    stiff_rate,
)
from drumflow.model import DrumModel, ParameterError
from drumflow.spatial import SpatialModel, simulate_spatial


@pytest.mark.parametrize("law", ["paper", "exponential"])
@pytest.mark.parametrize("factor", [1.0, 1.3, 30.0])
def test_a_sliding_pile_never_stops_above_omega_flow(law, factor):
    """Independent check of the bound: a scipy solve of the model from the onset, at omega >= omega_flow,
    never returns to v = 0 and keeps v below 1/sqrt(beta), over several times the longest avalanche."""
    m = DrumModel(law=law)
    omega = factor * m.omega_flow

    def rhs(t, y):
        v, th = y
        return [m.drift(th, v, omega)[0], m.drift(th, v, omega)[1]]

    def stop(t, y):
        return y[0]

    stop.terminal, stop.direction = True, -1
    # start just after the onset: v tiny and theta just above theta_m, as the kernel has it
    sol = solve_ivp(rhs, (0, 2e4), [1e-9, m.theta_m + 1e-9], method="LSODA", rtol=1e-9, atol=1e-12, events=stop)
    assert sol.status == 0 and sol.t_events[0].size == 0  # no stop
    assert np.max(sol.y[0]) < 1 / math.sqrt(m.beta)
    assert np.min(sol.y[1]) > m.theta_m  # the angle never came back down to theta_m


def test_below_omega_flow_the_bound_is_not_needed_and_not_claimed():
    m = DrumModel()
    assert m.omega_m < m.omega_flow  # the paper's rough upper bound lies below the proven one
    assert drive_warning(m, 0.99 * m.omega_flow) is None
    run = df.simulate(omega=4.6e-4, avalanches=2)
    assert run.regime == "intermittent" and run.metadata["method"] == "dopri5"


def test_certain_flow_ends_at_the_onset_and_agrees_with_the_kernel():
    m = DrumModel()
    omega = 1.2 * m.omega_flow
    fast = df.simulate(omega=omega, avalanches=5)
    assert fast.regime == "continuous" and fast.n_avalanches == 0 and fast.metadata["method"] == "bound"
    assert fast.t_final == pytest.approx((m.theta_m - m.theta_r) / omega)
    # the kernel itself, run for longer than max_slip, finds the same regime (and is still sliding)
    slow = df.simulate(omega=omega, t_end=2.2e4)
    assert slow.regime == "continuous" and slow.v_final > 0 and slow.n_avalanches == 0
    # noisy: the fast path is not run either
    noisy = df.simulate(omega=omega, noise=1e-8, avalanches=5, seed=1)
    assert noisy.regime == "continuous" and noisy.metadata["method"] == "bound"


def test_a_run_that_ends_sliding_above_omega_flow_is_continuous():
    run = df.simulate(omega=1e-2, t_end=1000.0)
    assert run.v_final > 0 and run.regime == "continuous"


def test_noise_past_the_vertical_is_refused_a_strong_noise_inside_is_not():
    m = DrumModel()
    with pytest.raises(ParameterError, match=r"past the vertical.*noise must be below"):
        check_noise_range(m, 3e-4, 1.0)
    # just inside the limit the run goes (with its warning that the noise swamps the cycle)
    span, room = m.theta_m - m.theta_r, math.pi / 2 - m.theta_m
    limit = room * room * 3e-4 / span
    check_noise_range(m, 3e-4, 0.9 * limit)
    with pytest.raises(ParameterError):
        check_noise_range(m, 3e-4, 1.01 * limit)
    with pytest.raises(ParameterError, match="past the vertical"):
        df.simulate(omega=3e-4, noise=1.0, avalanches=5, seed=0)
    with pytest.raises(ParameterError, match="past the vertical"):
        df.fast.simulate_fast(omega=3e-4, noise=1.0, avalanches=5, seed=0)


def test_fixed_step_work_and_stability():
    m = DrumModel()
    with pytest.raises(ParameterError, match=r"dt = 1e-12 needs about .* steps for 5 avalanches"):
        df.simulate(omega=3e-4, noise=1e-8, avalanches=5, method="heun", dt=1e-12, seed=0)
    with pytest.raises(ParameterError, match="unstable at omega = 1"):
        df.simulate(omega=1.0, noise=1e-8, t_end=100.0, method="heun", seed=0)
    # the stability bound is a lower bound of the angle's relaxation rate at the steady state
    assert stiff_rate(m, 1.0) == pytest.approx(math.sqrt(m.beta) / m.rho)
    check_fixed_step(m, 3e-4, 0.05, 0.05 * MAX_FIXED_STEPS, "a long run")
    with pytest.raises(ParameterError):
        check_fixed_step(m, 3e-4, 0.05, 0.051 * MAX_FIXED_STEPS, "a long run")


def test_heun_past_the_stability_bound_really_fails():
    """Without the check, Heun at dt above 2/stiff_rate overshoots the vertical (the bound is needed)."""
    m = DrumModel()
    omega = 1.0
    dt = 8.0 / stiff_rate(m, omega)  # four times the limit
    from drumflow import _kernels as K  # the step of the kernel, applied to the noise-free steady flow

    v, th = 1 / math.sqrt(m.beta) * 0.99, math.atan(omega / (m.rho * 1.4142))
    p = m.kernel_params()
    bad = False
    for _ in range(200):
        fv, ft = K.drift_w(v, th, False, omega, p)
        v, th = K.heun_step(v, th, fv, ft, dt, 0.0, omega, p)
        if not (0 < th < math.pi / 2):
            bad = True
            break
    assert bad


def test_creep_count_is_refused():
    with pytest.raises(ParameterError, match="below omega_creep"):
        df.simulate(omega=1e-9, avalanches=5)
    # with noise the creep becomes rare avalanches: not refused by this rule
    run = df.simulate(omega=1e-6, noise=1e-8, avalanches=2, seed=1)
    assert run.n_avalanches == 2


# ------------------------------------------------------------------ how long a run goes when not told
@pytest.mark.parametrize(
    "rho, expected",
    [(1e-4, 2e5), (5e-4, 4e4), (1e-3, 2e4), (2e-3, 2e4), (1e-2, 2e4)],
    ids=["20/rho", "20/rho", "both", "floor", "floor"],
)
def test_default_max_slip_is_twenty_slow_times_and_at_least_2e4(rho, expected):
    assert default_max_slip(DrumModel(rho=rho)) == pytest.approx(expected, rel=1e-15)


def test_default_t_max_closed_form_and_cap():
    m = DrumModel()
    omega = 3e-4
    period = (m.theta_m - m.theta_r) / omega + 2000.0  # loading from theta_r to theta_m, and the slip
    for n in (1, 4, 1000):
        assert default_t_max(m, omega, n) == pytest.approx(1e6 + 10 * n * period, rel=1e-15)
        assert default_t_max(m, omega, n, t0=250.0) == pytest.approx(250.0 + 1e6 + 10 * n * period, rel=1e-15)
    # the cap binds from (1e12 - 1e6) / (10 period) cycles on, and is counted from t0
    n_cap = (1e12 - 1e6) / (10 * period)
    assert T_MAX_CAP == 1e12
    assert default_t_max(m, omega, math.floor(n_cap) - 1) < 1e12
    assert default_t_max(m, omega, math.ceil(n_cap) + 1) == 1e12
    assert default_t_max(m, omega, 10**15, t0=5.0) == 1e12 + 5.0
    # a run without drive takes one cycle as 1e6
    assert default_t_max(m, 0.0, 3) == 1e6 + 10 * 3 * 1e6


@pytest.mark.parametrize("rho", [1e-3, 5e-4])
def test_every_run_path_reports_the_same_run_length_defaults(rho):
    """dopri5, Heun chains, the fast path and the spatial drum (N = 2, the 0-D model) of the same request
    report the same max_slip and t_max: max(2e4, 20/rho), and ten times the span of the longest chain's
    share of the avalanches and its one burn-in avalanche."""
    m = DrumModel(rho=rho)
    omega = 0.3 * rho  # the intermittent regime scales with rho: 3e-4 at the paper's
    period = (m.theta_m - m.theta_r) / omega + 2000.0
    sp = SpatialModel(cells=2, model=m)
    runs = {
        "dopri5": df.simulate(m, omega, avalanches=3),
        "fast": df.simulate(m, omega, noise=1e-8, avalanches=3, seed=1, chains=1),
        "spatial": simulate_spatial(sp, omega=omega, avalanches=3),
        "heun chains": df.simulate(m, omega, noise=1e-8, avalanches=6, seed=1, chains=2, method="heun"),
        "fast chains": df.simulate(m, omega, noise=1e-8, avalanches=6, seed=1, chains=2),
        "spatial chains": simulate_spatial(sp, omega=omega, noise=1e-8, avalanches=6, seed=1, chains=2),
    }
    assert runs["fast"].metadata["method"] == runs["fast chains"].metadata["method"] == "fast"
    for name, run in runs.items():
        assert run.metadata["max_slip"] == pytest.approx(max(2e4, 20 / rho), rel=1e-15), name
        assert run.metadata["t_max"] == pytest.approx(1e6 + 10 * (3 + 1) * period, rel=1e-15), name
        assert run.n_avalanches in (3, 6) and run.t_final < run.metadata["t_max"] / 10, name  # never met


def test_omega_c_uses_the_run_default_max_slip_where_20_over_rho_is_too_short():
    """At rho = 1e-2 the last avalanche from stick below omega_c lasts about 1.2e4, six times 20/rho:
    with 20/rho alone (the slowdown's former default) omega_c refused to bracket; with the floor it does."""
    m = DrumModel(rho=1e-2)
    crit = sd.omega_c(m, solver_check=False)
    last = crit.at_lo.tau_B + crit.at_lo.tau_C + crit.at_lo.tau_D
    assert crit.max_slip == default_max_slip(m) == 2e4
    assert 20 / m.rho < last < crit.max_slip
    assert crit.lo < crit.hi and crit.rel_width < 1e-13


_RUN_LENGTH_HOME = {"limits.py", "defaults.py"}


def test_no_module_recomputes_the_run_length_defaults():
    """Only drumflow.limits computes max(2e4, 20/rho) and the t_max cap: no module names their constants
    (the command line's help text aside), divides a number by ``.rho`` into a slip limit, or caps a time
    with a literal min(1e12, ...)."""
    src = Path(df.__file__).parent
    bad = []
    for path in sorted(src.rglob("*.py")):
        rel = path.relative_to(src).as_posix()
        if rel in _RUN_LENGTH_HOME:
            continue
        for node in ast.walk(ast.parse(path.read_text(), filename=rel)):
            where = f"{rel}:{getattr(node, 'lineno', '?')}"
            name = node.id if isinstance(node, ast.Name) else node.attr if isinstance(node, ast.Attribute) else None
            if name in ("DEFAULT_MAX_SLIP", "MAX_SLIP_RHO_MARGIN", "T_MAX_CAP") and not rel.startswith("cli/"):
                bad.append(f"{where} uses {name}")
            if (
                isinstance(node, ast.BinOp)
                and isinstance(node.op, ast.Div)
                and isinstance(node.left, ast.Constant)
                and node.left.value in (20, 20.0)
                and isinstance(node.right, ast.Attribute)
                and node.right.attr == "rho"
            ):
                bad.append(f"{where} computes 20 / rho")
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "min":
                if any(
                    isinstance(a, ast.Constant) and isinstance(a.value, float) and a.value >= 1e11 for a in node.args
                ):
                    bad.append(f"{where} caps a time with a literal")
    assert not bad, bad


CASES = [
    (["--omega", "1e300", "-n", "5"], 0, "continuous"),
    (["--omega", "10", "-n", "5"], 0, "continuous"),
    (["--omega", "10", "--noise", "1e-8", "-n", "5"], 0, "continuous"),
    (["--omega", "3e-4", "--noise", "1e-8", "-n", "5", "--method", "heun", "--dt", "1e-12"], 2, "--dt"),
    (["--omega", "3e-4", "--noise", "1", "-n", "5"], 2, "--noise"),
    (["--omega", "1e-9", "-n", "5"], 2, "--omega"),
    (["--omega", "1e-300", "-n", "5"], 2, "--omega"),
    (["--omega", "1", "--noise", "1e-8", "--t-end", "100"], 2, "--dt"),
]


@pytest.mark.slow
@pytest.mark.parametrize("args,code,word", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_no_input_runs_without_end(args, code, word):
    """Each of these ran for over 10 minutes before the limits: now each ends in seconds."""
    t = time.perf_counter()
    r = subprocess.run(
        [sys.executable, "-m", "drumflow", "simulate", *args, "-q"], capture_output=True, text=True, timeout=120
    )
    assert time.perf_counter() - t < 60
    assert r.returncode == code, r.stderr
    if code == 2:
        errors = [ln for ln in r.stderr.splitlines() if "error" in ln]
        assert len(errors) == 1 and word in errors[0] and "Traceback" not in r.stderr, r.stderr
    else:
        assert f"regime: {word}" in r.stdout and "omega_flow" in r.stderr  # and it says why
