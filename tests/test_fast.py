"""The fast path: exact loading, integrator orders, noise on one Brownian path, thread
independence, and statistical equivalence with the fixed-step stochastic Heun."""

import importlib
import math
from pathlib import Path

import numba
import numpy as np
import pandas as pd
import pytest
from scipy import stats
from scipy.integrate import solve_ivp

import drumflow as df
from drumflow import _fastkernel as FK
from drumflow.fast import FastSteps, _fast_controls, chain_seeds, simulate_fast
from drumflow.model import ParameterError

M = df.DrumModel()


def simulate_fixed_chains(**kw):
    """The fixed-step reference on parallel chains: ``simulate(method="heun", chains=...)``."""
    kw.setdefault("chains", 64)
    return df.simulate(method="heun", **kw)


P = M.kernel_params()
W, D0 = 3e-4, 1e-8


def _kernel_run(omega, d0, n, steps=None, seed=0):
    """One chain of the compiled fast kernel, also for ``d0 = 0`` (which the public function refuses)."""
    Fc = _fast_controls(steps or FastSteps())
    Fc[FK.F_THR] = 0.1
    Fc[FK.F_FLOOR] = 1e-3
    Fc[FK.F_MAXSLIP] = 2e4
    Fc[FK.F_TMAX] = 1e12
    rows = np.full((n, FK.NROW), np.nan)
    outs = np.zeros((1, FK.NOUT))
    FK.run_fast(
        P, omega, d0, Fc, chain_seeds(seed, 1), rows, np.array([0, n]), np.array([0]), M.theta_r, outs,
        np.zeros(1, np.int64),
    )  # fmt: skip
    return pd.DataFrame(rows, columns=list(df.avalanches.KERNEL_COLUMNS)), outs[0]


# ---------------------------------------------------------------- exact loading
@pytest.mark.parametrize(
    ("mu", "lam"),
    [
        (489.0, 2.0e6),  # a loading from theta_A at omega = 3e-4, D0 = 1e-8: lam / mu ~ 4e3
        (3.0, 0.02),  # strong noise: lam / mu < 1, a long right tail
        (3e-6, 1e-10),  # the restart after a micro-slip just below theta_m
    ],
)
def test_inverse_gaussian_draws_follow_the_first_passage_law(mu, lam):
    """Against scipy's inverse Gaussian (``invgauss(mu/lam, scale=lam)``) and the closed-form moments."""
    x = FK.sample_ig(chain_seeds(7, 1)[0].copy(), mu, lam, 40000)
    ks = stats.kstest(x, stats.invgauss(mu / lam, scale=lam).cdf)
    assert ks.pvalue > 1e-3, ks
    sd = math.sqrt(mu**3 / lam)
    assert abs(x.mean() - mu) < 5 * sd / math.sqrt(x.size)
    assert np.all(x > 0)


def test_ziggurat_normals_are_standard_normal():
    """The kicks' normals (ziggurat): KS against N(0, 1), the variance (the noise's D0), the kurtosis and both tails."""
    x = FK.sample_normal(chain_seeds(13, 1)[0].copy(), 1_000_000)
    assert stats.kstest(x, "norm").pvalue > 1e-3
    assert abs(x.mean()) < 4e-3
    assert np.mean(x * x) == pytest.approx(1.0, abs=4 * math.sqrt(2e-6))
    assert np.mean(x**4) == pytest.approx(3.0, abs=4 * math.sqrt(96e-6))
    for cut in (2.0, FK._ZR, 4.0):  # inside the layers, the tail's start, in the tail
        p = 2 * stats.norm.sf(cut)
        assert np.mean(np.abs(x) > cut) == pytest.approx(p, abs=5 * math.sqrt(p / x.size))
        assert abs(np.mean(x > cut) - np.mean(x < -cut)) < 5 * math.sqrt(p / x.size)


def test_loading_time_is_the_first_passage_from_the_stop():
    """``tau_A`` is inverse Gaussian with mean ``L / omega`` and variance ``L D0 / omega^3``, ``L = theta_m - theta_A``."""
    run = simulate_fast(omega=W, noise=D0, avalanches=4000, seed=3, chains=1)
    a = run.avalanches
    L = M.theta_m - a["theta_A"].to_numpy()[:-1]
    tau = a["tau_A"].to_numpy()[1:]
    z = (tau - L / W) / np.sqrt(L * D0 / W**3)
    # tau_A also holds the slip time of the tiny micro-slips at onset (below the counting floor):
    # over 40 seeds the mean of z is +0.004 +- 0.0025, so it gets that much room beyond 4 s.e.
    assert abs(z.mean()) < 4 / math.sqrt(z.size) + 0.005
    assert z.std() == pytest.approx(1.0, abs=0.05)  # micro-slips at this drive are too small to count


