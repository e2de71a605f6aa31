"""The spatial drum's speed paths (parallel chains, the rk4 and adaptive noisy solvers, the progress
pauses) and its quenched disorder.

The chains are checked against the single-trajectory kernel called directly (bit for bit)
and against themselves on another number of threads; rk4 and adaptive against the
fixed-step Heun scheme and, at ``N = 2``, against the 0-D model's Heun kernel (statistics,
with bounds of a few standard errors that a biased scheme fails: without its onset-to-C
step limit the ``N = 2`` test fails on ``tau_B``), and rk4 pathwise against the exact path;
the disorder against the closed-form first onset of a surface loaded from rest. Every
kernel's mass conservation is in ``test_spatial.py``.
"""

import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import drumflow as df
from drumflow.model import ParameterError
from drumflow.spatial import COLUMNS, SpatialModel, simulate_spatial

W, D0 = 3e-4, 1e-8


def _direct_sde(sp: SpatialModel, avalanches: int, seed: int, method: str = "rk4") -> np.ndarray:
    """The rows of one trajectory from rest at theta_r, straight from a compiled fixed-step kernel."""
    from drumflow.spatial import _kernels as K

    n = sp.cells
    y = np.zeros(K.state_size(n))
    y[:n] = sp.heights(sp.model.theta_r)
    slip = np.zeros(n - 1, dtype=np.uint8)
    ever = np.zeros(n - 1, dtype=np.uint8)
    R = np.zeros(K.NREC)
    R[[K.R_T_LASTA, K.R_T_B]] = np.nan
    R[K.R_J_B] = -1
    R[K.R_NEXT_SAMPLE] = np.inf
    Cc = np.zeros(K.NCTRL)
    Cc[[K.C_TSTOP, K.C_TPAUSE]] = np.inf
    Cc[K.C_MAXSLIP] = max(2e4, 20.0 / sp.model.rho)
    dt = {"heun": 0.05, "rk4": 0.2}[method]
    Cc[K.C_THR], Cc[K.C_FLOOR], Cc[K.C_NTARGET], Cc[K.C_DT] = 0.1, 1e-3, avalanches, dt
    # the drive's noise: one increment of variance D0 dt for all; local: D0 (N - 1) dt on each interface
    Cc[K.C_COMMON] = 1.0 if sp.noise_mode == "drive" else 0.0
    Cc[K.C_D0] = D0 if sp.noise_mode == "drive" else D0 * (n - 1)
    rows = np.empty((avalanches, K.NROW))
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))
    pt, pw = np.zeros(1), np.full(1, W)
    args = (sp.model.kernel_params(), pt, pw, y, slip, ever, R, Cc, rows, np.empty((1, 3 * n)), rng, np.zeros((0, 4)))
    args += (sp.surface_params(), np.zeros((n - 1, K.NIV)), np.empty((1 << 14, K.NSLIP)))
    status = {"heun": K.run_sde, "rk4": K.run_sde_rk4}[method](*args)
    assert status == K.STATUS_TARGET
    return rows[: int(R[K.R_N_ROWS])]


# ------------------------------------------------------------------ chains
@pytest.mark.parametrize("mode", ["drive", "local"])
@pytest.mark.parametrize("method", [None, "heun", "rk4"])
def test_one_chain_is_the_single_trajectory_bit_for_bit(method, mode):
    # None: the default noisy method is rk4 at dt = 0.2
    sp = SpatialModel(cells=8, kappa=0.2, noise_mode=mode)
    run = simulate_spatial(sp, omega=W, noise=D0, avalanches=25, seed=11, **({"method": method} if method else {}))
    ref = _direct_sde(sp, 25, 11, method or "rk4")
    assert list(run.avalanches.columns) == list(COLUMNS)
    assert np.array_equal(run.avalanches[list(COLUMNS[:-1])].to_numpy(), ref, equal_nan=True)
    assert (run.avalanches["chain"] == 0).all()


