"""The end of the intermittent regime: the bisection :func:`omega_c` and its :class:`CriticalOmega`.

The avalanche from stick at ``theta_m``
(:func:`~drumflow.analysis.slowdown.avalanche_from_stick`) stops below a sharp ``omega_c`` and
flows on above it. :func:`omega_c` brackets it to round-off, repeats the bisection with a tighter
solver for its uncertainty, and caches the result per argument set (the model is frozen, the runs
are deterministic and the result is immutable).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

from ...io import to_jsonable as _json
from ...limits import default_max_slip
from ...model import DrumModel, ParameterError, check_finite
from ...numerics.roots import bisect_predicate
from .._checks import check_model as _check_model
from ._common import SLOWDOWN_RTOL, _check_rtol
from .cycle import StickAvalanche, avalanche_from_stick

#: ``omega_c`` of the paper's parameters as :func:`omega_c` measures it (rounded; the
#: tests check it): maps the paper's ``omega_+`` to other parameters by its offset.
PAPER_MODEL_OMEGA_C = 4.7412265965e-4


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

    ``max_slip`` (default :func:`drumflow.limits.default_max_slip`, ``max(2e4, 20 / rho)``)
    is justified twice: stopping slips near the end last about ``1e3`` at most (reported
    in ``at_lo``), and the run at ``hi`` is repeated with ``10 max_slip`` and must still
    not stop.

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
    max_slip = default_max_slip(model) if max_slip is None else check_finite("max_slip", max_slip, positive=True)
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
