"""Compiled kernels of the spatial drum (:func:`drumflow.spatial.simulate_spatial`).

Four schemes, one module each, on shared layouts, equations, episode logic and events:

* :func:`run_det`: noise-free, adaptive Dormand-Prince 5(4) with dense output; onsets and stops
  cut the step.
* :func:`run_sde`: stochastic Heun at a fixed step (Stratonovich, as the 0-D kernel), events by
  linear interpolation inside the step.
* :func:`run_sde_rk4`: the classical Runge-Kutta method on the noise's piecewise-linear path
  (Wong-Zakai) at a fixed step, events on the step's cubic Hermite interpolant.
* :func:`run_sde_adaptive`: the Heun step with its length chosen by an error estimate, a
  rejected step's Brownian increment split by Brownian bridges.

=============  ============================================================================
module         holds
=============  ============================================================================
``layout``     the run record ``R_*``, the controls ``C_*``, the row columns, the
               ``STATUS_*`` codes, the phases ``PH_*``, the compile options
``disorder``   quenched disorder of ``theta_m``: ``iface_params``, ``iface_sm``, ``iface_k``
``equations``  the state vector; ``flux`` (registered from :mod:`drumflow.spatial.surface`),
               ``Geometry``, ``iface_sine``, ``drift``, ``noise_increment``, ``chord_angle``
``episodes``   the episode logic: ``ep_onset``, ``ep_peak``, ``ep_stop``; ``limits``
``dense``      dense output: ``dval``, ``dder``, ``dense_samples``
``events``     event roots on the dense output: ``event_value``, ``event_root``
``dopri5``     the deterministic kernel ``run_det``
``sde``        what the noisy kernels share: controls, work arrays, start, Brownian
               increments, ``sort_events``, ``sde_events``
``heun``       the fixed-step Heun kernel ``run_sde``, its predictor and corrector
``rk4``        the classical Runge-Kutta kernel ``run_sde_rk4``, ``hermite``, ``rk_events``
``adaptive``   the adaptive Heun kernel ``run_sde_adaptive``
=============  ============================================================================

The package re-exports the layouts and the four kernels, what :mod:`drumflow.spatial.simulate`
and the tests use. Every kernel takes the model as ``p`` (:class:`drumflow.friction.Params`), ``dis``
(the disorder table) and ``surf`` (:class:`drumflow.spatial.surface.Surface`, from
:meth:`SpatialModel.surface_params <drumflow.spatial.model.SpatialModel.surface_params>`).

Every kernel is compiled with ``cache=True``. Numba invalidates a cached function only when its
own file changes, not when a function it calls from another file does: after an edit of a
shared module (``layout``, ``equations``, ``episodes``, ..., and :mod:`drumflow.spatial.surface`,
whose ``flux`` the drift compiles), remove the package's
``__pycache__`` (or the ``NUMBA_CACHE_DIR``), or the kernels that call it run their cached,
old code.
"""

from __future__ import annotations

from .adaptive import run_sde_adaptive
from .dopri5 import run_det
from .heun import run_sde
from .layout import (
    BRIDGE_DEPTH,
    C_ATOL,
    C_COMMON,
    C_D0,
    C_DT,
    C_FLOOR,
    C_HMAX,
    C_HMIN,
    C_HPEAK,
    C_JV,
    C_MAXSLIP,
    C_NTARGET,
    C_RTOL,
    C_SAMPLE,
    C_THR,
    C_TPAUSE,
    C_TSTOP,
    C_VSCALE,
    IV_M_ON,
    IV_PEAK,
    IV_T_ON,
    NCTRL,
    NIV,
    NREC,
    NROW,
    NSLIP,
    PH_BC,
    PH_CD,
    PH_DA,
    R_H,
    R_INAV,
    R_J_B,
    R_JB_DONE,
    R_M_B,
    R_N_AV,
    R_N_CAPPED,
    R_N_MICRO,
    R_N_MOV,
    R_N_REJ,
    R_N_ROWS,
    R_N_SAMP,
    R_N_SLIPS,
    R_N_STEPS,
    R_NEXT_SAMPLE,
    R_OM_B,
    R_PH,
    R_T,
    R_T_AL,
    R_T_B,
    R_T_C,
    R_T_D,
    R_T_LASTA,
    R_TH_B,
    R_TOP,
    R_V_PEAK,
    ROW_COLUMNS,
    SL_J,
    SL_MASS,
    SL_PEAK,
    SL_T_OFF,
    SL_T_ON,
    STATUS_CONTINUOUS,
    STATUS_PAUSE,
    STATUS_ROWS_FULL,
    STATUS_SAMPLES_FULL,
    STATUS_TARGET,
    STATUS_TSTOP,
    STATUS_VERTICAL,
    iface_mass_offset,
    mass_index,
    state_size,
)
from .rk4 import run_sde_rk4

__all__ = [
    "R_INAV",
    "R_T_B",
    "R_J_B",
    "R_TH_B",
    "R_OM_B",
    "R_T_C",
    "R_T_D",
    "R_T_AL",
    "R_PH",
    "R_JB_DONE",
    "R_V_PEAK",
    "R_M_B",
    "R_T_LASTA",
    "R_N_MICRO",
    "R_N_AV",
    "R_N_ROWS",
    "R_N_MOV",
    "R_T",
    "R_H",
    "R_NEXT_SAMPLE",
    "R_N_SAMP",
    "R_N_STEPS",
    "R_TOP",
    "R_N_REJ",
    "R_N_CAPPED",
    "NREC",
    "C_RTOL",
    "C_ATOL",
    "C_HMAX",
    "C_TSTOP",
    "C_MAXSLIP",
    "C_THR",
    "C_FLOOR",
    "C_SAMPLE",
    "C_NTARGET",
    "C_DT",
    "C_D0",
    "C_TPAUSE",
    "C_HMIN",
    "C_JV",
    "C_VSCALE",
    "C_HPEAK",
    "C_COMMON",
    "NCTRL",
    "BRIDGE_DEPTH",
    "ROW_COLUMNS",
    "NROW",
    "STATUS_TARGET",
    "STATUS_TSTOP",
    "STATUS_CONTINUOUS",
    "STATUS_ROWS_FULL",
    "STATUS_SAMPLES_FULL",
    "STATUS_PAUSE",
    "STATUS_VERTICAL",
    "PH_BC",
    "PH_CD",
    "PH_DA",
    "R_N_SLIPS",
    "IV_T_ON",
    "IV_M_ON",
    "IV_PEAK",
    "NIV",
    "SL_J",
    "SL_T_ON",
    "SL_T_OFF",
    "SL_MASS",
    "SL_PEAK",
    "NSLIP",
    "state_size",
    "mass_index",
    "iface_mass_offset",
    "run_det",
    "run_sde",
    "run_sde_rk4",
    "run_sde_adaptive",
]
