"""The layouts the spatial kernels share with their caller (:mod:`drumflow.spatial.simulate`).

A kernel's whole state between calls lives in the caller's arrays, so a run can be cut into
several calls and resumed: the state ``y`` (:func:`state_size` entries), the run record ``R``
(``NREC`` floats, entries ``R_*``), the controls ``Cc`` (``NCTRL`` floats, entries ``C_*``), the
rows of the avalanche table (``NROW`` columns, ``ROW_COLUMNS``: the kernel columns of
:data:`drumflow.schema.SPATIAL_TABLE`), the open slip of each interface ``iv`` (``N - 1`` rows,
``IV_*``), the log of finished slips ``ilog`` (``NSLIP`` columns, ``SL_*``; the space-time clusters
of :mod:`drumflow.spatial.clusters` are made of them) and, for the adaptive kernel, the stack of
future Brownian increments (``BRIDGE_DEPTH`` deep).
A kernel returns one of the ``STATUS_*`` codes; ``PH_*`` are the phases of the onset
interface. ``_jit`` is the compile options of every kernel of the package.
"""

from __future__ import annotations

import numba as nb
from numba.extending import register_jitable

from ..._status import (  # noqa: F401 (re-exported: the kernels and spatial/simulate read them from here)
    STATUS_CONTINUOUS,
    STATUS_PAUSE,
    STATUS_ROWS_FULL,
    STATUS_SAMPLES_FULL,
    STATUS_TARGET,
    STATUS_TSTOP,
    STATUS_VERTICAL,
)
from ...schema import SPATIAL_TABLE

# ---------------------------------------------------------------- run record (float vector R)
(R_INAV, R_T_B, R_J_B, R_TH_B, R_OM_B, R_T_C, R_T_D, R_T_AL, R_PH, R_JB_DONE, R_V_PEAK, R_M_B,
 R_T_LASTA, R_N_MICRO, R_N_AV, R_N_ROWS, R_N_MOV, R_T, R_H, R_NEXT_SAMPLE, R_N_SAMP, R_N_STEPS, R_TOP,
 R_N_REJ, R_N_CAPPED, R_N_SLIPS) = range(26)  # fmt: skip
NREC = 26

# ---------------------------------------------------------------- controls (float vector Cc)
# (the surface's coupling and geometry are not controls: the kernels receive them as a
# drumflow.spatial.surface.Surface, built by SpatialModel.surface_params)
# C_COMMON: 1 for the noise of the drive (one increment turns every interface alike), 0 for
# independent noise on each interface (SpatialModel.noise_mode)
(C_RTOL, C_ATOL, C_HMAX, C_TSTOP, C_MAXSLIP, C_THR, C_FLOOR, C_SAMPLE, C_NTARGET, C_DT, C_D0, C_TPAUSE,
 C_HMIN, C_JV, C_VSCALE, C_HPEAK, C_COMMON) = range(17)  # fmt: skip
NCTRL = 17
#: Depth of the adaptive kernel's stack of future Brownian increments (a rejected step's
#: increment is kept and split by Brownian bridges; each rejection at least halves the step).
BRIDGE_DEPTH = 64

# the avalanche rows: the kernel columns of drumflow.schema.SPATIAL_TABLE, written by
# episodes.ep_stop at the offsets ROW_* of drumflow.schema
ROW_COLUMNS = SPATIAL_TABLE.kernel_names
NROW = SPATIAL_TABLE.nrow

# ---------------------------------------------------------------- the slips of the interfaces
# iv[j]: the slip interface j is in now (its onset time, its carried mass then, its peak so far)
IV_T_ON, IV_M_ON, IV_PEAK = range(3)
NIV = 3
# ilog rows: one finished slip, from onset to stop, of one interface (written by episodes.ep_stop)
SL_J, SL_T_ON, SL_T_OFF, SL_MASS, SL_PEAK = range(5)
NSLIP = 5


# the three layout functions are plain Python registered for the kernels (numba.extending.register_jitable):
# the kernels and the caller read the state's layout from this one text
@register_jitable
def state_size(n: int) -> int:
    """Length of the state ``y`` for ``n`` columns: the heights ``h_i`` (``y[0:n]``), the velocities
    ``v_j`` (``y[n:2n-1]``), the carried mass ``M`` (``y[2n-1]``, :func:`mass_index`) and the mass each
    interface has carried, ``M_j = int q_j dt`` (``y[2n:3n-1]``, from :func:`iface_mass_offset`)."""
    return 3 * n - 1


@register_jitable
def mass_index(n: int) -> int:
    """Index of ``M`` in the state of ``n`` columns."""
    return 2 * n - 1


@register_jitable
def iface_mass_offset(n: int) -> int:
    """Index of ``M_0`` in the state of ``n`` columns (``M_j`` at this plus ``j``)."""
    return 2 * n


# the status codes a kernel returns: drumflow._status (one set for every kernel of the package)
# phases of the onset interface
PH_BC, PH_CD, PH_DA = 1, 2, 3

#: The compile options of every kernel of the package.
_jit = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy")
