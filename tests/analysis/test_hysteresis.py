"""Hysteresis under up-down ramps of omega: omega_+- read correctly, bracketed, and their rate dependence."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import brentq

from drumflow import DrumModel, ParameterError, simulate, up_down
from drumflow.analysis import hysteresis as H

LO, HI = 4.5e-4, 4.9e-4


def _row(t_b, tau_a, tau_b, tau_c, tau_d, omega_b):
    return {
        "t_B": t_b,
        "tau_A": tau_a,
        "tau_B": tau_b,
        "tau_C": tau_c,
        "tau_D": tau_d,
        "theta_B": 0.785,
        "theta_A": 0.644,
        "v_peak": 1.03,
        "omega_B": omega_b,
    }


# ------------------------------------------------------------------ reading omega_+- from a table
@pytest.fixture
def proto():
    # rate 1e-9: omega(t) = 4.5e-4 + 1e-9 t up to t_turn = 4e4, then down to t_end = 8e4
    return up_down(LO, HI, 1e-9)


def hopf_reference(model: DrumModel) -> tuple[float, float]:
    """``(omega_H, s)``: the Hopf point of the steady branch and ``s = -d Re(lambda)/d omega`` there.

    On the branch ``v = omega / (rho tan theta)``, ``sin(theta) = F(theta, v)`` (Eq. 5);
    the Jacobian of ``(dv/dt, dtheta/dt)`` has trace ``-F_v - rho v sec^2(theta)`` and
    ``Re(lambda) = trace / 2`` while ``det > trace^2 / 4``. An independent
    reference for :func:`drumflow.analysis.steady.hopf_point` (own root solve, own trace).
    """

    def state(w: float) -> tuple[float, float]:
        def g(th: float) -> float:
            return math.sin(th) - float(model.friction(th, w / (model.rho * math.tan(th))))

        th = brentq(g, model.theta_r - 0.1, model.theta_m, xtol=1e-15, rtol=4 * np.finfo(float).eps)
        return th, w / (model.rho * math.tan(th))

    def trace(w: float) -> float:
        th, v = state(w)
        q = 1.0 + model.alpha1 * v * v / math.cos(th)
        fv = 2.0 * model.beta * v - 2.0 * model.alpha * model.alpha1 * v / (q * q)
        return -fv - model.rho * v / math.cos(th) ** 2

    w0 = model.omega_r
    wh = brentq(trace, 0.9 * w0, 1.1 * w0, xtol=1e-16, rtol=4 * np.finfo(float).eps)
    h = 1e-3 * wh
    s = -(trace(wh + h) - trace(wh - h)) / (4.0 * h)
    return float(wh), float(s)


def test_reader_on_synthetic_table(proto):
    rows = [
        _row(1000.0, np.nan, 30.0, 400.0, 70.0, proto(1000.0)),
        _row(2000.0, 500.0, 30.0, 400.0, 70.0, proto(2000.0)),
        # the continuous episode: B at 30000 (omega 4.8e-4), stop at 30000 + 30 + 700 + 20000 = 50730
        _row(30000.0, 27500.0, 30.0, 700.0, 20000.0, proto(30000.0)),
        _row(51030.0, 300.0, 30.0, 400.0, 70.0, proto(51030.0)),
    ]
    tr = H.read_transitions(pd.DataFrame(rows), proto, 4e4, t_end=8e4)
    assert tr.became_continuous and tr.stopped and not tr.straddling
    assert tr.omega_plus == pytest.approx(4.8e-4, rel=1e-12)
    # on the way down: omega = 4.9e-4 - 1e-9 (t - 4e4)
    assert tr.omega_minus == pytest.approx(4.9e-4 - 1e-9 * 10730.0, rel=1e-12)
    assert tr.t_plus == 30000.0 and tr.t_minus == pytest.approx(50730.0)
    assert tr.n_up == 2
    assert tr.omega_prev == pytest.approx(4.5e-4 + 2e-6)
    assert tr.t_cycle == pytest.approx(28000.0)
    assert tr.plus_source == "table" and tr.minus_source == "table"
    # omega when the episode has outlasted the longest earlier slip (500)
    assert tr.omega_plus_seen == pytest.approx(4.5e-4 + 1e-9 * 30500.0)


def test_reader_without_d_uses_next_row_then_samples(proto):
    rows = [
        _row(2000.0, np.nan, 30.0, 400.0, 70.0, proto(2000.0)),
        _row(30000.0, 27500.0, 30.0, np.nan, np.nan, proto(30000.0)),  # stopped at 50730, no D
        _row(51030.0, 300.0, 30.0, 400.0, 70.0, proto(51030.0)),
    ]
    tr = H.read_transitions(pd.DataFrame(rows), proto, 4e4, t_end=8e4)
    assert tr.minus_source == "next_row"
    assert tr.t_minus == pytest.approx(50730.0)
    # no next row: the stop is the first stuck sample after the peak
    t = np.arange(0.0, 8e4, 10.0)
    v = np.where((t > 30000.0) & (t < 50735.0), 0.6, 0.0)
    samples = pd.DataFrame({"t": t, "v": v, "theta": 0.7, "omega": proto(t)})
    tr2 = H.read_transitions(pd.DataFrame(rows[:2]), proto, 4e4, t_end=8e4, samples=samples)
    assert tr2.minus_source == "samples"
    assert tr2.t_minus == pytest.approx(50740.0)
    assert tr2.samples_consistent is True


def test_reader_flags_straddling_and_never_stopping(proto):
    # an ordinary avalanche (slip 500) starting 100 before the turn: not continuous flow
    rows = [
        _row(2000.0, np.nan, 30.0, 400.0, 70.0, proto(2000.0)),
        _row(39900.0, 37400.0, 30.0, 400.0, 70.0, proto(39900.0)),
    ]
    tr = H.read_transitions(pd.DataFrame(rows), proto, 4e4, t_end=8e4)
    assert tr.straddling and not tr.became_continuous
    assert math.isnan(tr.omega_plus) and math.isnan(tr.omega_minus)
    # all avalanches stop on the way up and the run ends stuck: never continuous
    tr = H.read_transitions(pd.DataFrame(rows[:1]), proto, 4e4, t_end=8e4)
    assert not tr.became_continuous and not tr.straddling and math.isnan(tr.omega_plus)
    # a slip from t = 20000 still running at the end: omega_plus from the samples, omega_minus NaN
    t = np.arange(0.0, 8e4, 10.0)
    v = np.where(t > 20000.0, 0.6, 0.0)
    samples = pd.DataFrame({"t": t, "v": v, "theta": 0.7, "omega": proto(t)})
    tr = H.read_transitions(pd.DataFrame(rows[:1]), proto, 4e4, t_end=8e4, samples=samples, sliding_at_end=True)
    assert tr.became_continuous and not tr.stopped
    assert tr.t_plus == 20000.0 and tr.omega_plus == pytest.approx(4.7e-4)
    assert math.isnan(tr.omega_minus) and tr.plus_source == "samples"


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "kw",
    [
        {"rate": 0.0},
        {"rate": -1e-9},
        {"rate": float("nan")},
        {"omega_low": 4.9e-4, "omega_high": 4.9e-4},
        {"omega_low": 5e-4, "omega_high": 4.9e-4},
        {"noise": -1e-9},
        {"offset": -1.0},
        {"method": "euler"},
    ],
)
def test_bad_input_raises(kw):
    with pytest.raises(ParameterError):
        H.ramp_hysteresis(**kw)


def test_bad_input_other_functions():
    with pytest.raises(ParameterError):
        H.offset_spread(rate=1e-9, n_offsets=0)
    with pytest.raises(ParameterError):
        H.fit_rate_limit([1e-9, 2e-9], [4.7e-4, 4.6e-4])  # free exponent needs 4 rates
    with pytest.raises(ParameterError):
        H.ramp_hysteresis(model="not a model")


# ------------------------------------------------------------------ the model's hysteresis
@pytest.fixture(scope="module")
def omega_c():
    """The end of the intermittent regime at fixed omega, bracketed by fixed-omega runs from rest."""
    lo, hi = 4.7412e-4, 4.7413e-4
    assert simulate(omega=lo, avalanches=2).regime == "intermittent"
    assert simulate(omega=hi, avalanches=2).regime == "continuous"
    return lo, hi


@pytest.fixture(scope="module")
def spreads():
    return {r: H.offset_spread(rate=r, n_offsets=5) for r in (1e-10, 1e-9, 1e-8)}


def test_fixed_omega_limit_matches_direct_bracket(omega_c):
    lo, hi = H.fixed_omega_limit(xtol=1e-9)
    assert hi - lo <= 1e-9
    assert omega_c[0] - 1e-9 <= lo and hi <= omega_c[1] + 1e-9


def test_omega_plus_bracketed_by_fixed_omega_limit(omega_c, spreads):
    # With D0 = 0 the state at B is always (0, theta_m) and the drive after B is
    # omega_B + rate (t - t_B): an avalanche continues iff omega_B >= omega_*(rate).
    # omega_* <= omega_c (an avalanche that starts at omega_c sees only larger omega),
    # and omega_* >= omega_c - rate x (longest slip) (below that, omega stays below
    # omega_c for as long as an avalanche lasts). omega_B are rate x t_cycle apart, so
    #   omega_c - rate (t_cycle + longest) <= omega_plus < omega_c + rate t_cycle.
    for rate, sp in spreads.items():
        for k in range(len(sp.offsets)):
            wp, cyc = sp.omega_plus[k], sp.t_cycle[k]
            assert math.isfinite(wp), (rate, k)
            longest = 1200.0  # the longest slip before the transition is ~ 900 (tau_B + tau_C + tau_D)
            assert omega_c[0] - rate * (cyc + longest) <= wp < omega_c[1] + rate * cyc, (rate, k, wp)


def test_continuation_threshold_moves_down_with_rate(spreads):
    # (max omega_prev, min omega_plus) brackets omega_*: it must be a non-empty interval,
    # and the intervals move down, disjointly, as the rate grows by decades
    br = [spreads[r].threshold_bracket for r in (1e-10, 1e-9, 1e-8)]
    for lo, hi in br:
        assert lo < hi
    assert br[1][1] < br[0][0] and br[2][1] < br[1][0]
    # so omega_plus averaged over the cycle phase falls monotonically with the rate
    means = [np.mean(spreads[r].omega_plus) for r in (1e-10, 1e-9, 1e-8)]
    assert means[0] > means[1] > means[2]


def test_spread_over_offsets_is_rate_times_period(spreads):
    # omega_plus in [omega_*, omega_* + rate t_cycle) for every offset: spread <= rate max(t_cycle);
    # n offsets evenly spaced over one period sample that interval at spacing ~ rate T / n,
    # so the spread is also at least ~ (n - 1)/n rate T (here checked with margin: > rate T / 2)
    for rate, sp in spreads.items():
        assert sp.spread <= sp.bound * (1 + 1e-9), rate
        assert sp.bound <= 1.3 * rate * sp.period, rate
        assert sp.spread >= 0.5 * rate * sp.period, rate


def test_omega_minus_below_omega_plus_and_hopf(spreads):
    wh_local, s_local = hopf_reference(DrumModel())
    wh, s = H._hopf(DrumModel())
    assert wh == pytest.approx(wh_local, abs=1e-12)
    assert s == pytest.approx(s_local, rel=1e-3)
    prev = -np.inf
    for rate in (1e-8, 1e-9, 1e-10):
        sp = spreads[rate]
        wm = np.asarray(sp.omega_minus)
        assert np.all(wm < np.asarray(sp.omega_plus))
        # the steady flow is stable above omega_H: it cannot stop there without noise
        assert np.all(wm < wh)
        # slower ramps lose stability closer to omega_H
        assert wm.mean() > prev
        prev = wm.mean()


def test_omega_minus_delay_scales_like_sqrt_rate():
    # slow passage through the Hopf point: omega_H - omega_minus ~ sqrt(2 rate ln(1/eps) / s)
    wh, _ = hopf_reference(DrumModel())
    r1, r2 = 3e-11, 1e-9
    d1 = wh - H.ramp_hysteresis(rate=r1).omega_minus
    d2 = wh - H.ramp_hysteresis(rate=r2).omega_minus
    q = math.log(d2 / d1) / math.log(r2 / r1)
    assert 0.4 < q < 0.75, q


def test_samples_agree_with_table():
    r = H.ramp_hysteresis(rate=1e-9)
    tr = r.transitions
    assert tr.samples_consistent is True
    s = r.samples
    t, v = s["t"].to_numpy(), s["v"].to_numpy()
    # stuck just before B of the episode and just after its stop; sliding in between
    assert v[t < tr.t_plus][-1] == 0.0
    assert v[t > tr.t_minus][0] == 0.0
    inside = (t > tr.t_plus) & (t < tr.t_minus)
    assert inside.sum() > 100 and np.all(v[inside] > 0)
    # the episode covers the turn and omega at its ends is the protocol's
    assert tr.t_plus < r.t_turn < tr.t_minus
    assert r.omega_plus == pytest.approx(r.avalanches["omega_B"].iloc[tr.n_up], rel=1e-12)
    # the loop: mean flow at omega_high (continuous) exceeds the intermittent mean at omega_low
    up = r.loop[r.loop["branch"] == "up"]
    assert up["v_mean"].iloc[-1] > up["v_mean"].iloc[0]


def test_solver_settings():
    # omega_plus is an event time of a stable cycle: the same at any tolerance
    a = H.ramp_hysteresis(rate=1e-9, rtol=1e-8)
    b = H.ramp_hysteresis(rate=1e-9, rtol=1e-12)
    assert a.omega_plus == pytest.approx(b.omega_plus, abs=1e-9)
    # omega_minus (unstable passage) from the adaptive solver at a fine tolerance and the
    # fixed-step scheme without noise agree to the scatter of the round-off-limited exit
    c = H.ramp_hysteresis(rate=1e-9, method="heun", dt=0.05)
    assert c.method == "heun" and math.isnan(c.rtol)
    assert b.omega_minus == pytest.approx(c.omega_minus, abs=5e-7)


def test_noisy_ramp_reproducible():
    a = H.ramp_hysteresis(rate=1e-8, noise=1e-9, seed=7)
    b = H.ramp_hysteresis(rate=1e-8, noise=1e-9, seed=7)
    assert a.method == "heun"
    assert a.avalanches.equals(b.avalanches)
    assert (a.omega_plus == b.omega_plus) or (math.isnan(a.omega_plus) and math.isnan(b.omega_plus))


# ------------------------------------------------------------------ fits
def test_fit_rate_limit_recovers_known_law():
    rates = np.geomspace(1e-11, 1e-8, 7)
    y = 4.7e-4 - 0.2 * rates**0.5
    f = H.fit_rate_limit(rates, y)
    assert f.omega0 == pytest.approx(4.7e-4, abs=1e-9)
    assert f.q == pytest.approx(0.5, abs=1e-3)
    lin = H.fit_rate_limit(rates, 4.74e-4 - 300.0 * rates, q=1.0)
    assert lin.omega0 == pytest.approx(4.74e-4, abs=1e-12) and lin.k == pytest.approx(-300.0)
    # max_rate drops the fast rates
    assert max(H.fit_rate_limit(rates, y, q=0.5, max_rate=1e-9).rates) <= 1e-9


# ------------------------------------------------------------------ the whole analysis and its figures
def test_analyse_quick_json_and_figures(tmp_path):
    import matplotlib.pyplot as plt

    from drumflow.analysis.slowdown import omega_c
    from drumflow.plotting.hysteresis import plot_fig1, plot_loop, plot_rate_dependence

    res = H.analyse_hysteresis(quick=True)
    d = res.to_dict()
    json.dumps(d, allow_nan=False)
    for key in ("omega_plus", "omega_minus", "rate", "noise", "omega_c", "omega_hopf", "sweep", "paper", "limits"):
        assert key in d
    # the fixed-omega end of intermittency is the slowdown's bracket, above the Hopf point
    crit = omega_c()
    assert d["omega_c"] == [crit.lo, crit.hi] and d["omega_hopf"] < crit.lo
    # the rate -> 0 limit of omega_plus at D0 = 0 is the fixed-omega end of intermittency
    lim = res.limits[0.0]["plus"]
    assert lim.omega0 == pytest.approx(0.5 * sum(res.omega_c), abs=5e-7)
    rd = res.fig1.to_dict()
    json.dumps(rd, allow_nan=False)
    # omega_+ and omega_- are the linear ramp's drive at the onset and the stop they were read at
    lo, hi, rate = rd["omega_low"], rd["omega_high"], rd["rate"]
    assert [d[k] for k in ("omega_plus", "omega_minus", "rate", "noise")] == [
        rd[k] for k in ("omega_plus", "omega_minus", "rate", "noise")
    ]
    assert rd["omega_plus"] == pytest.approx(lo + rate * rd["t_plus"], rel=1e-12)
    assert rd["omega_minus"] == pytest.approx(hi - rate * (rd["t_minus"] - rd["t_turn"]), rel=1e-12)
    assert rd["omega_minus"] < rd["omega_plus"] and rd["offset"] == 0.0
    for fig, panels in ((plot_fig1(res.fig1), 3), (plot_loop(res.fig1), 1), (plot_rate_dependence(res), 1)):
        fig.savefig(tmp_path / "f.png")
        drawn = [ax for ax in fig.get_axes() if ax.get_lines()]
        assert len(drawn) >= panels, "a panel without data"
        plt.close(fig)


def test_one_omega_c_in_every_module():
    from drumflow.analysis import slowdown as sd
    from drumflow.analysis.steady import find_cycle_end

    crit = sd.omega_c()
    assert 0 < crit.uncertainty < 1e-15
    assert find_cycle_end() == crit.omega_c
    assert H.fixed_omega_limit() == (crit.lo, crit.hi)


def test_stuck_fraction_transitions_match_events_without_noise():
    # at D0 = 0 the robust form equals the first events to within about rate x period
    r = H.ramp_hysteresis(rate=1e-9)
    bound = 1e-9 * 1300.0
    assert abs(r.omega_plus_frac - r.omega_plus) < bound
    assert abs(r.omega_minus_frac - r.omega_minus) < bound


def test_the_cached_stuck_reference_cannot_be_changed_by_a_caller():
    from drumflow.analysis import hysteresis as h

    ref = h._stuck_reference(DrumModel(), 4.5e-4)
    assert ref is not None
    for a in ref:
        with pytest.raises(ValueError):
            a[0] = 0.0
