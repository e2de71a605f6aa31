"""Tests of drumflow.analysis.statistics against closed forms, synthetic samples and a small noisy run."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from drumflow import DrumModel, ParameterError
from drumflow.analysis.statistics import (
    StatsResult,
    analyse_statistics,
    phase_statistics,
    tail_fit,
    tail_scan,
)

OMEGA = 3e-4
D0 = 1e-8


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def small_run() -> StatsResult:
    """200 noisy avalanches at the paper's Fig. 3 point (about a second)."""
    return analyse_statistics(omega=OMEGA, noise=D0, avalanches=200, seed=11)


def hand_table() -> pd.DataFrame:
    """101 rows with known order statistics; ``tau_A`` missing in the first row as in a real table."""
    k = np.arange(1, 102, dtype=float)
    return pd.DataFrame(
        {
            "tau_A": np.concatenate([[np.nan], k[:-1]]),  # 1..100
            "tau_B": k,  # 1..101
            "tau_C": np.full(101, 5.0),
            "tau_D": k[::-1] * 2.0,  # 2..202, reversed
        }
    )


# ----------------------------------------------------------------------------- phase statistics
def test_phase_statistics_hand_table():
    st = phase_statistics(hand_table())
    b = st["tau_B"]
    # 1..101: mean = median = 51; numpy's linear p99 sits at rank 0.99 * 100 = 99 -> value 100;
    # the variance (ddof=1) of n consecutive integers is n (n + 1) / 12
    assert (b.n, b.mean, b.median, b.p99) == (101, 51.0, 51.0, 100.0)
    assert b.std == pytest.approx(math.sqrt(101 * 102 / 12), rel=1e-12)
    assert b.sem == pytest.approx(b.std / math.sqrt(101), rel=1e-12)
    a = st["tau_A"]  # the NaN is ignored: 1..100
    assert (a.n, a.mean, a.median) == (100, 50.5, 50.5)
    assert a.p99 == pytest.approx(1.0 + 0.99 * 99, rel=1e-12)
    d = st["tau_D"]
    assert (d.mean, d.median, d.min, d.max) == (102.0, 102.0, 2.0, 202.0)
    c = st["tau_C"]
    assert (c.mean, c.std, c.median, c.p99) == (5.0, 0.0, 5.0, 5.0)
    assert math.isnan(c.r1)  # a constant sequence has no autocorrelation
    # a strictly increasing sequence is strongly autocorrelated at lag 1
    assert b.r1 > 0.9
    # no omega_B column and no omega: no tau_A check
    assert st["tau_A_check"] is None


def test_tau_a_check_closed_forms():
    model = DrumModel()
    omega = 1e-3
    t = hand_table()
    theta_a = np.linspace(0.630, 0.650, len(t))
    t["theta_A"] = theta_a
    chk = phase_statistics(t, omega=omega, model=model)["tau_A_check"]
    # default model: theta_m = atan(1) = pi/4, c = 4, theta_r = atan(3/4)
    assert chk["paper"] == pytest.approx((math.pi / 4 - math.atan(0.75)) / omega, rel=1e-12)
    # tau_A[i] belongs to the stop of row i - 1
    pred = (math.pi / 4 - theta_a[:-1]) / omega
    assert chk["stop_angle"] == pytest.approx(pred.mean(), rel=1e-12)
    assert chk["paired_diff"] == pytest.approx(np.mean(np.arange(1, 101) - pred), rel=1e-12)
    assert chk["measured_mean"] == 50.5


def test_omega_taken_from_table():
    t = hand_table()
    t["theta_A"] = 0.64
    t["omega_B"] = 4.6e-4
    chk = phase_statistics(t)["tau_A_check"]
    assert chk["omega"] == 4.6e-4


# ----------------------------------------------------------------------------- the small noisy run
def test_mean_tau_a_is_the_stop_angle_passage_time(small_run):
    """Drifted Brownian motion from theta_A reaches theta_m after (theta_m - theta_A)/omega on average."""
    chk = small_run.tau_A_check
    assert chk["n"] == 199
    err = math.hypot(chk["measured_sem"], chk["stop_angle_err"])
    assert abs(chk["measured_mean"] - chk["stop_angle"]) < 3.0 * err
    assert abs(chk["paired_diff"]) < 3.0 * chk["paired_diff_sem"]
    # the paper's (theta_m - theta_r)/omega = 473.0 is excluded: the pile stops below theta_r at this omega
    assert chk["paper_z"] > 10.0
    assert small_run.phases["tau_A"].mean > chk["paper"]


