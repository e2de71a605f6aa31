"""The time-at-rest measure of the end of intermittency (``drumflow.spatial.transition``).

Independent references: the 0-D ``omega_c`` (:func:`drumflow.analysis.slowdown.omega_c`), the 0-D
avalanche table (rest fraction ``tau_A / period`` of the periodic cycle), the sampled velocities of the
run itself, and :func:`drumflow.spatial.transition.spatial_ramp` (tested against the 0-D ramp).
"""

import numpy as np
import pytest

import drumflow as df
from drumflow.analysis.slowdown import omega_c as omega_c_0d
from drumflow.model import ParameterError
from drumflow.spatial import SpatialModel, simulate_spatial
from drumflow.spatial.transition import (
    rest_fraction,
    rest_fraction_along_ramp,
    rest_omega_c,
    spatial_omega_c,
    spatial_ramp,
)


def test_two_cells_rest_end_brackets_the_0d_omega_c():
    ref = omega_c_0d(df.DrumModel())
    # a grid not built around the reference, then bisection on "some stop in the window"
    res = rest_omega_c(SpatialModel(cells=2), np.linspace(4.0e-4, 5.5e-4, 7), t_transient=1e4, t_window=3e4, refine=18)
    assert res.monotone and res.lo_all == res.lo
    assert res.lo <= ref.lo and ref.hi <= res.hi
    assert (res.hi - res.lo) / res.hi < 1e-6


def test_three_cells_rest_end_agrees_with_the_k_bisection():
    # N = 3: the avalanches near the end stay far below max_slip, so "5 stops from rest" and
    # "stops in a late window" bracket the same drive
    sp = SpatialModel(cells=3)
    k5 = spatial_omega_c(sp, rel_tol=1e-5, avalanches=5, scan=(2e-4, 4e-3, 14))
    res = rest_omega_c(sp, np.linspace(0.8 * k5.lo, 1.2 * k5.lo, 5), t_transient=1e4, t_window=3e4, refine=14)
    assert res.monotone
    assert res.lo <= k5.hi and k5.lo <= res.hi


def test_four_cells_k_bisection_ends_where_the_first_avalanche_outlasts_max_slip():
    # N = 4: between the two ends the first avalanche from the flat start lasts longer than
    # max_slip = 2e4 (so spatial_omega_c calls it continuous), and every later one stops
    sp = SpatialModel(cells=4)
    k5 = spatial_omega_c(sp, rel_tol=1e-5, avalanches=5, scan=(2e-4, 4e-3, 14))
    res = rest_omega_c(sp, np.linspace(0.8 * k5.lo, 1.2 * k5.lo, 5), t_transient=1e4, t_window=3e4, refine=14)
    assert res.lo > k5.hi
    w = 0.5 * (k5.hi + res.lo)
    dur = simulate_spatial(sp, omega=w, avalanches=6, max_slip=1e7, rtol=1e-10, atol=1e-12).avalanches["duration"]
    assert dur.iloc[0] > 2e4 > dur.iloc[1:].max()


def test_two_cells_rest_fraction_is_the_0d_cycle():
    # the periodic cycle of the 0-D model: at rest for tau_A of every period tau_A + tau_B + tau_C + tau_D
    w = 3e-4
    tab = df.simulate(df.DrumModel(), omega=w, avalanches=40).avalanches.iloc[5:]
    period = (tab["tau_A"] + tab["tau_B"] + tab["tau_C"] + tab["tau_D"]).to_numpy()
    expect = float(tab["tau_A"].sum() / period.sum())
    r = rest_fraction(SpatialModel(cells=2), w, t_transient=5e3, t_window=4e4)
    # the window cuts at most one cycle at each end
    assert abs(r.rest_fraction - expect) < 2 * period.max() / r.t_window
    assert abs(r.n_stops - r.t_window / period.mean()) <= 1


