"""Driving protocols: the drum's angular velocity ``omega(t)``.

Every protocol is piecewise linear: breakpoints ``(t_k, omega_k)`` with linear
interpolation between them and constant extension outside. A constant drive is
the one-point case. The compiled kernels step exactly onto the breakpoints
(deterministic solver) so the kinks cost no accuracy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import ParameterError, check_finite

__all__ = ["Protocol", "constant", "ramp", "up_down", "piecewise", "check_ramp"]


@dataclass(frozen=True, eq=False)
class Protocol:
    """Piecewise-linear ``omega(t)``.

    Parameters
    ----------
    times : array of float
        Strictly increasing breakpoint times.
    omegas : array of float
        ``omega`` at each breakpoint, all ``>= 0`` (the drum turns one way).

    Raises
    ------
    ParameterError
        If the arrays are empty, of different lengths, not finite, the times not
        strictly increasing or an ``omega`` negative.

    Examples
    --------
    >>> p = Protocol([0.0, 100.0], [0.0, 1e-3])
    >>> float(p(50.0)), p.t_end, p.is_constant
    (0.0005, 100.0, False)
    """

    times: np.ndarray
    omegas: np.ndarray

    def __post_init__(self) -> None:
        t = np.atleast_1d(np.asarray(self.times, dtype=np.float64)).copy()
        w = np.atleast_1d(np.asarray(self.omegas, dtype=np.float64)).copy()
        if t.ndim != 1 or t.shape != w.shape or t.size == 0:
            raise ParameterError("protocol: times and omegas must be 1-D arrays of the same, non-zero length")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(w))):
            raise ParameterError("protocol: times and omegas must be finite")
        if np.any(np.diff(t) <= 0):
            raise ParameterError("protocol: breakpoint times must be strictly increasing")
        if np.any(w < 0):
            raise ParameterError(f"omega = {w.min():g} must be >= 0")
        t.setflags(write=False)
        w.setflags(write=False)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "omegas", w)

    def __call__(self, t):
        """Evaluate ``omega(t)``, linear between breakpoints, constant outside.

        Parameters
        ----------
        t : float or array of float
            Time(s).

        Returns
        -------
        float or numpy.ndarray
            ``omega`` at ``t``, of the shape of ``t``.

        Examples
        --------
        >>> ramp(0.0, 1e-3, 1e-5)([0.0, 50.0, 1e3]).tolist()
        [0.0, 0.0005, 0.001]
        """
        return np.interp(t, self.times, self.omegas)

    @property
    def is_constant(self) -> bool:
        """True when ``omega`` never changes.

        Examples
        --------
        >>> constant(3e-4).is_constant
        True
        """
        return bool(np.all(self.omegas == self.omegas[0]))

    @property
    def t_end(self) -> float:
        """Time of the last breakpoint (the natural end of a ramp).

        Examples
        --------
        >>> ramp(0.0, 1e-3, 1e-5).t_end
        100.0
        """
        return float(self.times[-1])

    def describe(self) -> dict:
        """Describe the protocol as a JSON-friendly dictionary.

        Returns
        -------
        dict
            ``{"times": [...], "omegas": [...]}``, the breakpoints as lists of float.

        Examples
        --------
        >>> constant(3e-4).describe()
        {'times': [0.0], 'omegas': [0.0003]}
        """
        return {"times": self.times.tolist(), "omegas": self.omegas.tolist()}


def constant(omega: float) -> Protocol:
    """Constant drive ``omega(t) = omega``.

    Parameters
    ----------
    omega : float
        The drum's angular velocity, ``>= 0``.

    Returns
    -------
    Protocol
        A one-breakpoint protocol.

    Raises
    ------
    ParameterError
        If ``omega`` is not finite or negative.

    Examples
    --------
    >>> p = constant(3e-4)
    >>> p.is_constant, float(p(1e6))
    (True, 0.0003)
    """
    w = check_finite("omega", omega, nonneg=True)
    return Protocol(np.array([0.0]), np.array([w]))


def piecewise(times, omegas) -> Protocol:
    """Build a protocol from explicit breakpoints ``(t_k, omega_k)``.

    Parameters
    ----------
    times : array_like of float
        Strictly increasing breakpoint times.
    omegas : array_like of float
        ``omega >= 0`` at each breakpoint; linear in between, constant outside.

    Returns
    -------
    Protocol
        The piecewise-linear drive.

    Raises
    ------
    ParameterError
        As :class:`Protocol`, for breakpoints that are not valid.

    Examples
    --------
    >>> p = piecewise([0, 10, 20], [0, 1e-3, 0])
    >>> float(p(15)), p.t_end
    (0.0005, 20.0)
    """
    return Protocol(np.asarray(times, float), np.asarray(omegas, float))


def ramp(omega_start: float, omega_stop: float, rate: float, t0: float = 0.0, hold: float = 0.0) -> Protocol:
    """Linear ramp from ``omega_start`` to ``omega_stop`` at ``|d omega/dt| = rate``.

    Parameters
    ----------
    omega_start, omega_stop : float
        End points (either order: up or down ramp).
    rate : float
        ``|d omega / dt| > 0`` in the paper's units.
    t0 : float
        Time at which the ramp starts (``omega = omega_start`` before it).
    hold : float
        Time to hold ``omega_stop`` after the ramp (the protocol's end is then
        ``t0 + |omega_stop - omega_start| / rate + hold``).

    Returns
    -------
    Protocol
        ``omega(t)`` with breakpoints at ``t0``, the ramp's end and (if ``hold > 0``)
        the end of the hold.

    Raises
    ------
    ParameterError
        If a value is not finite, ``rate <= 0``, a value negative, or
        ``omega_start == omega_stop``.

    Examples
    --------
    >>> p = ramp(1e-3, 0.0, rate=1e-6, hold=50.0)
    >>> p.times.round(6).tolist(), p.omegas.tolist()
    ([0.0, 1000.0, 1050.0], [0.001, 0.0, 0.0])
    """
    a = check_finite("omega_start", omega_start, nonneg=True)
    b = check_finite("omega_stop", omega_stop, nonneg=True)
    r = check_finite("rate", rate, positive=True)
    t0 = check_finite("t0", t0, nonneg=True)
    hold = check_finite("hold", hold, nonneg=True)
    if a == b:
        raise ParameterError(f"omega_stop = {b:g} must differ from omega_start = {a:g} for a ramp")
    t1 = t0 + abs(b - a) / r
    times = [t0, t1] if t0 == 0.0 else [0.0, t0, t1]
    omegas = [a, b] if t0 == 0.0 else [a, a, b]
    if hold > 0:
        times.append(t1 + hold)
        omegas.append(b)
    return Protocol(np.array(times), np.array(omegas))


def up_down(omega_low: float, omega_high: float, rate: float, t0: float = 0.0, cycles: int = 1) -> Protocol:
    """Up-down cycles: ``omega_low -> omega_high -> omega_low`` at ``|d omega/dt| = rate``.

    Parameters
    ----------
    omega_low, omega_high : float
        The turning points, ``0 <= omega_low < omega_high``.
    rate : float
        ``|d omega / dt| > 0`` on both legs.
    t0 : float
        Time ``omega_low`` is held before the first ramp starts (a start offset), ``>= 0``.
    cycles : int
        Number of up-down cycles, ``>= 1``.

    Returns
    -------
    Protocol
        The cycles; each lasts ``2 (omega_high - omega_low) / rate``.

    Raises
    ------
    ParameterError
        If a value is not finite or negative, ``rate <= 0``, ``omega_high <= omega_low``
        or ``cycles < 1``.

    Examples
    --------
    >>> p = up_down(0.0, 1e-3, rate=1e-5, cycles=2)
    >>> p.times.tolist()
    [0.0, 100.0, 200.0, 300.0, 400.0]
    """
    lo = check_finite("omega_low", omega_low, nonneg=True)
    hi = check_finite("omega_high", omega_high, nonneg=True)
    r = check_finite("rate", rate, positive=True)
    t0 = check_finite("t0", t0, nonneg=True)
    if not hi > lo:
        raise ParameterError(f"omega_high = {hi:g} must be > omega_low = {lo:g}")
    if int(cycles) < 1:
        raise ParameterError(f"cycles = {cycles} must be >= 1")
    half = (hi - lo) / r
    times = [0.0] if t0 == 0.0 else [0.0, t0]
    omegas = [lo] if t0 == 0.0 else [lo, lo]
    t = t0
    for _ in range(int(cycles)):
        times += [t + half, t + 2 * half]
        omegas += [hi, lo]
        t += 2 * half
    return Protocol(np.array(times), np.array(omegas))


def check_ramp(rate: float, noise: float, omega_low: float, omega_high: float, offset: float) -> tuple:
    """Check the settings of an up-down ramp experiment (:func:`up_down` from rest, with noise).

    Parameters
    ----------
    rate : float
        ``|d omega / dt| > 0``.
    noise : float
        The noise intensity ``D0 >= 0``.
    omega_low, omega_high : float
        The turning points, ``0 <= omega_low < omega_high``.
    offset : float
        Time ``omega_low`` is held before the ramp starts, ``>= 0``.

    Returns
    -------
    tuple
        ``(rate, noise, omega_low, omega_high, offset)`` as floats.

    Raises
    ------
    ParameterError
        If a value is not finite or negative, ``rate <= 0`` or ``omega_high <= omega_low``
        (checked in that order: ``rate``, ``noise``, ``omega_low``, ``omega_high``, their order,
        ``offset``).

    Examples
    --------
    >>> check_ramp(1e-6, 0, 1e-4, 2e-3, 0)
    (1e-06, 0.0, 0.0001, 0.002, 0.0)
    """
    rate = check_finite("rate", rate, positive=True)
    noise = check_finite("noise", noise, nonneg=True)
    lo = check_finite("omega_low", omega_low, nonneg=True)
    hi = check_finite("omega_high", omega_high, nonneg=True)
    if not hi > lo:
        raise ParameterError(f"omega_high = {hi:g} must be > omega_low = {lo:g}")
    offset = check_finite("offset", offset, nonneg=True)
    return rate, noise, lo, hi, offset
