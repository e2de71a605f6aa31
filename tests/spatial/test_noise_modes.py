"""The two noises of the spatial drum: independent per interface, or the drive's (common to the surface)."""

from __future__ import annotations

import numpy as np
import pytest

from drumflow import ParameterError
from drumflow.spatial import NOISE_MODES, SpatialModel, simulate_spatial
from drumflow.spatial._kernels.equations import noise_increment

W, D0 = 3e-4, 1e-8


def test_the_modes_are_validated():
    assert NOISE_MODES == ("drive", "local")
    with pytest.raises(ParameterError, match="noise_mode = 'global' must be one of drive, local"):
        SpatialModel(cells=4, noise_mode="global")
    assert SpatialModel(cells=4).noise_mode == "drive"  # the paper's noise is the default
    assert SpatialModel(cells=4).params()["noise_mode"] == "drive"
    assert SpatialModel(cells=4, noise_mode="local").params()["noise_mode"] == "local"


def test_a_common_increment_is_the_rigid_rotation():
    # the height increments of one dw on every interface are the rotation term with omega dt -> dw:
    # -(X_i - mean X) dw, X_i the horizontal positions of the columns (X_{i+1} = X_i + l cos theta_i)
    sp = SpatialModel(cells=6)
    surf = sp.surface_params()
    rng = np.random.default_rng(3)
    c = np.cos(0.6 + 0.1 * rng.standard_normal(5))
    X = np.concatenate([[0.0], np.cumsum(surf.ell * c)])
    out, U = np.empty(6), np.empty(6)
    noise_increment(surf, c, np.full(5, 2e-3), out, U)
    np.testing.assert_allclose(out, -(X - X.mean()) * 2e-3, rtol=1e-13, atol=1e-18)
    assert abs(out.sum()) < 1e-15 * np.abs(out).max() * 6  # mass conserved


@pytest.mark.parametrize("method", ["rk4", "heun", "adaptive"])
def test_two_cells_are_the_same_either_way(method):
    # one interface: one draw a step in both modes, so the runs are the same to the bit
    a = simulate_spatial(
        SpatialModel(cells=2, noise_mode="local"), omega=W, noise=D0, avalanches=30, seed=5, method=method
    )
    b = simulate_spatial(
        SpatialModel(cells=2, noise_mode="drive"), omega=W, noise=D0, avalanches=30, seed=5, method=method
    )
    np.testing.assert_array_equal(a.avalanches.to_numpy(), b.avalanches.to_numpy())


@pytest.mark.parametrize("method", ["rk4", "adaptive"])
def test_the_drive_noise_keeps_a_symmetric_surface_symmetric(method):
    # from the flat start (mirror-symmetric), the drive's noise turns every interface alike, so
    # the mirror interfaces j and N - 2 - j slide alike (to the round-off that the unstable symmetric
    # orbit amplifies); independent noise breaks the symmetry at once
    sp = SpatialModel(cells=4, noise_mode="drive")
    run = simulate_spatial(sp, omega=W, noise=D0, t_end=1500.0, seed=2, method=method, sample_every=1.0)
    v = run.profiles["v"].to_numpy()
    assert v.max() > 0.5  # an avalanche ran
    assert np.max(np.abs(v[:, 0] - v[:, 2])) < 1e-8 * v.max()
    loc = simulate_spatial(
        SpatialModel(cells=4, noise_mode="local"),
        omega=W,
        noise=D0,
        t_end=1500.0,
        seed=2,
        method=method,
        sample_every=1.0,
    )
    vl = loc.profiles["v"].to_numpy()
    assert np.max(np.abs(vl[:, 0] - vl[:, 2])) > 1e-4 * vl.max()


@pytest.mark.parametrize("mode", ["drive", "local"])
def test_the_mean_angle_diffuses_with_d0_in_either_mode(mode):
    # at rest far below theta_m the angles only diffuse (and turn with the slow drive): each interface
    # with D0 under the drive's noise, with D0 (N - 1) under local noise, and their mean with D0 in both
    n, d0, every, t_end = 5, 1e-6, 1.0, 3000.0
    sp = SpatialModel(cells=n, noise_mode=mode)
    run = simulate_spatial(
        sp, omega=1e-7, noise=d0, t_end=t_end, seed=7, theta0=sp.model.theta_m - 0.3, sample_every=every
    )
    assert run.n_avalanches == 0 and run.n_microslips == 0
    h = run.profiles["h"].to_numpy()
    th = np.arcsin((h[:, :-1] - h[:, 1:]) / sp.spacing)
    d_each = np.var(np.diff(th, axis=0), axis=0) / every
    d_mean = np.var(np.diff(th.mean(axis=1)), axis=0) / every
    k = len(th) - 1  # increments: the variance estimate has relative error sqrt(2 / k), 2.6 %
    tol = 5 * np.sqrt(2 / k)
    want_each = d0 * (1 if mode == "drive" else n - 1)
    np.testing.assert_allclose(d_each, want_each, rtol=tol)
    np.testing.assert_allclose(d_mean, d0, rtol=tol)
    if mode == "local":  # independent: the increments of neighbours are uncorrelated
        r = np.corrcoef(np.diff(th, axis=0).T)[np.triu_indices(n - 1, 1)]
        assert np.all(np.abs(r) < 5 / np.sqrt(k))
