"""Critical slowing down and the end of the intermittent regime, against independent checks.

References used: a scipy ``solve_ivp`` avalanche with its own events, plain
``simulate`` runs at the bracket ends, the canard connection (stable forward and
backward integrations, not the stick-slip kernel), and synthetic data with known
laws and noise.
"""

import dataclasses
import json
import math

import numpy as np
import pytest
from matplotlib.figure import Figure
from scipy.integrate import solve_ivp

import drumflow as df
from drumflow import DrumModel, ParameterError, paper
from drumflow.analysis import slowdown as sd

RTOL = sd.SLOWDOWN_RTOL


@pytest.fixture(scope="module")
def crit():
    return sd.omega_c()


@pytest.fixture(scope="module")
def quick():
    return sd.analyse_slowdown(quick=True)


def _scipy_avalanche(m: DrumModel, omega: float) -> dict:
    """Phases of the slip from ``(v, theta) = (0, theta_m)`` with DOP853 and scipy's event location."""

    def f(t, y):
        v, th = y
        return [math.sin(th) - float(m.friction(th, v)), -m.rho * v * math.tan(th) + omega]

    def ev_c(t, y):
        return f(t, y)[0]

    def ev_d(t, y):
        return y[0] - float(m.v_r_of(y[1]))

    def ev_a(t, y):
        return y[0]

    ev_c.direction = ev_d.direction = ev_a.direction = -1
    ev_a.terminal = True
    with np.errstate(under="ignore"):  # solve_ivp's minimum step at t = 0 underflows, harmlessly
        sol = solve_ivp(
            f, [0.0, 1e4], [0.0, m.theta_m], method="DOP853", rtol=1e-13, atol=1e-15, events=[ev_c, ev_d, ev_a]
        )
    t_c = sol.t_events[0][0]
    t_d = min(t for t in sol.t_events[1] if t > t_c)
    t_a = sol.t_events[2][0]
    return {"tau_B": t_c, "tau_C": t_d - t_c, "tau_D": t_a - t_d}


# --------------------------------------------------------------------------- one avalanche
@pytest.mark.parametrize("rel", [1e-1, 1e-4])
def test_avalanche_from_stick_matches_solve_ivp(crit, rel):
    m = DrumModel()
    w = crit.omega_c * (1.0 - rel)
    a = sd.avalanche_from_stick(m, w)
    ref = _scipy_avalanche(m, w)
    for k in ("tau_B", "tau_C", "tau_D"):
        assert getattr(a, k) == pytest.approx(ref[k], rel=1e-6), k


def test_avalanche_from_stick_continuous_is_none():
    m = DrumModel()
    w = 1.01 * m.omega_r
    assert sd.avalanche_from_stick(m, w) is None
    assert df.simulate(m, omega=w, theta0=m.theta_m, avalanches=1).regime == "continuous"


# --------------------------------------------------------------------------- omega_c
def test_omega_c_bracketed_by_independent_runs(crit):
    m = DrumModel()
    assert crit.lo < crit.hi and crit.rel_width <= 1e-14
    kw = {"theta0": m.theta_m, "avalanches": 1, "rtol": RTOL, "atol": RTOL * 1e-2}
    below = df.simulate(m, omega=crit.lo, **kw)
    assert below.regime == "intermittent" and len(below.avalanches) == 1
    above = df.simulate(m, omega=crit.hi, max_slip=1e5, **kw)  # 5x the criterion used inside
    assert above.regime == "continuous" and above.avalanches.empty
    # the runs from rest at theta_r quoted for the defaults stop at 4.73e-4 and not at 4.75e-4
    assert 4.73e-4 < crit.lo < crit.hi < 4.75e-4
    # the paper's "below rho v_r tan(theta_r) avalanches surely stop" fails: the end is below it
    assert crit.hi < m.omega_r and not crit.omega_r_stops
    assert df.simulate(m, omega=m.omega_r, **kw).regime == "continuous"


def test_cached_omega_c_cannot_be_changed_by_a_caller(crit):
    """omega_c hands out the cached object itself: every part of it must be immutable."""

    def immutable(x) -> bool:
        if dataclasses.is_dataclass(x):
            return type(x).__dataclass_params__.frozen and all(
                immutable(getattr(x, f.name)) for f in dataclasses.fields(x)
            )
        if isinstance(x, tuple):
            return all(immutable(v) for v in x)
        return isinstance(x, (bool, int, float, str))

    assert immutable(crit)
    before = crit.to_dict()
    with pytest.raises(dataclasses.FrozenInstanceError):
        crit.lo = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        crit.at_lo.tau_D = 0.0
    again = sd.omega_c()
    assert again is crit and again.to_dict() == before


