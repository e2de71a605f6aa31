"""The end of the intermittent regime of the spatial drum, and its hysteresis, against ``N``.

``spatial_omega_c``
    The largest constant ``omega`` at which a noise-free run from rest keeps stopping: the
    whole surface comes to rest ``avalanches`` times. Bisection, as
    :func:`drumflow.analysis.slowdown.omega_c` does for the 0-D model; ``N = 2`` gives its
    ``omega_c``. For ``N > 2`` the avalanches of a constant drive are not all alike (each
    starts from the profile the previous one left), so the predicate is checked on a scan
    first and the bisection runs between the last stopping and the first flowing point above
    which every scanned point flows.
``spatial_ramp``
    One up-down ramp: ``omega_+`` (B of the first avalanche that does not stop on the way
    up) and ``omega_-`` (its stop on the way down), read by
    :func:`drumflow.analysis.hysteresis.read_transitions` from the spatial table, with the
    global duration (first onset to the whole surface at rest) as the slip.
``transition_vs_cells``
    Both against ``N``: a table (``docs/spatial.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import ParameterError, check_finite
from .model import SpatialModel
from .simulate import simulate_spatial

__all__ = ["SpatialOmegaC", "SpatialRamp", "spatial_omega_c", "spatial_ramp", "stops_from_rest", "transition_vs_cells"]

#: Solver tolerance of the runs (``atol = rtol / 100``), that of :func:`drumflow.analysis.slowdown.omega_c`.
TRANSITION_RTOL = 1e-12


def _check_spatial(spatial) -> SpatialModel:
    if not isinstance(spatial, SpatialModel):
        raise ParameterError(f"spatial must be a SpatialModel, not {type(spatial).__name__}")
    return spatial


def stops_from_rest(
    spatial: SpatialModel,
    omega: float,
    *,
    avalanches: int = 5,
    rtol: float = TRANSITION_RTOL,
    max_slip: float | None = None,
) -> bool:
    """Whether a noise-free run from rest at ``theta_r`` at constant ``omega`` stops ``avalanches`` times.

    A run ends "continuous" once one episode outlasts ``max_slip`` (default ``max(2e4, 20 / rho)``)
    and "vertical" if the surface reaches the vertical somewhere: neither stops.
    """
    run = simulate_spatial(spatial, omega=omega, avalanches=avalanches, rtol=rtol, atol=rtol * 1e-2, max_slip=max_slip)
    return run.regime == "intermittent" and run.n_avalanches == avalanches


@dataclass(frozen=True)
class SpatialOmegaC:
    """The end of the intermittent regime at one ``N`` (:func:`spatial_omega_c`).

    ``omega_c`` is the bracket's midpoint, ``lo`` stops and ``hi`` flows. ``scan`` and
    ``scan_stops`` are the scanned drives and whether each stopped; ``monotone`` is False when
    a scanned drive below ``lo`` flowed (the predicate is then not monotone in ``omega``, and
    ``omega_c`` is the top end of the intermittent drives). ``n_runs`` counts the runs.
    """

    cells: int
    omega_c: float
    lo: float
    hi: float
    avalanches: int
    rtol: float
    n_runs: int
    scan: tuple[float, ...]
    scan_stops: tuple[bool, ...]
    monotone: bool

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def spatial_omega_c(
    spatial: SpatialModel,
    *,
    rel_tol: float = 1e-9,
    avalanches: int = 5,
    rtol: float = TRANSITION_RTOL,
    max_slip: float | None = None,
    scan: tuple[float, float, int] | None = None,
) -> SpatialOmegaC:
    """Bracket the largest constant ``omega`` at which a run from rest keeps stopping (``D0 = 0``).

    Parameters
    ----------
    spatial : SpatialModel
    rel_tol : float
        Stop when ``hi - lo <= rel_tol * hi`` (in ``[1e-15, 1e-2]``).
    avalanches : int
        Stops a run must make to count as intermittent (the first starts from a flat surface,
        the others from the profile the previous one left).
    rtol : float
        Solver tolerance (``atol = rtol / 100``).
    max_slip : float, optional
        An episode longer than this is continuous flow (default ``max(2e4, 20 / rho)``).
    scan : (lo, hi, n), optional
        Log-spaced drives scanned first (default ``(0.5 omega_r, 8 omega_m, 25)``, ``omega_r``
        and ``omega_m`` of the local model; ``hi`` doubles until the run there flows).

    Raises
    ------
    ParameterError
        On bad input, or if no scanned drive stops or none flows.
    """
    from ..numerics.roots import bisect_predicate

    spatial = _check_spatial(spatial)
    rel_tol = check_finite("rel_tol", rel_tol, positive=True)
    if not 1e-15 <= rel_tol <= 1e-2:
        raise ParameterError(f"rel_tol = {rel_tol:g} must lie in [1e-15, 1e-2]")
    m = spatial.model
    lo0, hi0, n = scan if scan is not None else (0.5 * m.omega_r, 8.0 * m.omega_m, 25)
    lo0, hi0 = check_finite("scan lo", lo0, positive=True), check_finite("scan hi", hi0, positive=True)
    if not (hi0 > lo0 and int(n) >= 2):
        raise ParameterError(f"scan = {scan!r} must be (lo, hi, n) with hi > lo and n >= 2")
    seen: dict[float, bool] = {}

    def pred(w: float) -> bool:
        if w not in seen:
            seen[w] = stops_from_rest(spatial, w, avalanches=avalanches, rtol=rtol, max_slip=max_slip)
        return seen[w]

    grid = list(np.geomspace(lo0, hi0, int(n)))
    for _ in range(10):
        if not pred(grid[-1]):
            break
        grid.append(2.0 * grid[-1])
    else:
        raise ParameterError(f"{spatial.cells} cells: the run still stops at omega = {grid[-1]:g}")
    stops = [pred(w) for w in grid]
    # the first flowing drive above which every scanned drive flows
    k = len(grid) - 1
    while k > 0 and not stops[k - 1]:
        k -= 1
    if k == 0:
        raise ParameterError(f"{spatial.cells} cells: no scanned drive stops (lowest {grid[0]:g})")
    lo, hi = bisect_predicate(pred, grid[k - 1], grid[k], rtol=rel_tol)
    return SpatialOmegaC(
        cells=spatial.cells,
        omega_c=0.5 * (lo + hi),
        lo=lo,
        hi=hi,
        avalanches=avalanches,
        rtol=rtol,
        n_runs=len(seen),
        scan=tuple(float(w) for w in grid),
        scan_stops=tuple(bool(s) for s in stops),
        monotone=all(stops[: k - 1]),
    )


@dataclass(frozen=True)
class SpatialRamp:
    """One up-down ramp of the spatial drum (:func:`spatial_ramp`): ``omega_+``, ``omega_-`` and the run."""

    cells: int
    rate: float
    omega_low: float
    omega_high: float
    noise: float
    omega_plus: float
    omega_minus: float
    n_avalanches: int
    transitions: object
    run: object

    @property
    def width(self) -> float:
        """``omega_+ - omega_-`` (NaN if either is missing)."""
        return self.omega_plus - self.omega_minus


def spatial_ramp(
    spatial: SpatialModel,
    rate: float,
    omega_low: float,
    omega_high: float,
    *,
    noise: float = 0.0,
    seed=0,
    offset: float = 0.0,
    dt: float | None = None,
    rtol: float | None = None,
    sample_every: float | None = None,
) -> SpatialRamp:
    """One ramp ``omega_low -> omega_high -> omega_low`` at ``|d omega/dt| = rate`` from rest at ``theta_r``.

    The avalanche table is given to :func:`drumflow.analysis.hysteresis.read_transitions` with
    the global ``duration`` as the slip (a spatial avalanche ends when every interface is at
    rest) and the largest interface velocity as the samples' ``v``.
    """
    import pandas as pd

    from ..analysis.hysteresis import _check_ramp, read_transitions
    from ..protocol import up_down

    spatial = _check_spatial(spatial)
    rate, noise, lo, hi, offset = _check_ramp(rate, noise, omega_low, omega_high, offset)
    proto = up_down(lo, hi, rate, t0=offset)
    t_turn = offset + (hi - lo) / rate
    t_end = proto.t_end
    if sample_every is None:
        sample_every = float(np.clip(t_end / 2e4, 0.5, 20.0))
    kw = (
        {"noise": noise, "seed": seed, "dt": dt}
        if noise > 0
        else {"rtol": rtol, "atol": None if rtol is None else rtol * 1e-2}
    )
    run = simulate_spatial(
        spatial, protocol=proto, t_end=t_end, t_max=t_end, sample_every=sample_every, stop_on_continuous=False, **kw
    )
    tab = run.avalanches
    proxy = pd.DataFrame(
        {
            "t_B": tab["t_B"].to_numpy(float),
            "tau_A": tab["tau_A"].to_numpy(float),
            "tau_B": tab["duration"].to_numpy(float),
            "tau_C": np.zeros(len(tab)),
            "tau_D": np.zeros(len(tab)),
        }
    )
    pr = run.profiles
    samples = pd.DataFrame(
        {"t": pr["t"].to_numpy(), "v": pr["v"].to_numpy().max(axis=1), "omega": pr["omega"].to_numpy()}
    )
    tr = read_transitions(
        proxy, proto, t_turn, t_end=t_end, samples=samples, sliding_at_end=bool(run.sliding_final.any())
    )
    return SpatialRamp(
        cells=spatial.cells,
        rate=rate,
        omega_low=lo,
        omega_high=hi,
        noise=noise,
        omega_plus=tr.omega_plus,
        omega_minus=tr.omega_minus,
        n_avalanches=run.n_avalanches,
        transitions=tr,
        run=run,
    )


def transition_vs_cells(
    cells=(2, 3, 4, 6, 8, 12, 16),
    *,
    layer: str = "drum",
    kappa: float = 0.0,
    model=None,
    rel_tol: float = 1e-7,
    avalanches: int = 5,
    ramp_rate: float | None = 1e-8,
    ramp_span: float = 0.1,
):
    """``omega_c`` and the ramp's ``omega_+-`` against ``N``: a pandas table, one row per ``N``.

    The ramp at each ``N`` runs from ``(1 - ramp_span) omega_c(N)`` to ``(1 + ramp_span) omega_c(N)``
    and back at ``ramp_rate`` (``None``: no ramp); ``D0 = 0``.
    """
    import pandas as pd

    from ..model import DrumModel

    model = DrumModel() if model is None else model
    rows = []
    for n in cells:
        sp = SpatialModel(cells=int(n), kappa=kappa, model=model, layer=layer)
        w = spatial_omega_c(sp, rel_tol=rel_tol, avalanches=avalanches)
        row = {
            "cells": sp.cells,
            "omega_c": w.omega_c,
            "omega_c_lo": w.lo,
            "omega_c_hi": w.hi,
            "monotone": w.monotone,
            "n_runs": w.n_runs,
        }
        if ramp_rate is not None:
            r = spatial_ramp(sp, ramp_rate, (1 - ramp_span) * w.omega_c, (1 + ramp_span) * w.omega_c)
            row.update(omega_plus=r.omega_plus, omega_minus=r.omega_minus, ramp_avalanches=r.n_avalanches)
        rows.append(row)
    return pd.DataFrame(rows)
