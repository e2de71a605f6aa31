"""What a run may ask for: inputs that leave the model's range or would never finish.

:func:`drumflow.simulate` calls :func:`check_run` before it computes anything, so that a run
either finishes in reasonable time or is refused with one line that names the value and
the limit. The bounds come from the model (derivations in ``docs/model.md``, *Limits of a run*):

* **Certain continuous flow.** The dry friction is never negative, so in slip
  ``dv/dt <= sin(theta) - beta v^2 < 1 - beta v^2`` and ``v`` stays below
  ``v_max = max(v0, 1/sqrt(beta))``. A pile that slides from ``theta_m`` can stop only at an
  angle ``<= theta_m`` (above it ``dv/dt > 0`` at ``v = 0``), so ``theta`` must come back
  down through ``theta_m``, where ``dtheta/dt = omega - rho v alpha``: that needs
  ``v >= omega / (rho alpha)``. Hence at a constant ``omega >= omega_flow = rho alpha v_max``
  a sliding pile never stops (:attr:`drumflow.DrumModel.omega_flow`). Without noise this is
  exact; a run that counts avalanches there ends at the onset, in continuous flow.
* **Creep.** Below ``omega_creep`` the noise-free pile never avalanches: it creeps in
  micro-slips (``docs/theory/creep.md``). A noise-free run that counts avalanches at less
  than half the normal form's estimate of ``omega_creep`` is refused.
* **The angle's range.** The model holds for ``0 < theta < pi/2``. A noise that spreads the
  angle by more than ``pi/2 - theta_m`` within one loading time carries it past the vertical:
  refused (a weaker noise that still swamps the cycle is only warned about).
* **Stiffness.** In continuous flow at a fast drive the angle relaxes onto the steady state
  at a rate ``rho v* / cos^2(theta*) >= omega^2 sqrt(beta) / rho`` (``tan theta* = omega / (rho v*)``,
  ``v* < 1/sqrt(beta)``): a fixed step must stay below ``2 / rate``.
* **Work.** A fixed-step run of more than :data:`MAX_FIXED_STEPS` steps is refused.

How long a run may go when it is not told: a slip longer than :func:`default_max_slip` is
continuous flow, and a count of avalanches ends by :func:`default_t_max` at the latest. Every
run path (:func:`drumflow.simulate`, the fast path, the spatial drum) and every analysis that
runs avalanches takes its defaults from these two.
"""

from __future__ import annotations

import math

from .defaults import DEFAULT_MAX_SLIP, MAX_SLIP_RHO_MARGIN
from .model import DrumModel, ParameterError

__all__ = [
    "MAX_FIXED_STEPS",
    "CREEP_MARGIN",
    "T_MAX_CAP",
    "run_period",
    "default_max_slip",
    "default_t_max",
    "check_noise_range",
    "check_fixed_step",
    "check_fixed_run",
    "check_creep",
    "drive_warning",
    "DriveWarning",
    "check_point",
]

#: The most steps a fixed-step (Heun) run may take: hours of computing on one core.
MAX_FIXED_STEPS = 1e12

#: A noise-free count of avalanches is refused below this fraction of the estimate of ``omega_creep``.
CREEP_MARGIN = 0.5

#: Upper estimate of a slip's duration used by :func:`run_period` (a few times the longest avalanche).
SLIP_ALLOWANCE = 2e3

#: The latest a count of avalanches runs to without a ``t_max`` of its own (:func:`default_t_max`):
#: 4e8 cycles at the paper's ``omega = 3e-4``, far more than a run makes, and a time at which the
#: float64 clock still resolves ``ulp(1e12) = 1.2e-4``, 1/400 of the default Heun step.
T_MAX_CAP = 1e12


class DriveWarning(UserWarning):
    """The drive is above :attr:`drumflow.DrumModel.omega_flow`: the flow is continuous for sure.

    Examples
    --------
    >>> issubclass(DriveWarning, UserWarning)
    True
    """


def run_period(model: DrumModel, omega: float) -> float:
    """An upper estimate of one avalanche cycle at drive ``omega``: loading plus :data:`SLIP_ALLOWANCE`.

    Loading from ``theta_r`` to ``theta_m`` takes ``(theta_m - theta_r) / omega``; the time
    limits of a run are set from this.

    Parameters
    ----------
    model : DrumModel
        Parameters; ``theta_m`` and ``theta_r`` enter.
    omega : float
        The drive, in radians per time unit.

    Returns
    -------
    float
        The period, in time units (``inf`` for ``omega <= 0``, where the pile never reaches
        ``theta_m``).

    Examples
    --------
    >>> round(run_period(DrumModel(), 3e-4))
    2473
    """
    return (model.theta_m - model.theta_r) / omega + SLIP_ALLOWANCE if omega > 0 else math.inf


