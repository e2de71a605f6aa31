"""The calibration's equations solved in order: ``alpha`` and ``rho``, then ``c`` and ``alpha1``, then ``D0``.

Each parameter has one equation ``r(p, m) = 0`` and uses the ones before it; ``c`` and
``alpha1`` are solved together when both a stop angle and a flow are given
(:class:`FlowFit` holds the flow points' weighted mean), and a stop angle with waiting
times closes a short fixed point on ``c`` and ``D0`` (:func:`solve_d0`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..model import DrumModel, ParameterError
from . import angles as _angles
from . import flow as _flow
from . import noise as _noise
from ._inputs import Inputs, Rates, Vector


@lru_cache(maxsize=256)
def stop_shift(alpha: float, alpha1: float, beta: float, rho: float, law: str, omega: float) -> float:
    m = DrumModel(alpha=alpha, alpha1=alpha1, beta=beta, rho=rho, law=law)
    return _noise.stop_angle_shift(m, omega)


@lru_cache(maxsize=4096)
def stop_variance(alpha: float, alpha1: float, beta: float, rho: float, law: str, omega: float) -> float:
    m = DrumModel(alpha=alpha, alpha1=alpha1, beta=beta, rho=rho, law=law)
    return _noise.stop_angle_variance(m, omega)


def beta_of(p) -> float:
    return p["alpha"] * p["alpha1"] / p["c"]


def model_of(p, law: str) -> DrumModel:
    return DrumModel(alpha=p["alpha"], alpha1=p["alpha1"], beta=beta_of(p), rho=p["rho"], law=law)


class FlowFit:
    """``alpha1`` from the continuous-flow points: each point's closed form and their weighted mean.

    Each point gives ``alpha1 = x cos(theta*) / v*^2`` (:func:`.flow.alpha1_from_flow`) at the
    current ``alpha, c, rho``; the points are combined with inverse-variance weights computed
    once, at the first estimate (:meth:`set_weights`), and held fixed from then on, so that the
    mean is a smooth function of the parameters and measurements for the error propagation.
    """

    def __init__(self, inp: Inputs, vec: Vector, rates: Rates) -> None:
        self.points, self.law, self.vec, self.rates = inp.points, inp.law, vec, rates
        self.weights: list[float] = []

    def alpha1_points(self, p, mm) -> list[float]:
        return [
            _flow.alpha1_from_flow(
                math.radians(mm[f"flow_angle_{i}"]),
                self.rates.omega_of(mm[f"flow_rpm_{i}"], mm["grain_diameter"]),
                p["alpha"],
                p["c"],
                p["rho"],
                self.law,
            )
            for i in range(len(self.points))
        ]

    def alpha1(self, p, mm) -> float:
        a = self.alpha1_points(p, mm)
        w = self.weights or [1.0] * len(a)
        return float(np.dot(w, a) / np.sum(w))

    def set_weights(self, p) -> None:
        """Inverse variances of each point's alpha1 (its own angle and rpm errors), at ``p``; fixed from then on."""
        m, var = self.vec.m, self.vec.var
        self.weights.clear()
        vs = []
        for i in range(len(self.points)):
            v = 0.0
            for name in (f"flow_angle_{i}", f"flow_rpm_{i}"):
                if var[name] > 0:
                    h = 1e-6 * abs(m[name])
                    up, dn = dict(m), dict(m)
                    up[name] += h
                    dn[name] -= h
                    der = (self.alpha1_points(p, up)[i] - self.alpha1_points(p, dn)[i]) / (2 * h)
                    v += der * der * var[name]
            vs.append(v)
        if all(v > 0 for v in vs):
            self.weights.extend(1.0 / v for v in vs)
        else:
            self.weights.extend([1.0] * len(vs))