# ---------------------------------------------------------------- the slip integrators
def _order(step, hs, y0=(0.9, 0.70), T=20.0):
    """Measured convergence order of one-step method ``step`` in slip, against a DOP853 reference.

    From ``(v, theta) = (0.9, 0.70)`` the pile relaxes onto the slow branch and slides on it:
    a smooth, mildly stiff problem (``|d f_v/d v| ~ 0.6``).
    """
    f = lambda t, y: list(FK.slip_rhs(y[0], y[1], W, P)[:2])  # noqa: E731
    with np.errstate(under="ignore"):  # scipy's smallest step at t = 0 underflows on purpose
        ref = solve_ivp(f, (0, T), y0, rtol=1e-13, atol=1e-15, method="DOP853").y[:, -1]
    errs = []
    for h in hs:
        v, th = y0
        for _ in range(round(T / h)):
            fv, ft, jv, jt, a21, a22, s, c = FK.slip_rhs(v, th, W, P)
            v, th = step(v, th, fv, ft, jv, jt, a21, a22, s, c, h)
        errs.append(math.hypot(v - ref[0], th - ref[1]))
    return np.polyfit(np.log(hs), np.log(errs), 1)[0]


def test_exponential_step_has_order_three():
    """``exprb32`` (Hochbruck, Ostermann & Schweitzer 2009) is of order 3."""

    def step(v, th, fv, ft, jv, jt, a21, a22, s, c, h):
        out = FK._exprb32_step(v, th, fv, ft, jv, jt, a21, a22, s, c, h, W, P)
        assert out[6]
        return out[0], out[1]

    assert 2.6 < _order(step, [0.25, 0.5, 1.0, 2.0]) < 3.4


def test_dormand_prince_step_has_order_five():
    K7 = np.empty((7, 2))

    def step(v, th, fv, ft, jv, jt, a21, a22, s, c, h):
        out = FK._dp_step(v, th, fv, ft, s, c, h, W, P, K7)
        return out[0], out[1]

    assert 4.6 < _order(step, [0.5, 1.0, 2.0]) < 6.2


def test_sine_and_cosine_shift_are_exact_to_rounding():
    th = 0.71
    for d in (1e-9, 3e-4, 0.019, 0.3):
        s, c = FK._sincos_shift(math.sin(th), math.cos(th), d)
        assert s == pytest.approx(math.sin(th + d), abs=2e-16)
        assert c == pytest.approx(math.cos(th + d), abs=2e-16)


def test_controller_power_is_accurate_and_safe():
    """The step-size factor's power from the float's bits: 0.1 % over the controller's range; 0 and NaN are safe."""
    for x in np.geomspace(1e-12, 1e12, 97):
        for e in (-0.1, -1.0 / 6.0, 2.0 / 3.0, 1.0):
            assert FK._fast_pow(x, e) == pytest.approx(x**e, rel=1.2e-3), (x, e)
    assert FK._step_factor(0.0, -0.2) == FK._GROW
    assert FK._step_factor(float("nan"), -0.2) == FK.DP.MIN_FACTOR
    assert FK._step_factor(float("inf"), -0.2) == FK.DP.MIN_FACTOR
    assert FK._step_factor(4.0, -0.2) == pytest.approx(FK._SAFETY * 2.0**-0.2, rel=1.2e-3)


def test_step_limits_of_the_splitting_are_applied():
    """``h_rise`` and ``h_slow`` bound the steps B -> C and the Dormand-Prince steps C -> D: shorter limits, more steps."""
    kw = dict(omega=W, noise=D0, avalanches=400, seed=2, chains=4)
    base = simulate_fast(**kw).metadata["steps_taken"]
    rise = simulate_fast(**kw, steps=FastSteps(h_rise=0.5)).metadata["steps_taken"]
    slow = simulate_fast(**kw, steps=FastSteps(h_slow=0.5)).metadata["steps_taken"]
    assert rise["B-C"] > base["B-C"] + 5 * 400 and abs(rise["C-D"] - base["C-D"]) < 0.05 * base["C-D"]
    assert slow["C-D"] > base["C-D"] + 5 * 400 and abs(slow["B-C"] - base["B-C"]) < 0.05 * base["B-C"]