def test_omega_c_agrees_with_canard_connection(crit):
    wc = sd.canard_omega_c(bracket=(crit.lo * (1 - 1e-6), crit.hi * (1 + 1e-6)))
    # bisection on the kernel at rtol 1e-12 vs the meeting of two stable scipy integrations
    assert abs(wc - crit.omega_c) / crit.omega_c < 5e-12


def test_canard_omega_c_on_its_default_bracket(crit):
    """The default bracket finds the root by itself (it used to raise for the paper's parameters)."""
    wc = sd.canard_omega_c()
    assert abs(wc - crit.omega_c) / crit.omega_c < 5e-12


def test_paper_model_omega_c_constant(crit):
    assert crit.omega_c == pytest.approx(sd.PAPER_MODEL_OMEGA_C, rel=1e-10)


def test_tau_D_grows_towards_omega_c_and_tau_C_does_not(crit):
    m = DrumModel()
    rel = np.array([1e-1, 1e-3, 1e-5, 1e-7, 1e-9, 1e-11])
    av = [sd.avalanche_from_stick(m, crit.omega_c * (1.0 - r)) for r in rel]
    tau_d = np.array([a.tau_D for a in av])
    assert np.all(np.diff(tau_d) > 0)
    # slow growth close to the end: two decades closer multiply tau_D by less than 1.3,
    # where the paper's law (p = 0.34) would multiply it by 10^0.68 = 4.8
    assert np.all(tau_d[3:] / tau_d[2:-1] < 1.3)
    tau_c = np.array([a.tau_C for a in av])
    assert abs(tau_c[-1] - tau_c[-2]) / tau_c[-1] < 1e-5
    assert (tau_d[-1] - tau_d[-2]) / tau_d[-1] > 0.05


# --------------------------------------------------------------------------- fitters on synthetic data
def test_log_fit_recovers_coefficient(rng):
    wc = 4.74e-4
    d = np.logspace(-12, -1, 45) * wc
    a, b = 6.0, -20.0
    tau = (b - a * np.log(d)) * np.exp(0.01 * rng.standard_normal(d.size))
    f = sd.fit_log_law(d, tau, wc, n_bootstrap=200, rng=rng)
    assert abs(f.param("a") - a) < 4 * f.err("a") and f.err("a") < 0.02 * a
    assert abs(f.param("b") - b) < 4 * f.err("b")
    # the bootstrap spread agrees with the covariance within a factor 2 for honest noise
    assert 0.5 < f.bootstrap_stderr[0] / f.err("a") < 2.0
    np.testing.assert_allclose(f.predict(wc - d), b - a * np.log(d), rtol=0.01)


def test_power_fit_recovers_exponent_and_end(rng):
    wp, p, A = 4.76e-4, 0.34, 1.0
    w = wp - np.logspace(math.log10(3e-9), math.log10(1.8e-4), 30)
    tau = A * (wp - w) ** -p * np.exp(0.005 * rng.standard_normal(w.size))
    f = sd.fit_power_law(w, tau)
    assert abs(f.param("p") - p) < 4 * f.err("p") and f.err("p") < 0.02
    assert abs(f.param("omega_plus") - wp) < 4 * f.err("omega_plus")
    # fixed omega_+, noise-free: the log-log least squares is exact
    g = sd.fit_power_law(w, A * (wp - w) ** -p, wp)
    assert g.param("p") == pytest.approx(p, rel=1e-10) and g.param("A") == pytest.approx(A, rel=1e-8)


@pytest.mark.parametrize(
    ("kind", "law", "min_hits"),
    [
        # nested in power_law_fitted: AIC keeps the smaller model when the likelihood ratio
        # chi2(1 dof) < 2, i.e. in 84% of realisations; choosing by RSS would give 0 of 16
        ("power_law_paper", lambda w: (paper.OMEGA_PLUS - w) ** -0.35, 10),
        ("power_law_fitted", lambda w: (4.745e-4 - w) ** -0.3, 15),
        ("logarithmic", lambda w: -40.0 - 8.0 * np.log(4.7412e-4 - w), 15),
    ],
)
def test_aic_selects_the_true_law(kind, law, min_hits):
    w = np.linspace(*paper.WINDOW, 20)
    hits = 0
    for seed in range(16):  # several noise realisations, not one lucky draw
        rng = np.random.default_rng(seed)
        tau = law(w) * np.exp(0.005 * rng.standard_normal(w.size))
        fits = sd.compare_laws(w, tau, 4.7412e-4, paper.OMEGA_PLUS)
        hits += sd.select_law(fits) == kind
    assert hits >= min_hits


# --------------------------------------------------------------------------- the analysis
def test_canard_rate_predicts_local_log_coefficient(quick):
    r = quick
    rel = r.distance / r.omega_c
    m = (rel >= 1e-11) & (rel <= 1e-5)
    # measured from the kernel's tau_D against 1/lambda_n of the scipy canard (slope not fitted)
    np.testing.assert_allclose(r.local_log_coefficient[m], r.canard_log_coefficient[m], rtol=0.06)
    # and the canard shape fits far better than a constant log coefficient, same 2 parameters
    assert r.canard_fit.rss < 0.1 * r.near_fits["logarithmic"].rss


