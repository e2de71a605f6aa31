"""DrumModel: closed forms against the paper and against numerical minimisation of F."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from drumflow import DrumModel, ParameterError

PARAMS = [
    DrumModel(),
    DrumModel(alpha=0.8, alpha1=3.0, beta=0.4, rho=2e-3),
    DrumModel(alpha=1.3, alpha1=1.5, beta=0.9, rho=5e-4),
]


def test_paper_values():
    m = DrumModel()
    # the paper: theta_m ~ 0.8, theta_r ~ 0.65
    assert abs(m.theta_m - 0.8) < 0.02
    assert abs(m.theta_r - 0.65) < 0.01
    assert m.c == 4.0


def _vmin(m, theta):
    res = minimize_scalar(
        lambda v: float(m.friction(theta, v)), bounds=(1e-6, 3.0), method="bounded", options={"xatol": 1e-12}
    )
    return res.x, res.fun


@pytest.mark.parametrize("m", PARAMS)
def test_theta_m_is_static_limit(m):
    # at v = 0 the pile slips when sin(theta) exceeds the dry friction alpha cos(theta)
    root = brentq(lambda th: math.sin(th) - float(m.friction(th, 0.0)), 0.01, 1.5, xtol=1e-15)
    assert m.theta_m == pytest.approx(root, abs=1e-12)


@pytest.mark.parametrize("m", PARAMS)
def test_v_r_minimises_friction(m):
    for th in (0.5, m.theta_r, m.theta_m):
        v, _ = _vmin(m, th)
        assert float(m.v_r_of(th)) == pytest.approx(v, rel=1e-6)


@pytest.mark.parametrize("m", PARAMS)
def test_theta_r_is_where_sin_touches_min_friction(m):
    # below theta_r no sliding state exists: sin(theta) < min_v F(theta, v)
    g = lambda th: math.sin(th) - _vmin(m, th)[1]  # noqa: E731
    root = brentq(g, 0.2, m.theta_m, xtol=1e-13)
    assert m.theta_r == pytest.approx(root, abs=1e-7)


@pytest.mark.parametrize("m", PARAMS)
def test_v_m_on_rising_branch(m):
    assert m.v_m > float(m.v_r_of(m.theta_m))
    assert float(m.friction(m.theta_m, m.v_m)) == pytest.approx(math.sin(m.theta_m), abs=1e-13)
    # rising branch: dF/dv > 0 there
    eps = 1e-6
    assert m.friction(m.theta_m, m.v_m + eps) > m.friction(m.theta_m, m.v_m - eps)


def test_bounds():
    m = DrumModel()
    assert m.omega_r == pytest.approx(m.rho * m.v_r * math.tan(m.theta_r))
    assert m.omega_m == pytest.approx(m.rho * m.v_m * math.tan(m.theta_m))
    assert set(m.constants()) == {"c", "theta_m", "theta_r", "v_r", "v_m", "omega_r", "omega_m"}


def test_drift_matches_equations():
    m = DrumModel()
    dv, dth = m.drift(0.7, 0.9, 3e-4)
    assert dv == pytest.approx(math.sin(0.7) - 0.5 * 0.81 - math.cos(0.7) / (1 + 2 * 0.81 / math.cos(0.7)))
    assert dth == pytest.approx(-1e-3 * 0.9 * math.tan(0.7) + 3e-4)


@pytest.mark.parametrize(
    "kw, word",
    [
        ({"alpha": -1.0}, "alpha"),
        ({"beta": 0.0}, "beta"),
        ({"rho": float("nan")}, "rho"),
        ({"alpha1": float("inf")}, "alpha1"),
        ({"beta": 4.0}, "c = "),
        ({"alpha": "x"}, "alpha"),
    ],
)
def test_bad_parameters(kw, word):
    with pytest.raises(ParameterError, match=word):
        DrumModel(**kw)


def test_frozen():
    m = DrumModel()
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.alpha = 2.0  # type: ignore[misc]
    assert np.all(np.isfinite(np.array(m.kernel_params(), dtype=float)))
