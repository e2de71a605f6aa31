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

__all__ = ["Protocol", "constant", "ramp", "up_down", "piecewise"]


@dataclass(frozen=True, eq=False)
class Protocol:
    """Piecewise-linear ``omega(t)``.

    Parameters
    ----------
    times : array of float
        Strictly increasing breakpoint times.
    omegas : array of float
        ``omega`` at each breakpoint, all ``>= 0`` (the drum turns one way).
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
        """``omega(t)``, linear between breakpoints, constant outside."""
        return np.interp(t, self.times, self.omegas)

    @property
    def is_constant(self) -> bool:
        """True when ``omega`` never changes."""
        return bool(np.all(self.omegas == self.omegas[0]))

    @property
    def t_end(self) -> float:
        """Time of the last breakpoint (the natural end of a ramp)."""
        return float(self.times[-1])

    def describe(self) -> dict:
        """A JSON-friendly description."""
        return {"times": self.times.tolist(), "omegas": self.omegas.tolist()}


def constant(omega: float) -> Protocol:
    """Constant drive ``omega(t) = omega``."""
    w = check_finite("omega", omega, nonneg=True)
    return Protocol(np.array([0.0]), np.array([w]))


def piecewise(times, omegas) -> Protocol:
    """A protocol from explicit breakpoints."""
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

    ``t0`` holds ``omega_low`` before the first ramp starts (a start offset).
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