def test_chains_do_not_depend_on_the_threads_and_chain_0_is_the_single_run():
    sp = SpatialModel(cells=12)
    a = simulate_spatial(sp, omega=W, noise=D0, avalanches=30, seed=4, chains=5, threads=1)
    b = simulate_spatial(sp, omega=W, noise=D0, avalanches=30, seed=4, chains=5, threads=2)
    pd.testing.assert_frame_equal(a.avalanches, b.avalanches)
    assert a.n_steps == b.n_steps and a.t_final == b.t_final and a.n_microslips == b.n_microslips
    assert a.metadata["chain_regimes"] == ["intermittent"] * 5 and 0 < a.sliding_time < a.t_final
    tab = a.avalanches
    assert tab["chain"].tolist() == sorted(tab["chain"].tolist()) and a.metadata["chain_rows"] == [6] * 5
    # chain 0 continues the run's own stream: its rows are the first rows of the single trajectory
    single = simulate_spatial(sp, omega=W, noise=D0, avalanches=6, seed=4).avalanches
    pd.testing.assert_frame_equal(tab[tab["chain"] == 0].reset_index(drop=True), single)
    # the other chains are other trajectories, burnt in: no first row with an undefined tau_A
    firsts = tab.groupby("chain")["t_B"].first().to_numpy()
    assert len(set(firsts)) == 5
    assert tab[tab["chain"] > 0]["tau_A"].notna().all()


class _Bar:
    """A stand-in for the terminal's progress bar: records what it was told."""

    def __init__(self):
        self.seen, self.closed = [], False

    def update_to(self, x):
        self.seen.append(x)

    def close(self):
        self.closed = True


@pytest.mark.parametrize(
    "kwargs",
    [
        {"noise": D0, "avalanches": 12, "seed": 4, "chains": 3, "threads": 2},
        {"noise": D0, "avalanches": 6, "seed": 4, "method": "adaptive"},
        {"noise": D0, "avalanches": 6, "seed": 4, "method": "rk4", "chains": 2},
        {"noise": D0, "t_end": 3e3, "seed": 4, "sample_every": 7.0, "method": "rk4"},
        {"noise": D0, "t_end": 3e3, "seed": 4, "sample_every": 7.0},
        {"avalanches": 6},
        {"t_end": 3e3, "sample_every": 7.0},
    ],
)
def test_progress_pauses_leave_the_run_unchanged(monkeypatch, kwargs):
    import importlib

    S = importlib.import_module("drumflow.simulation")  # the module (the package exports the function)
    SS = importlib.import_module("drumflow.spatial.simulate")

    sp = SpatialModel(cells=6)
    plain = simulate_spatial(sp, omega=W, **kwargs)
    bars = []
    monkeypatch.setattr(S, "_progress", lambda *a: bars.append(_Bar()) or bars[-1])
    monkeypatch.setattr(SS, "PROGRESS_EVERY", 37.0)  # many pauses, some inside avalanches
    shown = simulate_spatial(sp, omega=W, progress=True, **kwargs)
    pd.testing.assert_frame_equal(plain.avalanches, shown.avalanches)
    assert plain.t_final == shown.t_final and plain.n_steps == shown.n_steps
    if "sample_every" in kwargs:
        assert plain.profiles.equals(shown.profiles)
    (bar,) = bars
    assert bar.closed and len(bar.seen) > 20 and bar.seen == sorted(bar.seen)
    # the bar ends at the table's size, or at the time reached
    assert bar.seen[-1] == pytest.approx(len(shown.avalanches) if "avalanches" in kwargs else shown.t_final)


