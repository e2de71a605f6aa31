"""simulate(): the method it picks, what it refuses up front, and how it names the end of a run."""

import numpy as np
import pytest

import drumflow as df
from drumflow.model import ParameterError


@pytest.mark.parametrize(
    ("kw", "method"),
    [
        (dict(omega=3e-4, avalanches=3), "dopri5"),
        (dict(omega=3e-4, noise=1e-8, avalanches=3), "fast"),
        (dict(omega=3e-4, noise=1e-8, t_end=3000.0), "heun"),
        (dict(omega=3e-4, noise=1e-8, avalanches=3, sample_every=1.0), "heun"),
        (dict(protocol=df.ramp(3e-4, 3.1e-4, 1e-8), noise=1e-8), "heun"),
    ],
)
def test_auto_picks_the_fastest_correct_method(kw, method):
    run = df.simulate(seed=1, **kw)
    assert run.metadata["method"] == method
    assert ("dt" in run.metadata) == (method == "heun")
    assert ("rtol" in run.metadata) == (method == "dopri5")
    assert ("step_control" in run.metadata) == (method == "fast")
    assert run.avalanches["chain"].dtype == np.int64


@pytest.mark.parametrize("method", ["dopri5", "heun", "fast"])
def test_a_table_that_cannot_fit_in_memory_is_refused_up_front(method):
    noise = 0.0 if method == "dopri5" else 1e-8
    with pytest.raises(ParameterError, match="GiB"):
        df.simulate(omega=3e-4, noise=noise, avalanches=10**12, method=method)


def test_too_many_samples_are_refused_up_front():
    with pytest.raises(ParameterError, match="samples"):
        df.simulate(omega=3e-4, t_end=1e12, sample_every=1e-3)


def test_a_ramp_that_ends_in_continuous_flow_says_so():
    """Up through omega_c: the last slip lasts far longer than any avalanche, though less than max_slip."""
    run = df.simulate(protocol=df.ramp(4.6e-4, 4.9e-4, 2e-9))
    longest = (run.avalanches["tau_B"] + run.avalanches["tau_C"] + run.avalanches["tau_D"]).max()
    assert run.sliding_for > 5 * longest and run.sliding_for < run.metadata["max_slip"]
    assert run.regime == "continuous"
    # at constant drive below omega_c every run stops: intermittent, at rest at the end
    below = df.simulate(omega=4.6e-4, avalanches=3)
    assert below.regime == "intermittent" and below.sliding_for == 0.0
    # above it, the run stops at max_slip and says continuous
    above = df.simulate(omega=4.8e-4, avalanches=3, max_slip=5000.0)
    assert above.regime == "continuous" and above.sliding_for > 5000.0
