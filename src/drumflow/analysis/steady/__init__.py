"""The continuous-flow branch: steady states, their stability, the Hopf point, the flow curve.

Steady continuous flow (Eq. 5 of the paper) solves ``dv/dt = dtheta/dt = 0``:

    v* = omega / (rho tan theta*),    sin(theta*) = F(theta*, v*).

Its stability is read from the Jacobian of the slip field (:func:`drumflow._equations.jacobian`);
the trace vanishes just on the falling side of the fold ``(theta_r, v_r)``: a Hopf point,
whose first Lyapunov coefficient decides whether it is sub- or supercritical. Near the
fold the branch is the flow curve ``v - v_r ~ (theta - theta_r)^(1/2)`` (Eq. 7). Every
closed form comes from the model (:class:`drumflow.DrumModel`), so any friction law of
:mod:`drumflow.friction` works. See ``docs/theory/hopf.md``.

Modules
-------
=============== ==========================================================================
``field``       the slip field at fixed ``omega`` (:func:`vector_field`) and its Jacobian
                (:func:`slip_jacobian`; :func:`jacobian` is its deprecated form)
``branch``      the steady states of Eq. 5 and their stability (:func:`steady_branch`)
``hopf``        the Hopf point and its first Lyapunov coefficient (:func:`hopf_point`)
``flow``        the flow curve near ``theta_r`` and its exponent (:func:`flow_exponent`)
``cycle``       the stopping avalanche cycle: its extent (:func:`cycle_extent`) and the
                drive where it ends (:func:`find_cycle_end`)
``unstable``    the unstable cycle of the subcritical Hopf point (:func:`unstable_cycle`)
``bifurcation`` steady flow and cycles against ``omega`` (:func:`bifurcation_diagram`)
``result``      everything for ``drumflow steady`` (:func:`analyse_steady`)
=============== ==========================================================================
"""

from .bifurcation import BifurcationDiagram, bifurcation_diagram
from .branch import SteadyBranch, steady_branch
from .cycle import CycleExtent, cycle_extent, find_cycle_end
from .field import jacobian, slip_jacobian, vector_field
from .flow import FlowExponent, flow_exponent
from .hopf import HopfPoint, hopf_point
from .result import SteadyResult, analyse_steady
from .unstable import UnstableCycle, unstable_cycle

__all__ = [
    "SteadyBranch",
    "HopfPoint",
    "FlowExponent",
    "CycleExtent",
    "UnstableCycle",
    "BifurcationDiagram",
    "SteadyResult",
    "vector_field",
    "slip_jacobian",
    "jacobian",
    "steady_branch",
    "hopf_point",
    "flow_exponent",
    "cycle_extent",
    "unstable_cycle",
    "find_cycle_end",
    "bifurcation_diagram",
    "analyse_steady",
]
