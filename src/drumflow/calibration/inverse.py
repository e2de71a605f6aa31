"""The inverse map: from a drum's measurements to the model's parameters (:func:`calibrate`).

Which measurement fixes which parameter:

==========================  ==============================================================
measurement                 fixes
==========================  ==============================================================
``theta_max``               ``alpha = tan(theta_max)`` (:mod:`.angles`)
``theta_repose``            ``c`` from ``tan(theta_r) = alpha f(c)``, closed form
or ``theta_stop`` + rpm     ``c`` from ``theta_A(c) = theta_stop``, solved on simulations
``grain_diameter``, length  ``rho = 2 d / L``; ``t0 = sqrt(d / g)`` turns rpm and seconds
                            into model units (:class:`drumflow.units.DrumScales`)
continuous-flow angle       ``alpha1 = x cos(theta*) / v*^2``, ``beta = alpha alpha1 / c`` (:mod:`.flow`)
waiting times               ``D0 = omega^2 Var(tau) / (E(tau) + K)`` (:mod:`.noise`)
==========================  ==============================================================

Each parameter has one equation ``r(p, m) = 0``; they are solved in that order (each uses
the ones before; ``c`` and ``alpha1`` together when both a stop angle and a flow are given),
and the errors are propagated by :mod:`.propagation`. The inputs are read by :mod:`._inputs`,
the equations solved by :mod:`._solve`, the error budgets built by :mod:`._budget`. A parameter with no measurement is
*assumed* (the defaults of :class:`drumflow.DrumModel`, noise 0, or ``assume``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..friction import DEFAULT_LAW
from ..units import STANDARD_GRAVITY
from . import _budget, _inputs, _solve
from . import noise as _noise
from ._inputs import ASSUMABLE
from .propagation import implicit_sensitivity, total_sensitivity
from .result import Calibration

__all__ = ["calibrate", "ASSUMABLE", "WHAT_ELSE"]


#: Measurements that could serve beyond those :func:`calibrate` takes (in its notes and the docs).
WHAT_ELSE: tuple[str, ...] = (
    "avalanche duration: the slow phase C -> D lasts O(1/rho) and its velocity scale is "
    "v_r ~ sqrt((sqrt(c) - 1)/alpha1), so the duration in seconds fixes the alpha1 (or beta) scale once "
    "alpha, c, rho and t0 are known; it can replace or check the flow measurement",
    "omega_+ and omega_- (the ends of the hysteresis loop under up-down ramps of the rotation rate): at slow "
    "ramps they approach the end of the avalanche cycle omega_c and the Hopf point omega_H, both close to "
    "omega_r = rho v_r tan(theta_r) with v_r^2 = (sqrt(c) - 1) cos(theta_r) / alpha1, so with alpha, c and rho "
    "known they fix alpha1 (and beta); omega_- lags omega_H by ~sqrt(ramp rate) (delayed Hopf), to be "
    "extrapolated to zero rate",
    "stop angles at two or more rotation rates: the gap theta_r - theta_A depends on alpha1 at fixed c "
    "(theta_A is a function of alpha, c, rho/alpha1 and omega/sqrt(alpha1)), so its rate dependence "
    "separates alpha1 from beta without a flow measurement, weakly",
    "a flow curve (several rotation rates in continuous flow) checks the collisional law beta v^2: "
    "its chi^2 tests the model, not only the value of beta",
)


def calibrate(
    *,
    theta_max=None,
    theta_repose=None,
    theta_stop=None,
    stop_rpm=None,
    grain_diameter=None,
    drum_length=None,
    flow=None,
    waiting=None,
    waiting_rpm=None,
    law: str = DEFAULT_LAW,
    assume: Mapping[str, float] | None = None,
    g=STANDARD_GRAVITY,
) -> Calibration:
    """Estimate ``alpha, alpha1, beta, rho, D0`` from measurements on a drum, with propagated errors.

    Every measurement is optional; each one fixes its parameters (see the module's table),
    and the rest are assumed and say so. Angles are in degrees, rotation rates in rpm,
    lengths in metres (or pint strings), times in seconds; each value may carry its standard
    error as a pair ``(value, error)`` or a :class:`~drumflow.calibration.Measured`.

    * ``alpha = tan(theta_max)``;
    * ``c`` from ``theta_repose`` (the model's ``theta_r = arctan(alpha (2 sqrt(c) - 1) / c)``,
      closed form) or from ``theta_stop`` measured at ``stop_rpm`` (the avalanches' stop angle
      ``theta_A``, which at finite ``rho`` lies off ``theta_r``: solved exactly on simulations);
    * ``rho = 2 d / L`` and ``t0 = sqrt(d / g)``; ``omega = rpm (2 pi / 60) t0``;
    * ``alpha1 = x cos(theta*) / v*^2`` with ``v* = omega / (rho tan theta*)`` from the angle
      ``theta*`` of continuous flow (several points: their inverse-variance weighted mean),
      ``beta = alpha alpha1 / c``; without a flow, ``beta`` is assumed and
      ``alpha1 = c beta / alpha``;
    * ``D0 = omega^2 Var(tau) / (E(tau) + K)`` from the waiting times ``tau`` at ``waiting_rpm``.

    Errors are propagated to first order (the delta method on the implicit equations,
    :mod:`drumflow.calibration.propagation`).

    Parameters
    ----------
    theta_max : float, pair or Measured, optional
        Maximum angle of stability (the angle at which avalanches start), degrees.
    theta_repose : float, pair or Measured, optional
        The model's angle of repose ``theta_r``, degrees: where the sliding states end, the
        angle of the slowest continuous flow (the steady flow reaches ``theta_r`` at the fold).
        Not the angle after avalanches (that is ``theta_stop``). Not with ``theta_stop``.
    theta_stop : float, pair or Measured, optional
        The mean angle after avalanches (stop angle), degrees, measured at ``stop_rpm``.
    stop_rpm : float, pair or Measured, optional
        The rotation rate of the ``theta_stop`` measurement, rpm.
    grain_diameter : float, str, pair or Measured, optional
        ``d``, the thickness of a flowing layer (about a grain diameter): metres or ``"1 mm"``.
    drum_length : float, str, pair or Measured, optional
        ``L``, the length of the free surface (the drum's diameter when half full).
    flow : FlowPoint, pair (rpm, angle) or sequence of them, optional
        Continuous flow: rotation rate (rpm) and mean surface angle (degrees).
    waiting : WaitingTimes or array of float, optional
        Waiting times between avalanches (stop to next start), seconds.
    waiting_rpm : float, pair or Measured, optional
        The rotation rate of the waiting times (default ``stop_rpm``, the same measurement).
    law : {"paper", "exponential"}
        The friction law.
    assume : mapping, optional
        Values for the parameters that are not identified (:data:`ASSUMABLE`: the model's
        defaults and ``D0 = 0``). Assuming an identified parameter is refused.
    g : float or str
        Gravity (m/s², or a pint string), default standard gravity.

    Returns
    -------
    Calibration
        The estimates with their errors, covariance, statuses, checks and notes.

    Raises
    ------
    drumflow.ParameterError
        One line naming the input: an angle outside ``(0, 90)`` degrees, ``theta_repose`` or
        ``theta_stop`` not below ``theta_max`` (``c <= 1``), both of them, a rate measurement
        without the geometry, a flow without an angle of repose or stop angle, a flow that is
        not a stable steady flow of the calibrated model, ...

    Examples
    --------
    >>> cal = calibrate(theta_max=45.0, theta_repose=36.87)
    >>> round(cal["alpha"].value, 6), round(cal["alpha1"].value, 3), cal["beta"].status
    (1.0, 2.0, 'assumed')
    """
    inp = _inputs.read_inputs(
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
    )
    vec = _inputs.measurement_vector(inp)
    rates = _inputs.Rates(inp.g)
    fit = _solve.FlowFit(inp, vec, rates)

    # solve, in order: alpha and rho, then c and alpha1, then D0 (with its feedback on c)
    p = _solve.solve_alpha_rho(inp, vec)
    omega_s = rates.omega_of(vec.m["stop_rpm"], vec.m["grain_diameter"]) if inp.s_rpm is not None else None
    _solve.solve_c_alpha1(inp, vec, fit, p, omega_s)
    model = _solve.model_of(p, inp.law)  # c > 1 check
    model, m1, omega_w = _solve.solve_d0(inp, vec, rates, fit, p, model, omega_s)
    checks = _solve.solution_checks(inp, vec, rates, model, p, m1)

    # the errors: implicit equations, then the reported quantities
    eqs = _budget.repose_equations(inp, vec, rates, m1) + _budget.rate_equations(inp, vec, rates, fit)
    p_names, S = implicit_sensitivity(eqs, p, vec.m, vec.names)
    quantities, units, check_quantities = _budget.quantities(inp, vec, rates)
    G = total_sensitivity(quantities, p, vec.m, p_names, S, vec.names)
    cov_q = G @ vec.cov @ G.T
    estimates, jac = _budget.estimates(inp, vec, eqs, quantities, units, p, G, cov_q)

    if inp.wt is not None:
        _waiting_checks(inp, vec, rates, model, p, omega_w, check_quantities, p_names, S, checks)
    if len(inp.points) > 1:
        _flow_curve_checks(inp, vec, fit, p, checks)
    notes = _notes(
        inp.identified, inp.assumed, inp.th_rep, inp.th_stop, inp.s_rpm, omega_s, inp.points, inp.wt, checks, inp.law
    )
    return Calibration(
        estimates=tuple(estimates),
        covariance=cov_q,
        law=inp.law,
        repose_source="theta_repose" if inp.th_rep else ("theta_stop" if inp.th_stop else None),
        measurements=_measurement_record(inp, vec),
        jacobian=jac,
        checks=checks,
        notes=tuple(notes),
        scales=inp.scales,
    )


# -------------------------------------------------------------------- inputs


# -------------------------------------------------------------------- the flow


# -------------------------------------------------------------------- solve, in order


# -------------------------------------------------------------------- the equations, for the errors


# -------------------------------------------------------------------- reported quantities


# -------------------------------------------------------------------- checks and the record
def _waiting_checks(
    inp: _inputs.Inputs,
    vec: _inputs.Vector,
    rates: _inputs.Rates,
    model,
    p,
    omega_w,
    check_quantities,
    p_names,
    S,
    checks,
):
    """Add the waiting times' checks: ``K``, the correction it makes to ``D0``, and the mean time.

    ``K`` and the factor ``1 / (1 + K / E(tau))`` it puts on the uncorrected ``omega^2 Var/E``;
    the noise ratio; and the model's mean waiting time ``(theta_m - theta_A) / omega`` with its
    propagated error, against the measured mean (a z-score: the angles and times must agree).
    """
    wt, m, cov = inp.wt, vec.m, vec.cov
    k = _solve.stop_variance(model.alpha, model.alpha1, model.beta, model.rho, inp.law, omega_w)
    t0 = rates.t0_of(m["grain_diameter"])
    checks["K_model_time"] = k
    checks["D0_uncorrected"] = _noise.d0_from_waiting(wt.mean / t0, wt.variance / t0**2, omega_w)
    checks["D0_correction_factor"] = 1.0 / (1.0 + k / (wt.mean / t0))
    checks["noise_ratio"] = model.noise_ratio(omega_w, p["D0"])
    gc = total_sensitivity(check_quantities, p, m, p_names, S, vec.names)[0]
    pred, pred_se = check_quantities[0].value(p, m), math.sqrt(max(float(gc @ cov @ gc), 0.0))
    checks["waiting_mean_s"] = wt.mean
    checks["waiting_mean_model_s"] = pred
    checks["waiting_mean_model_error_s"] = pred_se
    # the measured mean's own error is taken apart from the model's (they are nearly independent)
    checks["waiting_mean_z"] = (wt.mean - pred) / math.hypot(pred_se, math.sqrt(wt.covariance[0][0]))


def _flow_curve_checks(inp: _inputs.Inputs, vec: _inputs.Vector, fit: _solve.FlowFit, p, checks) -> None:
    """Add the flow curve's checks: each point's ``alpha1`` and, with errors on all, their chi^2.

    Several flow points test the collisional law: their ``alpha1`` must agree, and the weighted
    chi^2 about the mean (``n - 1`` degrees of freedom) says whether they do.
    """
    points, var = inp.points, vec.var
    a1 = fit.alpha1_points(p, vec.m)
    if all(var[f"flow_angle_{i}"] > 0 or var[f"flow_rpm_{i}"] > 0 for i in range(len(points))):
        chi2 = float(sum(w * (a - p["alpha1"]) ** 2 for w, a in zip(fit.weights, a1, strict=True)))
        checks["flow_chi2"] = chi2
        checks["flow_dof"] = len(points) - 1
    checks["flow_alpha1_points"] = ", ".join(f"{a:.6g}" for a in a1)


def _measurement_record(inp: _inputs.Inputs, vec: _inputs.Vector) -> dict[str, dict]:
    """The measurements as the result records them: each value with its error, and the assumptions.

    The waiting times are recorded as their summary, with the name of the rate they were
    measured at; each assumed parameter as an exact value (error 0).
    """
    meas = {n: {"value": vec.m[n], "error": math.sqrt(vec.var[n])} for n in vec.var}
    if inp.wt is not None:
        meas["waiting_times"] = {**inp.wt.to_dict(), "rpm_from": vec.wait_rpm_name}
    for k, v in inp.assumed.items():
        if not inp.identified[k]:
            meas[f"assumed_{k}"] = {"value": v, "error": 0.0}
    return meas


def _notes(identified, assumed, th_rep, th_stop, s_rpm, omega_s, points, wt, checks, law) -> list[str]:
    notes = []
    if th_rep is not None:
        notes.append(
            "c from theta_repose, read as the model's angle of repose theta_r (closed form); avalanches stop "
            "off theta_r at a finite rotation rate: if the angle was read after avalanches, give it as theta_stop with stop_rpm"
        )
    elif th_stop is not None:
        notes.append(
            f"c from theta_stop at {s_rpm.value:.6g} rpm (omega = {omega_s:.6g}): exact inversion of the stop angle "
            "theta_A of simulated noise-free avalanches (stop_gap_deg = theta_r - theta_stop)"
        )
    if not identified["alpha"]:
        notes.append(f"alpha not identified (no theta_max): assumed {assumed['alpha']:g}")
    if not identified["c"]:
        notes.append(
            f"c not identified (no angle of repose): alpha1 = {assumed['alpha1']:g} and beta = {assumed['beta']:g} "
            "assumed, c = alpha alpha1 / beta derived"
        )
    elif not points:
        notes.append(
            f"beta not identified (no continuous-flow measurement): the angles fix c = alpha alpha1 / beta, not the "
            f"split (theta_m and theta_r do not change when v is rescaled); beta = {assumed['beta']:g} assumed, "
            "alpha1 = c beta / alpha derived and proportional to it"
        )
        if th_stop is not None:
            notes.append(
                "with theta_stop, c also depends weakly on the assumed beta (the stop-angle gap depends on alpha1)"
            )
    if not identified["rho"]:
        notes.append(f"rho not identified (no geometry): assumed {assumed['rho']:g}")
    if wt is None:
        notes.append(f"D0 not identified (no waiting times): assumed {assumed['D0']:g}")
    else:
        notes.append(
            "D0 from the spread of the waiting times, corrected for the stop-angle jitter K "
            f"(factor {checks['D0_correction_factor']:.4g} on omega^2 Var/E); first order in D0"
        )
        if th_stop is not None:
            notes.append(
                "the noise lowers the mean stop angle by D0 M1 (checks: stop_angle_noise_shift_deg); the inversion "
                "solves theta_A(c) = theta_stop - D0 M1, to first order in D0"
            )
        if abs(checks["waiting_mean_z"]) > 3:
            notes.append(
                f"the mean waiting time is {checks['waiting_mean_z']:.3g} standard errors off the model's "
                "(theta_m - theta_A)/omega: the angles and the waiting times disagree"
            )
        from ..model import NOISE_RATIO_LIMIT

        if checks["noise_ratio"] > NOISE_RATIO_LIMIT:
            notes.append(
                f"noise_ratio {checks['noise_ratio']:.3g}: the noise swamps the stick-slip cycle, D0 is unreliable"
            )
    if "flow_chi2" in checks and checks["flow_dof"] > 0:
        from scipy.stats import chi2

        pval = float(chi2.sf(checks["flow_chi2"], checks["flow_dof"]))
        checks["flow_p_value"] = pval
        if pval < 1e-3:
            notes.append(
                f"the flow points disagree on alpha1 (chi^2 p = {pval:.2g}): the collisional law does not fit them"
            )
    if law != "paper":
        notes.append(f"friction law {law!r}")
    notes.extend("what else can serve: " + w for w in WHAT_ELSE)
    return notes