def test_noise_free_events_agree_with_the_adaptive_solver():
    """With ``D0 = 0`` the kernel's avalanche is the deterministic one (Dormand-Prince at rtol 1e-12)."""
    for w in (3e-4, 4.6e-4):
        exact = df.simulate(omega=w, avalanches=3, rtol=1e-12, atol=1e-14).avalanches.iloc[2]
        got, _ = _kernel_run(w, 0.0, 3)
        for k in df.PHASES:
            assert got[k].iloc[2] == pytest.approx(exact[k], abs=0.01), (w, k)
        # the stop angle sets the next loading: theta_A to 1e-6
        assert got["theta_A"].iloc[2] == pytest.approx(exact["theta_A"], abs=1e-6)


def test_bridge_keeps_one_brownian_path():
    """A kick drawn over [0, 1], then refined to [0, a] by the bridge, and the rest: independent N(0, D0 a), N(0, D0 (1-a))."""
    st = chain_seeds(11, 1)[0].copy()
    sq, a, n = 1e-4, 0.3, 40000
    parts = np.empty((n, 2))
    for i in range(n):
        X, tf, R = FK._increment(st, sq, 0.0, 0.0, 0.0, 1.0)  # fresh, over [0, 1]
        Y, tf, R = FK._increment(st, sq, 0.0, tf, X, a)  # the part over [0, a]
        assert tf == 1.0 and R == pytest.approx(X - Y)
        parts[i] = Y, R
    cov = np.cov(parts.T) / sq**2
    se = math.sqrt(2 / n)
    assert cov[0, 0] == pytest.approx(a, abs=4 * se * a)
    assert cov[1, 1] == pytest.approx(1 - a, abs=4 * se * (1 - a))
    assert abs(cov[0, 1]) < 4 * math.sqrt(a * (1 - a) / n)


# ---------------------------------------------------------------- determinism and threads
def test_threads_do_not_change_results():
    kw = dict(omega=W, noise=D0, avalanches=600, seed=5, chains=8)
    one = simulate_fast(**kw, threads=1)
    n = numba.config.NUMBA_NUM_THREADS
    many = simulate_fast(**kw, threads=n)
    assert one.avalanches.equals(many.avalanches)
    assert one.n_steps == many.n_steps and one.n_microslips == many.n_microslips
    ref1 = simulate_fixed_chains(omega=W, noise=D0, avalanches=16, seed=5, chains=4, threads=1)
    refn = simulate_fixed_chains(omega=W, noise=D0, avalanches=16, seed=5, chains=4, threads=n)
    assert ref1.avalanches.equals(refn.avalanches)


def test_reproducible_and_seeded():
    kw = dict(omega=W, noise=D0, avalanches=100, chains=4)
    a = simulate_fast(**kw, seed=42).avalanches
    assert a.equals(simulate_fast(**kw, seed=42).avalanches)
    assert not a.equals(simulate_fast(**kw, seed=43).avalanches)
    ss = np.random.SeedSequence(42)
    assert simulate_fast(**kw, seed=ss).avalanches.equals(a)
    assert simulate_fast(**kw, seed=ss).avalanches.equals(a)  # the SeedSequence is not consumed


def test_table_contract():
    run = simulate_fast(omega=W, noise=D0, avalanches=203, seed=1, chains=10)
    a = run.avalanches
    assert list(a.columns) == list(df.COLUMNS) and len(a) == 203
    assert run.metadata["chain_rows"] == [21, 21, 21] + [20] * 7
    # only the run's own first avalanche has no loading time (the other chains burn one in)
    assert a["tau_A"].isna().sum() == 1 and np.isnan(a["tau_A"].iloc[0])
    assert (a[list(df.PHASES)].iloc[1:] > 0).all().all()
    assert (a["v_peak"] >= 0.1).all()
    # B is the exact first passage of theta_m, or (after a micro-slip that stopped at theta_m or
    # above, as the fixed-step kernel allows) the stop angle itself
    assert (a["theta_B"] == M.theta_m).mean() > 0.9
    assert (a["theta_B"] >= M.theta_m).all() and (a["theta_B"] - M.theta_m).max() < 1e-4
    assert (a["omega_B"] == W).all()
    assert run.regime == "intermittent" and run.samples is None
    assert run.t_final > a.groupby(np.repeat(np.arange(10), run.metadata["chain_rows"]))["t_B"].max().sum()
    d = run.to_dict()
    assert d["n_avalanches"] == 203 and d["avalanches"][0]["tau_A"] is None


