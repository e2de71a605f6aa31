"""The validated settings of a run (drumflow.options): each rule against its message, and one message per
mistake whichever function it was made in (simulate, simulate_spatial, simulate_fast)."""

import dataclasses
import math
import re
import warnings

import numpy as np
import pytest

import drumflow as df
from drumflow.defaults import DEFAULT_ATOL, DEFAULT_RTOL
from drumflow.fast import simulate_fast
from drumflow.limits import DriveWarning
from drumflow.model import DrumModel, ParameterError
from drumflow.options import (
    Span,
    check_bookkeeping,
    check_chains,
    check_drive,
    check_span,
    check_theta0,
    check_tolerances,
)
from drumflow.protocol import constant, ramp, up_down
from drumflow.spatial import SpatialModel, simulate_spatial

NAN, INF = math.nan, math.inf
W, D0 = 3e-4, 1e-8
OMEGA_POSITIVE = "must be > 0: at a constant drive omega <= 0 the pile never reaches theta_m"


# ------------------------------------------------------------------ the drive
@pytest.mark.parametrize(
    ("omega", "protocol", "noise", "match"),
    [
        (W, constant(W), 0.0, "give exactly one of omega"),
        (None, None, 0.0, "give exactly one of omega"),
        (NAN, None, 0.0, "omega = nan must be finite"),
        (INF, None, 0.0, "omega = inf must be finite"),
        ("slow", None, 0.0, "omega = 'slow' is not a number"),
        (0.0, None, 0.0, "omega = 0 " + OMEGA_POSITIVE),
        (-1e-4, None, 0.0, "omega = -0.0001 " + OMEGA_POSITIVE),
        (None, {"times": [0.0], "omegas": [W]}, 0.0, "protocol must be a drumflow Protocol"),
        (W, None, NAN, "noise = nan must be finite"),
        (W, None, INF, "noise = inf must be finite"),
        (W, None, -1e-8, "noise = -1e-08 must be >= 0"),
        (W, None, "loud", "noise = 'loud' is not a number"),
    ],
)
def test_bad_drive(omega, protocol, noise, match):
    with pytest.raises(ParameterError, match=match):
        check_drive(omega, protocol, noise)


def test_the_drive_as_given():
    d = check_drive(W, None, 1e-8)
    # a constant omega becomes the one-breakpoint protocol at that omega
    assert d.omega == W and d.noise == 1e-8
    assert d.protocol.times.tolist() == [0.0] and d.protocol.omegas.tolist() == [W]
    assert d.constant_omega == W and d.omega_max == W
    p = up_down(4.5e-4, 4.9e-4, rate=1e-9)
    r = check_drive(None, p, 0.0)
    assert r.protocol is p and r.omega is None and r.constant_omega is None
    assert r.omega_max == 4.9e-4  # the turning point of the up-down ramp
    assert check_drive(None, constant(2e-4), 0.0).constant_omega == 2e-4
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.noise = 0.0


# ------------------------------------------------------------------ the span
@pytest.mark.parametrize(
    ("avalanches", "t_end", "protocol", "t0", "match"),
    [
        (5, 10.0, constant(W), 0.0, "give only one of avalanches and t_end"),
        (None, None, constant(W), 0.0, r"give avalanches \(a count\) or t_end \(a time\)"),
        (0, None, constant(W), 0.0, "avalanches = 0 must be an integer >= 1"),
        (-3, None, constant(W), 0.0, "avalanches = -3 must be an integer >= 1"),
        (2.0, None, constant(W), 0.0, "avalanches = 2.0 must be an integer >= 1"),
        (True, None, constant(W), 0.0, "avalanches = True must be an integer >= 1"),
        (None, NAN, constant(W), 0.0, "t_end = nan must be finite"),
        (None, INF, constant(W), 0.0, "t_end = inf must be finite"),
        (None, 0.0, constant(W), 0.0, "t_end = 0 must be > t0 = 0"),
        (None, 5.0, constant(W), 10.0, "t_end = 5 must be > t0 = 10"),
        # a ramp without a span runs to its last breakpoint (100), which must come after t0
        (None, None, ramp(0.0, 1e-3, 1e-5), 200.0, "t_end = 100 must be > t0 = 200"),
    ],
)
def test_bad_span(avalanches, t_end, protocol, t0, match):
    with pytest.raises(ParameterError, match=match):
        check_span(avalanches, t_end, protocol, t0=t0)


