"""Solver settings shared by the package: the kernel's tolerance and its check.

The default ``max_slip`` is every run's, :func:`drumflow.limits.default_max_slip`.
"""

from __future__ import annotations

from ...model import ParameterError, check_finite

#: Tolerance of the adaptive kernel for everything here. ``omega_c`` moves by
#: 5e-13 (relative) from ``rtol = 1e-12`` to ``1e-13`` but by 4e-11 from ``1e-10``
#: (the default of :func:`drumflow.simulate`), which would blur the nearest distances.
SLOWDOWN_RTOL = 1e-12


def _check_rtol(rtol: float) -> float:
    rtol = check_finite("rtol", rtol, positive=True)
    if not 1e-14 <= rtol <= 1e-6:
        raise ParameterError(f"rtol = {rtol:g} must lie in [1e-14, 1e-6]")
    return rtol