def default_max_slip(model: DrumModel) -> float:
    """The slip duration beyond which a run calls the flow continuous, when it is given none.

    .. math::

        \\text{max\\_slip} = \\max\\bigl(\\text{DEFAULT\\_MAX\\_SLIP},\\ 20 / \\rho\\bigr)
        = \\max(2 \\cdot 10^4,\\ 20 / \\rho)

    The slow phases of an avalanche last ``O(1/rho)`` (``tau_C ~ 0.7 / rho`` at the paper's
    parameters, about ``1e3`` at most even at the last floating-point ``omega`` below
    ``omega_c``): :data:`~drumflow.defaults.MAX_SLIP_RHO_MARGIN` ``= 20`` slow times is a
    twenty-fold margin, and a fixed limit would call the long avalanches of a small ``rho``
    continuous. The floor :data:`~drumflow.defaults.DEFAULT_MAX_SLIP` ``= 2e4`` (equal to
    ``20 / rho`` at the paper's ``rho = 1e-3``) keeps the margin at a larger ``rho``, where the
    slowing down near ``omega_c`` does not shrink as ``1/rho``: at ``rho = 1e-2`` the last
    avalanche from stick below ``omega_c`` lasts ``1.2e4`` (its ``tau_D``), six times
    ``20 / rho = 2000``.

    Parameters
    ----------
    model : DrumModel
        Parameters; only ``rho`` enters.

    Returns
    -------
    float
        The limit, in time units.

    Examples
    --------
    >>> default_max_slip(DrumModel())
    20000.0
    >>> default_max_slip(DrumModel(rho=1e-4))
    200000.0
    >>> default_max_slip(DrumModel(rho=1e-2))
    20000.0
    """
    return max(DEFAULT_MAX_SLIP, MAX_SLIP_RHO_MARGIN / model.rho)


def default_t_max(model: DrumModel, omega: float, cycles: int, *, t0: float = 0.0) -> float:
    """The latest time a run that counts avalanches goes to, when it is given no ``t_max``.

    .. math::

        t_\\max = t_0 + \\min\\bigl(T_\\text{cap},\\ 10^6 + 10\\, n\\, P(\\omega)\\bigr),
        \\qquad P(\\omega) = \\frac{\\theta_m - \\theta_r}{\\omega} + 2000

    with ``P`` the :func:`run_period` (``1e6`` for a run without drive, ``omega <= 0``),
    ``n = cycles`` and ``T_cap =`` :data:`T_MAX_CAP`. Ten times the expected span and ``1e6``
    more is a bound that a run which makes its avalanches never meets: the limit only ends a
    run that has fallen into a state the avalanche count cannot see, and the cap keeps the
    clock's resolution. The time limit of a run that runs to a given ``t_end`` is that ``t_end``,
    not this.

    Parameters
    ----------
    model : DrumModel
        Parameters.
    omega : float
        The drive (the mean drive of a protocol).
    cycles : int
        The avalanche cycles the longest chain of the run goes through: its share of the count
        and the burn-in avalanches a chain discards (one in :func:`drumflow.simulate`'s chains,
        ``burn_in`` in the fast path and the spatial drum), which is also one cycle of margin
        for a single trajectory.
    t0 : float
        The time the run starts at.

    Returns
    -------
    float
        ``t_max``, in time units.

    Examples
    --------
    >>> m = DrumModel()
    >>> default_t_max(m, 3e-4, 6) == 1e6 + 10.0 * 6 * run_period(m, 3e-4)
    True
    >>> default_t_max(m, 3e-4, 10**9)
    1000000000000.0
    >>> default_t_max(m, 0.0, 1, t0=5.0)
    11000005.0
    """
    period = run_period(model, omega) if omega > 0 else 1e6
    return t0 + min(T_MAX_CAP, 1e6 + 10.0 * cycles * period)