def test_the_span_as_given():
    assert check_span(np.int64(7), None, constant(W)) == Span(avalanches=7, t_end=None)
    assert type(check_span(np.int64(7), None, constant(W)).avalanches) is int
    assert check_span(None, 50, constant(W)) == Span(avalanches=None, t_end=50.0)
    # neither: a ramp from 0 to 1e-3 at 1e-5 per unit time ends at t = 100
    assert check_span(None, None, ramp(0.0, 1e-3, 1e-5)) == Span(avalanches=None, t_end=100.0)
    # a count needs no end, whatever the protocol
    assert check_span(3, None, ramp(0.0, 1e-3, 1e-5)).t_end is None


# ------------------------------------------------------------------ the tolerances
@pytest.mark.parametrize(
    ("rtol", "atol", "match"),
    [
        (0.0, None, "rtol = 0.0 must be > 0"),
        (NAN, None, "rtol = nan must be finite"),
        ("tight", None, "rtol = 'tight' is not a number"),
        (1e-15, None, r"rtol = 1e-15 must lie in \[1e-14, 1e-2\]"),
        (0.1, None, r"rtol = 0.1 must lie in \[1e-14, 1e-2\]"),
        (None, 0.0, "atol = 0.0 must be > 0"),
        (None, -1.0, "atol = -1.0 must be > 0"),
        (None, INF, "atol = inf must be finite"),
    ],
)
def test_bad_tolerances(rtol, atol, match):
    with pytest.raises(ParameterError, match=match):
        check_tolerances(rtol, atol)


def test_tolerances_defaults_and_range_ends():
    t = check_tolerances(None, None)
    assert (t.rtol, t.atol) == (DEFAULT_RTOL, DEFAULT_ATOL) == (1e-10, 1e-12)
    assert check_tolerances(1e-14, 1e-3).rtol == 1e-14 and check_tolerances(1e-2, None).rtol == 1e-2


# ------------------------------------------------------------------ the bookkeeping
def _book(**kw):
    args = dict(microslip_threshold=0.1, max_slip=None, t_max=None, sample_every=None, stop_on_continuous=None)
    args.update(kw)
    protocol = args.pop("protocol", constant(W))
    return check_bookkeeping(args.pop("model", DrumModel()), protocol, **args)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"microslip_threshold": 0.0}, "microslip_threshold = 0.0 must be > 0"),
        ({"microslip_threshold": NAN}, "microslip_threshold = nan must be finite"),
        ({"microslip_threshold": -0.1}, "microslip_threshold = -0.1 must be > 0"),
        ({"max_slip": 0.0}, "max_slip = 0.0 must be > 0"),
        ({"max_slip": -1.0}, "max_slip = -1.0 must be > 0"),
        ({"max_slip": NAN}, "max_slip = nan must be finite"),
        ({"max_slip": -INF}, "max_slip = -inf must be finite"),
        ({"max_slip": "long"}, "max_slip = 'long' is not a number"),
        ({"t_max": 0.0}, "t_max = 0.0 must be > 0"),
        ({"t_max": -1.0}, "t_max = -1.0 must be > 0"),
        ({"t_max": NAN}, "t_max = nan must be finite"),
        ({"t_max": INF}, "t_max = inf must be finite"),
        ({"sample_every": 0.0}, "sample_every = 0.0 must be > 0"),
        ({"sample_every": -1.0}, "sample_every = -1.0 must be > 0"),
        ({"sample_every": NAN}, "sample_every = nan must be finite"),
    ],
)
def test_bad_bookkeeping(kw, match):
    with pytest.raises(ParameterError, match=match):
        _book(**kw)


