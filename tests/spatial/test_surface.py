"""The coupling of the surface is written once: the drift, the steady profile and the stability bound agree.

:mod:`drumflow.spatial.surface` holds the flux law ``q_j = lambda v_j sin(theta_j)``, the layer
factor and the :class:`~drumflow.spatial.surface.Surface` the kernels read. Three independent
users restate what follows from it: the kernels' drift (compiled), the steady profile (scipy,
whole arrays) and the stability bound of the fixed-step schemes (an eigenvalue estimate). Each
test below evaluates one against another, so a change of the coupling made in one place only
fails here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drumflow.spatial import SpatialModel, steady_profile
from drumflow.spatial import surface as S
from drumflow.spatial.simulate import STABILITY_BOUND, step_limit


def _drift(sp: SpatialModel, y: np.ndarray, slip: np.ndarray, omega: float) -> np.ndarray:
    """The compiled drift of the kernels at ``y``."""
    from drumflow.spatial._kernels.equations import drift, geometry

    out = np.empty_like(y)
    bad = drift(
        y, slip, omega, sp.model.kernel_params(), sp.disorder_table(), sp.surface_params(), out, geometry(sp.cells)
    )
    assert not bad
    return out


def test_the_kernels_compile_the_surface_modules_flux():
    from drumflow.spatial._kernels import equations

    # the registered law is the function itself, not a copy of its text
    assert equations.flux is S.flux
    v, s = np.array([0.3, 1.2]), np.array([0.45, 0.6])
    np.testing.assert_allclose(S.flux_velocity(S.flux(v, s, 7.0), s, 7.0), v, rtol=4e-16, atol=0)


@pytest.mark.parametrize("layer", S.LAYERS)
def test_the_surface_params_are_the_models_geometry(layer):
    sp = SpatialModel(cells=9, kappa=0.25, layer=layer)
    surf = sp.surface_params()
    assert surf.lam == {"drum": 8.0, "cell": 1.0}[layer] == S.layer_factor(layer, 8) == sp.flux_factor
    assert surf.ell == sp.length / 8 and surf.length == 2.0 / sp.model.rho
    assert surf.inv_ell == 1.0 / surf.ell and surf.coupling == surf.lam / surf.ell and surf.kappa == 0.25


def test_an_unknown_layer_is_refused_by_name():
    with pytest.raises(S.ParameterError, match="layer = 'slab' must be one of drum, cell"):
        S.layer_factor("slab", 3)


@pytest.mark.parametrize(
    ("layer", "kappa", "cells", "omega"),
    [("drum", 0.0, 8, 5e-3), ("drum", 0.5, 8, 5e-3), ("cell", 0.0, 4, 1e-3), ("cell", 0.4, 4, 1e-3)],
)
def test_the_drift_vanishes_on_the_steady_profile(layer, kappa, cells, omega):
    # steady_profile solves the mass balance and Newton's law with scipy on whole arrays; the kernels'
    # drift there must be zero: the heights' (flux law, layer factor, rotation term) to round-off of
    # the rotation's supply, the velocities' (friction, kappa coupling) to the profile's tolerance.
    # A lambda, a flux law or a kappa term that differs between the two is an O(1) relative residual.
    sp = SpatialModel(cells=cells, kappa=kappa, layer=layer)
    st = steady_profile(sp, omega)
    assert np.all(np.isfinite(st["theta"]))  # every interface flows: the whole profile is steady
    n = sp.cells
    y = np.concatenate([st["h"], st["v"], [0.0], np.zeros(n - 1)])  # the kernels' state (layout.state_size)
    f = _drift(sp, y, np.ones(n - 1, dtype=np.uint8), omega)
    supply = omega * sp.length  # the scale of the rotation term omega (X_i - mean X)
    assert np.max(np.abs(f[:n])) < 1e-9 * supply, f[:n] / supply
    assert np.max(np.abs(f[n : 2 * n - 1])) < 1e-9, f[n : 2 * n - 1]
    # and the drift carries the steady flux: dM/dt = sum_j q_j, and each interface's, dM_j/dt = q_j
    assert f[2 * n - 1] == pytest.approx(np.sum(st["q"]), rel=1e-9)
    np.testing.assert_allclose(f[2 * n :], st["q"], rtol=1e-9)


@pytest.mark.parametrize(("layer", "cells"), [("drum", 64), ("drum", 5), ("cell", 64)])
def test_the_stability_bound_is_the_drifts_angle_diffusion(layer, cells):
    # With every interface stuck at v_max = 1 / sqrt(beta) the drift moves the heights only (the
    # fluxes still flow: q_j = lambda v_j sin theta_j is linear in h), and its Jacobian is the angles'
    # diffusion that step_limit bounds by 4 coupling v_max: -(lambda v / l) times the Laplacian of the
    # path of N columns, whose spectrum is 2 - 2 cos(pi k / N), up to 2 + 2 cos(pi / N) ~ 4. No drive,
    # so that the rotation term adds nothing. A drift and a bound with different lambda, or flux
    # laws, fail one side.
    sp = SpatialModel(cells=cells, layer=layer)
    m, n = sp.model, sp.cells
    vmax = 1.0 / math.sqrt(m.beta)
    h = sp.heights(m.theta_r)
    y = np.concatenate([h, np.full(n - 1, vmax), [0.0], np.zeros(n - 1)])
    slip = np.zeros(n - 1, dtype=np.uint8)
    omega = 0.0
    eps = 1e-6 * sp.spacing
    jac = np.empty((n, n))
    for i in range(n):
        yp, ym = y.copy(), y.copy()
        yp[i] += eps
        ym[i] -= eps
        jac[:, i] = (_drift(sp, yp, slip, omega)[:n] - _drift(sp, ym, slip, omega)[:n]) / (2 * eps)
    eig = np.linalg.eigvals(jac)
    # the bound's angle term, read off step_limit itself (kappa = 0)
    diffusion = STABILITY_BOUND["heun"] / step_limit(sp, "heun") - m.fast_jacobian_bound()
    assert diffusion == pytest.approx(4.0 * sp.surface_params().coupling * vmax, rel=1e-12)
    tol = 1e-8 * diffusion  # the finite differences' round-off
    assert np.all(np.abs(eig.imag) < tol) and np.all(eig.real < tol)
    assert np.min(eig.real) >= -diffusion * (1.0 + 1e-8)
    largest = 2.0 + 2.0 * math.cos(math.pi / n)
    assert np.min(eig.real) == pytest.approx(-diffusion * largest / 4.0, rel=1e-7)
