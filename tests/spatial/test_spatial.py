"""The spatial drum: N = 2 is the paper's model, mass is conserved, the steady S profile, bad input."""

import math
import subprocess
import sys

import numpy as np
import pytest

import drumflow as df
from drumflow.model import ParameterError
from drumflow.spatial import COLUMNS, SpatialModel, simulate_spatial, steady_profile
from drumflow.spatial.simulate import default_method, default_step, heun_step_limit, step_limit

PHASE_COLUMNS = ["t_B", "tau_A", "tau_B", "tau_C", "tau_D", "theta_B", "theta_A", "v_peak", "omega_B"]
EPS = np.finfo(float).eps


# ------------------------------------------------------------------ N = 2 is the 0-D model
@pytest.mark.parametrize("omega", [3e-4, 4.6e-4])
def test_two_cells_deterministic_is_the_paper_model(omega):
    a = simulate_spatial(SpatialModel(cells=2), omega=omega, avalanches=8).avalanches
    b = df.simulate(df.DrumModel(), omega=omega, avalanches=8).avalanches
    assert len(a) == len(b) == 8
    x, y = a[PHASE_COLUMNS].to_numpy(), b[PHASE_COLUMNS].to_numpy()
    assert np.array_equal(np.isnan(x), np.isnan(y))
    ok = np.isfinite(y)
    assert np.max(np.abs(x[ok] - y[ok]) / np.abs(y[ok])) < 1e-6
    # the spatial columns of a single interface
    assert (a["j_B"] == 0).all() and (a["n_slipped"] == 1).all()
    assert np.allclose(a["duration"], a["tau_B"] + a["tau_C"] + a["tau_D"], rtol=1e-12)


def test_two_cells_under_a_ramp_is_the_paper_model():
    proto = df.ramp(3e-4, 4.5e-4, rate=2e-8)
    a = simulate_spatial(SpatialModel(cells=2), protocol=proto).avalanches
    b = df.simulate(df.DrumModel(), protocol=proto).avalanches
    assert len(a) == len(b) >= 5
    x, y = a[PHASE_COLUMNS].to_numpy(), b[PHASE_COLUMNS].to_numpy()
    ok = np.isfinite(y)
    assert np.max(np.abs(x[ok] - y[ok]) / np.abs(y[ok])) < 1e-6


def test_two_cells_size_is_the_mass_moved():
    # N = 2: l cos(theta) dtheta = -2 q dt + omega l cos(theta) dt, so the mass carried is
    # (l/2) (sin theta_B - sin theta_A) + (omega l / 2) int cos(theta) dt over the avalanche (bounded)
    sp = SpatialModel(cells=2)
    tab = simulate_spatial(sp, omega=3e-4, avalanches=3).avalanches
    drop = 0.5 * sp.spacing * (np.sin(tab["theta_B"]) - np.sin(tab["theta_A"]))
    rot = 0.5 * sp.spacing * 3e-4 * tab["duration"]
    assert np.all(tab["size"] > drop) and np.all(tab["size"] < drop + rot)


def test_two_cells_noisy_has_the_paper_statistics():
    a = simulate_spatial(SpatialModel(cells=2), omega=3e-4, noise=1e-8, avalanches=400, seed=3).avalanches
    b = df.simulate(df.DrumModel(), omega=3e-4, noise=1e-8, avalanches=400, seed=4, method="heun").avalanches
    for name in ("tau_A", "tau_B", "tau_C", "tau_D", "theta_A"):
        x, y = a[name].dropna().to_numpy(), b[name].dropna().to_numpy()
        se = math.sqrt(x.var(ddof=1) / x.size + y.var(ddof=1) / y.size)
        assert abs(x.mean() - y.mean()) < 4 * se, name
        assert 0.8 < x.std() / y.std() < 1.25, name


# ------------------------------------------------------------------ mass
@pytest.mark.parametrize(("noise", "method"), [(0.0, None), (1e-8, "rk4"), (1e-8, "heun"), (1e-8, "adaptive")])
def test_mass_is_conserved_to_round_off(noise, method):
    # every kernel, and its profile samples (rk4's come from its interpolant, the others' from theirs)
    sp = SpatialModel(cells=16)
    kw = {"seed": 2, "method": method} if noise else {}
    run = simulate_spatial(sp, omega=3e-4, noise=noise, t_end=1.5e4, sample_every=50.0, **kw)
    assert run.n_avalanches >= 3
    hmax = np.abs(run.profiles["h"]).max().item()
    bound = 10 * EPS * hmax * math.sqrt(sp.cells * max(run.n_steps, 1))
    assert abs(run.mass_final - run.mass_initial) < bound
    assert np.all(np.abs(run.profiles["mass"].to_numpy() - run.mass_initial) < bound)
    # the mass carried is large: conservation is not trivial
    assert run.avalanches["size"].sum() > 1e6 * bound


