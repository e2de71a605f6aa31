"""Hysteresis between intermittent and continuous flow under up-down ramps of ``omega`` (Fig. 1).

From rest at ``theta_r``, ``omega`` is held at ``omega_low`` for a start offset, ramped up to
``omega_high`` and back at a constant ``|d omega/dt|``. ``omega_plus`` is ``omega`` at B of the
first avalanche that does not stop on the way up, ``omega_minus`` ``omega`` at the first stop
on the way down, both read off the avalanche table (:func:`read_transitions`). At ``D0 = 0``
``omega_plus`` lies within ``rate x period`` above a threshold below ``omega_c``; ``omega_minus``
is set by the delayed loss of stability past the subcritical Hopf point,
``omega_H - omega_minus ~ sqrt(2 rate ln(1/epsilon) / s)``. See ``docs/theory/hysteresis.md``.

=================  ==========================================================================
Module             Holds
=================  ==========================================================================
``transitions``    :class:`Transitions`, :func:`read_transitions`: ``omega_+-`` from a table
``ramp``           :class:`RampResult`, :func:`ramp_hysteresis`: one ramp, its loop
``stuck``          :func:`stuck_fraction_transitions`: the noise-robust form (stuck fraction)
``references``     :func:`avalanche_period`, :func:`fixed_omega_limit`, the Hopf point
``offsets``        :class:`OffsetSpread`, :func:`offset_spread`: start offsets over a period
``sweeps``         :func:`ramp_sweep`, :func:`tolerance_sensitivity`: tables of ramps
``limits``         :class:`LimitFit`, :func:`fit_rate_limit`: the rate -> 0 fit
``paper_scan``     :class:`PaperMatch`, :func:`paper_match`: the rate for the paper's values
``result``         :class:`HysteresisResult`, :func:`analyse_hysteresis`, the study's grids
=================  ==========================================================================
"""

from .limits import LimitFit, fit_rate_limit
from .offsets import OffsetSpread, offset_spread
from .paper_scan import PaperMatch, paper_match
from .ramp import RampResult, ramp_hysteresis
from .references import avalanche_period, fixed_omega_limit
from .result import HysteresisResult, analyse_hysteresis
from .stuck import stuck_fraction_transitions
from .sweeps import ramp_sweep, tolerance_sensitivity
from .transitions import Transitions, read_transitions

# private names that files outside the package import from here: _stop_times (drumflow.plotting.hysteresis), _hopf and
# _stuck_reference (tests/analysis/test_hysteresis.py)
from .references import _hopf as _hopf  # isort: skip
from .stuck import _stuck_reference as _stuck_reference  # isort: skip
from .transitions import _stop_times as _stop_times  # isort: skip

__all__ = [
    "Transitions",
    "RampResult",
    "OffsetSpread",
    "LimitFit",
    "PaperMatch",
    "HysteresisResult",
    "read_transitions",
    "ramp_hysteresis",
    "stuck_fraction_transitions",
    "avalanche_period",
    "fixed_omega_limit",
    "offset_spread",
    "ramp_sweep",
    "fit_rate_limit",
    "tolerance_sensitivity",
    "paper_match",
    "analyse_hysteresis",
]