def check_noise_range(model: DrumModel, omega: float, noise: float) -> None:
    """Refuse a noise that carries the angle past the vertical within one loading time.

    Within the loading time ``T = (theta_m - theta_r) / omega`` the noise alone spreads the
    angle by ``sqrt(D0 T)``; from ``theta_m`` the vertical is ``pi/2 - theta_m`` away.

    Parameters
    ----------
    model : DrumModel
        Parameters; ``theta_m`` and ``theta_r`` enter.
    omega : float
        The drive, in radians per time unit (no check at ``omega <= 0``).
    noise : float
        The noise strength ``D0`` (no check at ``noise <= 0``).

    Raises
    ------
    ParameterError
        If ``sqrt(D0 T) >= pi/2 - theta_m``.

    Examples
    --------
    >>> check_noise_range(DrumModel(), 3e-4, 1e-8)
    >>> check_noise_range(DrumModel(), 3e-4, 1.0)
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: noise = 1 spreads the angle by sqrt(D0 T) = 21.7 rad within one loading time T = (theta_m - theta_r)/0.0003 = 473 (omega = 0.0003), past the vertical (pi/2 - theta_m = 0.785 rad away): the model holds for 0 < theta < pi/2; noise must be below 0.0013 at this drive
    """
    if not (omega > 0 and noise > 0):
        return
    span = model.theta_m - model.theta_r
    spread = math.sqrt(noise * span / omega)
    room = math.pi / 2 - model.theta_m
    if spread >= room:
        limit = room * room * omega / span
        raise ParameterError(
            f"noise = {noise:g} spreads the angle by sqrt(D0 T) = {spread:.3g} rad within one loading time "
            f"T = (theta_m - theta_r)/{omega:g} = {span / omega:.3g} (omega = {omega:g}), past the vertical "
            f"(pi/2 - theta_m = {room:.3g} rad away): the model holds for 0 < theta < pi/2; noise must be "
            f"below {limit:.2g} at this drive"
        )


def stiff_rate(model: DrumModel, omega: float) -> float:
    """A lower bound of the angle's relaxation rate in continuous flow at ``omega``: ``omega^2 sqrt(beta) / rho``.

    Examples
    --------
    >>> round(stiff_rate(DrumModel(), 1.0), 1)
    707.1
    """
    return omega * omega * math.sqrt(model.beta) / model.rho


def check_fixed_step(model: DrumModel, omega_max: float, dt: float, span: float, what: str) -> None:
    """Refuse a fixed step that is unstable in fast continuous flow, or a run of too many steps.

    Parameters
    ----------
    model : DrumModel
        Parameters.
    omega_max : float
        The fastest drive of the run.
    dt : float
        The step.
    span : float
        The simulated time the run is expected to need.
    what : str
        What ``span`` is, for the message (e.g. ``"5 avalanches"``).

    Raises
    ------
    ParameterError
        If ``dt > 2 / stiff_rate(omega_max)`` or ``span / dt > MAX_FIXED_STEPS``.

    Examples
    --------
    >>> check_fixed_step(DrumModel(), 3e-4, 0.05, 1e6, "400 avalanches")
    >>> check_fixed_step(DrumModel(), 3e-4, 1e-12, 1e4, "5 avalanches")
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: dt = 1e-12 needs about 1e+16 steps for 5 avalanches (simulated time 1e+04), more than the limit of 1e+12: use a larger dt
    """
    rate = stiff_rate(model, omega_max)
    if dt * rate > 2.0:
        raise ParameterError(
            f"dt = {dt:g} is unstable at omega = {omega_max:g}: in continuous flow there the angle relaxes at a "
            f"rate of at least {omega_max:g}^2 sqrt(beta)/rho = {rate:.4g}, and a fixed step must be "
            f"<= 2/{rate:.4g} = {2.0 / rate:.3g}"
        )
    steps = span / dt
    if steps > MAX_FIXED_STEPS:
        raise ParameterError(
            f"dt = {dt:g} needs about {steps:.2g} steps for {what} (simulated time {span:.3g}), more than the limit "
            f"of {MAX_FIXED_STEPS:.0e}: use a larger dt"
        )


def check_fixed_run(
    model: DrumModel, omega_max: float, dt: float, *, t_span: float | None = None, avalanches: int | None = None
) -> None:
    """Refuse a fixed step that is unstable, or too many steps, for a span or a count of avalanches.

    This is :func:`check_fixed_step` for a run of ``t_span`` time units, or else of
    ``avalanches`` cycles (:func:`run_period` at ``omega_max`` each).

    Parameters
    ----------
    model : DrumModel
        Parameters.
    omega_max : float
        The fastest drive of the run, in radians per time unit.
    dt : float
        The fixed step, in time units.
    t_span : float, optional
        The simulated time of the run, in time units; used when given.
    avalanches : int, optional
        The avalanches the run counts; used when ``t_span`` is not given.

    Raises
    ------
    ParameterError
        As :func:`check_fixed_step`.

    Examples
    --------
    >>> check_fixed_run(DrumModel(), 3e-4, 0.05, avalanches=400)
    """
    if t_span is not None:
        span, what = t_span, f"a span of {t_span:g}"
    else:
        span, what = avalanches * run_period(model, omega_max), f"{avalanches} avalanches at omega = {omega_max:g}"
    check_fixed_step(model, omega_max, dt, span, what)