def test_chains_seed_from_the_spawned_children():
    sp = SpatialModel(cells=6)
    ss = np.random.SeedSequence(9)
    a = simulate_spatial(sp, omega=W, noise=D0, avalanches=6, seed=ss, chains=3, burn_in=0).avalanches
    child = ss.spawn(3)[2]
    c = simulate_spatial(sp, omega=W, noise=D0, avalanches=2, seed=child).avalanches
    pd.testing.assert_frame_equal(
        a[a["chain"] == 2].drop(columns="chain").reset_index(drop=True), c.drop(columns="chain")
    )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"chains": 0}, "chains"),
        ({"chains": 2.0}, "chains"),
        ({"chains": 9}, "chains = 9 must be <= avalanches"),
        ({"threads": 0}, "threads"),
        ({"burn_in": -1}, "burn_in"),
        ({"method": "euler"}, "method"),
        ({"method": "dopri5"}, "needs noise = 0"),
        ({"chains": 2, "sample_every": 5.0}, "sample_every"),
        ({"method": "adaptive", "atol": 0.0}, "atol"),
        ({"method": "heun", "rtol": 1e-3}, "rtol/atol"),
    ],
)
def test_bad_speed_arguments(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        simulate_spatial(SpatialModel(cells=4), omega=W, noise=D0, avalanches=8, seed=1, **kwargs)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "drumflow", *args], capture_output=True, text=True)


@pytest.mark.parametrize(
    ("extra", "word"),
    [(["--chains", "0"], "--chains"), (["--threads", "0"], "--threads"), (["--chains", "9"], "--chains")],
)
def test_cli_bad_chains_are_one_line_and_exit_2(extra, word):
    r = _cli("spatial", "simulate", "--cells", "4", "--omega", "3e-4", "--noise", "1e-8", "-n", "4", *extra)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and word in r.stderr


def test_cli_chains_write_the_chain_column(tmp_path):
    out = tmp_path / "t.csv"
    args = ["spatial", "simulate", "--cells", "6", "--omega", "3e-4", "--noise", "1e-8", "-n", "4", "--seed", "2"]
    r = _cli(*args, "--chains", "2", "--threads", "1", "--method", "adaptive", "--out", str(out))
    assert r.returncode == 0, r.stderr
    from drumflow.io import read_table

    tab, meta = read_table(out)
    assert sorted(tab["chain"].tolist()) == [0, 0, 1, 1] and meta["method"] == "adaptive" and meta["chains"] == 2


def test_noise_free_runs_have_one_chain():
    with pytest.raises(ParameterError, match="noise-free"):
        simulate_spatial(SpatialModel(cells=4), omega=W, avalanches=8, chains=2)
    with pytest.raises(ParameterError, match="needs noise > 0"):
        simulate_spatial(SpatialModel(cells=4), omega=W, avalanches=8, method="adaptive")


# ------------------------------------------------------------------ the adaptive solver
def _z(x: np.ndarray, y: np.ndarray) -> float:
    return (x.mean() - y.mean()) / math.sqrt(x.var(ddof=1) / x.size + y.var(ddof=1) / y.size)


def _assert_same_statistics(a, b, names, *, z, spread, ks=False):
    """Each column of tables ``a`` and ``b``: means within ``z`` standard errors, the ratio of the spreads in
    ``spread``, and with ``ks`` a two-sample KS p above 1e-4 (not for the discrete ``n_slipped``: ties)."""
    for name in names:
        x, y = a[name].dropna().to_numpy(), b[name].dropna().to_numpy()
        assert abs(_z(x, y)) < z, name
        assert spread[0] < x.std() / y.std() < spread[1], name
        if ks and name != "n_slipped":
            assert stats.ks_2samp(x, y).pvalue > 1e-4, name


def test_adaptive_at_two_cells_has_the_0d_statistics():
    # N = 2 is the paper's model: the 0-D fast path (exact loading, its own slip integrator) is an
    # independent reference. 8000 avalanches: the 0.18 % excess of tau_B without the onset-to-C
    # step limit is then about 4.6 standard errors (measured against Heun: 7.2 at 2e4), so this bound fails that
    # scheme. Two chains, one a core.
    a = simulate_spatial(
        SpatialModel(cells=2), omega=W, noise=D0, avalanches=8000, seed=21, method="adaptive", chains=2
    )
    b = df.simulate(df.DrumModel(), omega=W, noise=D0, avalanches=8000, seed=22).avalanches
    # fewer than half the steps of Heun at dt = 0.05 over the same simulated time
    assert a.n_steps < 0.5 * a.t_final / 0.05
    _assert_same_statistics(
        a.avalanches, b, ("tau_A", "tau_B", "tau_C", "tau_D", "theta_A"), z=3.5, spread=(0.95, 1.05)
    )


