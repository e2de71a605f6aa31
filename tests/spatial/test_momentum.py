"""The left-out momentum terms, on profiles whose gradients are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from drumflow import ParameterError
from drumflow.spatial import SpatialModel
from drumflow.spatial.momentum import neglected_terms


def test_linear_profiles_give_the_closed_form_terms():
    sp = SpatialModel(cells=7)
    ell, lam = sp.spacing, sp.flux_factor
    x = np.arange(sp.interfaces) * ell
    v = 0.3 + 2e-4 * x  # dv/ds = 2e-4 exactly
    s = 0.55 + 1e-5 * x  # sin(theta) linear: H = lam l sin(theta), dH/ds = lam l 1e-5 exactly
    th = np.arcsin(s)
    out = neglected_terms(sp, th, v)
    inner = slice(1, -1)
    adv = v[inner] * 2e-4 / s[inner]
    pres = np.cos(th[inner]) * lam * ell * 1e-5 / s[inner]
    fr = v[inner] / np.sqrt(lam * ell * s[inner] * np.cos(th[inner]))
    assert out["n"] == sp.interfaces - 2
    for key, want in (("advection", adv), ("pressure", pres), ("froude", fr)):
        assert out[key]["max"] == pytest.approx(want.max(), rel=1e-9)
        assert out[key]["q50"] == pytest.approx(np.median(want), rel=1e-9)


def test_a_uniform_flow_has_neither_term_and_a_given_thickness_sets_the_froude_number():
    sp = SpatialModel(cells=9)
    th, v = np.full((3, 8), 0.6), np.full((3, 8), 0.8)
    out = neglected_terms(sp, th, v, thickness=10.0)
    assert out["advection"]["max"] == 0.0 and out["pressure"]["max"] == 0.0
    assert out["froude"]["q50"] == pytest.approx(0.8 / np.sqrt(10.0 * np.cos(0.6)), rel=1e-12)
    assert out["n"] == 3 * 6


def test_bad_profiles_are_refused():
    sp = SpatialModel(cells=5)
    with pytest.raises(ParameterError, match=r"\(samples, 4\)"):
        neglected_terms(sp, np.zeros(3), np.zeros(3))
    with pytest.raises(ParameterError, match="no interior interface"):
        neglected_terms(sp, np.full(4, 0.6), np.zeros(4))
    with pytest.raises(ParameterError, match="three interfaces"):
        neglected_terms(SpatialModel(cells=3), np.full(2, 0.6), np.ones(2))