def test_rest_fraction_agrees_with_the_sampled_velocities():
    sp = SpatialModel(cells=6)
    w, a, tw = 8e-4, 2e4, 3e4
    r = rest_fraction(sp, w, t_transient=a, t_window=tw, sample_every=0.25)
    pr = simulate_spatial(
        sp, omega=w, t_end=a + tw, stop_on_continuous=False, rtol=1e-10, atol=1e-12, sample_every=0.25
    )
    t = pr.profiles["t"].to_numpy()
    v = pr.profiles["v"].to_numpy()[(t >= a) & (t <= a + tw)]
    at_rest = float(np.mean(np.all(v == 0.0, axis=1)))
    assert 0.05 < r.rest_fraction < 0.95
    # micro-slips count as rest in the measure, as moving in the samples; sampling error ~ 1/sqrt(n)
    assert abs(r.rest_fraction - at_rest) < 0.02
    assert r.interface_rest is not None and min(r.interface_rest) >= at_rest - 1e-12


@pytest.mark.parametrize("cells", [8, 16])
def test_rest_fraction_positive_well_below_and_zero_well_above(cells):
    sp = SpatialModel(cells=cells)
    below = rest_fraction(sp, 3e-4, t_transient=5e3, t_window=2e4)
    above = rest_fraction(sp, 4e-3, t_transient=5e3, t_window=2e4)
    # the noise-free run is chaotic from N ~ 6: a round-off change of the scheme gives another
    # sample of the same dynamics, and 2e4-windows of it spread over 0.09-0.2 at N = 16
    assert below.rest_fraction > 0.05 and below.n_stops > 10
    assert above.rest_fraction == 0.0 and above.n_stops == 0 and above.sliding_at_end


def test_coming_from_continuous_flow_well_above_keeps_flowing():
    sp = SpatialModel(cells=8)
    r = rest_fraction(sp, 4e-3, t_transient=5e3, t_window=1e4, approach=(5e-3, 2e3, 1e-6))
    assert r.approach == (5e-3, 2e3, 1e-6)
    assert r.t_start == pytest.approx(2e3 + 1e-3 / 1e-6 + 5e3)
    assert r.n_stops == 0 and r.rest_fraction == 0.0
    assert r.n_avalanches == 0  # the one episode started at theta_m and never stopped


def test_two_cells_ramp_reading_matches_spatial_ramp():
    sp = SpatialModel(cells=2)
    a = rest_fraction_along_ramp(sp, 1e-8, 3e-4, 5.5e-4, window=2e3)
    b = spatial_ramp(sp, 1e-8, 3e-4, 5.5e-4)
    # the first stop after the turn is the stop of the continuous episode
    assert a.omega_minus == pytest.approx(b.omega_minus, rel=1e-9)
    # the last stop before the turn precedes the onset of that episode by one loading time
    assert b.omega_plus - a.dplus <= a.omega_plus < b.omega_plus
    assert a.width > 0
    legs = a.table["leg"].to_numpy()
    assert set(legs) == {"up", "down"}
    assert a.table["rest_fraction"].between(0, 1).all()


@pytest.mark.parametrize(
    "call",
    [
        lambda sp: rest_fraction(sp, -1e-3),
        lambda sp: rest_fraction(sp, 1e-3, t_window=0),
        lambda sp: rest_fraction(sp, 1e-3, t_transient=-1),
        lambda sp: rest_fraction(sp, 1e-3, rtol=1e-3),
        lambda sp: rest_fraction(sp, 1e-3, theta0=1.0),
        lambda sp: rest_fraction(sp, 1e-3, approach=(1e-3, 10.0)),
        lambda sp: rest_fraction(sp, 1e-3, approach=(1e-3, 10.0, 1e-7)),
        lambda sp: rest_fraction("drum", 1e-3),
        lambda sp: rest_omega_c(sp, [1e-3]),
        lambda sp: rest_omega_c(sp, [2e-3, 1e-3]),
        lambda sp: rest_omega_c(sp, [1e-3, 2e-3], starts=0),
        lambda sp: rest_omega_c(sp, [1e-3, 2e-3], spread=1.0),
        lambda sp: rest_omega_c(sp, [1e-3, 2e-3], seed=-1),
        lambda sp: rest_fraction_along_ramp(sp, 1e-8, 2e-3, 1e-3, window=10.0),
        lambda sp: rest_fraction_along_ramp(sp, 1e-8, 1e-3, 2e-3, window=0.0),
    ],
)
def test_bad_input_raises_parameter_error(call):
    with pytest.raises(ParameterError):
        call(SpatialModel(cells=4))