def test_bookkeeping_defaults():
    b = _book()
    assert b.max_slip == 2e4 and b.t_max is None and b.sample_every is None and b.stop_on_continuous is True
    # the default max_slip is at least 20 slow times 1/rho: 20 / 1e-5 = 2e6 at a slow rho
    assert _book(model=DrumModel(rho=1e-5)).max_slip == pytest.approx(2e6, rel=1e-12)
    assert _book(max_slip=INF).max_slip == INF  # a slip never counts as continuous flow
    assert _book(protocol=ramp(4.5e-4, 4.9e-4, 1e-9)).stop_on_continuous is False  # a ramp goes on through it
    assert _book(protocol=ramp(4.5e-4, 4.9e-4, 1e-9), stop_on_continuous=True).stop_on_continuous is True
    assert _book(t_max=100, sample_every=2).t_max == 100.0 and _book(sample_every=2).sample_every == 2.0


# ------------------------------------------------------------------ chains and theta0
@pytest.mark.parametrize(
    ("chains", "span", "noise_free", "match"),
    [
        (0, Span(8, None), False, "chains = 0 must be an integer >= 1"),
        (2.0, Span(8, None), False, "chains = 2.0 must be an integer >= 1"),
        (True, Span(8, None), False, "chains = True must be an integer >= 1"),
        (9, Span(8, None), False, r"chains = 9 must be <= avalanches = 8 \(each chain makes at least one\)"),
        (2, Span(8, None), True, "chains = 2 needs noise > 0: a noise-free run is one trajectory"),
    ],
)
def test_bad_chains(chains, span, noise_free, match):
    with pytest.raises(ParameterError, match=match):
        check_chains(chains, span, noise_free=noise_free)


def test_chains_as_given():
    assert check_chains(None, Span(8, None), noise_free=False) is None
    assert check_chains(1, Span(8, None), noise_free=True) == 1
    assert check_chains(50, Span(None, 10.0), noise_free=False) == 50  # a time span bounds no chain count


@pytest.mark.parametrize(
    ("theta0", "match"),
    [
        (0.0, r"theta0 = 0 must lie in \(0, pi/2\)"),
        (math.pi / 2, r"theta0 = 1.5708 must lie in \(0, pi/2\)"),
        (2.0, r"theta0 = 2 must lie in \(0, pi/2\)"),
        (NAN, "theta0 = nan must be finite"),
    ],
)
def test_bad_theta0(theta0, match):
    with pytest.raises(ParameterError, match=match):
        check_theta0(DrumModel(), theta0)


def test_theta0_default_is_theta_r():
    m = DrumModel(alpha=1.2)
    assert check_theta0(m, None) == m.theta_r and check_theta0(m, 0.5) == 0.5