def check_creep(model: DrumModel, omega: float) -> None:
    """Refuse a noise-free count of avalanches at a drive where the pile only creeps.

    Below ``omega_creep`` the noise-free pile never avalanches (``docs/theory/creep.md``);
    the check uses :data:`CREEP_MARGIN` times the normal form's estimate, computed only for
    drives below its scale ``(rho alpha)^{3/2} sqrt(a) / b``.

    Parameters
    ----------
    model : DrumModel
        Parameters.
    omega : float
        The constant drive, in radians per time unit.

    Raises
    ------
    ParameterError
        If ``omega < CREEP_MARGIN * omega_creep_estimate``.

    Examples
    --------
    >>> check_creep(DrumModel(), 3e-4)
    """
    from .analysis.creep import creep_scale, omega_creep_estimate

    if omega >= creep_scale(model):  # well above the estimate (Omega* ~ 0.22 < 1): no need to compute it
        return
    est = omega_creep_estimate(model, rtol=1e-6)
    if omega < CREEP_MARGIN * est:
        raise ParameterError(
            f"omega = {omega:g} is below omega_creep ~ {est:.3g} (the normal form's estimate; 'drumflow slowdown' "
            "gives the measured value), where the noise-free pile creeps in micro-slips and never avalanches: "
            "there are no avalanches to count; give t_end to follow the creep, or a noise, which turns the creep "
            "into rare avalanches"
        )


def drive_warning(model: DrumModel, omega: float) -> str | None:
    """One line when ``omega >= omega_flow`` (certain continuous flow), else ``None``.

    Parameters
    ----------
    model : DrumModel
        Parameters; ``omega_flow`` and the steady angle come from them.
    omega : float
        The drive, in radians per time unit.

    Returns
    -------
    str or None
        The warning, which gives ``omega / omega_flow`` and the steady surface angle;
        ``None`` below ``omega_flow``.

    Examples
    --------
    >>> drive_warning(DrumModel(), 3e-4) is None
    True
    >>> print(drive_warning(DrumModel(), 1.0))
    omega = 1 is 707 times omega_flow = rho alpha/sqrt(beta) = 0.00141: once sliding, the pile can never stop (continuous flow for sure); its steady surface angle is above 89.92 degrees
    """
    w_flow = model.omega_flow
    if not omega >= w_flow:
        return None
    # tan(theta*) = omega / (rho v*) > omega sqrt(beta) / rho; 90 degrees less the angle, without cancellation
    gap = math.degrees(math.atan(model.rho / (omega * math.sqrt(model.beta))))
    angle = f"above {90.0 - gap:.2f} degrees" if gap >= 0.01 else f"within {gap:.2g} degrees of the vertical"
    return (
        f"omega = {omega:g} is {omega / w_flow:.3g} times omega_flow = rho alpha/sqrt(beta) = {w_flow:.3g}: once "
        f"sliding, the pile can never stop (continuous flow for sure); its steady surface angle is {angle}"
    )


def check_point(
    model: DrumModel, omega: float, noise: float, avalanches: int, dt: float | None = None, angle_range: bool = True
) -> None:
    """The checks :func:`drumflow.simulate` makes, for a run of ``avalanches`` at one point of a sweep.

    A sweep checks every point of its grid with this before any point runs, so that a bad
    point is refused at once rather than after hours of the others.

    Parameters
    ----------
    model : DrumModel
        The point's parameters.
    omega, noise : float
        The point's drive and noise.
    avalanches : int
        The avalanches one task asks for.
    dt : float, optional
        The fixed step the point runs with (noisy points), if any.
    angle_range : bool
        Check the noise against the angle's range (the 0-D model; the spatial drum reports a
        surface that became vertical as its own regime).

    Raises
    ------
    ParameterError
        As :func:`check_noise_range`, :func:`check_creep` and :func:`check_fixed_run`.

    Examples
    --------
    >>> check_point(DrumModel(), 3e-4, 1e-8, 10_000, dt=0.05)
    """
    if not omega > 0:
        return  # refused by the run itself, with its own message
    if angle_range:
        check_noise_range(model, omega, noise)
    if noise == 0 and omega < model.omega_flow:
        check_creep(model, omega)
    if dt is not None and noise > 0:
        check_fixed_run(model, omega, dt, avalanches=avalanches)
