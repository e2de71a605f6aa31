"""The spatial drum on the sweep engine, its omega_c against N, the ramp, and the figures' commands."""

import json
import math

import numpy as np
import pytest
import xarray as xr

import drumflow as df
from drumflow.spatial import SpatialModel, simulate_spatial
from drumflow.spatial.transition import spatial_omega_c, spatial_ramp, stops_from_rest
from drumflow.sweep import chunk_seed, make_config, read_dataset, run_sweep
from drumflow.sweep.measurements import SPATIAL_REGIME_CODES

#: The 0-D end of the intermittent regime at the paper's parameters (drumflow.analysis.slowdown.omega_c).
OMEGA_C_0D = 4.7412266e-4


def _direct_point(cfg, coords, burn_in):
    """The point's runs made here with the sweep's chunk seeds, and their avalanche clusters after ``burn_in`` episodes."""
    n = cfg.n_chunks(coords)
    runs = [
        simulate_spatial(
            SpatialModel(cells=int(coords["cells"])),
            omega=coords["omega"],
            noise=coords["noise"],
            avalanches=cfg.chunk_size + burn_in,
            seed=chunk_seed(cfg.seed, coords, k),
        )
        for k in range(n)
    ]
    tabs = []
    for r in runs:
        c = r.avalanche_clusters
        tabs.append(c[c["t_B"] >= r.avalanches["t_B"].iloc[burn_in]])
    return runs, tabs


def test_spatial_sweep_on_one_worker_matches_direct_runs(tmp_path):
    cfg = make_config(
        "spatial",
        {"cells": "2,4", "omega": "3e-4", "noise": "1e-8"},
        seed=5,
        chunk_size=12,
        chunks=2,
        options={"burn_in": 5},
    )
    assert cfg.grid.dims == ("noise", "omega", "cells")
    res = run_sweep(cfg, tmp_path / "sp.nc", workers=1, progress=False)
    assert res.n_computed == 2 and res.n_tasks == 4
    ds = read_dataset(tmp_path / "sp.nc")
    for i, cells in enumerate((2, 4)):
        p = ds.isel(noise=0, omega=0, cells=i)
        coords = cfg.grid.coords((0, 0, i))
        runs, tab = _direct_point(cfg, coords, 5)
        n_if = cells - 1
        allrows = np.concatenate([t["duration"].to_numpy() for t in tab])
        assert p.n_episodes.item() == 24 and p.n_avalanches.item() == allrows.size >= 24
        if cells == 2:  # one interface: each avalanche is its episode
            assert allrows.size == 24
        np.testing.assert_allclose(p.duration_mean.item(), allrows.mean(), rtol=1e-12)
        np.testing.assert_allclose(p.duration_std.item(), allrows.std(ddof=1), rtol=1e-10)
        size = np.concatenate([t["size"].to_numpy() for t in tab])
        np.testing.assert_allclose([p.size_mean.item(), p.size_std.item()], [size.mean(), size.std(ddof=1)], rtol=1e-10)
        ext = np.concatenate([t["n_slipped"].to_numpy() / n_if for t in tab])
        np.testing.assert_allclose(p.extent_mean.item(), ext.mean(), rtol=1e-12)
        local = sum(int(((t.j_first > 0) | (t.j_last < n_if - 1)).sum()) for t in tab)
        assert p.n_local.item() == local and p.frac_local.item() == pytest.approx(local / allrows.size, rel=1e-12)
        sl = math.fsum(r.sliding_time for r in runs) / math.fsum(r.t_final for r in runs)
        assert p.frac_sliding.item() == pytest.approx(sl, rel=1e-12) and 0 < sl < 1
        assert p.regime.item() == SPATIAL_REGIME_CODES["intermittent"]
        assert p.n_microslips.item() == sum(r.n_microslips for r in runs)
    # a configuration without cells keeps the shape (and identity) it had before the axis existed
    assert "cells" not in make_config("stats", {"omega": "3e-4"}).to_dict()["grid"]["base"]


def test_spatial_sweep_refuses_bad_input():
    with pytest.raises(df.ParameterError, match="cells"):
        make_config("spatial", {"cells": "2.5", "omega": "3e-4"})
    with pytest.raises(df.ParameterError, match="needs --cells"):
        make_config("spatial", {"omega": "3e-4"})
    with pytest.raises(df.ParameterError, match="layer"):
        make_config("spatial", {"cells": "4", "omega": "3e-4"}, options={"layer": "thick"})
    with pytest.raises(df.ParameterError, match="not used"):
        make_config("stats", {"cells": "4", "omega": "3e-4"})


def test_two_cells_omega_c_is_the_0d_one():
    w = spatial_omega_c(SpatialModel(cells=2), rel_tol=1e-9)
    assert w.lo < w.hi and w.monotone
    assert abs(w.omega_c - OMEGA_C_0D) < 1e-8 * OMEGA_C_0D
    assert stops_from_rest(SpatialModel(cells=2), 0.999 * OMEGA_C_0D)
    assert not stops_from_rest(SpatialModel(cells=2), 1.001 * OMEGA_C_0D)


def test_omega_c_moves_up_with_cells():
    # the wall interfaces carry (N - 1) times less velocity for the same drive: N = 3 ends near 2 omega_c(0-D)
    w = spatial_omega_c(SpatialModel(cells=3), rel_tol=1e-6, scan=(5e-4, 2e-3, 6))
    assert 1.9 * OMEGA_C_0D < w.omega_c < 2.1 * OMEGA_C_0D


def test_two_cells_ramp_is_the_0d_ramp():
    from drumflow.analysis.hysteresis import ramp_hysteresis

    a = spatial_ramp(SpatialModel(cells=2), 1e-8, 4.5e-4, 4.9e-4)
    b = ramp_hysteresis(rate=1e-8, omega_low=4.5e-4, omega_high=4.9e-4)
    assert a.omega_plus == pytest.approx(b.omega_plus, rel=1e-6)
    # the stop ends a continuous episode of ~4e4 time units: the two solvers' paths differ by ~0.06 there
    assert a.omega_minus == pytest.approx(b.omega_minus, rel=1e-5)
    assert a.omega_minus < a.omega_plus  # the hysteresis loop


def test_cli_spatial_sweep_and_plot(tmp_path):
    from drumflow.cli import cli
    from drumflow.cli import main as entry
    from drumflow.cli.sweep import sweep

    if "sweep" not in cli.commands:
        cli.add_command(sweep)
    out = tmp_path / "sp.nc"
    args = ["sweep", "-m", "spatial", "--cells", "2,3", "--omega", "3e-4,4e-4", "--chunk-size", "4"]
    assert entry([*args, "-w", "1", "-q", "-o", str(out)]) in (0, None)
    ds = read_dataset(out)
    assert ds.sizes["cells"] == 2 and int(ds.done.sum()) == 4
    assert json.loads(ds.attrs["config"])["measurement"] == "spatial"
    assert entry(["sweep", "plot", str(out)]) in (0, None)
    assert out.with_suffix(".png").stat().st_size > 10_000
    xr.testing.assert_equal(ds.n_episodes, xr.full_like(ds.n_episodes, 4.0))
    assert (ds.n_avalanches >= 4.0).all()
