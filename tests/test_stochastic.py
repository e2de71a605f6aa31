"""The stochastic Heun kernel: measured strong order, converged default step, noise statistics."""

import numpy as np
import pytest

import drumflow as df
from drumflow import DrumModel
from drumflow import _kernels as K
from drumflow.defaults import DEFAULT_DT

M = DrumModel()
P = M.kernel_params()
PT = np.array([0.0])
PW = np.array([3e-4])


def strong_errors(d0, n_paths=120, horizon=20.0, n_fine=2**13, factors=(8, 16, 32, 64, 128), seed=7):
    """Mean |X_h(T) - X_ref(T)| over Brownian paths shared between all steps h.

    Start on the slow manifold (v = 1, theta = 0.72): for T = 20 the pile slides
    throughout (a slip), so no stick/slip switch is crossed.
    """
    rng = np.random.default_rng(seed)
    hf = horizon / n_fine
    errs = np.zeros(len(factors))
    for _ in range(n_paths):
        dw = np.sqrt(d0 * hf) * rng.standard_normal(n_fine)
        v_ref, th_ref = K.heun_path(P, PT, PW, 0.0, 1.0, 0.72, hf, dw)
        assert v_ref > 0.5
        for j, f in enumerate(factors):
            v, th = K.heun_path(P, PT, PW, 0.0, 1.0, 0.72, hf * f, dw.reshape(-1, f).sum(axis=1))
            errs[j] += np.hypot(v - v_ref, th - th_ref) / n_paths
    return hf * np.array(factors), errs


def test_strong_order_one_for_additive_noise():
    """Theory: Heun with additive noise converges with strong order 1 (Kloeden & Platen, section 11)."""
    h, e = strong_errors(1e-4)
    order = np.polyfit(np.log(h), np.log(e), 1)[0]
    assert 0.85 < order < 1.25, order


def test_deterministic_order_two():
    """With D0 = 0 the same step is the explicit trapezoidal rule, of order 2."""
    h, e = strong_errors(0.0, n_paths=1)
    order = np.polyfit(np.log(h), np.log(e), 1)[0]
    assert 1.8 < order < 2.2, order


def test_zero_noise_heun_converges_to_dopri():
    exact = df.simulate(omega=3e-4, avalanches=2).avalanches.iloc[1]
    errs = []
    for dt in (0.1, 0.05, 0.025):
        r = df.simulate(omega=3e-4, avalanches=2, method="heun", dt=dt).avalanches.iloc[1]
        errs.append(max(abs(r[k] - exact[k]) for k in ("tau_A", "tau_B", "tau_C", "tau_D")))
    assert errs[0] > errs[1] > errs[2]
    # at the default step the bias is a tiny fraction of the noisy spread (std of tau_B ~ 0.75 at D0 = 1e-8)
    assert errs[1] < 5e-3


@pytest.mark.slow
def test_default_dt_converged():
    """Phase statistics at the default dt agree with dt/4 within their statistical errors."""
    n = 600
    a = df.simulate(omega=3e-4, noise=1e-8, avalanches=n, seed=11, method="heun", dt=DEFAULT_DT).avalanches
    b = df.simulate(omega=3e-4, noise=1e-8, avalanches=n, seed=12, method="heun", dt=DEFAULT_DT / 4).avalanches
    for k in df.PHASES:
        x, y = a[k].dropna(), b[k].dropna()
        se = np.hypot(x.std() / np.sqrt(x.size), y.std() / np.sqrt(y.size))
        assert abs(x.mean() - y.mean()) < 4 * se, k
        assert x.std() == pytest.approx(y.std(), rel=0.2), k


def test_loading_time_statistics():
    """Loading is Brownian motion with drift omega and variance D0 per unit time from theta_A to theta_m:
    its first-passage time is inverse Gaussian with mean L / omega and variance L D0 / omega^3."""
    w, d0 = 3e-4, 1e-8
    run = df.simulate(omega=w, noise=d0, avalanches=800, seed=3, method="heun")
    a = run.avalanches
    L = M.theta_m - a["theta_A"].to_numpy()[:-1]  # each loading starts at the previous stop
    tau = a["tau_A"].to_numpy()[1:]
    pred_mean = L / w
    resid = tau - pred_mean
    sd = np.sqrt(L * d0 / w**3)
    assert abs(resid.mean()) < 4 * sd.mean() / np.sqrt(resid.size)
    # standardised residuals have unit variance (micro-slips, if any, add a little)
    assert np.std(resid / sd) == pytest.approx(1.0, abs=0.1)


def test_noise_invariants():
    run = df.simulate(omega=3e-4, noise=1e-7, avalanches=20, seed=5, sample_every=0.25)
    s = run.samples
    assert (s["v"] >= 0).all()
    assert (s["v"] == 0).any()
    # with noise the angle also fluctuates during stick, but never far above theta_m
    assert s.loc[s["v"] == 0, "theta"].max() < M.theta_m + 0.01
    a = run.avalanches
    assert (a["v_peak"] >= 0.1).all()
    assert np.all(np.abs(a["theta_B"] - M.theta_m) < 1e-12)


def test_microslips_counted_and_merged():
    # strong noise at slow drive: theta jitters across theta_m before the avalanche
    run = df.simulate(omega=5e-5, noise=1e-6, avalanches=30, seed=2, method="heun")
    assert run.n_microslips > 0
    assert (run.avalanches["v_peak"] > 0.1).all()
    a = run.avalanches
    # loading still spans from stop to onset: tau_A > (theta_m - theta_A) / omega minus a few noise widths
    assert (a["tau_A"].iloc[1:] > 0).all()


@pytest.mark.parametrize("method", ["heun", "fast"])
def test_reproducible(method):
    kw = dict(omega=3e-4, noise=1e-8, avalanches=50, method=method)
    a = df.simulate(**kw, seed=42).avalanches
    b = df.simulate(**kw, seed=42).avalanches
    c = df.simulate(**kw, seed=43).avalanches
    assert a.equals(b)
    assert not a.equals(c)
    # SeedSequence and int seeds are the same stream
    d = df.simulate(**kw, seed=np.random.SeedSequence(42)).avalanches
    assert a.equals(d)


def test_chunking_does_not_change_results():
    """The t_end mode returns to Python every 1% of the time span; the numbers are the same."""
    a = df.simulate(omega=3e-4, noise=1e-8, t_end=20000.0, seed=9).avalanches
    b = df.simulate(omega=3e-4, noise=1e-8, avalanches=len(a), seed=9, method="heun").avalanches
    assert a.equals(b)
