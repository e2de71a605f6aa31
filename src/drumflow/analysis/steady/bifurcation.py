"""The bifurcation diagram: the steady branch and the avalanche cycles against a fixed drive.

:func:`bifurcation_diagram` puts together, per drive, the continuous-flow steady state and its
stability, the extent of the stopping cycle and that of the unstable cycle, and the bistable
window between the Hopf point and the end of the cycle (:class:`BifurcationDiagram`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...model import DrumModel, check_count, check_finite
from .._checks import check_model as _check_model
from .._checks import check_omegas as _check_omegas
from .branch import SteadyBranch, steady_branch
from .cycle import cycle_extent, find_cycle_end
from .hopf import hopf_point
from .unstable import unstable_cycle


@dataclass(frozen=True, eq=False)
class BifurcationDiagram:
    """Steady branch and avalanche cycle against a fixed drive ``omega``.

    Parameters
    ----------
    omega : array
        The drives (sorted).
    theta_star, v_star, stable : arrays
        The steady state (the one with the largest ``v*`` where several exist).
    cycle : bool array
        Whether the run from rest settles on a stopping avalanche cycle.
    cycle_v_min, cycle_v_max, cycle_theta_min, cycle_theta_max : arrays
        The cycle's extent (NaN where there is no cycle).
    ucycle_v_min, ucycle_v_max, ucycle_theta_min, ucycle_theta_max : arrays
        Extent of the unstable cycle of :func:`unstable_cycle` (NaN where none, or
        where it was not computed: only for ``omega_hopf < omega <= 2 omega_cycle_end - omega_hopf``).
    omega_hopf, omega_cycle_end : float
        Where the steady flow turns stable, and the largest drive at which the
        cycle still stops (to ``tol``).
    window : (float, float) or None
        ``(omega_hopf, omega_cycle_end)``, the coexistence of a stable steady flow with
        the avalanche cycle (bistability); None if empty.

    Examples
    --------
    >>> d = bifurcation_diagram(DrumModel(), [3e-4, 9e-4], unstable=False)
    >>> d.omega.tolist(), round(float(d.cycle_v_max[0]), 4)
    ([0.0003, 0.0009], 1.0294)
    """

    omega: np.ndarray
    theta_star: np.ndarray
    v_star: np.ndarray
    stable: np.ndarray
    cycle: np.ndarray
    cycle_v_min: np.ndarray
    cycle_v_max: np.ndarray
    cycle_theta_min: np.ndarray
    cycle_theta_max: np.ndarray
    ucycle_v_min: np.ndarray
    ucycle_v_max: np.ndarray
    ucycle_theta_min: np.ndarray
    ucycle_theta_max: np.ndarray
    omega_hopf: float
    omega_cycle_end: float
    window: tuple[float, float] | None

    def to_dict(self) -> dict:
        """Plain lists (None where there is no cycle).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> d = bifurcation_diagram(DrumModel(), [3e-4, 9e-4], unstable=False).to_dict()
        >>> d["cycle_v_max"][1] is None
        True
        """

        def nan_to_none(a: np.ndarray) -> list:
            return [None if not math.isfinite(x) else float(x) for x in a]

        return {
            "omega": self.omega.tolist(),
            "theta_star": self.theta_star.tolist(),
            "v_star": self.v_star.tolist(),
            "stable": self.stable.tolist(),
            "cycle": self.cycle.tolist(),
            "cycle_v_min": nan_to_none(self.cycle_v_min),
            "cycle_v_max": nan_to_none(self.cycle_v_max),
            "cycle_theta_min": nan_to_none(self.cycle_theta_min),
            "cycle_theta_max": nan_to_none(self.cycle_theta_max),
            "ucycle_v_min": nan_to_none(self.ucycle_v_min),
            "ucycle_v_max": nan_to_none(self.ucycle_v_max),
            "ucycle_theta_min": nan_to_none(self.ucycle_theta_min),
            "ucycle_theta_max": nan_to_none(self.ucycle_theta_max),
            "omega_hopf": self.omega_hopf,
            "omega_cycle_end": self.omega_cycle_end,
            "window": None if self.window is None else list(self.window),
        }


def _primary(branch: SteadyBranch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per input drive, the root with the largest ``v*`` (the continuous-flow one)."""
    th = np.full(branch.omega_in.size, np.nan)
    v = np.full(branch.omega_in.size, np.nan)
    st = np.zeros(branch.omega_in.size, dtype=bool)
    start = np.concatenate([[0], np.cumsum(branch.n_roots)])
    for i in range(branch.omega_in.size):
        a, b = start[i], start[i + 1]
        if b > a:
            k = a + int(np.argmax(branch.v[a:b]))
            th[i], v[i], st[i] = branch.theta[k], branch.v[k], branch.stable[k]
    return th, v, st