def solve_alpha_rho(inp: Inputs, vec: Vector) -> dict[str, float]:
    """The parameters that need no other: ``alpha = tan(theta_max)`` and ``rho = 2 d / L``.

    Either is assumed without its measurement. With an assumed ``alpha``, the angle given for
    ``c`` must still lie below that ``alpha``'s ``theta_max`` (else ``c <= 1``); this is
    checked here, since the measured ``theta_max`` was checked with the inputs.
    """
    m, assumed = vec.m, inp.assumed
    p: dict[str, float] = {}
    p["alpha"] = _angles.alpha_from_theta_max(math.radians(m["theta_max"])) if inp.th_max else assumed["alpha"]
    p["rho"] = inp.scales.rho if inp.scales is not None else assumed["rho"]
    theta_m_deg = math.degrees(math.atan(p["alpha"]))
    for th, name in ((inp.th_rep, "theta_repose"), (inp.th_stop, "theta_stop")):
        if th is not None and not th.value < theta_m_deg:
            raise ParameterError(
                f"{name} = {th.value:.6g} deg must be below theta_max = {theta_m_deg:.6g} deg "
                "(the assumed alpha's): then c > 1"
            )
    return p


def _solve_stop(
    inp: Inputs, fit: FlowFit, p, omega_s: float, theta_target: float, guess: float | None = None
) -> tuple[float, float]:
    """``(c, alpha1)`` with the noise-free stop angle ``theta_A = theta_target`` at ``omega_s``.

    The stop angle of the simulated avalanches is inverted for ``c`` (:func:`.angles.c_from_stop_angle`);
    ``alpha1`` comes along, from the flow at each trial ``c`` when a flow is measured, else
    from the assumed ``beta`` (``alpha1 = c beta / alpha``).
    """
    try:
        if inp.points:
            return _angles.c_from_stop_angle(
                p["alpha"],
                theta_target,
                omega_s,
                p["rho"],
                alpha1_of_c=lambda c: fit.alpha1({**p, "c": c}, fit.vec.m),
                law=inp.law,
                guess=guess,
            )
        return _angles.c_from_stop_angle(
            p["alpha"], theta_target, omega_s, p["rho"], beta=inp.assumed["beta"], law=inp.law, guess=guess
        )
    except ParameterError as err:
        if "omega_creep" not in str(err):
            raise
        # the simulator's message is in model units; say it in the measurement's
        raise ParameterError(
            f"stop_rpm = {inp.s_rpm.value:g}: at this rotation rate the noise-free model creeps in micro-slips "
            f"instead of avalanching (omega = {omega_s:.3g} is below its omega_creep), so it has no stop angle "
            "there; give a stop angle measured at a faster rotation"
        ) from None


def solve_c_alpha1(inp: Inputs, vec: Vector, fit: FlowFit, p, omega_s: float | None) -> None:
    """Set ``p["c"]`` and ``p["alpha1"]``: from the angle of repose, the stop angle, or assumed.

    From ``theta_repose``, ``c`` is the closed-form inverse of ``tan(theta_r) = alpha f(c)`` and
    ``alpha1`` follows from the flow (or ``c beta / alpha`` with the assumed ``beta``). From
    ``theta_stop``, both come from the stop-angle inversion (the flow weights first set at the
    ``c`` the angle would give as a repose angle). Without either, ``alpha1`` and ``beta`` are
    assumed and ``c = alpha alpha1 / beta``.
    """
    m, assumed = vec.m, inp.assumed
    if inp.th_rep is not None:
        p["c"] = _angles.c_from_theta_repose(p["alpha"], math.radians(m["theta_repose"]), inp.law)
        if inp.points:
            fit.set_weights({**p, "alpha1": 0.0})
            p["alpha1"] = fit.alpha1(p, m)
        else:
            p["alpha1"] = p["c"] * assumed["beta"] / p["alpha"]
    elif inp.th_stop is not None:
        if inp.points:
            fit.set_weights({**p, "c": _angles.c_from_theta_repose(p["alpha"], math.radians(m["theta_stop"]), inp.law)})
        p["c"], p["alpha1"] = _solve_stop(inp, fit, p, omega_s, math.radians(m["theta_stop"]))
    else:
        p["alpha1"] = assumed["alpha1"]
        p["c"] = p["alpha"] * assumed["alpha1"] / assumed["beta"]


