"""The validated settings of a run, shared by :func:`drumflow.simulate` and :func:`drumflow.spatial.simulate_spatial`.

Both functions take their settings as keyword arguments (scipy's ``solve_ivp`` habit). Each
first builds these frozen objects from them, so that one mistake gets one message whichever
function it was made in, and the rest of each function reads validated values only:

- :class:`Drive` from :func:`check_drive` (``omega``, ``protocol``, ``noise``): ``omega(t)`` and
  the noise ``D0``;
- :class:`Span` from :func:`check_span` (``avalanches``, ``t_end``): when the run ends, after a
  count or at a time;
- :class:`Tolerances` from :func:`check_tolerances` (``rtol``, ``atol``): the error control of
  the noise-free solver;
- :class:`Bookkeeping` from :func:`check_bookkeeping` (``microslip_threshold``, ``max_slip``,
  ``t_max``, ``sample_every``, ``stop_on_continuous``): what a run counts and when it stops;
- :func:`check_chains`: the number of independent trajectories; :func:`check_theta0`: the
  initial angle of a 0-D run (:func:`drumflow.simulate` and the fast path).

Every builder raises :class:`~drumflow.model.ParameterError` with a message that names the value
and what is allowed. The settings of one method (Heun's ``dt``, the fast path's ``steps``, the
adaptive spatial solver's tolerances, the spatial drum's ``theta0`` profile) stay with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .defaults import DEFAULT_ATOL, DEFAULT_RTOL
from .limits import default_max_slip
from .model import DrumModel, ParameterError, check_count, check_finite
from .protocol import Protocol, constant

__all__ = [
    "Drive",
    "Span",
    "Tolerances",
    "Bookkeeping",
    "check_drive",
    "check_span",
    "check_tolerances",
    "check_bookkeeping",
    "check_chains",
    "check_theta0",
]


@dataclass(frozen=True)
class Drive:
    """The drive of a run: the rate ``omega(t)`` and the noise strength ``D0``.

    They enter the angle's equation as ``d theta/dt = (...) + omega(t) + eta(t)``, with
    ``<eta(t) eta(t')> = D0 delta(t - t')``. Build it with :func:`check_drive`.

    Parameters
    ----------
    protocol : Protocol
        ``omega(t)``: the protocol given, or ``constant(omega)``.
    omega : float or None
        The constant drive as given (``> 0``); ``None`` for a protocol.
    noise : float
        ``D0 >= 0``.
    """

    protocol: Protocol
    omega: float | None
    noise: float

    @property
    def constant_omega(self) -> float | None:
        """The drive if it never changes (``omega``, or a constant protocol's value), else ``None``.

        Examples
        --------
        >>> check_drive(None, constant(3e-4), 0.0).constant_omega
        0.0003
        """
        if self.omega is not None:
            return self.omega
        return float(self.protocol.omegas[0]) if self.protocol.is_constant else None

    @property
    def omega_max(self) -> float:
        """The fastest drive of the run, ``max_t omega(t)`` (where the noise and the step limits bite).

        Examples
        --------
        >>> from drumflow.protocol import ramp
        >>> check_drive(None, ramp(4.5e-4, 4.9e-4, 1e-9), 1e-8).omega_max
        0.00049
        """
        return float(np.max(self.protocol.omegas))


def check_drive(omega: float | None, protocol: Protocol | None, noise: float) -> Drive:
    """Validate the drive: exactly one of ``omega`` (finite, ``> 0``) and ``protocol``, and ``noise >= 0``.

    Parameters
    ----------
    omega : float or None
        A constant drive. At a constant ``omega <= 0`` the pile never reaches ``theta_m``, so no
        avalanche can start; a protocol may pass through 0.
    protocol : Protocol or None
        A piecewise-linear ``omega(t)`` (:mod:`drumflow.protocol`).
    noise : float
        ``D0``, finite and ``>= 0``.

    Returns
    -------
    Drive
        With ``protocol = constant(omega)`` for a constant drive.

    Raises
    ------
    ParameterError
        For both or neither of ``omega`` and ``protocol``, an ``omega`` that is not a finite number
        ``> 0``, a ``protocol`` that is not a :class:`~drumflow.protocol.Protocol`, a ``noise`` that
        is not a finite number ``>= 0``.

    Examples
    --------
    >>> d = check_drive(3e-4, None, 1e-8)
    >>> d.omega, d.noise, d.protocol.is_constant
    (0.0003, 1e-08, True)
    >>> check_drive(0.0, None, 0.0)
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: omega = 0 must be > 0: at a constant drive omega <= 0 the pile never reaches theta_m and no avalanche can start (a protocol may pass through 0)
    >>> check_drive(3e-4, constant(3e-4), 0.0)
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: give exactly one of omega (constant drive) and protocol
    """
    if (omega is None) == (protocol is None):
        raise ParameterError("give exactly one of omega (constant drive) and protocol")
    if protocol is None:
        omega = check_finite("omega", omega)
        if not omega > 0:
            raise ParameterError(
                f"omega = {omega:g} must be > 0: at a constant drive omega <= 0 the pile never reaches "
                "theta_m and no avalanche can start (a protocol may pass through 0)"
            )
        protocol = constant(omega)
    elif not isinstance(protocol, Protocol):
        raise ParameterError("protocol must be a drumflow Protocol")
    return Drive(protocol=protocol, omega=omega, noise=check_finite("noise", noise, nonneg=True))


@dataclass(frozen=True)
class Span:
    """When a run ends: after ``avalanches`` avalanches, or at the time ``t_end`` (one of them).

    Build it with :func:`check_span`.

    Parameters
    ----------
    avalanches : int or None
        A count, ``>= 1``.
    t_end : float or None
        An end time after the start ``t0``: the one given, or a protocol's last breakpoint when
        neither was given.
    """

    avalanches: int | None
    t_end: float | None


def check_span(avalanches: int | None, t_end: float | None, protocol: Protocol, *, t0: float = 0.0) -> Span:
    """Validate the span of a run: at most one of ``avalanches`` and ``t_end``; with neither, a protocol's end.

    Parameters
    ----------
    avalanches : int or None
        A count of avalanches, an integer ``>= 1``.
    t_end : float or None
        An end time, finite and ``> t0``.
    protocol : Protocol
        The drive (:attr:`Drive.protocol`): a varying protocol runs to its last breakpoint when
        neither ``avalanches`` nor ``t_end`` is given; a constant one has no end.
    t0 : float
        The time the run starts at (validated by the caller).

    Returns
    -------
    Span
        The count (``t_end = None``) or the end time (``avalanches = None``).

    Raises
    ------
    ParameterError
        For both ``avalanches`` and ``t_end``, neither at a constant drive, a count that is not an
        integer ``>= 1``, an end that is not a finite number ``> t0``.

    Examples
    --------
    >>> from drumflow.protocol import ramp
    >>> check_span(5, None, constant(3e-4))
    Span(avalanches=5, t_end=None)
    >>> check_span(None, None, ramp(0.0, 1e-3, 1e-5))
    Span(avalanches=None, t_end=100.0)
    >>> check_span(None, 5.0, constant(3e-4), t0=10.0)
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: t_end = 5 must be > t0 = 10
    >>> check_span(None, None, constant(3e-4))
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: give avalanches (a count) or t_end (a time)
    """
    if avalanches is not None and t_end is not None:
        raise ParameterError("give only one of avalanches and t_end")
    if avalanches is not None:
        return Span(avalanches=check_count("avalanches", avalanches), t_end=None)
    if t_end is None:
        if protocol.is_constant:
            raise ParameterError("give avalanches (a count) or t_end (a time)")
        t_end = protocol.t_end
    t_end = check_finite("t_end", t_end)
    if not t_end > t0:
        raise ParameterError(f"t_end = {t_end:g} must be > t0 = {t0:g}")
    return Span(avalanches=None, t_end=t_end)


@dataclass(frozen=True)
class Tolerances:
    """The error control of the noise-free (Dormand-Prince) solvers: a step is kept when its error
    estimate ``err_i <= atol + rtol |y_i|`` in every component.

    Build it with :func:`check_tolerances`.

    Parameters
    ----------
    rtol : float
        Relative tolerance, in ``[1e-14, 1e-2]``.
    atol : float
        Absolute tolerance, ``> 0``.
    """

    rtol: float
    atol: float


def check_tolerances(rtol: float | None, atol: float | None) -> Tolerances:
    """Validate the noise-free tolerances: ``rtol`` in ``[1e-14, 1e-2]``, ``atol > 0``.

    Parameters
    ----------
    rtol, atol : float or None
        ``None``: the defaults :data:`~drumflow.defaults.DEFAULT_RTOL` (1e-10) and
        :data:`~drumflow.defaults.DEFAULT_ATOL` (1e-12).

    Returns
    -------
    Tolerances
        The validated ``rtol`` and ``atol``, the defaults filled in.

    Raises
    ------
    ParameterError
        For a tolerance that is not a finite number ``> 0``, or an ``rtol`` outside ``[1e-14, 1e-2]``.

    Examples
    --------
    >>> check_tolerances(None, None)
    Tolerances(rtol=1e-10, atol=1e-12)
    >>> check_tolerances(0.1, None)
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: rtol = 0.1 must lie in [1e-14, 1e-2]
    """
    rtol = check_finite("rtol", DEFAULT_RTOL if rtol is None else rtol, positive=True)
    atol = check_finite("atol", DEFAULT_ATOL if atol is None else atol, positive=True)
    # below 1e-14 the error estimate is round-off; above 1e-2 the events are located too coarsely
    if not 1e-14 <= rtol <= 1e-2:
        raise ParameterError(f"rtol = {rtol:g} must lie in [1e-14, 1e-2]")
    return Tolerances(rtol=rtol, atol=atol)


@dataclass(frozen=True)
class Bookkeeping:
    """What a run counts and when it stops, beside its span.

    Build it with :func:`check_bookkeeping`.

    Parameters
    ----------
    microslip_threshold : float
        A slip episode whose peak velocity stays below it is a micro-slip, part of the loading.
    max_slip : float
        A slip longer than this is continuous flow (``inf``: never).
    t_max : float or None
        The hard time limit given, ``> 0``; ``None``: the run's default
        (:func:`drumflow.limits.default_t_max` of its chains, or ``t_end``), set where the run is
        split into chains.
    sample_every : float or None
        The interval of the stored trajectory (profiles), ``> 0``; ``None``: none stored.
    stop_on_continuous : bool
        Stop as soon as the flow is continuous (default: at a constant drive).
    """

    microslip_threshold: float
    max_slip: float
    t_max: float | None
    sample_every: float | None
    stop_on_continuous: bool


def check_bookkeeping(
    model: DrumModel,
    protocol: Protocol,
    *,
    microslip_threshold: float,
    max_slip: float | None,
    t_max: float | None,
    sample_every: float | None,
    stop_on_continuous: bool | None,
) -> Bookkeeping:
    """Validate what a run counts and when it stops.

    Parameters
    ----------
    model : DrumModel
        The (local) model: the default ``max_slip`` is
        :func:`drumflow.limits.default_max_slip`, ``max(2e4, 20 / rho)``.
    protocol : Protocol
        The drive: ``stop_on_continuous`` defaults to ``protocol.is_constant``.
    microslip_threshold : float
        Finite, ``> 0``.
    max_slip : float or None
        Finite and ``> 0``, or the float ``inf`` (a slip never counts as continuous flow).
    t_max : float or None
        Finite, ``> 0``.
    sample_every : float or None
        Finite, ``> 0``.
    stop_on_continuous : bool or None
        ``None``: stop on continuous flow at a constant drive only (a ramp goes on through it).

    Returns
    -------
    Bookkeeping
        The validated values, the defaults of ``max_slip`` and ``stop_on_continuous`` filled in.

    Raises
    ------
    ParameterError
        For a value that is not a finite number ``> 0`` (``max_slip`` may be ``inf``).

    Examples
    --------
    >>> b = check_bookkeeping(DrumModel(), constant(3e-4), microslip_threshold=0.1, max_slip=None, t_max=None,
    ...                       sample_every=None, stop_on_continuous=None)
    >>> b.max_slip, b.t_max, b.stop_on_continuous
    (20000.0, None, True)
    >>> check_bookkeeping(DrumModel(), constant(3e-4), microslip_threshold=0.1, max_slip=None, t_max=-1.0,
    ...                   sample_every=None, stop_on_continuous=None)
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: t_max = -1.0 must be > 0
    """
    thr = check_finite("microslip_threshold", microslip_threshold, positive=True)
    if max_slip is None:
        max_slip = default_max_slip(model)
    elif not (isinstance(max_slip, float) and max_slip == math.inf):  # inf: never continuous
        max_slip = check_finite("max_slip", max_slip, positive=True)
    if t_max is not None:
        t_max = check_finite("t_max", t_max, positive=True)
    if sample_every is not None:
        sample_every = check_finite("sample_every", sample_every, positive=True)
    if stop_on_continuous is None:
        stop_on_continuous = protocol.is_constant
    return Bookkeeping(
        microslip_threshold=thr,
        max_slip=max_slip,
        t_max=t_max,
        sample_every=sample_every,
        stop_on_continuous=stop_on_continuous,
    )


def check_chains(chains: int | None, span: Span, *, noise_free: bool) -> int | None:
    """Validate a number of independent chains: an integer ``>= 1``, at most ``avalanches``, 1 without noise.

    Parameters
    ----------
    chains : int or None
        ``None``: the method's default (left to the caller).
    span : Span
        Each chain makes at least one avalanche of a count.
    noise_free : bool
        The run uses the noise-free solver (``dopri5``), which is one trajectory.

    Returns
    -------
    int or None
        ``chains`` as an ``int``.

    Raises
    ------
    ParameterError
        For a value that is not an integer ``>= 1``, more chains than avalanches, or several
        chains of a noise-free run.

    Examples
    --------
    >>> check_chains(4, Span(avalanches=10, t_end=None), noise_free=False)
    4
    >>> check_chains(2, Span(avalanches=10, t_end=None), noise_free=True)
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: chains = 2 needs noise > 0: a noise-free run is one trajectory
    """
    if chains is None:
        return None
    chains = check_count("chains", chains)
    if span.avalanches is not None and chains > span.avalanches:
        raise ParameterError(
            f"chains = {chains} must be <= avalanches = {span.avalanches} (each chain makes at least one)"
        )
    if noise_free and chains > 1:
        raise ParameterError(f"chains = {chains} needs noise > 0: a noise-free run is one trajectory")
    return chains


def check_theta0(model: DrumModel, theta0: float | None) -> float:
    """Validate the initial angle of a 0-D run: in ``(0, pi/2)``, default ``theta_r``.

    Parameters
    ----------
    model : DrumModel
        The model (its ``theta_r`` is the default).
    theta0 : float or None
        The angle at rest at the start.

    Returns
    -------
    float
        The initial angle, in radians: ``theta0``, or ``theta_r`` when it is ``None``.

    Raises
    ------
    ParameterError
        For a value that is not a finite number in ``(0, pi/2)``.

    Examples
    --------
    >>> check_theta0(DrumModel(), None) == DrumModel().theta_r
    True
    >>> check_theta0(DrumModel(), 2.0)
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: theta0 = 2 must lie in (0, pi/2)
    """
    theta0 = model.theta_r if theta0 is None else check_finite("theta0", theta0)
    if not (0.0 < theta0 < math.pi / 2):
        raise ParameterError(f"theta0 = {theta0:g} must lie in (0, pi/2)")
    return theta0
