"""The slow-drive end omega_creep: the normal form's leading order, its measured order in rho, both laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

import drumflow as df
from drumflow import DrumModel, ParameterError
from drumflow.analysis import creep


@pytest.fixture(scope="module")
def ends():
    return {rho: creep.omega_creep(DrumModel(rho=rho), rel_tol=1e-6) for rho in (4e-3, 1e-3, 2.5e-4)}


def test_normal_form_threshold_is_tolerance_independent():
    a, b = creep.normal_form_threshold(1e-13), creep.normal_form_threshold(1e-10)
    assert abs(a - b) < 1e-8 * a
    assert 0.2 < a < 0.25  # runaway from (0, 0) needs Omega = O(1): a sanity bracket, not a typed value


def test_leading_order_is_exact_and_the_correction_is_first_order_in_rho(ends):
    """kernel / estimate - 1 must shrink like rho (measured order in [0.8, 1.2]) and be < 1 % at the paper's rho."""
    err = {rho: e.omega_creep / e.estimate - 1.0 for rho, e in ends.items()}
    assert all(e.hi - e.lo <= 1e-6 * e.hi for e in ends.values())
    assert abs(err[1e-3]) < 1e-2
    for big, small in ((4e-3, 1e-3), (1e-3, 2.5e-4)):
        order = math.log(err[big] / err[small]) / math.log(big / small)
        assert 0.8 < order < 1.2, (big, small, order)


def test_both_laws_share_the_leading_order():
    """The laws agree to first order in v^2 at onset: the same estimate, kernels within 1 % of it."""
    paper, expo = DrumModel(), DrumModel(law="exponential")
    assert creep.omega_creep_estimate(paper) == creep.omega_creep_estimate(expo)
    for m in (paper, expo):
        e = creep.omega_creep(m, rel_tol=1e-5)
        assert abs(e.omega_creep / e.estimate - 1.0) < 1e-2


def test_below_the_bracket_the_pile_creeps_above_it_avalanches(ends):
    e = ends[1e-3]
    m = DrumModel()
    period = (m.theta_m - m.theta_r) / e.lo
    below = df.simulate(m, omega=0.99 * e.lo, avalanches=2, t_max=20 * period)
    above = df.simulate(m, omega=1.01 * e.hi, avalanches=2, t_max=20 * period)
    assert below.n_avalanches == 0 and below.n_microslips > 100
    assert below.t_final >= 20 * period * (1 - 1e-12)  # it ran to its limit: no avalanche was missed by stopping early
    assert above.n_avalanches == 2 and np.all(above.columns["v_peak"] > 0.5)


def test_bad_input():
    with pytest.raises(ParameterError, match="already avalanches"):
        creep.omega_creep(bracket=(1e-5, 2e-5))
    with pytest.raises(ParameterError, match="still creeps"):
        creep.omega_creep(bracket=(1e-6, 2e-6))
    with pytest.raises(ParameterError, match="lo < hi"):
        creep.omega_creep(bracket=(2e-6, 1e-6))
    with pytest.raises(ParameterError, match="rel_tol"):
        creep.omega_creep(rel_tol=-1)
