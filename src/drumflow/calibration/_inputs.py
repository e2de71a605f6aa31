"""The inputs of :func:`~drumflow.calibration.calibrate`: parsed, checked, and made a measurement vector.

Each measurement is read with its error and unit (:func:`read_inputs`), the combination is
checked (one angle for ``c``, every rate with its geometry, ...), the unidentified parameters
get their assumed values, and the measurements become the vector ``m`` with its covariance
and groups (:func:`measurement_vector`) that the error propagation works on. :class:`Rates`
turns rotation rates and seconds into model units as functions of the grain diameter ``d``,
so that the propagation can differentiate through ``d``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np

from ..model import DrumModel, ParameterError, check_finite
from ..units import DrumScales, parse_quantity
from . import angles as _angles
from . import flow as _flow
from . import noise as _noise
from .measured import Measured

#: The parameters ``assume`` may set, with their defaults (the model's, and no noise).
ASSUMABLE: dict[str, float] = {
    **{f.name: f.default for f in fields(DrumModel) if f.name in ("alpha", "alpha1", "beta", "rho")},
    "D0": 0.0,
}


def _length(x, name: str) -> Measured | None:
    """A length in metres, with its error: a number, a pint string (``"1 mm"``) or a pair of them."""
    if x is None:
        return None
    if isinstance(x, Measured):
        value, error = x.value, x.error
    elif isinstance(x, (tuple, list)):
        if len(x) != 2:
            raise ParameterError(f"{name} = {x!r} must be a length or a pair (length, error)")
        value = parse_quantity(x[0], "m", name)
        error = parse_quantity(x[1], "m", f"{name} error")
    else:
        value, error = parse_quantity(x, "m", name), 0.0
    value = check_finite(name, value, positive=True)
    return Measured(value, check_finite(f"{name} error", error, nonneg=True))


def _angle(x, name: str) -> Measured | None:
    """An angle in degrees, strictly inside ``(0, 90)``."""
    if x is None:
        return None
    m = Measured.of(x, name)
    if not 0.0 < m.value < 90.0:
        raise ParameterError(f"{name} = {m.value:.6g} deg must lie strictly between 0 and 90 degrees")
    return m


def _rpm(x, name: str) -> Measured | None:
    if x is None:
        return None
    m = Measured.of(x, name)
    if not m.value > 0:
        raise ParameterError(f"{name} = {m.value:.6g} rpm must be > 0")
    return m


def _flow_points(flow) -> tuple[_flow.FlowPoint, ...]:
    if flow is None:
        return ()
    if isinstance(flow, _flow.FlowPoint):
        return (flow,)
    if isinstance(flow, Sequence) and len(flow) == 2 and not isinstance(flow[0], (_flow.FlowPoint, Sequence)):
        return (_flow.FlowPoint.of(*flow),)  # one (rpm, angle) pair
    pts = []
    for f in flow:
        if isinstance(f, _flow.FlowPoint):
            pts.append(f)
        elif isinstance(f, Sequence) and len(f) == 2:
            pts.append(_flow.FlowPoint.of(*f))
        else:
            raise ParameterError(f"flow = {f!r}: each point must be a FlowPoint or a pair (rpm, angle)")
    if not pts:
        raise ParameterError("flow is empty: give at least one (rpm, angle) point")
    return tuple(pts)


@dataclass(frozen=True)
class Inputs:
    """The arguments of one :func:`calibrate` call, parsed and checked, with what they identify."""

    law: str
    g: float
    th_max: Measured | None
    th_rep: Measured | None
    th_stop: Measured | None
    s_rpm: Measured | None
    w_rpm: Measured | None
    d_len: Measured | None
    l_len: Measured | None
    points: tuple[_flow.FlowPoint, ...]
    wt: _noise.WaitingTimes | None
    scales: DrumScales | None
    identified: dict[str, bool]
    assumed: dict[str, float]

    @property
    def has_c(self) -> bool:
        """Whether an angle of repose or a stop angle fixes ``c``."""
        return self.th_rep is not None or self.th_stop is not None


@dataclass(frozen=True)
class Vector:
    """The measurement vector ``m`` with its variances, covariance and groups (for the error budgets)."""

    m: dict[str, float]
    var: dict[str, float]
    groups: dict[str, list[str]]
    names: list[str]
    cov: np.ndarray
    group_idx: dict[str, list[int]]
    wait_rpm_name: str | None


class Rates:
    """The time scale ``t0 = sqrt(d / g)`` and ``omega = rpm (2 pi / 60) t0``, as functions of ``d``.

    ``d`` is an argument (not the measured value) because the error propagation differentiates
    through it; ``omega`` is linear in rpm, so one pint conversion per ``d`` is cached.
    """

    def __init__(self, g: float) -> None:
        self.g = g
        self.omega_per_rpm = lru_cache(maxsize=64)(self._omega_per_rpm)

    def _omega_per_rpm(self, d: float) -> float:
        return DrumScales(grain_diameter=d, g=self.g).omega_from_rpm(1.0)

    def omega_of(self, rpm: float, d: float) -> float:
        # omega = rpm (2 pi / 60) sqrt(d / g): linear in rpm, so one pint conversion per d
        return rpm * self.omega_per_rpm(d)

    def t0_of(self, d: float) -> float:
        return DrumScales(grain_diameter=d, g=self.g).time_unit


def read_inputs(
    theta_max,
    theta_repose,
    theta_stop,
    stop_rpm,
    grain_diameter,
    drum_length,
    flow,
    waiting,
    waiting_rpm,
    law,
    assume,
    g,
) -> Inputs:
    """Parse every argument of :func:`calibrate` and check that they make a calibration.

    Each value is read with its error and its unit (angles in degrees inside ``(0, 90)``, rates
    in rpm, lengths in metres, waiting times as a sample or a :class:`~.noise.WaitingTimes`);
    then the combination is checked (:func:`_check_combination`), the drum's scales are built
    from the geometry, and the parameters the measurements do not identify are given their
    assumed values (:func:`_assumptions`). The checks come in this order so that the first
    fault of the arguments is the one reported.
    """
    law = _angles._check_law(law)
    g = check_finite("g", parse_quantity(g, "m/s**2", "g"), positive=True)
    th_max = _angle(theta_max, "theta_max")
    th_rep = _angle(theta_repose, "theta_repose")
    th_stop = _angle(theta_stop, "theta_stop")
    s_rpm = _rpm(stop_rpm, "stop_rpm")
    w_rpm = _rpm(waiting_rpm, "waiting_rpm")
    d_len = _length(grain_diameter, "grain_diameter")
    l_len = _length(drum_length, "drum_length")
    points = _flow_points(flow)
    wt = None
    if waiting is not None:
        wt = waiting if isinstance(waiting, _noise.WaitingTimes) else _noise.WaitingTimes.from_sample(waiting)
    _check_combination(th_max, th_rep, th_stop, s_rpm, w_rpm, d_len, l_len, points, wt)
    if d_len is not None:
        scales = DrumScales.from_length(d_len.value, l_len.value, g=g)  # validates L > d, rho < 2
    else:
        scales = None
    has_c = th_rep is not None or th_stop is not None
    identified = {
        "alpha": th_max is not None,
        "c": has_c,
        "alpha1": bool(points),
        "beta": bool(points),
        "rho": d_len is not None,
        "D0": wt is not None,
    }
    assumed = _assumptions(assume, identified, has_c)
    return Inputs(law, g, th_max, th_rep, th_stop, s_rpm, w_rpm, d_len, l_len, points, wt, scales, identified, assumed)


def _check_combination(th_max, th_rep, th_stop, s_rpm, w_rpm, d_len, l_len, points, wt) -> None:
    """Refuse a combination of measurements that does not fix what it claims to.

    One angle for ``c`` (repose or stop, not both), a stop angle with its rotation rate, every
    rate with the measurement taken at it, the angles for ``c`` below ``theta_max`` (``c > 1``),
    a flow only once ``c`` is known, and the geometry (both lengths) wherever a rotation rate or
    a time must be turned into model units.
    """
    if th_rep is not None and th_stop is not None:
        raise ParameterError("give theta_repose or theta_stop, not both (theta_stop is the stop angle at stop_rpm)")
    if th_stop is not None and s_rpm is None:
        raise ParameterError(
            "theta_stop needs stop_rpm, the rotation rate it was measured at (the stop angle depends on it)"
        )
    if s_rpm is not None and th_stop is None and wt is None:
        raise ParameterError("stop_rpm is given without theta_stop (or waiting times) measured at it")
    if w_rpm is not None and wt is None:
        raise ParameterError("waiting_rpm is given without waiting times")
    if wt is not None and w_rpm is None and s_rpm is None:
        raise ParameterError("waiting times need their rotation rate: give waiting_rpm (or stop_rpm)")
    for th, name in ((th_rep, "theta_repose"), (th_stop, "theta_stop")):
        if th is not None and th_max is not None and not th.value < th_max.value:
            raise ParameterError(
                f"{name} = {th.value:.6g} deg must be below theta_max = {th_max.value:.6g} deg "
                "(then c > 1: the friction weakens with v and the pile avalanches)"
            )
    has_c = th_rep is not None or th_stop is not None
    if points and not has_c:
        raise ParameterError(
            "a flow measurement fixes beta only once c is known: give theta_repose or theta_stop with it"
        )
    rates = [n for n, x in (("stop_rpm", s_rpm), ("flow", points or None), ("waiting times", wt)) if x is not None]
    if (d_len is None) != (l_len is None):
        raise ParameterError("give both grain_diameter and drum_length (rho = 2 d / L), or neither")
    if rates and d_len is None:
        raise ParameterError(
            f"the drum's geometry is needed for {' and '.join(rates)}: give grain_diameter and drum_length "
            "(rho = 2 d / L, and t0 = sqrt(d / g) turns rpm and seconds into model units)"
        )


def _assumptions(assume, identified: dict[str, bool], has_c: bool) -> dict[str, float]:
    """The values of the parameters the measurements do not identify: the defaults, or ``assume``.

    An assumption must name an :data:`ASSUMABLE` parameter, be finite (positive, or non-negative
    for ``D0``) and not contradict the measurements: an identified parameter cannot be assumed,
    and with an angle of repose ``alpha1 = c beta / alpha`` follows from ``beta``, so it is
    ``beta`` that must be assumed.
    """
    assumed = dict(ASSUMABLE)
    for k, v in (assume or {}).items():
        if k not in ASSUMABLE:
            raise ParameterError(f"assume: {k!r} is not one of {', '.join(ASSUMABLE)}")
        v = check_finite(f"assume {k}", v, nonneg=(k == "D0"), positive=(k != "D0"))
        if identified[k]:
            raise ParameterError(
                f"assume {k} = {v!r}: {k} is identified by the measurements given, it cannot be assumed"
            )
        if k == "alpha1" and has_c:
            raise ParameterError(
                f"assume alpha1 = {v!r}: with an angle of repose, alpha1 = c beta / alpha follows from beta; assume beta"
            )
        assumed[k] = v
    return assumed


def measurement_vector(inp: Inputs) -> Vector:
    """The measurement vector ``m``, its covariance and its groups, in the order of the inputs.

    Each measurement is a named entry with its variance; the flow points and the waiting times'
    mean and variance form groups (one line of each error budget). The waiting times' mean and
    variance are correlated (their covariance from :class:`~.noise.WaitingTimes`); their rate is
    ``waiting_rpm`` or, when not given, ``stop_rpm`` itself. The assumed parameters enter as
    exact entries: columns of the Jacobian, without variance.
    """
    m: dict[str, float] = {}
    var: dict[str, float] = {}
    groups: dict[str, list[str]] = {}

    def add(name: str, x: Measured, group: str | None = None) -> None:
        m[name] = x.value
        var[name] = x.error**2
        groups.setdefault(group or name, []).append(name)

    for x, name in ((inp.th_max, "theta_max"), (inp.th_rep, "theta_repose"), (inp.th_stop, "theta_stop")):
        if x is not None:
            add(name, x)
    if inp.s_rpm is not None:
        add("stop_rpm", inp.s_rpm)
    if inp.d_len is not None:
        add("grain_diameter", inp.d_len)
        add("drum_length", inp.l_len)
    for i, pt in enumerate(inp.points):
        add(f"flow_rpm_{i}", pt.rpm, "flow_rpm")
        add(f"flow_angle_{i}", pt.angle, "flow_angle")
    wt, wait_rpm_name = inp.wt, None
    if wt is not None:
        m["waiting_mean"], m["waiting_var"] = wt.mean, wt.raw_variance
        groups["waiting_times"] = ["waiting_mean", "waiting_var"]
        if inp.w_rpm is not None:
            add("waiting_rpm", inp.w_rpm)
            wait_rpm_name = "waiting_rpm"
        else:
            wait_rpm_name = "stop_rpm"  # the same measurement: its error enters both, correlated
    for k, v in inp.assumed.items():
        if not inp.identified[k]:
            m[f"assumed_{k}"] = v  # exact: a column of the Jacobian, no variance
            groups[f"{k} (assumed)"] = [f"assumed_{k}"]
    m_names = list(m)
    cov = np.zeros((len(m_names), len(m_names)))
    idx = {n: i for i, n in enumerate(m_names)}
    for n, v in var.items():
        cov[idx[n], idx[n]] = v
    if wt is not None:
        i, j = idx["waiting_mean"], idx["waiting_var"]
        cov[np.ix_([i, j], [i, j])] = np.asarray(wt.covariance)
    group_idx = {gname: [idx[n] for n in names] for gname, names in groups.items()}
    return Vector(m, var, groups, m_names, cov, group_idx, wait_rpm_name)
