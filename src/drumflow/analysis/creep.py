"""The slow-drive end of stick-slip: below ``omega_creep`` the pile creeps in micro-slips.

At onset the paper's friction has no jump (``tan theta_m = alpha`` is both the static and
the ``v -> 0`` dynamic friction) and weakens only as ``v^2``. Near ``(v, theta) = (0, theta_m)``
the model is the normal form

    dv/dt = a x + b v^2,   dx/dt = omega - rho alpha v,   x = theta - theta_m,
    a = sqrt(1 + alpha^2),  b = alpha alpha1 - beta,

the same for both friction laws (they agree to first order in ``v^2``). Scaling
``v = v0 V``, ``x = (rho alpha / b) X``, ``t = T / (b v0)`` with ``v0 = sqrt(a rho alpha) / b``
leaves one parameter, ``Omega = omega b / ((rho alpha)^{3/2} sqrt(a))``:

    dV/dT = X + V^2,   dX/dT = Omega - V,   from (V, X) = (0, 0).

For ``Omega`` above a threshold ``Omega*`` the slip runs away (an avalanche); below it ``V``
returns to 0 at ``X < 0``, the surface sticks, reloads to ``theta_m`` and repeats the same
micro-slip forever. So ``omega_creep ~ Omega* (rho alpha)^{3/2} sqrt(a) / b``.
:func:`normal_form_threshold` computes ``Omega*`` (scipy, on the normal form), and
:func:`omega_creep` brackets the end on the model's own kernel. ``docs/theory/creep.md`` derives
it and gives the numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..model import DrumModel, ParameterError, check_finite
from ._checks import check_model

__all__ = ["CreepBracket", "normal_form_threshold", "creep_scale", "omega_creep_estimate", "omega_creep"]

#: The normal form's runaway level: ``V`` this large is an avalanche (it blows up in finite time).
_RUNAWAY_V = 1e3


def _normal_form_runs_away(big_omega: float, rtol: float) -> bool:
    """Whether the normal form's slip from ``(V, X) = (0, 0)`` at ``Omega`` runs away."""
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        return [y[1] + y[0] * y[0], big_omega - y[0]]

    def back_to_rest(t, y):  # V returns to 0: the surface sticks
        return y[0]

    back_to_rest.terminal, back_to_rest.direction = True, -1

    def runaway(t, y):
        return y[0] - _RUNAWAY_V

    runaway.terminal = True
    with np.errstate(under="ignore"):
        sol = solve_ivp(
            rhs, (0.0, 1e5), [0.0, 0.0], method="DOP853", rtol=rtol, atol=rtol * 1e-3,
            events=[back_to_rest, runaway], first_step=1e-8,
        )  # fmt: skip
    if sol.t_events[1].size:
        return True
    if sol.t_events[0].size:
        return False
    raise ParameterError(f"Omega = {big_omega:g}: the normal form's slip neither ran away nor stopped")


@lru_cache(maxsize=4)
def normal_form_threshold(rtol: float = 1e-13) -> float:
    """``Omega*``: the runaway threshold of the creep normal form ``V' = X + V^2, X' = Omega - V``.

    Bisection on ``Omega`` of the outcome of the slip from ``(V, X) = (0, 0)`` (runaway to
    ``V = 1e3``, or return to ``V = 0``), integrated with :func:`scipy.integrate.solve_ivp`
    (DOP853). A universal number: no parameter of the model enters.

    Parameters
    ----------
    rtol : float
        Tolerance of the integration; the bisection stops at a relative width of ``10 rtol``.

    Returns
    -------
    float
        ``Omega*``.

    Examples
    --------
    >>> round(normal_form_threshold(), 6)
    0.220529
    """
    rtol = check_finite("rtol", rtol, positive=True)
    lo, hi = 0.01, 10.0
    if _normal_form_runs_away(lo, rtol) or not _normal_form_runs_away(hi, rtol):
        raise ParameterError(f"the normal form's threshold is not in ({lo:g}, {hi:g})")
    while hi - lo > 10.0 * rtol * hi:
        mid = 0.5 * (lo + hi)
        if _normal_form_runs_away(mid, rtol):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def _onset_coefficients(m: DrumModel) -> tuple[float, float]:
    """``(a, b)`` of the onset normal form: ``a = sqrt(1 + alpha^2)``, ``b = alpha alpha1 - beta``."""
    return math.sqrt(1.0 + m.alpha**2), m.alpha * m.alpha1 - m.beta


def creep_scale(model: DrumModel | None = None) -> float:
    """The scale of ``omega_creep``: ``(rho alpha)^{3/2} sqrt(a) / b`` (:func:`omega_creep_estimate` over ``Omega*``).

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's if ``None``).

    Returns
    -------
    float
        The scale; ``omega_creep`` is about 0.22 times it.

    Examples
    --------
    >>> f"{creep_scale():.4e}"
    '2.5071e-05'
    """
    m = check_model(model)
    a, b = _onset_coefficients(m)
    return (m.rho * m.alpha) ** 1.5 * math.sqrt(a) / b


def omega_creep_estimate(model: DrumModel | None = None, rtol: float = 1e-13) -> float:
    """``omega_creep`` to leading order in ``rho``: ``Omega* (rho alpha)^{3/2} sqrt(a) / b``.

    ``a = sqrt(1 + alpha^2)`` is ``d(sin theta - alpha cos theta)/d theta`` at ``theta_m`` and
    ``b = alpha alpha1 - beta = beta (c - 1)`` the ``v^2`` weakening at onset (both laws), positive
    since a :class:`DrumModel` has ``c > 1``; see the module's text.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's if ``None``).
    rtol : float
        Tolerance of ``Omega*`` (:func:`normal_form_threshold`).

    Returns
    -------
    float
        The estimate of ``omega_creep``.

    Examples
    --------
    >>> f"{omega_creep_estimate():.4e}"
    '5.5288e-06'
    """
    m = check_model(model)
    a, b = _onset_coefficients(m)
    # the product in this order, as it always was (creep_scale groups it otherwise: other last bits)
    return normal_form_threshold(rtol) * (m.rho * m.alpha) ** 1.5 * math.sqrt(a) / b


