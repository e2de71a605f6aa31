"""Why a compiled kernel returned: one set of status codes for every kernel of the package.

The 0-D kernels (:mod:`drumflow._kernels`), the fast path (:mod:`drumflow._fastkernel`) and
the spatial kernels (:mod:`drumflow.spatial._kernels`) return one of these, and the Python
side that called them (:mod:`drumflow.simulation`, :mod:`drumflow.fast`,
:mod:`drumflow.spatial.simulate`) reads it. Plain module-level ints, so that numba compiles
them in as constants. A kernel returns only the codes that apply to it (the fast path never
fills a sample buffer, only the spatial drum can reach the vertical).
"""

from __future__ import annotations

__all__ = [
    "STATUS_TARGET",
    "STATUS_TSTOP",
    "STATUS_CONTINUOUS",
    "STATUS_ROWS_FULL",
    "STATUS_SAMPLES_FULL",
    "STATUS_PAUSE",
    "STATUS_VERTICAL",
    "STATUS_STOPPED",
]

#: The asked number of avalanches is complete.
STATUS_TARGET = 0
#: The end of the time span (``t_end``, or the safety limit ``t_max``) was reached.
STATUS_TSTOP = 1
#: A slip lasted longer than ``max_slip``: continuous flow.
STATUS_CONTINUOUS = 2
#: The row buffer is full: Python grows it and calls again.
STATUS_ROWS_FULL = 3
#: The sample buffer is full: Python grows it and calls again.
STATUS_SAMPLES_FULL = 4
#: The kernel took its share of steps: Python moves the progress bar, checks for Ctrl-C, calls again.
STATUS_PAUSE = 5
#: An interface of the spatial drum reached the vertical.
STATUS_VERTICAL = 6
#: The fast path's chains saw the stop request (Ctrl-C).
STATUS_STOPPED = 7