def _d0_of(inp: Inputs, vec: Vector, rates: Rates, omega_w: float | None, model: DrumModel) -> float:
    """``D0 = omega^2 Var(tau) / (E(tau) + K)`` in model units from the waiting times (or assumed).

    ``K`` is the model's stop-angle variance per unit ``D0`` at the waiting times' rate; the
    model has none where it flows continuously, and waiting times measured there are refused.
    """
    wt, m, name = inp.wt, vec.m, vec.wait_rpm_name
    if wt is None:
        return inp.assumed["D0"]
    t0 = rates.t0_of(m["grain_diameter"])
    try:
        k = stop_variance(model.alpha, model.alpha1, model.beta, model.rho, inp.law, omega_w)
    except ParameterError:
        raise ParameterError(
            f"{name} = {m[name]:.6g} rpm (omega = {omega_w:.6g}): the calibrated model flows "
            "continuously there, so it has no waiting times; they must be measured in the intermittent regime"
        ) from None
    return _noise.d0_from_waiting(wt.mean / t0, wt.variance / t0**2, omega_w, k)


def solve_d0(
    inp: Inputs, vec: Vector, rates: Rates, fit: FlowFit, p, model: DrumModel, omega_s: float | None
) -> tuple[DrumModel, float, float | None]:
    """Set ``p["D0"]`` and, with a stop angle, correct ``c`` for the noise: ``(model, M1, omega_w)``.

    A noisy drum stops lower on average: ``E[theta_A] = theta_A + D0 M1``. The measured stop
    angle is such a mean, so ``theta_A(c) = theta_stop - D0 M1``. ``M1`` is taken at the
    noise-free solution (its change with ``c`` is second order); ``D0`` depends on ``c`` only
    through ``K``, so the fixed point (each step a Brent solve started at the last ``c``)
    converges in two or three steps. ``M1`` is 0 without a stop angle or without noise.
    """
    m = vec.m
    omega_w = None
    if inp.wt is not None:
        omega_w = rates.omega_of(m[vec.wait_rpm_name], m["grain_diameter"])
    p["D0"] = _d0_of(inp, vec, rates, omega_w, model)
    m1 = 0.0
    if inp.th_stop is not None and p["D0"] > 0:
        m1 = stop_shift(model.alpha, model.alpha1, model.beta, model.rho, inp.law, omega_s)
        for _ in range(4):
            c_old = p["c"]
            p["c"], p["alpha1"] = _solve_stop(
                inp, fit, p, omega_s, math.radians(m["theta_stop"]) - p["D0"] * m1, guess=c_old
            )
            model = model_of(p, inp.law)
            p["D0"] = _d0_of(inp, vec, rates, omega_w, model)
            if abs(p["c"] - c_old) <= 1e-11 * c_old:
                break
    return model, m1, omega_w


def solution_checks(inp: Inputs, vec: Vector, rates: Rates, model: DrumModel, p, m1: float) -> dict[str, object]:
    """The first checks of the solution: each flow point a stable steady flow, and the noise's shift.

    Each flow point must be a stable steady flow of the calibrated model at its rate
    (:func:`.flow.check_steady_flow` refuses it otherwise); with a stop angle, the shift of the
    mean stop angle per unit ``D0`` and in degrees are recorded.
    """
    checks: dict[str, object] = {}
    for i, pt in enumerate(inp.points):
        st = _flow.check_steady_flow(
            model, rates.omega_of(pt.rpm.value, vec.m["grain_diameter"]), math.radians(pt.angle.value)
        )
        checks[f"flow_{i}_v"] = st["v"]
        checks[f"flow_{i}_stable"] = "yes (rising branch, trace < 0, det > 0)"
    if inp.th_stop is not None:
        checks["stop_angle_shift_per_D0"] = m1
        checks["stop_angle_noise_shift_deg"] = math.degrees(p["D0"] * m1)
    return checks