def test_analyse_quick_contract(quick):
    d = quick.to_dict()
    json.dumps(d, allow_nan=False)
    keys = (
        "omega_c omega_c_bracket p_paper_omega_plus p_paper_omega_plus_stderr p_fitted p_fitted_stderr "
        "omega_plus_fitted omega_plus_fitted_stderr log_coefficient log_coefficient_stderr log_intercept "
        "best_law aic_power_law_paper aic_power_law_fitted aic_logarithmic omega tau_D distance tau_D_near"
    ).split()
    for k in keys:
        assert k in d, k
    lo, hi = d["omega_c_bracket"]
    assert lo < d["omega_c"] < hi
    assert len(d["omega"]) == len(d["tau_D"]) == paper.WINDOW_POINTS
    assert len(d["distance"]) == len(d["tau_D_near"])
    assert d["best_law"] == min(sd.FIT_LAWS, key=lambda k: d["aic"][k])
    assert all(x < hi for x in d["omega"])


def test_plot_slowdown(quick, tmp_path):
    from drumflow.plotting.slowdown import plot_slowdown

    fig = plot_slowdown(quick)
    assert isinstance(fig, Figure) and len(fig.axes) == 4
    fig.savefig(tmp_path / "fig4a.png", dpi=50)
    again = plot_slowdown(quick, fig=fig)
    assert again is fig and len(fig.axes) == 4


def test_laws_is_a_deprecated_alias_of_fit_laws():
    assert sd.FIT_LAWS == ("power_law_paper", "power_law_fitted", "logarithmic")
    assert "LAWS" not in sd.__all__ and "FIT_LAWS" in sd.__all__
    with pytest.warns(DeprecationWarning, match="FIT_LAWS"):
        assert sd.LAWS is sd.FIT_LAWS
    with pytest.warns(DeprecationWarning, match="FIT_LAWS"):
        from drumflow.analysis.slowdown import LAWS
    assert LAWS is sd.FIT_LAWS
    with pytest.raises(AttributeError):
        sd.NO_SUCH_NAME  # noqa: B018


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "call",
    [
        lambda: sd.avalanche_from_stick(None, -1e-4),
        lambda: sd.avalanche_from_stick(None, float("nan")),
        lambda: sd.avalanche_from_stick("model", 3e-4),
        lambda: sd.avalanche_from_stick(None, 3e-4, rtol=1e-3),
        lambda: sd.omega_c(rel_tol=0.0),
        lambda: sd.omega_c(bracket=(4.8e-4, 4.6e-4)),
        lambda: sd.omega_c(bracket=(4.8e-4, 4.9e-4)),
        lambda: sd.omega_c(bracket="ab"),
        lambda: sd.fit_log_law([1e-6, 1e-5], [1.0, 2.0]),
        lambda: sd.fit_log_law([-1e-6, 1e-5, 1e-4], [3.0, 2.0, 1.0]),
        lambda: sd.fit_log_law([1e-6, 1e-5, 1e-4], [3.0, 2.0]),
        lambda: sd.fit_log_law([1e-6, 1e-5, 1e-4], [3.0, 2.0, 1.0], space="cubic"),
        lambda: sd.fit_power_law([1e-4, 2e-4, 3e-4, 4e-4], [1.0, 2.0, 3.0, 4.0], omega_plus=3.5e-4),
        lambda: sd.fit_power_law([1e-4, 2e-4, 3e-4, 4e-4], [1.0, -2.0, 3.0, 4.0]),
        lambda: sd.compare_laws([1e-4, 2e-4, 3e-4, 4e-4], [1.0, 2.0, 3.0, 4.0], 3e-4),
        lambda: sd.select_law({}),
        lambda: sd.canard_omega_c(bracket=(4.75e-4, 4.8e-4)),
        lambda: sd.canard_omega_c(bracket=(4.8e-4, 4.7e-4)),
        lambda: sd.canard_profile(None, 4.74e-4, v_end=2.0),
        lambda: sd.analyse_slowdown(model="x"),
        lambda: sd.analyse_slowdown(seed=-1),
        lambda: sd.analyse_slowdown(window=(4e-4, 3e-4)),
        lambda: sd.analyse_slowdown(window=(4e-4,)),
        lambda: sd.analyse_slowdown(select_max_distance=0.5),
    ],
)
def test_bad_input_raises_parameter_error(call):
    with pytest.raises(ParameterError):
        call()


def test_plot_bad_input():
    from drumflow.plotting.slowdown import plot_slowdown

    with pytest.raises(ParameterError):
        plot_slowdown("not a result")
