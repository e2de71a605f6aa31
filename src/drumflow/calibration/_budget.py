"""The calibration's error propagation: its implicit equations, reported quantities and estimates.

The equations ``r(p, m) = 0`` of the solved parameters (:func:`repose_equations`,
:func:`rate_equations`) give the sensitivities ``dp/dm`` by the implicit function theorem
(:mod:`.propagation`); the reported quantities (:func:`quantities`) are functions of ``p`` and
``m``; :func:`estimates` turns their propagated covariance into one
:class:`~.result.Estimate` each, with its status, the measurements that fix it and its error
budget.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import ParameterError
from . import angles as _angles
from ._inputs import Inputs, Rates, Vector
from ._solve import FlowFit, beta_of, stop_variance
from .propagation import Equation, Quantity, error_budget
from .result import Estimate


def repose_equations(inp: Inputs, vec: Vector, rates: Rates, m1: float) -> list[Equation]:
    """The implicit equations ``r(p, m) = 0`` of ``alpha`` and ``c``, for the error propagation.

    ``alpha`` from ``theta_max`` (or its assumption); ``c`` from the angle of repose, the stop
    angle (with the noise's shift ``D0 M1``, ``M1`` held at its value at the solution) or
    ``c beta = alpha alpha1`` with the assumed ``beta``.
    """
    law = inp.law

    def stop_residual(pp, mm) -> float:
        a1 = pp["alpha1"]
        th_a = _angles._stop_angle(
            pp["alpha"],
            a1,
            pp["alpha"] * a1 / pp["c"],
            pp["rho"],
            law,
            rates.omega_of(mm["stop_rpm"], mm["grain_diameter"]),
        )
        if math.isnan(th_a):
            raise ParameterError("the stop angle is undefined next to the solution (continuous flow)")
        # M1 is held at its value at the solution: its own change with the parameters is of order
        # D0 M1 times their relative errors, far below the errors of theta_stop
        return th_a + pp["D0"] * m1 - math.radians(mm["theta_stop"])

    eqs: list[Equation] = []
    if inp.th_max is not None:
        eqs.append(
            Equation(
                "alpha",
                lambda pp, mm: math.atan(pp["alpha"]) - math.radians(mm["theta_max"]),
                ("alpha",),
                ("theta_max",),
            )
        )
    else:
        eqs.append(Equation("alpha", lambda pp, mm: pp["alpha"] - mm["assumed_alpha"], ("alpha",), ("assumed_alpha",)))
    if inp.th_rep is not None:
        eqs.append(
            Equation(
                "c",
                lambda pp, mm: _angles.theta_repose(pp["alpha"], pp["c"], law) - math.radians(mm["theta_repose"]),
                ("alpha", "c"),
                ("theta_repose",),
            )
        )
    elif inp.th_stop is not None:
        eqs.append(
            Equation(
                "c",
                stop_residual,
                ("alpha", "c", "alpha1", "rho") + (("D0",) if m1 else ()),
                ("theta_stop", "stop_rpm", "grain_diameter"),
            )
        )
    else:
        eqs.append(
            Equation(
                "c",
                lambda pp, mm: pp["c"] * mm["assumed_beta"] - pp["alpha"] * pp["alpha1"],
                ("alpha", "c", "alpha1"),
                ("assumed_beta",),
            )
        )
    return eqs


def rate_equations(inp: Inputs, vec: Vector, rates: Rates, fit: FlowFit) -> list[Equation]:
    """The implicit equations of ``alpha1``, ``rho`` and ``D0``, for the error propagation.

    ``alpha1`` from the flow's weighted mean (or ``alpha1 alpha = c beta``, or its assumption);
    ``rho = 2 d / L`` (or assumed); ``D0 (E(tau)/t0 + K) = omega^2 Var_true(tau) / t0^2``,
    the waiting times' variance less the timing error's (or assumed).
    """
    law, wt, wait_rpm_name, points = inp.law, inp.wt, vec.wait_rpm_name, inp.points
    eqs: list[Equation] = []
    if points:
        flow_m = tuple(n for i in range(len(points)) for n in (f"flow_angle_{i}", f"flow_rpm_{i}")) + (
            "grain_diameter",
        )
        eqs.append(
            Equation(
                "alpha1", lambda pp, mm: pp["alpha1"] - fit.alpha1(pp, mm), ("alpha", "c", "rho", "alpha1"), flow_m
            )
        )
    elif inp.has_c:
        eqs.append(
            Equation(
                "alpha1",
                lambda pp, mm: pp["alpha1"] * pp["alpha"] - pp["c"] * mm["assumed_beta"],
                ("alpha", "c", "alpha1"),
                ("assumed_beta",),
            )
        )
    else:
        eqs.append(
            Equation("alpha1", lambda pp, mm: pp["alpha1"] - mm["assumed_alpha1"], ("alpha1",), ("assumed_alpha1",))
        )
    if inp.scales is not None:
        eqs.append(
            Equation(
                "rho",
                lambda pp, mm: pp["rho"] - 2.0 * mm["grain_diameter"] / mm["drum_length"],
                ("rho",),
                ("grain_diameter", "drum_length"),
            )
        )
    else:
        eqs.append(Equation("rho", lambda pp, mm: pp["rho"] - mm["assumed_rho"], ("rho",), ("assumed_rho",)))
    if wt is not None:

        def d0_residual(pp, mm) -> float:
            d = mm["grain_diameter"]
            t0 = rates.t0_of(d)
            w = rates.omega_of(mm[wait_rpm_name], d)
            kk = stop_variance(pp["alpha"], pp["alpha1"], pp["alpha"] * pp["alpha1"] / pp["c"], pp["rho"], law, w)
            v_true = mm["waiting_var"] - wt.timing_error**2
            return pp["D0"] * (mm["waiting_mean"] / t0 + kk) - w * w * v_true / t0**2

        eqs.append(
            Equation(
                "D0",
                d0_residual,
                ("alpha", "c", "alpha1", "rho", "D0"),
                ("waiting_mean", "waiting_var", wait_rpm_name, "grain_diameter"),
            )
        )
    else:
        eqs.append(Equation("D0", lambda pp, mm: pp["D0"] - mm["assumed_D0"], ("D0",), ("assumed_D0",)))
    return eqs


def quantities(inp: Inputs, vec: Vector, rates: Rates) -> tuple[list[Quantity], dict[str, str], list[Quantity]]:
    """The reported quantities, their units, and the check quantities (not estimates).

    The parameters themselves, ``c`` and the model's angle of repose in degrees; with a stop
    angle, the gap ``theta_r - theta_stop``; with waiting times, ``D0`` in SI units and, as a
    check of the angles against the times, the model's mean waiting time
    ``(theta_m - theta_A) / omega`` in seconds. An assumed ``beta`` is reported as the
    assumption itself (``alpha alpha1 / c`` would carry rounding).
    """
    law, wait_rpm_name = inp.law, vec.wait_rpm_name
    quantities = [
        Quantity("alpha", lambda pp, mm: pp["alpha"], ("alpha",)),
        Quantity("alpha1", lambda pp, mm: pp["alpha1"], ("alpha1",)),
        # an assumed beta is the assumption itself (alpha alpha1 / c would carry rounding)
        Quantity("beta", lambda pp, mm: beta_of(pp), ("alpha", "alpha1", "c"))
        if inp.points
        else Quantity("beta", lambda pp, mm: mm["assumed_beta"], (), ("assumed_beta",)),
        Quantity("rho", lambda pp, mm: pp["rho"], ("rho",)),
        Quantity("D0", lambda pp, mm: pp["D0"], ("D0",)),
        Quantity("c", lambda pp, mm: pp["c"], ("c",)),
        Quantity(
            "theta_r_deg", lambda pp, mm: math.degrees(_angles.theta_repose(pp["alpha"], pp["c"], law)), ("alpha", "c")
        ),
    ]
    units = {"theta_r_deg": "degree"}
    check_quantities: list[Quantity] = []
    if inp.th_stop is not None:
        quantities.append(
            Quantity(
                "stop_gap_deg",
                lambda pp, mm: math.degrees(_angles.theta_repose(pp["alpha"], pp["c"], law)) - mm["theta_stop"],
                ("alpha", "c"),
                ("theta_stop",),
            )
        )
        units["stop_gap_deg"] = "degree"
    if inp.wt is not None:
        quantities.append(
            Quantity("D0_si", lambda pp, mm: pp["D0"] / rates.t0_of(mm["grain_diameter"]), ("D0",), ("grain_diameter",))
        )
        units["D0_si"] = "rad**2/s"

        def mean_waiting_model(pp, mm) -> float:
            d = mm["grain_diameter"]
            w = rates.omega_of(mm[wait_rpm_name], d)
            th_a = _angles._stop_angle(
                pp["alpha"], pp["alpha1"], pp["alpha"] * pp["alpha1"] / pp["c"], pp["rho"], law, w
            )
            return (math.atan(pp["alpha"]) - th_a) / w * rates.t0_of(d)

        # the model's mean waiting time, (theta_m - theta_A) / omega: not an estimate, a check of the angles
        check_quantities.append(
            Quantity(
                "waiting_mean_model_s",
                mean_waiting_model,
                ("alpha", "c", "alpha1", "rho"),
                (wait_rpm_name, "grain_diameter"),
            )
        )
    return quantities, units, check_quantities


def _statuses(inp: Inputs) -> tuple[dict[str, str], dict[str, str]]:
    """Each reported quantity's status (identified, derived or assumed) and its one-line note.

    A quantity of identified parameters only is identified; one that needs an assumed one is
    derived; one with no measurement at all is assumed.
    """
    identified, points, has_c = inp.identified, inp.points, inp.has_c
    status = {
        "alpha": "identified" if identified["alpha"] else "assumed",
        "rho": "identified" if identified["rho"] else "assumed",
        "c": "identified" if has_c else ("derived" if identified["alpha"] else "assumed"),
        "alpha1": "identified" if points else ("derived" if has_c else "assumed"),
        "beta": "identified" if points else "assumed",
        "D0": "identified" if inp.wt is not None else "assumed",
    }
    # a quantity of identified parameters only is identified; one that needs an assumed one is derived
    status["theta_r_deg"] = "identified" if has_c and identified["alpha"] else ("derived" if has_c else status["c"])
    status["stop_gap_deg"] = status["theta_r_deg"]
    status["D0_si"] = status["D0"]
    notes_of = {
        "alpha": "tan(theta_max)" if identified["alpha"] else "assumed (no theta_max)",
        "alpha1": {
            "identified": "from the continuous flow: x cos(theta*) / v*^2",
            "derived": "c beta / alpha with the assumed beta",
            "assumed": "assumed (no angle of repose and no flow)",
        }[status["alpha1"]],
        "beta": "alpha alpha1 / c" if points else "assumed (no flow measurement): not identified",
        "rho": "2 d / L" if identified["rho"] else "assumed (no geometry)",
        "D0": "omega^2 Var(tau) / (E(tau) + K), model units" if inp.wt is not None else "assumed (no waiting times)",
        "c": "alpha alpha1 / beta",
        "theta_r_deg": "the model's angle of repose arctan(alpha f(c))",
        "stop_gap_deg": "theta_r - theta_stop at stop_rpm",
        "D0_si": "D0 / t0",
    }
    return status, notes_of


def _dependencies(eqs: list[Equation]) -> dict[str, set[str]]:
    """The measurements each parameter depends on, structurally.

    Its equation's measurements and, through the parameters that equation involves, theirs:
    the sparsity of ``-A^-1 B``, free of rounding (a transitive closure over the equations).
    """
    deps = {e.param: set(e.measurements) for e in eqs}
    changed = True
    while changed:
        changed = False
        for e in eqs:
            new = deps[e.param].union(*(deps[q] for q in e.params if q != e.param))
            if new != deps[e.param]:
                deps[e.param], changed = new, True
    return deps


def estimates(
    inp: Inputs, vec: Vector, eqs, quantities, units, p, G: np.ndarray, cov_q: np.ndarray
) -> tuple[list[Estimate], dict[str, dict[str, float]]]:
    """The :class:`~.result.Estimate` of each quantity and its Jacobian row (the non-zero entries).

    Each estimate carries its value, its standard error (from the propagated covariance), its
    status and note, the groups of measurements that fix it (structurally, from
    :func:`_dependencies`) and its error budget over those groups.
    """
    status, notes_of = _statuses(inp)
    deps = _dependencies(eqs)
    measured_groups = {k: v for k, v in vec.group_idx.items()}
    group_of = {n: gname for gname, names in vec.groups.items() for n in names}
    estimates = []
    jac: dict[str, dict[str, float]] = {}
    for i, q in enumerate(quantities):
        gi = G[i]
        budget = error_budget(gi, vec.cov, measured_groups)
        needs = set(q.measurements).union(*(deps[n] for n in q.params))
        fixed = tuple(dict.fromkeys(group_of[n] for n in vec.names if n in needs))
        value = q.value(p, vec.m)
        estimates.append(
            Estimate(
                name=q.name,
                value=float(value),
                error=float(math.sqrt(max(cov_q[i, i], 0.0))),
                status=status[q.name],
                fixed_by=fixed,
                budget=budget,
                unit=units.get(q.name, "model"),
                note=notes_of[q.name],
            )
        )
        jac[q.name] = {n: float(gi[j]) for j, n in enumerate(vec.names) if gi[j] != 0}
    return estimates, jac
