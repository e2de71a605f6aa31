"""The episode logic: interfaces' onsets, peaks and stops read into avalanche rows and micro-slips.

An episode opens when an interface starts sliding while all were at rest and ends when the
last one sticks; :func:`limits` says when a kernel must return to Python. Every slip of every
interface, onset to stop, is also logged (``ilog``, one row per slip: the interface, its onset and
stop, the mass it carried, its peak velocity), for the space-time clusters of
:mod:`drumflow.spatial.clusters`.
"""

from __future__ import annotations

import numpy as np

from ...schema import (
    ROW_DURATION,
    ROW_J_B,
    ROW_J_FIRST,
    ROW_J_LAST,
    ROW_N_SLIPPED,
    ROW_OMEGA_B,
    ROW_SIZE,
    ROW_T_B,
    ROW_TAU_A,
    ROW_TAU_B,
    ROW_TAU_C,
    ROW_TAU_D,
    ROW_THETA_A,
    ROW_THETA_B,
    ROW_V_PEAK,
)
from .layout import (
    C_MAXSLIP,
    C_NTARGET,
    C_TPAUSE,
    C_TSTOP,
    IV_M_ON,
    IV_PEAK,
    IV_T_ON,
    PH_BC,
    PH_CD,
    PH_DA,
    R_INAV,
    R_J_B,
    R_JB_DONE,
    R_M_B,
    R_N_AV,
    R_N_MICRO,
    R_N_MOV,
    R_N_ROWS,
    R_N_SAMP,
    R_N_SLIPS,
    R_OM_B,
    R_PH,
    R_T_AL,
    R_T_B,
    R_T_C,
    R_T_D,
    R_T_LASTA,
    R_TH_B,
    R_V_PEAK,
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
    _jit,
)


@_jit
def ep_onset(R, ever, j, t, th_chord, w, mass, iv, mj):
    """Interface ``j`` starts sliding at ``t``; it opens an avalanche if all were at rest.

    ``iv[j]`` opens its slip: the onset time, the mass ``mj`` it has carried so far, its peak (0).
    """
    iv[j, IV_T_ON] = t
    iv[j, IV_M_ON] = mj
    iv[j, IV_PEAK] = 0.0
    if R[R_INAV] == 0.0:
        R[R_INAV] = 1.0
        R[R_T_B] = t
        R[R_J_B] = j
        R[R_TH_B] = th_chord
        R[R_OM_B] = w
        R[R_T_C] = np.nan
        R[R_T_D] = np.nan
        R[R_T_AL] = np.nan
        R[R_PH] = PH_BC
        R[R_JB_DONE] = 0.0
        R[R_V_PEAK] = 0.0
        R[R_M_B] = mass
        ever[:] = 0
    ever[j] = 1
    R[R_N_MOV] += 1.0


@_jit
def ep_peak(R, j, t_c, v_c, thr, iv):
    """A maximum ``v_c`` of interface ``j`` at ``t_c``: C when it is the onset interface's first reaching ``thr``."""
    R[R_V_PEAK] = max(R[R_V_PEAK], v_c)
    iv[j, IV_PEAK] = max(iv[j, IV_PEAK], v_c)
    if j == int(R[R_J_B]) and R[R_JB_DONE] == 0.0 and R[R_PH] == PH_BC and v_c >= thr:
        R[R_T_C] = t_c
        R[R_PH] = PH_CD


@_jit
def log_slip(R, j, t, iv, ilog, mj):
    """Write the slip of interface ``j`` that ends at ``t`` (``mj``: the mass it has carried by then) to ``ilog``."""
    k = int(R[R_N_SLIPS])
    if k < ilog.shape[0]:
        ilog[k, SL_J] = j
        ilog[k, SL_T_ON] = iv[j, IV_T_ON]
        ilog[k, SL_T_OFF] = t
        ilog[k, SL_MASS] = mj - iv[j, IV_M_ON]
        ilog[k, SL_PEAK] = iv[j, IV_PEAK]
        R[R_N_SLIPS] = k + 1


