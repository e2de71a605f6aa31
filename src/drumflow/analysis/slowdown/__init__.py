"""Critical slowing down (the paper's Fig. 4(a)) and the exact end of the intermittent regime.

At fixed ``omega`` and ``D0 = 0`` every avalanche starts from stick at ``theta_m``, so one
avalanche from there (:func:`avalanche_from_stick`) is the whole periodic sequence; it
stops below a sharp ``omega_c`` (:func:`omega_c`, bisection to round-off) and flows on
above it. Near the end ``tau_D`` grows; the paper's law ``tau_D = A (omega_+ - omega)^-p``,
the same law with ``omega_+`` fitted, and the logarithm ``tau_D = -a ln(omega_c - omega) + b``
are fitted and ranked by AIC (:func:`analyse_slowdown`). The logarithm is the passage
along the repelling slow manifold (a canard, :func:`canard_profile`), whose normal
repulsion rate ``lambda_n = tr J - f.J f / |f|^2`` sets ``a = 1 / lambda_n`` at the exit.
See ``docs/theory/slowdown.md``.

Modules
-------
============ ==============================================================================
``cycle``    one avalanche from stick at ``theta_m`` (:func:`avalanche_from_stick`)
``critical`` the end of the intermittent regime by bisection, cached (:func:`omega_c`)
``laws``     the model-free laws fitted and ranked by AIC (:func:`fit_power_law`,
             :func:`fit_log_law`, :func:`compare_laws`, :func:`select_law`; :data:`FIT_LAWS`)
``field``    the slip vector field for :func:`scipy.integrate.solve_ivp`, the fold-line
             event, the repelling branch and the steady state's eigenvalues
``canard``   ``omega_c`` from the canard connection (:func:`canard_omega_c`), the canard's
             repulsion rate (:func:`canard_profile`) and its law (:func:`fit_canard_law`)
``result``   everything for Fig. 4(a) (:func:`analyse_slowdown`, :class:`SlowdownResult`)
``_common``  the solver tolerance :data:`SLOWDOWN_RTOL` and its check
============ ==============================================================================

``LAWS``, the old name of :data:`FIT_LAWS`, still works for one release with a
:class:`DeprecationWarning` (it read like :data:`drumflow.friction.LAWS`, the friction laws).
"""

import warnings

# The names imported "as" themselves are re-exported without being in __all__ (other code imports
# them from here): the solver's tolerance, the grids of analyse_slowdown, the canard's default
# brackets and the slip field (tests/test_equations.py).
from ._common import SLOWDOWN_RTOL as SLOWDOWN_RTOL
from .canard import CANARD_BRACKET_WIDTHS as CANARD_BRACKET_WIDTHS
from .canard import CanardProfile, canard_omega_c, canard_profile, fit_canard_law
from .critical import PAPER_MODEL_OMEGA_C, CriticalOmega, omega_c
from .cycle import StickAvalanche, avalanche_from_stick
from .field import _field as _field
from .laws import FIT_LAWS, LawFit, compare_laws, fit_log_law, fit_power_law, select_law
from .result import CUTOFFS as CUTOFFS
from .result import FIT_NAMES, SlowdownResult, analyse_slowdown
from .result import NEAR_RANGE as NEAR_RANGE
from .result import SELECT_MAX_DISTANCE as SELECT_MAX_DISTANCE

__all__ = [
    "PAPER_MODEL_OMEGA_C",
    "FIT_LAWS",
    "FIT_NAMES",
    "StickAvalanche",
    "CriticalOmega",
    "LawFit",
    "CanardProfile",
    "SlowdownResult",
    "avalanche_from_stick",
    "omega_c",
    "fit_power_law",
    "fit_log_law",
    "compare_laws",
    "select_law",
    "canard_omega_c",
    "canard_profile",
    "fit_canard_law",
    "analyse_slowdown",
]


def __getattr__(name: str):
    """``LAWS``: the deprecated name of :data:`FIT_LAWS` (one release)."""
    if name == "LAWS":
        warnings.warn(
            "drumflow.analysis.slowdown.LAWS is deprecated: use FIT_LAWS (the fitted laws of tau_D; "
            "drumflow.friction.LAWS are the friction laws)",
            DeprecationWarning,
            stacklevel=2,
        )
        return FIT_LAWS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