def test_deterministic_reference_closed_form(small_run):
    """Without noise the loading is exactly (theta_m - theta_A)/omega."""
    det = small_run.deterministic
    assert det["tau_A"] == pytest.approx((DrumModel().theta_m - det["theta_A"]) / OMEGA, rel=1e-9)
    # with weak noise the phase means stay within a few standard errors of the noise-free cycle
    for name in ("tau_B", "tau_C", "tau_D"):
        ph = small_run.phases[name]
        assert abs(ph.mean - det[name]) < 4.0 * ph.sem + 1e-3 * det[name]


def test_to_dict_contract(small_run):
    """The JSON says what the avalanche table says: each phase's moments and quantiles as numpy computes
    them from the table, the fraction above the noise-free cycle, a tail fit inside the tau_D sample."""
    d = small_run.to_dict()
    json.dumps(d, allow_nan=False)  # JSON-safe: NaN became None
    assert (d["omega"], d["noise"], d["n_avalanches"]) == (OMEGA, D0, 200)
    tab = small_run.table
    assert len(tab) == 200
    for name in ("tau_A", "tau_B", "tau_C", "tau_D"):
        x = tab[name].to_numpy(float)
        x = x[np.isfinite(x)]
        s = d[name]
        assert s["n"] == x.size
        assert s["mean"] == pytest.approx(x.mean(), rel=1e-12)
        assert s["std"] == pytest.approx(x.std(ddof=1), rel=1e-12)
        assert s["median"] == pytest.approx(np.median(x), rel=1e-12)
        assert s["p99"] == pytest.approx(np.percentile(x, 99), rel=1e-12)
        assert (s["min"], s["max"]) == (x.min(), x.max())
        assert s["sem"] == pytest.approx(s["std"] / math.sqrt(x.size), rel=1e-12)
        assert d["frac_above_deterministic"][name] == pytest.approx(np.mean(x > d["deterministic"][name]), abs=1e-15)
    assert d["tau_A"]["n"] == 199  # the first loading did not start from a stop
    tail, tau_d = d["tail"], tab["tau_D"].to_numpy(float)
    assert tail["alpha"] == small_run.tail.alpha and tail["alpha"] > 1
    assert tau_d.min() <= tail["xmin"] <= tau_d.max()
    assert 0 <= tail["p_lognormal"] <= 1 and 0 <= tail["p_exponential"] <= 1
    assert tail["paper_p"] == 0.34
    assert tail["one_plus_one_over_p"] == pytest.approx(1 + 1 / 0.34)


def test_table_path_matches_simulation(small_run):
    again = analyse_statistics(table=small_run.table, noise=D0, scan=False, deterministic=False)
    assert again.omega == OMEGA
    for name in ("tau_A", "tau_B", "tau_C", "tau_D"):
        assert again.phases[name] == small_run.phases[name]
    assert again.tail.alpha == small_run.tail.alpha
    assert again.to_dict()["deterministic"] is None


# ----------------------------------------------------------------------------- tail fits on synthetic data
def test_tail_fit_recovers_pareto_exponent_and_xmin(rng):
    """Uniform body on [1, 5) and a Pareto tail p(x) ~ x^-2.5 from 5."""
    body = rng.uniform(1.0, 5.0, 2000)
    tail = 5.0 * (1.0 + rng.pareto(1.5, 3000))  # numpy's pareto is Lomax: density exponent a + 1
    f = tail_fit(np.concatenate([body, tail]), n_candidates=80)
    assert abs(f.alpha - 2.5) < 3.0 * f.sigma
    assert 4.0 < f.xmin < 8.0
    assert not f.fixed_xmin and len(f.xmin_candidates) == 80
    # the tail is a power law: it beats the exponential clearly
    assert f.R_exponential > 0 and f.p_exponential < 0.01


def test_tail_fit_steep_exponent_not_clipped(rng):
    """powerlaw's default alpha range stops at 3; a density ~ x^-4 must come out as 4."""
    x = 3.0 * (1.0 + rng.pareto(3.0, 5000))
    f = tail_fit(x)
    assert abs(f.alpha - 4.0) < 3.0 * f.sigma
    assert f.sigma == pytest.approx((f.alpha - 1.0) / math.sqrt(f.n_tail), rel=1e-9)


def test_likelihood_ratio_favours_lognormal(rng):
    x = rng.lognormal(3.0, 0.6, 5000)
    f = tail_fit(x, xmin=float(np.median(x)))
    assert f.fixed_xmin
    assert f.R_lognormal < 0 and f.p_lognormal < 0.01
    assert f.verdict.startswith("not a power law")
    # a lognormal steepens in log-log: the exponent drifts upward with the threshold
    scan = tail_scan(x)
    assert scan[-1].alpha - scan[0].alpha > 5.0 * math.hypot(scan[-1].sigma, scan[0].sigma)