@_jit
def ep_stop(R, ever, j, t, th_chord, mass, rows, thr, floor, iv, ilog, mj):
    """Interface ``j`` sticks at ``t``; when it was the last one sliding the episode ends.

    An episode whose peak velocity (all interfaces) reached ``thr`` is an avalanche and
    becomes a row; the others are micro-slips, counted when their peak reaches ``floor``.
    The slip of ``j`` (``iv[j]``, and ``mj``, the mass it has carried at ``t``) is logged in ``ilog``
    (:func:`limits` returns before it can fill).
    """
    log_slip(R, j, t, iv, ilog, mj)
    R[R_N_MOV] -= 1.0
    if j == int(R[R_J_B]) and R[R_JB_DONE] == 0.0:
        R[R_JB_DONE] = 1.0
        if R[R_PH] == PH_DA:
            R[R_T_AL] = t
    if R[R_N_MOV] > 0.0:
        return
    if R[R_V_PEAK] >= thr:
        i = int(R[R_N_ROWS])
        if i < rows.shape[0]:
            first = -1
            last = -1
            cnt = 0
            for k in range(ever.size):
                if ever[k]:
                    if first < 0:
                        first = k
                    last = k
                    cnt += 1
            # the one row writer of the spatial kernels: a column of drumflow.schema.SPATIAL_TABLE
            # is written here, at its offset ROW_*
            rows[i, ROW_T_B] = R[R_T_B]
            rows[i, ROW_TAU_A] = R[R_T_B] - R[R_T_LASTA]
            rows[i, ROW_TAU_B] = R[R_T_C] - R[R_T_B]
            if R[R_PH] == PH_DA:
                rows[i, ROW_TAU_C] = R[R_T_D] - R[R_T_C]
                rows[i, ROW_TAU_D] = R[R_T_AL] - R[R_T_D]
            else:
                rows[i, ROW_TAU_C] = np.nan
                rows[i, ROW_TAU_D] = np.nan
            rows[i, ROW_THETA_B] = R[R_TH_B]
            rows[i, ROW_THETA_A] = th_chord
            rows[i, ROW_V_PEAK] = R[R_V_PEAK]
            rows[i, ROW_OMEGA_B] = R[R_OM_B]
            rows[i, ROW_DURATION] = t - R[R_T_B]
            rows[i, ROW_J_B] = R[R_J_B]
            rows[i, ROW_J_FIRST] = first
            rows[i, ROW_J_LAST] = last
            rows[i, ROW_N_SLIPPED] = cnt
            rows[i, ROW_SIZE] = mass - R[R_M_B]
            R[R_N_ROWS] = i + 1
        R[R_N_AV] += 1.0
        R[R_T_LASTA] = t
    elif R[R_V_PEAK] >= floor:
        R[R_N_MICRO] += 1.0
    R[R_INAV] = 0.0


@_jit
def limits(R, Cc, t, rows, samples_cap, sampling, ilog, m):
    """Status code if the run must return to Python now, else -1 (``STATUS_ROWS_FULL`` also when the
    slip log has no room for one more step's stops, two per interface of the ``m``)."""
    if R[R_N_AV] >= Cc[C_NTARGET]:
        return STATUS_TARGET
    if t >= Cc[C_TSTOP]:
        return STATUS_TSTOP
    if R[R_INAV] != 0.0 and t - R[R_T_B] > Cc[C_MAXSLIP]:
        return STATUS_CONTINUOUS
    if R[R_N_ROWS] >= rows.shape[0] or ilog.shape[0] - R[R_N_SLIPS] < 2 * m + 2:
        return STATUS_ROWS_FULL
    if sampling and R[R_N_SAMP] >= samples_cap:
        return STATUS_SAMPLES_FULL
    if t >= Cc[C_TPAUSE]:
        return STATUS_PAUSE
    return -1
