"""Simulation defaults, in a module that imports nothing.

The command line reads them for its help texts without importing the compiled
kernels (``drumflow --help`` must not import numba).
"""

__all__ = [
    "DEFAULT_DT",
    "SPATIAL_RK4_DT",
    "DEFAULT_RTOL",
    "DEFAULT_ATOL",
    "DEFAULT_MAX_SLIP",
    "MAX_SLIP_RHO_MARGIN",
    "MICROSLIP_FLOOR",
    "MICROSLIP_THRESHOLD",
    "DEFAULT_CHAINS",
    "SPATIAL_NOISE_MODE",
]

#: Default stochastic step. ``tests/test_stochastic.py::test_default_dt_converged``
#: shows the phase statistics at this step agree with ``dt/4`` within their error bars.
DEFAULT_DT = 0.05
#: Default step of the spatial drum's RK4 scheme (``drumflow.spatial``, ``method="rk4"``), capped by
#: its stability limit at large N; ``docs/spatial.md`` (Numerics) checks it against Heun at ``DEFAULT_DT``.
SPATIAL_RK4_DT = 0.2
#: Default tolerances of the adaptive deterministic solver.
DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-12
#: A slip lasting longer than this (time units) is continuous flow: avalanches of
#: the default model last at most about 1e3 near the end of the intermittent regime.
#: The floor of the default ``max_slip``, :func:`drumflow.limits.default_max_slip`.
DEFAULT_MAX_SLIP = 2e4
#: The default ``max_slip`` is at least this many slow times ``1/rho`` (the slow phases of an
#: avalanche last ``O(1/rho)``): :func:`drumflow.limits.default_max_slip`.
MAX_SLIP_RHO_MARGIN = 20.0
#: Peaks at or above this count as micro-slips in ``n_microslips`` (``docs/model.md``).
MICROSLIP_FLOOR = 1e-3
#: A slip episode whose peak stays below this is a micro-slip, part of the loading.
MICROSLIP_THRESHOLD = 0.1
#: Chains of the fast path: enough for 64 threads, few enough that the discarded
#: burn-in avalanches (one per chain but the first) cost nothing at the sizes statistics need.
DEFAULT_CHAINS = 64
#: Default noise of the spatial drum (``drumflow.spatial.SpatialModel.noise_mode``): the paper's
#: ``eta``, a fluctuation of the drive common to the whole surface (``docs/spatial.md``, Noise).
SPATIAL_NOISE_MODE = "drive"
