"""Everything for ``drumflow steady``: :func:`analyse_steady` and its :class:`SteadyResult`.

The driver runs the branch, the Hopf point, the flow exponent and the bifurcation diagram on
the grids of the command and holds them with their JSON contract (:meth:`SteadyResult.to_dict`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...model import DrumModel, ParameterError
from .._checks import check_model as _check_model
from .bifurcation import BifurcationDiagram, bifurcation_diagram
from .branch import SteadyBranch, steady_branch
from .flow import FlowExponent, flow_exponent
from .hopf import HopfPoint, hopf_point


@dataclass(frozen=True, eq=False)
class SteadyResult:
    """Steady continuous flow: branch, Hopf point, flow exponent, bifurcation diagram.

    See :meth:`to_dict` for the JSON contract.

    Parameters
    ----------
    model : DrumModel
        The parameters.
    branch : SteadyBranch
        The steady states (:func:`steady_branch`).
    hopf : HopfPoint
        The Hopf point (:func:`hopf_point`).
    flow : FlowExponent
        The flow curve near ``theta_r`` (:func:`flow_exponent`).
    diagram : BifurcationDiagram
        Steady flow and cycles against ``omega`` (:func:`bifurcation_diagram`).
    quick : bool
        Whether the reduced grids of ``analyse_steady(quick=True)`` were used.
    meta : dict
        Provenance (package version, elapsed time).

    Examples
    --------
    >>> r = analyse_steady(quick=True)  # doctest: +SKIP
    >>> r.hopf.hopf_kind  # doctest: +SKIP
    'subcritical'

    (Skipped: the full analysis runs many simulations, a minute or more; the parts are
    shown in the examples of :func:`hopf_point`, :func:`flow_exponent` and
    :func:`bifurcation_diagram`.)
    """

    model: DrumModel
    branch: SteadyBranch
    hopf: HopfPoint
    flow: FlowExponent
    diagram: BifurcationDiagram
    quick: bool
    meta: dict = field(default_factory=dict)

    @property
    def omega_cycle_end(self) -> float:
        """Largest fixed drive at which a run from rest still stops.

        Examples
        --------
        >>> m = DrumModel()
        >>> res = SteadyResult(m, steady_branch(m, [3e-4, 6e-4]), hopf_point(m), flow_exponent(m),
        ...                    bifurcation_diagram(m, [3e-4, 6e-4], unstable=False), quick=True)

        >>> round(res.omega_cycle_end, 10)
        0.0004741227
        """
        return self.diagram.omega_cycle_end

    @property
    def window(self) -> tuple[float, float] | None:
        """The bistable window ``(omega_hopf, omega_cycle_end)`` or None.

        Examples
        --------
        >>> m = DrumModel()
        >>> res = SteadyResult(m, steady_branch(m, [3e-4, 6e-4]), hopf_point(m), flow_exponent(m),
        ...                    bifurcation_diagram(m, [3e-4, 6e-4], unstable=False), quick=True)

        >>> lo, hi = res.window
        >>> round(hi - lo, 10)
        1.511e-07
        """
        return self.diagram.window

    def to_dict(self) -> dict:
        """JSON-ready dictionary.

        Keys: ``omega_hopf, theta_hopf, v_hopf, hopf_frequency, hopf_period, hopf_det,
        hopf_trace_slope, hopf_on_rising_branch, omega_r_minus_hopf, lyapunov_coefficient,
        hopf_kind, flow_exponent, flow_exponent_stderr, flow_prefactor,
        flow_prefactor_theory, flow_window, omega_cycle_end, omega_cycle_end_uncertainty
        (absolute, from :func:`drumflow.analysis.slowdown.omega_c`), coexistence_window,
        coexistence_width, omega_r, omega_m, theta_r, v_r, branch_omega, branch_theta,
        branch_v, branch_stable, branch_rising, branch_trace, branch_det, diagram,
        model, quick``.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> m = DrumModel()
        >>> res = SteadyResult(m, steady_branch(m, [3e-4, 6e-4]), hopf_point(m), flow_exponent(m),
        ...                    bifurcation_diagram(m, [3e-4, 6e-4], unstable=False), quick=True)

        >>> res.to_dict()["hopf_kind"]
        'subcritical'
        """
        h, f, d, b = self.hopf, self.flow, self.diagram, self.branch
        return {
            "omega_hopf": h.omega_hopf,
            "theta_hopf": h.theta_hopf,
            "v_hopf": h.v_hopf,
            "hopf_frequency": h.frequency,
            "hopf_period": h.period,
            "hopf_det": h.det,
            "hopf_trace_slope": h.trace_slope,
            "hopf_on_rising_branch": h.on_rising_branch,
            "omega_r_minus_hopf": h.omega_r_minus_hopf,
            "lyapunov_coefficient": h.lyapunov_coefficient,
            "hopf_kind": h.hopf_kind,
            "flow_exponent": f.exponent,
            "flow_exponent_stderr": f.stderr,
            "flow_prefactor": f.prefactor,
            "flow_prefactor_theory": f.prefactor_theory,
            "flow_window": [float(f.delta[0]), float(f.delta[-1])],
            "omega_cycle_end": d.omega_cycle_end,
            "omega_cycle_end_uncertainty": self.meta.get("cycle_end_uncertainty"),
            "coexistence_window": None if d.window is None else list(d.window),
            "coexistence_width": 0.0 if d.window is None else d.window[1] - d.window[0],
            "omega_r": self.model.omega_r,
            "omega_m": self.model.omega_m,
            "theta_r": self.model.theta_r,
            "v_r": self.model.v_r,
            "branch_omega": b.omega.tolist(),
            "branch_theta": b.theta.tolist(),
            "branch_v": b.v.tolist(),
            "branch_stable": b.stable.tolist(),
            "branch_rising": b.rising.tolist(),
            "branch_trace": b.trace.tolist(),
            "branch_det": b.det.tolist(),
            "diagram": d.to_dict(),
            "model": self.model.params(),
            "quick": self.quick,
        }


def analyse_steady(model: DrumModel | None = None, quick: bool = False) -> SteadyResult:
    """Compute the steady branch, the Hopf point, the flow exponent and the bifurcation diagram.

    Parameters
    ----------
    model : DrumModel, optional
        Parameters (the paper's defaults if omitted).
    quick : bool
        Fewer drives in the diagram and branch. The end of the cycle is
        :func:`drumflow.analysis.slowdown.omega_c` either way (the same number as
        ``drumflow slowdown``, to its uncertainty of about ``2e-16``).

    Returns
    -------
    SteadyResult
        The branch, the Hopf point, the flow exponent and the diagram.

    Raises
    ------
    ParameterError
        If ``model`` is not a DrumModel or ``quick`` not a bool.

    Examples
    --------
    >>> res = analyse_steady(quick=True)  # doctest: +SKIP
    >>> res.hopf.hopf_kind, res.to_dict()["flow_exponent"] < 0.5  # doctest: +SKIP
    ('subcritical', True)

    (Skipped: a few seconds, the runs of the bifurcation diagram; a smaller
    :class:`SteadyResult` is built in the examples of its methods.)
    """
    model = _check_model(model)
    if not isinstance(quick, (bool, np.bool_)):
        raise ParameterError(f"quick = {quick!r} must be True or False")
    hopf = hopf_point(model)
    flow = flow_exponent(model, n=13 if quick else 25)
    lo_w, hi_w = 0.2 * model.omega_r, 1.2 * model.omega_m
    n_branch = 120 if quick else 600
    w_branch = np.unique(
        np.concatenate(
            [
                np.geomspace(lo_w, hi_w, n_branch),
                # resolve the Hopf point and the window, both O(omega_r - omega_hopf) wide
                hopf.omega_hopf + np.linspace(-1, 1, 41 if quick else 201) * 5.0 * max(hopf.omega_r_minus_hopf, 1e-12),
            ]
        )
    )
    branch = steady_branch(model, w_branch)
    # the end of the cycle: the one omega_c of the package (slowdown.omega_c), to ~2e-16
    from ..slowdown import omega_c as _omega_c

    crit = _omega_c(model)
    oc = crit.omega_c
    n_diag = 12 if quick else 40
    w_diag = np.concatenate(
        [
            np.linspace(lo_w, hi_w, n_diag),
            hopf.omega_hopf + np.linspace(-3, 3, 7 if quick else 25) * max(oc - hopf.omega_hopf, 1e-8),
        ]
    )
    diagram = bifurcation_diagram(
        model, w_diag, omega_hopf=hopf.omega_hopf, omega_cycle_end=oc, dense=4 if quick else 16
    )
    return SteadyResult(
        model=model,
        branch=branch,
        hopf=hopf,
        flow=flow,
        diagram=diagram,
        quick=bool(quick),
        meta={"cycle_end_uncertainty": crit.uncertainty},
    )
