"""The adaptive deterministic kernel against an independent tight solve_ivp reference."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import drumflow as df
from drumflow import DrumModel


def reference_avalanche(m: DrumModel, omega, theta0=None, t0=0.0):
    """One avalanche from stick at ``theta0`` with scipy's DOP853 at rtol 1e-12 and its own events.

    The loading is solved in closed form (``theta`` rises linearly to ``theta_m``);
    the slip is integrated from ``(v, theta) = (0, theta_m)``.
    """
    theta0 = m.theta_r if theta0 is None else theta0
    w = omega
    t_b = t0 + (m.theta_m - theta0) / w

    def f(t, y):
        v, th = y
        return [math.sin(th) - float(m.friction(th, v)), -m.rho * v * math.tan(th) + w]

    def ev_c(t, y):
        return f(t, y)[0]

    def ev_d(t, y):
        return y[0] - float(m.v_r_of(y[1]))

    def ev_a(t, y):
        return y[0]

    ev_c.direction = -1
    ev_d.direction = -1
    ev_a.direction = -1
    ev_a.terminal = True
    sol = solve_ivp(
        f, [t_b, t_b + 1e5], [0.0, m.theta_m], method="DOP853", rtol=1e-12, atol=1e-14, events=[ev_c, ev_d, ev_a]
    )
    t_c = sol.t_events[0][0]
    t_d = min(t for t in sol.t_events[1] if t > t_c)
    t_a = sol.t_events[2][0]
    return {
        "t_B": t_b,
        "tau_B": t_c - t_b,
        "tau_C": t_d - t_c,
        "tau_D": t_a - t_d,
        "theta_A": sol.y_events[2][0][1],
        "v_peak": sol.y_events[0][0][0],
    }


# the last one is 1.3e-6 below the end of the intermittent regime (~4.74e-4), where tau_D grows fastest
@pytest.mark.parametrize("omega", [1e-4, 3e-4, 4.5e-4, 4.73e-4])
def test_phases_match_solve_ivp(omega):
    m = DrumModel()
    run = df.simulate(m, omega=omega, avalanches=2)
    first = run.avalanches.iloc[0]
    ref = reference_avalanche(m, omega)
    for k in ("t_B", "tau_B", "tau_C", "tau_D", "theta_A", "v_peak"):
        assert first[k] == pytest.approx(ref[k], rel=1e-6), k
    # second avalanche: loading from the first one's own stop angle
    second = run.avalanches.iloc[1]
    assert second["tau_A"] == pytest.approx((m.theta_m - first["theta_A"]) / omega, rel=1e-9)
    ref2 = reference_avalanche(m, omega, theta0=first["theta_A"])
    for k in ("tau_B", "tau_C", "tau_D"):
        assert second[k] == pytest.approx(ref2[k], rel=1e-6), k


def test_other_parameters_match_solve_ivp():
    m = DrumModel(alpha=0.9, alpha1=2.5, beta=0.6, rho=2e-3)
    run = df.simulate(m, omega=2e-4, avalanches=1)
    ref = reference_avalanche(m, 2e-4)
    for k in ("tau_B", "tau_C", "tau_D"):
        assert run.avalanches.iloc[0][k] == pytest.approx(ref[k], rel=1e-6), k


def test_tolerance_converges():
    """Tighter tolerances move the phases by less and less (error controlled)."""
    vals = [
        df.simulate(omega=4.6e-4, avalanches=1, rtol=r).avalanches.iloc[0]["tau_D"] for r in (1e-6, 1e-8, 1e-10, 1e-12)
    ]
    d = np.abs(np.diff(vals))
    assert d[2] < d[0]
    assert d[2] < 1e-6 * vals[-1]


def test_ramp_protocol_matches_solve_ivp():
    """Under a linear ramp omega(t) the loading is quadratic in t and the kernel steps onto breakpoints."""
    m = DrumModel()
    rate, w0 = 2e-8, 2e-4
    proto = df.ramp(w0, 4e-4, rate)
    run = df.simulate(m, protocol=proto, avalanches=1)
    row = run.avalanches.iloc[0]
    # B: theta_r + w0 t + rate t^2 / 2 = theta_m
    dth = m.theta_m - m.theta_r
    t_b = (-w0 + math.sqrt(w0 * w0 + 2 * rate * dth)) / rate
    assert row["t_B"] == pytest.approx(t_b, rel=1e-9)
    assert row["omega_B"] == pytest.approx(w0 + rate * t_b, rel=1e-9)

    def f(t, y):
        v, th = y
        return [math.sin(th) - float(m.friction(th, v)), -m.rho * v * math.tan(th) + float(proto(t))]

    def ev_a(t, y):
        return y[0]

    ev_a.terminal = True
    ev_a.direction = -1
    sol = solve_ivp(f, [t_b, t_b + 1e4], [0.0, m.theta_m], method="DOP853", rtol=1e-12, atol=1e-14, events=[ev_a])
    duration = row["tau_B"] + row["tau_C"] + row["tau_D"]
    assert duration == pytest.approx(sol.t_events[0][0] - t_b, rel=1e-6)


def test_invariants_and_samples():
    m = DrumModel()
    run = df.simulate(m, omega=4e-4, avalanches=3, sample_every=0.5)
    s = run.samples
    assert (s["v"] >= 0).all()
    stuck = s["v"] == 0.0
    assert stuck.any() and (~stuck).any()
    assert (s.loc[stuck, "theta"] <= m.theta_m + 1e-12).all()
    assert np.allclose(np.diff(s["t"]), 0.5)
    # samples agree with the table: v > 0 strictly inside an avalanche
    row = run.avalanches.iloc[1]
    t_in = row["t_B"] + row["tau_B"]
    i = np.searchsorted(s["t"], t_in)
    assert s["v"].iloc[i] == pytest.approx(row["v_peak"], rel=1e-3)


def test_first_row_and_counting():
    run = df.simulate(omega=3e-4, avalanches=4)
    a = run.avalanches
    assert len(a) == 4 and np.isnan(a["tau_A"].iloc[0]) and np.all(np.isfinite(a["tau_A"].iloc[1:]))
    assert list(a.columns) == list(df.COLUMNS)
    assert run.regime == "intermittent"


def test_continuous_flow_detected():
    run = df.simulate(omega=4.8e-4, avalanches=5, max_slip=5e3)
    assert run.regime == "continuous"
    assert len(run.avalanches) == 0
    assert run.v_final > 0.5
    assert run.t_final < 2e4  # stopped at max_slip after the onset, did not run to t_max


def test_t_end_mode():
    run = df.simulate(omega=3e-4, t_end=5000.0)
    assert run.t_final == pytest.approx(5000.0)
    assert len(run.avalanches) == 5  # one avalanche every ~876 time units after a loading of ~473


def test_start_sliding_is_not_an_avalanche():
    m = DrumModel()
    run = df.simulate(m, omega=3e-4, avalanches=1, v0=0.9, theta0=0.75)
    a = run.avalanches.iloc[0]
    # the first row is the first avalanche after the initial slide stopped: it has a loading time
    assert np.isfinite(a["tau_A"])