def test_adaptive_matches_the_fixed_step_scheme_at_eight_cells():
    sp = SpatialModel(cells=8)
    a = simulate_spatial(sp, omega=W, noise=D0, avalanches=1500, seed=31, method="adaptive", chains=4)
    b = simulate_spatial(sp, omega=W, noise=D0, avalanches=1500, seed=32, chains=4, method="heun")
    assert a.n_steps < 0.75 * b.n_steps  # the point of the adaptive steps (0.56 measured)
    _assert_same_statistics(
        a.avalanches,
        b.avalanches,
        ("duration", "size", "v_peak", "tau_A", "n_slipped"),
        z=4,
        spread=(0.9, 1.1),
        ks=True,
    )


# ------------------------------------------------------------------ RK4 on the noise's linear path
def test_rk4_at_two_cells_has_the_0d_statistics():
    # the 0-D fast path (exact loading, adaptive slip steps) as the reference, rk4 at its default
    # dt = 0.2 (the noise path is linear inside a step, so the onset's noise-driven start, tau_B, is
    # what could move); two chains, one a core
    a = simulate_spatial(SpatialModel(cells=2), omega=W, noise=D0, avalanches=8000, seed=23, method="rk4", chains=2)
    b = df.simulate(df.DrumModel(), omega=W, noise=D0, avalanches=8000, seed=24).avalanches
    # rk4 takes 4x fewer steps than Heun at its dt = 0.05 over the same simulated time
    assert a.metadata["dt"] == 0.2 and a.n_steps < 0.3 * a.t_final / 0.05
    _assert_same_statistics(
        a.avalanches, b, ("tau_A", "tau_B", "tau_C", "tau_D", "theta_A", "v_peak"), z=3.5, spread=(0.96, 1.04)
    )


def test_rk4_matches_the_heun_scheme_at_eight_cells():
    sp = SpatialModel(cells=8)
    a = simulate_spatial(sp, omega=W, noise=D0, avalanches=1500, seed=33, method="rk4", chains=4)
    b = simulate_spatial(sp, omega=W, noise=D0, avalanches=1500, seed=34, method="heun", chains=4)
    assert a.n_steps < 0.3 * b.n_steps
    _assert_same_statistics(
        a.avalanches,
        b.avalanches,
        ("duration", "size", "v_peak", "tau_A", "n_slipped"),
        z=4,
        spread=(0.9, 1.1),
        ks=True,
    )


def _advance(sp, y, slip, R, kernel, dt, t_span, d0=1e-40):
    """Run ``kernel`` from the kernel state ``y, slip, R`` (in place) for ``t_span``; the angles at the end."""
    from drumflow.spatial import _kernels as K

    n = sp.cells
    R[K.R_N_ROWS] = 0
    Cc = np.zeros(K.NCTRL)
    Cc[K.C_TSTOP], Cc[K.C_TPAUSE], Cc[K.C_MAXSLIP], Cc[K.C_NTARGET] = R[K.R_T] + t_span, np.inf, np.inf, np.inf
    Cc[K.C_THR], Cc[K.C_FLOOR], Cc[K.C_DT], Cc[K.C_D0] = 0.1, 1e-3, dt, d0
    Cc[K.C_RTOL], Cc[K.C_ATOL], Cc[K.C_HMAX], Cc[K.C_HMIN] = 1e-12, 1e-14, 1e3, 1e-12
    Cc[K.C_JV] = sp.model.fast_jacobian_bound()
    args = [sp.model.kernel_params(), np.zeros(1), np.full(1, W), y, slip, np.zeros(n - 1, np.uint8), R, Cc]
    args += [np.empty((10000, K.NROW)), np.empty((1, 3 * n))]
    logs = (np.zeros((n - 1, K.NIV)), np.empty((1 << 16, K.NSLIP)))
    if kernel is K.run_det:
        R[K.R_H] = 1e-3
        kernel(*args, np.zeros((0, 4)), sp.surface_params(), *logs)
    else:
        kernel(*args, np.random.default_rng(0), np.zeros((0, 4)), sp.surface_params(), *logs)
    return np.arcsin((y[: n - 1] - y[1:n]) / sp.spacing)