def bifurcation_diagram(
    model: DrumModel | None,
    omegas: Any,
    *,
    n_avalanches: int = 3,
    sample_every: float = 0.1,
    omega_hopf: float | None = None,
    omega_cycle_end: float | None = None,
    tol: float = 1e-9,
    dense: int = 0,
    unstable: bool = True,
) -> BifurcationDiagram:
    """Steady branch and avalanche cycle for each fixed ``omega``.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    omegas : array_like
        Drives (sorted on output).
    n_avalanches : int
        Avalanches per run (the last full cycle is measured).
    sample_every : float
        Sampling interval of the runs (for the cycle's minimum angle).
    omega_hopf, omega_cycle_end : float, optional
        Computed (:func:`hopf_point`, :func:`find_cycle_end` to ``tol``) if omitted.
    dense : int
        Extra drives placed evenly across ``[omega_hopf, omega_cycle_end]`` (the
        window is a few ``1e-7`` wide at the defaults and would fall between the points).
    unstable : bool
        Also trace the unstable cycle (:func:`unstable_cycle`) for
        ``omega_hopf < omega <= 2 omega_cycle_end - omega_hopf``.
    tol : float
        Tolerance of :func:`find_cycle_end` when ``omega_cycle_end`` is computed.

    Returns
    -------
    BifurcationDiagram
        Per drive: the steady state, its stability, and the cycle's extent (NaN where none).

    Raises
    ------
    ParameterError
        For a bad model, a drive that is not finite and positive, or ``dense < 0``.

    Examples
    --------
    >>> d = bifurcation_diagram(DrumModel(), [3e-4, 9e-4], unstable=False)
    >>> d.stable.tolist(), d.cycle.tolist()
    ([False, True], [True, False])
    """
    model = _check_model(model)
    w = _check_omegas(omegas)
    dense = check_count("dense", dense, 0)
    hopf = hopf_point(model)
    oh = hopf.omega_hopf if omega_hopf is None else check_finite("omega_hopf", omega_hopf, positive=True)
    if omega_cycle_end is None:
        oc = find_cycle_end(model, 0.999 * oh, 1.01 * model.omega_r, tol=tol, n_avalanches=n_avalanches)
    else:
        oc = check_finite("omega_cycle_end", omega_cycle_end, positive=True)
    if dense and oc > oh:
        w = np.concatenate([w, np.linspace(oh, oc, int(dense) + 2)[1:-1]])
    w = np.unique(w)
    th, v, st = _primary(steady_branch(model, w))
    ext = np.full((w.size, 4), np.nan)
    has = np.zeros(w.size, dtype=bool)
    for i, om in enumerate(w):
        e = cycle_extent(model, float(om), n_avalanches=n_avalanches, sample_every=sample_every)
        if e is not None:
            has[i] = True
            ext[i] = (e.v_min, e.v_max, e.theta_min, e.theta_max)
    uext = np.full((w.size, 4), np.nan)
    if unstable and hopf.hopf_kind == "subcritical":
        for i, om in enumerate(w):
            if oh < om <= oc + (oc - oh):
                u = unstable_cycle(model, float(om), hopf=hopf)
                if u is not None:
                    uext[i] = (u.v_min, u.v_max, u.theta_min, u.theta_max)
    return BifurcationDiagram(
        omega=w,
        theta_star=th,
        v_star=v,
        stable=st,
        cycle=has,
        cycle_v_min=ext[:, 0],
        cycle_v_max=ext[:, 1],
        cycle_theta_min=ext[:, 2],
        cycle_theta_max=ext[:, 3],
        ucycle_v_min=uext[:, 0],
        ucycle_v_max=uext[:, 1],
        ucycle_theta_min=uext[:, 2],
        ucycle_theta_max=uext[:, 3],
        omega_hopf=float(oh),
        omega_cycle_end=float(oc),
        window=(float(oh), float(oc)) if oc > oh else None,
    )
