"""Critical slowing down (the paper's Fig. 4(a)) and the exact end of the intermittent regime.

At fixed ``omega`` and ``D0 = 0`` every avalanche starts from stick at ``theta_m``, so one
avalanche from there (:func:`avalanche_from_stick`) is the whole periodic sequence; it
stops below a sharp ``omega_c`` (:func:`omega_c`, bisection to round-off) and flows on
above it. Near the end ``tau_D`` grows; the paper's law ``tau_D = A (omega_+ - omega)^-p``,
the same law with ``omega_+`` fitted, and the logarithm ``tau_D = -a ln(omega_c - omega) + b``
are fitted and ranked by AIC (:func:`analyse_slowdown`). The logarithm is the passage
along the repelling slow manifold (a canard, :func:`canard_profile`), whose normal
repulsion rate ``lambda_n = tr J - f.J f / |f|^2`` sets ``a = 1 / lambda_n`` at the exit.
See ``docs/theory/slowdown.md``.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, least_squares

from .. import _equations as _eq
from .. import paper
from ..io import to_jsonable as _json
from ..model import DrumModel, ParameterError, check_count, check_finite
from ..numerics.fits import aic as _aic
from ..numerics.fits import bootstrap_std as _bootstrap
from ..numerics.fits import least_squares_cov as _lsq
from ..numerics.roots import RTOL, XTOL, bisect_predicate, roots_on_grid
from ..simulation import simulate
from ._checks import check_model as _check_model

__all__ = [
    "PAPER_MODEL_OMEGA_C",
    "LAWS",
    "FIT_NAMES",
    "StickAvalanche",
    "CriticalOmega",
    "LawFit",
    "CanardProfile",
    "SlowdownResult",
    "avalanche_from_stick",
    "omega_c",
    "fit_power_law",
    "fit_log_law",
    "compare_laws",
    "select_law",
    "canard_omega_c",
    "canard_profile",
    "fit_canard_law",
    "analyse_slowdown",
]

#: ``omega_c`` of the paper's parameters as :func:`omega_c` measures it (rounded; the
#: tests check it): maps the paper's ``omega_+`` to other parameters by its offset.
PAPER_MODEL_OMEGA_C = 4.7412265965e-4
#: The three laws ranked by :func:`select_law`.
LAWS = ("power_law_paper", "power_law_fitted", "logarithmic")
#: Display names of the fits of ``SlowdownResult.to_dict`` (report, figures, command line): the
#: power law with a free end is fitted twice, on the paper's window and near ``omega_c``.
FIT_NAMES = {
    "p_paper_omega_plus": f"paper's power law (omega_+ = {paper.OMEGA_PLUS:.2e} fixed), on the paper's window",
    "window_p_fitted": "window power law (omega_+ fitted), on the paper's window",
    "near_end_p": "near-end power law (end fitted), on the points near omega_c",
    "log_coefficient": "logarithmic law, on the points near omega_c",
}

#: Tolerance of the adaptive kernel for everything here. ``omega_c`` moves by
#: 5e-13 (relative) from ``rtol = 1e-12`` to ``1e-13`` but by 4e-11 from ``1e-10``
#: (the default of :func:`drumflow.simulate`), which would blur the nearest distances.
SLOWDOWN_RTOL = 1e-12
#: Relative distances ``(omega_c - omega) / omega_c`` of the near-end data.
NEAR_RANGE = (1e-12, 1e-1)
#: The laws are ranked on the near-end points with ``delta / omega_c`` at most this.
SELECT_MAX_DISTANCE = 1e-4
#: Cut-offs at which the ranking is repeated to show it does not hinge on one choice.
CUTOFFS = (1e-1, 1e-2, 1e-4, 1e-6, 1e-8)


# =====================================================================================
# Small helpers
# =====================================================================================
def _check_rtol(rtol: float) -> float:
    rtol = check_finite("rtol", rtol, positive=True)
    if not 1e-14 <= rtol <= 1e-6:
        raise ParameterError(f"rtol = {rtol:g} must lie in [1e-14, 1e-6]")
    return rtol


def _default_max_slip(model: DrumModel) -> float:
    # An avalanche lasts about 1/rho (tau_C ~ 0.7/rho for the defaults, 1e3 at most
    # in double precision near omega_c): 20/rho (2e4 for the defaults) is a 20-fold margin.
    return 20.0 / model.rho


# =====================================================================================
# One avalanche from stick at theta_m
# =====================================================================================
@dataclass(frozen=True)
class StickAvalanche:
    """One noise-free avalanche started from stick at ``theta_m`` at fixed ``omega``.

    Parameters
    ----------
    omega : float
        The drive.
    tau_B, tau_C, tau_D : float
        Phase durations (``docs/model.md``): B -> C (peak), C -> D (fold crossing),
        D -> A (stop). ``NaN`` for ``tau_C, tau_D`` if the slip stopped without
        crossing the fold.
    theta_A : float
        Angle at the stop.
    v_peak : float
        Largest velocity.

    Examples
    --------
    >>> a = avalanche_from_stick(DrumModel(), 4.7e-4)
    >>> round(a.tau_D, 2), round(a.v_peak, 4)
    (66.84, 1.0343)
    """

    omega: float
    tau_B: float
    tau_C: float
    tau_D: float
    theta_A: float
    v_peak: float

    @property
    def slip_duration(self) -> float:
        """``tau_B + tau_C + tau_D``: B to A.

        Examples
        --------
        >>> a = avalanche_from_stick(DrumModel(), 4.7e-4)
        >>> a.slip_duration == a.tau_B + a.tau_C + a.tau_D
        True
        """
        return self.tau_B + self.tau_C + self.tau_D

    def to_dict(self) -> dict:
        """Plain dictionary (``None`` for missing values).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> round(avalanche_from_stick(DrumModel(), 4.7e-4).to_dict()["tau_D"], 2)
        66.84
        """
        return _json({k: getattr(self, k) for k in ("omega", "tau_B", "tau_C", "tau_D", "theta_A", "v_peak")})


def avalanche_from_stick(
    model: DrumModel | None,
    omega: float,
    *,
    rtol: float = SLOWDOWN_RTOL,
    max_slip: float | None = None,
) -> StickAvalanche | None:
    """The avalanche started from ``v = 0``, ``theta = theta_m``, or ``None`` if it never stops.

    The kernel treats a stuck state with ``theta >= theta_m`` as the onset B, so
    starting at exactly ``theta_m`` makes ``t = 0`` the time of B; this is the state
    every avalanche of the periodic noise-free sequence starts from.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's if ``None``).
    omega : float
        Fixed drive ``> 0``.
    rtol : float
        Relative tolerance of the adaptive Dormand-Prince kernel (``atol = rtol / 100``).
    max_slip : float, optional
        A slip longer than this is continuous flow. Default ``20 / rho`` (``2e4``):
        stopping avalanches last at most ``~1e3`` even at the last floating-point
        ``omega`` below ``omega_c`` (``tau_D`` grows only like ``ln(1/delta)``).

    Returns
    -------
    StickAvalanche or None
        ``None`` when the regime is continuous.

    Raises
    ------
    ParameterError
        On bad input, or if the slip from ``theta_m`` never reaches the avalanche
        threshold (a micro-slip): then there is no avalanche to time.

    Examples
    --------
    >>> round(avalanche_from_stick(DrumModel(), 4.7e-4).tau_C, 1)
    681.1
    >>> avalanche_from_stick(DrumModel(), 5e-4) is None
    True
    """
    model = _check_model(model)
    omega = check_finite("omega", omega, positive=True)
    rtol = _check_rtol(rtol)
    max_slip = _default_max_slip(model) if max_slip is None else check_finite("max_slip", max_slip, positive=True)
    # the slip begins at t = 0; a limit past max_slip lets the kernel call it continuous,
    # and the loading term bounds the run should the first episode be a micro-slip
    t_max = 2.0 * max_slip + 4.0 * model.theta_m / omega
    run = simulate(
        model,
        omega=omega,
        theta0=model.theta_m,
        avalanches=1,
        rtol=rtol,
        atol=rtol * 1e-2,
        max_slip=max_slip,
        t_max=t_max,
    )
    if run.regime == "continuous":
        return None
    if len(run.avalanches) == 0:
        raise ParameterError(
            f"omega = {omega:g}: the slip from theta_m never reaches the avalanche threshold, there is no avalanche"
        )
    r = run.avalanches.iloc[0]
    return StickAvalanche(
        omega=omega,
        tau_B=float(r["tau_B"]),
        tau_C=float(r["tau_C"]),
        tau_D=float(r["tau_D"]),
        theta_A=float(r["theta_A"]),
        v_peak=float(r["v_peak"]),
    )


# =====================================================================================
# The end of the intermittent regime
# =====================================================================================
@dataclass(frozen=True)
class CriticalOmega:
    """Bracket of the largest fixed ``omega`` at which the avalanche from stick still stops.

    Parameters
    ----------
    lo, hi : float
        The avalanche from stick at ``theta_m`` stops at ``lo`` and does not at ``hi``.
    rtol, max_slip : float
        Solver tolerance and continuous-flow criterion of every run.
    n_runs : int
        Avalanches simulated.
    start_bracket : tuple of float
        Where the bisection started (derived from the paper's bounds ``omega_r``, ``omega_m``).
    omega_r_stops, omega_m_stops : bool
        Whether the avalanche stops at the paper's bounds ``rho v_r tan(theta_r)`` and
        ``rho v_m tan(theta_m)``.
    at_lo : StickAvalanche
        The avalanche at ``lo``.
    confirm_max_slip : float
        The run at ``hi`` was repeated with this longer ``max_slip`` and still did not stop.
    check_rtol, check_omega_c : float
        The same bisection with the solver ten times tighter (``rtol / 10``; ``10 rtol``
        where that would leave the solver's range) and its midpoint (``NaN`` without
        the check).
    uncertainty : float
        Absolute uncertainty of :attr:`omega_c`: the larger of half the bracket and
        ``|omega_c - check_omega_c|`` (the solver's share, which dominates). Every
        printed ``omega_c`` carries only the digits this supports
        (:func:`drumflow.report.numbers.format_value`).

    Examples
    --------
    >>> c = omega_c(DrumModel())
    >>> round(c.omega_c, 10), c.rel_width < 1e-14
    (0.0004741227, True)
    """

    lo: float
    hi: float
    rtol: float
    max_slip: float
    n_runs: int
    start_bracket: tuple[float, float]
    omega_r_stops: bool
    omega_m_stops: bool
    at_lo: StickAvalanche
    confirm_max_slip: float
    check_rtol: float = math.nan
    check_omega_c: float = math.nan
    uncertainty: float = math.nan

    @property
    def omega_c(self) -> float:
        """Midpoint of the bracket.

        Examples
        --------
        >>> c = omega_c(DrumModel())
        >>> c.omega_c == 0.5 * (c.lo + c.hi)
        True
        """
        return 0.5 * (self.lo + self.hi)

    @property
    def rel_width(self) -> float:
        """``(hi - lo) / hi``.

        Examples
        --------
        >>> c = omega_c(DrumModel())
        >>> c.rel_width < 1e-14
        True
        """
        return (self.hi - self.lo) / self.hi

    def to_dict(self) -> dict:
        """Plain dictionary.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> c = omega_c(DrumModel())
        >>> round(c.to_dict()["omega_c"], 10)
        0.0004741227
        """
        return _json(
            {
                "omega_c": self.omega_c,
                "uncertainty": self.uncertainty,
                "bracket": [self.lo, self.hi],
                "rel_width": self.rel_width,
                "check_rtol": self.check_rtol,
                "check_omega_c": self.check_omega_c,
                "rtol": self.rtol,
                "max_slip": self.max_slip,
                "confirm_max_slip": self.confirm_max_slip,
                "n_runs": self.n_runs,
                "start_bracket": list(self.start_bracket),
                "omega_r_stops": self.omega_r_stops,
                "omega_m_stops": self.omega_m_stops,
                "at_lo": self.at_lo.to_dict(),
            }
        )


def omega_c(
    model: DrumModel | None = None,
    rel_tol: float = 1e-14,
    *,
    rtol: float = SLOWDOWN_RTOL,
    max_slip: float | None = None,
    bracket: tuple[float, float] | None = None,
    solver_check: bool = True,
) -> CriticalOmega:
    """Bracket the largest fixed ``omega`` at which the avalanche from stick at ``theta_m`` stops.

    This is the one computation of the end of the intermittent regime: the steady-flow
    analysis (:func:`drumflow.analysis.steady.find_cycle_end`), the hysteresis study
    (:func:`drumflow.analysis.hysteresis.fixed_omega_limit`) and :func:`analyse_slowdown`
    all call it with its defaults, so they report the same number. Results are cached
    per argument set (the model is frozen and the runs are deterministic).

    With ``solver_check`` (default) the bisection is repeated with the solver ten times
    tighter; the difference sets :attr:`CriticalOmega.uncertainty`.

    Bisection on "does :func:`avalanche_from_stick` stop". The start bracket comes
    from the paper's bounds: ``hi = omega_m`` (doubled until the flow there is
    continuous) and ``lo = omega_r`` (halved until the avalanche there stops; for
    the paper's parameters it does *not* stop at ``omega_r``: the end lies below
    the bound). Runs are cheap, so the default goes to a
    relative ``1e-14`` (near-end distances reach ``1e-12 omega_c``); the loop also
    ends when ``lo`` and ``hi`` are adjacent floats.

    The result holds for the discretised flow at ``rtol``: the bracket moves by
    about ``5e-13`` (relative) between ``rtol = 1e-12`` and ``1e-13`` and agrees with
    the solver-independent :func:`canard_omega_c` to that level.

    ``max_slip`` (default ``20 / rho``) is justified twice: stopping slips near the end
    last about ``1e3`` at most (reported in ``at_lo``), and the run at ``hi`` is
    repeated with ``10 max_slip`` and must still not stop.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's if ``None``).
    rel_tol : float
        Stop when ``hi - lo <= rel_tol * hi``; in ``[1e-16, 1e-2]``.
    rtol : float
        Solver tolerance of every run.
    max_slip : float, optional
        Continuous-flow criterion.
    bracket : (float, float), optional
        Start bracket ``(lo, hi)`` instead of the paper's bounds; it must stop at
        ``lo`` and not at ``hi``.
    solver_check : bool
        Repeat at the tighter tolerance for :attr:`CriticalOmega.uncertainty`.

    Returns
    -------
    CriticalOmega
        The bracket ``(lo, hi)``, its uncertainty and the checks.

    Raises
    ------
    ParameterError
        On bad input, if no stopping or no continuous ``omega`` is found, or if
        ``max_slip`` proves too short.

    Examples
    --------
    >>> c = omega_c(DrumModel())
    >>> c.lo < c.omega_c < c.hi, c.uncertainty < 1e-15
    (True, True)
    """
    model = _check_model(model)
    rel_tol = check_finite("rel_tol", rel_tol, positive=True)
    rtol = _check_rtol(rtol)
    if max_slip is not None:
        max_slip = check_finite("max_slip", max_slip, positive=True)
    if bracket is not None:
        try:
            bracket = tuple(
                check_finite(n, x, positive=True) for n, x in zip(("bracket[0]", "bracket[1]"), bracket, strict=True)
            )
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"bracket = {bracket!r} must be two numbers (lo, hi)") from exc
    return _omega_c_cached(model, rel_tol, rtol, max_slip, bracket, bool(solver_check))


@functools.lru_cache(maxsize=64)
def _omega_c_cached(
    model: DrumModel,
    rel_tol: float,
    rtol: float,
    max_slip: float | None,
    bracket: tuple[float, float] | None,
    solver_check: bool,
) -> CriticalOmega:
    crit = _omega_c_once(model, rel_tol, rtol=rtol, max_slip=max_slip, bracket=bracket)
    if not solver_check:
        return replace(crit, uncertainty=0.5 * (crit.hi - crit.lo))
    check_rtol = rtol / 10.0 if rtol >= 1e-13 else rtol * 10.0
    # the tighter solver moves the end by ~1e-12 relative: start from a bracket around the first one
    around = (crit.lo * (1.0 - 1e-8), crit.hi * (1.0 + 1e-8))
    try:
        chk = _omega_c_once(model, rel_tol, rtol=check_rtol, max_slip=crit.max_slip, bracket=around)
    except ParameterError:
        chk = _omega_c_once(model, rel_tol, rtol=check_rtol, max_slip=crit.max_slip, bracket=None)
    unc = max(0.5 * (crit.hi - crit.lo), abs(chk.omega_c - crit.omega_c))
    return replace(
        crit, n_runs=crit.n_runs + chk.n_runs, check_rtol=check_rtol, check_omega_c=chk.omega_c, uncertainty=unc
    )


def _omega_c_once(
    model: DrumModel,
    rel_tol: float = 1e-14,
    *,
    rtol: float = SLOWDOWN_RTOL,
    max_slip: float | None = None,
    bracket: tuple[float, float] | None = None,
) -> CriticalOmega:
    """One bisection at one solver tolerance (see :func:`omega_c`)."""
    rel_tol = check_finite("rel_tol", rel_tol, positive=True)
    if not 1e-16 <= rel_tol <= 1e-2:
        raise ParameterError(f"rel_tol = {rel_tol:g} must lie in [1e-16, 1e-2]")
    rtol = _check_rtol(rtol)
    max_slip = _default_max_slip(model) if max_slip is None else check_finite("max_slip", max_slip, positive=True)
    n_runs = 0
    seen: dict[float, StickAvalanche | None] = {}

    def run(w: float) -> StickAvalanche | None:
        nonlocal n_runs
        if w not in seen:
            n_runs += 1
            seen[w] = avalanche_from_stick(model, w, rtol=rtol, max_slip=max_slip)
        return seen[w]

    omega_r_stops = run(model.omega_r) is not None
    omega_m_stops = run(model.omega_m) is not None
    if bracket is None:
        lo, hi = model.omega_r, model.omega_m
        for _ in range(20):
            if run(hi) is None:
                break
            lo, hi = hi, 2.0 * hi
        else:
            raise ParameterError(f"the avalanche from theta_m still stops at omega = {hi:g}: no continuous flow found")
        for _ in range(40):
            if run(lo) is not None:
                break
            hi, lo = lo, 0.5 * lo
        else:
            raise ParameterError(f"the avalanche from theta_m does not stop even at omega = {lo:g}")
    else:
        try:
            lo, hi = (
                check_finite(n, x, positive=True) for n, x in zip(("bracket[0]", "bracket[1]"), bracket, strict=True)
            )
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"bracket = {bracket!r} must be two numbers (lo, hi)") from exc
        if not lo < hi:
            raise ParameterError(f"bracket = ({lo:g}, {hi:g}) needs lo < hi")
        if run(lo) is None:
            raise ParameterError(f"bracket lo = {lo:g}: the avalanche from theta_m does not stop there")
        if run(hi) is not None:
            raise ParameterError(f"bracket hi = {hi:g}: the avalanche from theta_m still stops there")
    start = (lo, hi)
    lo, hi = bisect_predicate(lambda w: run(w) is not None, lo, hi, rtol=rel_tol)
    at_lo = run(lo)
    assert at_lo is not None
    confirm = 10.0 * max_slip
    if avalanche_from_stick(model, hi, rtol=rtol, max_slip=confirm) is not None:
        raise ParameterError(
            f"max_slip = {max_slip:g} is too short: at omega = {hi:.15g} the slip stops within {confirm:g}"
        )
    n_runs += 1
    return CriticalOmega(
        lo=lo,
        hi=hi,
        rtol=rtol,
        max_slip=max_slip,
        n_runs=n_runs,
        start_bracket=start,
        omega_r_stops=omega_r_stops,
        omega_m_stops=omega_m_stops,
        at_lo=at_lo,
        confirm_max_slip=confirm,
    )


# =====================================================================================
# Fits
# =====================================================================================
Space = Literal["log", "linear"]


@dataclass(frozen=True)
class LawFit:
    """A least-squares fit of one law for ``tau_D(omega)``.

    The residuals are ``ln(tau) - ln(model)`` (``space = "log"``, the paper's
    log-log least squares, used for every law so that their AIC compare) or
    ``tau - model`` (``space = "linear"``).

    Parameters
    ----------
    law : str
        ``"power_law_paper"`` (``tau = A (omega_+ - omega)^-p``, ``omega_+`` fixed),
        ``"power_law_fitted"`` (the same with ``omega_+`` fitted),
        ``"logarithmic"`` (``tau = -a ln(omega_end - omega) + b``, ``omega_end`` fixed), or
        ``"canard"`` (:func:`fit_canard_law`).
    names, values, stderr : tuple
        Parameters, estimates and standard errors from the covariance
        ``s^2 (J^T J)^-1``, ``s^2 = RSS / (n - k)``.
    bootstrap_stderr : tuple
        Standard deviation of the estimates over bootstrap resamples of the points
        (``NaN`` if none were drawn).
    omega_end : float
        ``omega_+`` (fixed or fitted) of a power law, ``omega_c`` of the log law.
    rss, n, k, aic : float, int, int, float
        Residual sum of squares, points, fitted parameters,
        ``AIC = n ln(RSS / n) + 2 k``.
    space : {"log", "linear"}
    residuals : numpy.ndarray
        Residuals at the fitted points.

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> tau = 30 - 5 * np.log(d)
    >>> fit = fit_log_law(d, tau, omega_end=4.74e-4)
    >>> fit.law, round(fit.param("a"), 6), round(fit.param("b"), 6)
    ('logarithmic', 5.0, 30.0)
    """

    law: str
    names: tuple[str, ...]
    values: tuple[float, ...]
    stderr: tuple[float, ...]
    bootstrap_stderr: tuple[float, ...]
    omega_end: float
    rss: float
    n: int
    k: int
    aic: float
    space: str
    residuals: np.ndarray = field(repr=False, compare=False)

    def param(self, name: str) -> float:
        """Estimate of parameter ``name``.

        Parameters
        ----------
        name : str
            One of :attr:`names`.

        Returns
        -------
        float
            The estimate.

        Examples
        --------
        >>> fit = fit_log_law([1e-8, 1e-7, 1e-6], [100.0, 90.0, 80.0])
        >>> fit.names, round(fit.param("b"), 4)
        (('a', 'b'), 20.0)
        """
        return self.values[self.names.index(name)]

    def err(self, name: str) -> float:
        """Standard error of parameter ``name``.

        Parameters
        ----------
        name : str
            One of :attr:`names`.

        Returns
        -------
        float
            Its standard error (from the covariance of the fit).

        Examples
        --------
        >>> fit = fit_log_law([1e-8, 1e-7, 1e-6], [100.0, 90.0, 80.0])
        >>> fit.err("a") < 1e-9
        True
        """
        return self.stderr[self.names.index(name)]

    def predict(self, omega: Any) -> np.ndarray:
        """The fitted law at ``omega`` (``NaN`` where it is undefined).

        Parameters
        ----------
        omega : float or array_like of float
            Drives.

        Returns
        -------
        numpy.ndarray
            The law's ``tau`` at ``omega``.

        Raises
        ------
        ParameterError
            For a law without a closed form in ``omega`` (``canard``).

        Examples
        --------
        >>> fit = fit_log_law([1e-8, 1e-7, 1e-6], [100.0, 90.0, 80.0], omega_end=1e-3)
        >>> round(float(fit.predict(1e-3 - 1e-7)), 4)
        90.0
        """
        w = np.asarray(omega, dtype=float)
        d = self.omega_end - w
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.law == "logarithmic":
                out = self.param("b") - self.param("a") * np.log(d)
            elif self.law in ("power_law_paper", "power_law_fitted"):
                out = self.param("A") * d ** (-self.param("p"))
            else:
                raise ParameterError(f"law {self.law!r} has no closed form in omega")
        return np.where(d > 0, out, np.nan)

    def to_dict(self) -> dict:
        """Plain dictionary.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> fit_log_law([1e-8, 1e-7, 1e-6], [100.0, 90.0, 80.0]).to_dict()["law"]
        'logarithmic'
        """
        return _json(
            {
                "law": self.law,
                "params": dict(zip(self.names, self.values, strict=True)),
                "stderr": dict(zip(self.names, self.stderr, strict=True)),
                "bootstrap_stderr": dict(zip(self.names, self.bootstrap_stderr, strict=True)),
                "omega_end": self.omega_end,
                "rss": self.rss,
                "n": self.n,
                "k": self.k,
                "aic": self.aic,
                "space": self.space,
            }
        )


def _check_xy(x: Any, y: Any, xname: str, min_points: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        xa = np.asarray(x, dtype=float).ravel()
        ya = np.asarray(y, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError(f"{xname} and tau must be arrays of numbers") from None
    if xa.size != ya.size:
        raise ParameterError(f"{xname} has {xa.size} values but tau has {ya.size}")
    keep = np.isfinite(xa) & np.isfinite(ya)
    xa, ya = xa[keep], ya[keep]
    if xa.size < min_points:
        raise ParameterError(f"need at least {min_points} finite points, got {xa.size}")
    if np.any(ya <= 0):
        raise ParameterError("tau must be > 0")
    return xa, ya


def _check_space(space: str) -> None:
    if space not in ("log", "linear"):
        raise ParameterError(f"space = {space!r} must be 'log' or 'linear'")


def _power_residual(space: Space, w: np.ndarray, y: np.ndarray):
    ly = np.log(y)

    def res(ln_a: float, p: float, wp: float) -> np.ndarray:
        ln_model = ln_a - p * np.log(wp - w)
        return ln_model - ly if space == "log" else np.exp(ln_model) - y

    return res


def fit_power_law(
    omega: Any,
    tau: Any,
    omega_plus: float | None = None,
    *,
    space: Space = "log",
    n_bootstrap: int = 0,
    rng: np.random.Generator | None = None,
) -> LawFit:
    """Fit ``tau = A (omega_+ - omega)^-p``, with ``omega_+`` fixed or fitted.

    With ``omega_plus`` given and ``space = "log"`` this is the paper's fit: linear
    least squares of ``ln tau`` on ``ln(omega_+ - omega)``. With ``omega_plus = None``
    ``omega_+`` is fitted too, as ``omega_+ = max(omega) + exp(u)`` (so the law stays
    defined on the data), from several starts ``exp(u) = max(omega) * 10^-15 .. 10^-1``
    keeping the smallest RSS; its standard error is ``exp(u) se(u)``.

    Parameters
    ----------
    omega, tau : array_like
        Drives (all below ``omega_plus``) and durations ``> 0``.
    omega_plus : float, optional
        Fixed ``omega_+``; ``None`` to fit it.
    space : {"log", "linear"}
        Residuals of ``ln tau`` or of ``tau``.
    n_bootstrap : int
        Bootstrap resamples of the points for ``bootstrap_stderr`` (needs ``rng``).
    rng : numpy.random.Generator, optional
        Random stream of the bootstrap.

    Returns
    -------
    LawFit
        Parameters ``A, p`` (and ``omega_plus``).

    Raises
    ------
    ParameterError
        For a bad ``space``, too few points, an ``omega_plus`` not above every ``omega``, or a fit that fails.

    Examples
    --------
    >>> import numpy as np
    >>> w = 4.74e-4 - np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> fit = fit_power_law(w, 2 * (4.76e-4 - w) ** -0.5, omega_plus=4.76e-4)
    >>> round(fit.param("A"), 6), round(fit.param("p"), 6)
    (2.0, 0.5)
    """
    _check_space(space)
    w, y = _check_xy(omega, tau, "omega", 3 if omega_plus is not None else 4)
    wmax = float(w.max())
    res = _power_residual(space, w, y)
    if omega_plus is not None:
        wp = check_finite("omega_plus", omega_plus, positive=True)
        if not wp > wmax:
            raise ParameterError(f"omega_plus = {wp:g} must exceed every omega (max {wmax:g})")
        X = np.column_stack([np.ones_like(w), -np.log(wp - w)])

        def once(idx: np.ndarray) -> np.ndarray:
            lin = np.linalg.lstsq(X[idx], np.log(y[idx]), rcond=None)[0]
            if space == "log":
                return lin
            r = _power_residual(space, w[idx], y[idx])
            return least_squares(lambda q: r(q[0], q[1], wp), lin, method="lm").x

        x0 = np.linalg.lstsq(X, np.log(y), rcond=None)[0]
        x, cov, rss = _lsq(lambda q: res(q[0], q[1], wp), x0)
        r = res(x[0], x[1], wp)
        se = np.sqrt(np.diag(cov))
        boot = _bootstrap(once, w.size, 2, n_bootstrap, rng)
        a = math.exp(x[0])
        return LawFit(
            law="power_law_paper",
            names=("A", "p"),
            values=(a, float(x[1])),
            stderr=(a * float(se[0]), float(se[1])),
            bootstrap_stderr=(a * float(boot[0]), float(boot[1])),
            omega_end=wp,
            rss=rss,
            n=w.size,
            k=2,
            aic=_aic(rss, w.size, 2),
            space=space,
            residuals=r,
        )

    # omega_+ fitted: u = ln(omega_+ - max(omega)), bounded so that the offset stays
    # between round-off of omega and omega itself. The law is evaluated on
    # omega_+ - omega = exp(u) + (max(omega) - omega): forming omega_+ itself would
    # round offsets below one ulp of omega away and make the fit blind to u.
    gap = wmax - w  # exact (Sterbenz) for omega within a factor 2 of each other
    u_lo, u_hi = math.log(wmax * 1e-16), math.log(wmax * 10.0)
    bounds = ([-np.inf, -np.inf, u_lo], [np.inf, np.inf, u_hi])
    ly = np.log(y)

    def resu(q: np.ndarray, gg: np.ndarray = gap, yy: np.ndarray = y, lyy: np.ndarray = ly) -> np.ndarray:
        ln_model = q[0] - q[1] * np.log(math.exp(q[2]) + gg)
        return ln_model - lyy if space == "log" else np.exp(ln_model) - yy

    best = None
    for e in range(-15, 0):
        u0 = math.log(wmax * 10.0**e)
        Xs = np.column_stack([np.ones_like(w), -np.log(math.exp(u0) + gap)])
        lin = np.linalg.lstsq(Xs, ly, rcond=None)[0]
        try:
            sol = least_squares(resu, np.array([lin[0], lin[1], u0]), bounds=bounds)
        except (ValueError, FloatingPointError):
            continue
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None:
        raise ParameterError("the power law with fitted omega_+ could not be fitted to these points")
    x, cov, rss = _lsq(resu, best.x, bounds=bounds)
    r = resu(x)
    se = np.sqrt(np.abs(np.diag(cov)))
    off = math.exp(x[2])

    def once_f(idx: np.ndarray) -> np.ndarray:
        sol = least_squares(lambda q: resu(q, gap[idx], y[idx], ly[idx]), x, bounds=bounds)
        # the spread of omega_+ is that of its offset from the fixed max(omega)
        return np.array([math.exp(sol.x[0]), sol.x[1], math.exp(sol.x[2])])

    boot = _bootstrap(once_f, w.size, 3, n_bootstrap, rng)
    a = math.exp(x[0])
    return LawFit(
        law="power_law_fitted",
        names=("A", "p", "omega_plus"),
        values=(a, float(x[1]), wmax + off),
        stderr=(a * float(se[0]), float(se[1]), off * float(se[2])),
        bootstrap_stderr=tuple(float(b) for b in boot),
        omega_end=wmax + off,
        rss=rss,
        n=w.size,
        k=3,
        aic=_aic(rss, w.size, 3),
        space=space,
        residuals=r,
    )


def fit_log_law(
    distance: Any,
    tau: Any,
    omega_end: float = 0.0,
    *,
    space: Space = "log",
    n_bootstrap: int = 0,
    rng: np.random.Generator | None = None,
) -> LawFit:
    """Fit ``tau = -a ln(delta) + b`` with ``delta = omega_end - omega > 0`` given.

    Linear least squares in ``tau`` start the fit; with ``space = "log"`` the
    residuals are ``ln tau - ln(b - a ln delta)``.

    Parameters
    ----------
    distance : array_like
        ``delta = omega_c - omega > 0`` (natural log is taken).
    tau : array_like
        Durations ``> 0``.
    omega_end : float
        Stored as the law's end so that :meth:`LawFit.predict` works in ``omega``.
    space : {"log", "linear"}
        Residuals of ``ln tau`` or of ``tau``.
    n_bootstrap : int
        Bootstrap resamples for ``bootstrap_stderr`` (needs ``rng``).
    rng : numpy.random.Generator, optional
        Random stream of the bootstrap.

    Returns
    -------
    LawFit
        Parameters ``a, b``.

    Raises
    ------
    ParameterError
        For a bad ``space``, fewer than 3 points, or a distance or ``tau`` ``<= 0``.

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> tau = 30 - 5 * np.log(d)
    >>> fit = fit_log_law(d, tau)
    >>> round(fit.param("a"), 6), fit.rss < 1e-20
    (5.0, True)
    """
    _check_space(space)
    d, y = _check_xy(distance, tau, "distance", 3)
    if np.any(d <= 0):
        raise ParameterError("distance = omega_c - omega must be > 0")
    omega_end = check_finite("omega_end", omega_end)
    L = np.log(d)

    def res(q: np.ndarray, LL: np.ndarray = L, yy: np.ndarray = y) -> np.ndarray:
        m = q[1] - q[0] * LL
        if space == "linear":
            return m - yy
        # the law is only defined where it is positive: penalise, do not take log of <= 0
        return np.where(m > 0, np.log(np.where(m > 0, m, 1.0)) - np.log(yy), 1e3)

    def start(LL: np.ndarray, yy: np.ndarray) -> np.ndarray:
        X = np.column_stack([-LL, np.ones_like(LL)])
        return np.linalg.lstsq(X, yy, rcond=None)[0]

    def once(idx: np.ndarray) -> np.ndarray:
        return least_squares(lambda q: res(q, L[idx], y[idx]), start(L[idx], y[idx]), method="lm").x

    x, cov, rss = _lsq(res, start(L, y))
    r = res(x)
    se = np.sqrt(np.diag(cov))
    boot = _bootstrap(once, d.size, 2, n_bootstrap, rng)
    return LawFit(
        law="logarithmic",
        names=("a", "b"),
        values=(float(x[0]), float(x[1])),
        stderr=(float(se[0]), float(se[1])),
        bootstrap_stderr=(float(boot[0]), float(boot[1])),
        omega_end=omega_end,
        rss=rss,
        n=d.size,
        k=2,
        aic=_aic(rss, d.size, 2),
        space=space,
        residuals=r,
    )


def compare_laws(
    omega: Any,
    tau: Any,
    omega_end: float,
    omega_plus_paper: float = paper.OMEGA_PLUS,
    *,
    space: Space = "log",
    n_bootstrap: int = 0,
    rng: np.random.Generator | None = None,
) -> dict[str, LawFit]:
    """Fit the three laws of :data:`LAWS` to the same points.

    Parameters
    ----------
    omega, tau : array_like
        The data, ``omega < omega_end``.
    omega_end : float
        ``omega_c`` of the logarithmic law (distances ``omega_end - omega``).
    omega_plus_paper : float
        The fixed ``omega_+`` of ``"power_law_paper"``.
    space : {"log", "linear"}
        Residuals of ``ln tau`` or of ``tau`` (:func:`fit_power_law`).
    n_bootstrap : int
        Bootstrap resamples (needs ``rng``).
    rng : numpy.random.Generator, optional
        Random stream of the bootstrap.

    Returns
    -------
    dict
        ``law -> LawFit``; rank them with :func:`select_law`.

    Raises
    ------
    ParameterError
        For fewer than 4 points, values not finite and positive, or an ``omega >= omega_end``.

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> tau = 30 - 5 * np.log(d)
    >>> fits = compare_laws(4.74e-4 - d, tau, omega_end=4.74e-4)
    >>> sorted(fits), select_law(fits)
    (['logarithmic', 'power_law_fitted', 'power_law_paper'], 'logarithmic')
    """
    omega_end = check_finite("omega_end", omega_end, positive=True)
    w, y = _check_xy(omega, tau, "omega", 4)
    if not np.all(w < omega_end):
        raise ParameterError(f"every omega must lie below omega_end = {omega_end:g}")
    kw = {"space": space, "n_bootstrap": n_bootstrap, "rng": rng}
    return {
        "power_law_paper": fit_power_law(w, y, omega_plus_paper, **kw),
        "power_law_fitted": fit_power_law(w, y, None, **kw),
        "logarithmic": fit_log_law(omega_end - w, y, omega_end, **kw),
    }


def select_law(fits: Mapping[str, LawFit]) -> str:
    """The law of :data:`LAWS` with the smallest AIC (all fitted to the same points, same residuals).

    Parameters
    ----------
    fits : mapping of str to LawFit
        Fits of the laws to the same points (:func:`compare_laws`).

    Returns
    -------
    str
        The law's name.

    Raises
    ------
    ParameterError
        If the fits do not share their points and residual space.

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> tau = 30 - 5 * np.log(d)
    >>> select_law(compare_laws(4.74e-4 - d, tau, omega_end=4.74e-4))
    'logarithmic'
    """
    cand = {k: f for k, f in fits.items() if k in LAWS}
    if not cand:
        raise ParameterError(f"no fit of {', '.join(LAWS)} given")
    if len({(f.n, f.space) for f in cand.values()}) != 1:
        raise ParameterError("AIC compares fits to the same points in the same residual space only")
    return min(cand, key=lambda k: cand[k].aic)


# =====================================================================================
# The canard: an independent omega_c and the repulsion rate along the repelling branch
# =====================================================================================
def _field(model: DrumModel, omega: float):
    """Slip vector field ``(dv/dt, dtheta/dt)`` and its Jacobian (state order ``v, theta``).

    Both are :mod:`drumflow._equations`' (run by Python): ``f(t, y)`` for
    :func:`scipy.integrate.solve_ivp`, ``jac(v, theta)`` the four entries (arrays allowed).
    """
    p = model.kernel_params()
    drift, jacobian = _eq.generic.slip_drift, _eq.generic.jacobian

    def f(t: float, y: np.ndarray) -> np.ndarray:
        v, th = y[0], y[1]
        return np.array(drift(v, math.sin(th), math.cos(th), omega, p))

    def jac(v, th):
        return jacobian(v, np.sin(th), np.cos(th), p)

    return f, jac


def _fold_gap_event(model: DrumModel, direction: int):
    """The event ``v - v_r(theta) = 0`` (:func:`drumflow._equations.fold_gap`) for ``solve_ivp``."""
    p = model.kernel_params()
    gap = _eq.generic.fold_gap

    def ev(t: float, y: np.ndarray) -> float:
        return float(gap(y[0], math.cos(y[1]), p))

    ev.terminal = True  # type: ignore[attr-defined]
    ev.direction = direction  # type: ignore[attr-defined]
    return ev


def _on_repelling_branch(model: DrumModel, v: float) -> float:
    """``theta`` in ``(theta_r, theta_m)`` with ``sin(theta) = F(theta, v)`` for ``0 < v < v_r``."""

    p = model.kernel_params()

    def g(th: float) -> float:
        return float(_eq.generic.accel(v, math.sin(th), math.cos(th), p))

    return brentq(g, model.theta_r, model.theta_m, xtol=XTOL, rtol=RTOL)


def _solve(*args, **kwargs):
    """:func:`scipy.integrate.solve_ivp`, tolerant of the harmless underflow of its minimum step at ``t = 0``."""
    with np.errstate(under="ignore"):
        return solve_ivp(*args, **kwargs)


def _forward_to_fold(model: DrumModel, omega: float, rtol: float) -> np.ndarray:
    """State at D: the first downward crossing of ``v = v_r(theta)`` from ``(0, theta_m)``."""
    f, _ = _field(model, omega)
    # from v = 0 the orbit first rises through the fold line (ignored: direction -1)
    sol = _solve(
        f,
        (0.0, _default_max_slip(model)),  # the canard takes ~1/rho; an orbit that has not arrived is lost
        [0.0, model.theta_m],
        method="DOP853",
        rtol=rtol,
        atol=rtol * 1e-2,
        events=_fold_gap_event(model, -1),
    )
    if not sol.t_events[0].size:
        raise ParameterError(f"omega = {omega:g}: the slip from theta_m does not cross the fold")
    return sol.y_events[0][0]


def _backward_canard(model: DrumModel, omega: float, v_start: float, rtol: float, dense: bool = False):
    """Integrate back in time from the repelling branch at ``v_start`` to the fold line."""
    f, _ = _field(model, omega)
    th0 = _on_repelling_branch(model, v_start)
    sol = _solve(
        lambda t, y: -f(t, y),
        (0.0, _default_max_slip(model)),  # the canard takes ~1/rho; an orbit that has not arrived is lost
        [v_start, th0],
        method="DOP853",
        rtol=rtol,
        atol=rtol * 1e-2,
        events=_fold_gap_event(model, +1),
        dense_output=dense,
    )
    if not sol.t_events[0].size:
        raise ParameterError(f"omega = {omega:g}: the repelling branch does not reach the fold line backward in time")
    return sol


#: Half-widths, relative to ``omega_r``, of the default brackets of :func:`canard_omega_c`.
CANARD_BRACKET_WIDTHS = (0.002, 0.005, 0.01, 0.02, 0.05)


def _canard_bracket(model: DrumModel, gap) -> tuple[float, float]:
    """The narrowest ``(1 -+ d) omega_r`` (``d`` in :data:`CANARD_BRACKET_WIDTHS`) where ``gap`` changes sign."""
    for d in CANARD_BRACKET_WIDTHS:
        lo, hi = (1.0 - d) * model.omega_r, (1.0 + d) * model.omega_r
        try:
            if gap(lo) * gap(hi) < 0:
                return lo, hi
        except ParameterError:  # one orbit misses the fold line there: wider brackets will too
            break
    raise ParameterError(
        f"no default bracket of omega_r = {model.omega_r:g} (+- {CANARD_BRACKET_WIDTHS[0]:g} .. "
        f"{CANARD_BRACKET_WIDTHS[-1]:g} relative) holds the meeting of the orbit with the canard; give bracket="
    )


def canard_omega_c(
    model: DrumModel | None = None,
    bracket: tuple[float, float] | None = None,
    *,
    rtol: float = 1e-13,
) -> float:
    """``omega_c`` as the parameter at which the avalanche orbit meets the repelling slow manifold.

    The forward orbit from ``(v, theta) = (0, theta_m)`` crosses the fold line
    ``v = v_r(theta)`` downward at ``theta_fwd(omega)``; the repelling branch of the
    slow manifold, integrated *backward* in time from ``v = v_r / 2`` (a direction in
    which it attracts, so the start point does not matter), crosses it at
    ``theta_bwd(omega)``. ``omega_c`` is the root of ``theta_fwd - theta_bwd``
    (Brent's method): for smaller ``omega`` the orbit passes on the side that falls
    to ``v = 0``, for larger on the side that jumps back to flowing. Both integrations
    are stable, so the result does not depend on the amplification of errors that
    limits the bisection on the stick-slip kernel; it uses
    :func:`scipy.integrate.solve_ivp` (DOP853), not the kernel.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's if ``None``).
    bracket : (float, float), optional
        Where ``theta_fwd - theta_bwd`` changes sign. By default the narrowest of
        ``(1 -+ d) omega_r``, ``d = 0.002, 0.005, 0.01, 0.02, 0.05``, where it does: ``omega_c``
        lies close below ``omega_r``, and far from it one of the two orbits no longer reaches
        the fold line (for the paper's parameters, outside about ``(0.99, 1.01) omega_r``).
    rtol : float
        Tolerance of both integrations.

    Returns
    -------
    float
        ``omega_c`` from the canard.

    Raises
    ------
    ParameterError
        For a bad model or ``rtol``, a ``bracket`` that is not two numbers ``lo < hi`` around the root,
        or no default bracket found.

    Examples
    --------
    >>> m = DrumModel()
    >>> c = omega_c(m)
    >>> w = canard_omega_c(m, (c.lo * (1 - 1e-6), c.hi * (1 + 1e-6)), rtol=1e-10)
    >>> abs(w - c.omega_c) / c.omega_c < 1e-8
    True
    """
    model = _check_model(model)
    rtol = _check_rtol(rtol)
    v_start = 0.5 * model.v_r

    def gap(w: float) -> float:
        return float(_forward_to_fold(model, w, rtol)[1] - _backward_canard(model, w, v_start, rtol).y_events[0][0][1])

    if bracket is None:
        lo, hi = _canard_bracket(model, gap)
    else:
        try:
            lo, hi = (
                check_finite(n, x, positive=True) for n, x in zip(("bracket[0]", "bracket[1]"), bracket, strict=True)
            )
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"bracket = {bracket!r} must be two numbers (lo, hi)") from exc
        if not lo < hi:
            raise ParameterError(f"bracket = ({lo:g}, {hi:g}) needs lo < hi")
    g_lo, g_hi = gap(lo), gap(hi)
    if not g_lo * g_hi < 0:
        raise ParameterError(f"bracket ({lo:g}, {hi:g}) does not bracket the meeting of the orbit with the canard")
    return float(brentq(gap, lo, hi, xtol=1e-22, rtol=RTOL, maxiter=200))


@dataclass(frozen=True)
class CanardProfile:
    """The repelling slow manifold (canard) from the fold line on, at one ``omega``.

    Parameters
    ----------
    omega : float
        The drive of the canard.
    time : numpy.ndarray
        Time ``s`` since the fold-line crossing, forward along the canard.
    v, theta : numpy.ndarray
        The canard.
    rate : numpy.ndarray
        Normal repulsion rate ``lambda_n = tr J - f.J f / |f|^2``.
    log_growth : numpy.ndarray
        ``Lambda(s) = int_0^s lambda_n`` = ``int tr J - ln(|f(s)| / |f(0)|)``.

    Examples
    --------
    >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
    >>> round(prof.duration, 1)
    919.1
    """

    omega: float
    time: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    theta: np.ndarray = field(repr=False)
    rate: np.ndarray = field(repr=False)
    log_growth: np.ndarray = field(repr=False)

    @property
    def duration(self) -> float:
        """Time along the canard from the fold line to its end point.

        Examples
        --------
        >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
        >>> round(prof.duration, 1)
        919.1
        """
        return float(self.time[-1])

    def exit_time(self, log_growth: Any) -> np.ndarray:
        """``Lambda^-1``: the time at which the growth reaches ``log_growth`` (on its rising part).

        Parameters
        ----------
        log_growth : float or array_like of float
            The logarithm of the growth of a perturbation, ``ln(1 / delta) + C``.

        Returns
        -------
        numpy.ndarray
            The exit times ``Lambda^-1(log_growth)``.

        Examples
        --------
        >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
        >>> bool(prof.exit_time([5.0])[0] < prof.exit_time([10.0])[0])
        True
        """
        i0 = int(np.argmin(self.log_growth))
        return np.interp(np.asarray(log_growth, dtype=float), self.log_growth[i0:], self.time[i0:])

    def rate_at(self, s: Any) -> np.ndarray:
        """``lambda_n`` at time ``s``.

        Parameters
        ----------
        s : float or array_like of float
            Times along the canard (0 at the fold line).

        Returns
        -------
        numpy.ndarray
            ``lambda_n(s)``.

        Examples
        --------
        >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
        >>> bool(prof.rate_at([10.0])[0] > 0)
        True
        """
        return np.interp(np.asarray(s, dtype=float), self.time, self.rate)


def canard_profile(
    model: DrumModel | None,
    omega: float,
    *,
    v_end: float | None = None,
    n: int = 8001,
    rtol: float = 1e-12,
) -> CanardProfile:
    """The canard and its normal repulsion rate, from the fold line down to ``v = v_end``.

    Integrated backward in time from the repelling branch at ``v_end`` (default
    ``v_r / 20``) to the fold line, then read forward.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's if ``None``).
    omega : float
        Use ``omega_c`` (:func:`canard_omega_c`).
    v_end : float, optional
        End of the canard, ``0 < v_end < v_r``.
    n : int
        Points of the profile.
    rtol : float
        Tolerance of the integration.

    Returns
    -------
    CanardProfile
        The canard's path, ``lambda_n`` along it and the growth ``Lambda``.

    Raises
    ------
    ParameterError
        For a bad model, ``omega`` or ``rtol``, ``v_end`` not in ``(0, v_r)``, or ``n < 101``.

    Examples
    --------
    >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
    >>> prof.duration > 0
    True
    """
    model = _check_model(model)
    omega = check_finite("omega", omega, positive=True)
    rtol = _check_rtol(rtol)
    v_end = model.v_r / 20.0 if v_end is None else check_finite("v_end", v_end, positive=True)
    if not v_end < model.v_r:
        raise ParameterError(f"v_end = {v_end:g} must lie below v_r = {model.v_r:g}")
    n = check_count("n", n, 101)
    sol = _backward_canard(model, omega, v_end, rtol, dense=True)
    total = float(sol.t_events[0][0])
    s = np.linspace(0.0, total, int(n))
    y = sol.sol(total - s)
    v, th = y[0], y[1]
    f, jac = _field(model, omega)
    fv = np.array([f(0.0, y[:, i]) for i in range(s.size)]).T
    jvv, jvt, jtv, jtt = jac(v, th)
    trace = jvv + jtt
    fJf = fv[0] * (jvv * fv[0] + jvt * fv[1]) + fv[1] * (jtv * fv[0] + jtt * fv[1])
    norm2 = fv[0] ** 2 + fv[1] ** 2
    rate = trace - fJf / norm2
    # Lambda = int tr J - ln |f| (exact identity for the normal component in the plane)
    int_tr = np.concatenate([[0.0], np.cumsum(0.5 * (trace[1:] + trace[:-1]) * np.diff(s))])
    log_growth = int_tr - 0.5 * np.log(norm2 / norm2[0])
    return CanardProfile(omega=omega, time=s, v=v, theta=th, rate=rate, log_growth=log_growth)


def fit_canard_law(profile: CanardProfile, distance: Any, tau: Any, *, space: Space = "log") -> LawFit:
    """Fit ``tau_D = Lambda^-1(ln(1/delta) + C) + T0``: the canard's shape, two constants.

    ``Lambda`` comes from :func:`canard_profile`, so only the offset ``C`` (how far
    from the canard a distance ``delta`` puts the orbit, and how far the exit is) and
    ``T0`` (the fall from the exit to ``v = 0``) are fitted, as many constants as
    the logarithmic law has.

    Parameters
    ----------
    profile : CanardProfile
        The canard at ``omega_c`` (:func:`canard_profile`).
    distance : array_like of float
        ``delta = omega_c - omega > 0``.
    tau : array_like of float
        ``tau_D`` at those distances.
    space : {"log", "linear"}
        Residuals of ``ln tau`` or of ``tau``.

    Returns
    -------
    LawFit
        ``law = "canard"``, parameters ``C, T0``.

    Raises
    ------
    ParameterError
        For a bad ``space``, fewer than 3 points, a distance ``<= 0``, or distances beyond the profile's growth.

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> tau = 30 - 5 * np.log(d)
    >>> prof = canard_profile(DrumModel(), omega_c(DrumModel()).omega_c, n=201)
    >>> fit = fit_canard_law(prof, d, tau)
    >>> fit.law, fit.names
    ('canard', ('C', 'T0'))
    """
    _check_space(space)
    d, y = _check_xy(distance, tau, "distance", 3)
    if np.any(d <= 0):
        raise ParameterError("distance must be > 0")
    L = np.log(1.0 / d)
    i0 = int(np.argmin(profile.log_growth))
    g_lo, g_hi = float(profile.log_growth[i0]), float(profile.log_growth[-1])

    def res(q: np.ndarray) -> np.ndarray:
        m = profile.exit_time(L + q[0]) + q[1]
        if space == "linear":
            return m - y
        return np.where(m > 0, np.log(np.where(m > 0, m, 1.0)) - np.log(y), 1e3)

    best = None
    for c0 in np.linspace(g_lo - L.min(), g_hi - L.max(), 9):
        try:
            sol = least_squares(res, np.array([c0, 0.0]), bounds=([g_lo - L.min(), -np.inf], [g_hi - L.max(), np.inf]))
        except ValueError:
            continue
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None:
        raise ParameterError("the distances span more growth than the canard profile holds: lower v_end")
    x, cov, rss = _lsq(res, best.x, bounds=([g_lo - L.min(), -np.inf], [g_hi - L.max(), np.inf]))
    se = np.sqrt(np.abs(np.diag(cov)))
    return LawFit(
        law="canard",
        names=("C", "T0"),
        values=(float(x[0]), float(x[1])),
        stderr=(float(se[0]), float(se[1])),
        bootstrap_stderr=(math.nan, math.nan),
        omega_end=profile.omega,
        rss=rss,
        n=d.size,
        k=2,
        aic=_aic(rss, d.size, 2),
        space=space,
        residuals=res(x),
    )


def _steady_eigenvalues(model: DrumModel, omega: float) -> tuple[float, float, float, float]:
    """``(theta*, v*, Re lambda, |Im lambda|)`` of the steady state nearest the fold (Eq. 5)."""

    p = model.kernel_params()

    def g(th: float) -> float:
        return float(_eq.generic.accel(omega / (model.rho * math.tan(th)), math.sin(th), math.cos(th), p))

    grid = np.linspace(max(1e-3, model.theta_r - 0.2), model.theta_m, 4001)
    with np.errstate(under="ignore"):  # the exponential law underflows to 0 at large v: harmless
        roots = roots_on_grid(g, grid, maxiter=100)
    if not roots:
        return (math.nan,) * 4
    th = min(roots, key=lambda t: abs(omega / (model.rho * math.tan(t)) - float(model.v_r_of(t))))
    v = omega / (model.rho * math.tan(th))
    _, jac = _field(model, omega)
    jvv, jvt, jtv, jtt = jac(v, th)
    lam = np.linalg.eigvals(np.array([[jvv, jvt], [jtv, jtt]]))
    return float(th), float(v), float(lam.real.max()), float(abs(lam.imag).max())


# =====================================================================================
# Everything for Fig. 4(a)
# =====================================================================================
@dataclass(frozen=True)
class SlowdownResult:
    """Critical slowing down of ``tau_D`` and the end of the intermittent regime.

    Parameters
    ----------
    model : DrumModel
        The parameters.
    critical : CriticalOmega
        Bisection bracket of ``omega_c`` at ``rtol``.
    omega_c_fine : float
        The same bisection at ``rtol / 10`` (midpoint): its distance from
        ``critical.omega_c`` is the solver's share of the uncertainty.
    omega_c_canard : float
        :func:`canard_omega_c`, independent of the kernel.
    omega_plus_paper : float
        The fixed ``omega_+`` of the paper's law.
    omega, tau_D, tau_C_window : numpy.ndarray
        The paper's window and the phases there.
    distance, tau_D_near, tau_C_near, tau_B_near, theta_A_near : numpy.ndarray
        Near-end data at ``omega = omega_c - distance``.
    window_fits : dict
        ``power_law_paper`` (the paper's fit), ``power_law_fitted`` and
        ``logarithmic`` on the window.
    near_fits : dict
        The three laws on the near-end points with ``distance / omega_c <= select_max_distance``.
    near_fits_linear : dict
        The same with residuals in ``tau`` instead of ``ln tau``.
    best_law, best_law_linear : str
        Smallest AIC in ``near_fits`` / ``near_fits_linear``.
    best_by_cutoff : dict
        ``cutoff -> (best law, {law: AIC})`` for the near-end points below each cut-off.
    select_max_distance : float
        Largest ``distance / omega_c`` of the ranked near-end points.
    canard : CanardProfile
        At ``omega_c_canard``.
    canard_fit : LawFit
        :func:`fit_canard_law` on the selected near-end points.
    local_log_coefficient : numpy.ndarray
        ``-d tau_D / d ln(distance)`` at each near-end point (finite differences).
    canard_log_coefficient : numpy.ndarray
        ``1 / lambda_n`` at the predicted exit of each near-end point.
    steady : tuple
        ``(theta*, v*, Re lambda, |Im lambda|)`` of the steady state at ``omega_c``.
    elapsed_s : float
        Wall time of :func:`analyse_slowdown`.
    quick : bool
        Whether ``analyse_slowdown(quick=True)`` made it.

    Examples
    --------
    >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
    >>> res.best_law  # doctest: +SKIP
    'logarithmic'

    (Skipped: the analysis runs hundreds of bisections and fits, about a minute; the
    pieces run in the examples of :func:`omega_c` and :func:`compare_laws`.)
    """

    model: DrumModel
    critical: CriticalOmega
    omega_c_fine: float
    omega_c_canard: float
    omega_plus_paper: float
    omega: np.ndarray = field(repr=False)
    tau_D: np.ndarray = field(repr=False)
    tau_C_window: np.ndarray = field(repr=False)
    distance: np.ndarray = field(repr=False)
    tau_D_near: np.ndarray = field(repr=False)
    tau_C_near: np.ndarray = field(repr=False)
    tau_B_near: np.ndarray = field(repr=False)
    theta_A_near: np.ndarray = field(repr=False)
    window_fits: dict = field(repr=False)
    near_fits: dict = field(repr=False)
    near_fits_linear: dict = field(repr=False)
    best_law: str = ""
    best_law_linear: str = ""
    best_by_cutoff: dict = field(default_factory=dict, repr=False)
    select_max_distance: float = SELECT_MAX_DISTANCE
    canard: CanardProfile | None = field(default=None, repr=False)
    canard_fit: LawFit | None = field(default=None, repr=False)
    local_log_coefficient: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    canard_log_coefficient: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    steady: tuple = (math.nan,) * 4
    quick: bool = False
    elapsed_s: float = math.nan

    @property
    def omega_c(self) -> float:
        """Midpoint of the bisection bracket.

        Examples
        --------
        >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
        >>> res.omega_c  # doctest: +SKIP

        (Skipped: ``res`` takes about a minute; see :func:`analyse_slowdown`.)
        """
        return self.critical.omega_c

    @property
    def selected(self) -> np.ndarray:
        """Mask of the near-end points the laws are ranked on.

        Examples
        --------
        >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
        >>> res.distance[res.selected].max() <= 1e-4 * res.omega_c  # doctest: +SKIP

        (Skipped: ``res`` takes about a minute; see :func:`analyse_slowdown`.)
        """
        return self.distance <= self.select_max_distance * self.omega_c

    def tau_C_limit(self) -> dict:
        """``tau_C`` near ``omega_c``: its value at the nearest point and its spread over the last decades.

        Returns
        -------
        dict
            ``nearest``, ``min_below_1e-6``, ``max_below_1e-6`` and the values on the window.

        Examples
        --------
        >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
        >>> res.tau_C_limit()["nearest"]  # doctest: +SKIP

        (Skipped: ``res`` takes about a minute; see :func:`analyse_slowdown`.)
        """
        sel = self.distance <= 1e-6 * self.omega_c
        x = self.tau_C_near[sel]
        return {
            "nearest": float(self.tau_C_near[np.argmin(self.distance)]),
            "min_below_1e-6": float(x.min()) if x.size else math.nan,
            "max_below_1e-6": float(x.max()) if x.size else math.nan,
            "window_first": float(self.tau_C_window[0]),
        }

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the ``slowdown`` report contract).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
        >>> res.to_dict()["best_law"]  # doctest: +SKIP

        (Skipped: ``res`` takes about a minute; see :func:`analyse_slowdown`.)
        """
        pp = self.window_fits["power_law_paper"]
        pf = self.near_fits["power_law_fitted"]
        lg = self.near_fits["logarithmic"]
        wf = self.window_fits["power_law_fitted"]
        cr = self.critical
        sel = self.selected
        out = {
            "omega_c": self.omega_c,
            "omega_c_bracket": [cr.lo, cr.hi],
            "omega_c_rel_width": cr.rel_width,
            "omega_c_rtol": cr.rtol,
            "omega_c_fine_rtol": cr.check_rtol,
            "omega_c_uncertainty": cr.uncertainty,
            "omega_c_fine": self.omega_c_fine,
            "omega_c_canard": self.omega_c_canard,
            "omega_c_rel_diff_fine": (self.omega_c_fine - self.omega_c) / self.omega_c,
            "omega_c_rel_diff_canard": (self.omega_c_canard - self.omega_c) / self.omega_c,
            "omega_r": self.model.omega_r,
            "omega_m": self.model.omega_m,
            "omega_r_stops": cr.omega_r_stops,
            "omega_m_stops": cr.omega_m_stops,
            "max_slip": cr.max_slip,
            "confirm_max_slip": cr.confirm_max_slip,
            "longest_stopping_slip": cr.at_lo.slip_duration,
            "tau_D_at_bracket_lo": cr.at_lo.tau_D,
            "omega_plus_paper": self.omega_plus_paper,
            "p_paper": paper.P,
            "p_paper_omega_plus": pp.param("p"),
            "p_paper_omega_plus_stderr": pp.err("p"),
            "p_paper_omega_plus_bootstrap_stderr": pp.bootstrap_stderr[1],
            "A_paper_omega_plus": pp.param("A"),
            # the two fits of the power law with a free end have distinct names:
            # "near_end_*" (near omega_c, ranked by AIC) and "window_*" (on the paper's window)
            "near_end_p": pf.param("p"),
            "near_end_p_stderr": pf.err("p"),
            "near_end_omega_end": pf.param("omega_plus"),
            "near_end_omega_end_stderr": pf.err("omega_plus"),
            "near_end_omega_end_minus_omega_c": pf.param("omega_plus") - self.omega_c,
            "fit_names": dict(FIT_NAMES),
            "aic_n": int(sel.sum()),
            "aic_k": {k: f.k for k, f in self.near_fits.items()},
            "aic_canard_k": self.canard_fit.k if self.canard_fit is not None else None,
            # deprecated aliases of near_end_* (read by `drumflow slowdown` until it uses the new keys)
            "p_fitted": pf.param("p"),
            "p_fitted_stderr": pf.err("p"),
            "omega_plus_fitted": pf.param("omega_plus"),
            "omega_plus_fitted_stderr": pf.err("omega_plus"),
            "omega_plus_fitted_minus_omega_c": pf.param("omega_plus") - self.omega_c,
            "p_fitted_data": "near-end points with distance/omega_c <= select_max_distance",
            "window_p_fitted": wf.param("p"),
            "window_p_fitted_stderr": wf.err("p"),
            "window_omega_plus_fitted": wf.param("omega_plus"),
            "window_omega_plus_fitted_stderr": wf.err("omega_plus"),
            "log_coefficient": lg.param("a"),
            "log_coefficient_stderr": lg.err("a"),
            "log_coefficient_bootstrap_stderr": lg.bootstrap_stderr[0],
            "log_intercept": lg.param("b"),
            "log_intercept_stderr": lg.err("b"),
            "best_law": self.best_law,
            "best_law_linear": self.best_law_linear,
            "select_max_distance": self.select_max_distance,
            "n_selected": int(sel.sum()),
            "aic": {k: f.aic for k, f in self.near_fits.items()},
            "aic_linear": {k: f.aic for k, f in self.near_fits_linear.items()},
            "aic_power_law_paper": self.near_fits["power_law_paper"].aic,
            "aic_power_law_fitted": pf.aic,
            "aic_logarithmic": lg.aic,
            "aic_canard": self.canard_fit.aic if self.canard_fit is not None else None,
            "rss": {k: f.rss for k, f in self.near_fits.items()},
            "rss_canard": self.canard_fit.rss if self.canard_fit is not None else None,
            "best_by_cutoff": {f"{c:g}": {"best": b, "aic": a} for c, (b, a) in self.best_by_cutoff.items()},
            "window_fits": {k: f.to_dict() for k, f in self.window_fits.items()},
            "near_fits": {k: f.to_dict() for k, f in self.near_fits.items()},
            "near_fits_linear": {k: f.to_dict() for k, f in self.near_fits_linear.items()},
            "canard_fit": self.canard_fit.to_dict() if self.canard_fit is not None else None,
            "canard_duration": self.canard.duration if self.canard is not None else None,
            "canard_total_log_growth": float(self.canard.log_growth[-1]) if self.canard is not None else None,
            "canard_max_rate": float(self.canard.rate.max()) if self.canard is not None else None,
            "steady_theta": self.steady[0],
            "steady_v": self.steady[1],
            "steady_eigenvalue_real": self.steady[2],
            "steady_eigenvalue_imag": self.steady[3],
            "tau_C_near_end": self.tau_C_limit(),
            "omega": self.omega,
            "tau_D": self.tau_D,
            "tau_C": self.tau_C_window,
            "distance": self.distance,
            "tau_D_near": self.tau_D_near,
            "tau_C_near": self.tau_C_near,
            "tau_B_near": self.tau_B_near,
            "theta_A_near": self.theta_A_near,
            "local_log_coefficient": self.local_log_coefficient,
            "canard_log_coefficient": self.canard_log_coefficient,
            "model": self.model.params(),
            "quick": self.quick,
            "elapsed_s": self.elapsed_s,
        }
        return _json(out)


def _phases(model: DrumModel, omegas: np.ndarray, rtol: float, max_slip: float) -> np.ndarray:
    """``(tau_B, tau_C, tau_D, theta_A)`` per ``omega``; ``NaN`` where the avalanche does not stop."""
    out = np.full((omegas.size, 4), np.nan)
    for i, w in enumerate(omegas):
        a = avalanche_from_stick(model, float(w), rtol=rtol, max_slip=max_slip)
        if a is not None:
            out[i] = (a.tau_B, a.tau_C, a.tau_D, a.theta_A)
    return out


def analyse_slowdown(
    model: DrumModel | None = None,
    quick: bool = False,
    *,
    rtol: float = SLOWDOWN_RTOL,
    seed: int | np.random.SeedSequence = 0,
    window: Sequence[float] | None = None,
    omega_plus_paper: float | None = None,
    select_max_distance: float = SELECT_MAX_DISTANCE,
) -> SlowdownResult:
    """Fig. 4(a): ``tau_D`` towards the end of the intermittent regime, the laws, the exact end.

    Steps: :func:`omega_c` (at ``rtol`` and ``rtol / 10``) and
    :func:`canard_omega_c`; ``tau_D`` on the paper's window and on log-spaced
    distances ``1e-12 .. 1e-1`` times ``omega_c`` below it (8 per decade, 2 when
    ``quick``); the three laws on the window and on the near-end points
    (``distance <= select_max_distance * omega_c``), ranked by AIC with residuals
    in ``ln tau`` (and, as a check, in ``tau``, and at other cut-offs); the canard
    law and the local log-coefficient ``1 / lambda_n`` as the independent rate.

    Parameters
    ----------
    model : DrumModel or None
        The paper's parameters if ``None``.
    quick : bool
        Fewer near-end points (2 per decade instead of 8) and bootstrap resamples (100 instead of 400).
    rtol : float
        Solver tolerance of every run.
    seed : int or SeedSequence
        Seed of the bootstrap.
    window : (float, float), optional
        Range of the 20 evenly spaced ``omega`` of the paper's fit. Default
        :data:`drumflow.paper.WINDOW` for the paper's parameters; for others the same
        fractions of ``omega_c`` as the paper's window is of its ``omega_+``.
    omega_plus_paper : float, optional
        Fixed ``omega_+`` of the paper's law. Default :data:`drumflow.paper.OMEGA_PLUS` for
        the paper's parameters; for others ``omega_c OMEGA_PLUS / PAPER_MODEL_OMEGA_C``,
        the paper's offset relative to the end of its parameters (the paper gives no value).
    select_max_distance : float
        Near-end points with ``distance / omega_c`` up to this are ranked.

    Returns
    -------
    SlowdownResult
        Everything above; :meth:`SlowdownResult.to_dict` is the JSON contract.

    Raises
    ------
    ParameterError
        For a bad model, ``rtol``, ``seed``, ``window`` (not ``lo < hi`` below ``omega_c``),
        ``omega_plus_paper`` or ``select_max_distance`` outside ``[1e-11, 1e-1]``.

    Examples
    --------
    >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
    >>> res.critical.omega_c  # doctest: +SKIP
    0.00047412265964905...

    (Skipped: about a minute; see :class:`SlowdownResult`.)
    """
    t_start = time.perf_counter()
    model = _check_model(model)
    rtol = _check_rtol(rtol)
    select_max_distance = check_finite("select_max_distance", select_max_distance, positive=True)
    if not NEAR_RANGE[0] * 10 <= select_max_distance <= NEAR_RANGE[1]:
        raise ParameterError(f"select_max_distance = {select_max_distance:g} must lie in [1e-11, 1e-1]")
    if isinstance(seed, np.random.SeedSequence):
        ss = seed
    elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0:
        ss = np.random.SeedSequence(int(seed))
    else:
        raise ParameterError(f"seed = {seed!r} must be a non-negative integer or a SeedSequence")
    rng = np.random.Generator(np.random.PCG64(ss))
    if window is not None:
        try:
            w_lo, w_hi = (
                check_finite(n, x, positive=True) for n, x in zip(("window[0]", "window[1]"), window, strict=True)
            )
        except (TypeError, ValueError):
            raise ParameterError(f"window = {window!r} must be two numbers (lo, hi)") from None
        if not w_lo < w_hi:
            raise ParameterError(f"window = ({w_lo:g}, {w_hi:g}) needs lo < hi")
    if omega_plus_paper is not None:
        omega_plus_paper = check_finite("omega_plus_paper", omega_plus_paper, positive=True)
    n_boot = 100 if quick else 400
    per_decade = 2 if quick else 8

    crit = omega_c(model, rtol=rtol)
    wc = crit.omega_c
    wc_canard = canard_omega_c(model, (crit.lo * (1.0 - 1e-6), crit.hi * (1.0 + 1e-6)))

    paper_model = model == DrumModel()
    if omega_plus_paper is None:
        # the paper's offset of omega_+ above the end, for its parameters, measured here
        omega_plus_paper = paper.OMEGA_PLUS if paper_model else wc * (paper.OMEGA_PLUS / PAPER_MODEL_OMEGA_C)
    omega_plus_paper = check_finite("omega_plus_paper", omega_plus_paper, positive=True)
    if window is None:
        w_lo, w_hi = paper.WINDOW if paper_model else (wc * x / paper.OMEGA_PLUS for x in paper.WINDOW)
    if not w_hi < min(wc, omega_plus_paper):
        raise ParameterError(
            f"window upper end {w_hi:g} must lie below omega_c = {wc:.6g} and omega_plus_paper = {omega_plus_paper:g}"
        )

    omegas = np.linspace(w_lo, w_hi, paper.WINDOW_POINTS)
    win = _phases(model, omegas, rtol, crit.max_slip)
    n_dec = round(math.log10(NEAR_RANGE[1] / NEAR_RANGE[0]))
    rel = np.logspace(math.log10(NEAR_RANGE[0]), math.log10(NEAR_RANGE[1]), n_dec * per_decade + 1)
    w_near = wc - rel * wc
    dist = wc - w_near  # exact: the distance of the omega actually simulated
    rel = dist / wc
    near = _phases(model, w_near, rtol, crit.max_slip)

    ok_w = np.isfinite(win[:, 2])
    window_fits = compare_laws(omegas[ok_w], win[ok_w, 2], wc, omega_plus_paper, n_bootstrap=n_boot, rng=rng)
    ok = np.isfinite(near[:, 2])
    sel = ok & (rel <= select_max_distance)
    w_sel, t_sel = w_near[sel], near[sel, 2]
    near_fits = compare_laws(w_sel, t_sel, wc, omega_plus_paper, n_bootstrap=n_boot, rng=rng)
    near_lin = compare_laws(w_sel, t_sel, wc, omega_plus_paper, space="linear")
    best = select_law(near_fits)
    best_lin = select_law(near_lin)
    by_cut = {}
    for c in CUTOFFS:
        m = ok & (rel <= c)
        if m.sum() >= 6:
            fits = compare_laws(w_near[m], near[m, 2], wc, omega_plus_paper)
            by_cut[c] = (select_law(fits), {k: f.aic for k, f in fits.items()})

    prof = canard_profile(model, wc_canard)
    cfit = fit_canard_law(prof, rel[sel], t_sel)
    # local coefficient of the log law, measured (finite differences) and from the canard
    local = np.full(rel.size, np.nan)
    if ok.sum() >= 3:
        local[ok] = -np.gradient(near[ok, 2], np.log(rel[ok]))
    s_exit = prof.exit_time(np.log(1.0 / rel) + cfit.param("C"))
    with np.errstate(divide="ignore"):
        canard_a = np.where(prof.rate_at(s_exit) > 0, 1.0 / prof.rate_at(s_exit), np.nan)

    return SlowdownResult(
        model=model,
        critical=crit,
        omega_c_fine=crit.check_omega_c,
        omega_c_canard=wc_canard,
        omega_plus_paper=omega_plus_paper,
        omega=omegas,
        tau_D=win[:, 2],
        tau_C_window=win[:, 1],
        distance=dist,
        tau_D_near=near[:, 2],
        tau_C_near=near[:, 1],
        tau_B_near=near[:, 0],
        theta_A_near=near[:, 3],
        window_fits=window_fits,
        near_fits=near_fits,
        near_fits_linear=near_lin,
        best_law=best,
        best_law_linear=best_lin,
        best_by_cutoff=by_cut,
        select_max_distance=select_max_distance,
        canard=prof,
        canard_fit=cfit,
        local_log_coefficient=local,
        canard_log_coefficient=canard_a,
        steady=_steady_eigenvalues(model, wc),
        quick=quick,
        elapsed_s=time.perf_counter() - t_start,
    )