def test_rk4_at_four_times_the_step_is_closer_to_the_exact_path_than_heun():
    # pathwise, noise off, over 50 time units of a whole-surface slip of N = 32 (stops and onsets
    # among the 31 interfaces): the exact path is the noise-free Dormand-Prince kernel at rtol 1e-12,
    # which cuts its steps at every event. Measured: rk4 at 0.2 is 12-18x closer than heun at 0.05 here
    # (2.5x at N = 64 for a first version with linear events), and without rk_events' return of the
    # backward flux after a stop it is farther than heun (8.8e-5 against 7.7e-5 here): this test then fails
    from drumflow.spatial import _kernels as K

    sp = SpatialModel(cells=32)
    y = np.zeros(K.state_size(sp.cells))
    y[: sp.cells] = sp.heights(sp.model.theta_r)
    slip = np.zeros(sp.cells - 1, np.uint8)
    R = np.zeros(K.NREC)
    R[[K.R_T_LASTA, K.R_T_B]] = np.nan
    R[K.R_J_B], R[K.R_NEXT_SAMPLE] = -1, np.inf
    _advance(sp, y, slip, R, K.run_sde, 0.05, 3000.0, d0=D0)  # a noisy history up to t = 3000
    assert slip.sum() > 10
    err, ref = {}, None
    for kernel, dt in ((K.run_det, 0.0), (K.run_sde, 0.05), (K.run_sde_rk4, 0.2), (K.run_sde_rk4, 0.1)):
        th = _advance(sp, y.copy(), slip.copy(), R.copy(), kernel, dt, 50.0)
        if ref is None:
            ref = th
        else:
            err[(kernel.__name__, dt)] = np.abs(th - ref).max()
    assert err[("run_sde_rk4", 0.2)] < err[("run_sde", 0.05)], err
    assert err[("run_sde_rk4", 0.1)] < 0.25 * err[("run_sde_rk4", 0.2)], err


# ------------------------------------------------------------------ quenched disorder of theta_m
def test_no_disorder_is_the_uniform_surface():
    sp = SpatialModel(cells=6)
    assert not sp.disordered and sp.disorder_table().shape == (0, 4)
    assert np.all(sp.theta_m_values() == sp.model.theta_m)
    assert "theta_m_spread" not in sp.params()


def test_disordered_onset_is_the_weakest_interface_at_the_loading_time():
    # from rest at theta_r the rotation turns every interface at exactly omega, so the first
    # onset is the interface of the lowest threshold, at (min theta_m_j - theta_r) / omega
    sp = SpatialModel(cells=10, theta_m_spread=0.05, disorder_seed=4)
    th = sp.theta_m_values()
    assert np.ptp(th) > 0.05 and np.all(np.abs(th - sp.model.theta_m) <= 0.05)
    t_on = (th.min() - sp.model.theta_r) / W
    before = simulate_spatial(sp, omega=W, t_end=t_on * (1 - 1e-6))
    after = simulate_spatial(sp, omega=W, t_end=t_on * (1 + 1e-5))
    assert not before.sliding_final.any()
    assert np.flatnonzero(after.sliding_final).tolist() == [int(np.argmin(th))]


@pytest.mark.parametrize(("spread", "match"), [(-0.1, "theta_m_spread"), (0.8, "outside"), (0.6, "c = ")])
def test_bad_disorder(spread, match):
    with pytest.raises(ParameterError, match=match):
        SpatialModel(cells=4, theta_m_spread=spread)