@dataclass(frozen=True)
class CreepBracket:
    """Bracket of ``omega_creep``, the smallest constant drive at which the slip from stick avalanches.

    Parameters
    ----------
    lo, hi : float
        The noise-free slip from ``(0, theta_m)`` is a micro-slip at ``lo`` (the pile creeps) and
        an avalanche at ``hi``.
    estimate : float
        :func:`omega_creep_estimate`, the normal form's leading order.
    n_runs : int
        Runs of the kernel.

    Examples
    --------
    >>> e = omega_creep(DrumModel(), rel_tol=1e-3)
    >>> e.lo < e.omega_creep < e.hi, abs(e.omega_creep / e.estimate - 1) < 0.01
    (True, True)
    """

    lo: float
    hi: float
    estimate: float
    n_runs: int

    @property
    def omega_creep(self) -> float:
        """Midpoint of the bracket.

        Examples
        --------
        >>> e = CreepBracket(1.0, 3.0, 2.1, 5)
        >>> e.omega_creep
        2.0
        """
        return 0.5 * (self.lo + self.hi)

    def to_dict(self) -> dict[str, float]:
        """``omega_creep``, its uncertainty (half the bracket) and the estimate, as ``results.json`` keeps them.

        Returns
        -------
        dict
            ``omega_creep``, ``omega_creep_uncertainty``, ``omega_creep_estimate``.

        Examples
        --------
        >>> CreepBracket(1.0, 3.0, 2.1, 5).to_dict()
        {'omega_creep': 2.0, 'omega_creep_uncertainty': 1.0, 'omega_creep_estimate': 2.1}
        """
        return {
            "omega_creep": self.omega_creep,
            "omega_creep_uncertainty": 0.5 * (self.hi - self.lo),
            "omega_creep_estimate": self.estimate,
        }


def _avalanches(model: DrumModel, omega: float, rtol: float) -> bool:
    """Whether the noise-free slip from ``(v, theta) = (0, theta_m)`` at ``omega`` is an avalanche.

    A micro-slip sticks and reloads to ``theta_m`` at rest, the same state: it repeats, so the
    first slip decides. The run is long enough for one avalanche to end (``~ 1/rho``) and for
    a dozen micro-slips.
    """
    from ..simulation import simulate

    a, _ = _onset_coefficients(model)
    # 1/sqrt(a rho alpha) = 1/(b v0) is the normal form's time unit
    t_max = 10.0 / model.rho + 100.0 / math.sqrt(a * model.rho * model.alpha)
    run = simulate(model, omega=omega, avalanches=1, theta0=model.theta_m, t_max=t_max, rtol=rtol, atol=rtol * 1e-2)
    return run.n_avalanches > 0 or run.regime == "continuous"


def omega_creep(
    model: DrumModel | None = None,
    *,
    rel_tol: float = 1e-6,
    rtol: float = 1e-10,
    bracket: tuple[float, float] | None = None,
) -> CreepBracket:
    """Bisect ``omega_creep`` on the model's deterministic kernel (``method="dopri5"``).

    Below ``omega_creep`` a constant drive gives no avalanche at all: every slip is a micro-slip
    (peak below ``microslip_threshold``), and the pile creeps. Noise changes this (it kicks the
    slip over the threshold: ``docs/theory/creep.md``).

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's if ``None``).
    rel_tol : float
        Stop at ``hi - lo <= rel_tol hi``.
    rtol : float
        The kernel's relative tolerance (``atol = rtol / 100``).
    bracket : (float, float), optional
        Start ``(lo, hi)``; default ``(0.5, 2) x`` :func:`omega_creep_estimate`.

    Returns
    -------
    CreepBracket
        The bracket and the estimate.

    Raises
    ------
    ParameterError
        For bad arguments, or a bracket whose ``lo`` avalanches or whose ``hi`` does not.

    Examples
    --------
    >>> e = omega_creep(rel_tol=1e-3)
    >>> f"{e.omega_creep:.3e}"
    '5.540e-06'
    """
    m = check_model(model)
    rel_tol = check_finite("rel_tol", rel_tol, positive=True)
    rtol = check_finite("rtol", rtol, positive=True)
    est = omega_creep_estimate(m)
    if bracket is None:
        lo, hi = 0.5 * est, 2.0 * est
    else:
        try:
            lo, hi = (
                check_finite(n, x, positive=True) for n, x in zip(("bracket[0]", "bracket[1]"), bracket, strict=True)
            )
        except (TypeError, ValueError):
            raise ParameterError(f"bracket = {bracket!r} must be two numbers (lo, hi)") from None
        if not lo < hi:
            raise ParameterError(f"bracket = ({lo:g}, {hi:g}) needs lo < hi")
    n = 2
    if _avalanches(m, lo, rtol):
        raise ParameterError(f"omega = {lo:g} (bracket's lo) already avalanches: give a smaller lo")
    if not _avalanches(m, hi, rtol):
        raise ParameterError(f"omega = {hi:g} (bracket's hi) still creeps: give a larger hi")
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi)
        n += 1
        if _avalanches(m, mid, rtol):
            hi = mid
        else:
            lo = mid
    return CreepBracket(lo=lo, hi=hi, estimate=est, n_runs=n)