def test_likelihood_ratio_favours_exponential(rng):
    x = rng.exponential(10.0, 5000)
    f = tail_fit(x, xmin=float(np.median(x)))
    assert f.R_exponential < 0 and f.p_exponential < 0.01
    # powerlaw fits the exponential's rate on the tail: 1/10
    assert f.exponential_lambda == pytest.approx(0.1, rel=0.1)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "table, match",
    [
        (pd.DataFrame({c: [] for c in ("tau_A", "tau_B", "tau_C", "tau_D")}), "empty"),
        (pd.DataFrame({"tau_A": [1.0], "tau_B": [1.0]}), "tau_C, tau_D"),
        ([1.0, 2.0], "DataFrame"),
    ],
)
def test_bad_table(table, match):
    with pytest.raises(ParameterError, match=match):
        phase_statistics(table)
    with pytest.raises(ParameterError, match=match):
        analyse_statistics(table=table, omega=OMEGA)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"noise": -1e-8}, "noise"),
        ({"omega": 0.0}, "omega"),
        ({"omega": float("nan")}, "omega"),
        ({"p": -0.3}, "p ="),
    ],
)
def test_bad_parameters(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        analyse_statistics(avalanches=5, **kwargs)


def test_table_omega_mismatch():
    t = hand_table()
    t["omega_B"] = 4.6e-4
    with pytest.raises(ParameterError, match="disagrees"):
        analyse_statistics(table=t, omega=3e-4)


def test_tail_fit_bad_input(rng):
    with pytest.raises(ParameterError, match="min_tail"):
        tail_fit(rng.exponential(1.0, 20))
    with pytest.raises(ParameterError, match="xmin"):
        tail_fit(rng.exponential(1.0, 500), xmin=100.0)
    with pytest.raises(ParameterError, match="xmin_range"):
        tail_fit(rng.exponential(1.0, 500), xmin_range=(2.0, 1.0))
    with pytest.raises(ParameterError, match="numbers"):
        tail_fit(["a", "b"])


# ----------------------------------------------------------------------------- figures
def test_figures_draw(small_run):
    from drumflow.plotting.statistics import plot_fig3, plot_fig4b

    fig = plot_fig3(small_run)
    assert len(fig.axes) == 4
    assert all(ax.get_xlabel() for ax in fig.axes)
    fig = plot_fig4b(small_run)
    assert len(fig.axes) == 4  # linear, semi-log, log-log, the x_min scan
    assert fig.axes[2].get_xscale() == "log" and fig.axes[1].get_yscale() == "log"
    fig.canvas.draw()
    # the log-log axis spans about a decade: more than one labelled tick
    labels = [t.get_text() for t in fig.axes[2].get_xticklabels() if t.get_text()]
    assert len(labels) >= 2, labels
    # the linear panel shows the bulk, not the far tail
    x = small_run.table["tau_D"].to_numpy(float)
    assert fig.axes[0].get_xlim()[1] <= np.quantile(x, 0.99)
    with pytest.raises(ParameterError):
        plot_fig3({"omega": 1})


def test_truncated_lognormal_fit_recovers_parameters_and_flags_power_law_limit(rng):
    from drumflow.analysis.statistics import fit_truncated_lognormal

    x = rng.lognormal(3.0, 0.5, 20000)
    f = fit_truncated_lognormal(x, 20.0)
    assert f["converged"] and not f["at_boundary"]
    assert f["mu"] == pytest.approx(3.0, abs=0.05) and f["sigma"] == pytest.approx(0.5, abs=0.03)
    # a pure power law: the best lognormal runs to its power-law limit (mu -> -inf, sigma -> inf)
    pl = 30.0 * (1.0 + rng.pareto(3.5, 5000))
    t = tail_fit(pl, xmin=30.0)
    assert t.lognormal_at_boundary or t.nested_p > 0.1
    assert "lognormal favoured" not in t.verdict
    if t.lognormal_at_boundary:
        assert not math.isfinite(t.R_lognormal)  # no (invalid) Vuong ratio against a boundary fit


def test_xmin_scan_verdict(rng):
    from drumflow.analysis.statistics import scan_verdict

    ln = rng.lognormal(3.0, 0.4, 5000)
    fits = tail_scan(ln)
    v = scan_verdict(fits)
    assert len(v["xmin"]) == len(fits) >= 4 and v["verdict"].startswith("not a power law")