# ------------------------------------------------------------------ one mistake, one message
SHARED_MISTAKES = [
    ({"omega": 0.0, "avalanches": 2}, "omega = 0 " + OMEGA_POSITIVE),
    ({"omega": NAN, "avalanches": 2}, "omega = nan must be finite"),
    ({"omega": W, "protocol": constant(W), "avalanches": 2}, "give exactly one of omega"),
    ({"protocol": "ramp", "avalanches": 2}, "protocol must be a drumflow Protocol"),
    ({"omega": W, "noise": -1e-8, "avalanches": 2}, "noise = -1e-08 must be >= 0"),
    ({"omega": W, "avalanches": 2, "t_end": 10.0}, "give only one of avalanches and t_end"),
    ({"omega": W}, "give avalanches"),
    ({"omega": W, "avalanches": 0}, "avalanches = 0 must be an integer >= 1"),
    ({"omega": W, "t_end": -5.0}, "t_end = -5 must be > t0 = 0"),
    ({"omega": W, "avalanches": 2, "rtol": 0.1}, r"rtol = 0.1 must lie in \[1e-14, 1e-2\]"),
    ({"omega": W, "avalanches": 2, "atol": 0.0}, "atol = 0.0 must be > 0"),
    ({"omega": W, "avalanches": 2, "microslip_threshold": 0.0}, "microslip_threshold = 0.0 must be > 0"),
    ({"omega": W, "avalanches": 2, "sample_every": -1.0}, "sample_every = -1.0 must be > 0"),
    ({"omega": W, "avalanches": 2, "max_slip": -1.0}, "max_slip = -1.0 must be > 0"),
    ({"omega": W, "avalanches": 2, "t_max": -1.0}, "t_max = -1.0 must be > 0"),
    ({"omega": W, "noise": D0, "avalanches": 4, "chains": 9}, "chains = 9 must be <= avalanches = 4"),
    ({"omega": W, "avalanches": 4, "chains": 2}, "chains = 2 needs noise > 0: a noise-free run is one trajectory"),
]


def _message(fn, **kw) -> str:
    with pytest.raises(ParameterError) as err:
        fn(**kw)
    return str(err.value)


@pytest.mark.parametrize(("kw", "match"), SHARED_MISTAKES)
def test_simulate_and_simulate_spatial_give_one_message_for_one_mistake(kw, match):
    zero_d = _message(df.simulate, **kw)
    spatial = _message(simulate_spatial, spatial=SpatialModel(cells=3), **kw)
    assert zero_d == spatial
    assert re.search(match, zero_d), zero_d


@pytest.mark.parametrize(
    "kw",
    [
        {"omega": 0.0},
        {"omega": W, "max_slip": -1.0},
        {"omega": W, "t_max": -1.0},
        {"omega": W, "microslip_threshold": 0.0},
        {"omega": W, "theta0": 2.0},
    ],
)
def test_the_fast_path_gives_simulates_message(kw):
    assert _message(simulate_fast, noise=D0, avalanches=2, **kw) == _message(df.simulate, noise=D0, avalanches=2, **kw)


def test_every_path_validates_before_it_runs():
    # at omega >= omega_flow a count from rest ends at the onset without a kernel (method "bound"):
    # its settings are still checked, as on every other path
    with pytest.warns(DriveWarning, match="omega_flow"):
        assert df.simulate(omega=2e-3, avalanches=1).metadata["method"] == "bound"
    for kw, match in [
        ({"rtol": 0.1}, "rtol = 0.1 must lie in"),
        ({"theta0": 2.0}, "theta0 = 2 must lie in"),
        ({"t_max": -1.0}, "t_max = -1.0 must be > 0"),
    ]:
        with pytest.raises(ParameterError, match=match), warnings.catch_warnings():
            warnings.simplefilter("ignore", DriveWarning)
            df.simulate(omega=2e-3, avalanches=1, **kw)


def test_max_slip_inf_means_never_continuous_in_both():
    # at omega = 4.7e-4 a noise-free avalanche lasts 777 (B to A): continuous flow for max_slip = 500
    # (the first slip ends the run), the default run's avalanches for max_slip = inf
    for run in (df.simulate, lambda **kw: simulate_spatial(SpatialModel(cells=2), **kw)):
        default = run(omega=4.7e-4, avalanches=2)
        assert default.regime == "intermittent" and len(default.avalanches) == 2
        short = run(omega=4.7e-4, avalanches=2, max_slip=500.0)
        assert short.regime == "continuous" and len(short.avalanches) == 0
        never = run(omega=4.7e-4, avalanches=2, max_slip=INF)
        assert never.regime == "intermittent" and never.metadata["max_slip"] == INF
        assert never.avalanches.equals(default.avalanches)