def test_continuous_flow_is_reported_not_hung():
    run = simulate_fast(omega=5.5e-4, noise=D0, avalanches=50, seed=1, chains=2, max_slip=3000.0)
    assert run.regime == "continuous"
    assert run.metadata["chains_continuous"] == 2
    assert len(run.avalanches) < 50


# ---------------------------------------------------------------- the yardsticks
def test_heun_chains_are_the_single_trajectory_kernel():
    """No noise: every chain is the one trajectory, chains > 0 without their discarded first avalanche."""
    one = df.simulate(omega=W, avalanches=4, method="heun", dt=0.05).avalanches
    many = simulate_fixed_chains(omega=W, noise=0.0, avalanches=9, chains=3, dt=0.05).avalanches
    cols = [c for c in df.COLUMNS if c not in ("chain", "t_B")]
    assert list(many["chain"]) == [0, 0, 0, 1, 1, 1, 2, 2, 2]
    assert np.array_equal(many[many.chain == 0][cols].to_numpy(), one[cols].to_numpy()[:3], equal_nan=True)
    for c in (1, 2):
        assert np.array_equal(many[many.chain == c][cols].to_numpy(), one[cols].to_numpy()[1:4], equal_nan=True)


def test_baseline_is_the_heun_kernel(monkeypatch):
    """The benchmark's single-trajectory loop is ``simulate(method="heun")`` with the same seed, bit for bit."""
    # imported as the benchmark imports it (numba's cache keys on the module name)
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "benchmarks"))
    mod = importlib.import_module("baseline")
    rows, steps = mod.run_baseline(W, D0, 4, seed=9)
    ref = df.simulate(omega=W, noise=D0, avalanches=4, method="heun", dt=0.05, seed=9)
    assert np.array_equal(rows, ref.avalanches[list(mod.COLUMNS)].to_numpy(), equal_nan=True)
    assert steps == ref.n_steps


# ---------------------------------------------------------------- statistical equivalence (small sizes)
def _equivalent(fast, ref, k, n_se=4.0):
    x, y = fast[k].dropna().to_numpy(), ref[k].dropna().to_numpy()
    se_mean = math.hypot(x.std() / math.sqrt(x.size), y.std() / math.sqrt(y.size))
    assert abs(x.mean() - y.mean()) < n_se * se_mean, k
    se_sd = math.hypot(1 / math.sqrt(2 * x.size), 1 / math.sqrt(2 * y.size))
    assert abs(x.std() / y.std() - 1) < n_se * se_sd + 0.02, k
    assert stats.ks_2samp(x, y).pvalue > 1e-3, k


def test_statistics_match_the_fixed_step_reference():
    """omega = 3e-4, D0 = 1e-8: 8000 fast avalanches against 800 of the fixed-step Heun at dt = 0.01."""
    fast = simulate_fast(omega=W, noise=D0, avalanches=8000, seed=21).avalanches
    ref = simulate_fixed_chains(omega=W, noise=D0, avalanches=800, seed=22, dt=0.01, chains=16).avalanches
    for k in df.PHASES:
        _equivalent(fast, ref, k)


def test_microslips_and_strong_noise_match_the_reference():
    """Slow drive and strong noise (many micro-slips): counts and phases as with the fixed step dt = 0.005."""
    kw = dict(omega=5e-5, noise=1e-6)
    fast = simulate_fast(**kw, avalanches=4000, seed=1)
    ref = simulate_fixed_chains(**kw, avalanches=160, seed=2, dt=0.005, chains=8)
    m_f, m_r = fast.n_microslips / 4000, ref.n_microslips / 160
    assert m_f > 0.2
    assert abs(m_f - m_r) < 4 * math.sqrt(m_r / 160)
    for k in df.PHASES:
        _equivalent(fast.avalanches, ref.avalanches, k)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kw",
    [
        dict(omega=0.0),
        dict(omega=-1e-4),
        dict(noise=0.0),
        dict(noise=-1e-8),
        dict(avalanches=0),
        dict(avalanches=2.5),
        dict(chains=0),
        dict(threads=0),
        dict(threads=10**6),
        dict(burn_in=-1),
        dict(theta0=2.0),
        dict(seed=-3),
        dict(omega=None),
    ],
)
def test_bad_input_raises_parameter_error(kw):
    base = dict(omega=W, noise=D0, avalanches=10, seed=1)
    base.update(kw)
    with pytest.raises(ParameterError):
        simulate_fast(**base)