# ------------------------------------------------------------------ the steady S profile
@pytest.mark.parametrize(("cells", "omega"), [(2, 6e-4), (6, 3e-3), (8, 4e-3)])
def test_steady_continuous_flow_matches_the_mass_balance_prediction(cells, omega):
    sp = SpatialModel(cells=cells)
    pred = steady_profile(sp, omega)
    run = simulate_spatial(sp, omega=omega, t_end=6e4, stop_on_continuous=False)
    assert run.regime == "continuous" and run.sliding_final.all()
    assert np.max(np.abs(run.theta_final - pred["theta"])) < 1e-8
    assert np.max(np.abs(run.v_final - pred["v"])) < 1e-8
    th = pred["theta"]
    assert np.allclose(th, th[::-1], atol=1e-12)  # symmetric
    half = th[: (len(th) + 1) // 2]
    if cells > 2:
        assert np.all(np.diff(half) > 0)  # steeper towards the centre: the S


def test_steady_profile_at_two_cells_is_the_papers_eq5():
    m = df.DrumModel()
    th = steady_profile(SpatialModel(cells=2), 6e-4)["theta"][0]
    v = 6e-4 / (m.rho * math.tan(th))
    assert abs(math.sin(th) - float(m.friction(th, v))) < 1e-13


def test_the_flux_grows_linearly_from_the_walls():
    from drumflow.spatial.steady import steady_flux

    sp = SpatialModel(cells=9)
    q = steady_flux(sp, 1e-3, 0.0)  # a flat surface: X_i = i l, q_j = omega l (j+1)(N-1-j)/2
    j = np.arange(8)
    assert np.allclose(q, 1e-3 * sp.spacing * (j + 1) * (8 - j) / 2)


# ------------------------------------------------------------------ avalanches of many interfaces
def test_spatial_table_is_consistent():
    sp = SpatialModel(cells=12)
    run = simulate_spatial(sp, omega=3e-4, noise=1e-8, avalanches=20, seed=5, sample_every=20.0)
    tab = run.avalanches
    assert list(tab.columns) == list(COLUMNS)
    assert (tab["j_first"] <= tab["j_B"]).all() and (tab["j_B"] <= tab["j_last"]).all()
    assert ((tab["n_slipped"] >= 1) & (tab["n_slipped"] <= tab["j_last"] - tab["j_first"] + 1)).all()
    assert (tab["v_peak"] >= 0.1).all() and (tab["size"] > 0).all() and (tab["duration"] > 0).all()
    ds = run.profiles
    assert ds["h"].shape[1] == 12 and ds["v"].shape[1] == 11 and float(ds["v"].min()) >= 0.0


def test_deterministic_many_cells_and_coupling_run():
    sp = SpatialModel(cells=8, kappa=0.5)
    th0 = sp.model.theta_r + 0.02 * np.sin(np.arange(7))
    run = simulate_spatial(sp, omega=3e-4, avalanches=4, theta0=th0)
    assert run.n_avalanches == 4 and run.regime == "intermittent"
    assert abs(run.mass_final - run.mass_initial) < 1e-9


def test_cell_layer_cannot_carry_the_rotation_at_many_cells():
    # the brief's flux (v_j / l)(h_j - h_{j+1}) at N = 64, omega = 3e-4: the centre steepens without bound
    run = simulate_spatial(SpatialModel(cells=64, layer="cell"), omega=3e-4, noise=1e-8, t_end=1e4, seed=1)
    assert run.theta_final.max() > 1.2


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"cells": 1}, "cells = 1 must lie in"),
        ({"cells": 2.5}, "cells = 2.5 must be an integer"),
        ({"cells": True}, "must be an integer"),
        ({"kappa": -1.0}, "kappa = -1.0 must be >= 0"),
        ({"kappa": float("nan")}, "kappa = nan must be finite"),
        ({"layer": "thin"}, "layer = 'thin' must be one of drum, cell"),
        ({"model": "paper"}, "model must be a DrumModel"),
    ],
)
def test_bad_spatial_model(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        SpatialModel(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"omega": 0.0, "avalanches": 1}, "omega = 0 must be > 0"),
        ({"omega": 3e-4}, "give avalanches"),
        ({"omega": 3e-4, "avalanches": 0}, "avalanches = 0 must be an integer >= 1"),
        ({"omega": 3e-4, "avalanches": 1, "noise": -1e-8}, "noise = -1e-08 must be >= 0"),
        ({"omega": 3e-4, "avalanches": 1, "noise": 1e-8, "rtol": 1e-8}, "rtol/atol"),
        ({"omega": 3e-4, "avalanches": 1, "dt": 0.01}, "dt is the step of the noisy solver"),
        ({"omega": 3e-4, "avalanches": 1, "theta0": [0.6, 0.6]}, "theta0 must be one angle or 3 angles"),
        ({"omega": 3e-4, "avalanches": 1, "theta0": 2.0}, "theta0 must be"),
    ],
)
def test_bad_run_arguments(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        simulate_spatial(SpatialModel(cells=4), **kwargs)


def test_too_large_a_step_for_many_cells_is_refused_and_the_default_fits():
    sp = SpatialModel(cells=300)
    assert heun_step_limit(sp) < 0.05
    with pytest.raises(ParameterError, match="dt = 0.05 is too large for 300 cells"):
        simulate_spatial(sp, omega=3e-4, noise=1e-8, avalanches=1, dt=0.05, method="heun")
    with pytest.raises(ParameterError, match="RK4 is stable only for"):
        simulate_spatial(sp, omega=3e-4, noise=1e-8, avalanches=1, dt=0.05, method="rk4")
    # RK4's real-axis bound over Heun's: the root of |1 + z + z^2/2 + z^3/6 + z^4/24| = 1 over 2
    assert step_limit(sp, "rk4") / heun_step_limit(sp) == pytest.approx(2.785293563405282 / 2.0)
    # at many cells both steps are capped by stability, and Heun's cheaper step is the default
    assert default_method(sp) == "heun" and default_method(SpatialModel(cells=64)) == "rk4"
    assert simulate_spatial(sp, omega=3e-4, noise=1e-8, t_end=1.0, seed=1).metadata["method"] == "heun"
    for method in ("heun", "rk4"):
        # the default step is a fraction of the bound where the bound is below the usual step
        assert default_step(sp, method) == pytest.approx(0.9 * step_limit(sp, method))
        run = simulate_spatial(sp, omega=3e-4, noise=1e-8, t_end=1.0, seed=1, method=method)
        assert run.metadata["dt"] == default_step(sp, method)


# ------------------------------------------------------------------ command line
def _cli(*args):
    return subprocess.run([sys.executable, "-m", "drumflow", *args], capture_output=True, text=True)


def test_cli_help_loads_no_heavy_library():
    code = (
        "import sys\nfrom drumflow.cli import main\n"
        "try:\n    main(['spatial', 'simulate', '--help'])\nexcept SystemExit:\n    pass\n"
        "print('HEAVY:' + ','.join(m for m in ('numba', 'pandas', 'matplotlib', 'xarray') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "HEAVY:"


def test_cli_bad_input_is_one_line_and_exit_2():
    r = _cli("spatial", "simulate", "--cells", "1", "--omega", "3e-4", "-n", "2")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "cells" in r.stderr


def test_cli_runs_and_writes(tmp_path):
    out, prof, fig = tmp_path / "t.parquet", tmp_path / "p.nc", tmp_path / "k.png"
    r = _cli(
        "spatial", "simulate", "--cells", "6", "--omega", "3e-4", "--noise", "1e-8", "-n", "3", "--seed", "1",
        "--out", str(out), "--profiles-out", str(prof), "--sample-every", "20", "--figure", str(fig),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert out.exists() and prof.exists() and fig.exists()
    from drumflow.io import read_table

    tab, meta = read_table(out)
    assert len(tab) == 3 and meta["spatial"]["cells"] == 6


def test_cli_disorder_options_are_the_models(tmp_path):
    """--theta-m-spread/--disorder-seed give the API's table; bad values are one line naming the option."""
    out = tmp_path / "d.csv"
    r = _cli(
        "spatial", "simulate", "--cells", "6", "--omega", "3e-4", "--noise", "1e-8", "-n", "4", "--seed", "2",
        "--theta-m-spread", "0.05", "--disorder-seed", "3", "--out", str(out),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    from drumflow.io import read_table

    tab, meta = read_table(out)
    assert meta["spatial"]["theta_m_spread"] == 0.05 and meta["spatial"]["disorder_seed"] == 3
    ref = simulate_spatial(
        SpatialModel(cells=6, theta_m_spread=0.05, disorder_seed=3), omega=3e-4, noise=1e-8, avalanches=4, seed=2
    )
    np.testing.assert_array_equal(tab[list(ref.avalanches.columns)].to_numpy(), ref.avalanches.to_numpy())
    for opt, val in (("--theta-m-spread", "1.0"), ("--theta-m-spread", "-0.1"), ("--disorder-seed", "-1")):
        bad = _cli("spatial", "simulate", "--cells", "6", "--omega", "3e-4", "-n", "2", opt, val)
        assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and opt in bad.stderr, bad.stderr