@pytest.mark.parametrize(
    "kw",
    [dict(rtol=0.0), dict(h_min=-1.0), dict(h_max=1e-4), dict(stability=4.0), dict(eta=float("nan")),
     dict(slow_v_weight=2.0), dict(fast_tol_factor=0.5), dict(h_rise=0.0), dict(h_slow=-1.0)],
)  # fmt: skip
def test_bad_step_control_raises_parameter_error(kw):
    with pytest.raises(ParameterError):
        FastSteps(**kw)


def test_fixed_chains_refuse_an_unstable_step():
    with pytest.raises(ParameterError):
        simulate_fixed_chains(omega=W, noise=D0, avalanches=2, dt=5.0)


def test_one_chain_is_one_trajectory():
    """``chains=1``: every row is chain 0, every loading starts from the previous row's stop."""
    run = df.simulate(omega=W, noise=D0, avalanches=300, seed=3, chains=1)
    a = run.avalanches
    assert run.metadata["method"] == "fast" and (a["chain"] == 0).all()
    assert a["tau_A"].isna().sum() == 1 and np.isnan(a["tau_A"].iloc[0])
    stop = (a["t_B"] + a["tau_B"] + a["tau_C"] + a["tau_D"]).to_numpy()
    assert np.allclose(a["t_B"].to_numpy()[1:] - a["tau_A"].to_numpy()[1:], stop[:-1], rtol=1e-12)
    many = df.simulate(omega=W, noise=D0, avalanches=300, seed=3, chains=6).avalanches
    assert sorted(set(many["chain"])) == list(range(6)) and many["tau_A"].isna().sum() == 1


@pytest.mark.parametrize(
    ("kw", "word"),
    [
        (dict(noise=D0, dt=0.05), "dt"),  # auto -> fast: the fast path has no fixed step
        (dict(noise=D0, rtol=1e-8), "rtol"),
        (dict(noise=D0, method="heun", rtol=1e-8), "rtol"),
        (dict(noise=D0, method="heun", atol=1e-9), "atol"),
        (dict(noise=D0, method="heun", steps=FastSteps()), "steps"),
        (dict(noise=0.0, dt=0.05), "dt"),
        (dict(noise=0.0, chains=4), "chains"),
        (dict(noise=0.0, threads=1), "threads"),
        (dict(noise=D0, chains=4, sample_every=1.0), "chains"),
        (dict(omega=0.0, noise=D0), "omega"),
        (dict(omega=-1e-4), "omega"),
    ],
)
def test_an_option_the_method_does_not_use_is_refused(kw, word):
    base = dict(omega=W, avalanches=10, seed=1)
    base.update(kw)
    with pytest.raises(ParameterError, match=word):
        df.simulate(**base)


# ---------------------------------------------------------------- simulate(method="fast")
def test_simulate_dispatches_to_the_fast_path():
    a = df.simulate(omega=W, noise=D0, avalanches=50, seed=4, method="fast")
    b = simulate_fast(omega=W, noise=D0, avalanches=50, seed=4)
    assert a.avalanches.equals(b.avalanches) and a.metadata["method"] == "fast"
    auto = df.simulate(omega=W, noise=D0, avalanches=50, seed=4)  # the default for noisy statistics
    assert auto.avalanches.equals(b.avalanches) and auto.metadata["method"] == "fast"
    assert "dt" not in auto.metadata and "rtol" not in auto.metadata and auto.metadata["chains"] == 50
    c = df.simulate(protocol=df.constant(W), noise=D0, avalanches=50, seed=4, method="fast")
    assert c.avalanches.equals(b.avalanches)


@pytest.mark.parametrize(
    "kw",
    [
        dict(noise=0.0),
        dict(protocol=df.ramp(3e-4, 4e-4, 1e-8), omega=None),
        dict(sample_every=1.0),
        dict(t_end=1e4, avalanches=None),
        dict(v0=0.5),
        dict(t0=5.0),
        dict(stop_on_continuous=False),
    ],
)
def test_simulate_fast_refuses_what_it_does_not_support(kw):
    base = dict(omega=W, noise=D0, avalanches=10, seed=1, method="fast")
    base.update(kw)
    with pytest.raises(ParameterError):
        df.simulate(**base)
