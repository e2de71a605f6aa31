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
``rest_fraction``
    The fraction of time the whole surface is at rest, and the rate of full stops, in a
    window after a transient at one constant ``omega``: a measure of intermittency that does
    not count stops from the start (no ``K``) and does not need ``max_slip``.
``rest_omega_c``
    That measure over a scan of drives (and initial profiles): the end of intermittency
    where the stops vanish, with the bracket the scan supports.
``rest_fraction_along_ramp``
    The same fraction in windows along an up-down ramp, for hysteresis when the avalanches
    near the end are too long for :func:`spatial_ramp`'s reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import ParameterError, check_count, check_finite
from .model import SpatialModel
from .simulate import simulate_spatial

__all__ = [
    "SpatialOmegaC",
    "SpatialRamp",
    "RestFraction",
    "RestOmegaC",
    "RampRest",
    "spatial_omega_c",
    "spatial_ramp",
    "stops_from_rest",
    "transition_vs_cells",
    "rest_fraction",
    "rest_omega_c",
    "rest_fraction_along_ramp",
]

#: Solver tolerance of the long rest-fraction runs (``atol = rtol / 100``). The measure is a time
#: average; ``docs/spatial.md`` compares it with ``TRANSITION_RTOL``.
REST_RTOL = 1e-10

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

    from ..analysis.hysteresis import read_transitions
    from ..protocol import check_ramp, up_down

    spatial = _check_spatial(spatial)
    rate, noise, lo, hi, offset = check_ramp(rate, noise, omega_low, omega_high, offset)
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


# ----------------------------------------------------------------------------- time at rest
def _episodes(run) -> tuple[np.ndarray, np.ndarray, bool]:
    """Start and end times of the avalanches of ``run``, the episode still running at the end included.

    Returns ``(starts, ends, running)``; ``running`` is True when the last episode had not stopped
    at ``run.t_final`` (its end is then ``t_final``).
    """
    tab = run.avalanches
    starts = tab["t_B"].to_numpy(float)
    ends = starts + tab["duration"].to_numpy(float)
    running = math.isfinite(run.episode_start)
    if running:
        starts = np.append(starts, run.episode_start)
        ends = np.append(ends, run.t_final)
    return starts, ends, running


def _rest_in(starts: np.ndarray, ends: np.ndarray, a: float, b: float) -> float:
    """Time in ``[a, b]`` outside every episode ``[starts_k, ends_k]`` (the episodes do not overlap)."""
    inside = np.clip(np.minimum(ends, b) - np.maximum(starts, a), 0.0, None)
    return float((b - a) - inside.sum())


@dataclass(frozen=True)
class RestFraction:
    """Time at rest of the whole surface in a window at one constant drive (:func:`rest_fraction`).

    Parameters
    ----------
    cells : int
        ``N``.
    omega : float
        The constant drive of the window.
    t_start, t_window : float
        The window is ``[t_start, t_start + t_window]``.
    rest_fraction : float
        Fraction of the window during which no interface slides in an avalanche (every ``v_j = 0``;
        micro-slips, whose peak stays below the avalanche threshold, count as rest, as in the 0-D model).
    n_stops : int
        Avalanches that end (the whole surface comes to rest) inside the window.
    stop_rate : float
        ``n_stops / t_window``.
    longest_slip : float
        Longest episode that overlaps the window, measured from its onset (an episode still running at
        the end counts to ``t_final``).
    sliding_at_end : bool
        An episode was still running at the end of the window.
    regime : str
        The run's regime (``"vertical"``: the surface became vertical, the window is not valid).
    n_avalanches : int
        Avalanches of the whole run, transient included.
    approach : tuple or None
        ``(omega_start, t_hold, rate)`` of a run that came from another drive, ``None`` from rest.
    interface_rest : tuple of float or None
        With ``sample_every``: per interface, the fraction of the window's samples at which it is
        stuck (``v_j = 0``), micro-slips included. The surface flows everywhere when all are 0.
    """

    cells: int
    omega: float
    t_start: float
    t_window: float
    rest_fraction: float
    n_stops: int
    stop_rate: float
    longest_slip: float
    sliding_at_end: bool
    regime: str
    n_avalanches: int
    approach: tuple[float, float, float] | None = None
    interface_rest: tuple[float, ...] | None = None

    def to_dict(self) -> dict:
        """The fields as a plain dictionary."""
        return dict(self.__dict__)


def _check_theta0(spatial: SpatialModel, theta0):
    if theta0 is None:
        return None
    th = np.asarray(theta0, dtype=float)
    th = np.broadcast_to(th, (spatial.interfaces,)) if th.ndim == 0 else th
    m = spatial.model
    if th.shape != (spatial.interfaces,) or not np.all(np.isfinite(th)) or np.any(th <= 0) or np.any(th >= m.theta_m):
        raise ParameterError(f"theta0 must be one angle or {spatial.interfaces} angles in (0, theta_m) (at rest)")
    return th


def rest_fraction(
    spatial: SpatialModel,
    omega: float,
    *,
    t_transient: float = 5e4,
    t_window: float = 1e5,
    theta0: float | np.ndarray | None = None,
    approach: tuple[float, float, float] | None = None,
    rtol: float = REST_RTOL,
    sample_every: float | None = None,
) -> RestFraction:
    """Fraction of time the whole surface is at rest, and the rate of full stops, after a transient (``D0 = 0``).

    The run starts from rest (at ``theta0``, default ``theta_r`` everywhere) and is noise-free. The
    drive is ``omega`` throughout, or, with ``approach = (omega_start, t_hold, rate)``, ``omega_start``
    for ``t_hold`` and then a linear ramp to ``omega`` at ``rate`` (for example from continuous flow
    down to ``omega``: the branch a slow down-ramp would follow). The window
    ``[t_0 + t_transient, t_0 + t_transient + t_window]`` starts ``t_transient`` after the drive
    has reached ``omega`` at ``t_0``. No episode is ever cut as continuous flow (``max_slip`` plays no
    role) and no number of stops is asked for, so the measure has no ``K``: the drive is intermittent in
    the window when ``n_stops > 0``.

    Parameters
    ----------
    spatial : SpatialModel
        The drum.
    omega : float
        Constant drive of the window, ``> 0``.
    t_transient : float
        Time discarded after the drive reaches ``omega`` (``>= 0``).
    t_window : float
        Length of the window (``> 0``).
    theta0 : float or array of float, optional
        Initial interface angles at rest, in ``(0, theta_m)``.
    approach : (omega_start, t_hold, rate), optional
        Hold ``omega_start > 0`` for ``t_hold >= 0``, then ramp to ``omega`` at ``rate > 0``.
    rtol : float
        Solver tolerance (``atol = rtol / 100``), in ``[1e-14, 1e-6]``.
    sample_every : float, optional
        Sample the velocities at this interval (``> 0``) for ``interface_rest``.

    Returns
    -------
    RestFraction
        The fraction at rest, the stops and the longest episode in the window.

    Raises
    ------
    ParameterError
        On bad input.

    Examples
    --------
    >>> from drumflow.spatial import SpatialModel
    >>> r = rest_fraction(SpatialModel(cells=2), 3e-4, t_transient=1e3, t_window=5e3)
    >>> r.n_stops > 0 and 0 < r.rest_fraction < 1
    True
    """
    from ..protocol import piecewise

    spatial = _check_spatial(spatial)
    omega = check_finite("omega", omega, positive=True)
    t_transient = check_finite("t_transient", t_transient, nonneg=True)
    t_window = check_finite("t_window", t_window, positive=True)
    rtol = check_finite("rtol", rtol, positive=True)
    if not 1e-14 <= rtol <= 1e-6:
        raise ParameterError(f"rtol = {rtol:g} must lie in [1e-14, 1e-6]")
    th0 = _check_theta0(spatial, theta0)
    if approach is None:
        t0 = 0.0
        kw = {"omega": omega}
    else:
        try:
            w0, t_hold, rate = approach
        except (TypeError, ValueError):
            raise ParameterError(f"approach = {approach!r} must be (omega_start, t_hold, rate)") from None
        w0 = check_finite("approach omega_start", w0, positive=True)
        t_hold = check_finite("approach t_hold", t_hold, nonneg=True)
        rate = check_finite("approach rate", rate, positive=True)
        if w0 == omega:
            raise ParameterError("approach omega_start must differ from omega (use approach=None)")
        t0 = t_hold + abs(omega - w0) / rate
        kw = {"protocol": piecewise([0.0, max(t_hold, 1e-9), t0 + (1e-9 if t_hold == 0 else 0.0)], [w0, w0, omega])}
        approach = (w0, t_hold, rate)
    a = t0 + t_transient
    b = a + t_window
    run = simulate_spatial(
        spatial,
        t_end=b,
        theta0=th0,
        rtol=rtol,
        atol=rtol * 1e-2,
        stop_on_continuous=False,
        sample_every=None if sample_every is None else check_finite("sample_every", sample_every, positive=True),
        **kw,
    )
    interface_rest = None
    if sample_every is not None:
        pr = run.profiles
        t = pr["t"].to_numpy()
        v = pr["v"].to_numpy()[(t >= a) & (t <= b)]
        interface_rest = tuple(float(x) for x in np.mean(v == 0.0, axis=0)) if v.size else None
    starts, ends, running = _episodes(run)
    b_run = min(b, run.t_final)
    over = (ends > a) & (starts < b_run)
    stopped = ends[:-1] if running else ends
    n_stops = int(np.count_nonzero((stopped > a) & (stopped <= b_run)))
    return RestFraction(
        cells=spatial.cells,
        omega=omega,
        t_start=a,
        t_window=t_window,
        rest_fraction=_rest_in(starts, ends, a, b_run) / (b_run - a) if b_run > a else math.nan,
        n_stops=n_stops,
        stop_rate=n_stops / t_window,
        longest_slip=float(np.max(ends[over] - starts[over])) if np.any(over) else 0.0,
        sliding_at_end=running,
        regime=run.regime,
        n_avalanches=run.n_avalanches,
        approach=approach,
        interface_rest=interface_rest,
    )


@dataclass(frozen=True)
class RestOmegaC:
    """The end of intermittency from the time at rest over a scan of drives (:func:`rest_omega_c`).

    Parameters
    ----------
    cells : int
        ``N``.
    lo, hi : float
        The bracket: ``lo`` is the largest drive at which some start still stops in the window, ``hi``
        the next drive above it (no start stops there, nor at any scanned drive above). NaN when no
        drive stops (``lo``) or the highest one still stops (``hi``).
    lo_all : float
        The largest drive at and below which every start at every scanned drive stops: between
        ``lo_all`` and ``hi`` stopping and flowing starts coexist (NaN if the lowest drive already has
        a flowing start).
    monotone : bool
        The fraction of stopping starts never rises with the drive.
    table : pandas.DataFrame
        One row per drive: ``omega``, ``rest_mean``, ``rest_min``, ``rest_max``, ``stop_rate``
        (mean over the starts), ``frac_stopping`` (starts with a stop in the window), ``longest_slip``.
    results : tuple of RestFraction
        Every run, in order of drive and start.
    t_transient, t_window, rtol : float
        As given.
    """

    cells: int
    lo: float
    hi: float
    lo_all: float
    monotone: bool
    table: object
    results: tuple
    t_transient: float
    t_window: float
    rtol: float

    @property
    def omega_c(self) -> float:
        """Midpoint of the bracket (NaN when it is open)."""
        return 0.5 * (self.lo + self.hi)

    @property
    def uncertainty(self) -> float:
        """Half the bracket, ``(hi - lo) / 2``."""
        return 0.5 * (self.hi - self.lo)


def rest_omega_c(
    spatial: SpatialModel,
    omegas,
    *,
    t_transient: float = 5e4,
    t_window: float = 1e5,
    starts: int = 1,
    spread: float = 0.5,
    seed: int = 0,
    refine: int = 0,
    approach: tuple[float, float, float] | None = None,
    rtol: float = REST_RTOL,
    progress=None,
) -> RestOmegaC:
    """The end of intermittency where the full stops vanish: :func:`rest_fraction` over drives and starts.

    At each drive the first start is the flat surface at ``theta_r``; the others are surfaces at rest
    with angles drawn uniformly in ``[theta_r, theta_r + spread (theta_m - theta_r)]``, one draw per
    start (``numpy`` ``default_rng(seed)``, the same profiles at every drive). A drive is intermittent
    when some start stops in the window. ``lo`` is the highest intermittent drive, ``hi`` the next one;
    ``refine`` bisection steps then narrow ``[lo, hi]`` with the same predicate.

    Parameters
    ----------
    spatial : SpatialModel
        The drum.
    omegas : sequence of float
        At least two strictly increasing drives ``> 0``.
    t_transient, t_window : float
        As in :func:`rest_fraction`.
    starts : int
        Initial profiles per drive (``>= 1``).
    spread : float
        Width of the random initial angles, as a fraction of ``theta_m - theta_r``, in ``[0, 1)``.
    seed : int
        Seed of the initial profiles.
    refine : int
        Bisection steps on ``[lo, hi]`` (``>= 0``; each costs ``starts`` runs).
    approach : (omega_start, t_hold, rate), optional
        As in :func:`rest_fraction` (for example from continuous flow, for the down branch).
    rtol : float
        Solver tolerance.
    progress : callable, optional
        Called with each :class:`RestFraction` as it is computed.

    Returns
    -------
    RestOmegaC
        The bracket and the per-drive table.

    Raises
    ------
    ParameterError
        On bad input.
    """
    import pandas as pd

    spatial = _check_spatial(spatial)
    try:
        ws = np.asarray(omegas, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError("omegas must be a sequence of numbers") from None
    if ws.size < 2 or not np.all(np.isfinite(ws)) or np.any(ws <= 0) or np.any(np.diff(ws) <= 0):
        raise ParameterError("omegas must be at least two strictly increasing drives > 0")
    n_starts = check_count("starts", starts)
    refine = check_count("refine", refine, minimum=0)
    spread = check_finite("spread", spread, nonneg=True)
    if not spread < 1:
        raise ParameterError(f"spread = {spread:g} must lie in [0, 1)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed = {seed!r} must be a non-negative integer")
    m = spatial.model
    rng = np.random.default_rng(int(seed))
    profiles = [None] + [
        m.theta_r + spread * (m.theta_m - m.theta_r) * rng.random(spatial.interfaces) for _ in range(n_starts - 1)
    ]
    runs: dict[float, list[RestFraction]] = {}

    def at(w: float) -> list[RestFraction]:
        if w not in runs:
            out = []
            for th in profiles:
                r = rest_fraction(
                    spatial, w, t_transient=t_transient, t_window=t_window, theta0=th, approach=approach, rtol=rtol
                )
                if progress is not None:
                    progress(r)
                out.append(r)
            runs[w] = out
        return runs[w]

    def stops(w: float) -> bool:
        return any(r.n_stops > 0 for r in at(w))

    flags = [stops(float(w)) for w in ws]
    if any(flags):
        k = max(i for i, f in enumerate(flags) if f)
        lo = float(ws[k])
        hi = float(ws[k + 1]) if k + 1 < ws.size else math.nan
    else:
        lo = hi = math.nan
    if math.isfinite(lo) and math.isfinite(hi):
        for _ in range(refine):
            mid = 0.5 * (lo + hi)
            if stops(mid):
                lo = mid
            else:
                hi = mid
    rows = []
    for w in sorted(runs):
        rs = runs[w]
        rest = np.array([r.rest_fraction for r in rs])
        rows.append(
            {
                "omega": w,
                "rest_mean": float(rest.mean()),
                "rest_min": float(rest.min()),
                "rest_max": float(rest.max()),
                "stop_rate": float(np.mean([r.stop_rate for r in rs])),
                "frac_stopping": float(np.mean([r.n_stops > 0 for r in rs])),
                "longest_slip": float(max(r.longest_slip for r in rs)),
            }
        )
    table = pd.DataFrame(rows)
    frac = table["frac_stopping"].to_numpy()
    full = np.flatnonzero(frac < 1)
    lo_all = (
        math.nan
        if full.size and full[0] == 0
        else float(table["omega"].iloc[(full[0] if full.size else len(frac)) - 1])
    )
    return RestOmegaC(
        cells=spatial.cells,
        lo=lo,
        hi=hi,
        lo_all=lo_all,
        monotone=bool(np.all(np.diff(frac) <= 0)),
        table=table,
        results=tuple(r for w in sorted(runs) for r in runs[w]),
        t_transient=t_transient,
        t_window=t_window,
        rtol=rtol,
    )


@dataclass(frozen=True)
class RampRest:
    """Time at rest along one up-down ramp (:func:`rest_fraction_along_ramp`).

    Parameters
    ----------
    cells : int
        ``N``.
    rate, omega_low, omega_high, offset : float
        The ramp (``omega_low`` is held for ``offset`` first).
    table : pandas.DataFrame
        One row per window: ``t0``, ``t1``, ``omega`` (at the window's middle), ``leg`` (``"up"``,
        ``"down"`` or ``"hold"``), ``rest_fraction``, ``n_stops``.
    omega_plus : float
        ``omega`` at the last full stop before the turn (NaN if none on the way up).
    omega_minus : float
        ``omega`` at the first full stop after the turn (NaN if none on the way down).
    dplus, dminus : float
        ``rate`` times the interval between the last two stops before the turn, and between the first two
        after it: how far the drive moves between stops there, the resolution of ``omega_plus`` and
        ``omega_minus`` (NaN with fewer than two such stops).
    quiet : float
        Time from the last stop before the turn to the first after it (the flow that crosses the turn).
    longest_up : float
        Longest avalanche that ended on the way up (B to stop).
    n_avalanches : int
        Avalanches of the run.
    """

    cells: int
    rate: float
    omega_low: float
    omega_high: float
    offset: float
    table: object
    omega_plus: float
    omega_minus: float
    dplus: float
    dminus: float
    quiet: float
    longest_up: float
    n_avalanches: int

    @property
    def width(self) -> float:
        """``omega_plus - omega_minus``: positive for a loop (the flow outlives, on the way down, the drive at which it
        still stopped on the way up)."""
        return self.omega_plus - self.omega_minus


def rest_fraction_along_ramp(
    spatial: SpatialModel,
    rate: float,
    omega_low: float,
    omega_high: float,
    *,
    window: float,
    offset: float = 0.0,
    rtol: float = REST_RTOL,
) -> RampRest:
    """The whole surface's time at rest in windows along a ramp ``omega_low -> omega_high -> omega_low`` (``D0 = 0``).

    Unlike :func:`spatial_ramp`, which asks the slip that crosses the turn to have outlasted every
    earlier avalanche (and reads nothing when the avalanches near the end are as long as the ramp can
    tell apart), this reads the full stops themselves: ``omega_plus`` is the drive at the last stop
    before the turn and ``omega_minus`` the drive at the first stop after it. A loop is
    ``omega_minus < omega_plus`` by more than the drive's motion between stops there (``dplus``,
    ``dminus``).

    Parameters
    ----------
    spatial : SpatialModel
        The drum.
    rate : float
        ``|d omega / dt| > 0``.
    omega_low, omega_high : float
        The turning points, ``0 <= omega_low < omega_high`` (the run starts from rest at ``theta_r``;
        a drive of 0 never loads it).
    window : float
        Length of the windows of the table (``> 0``).
    offset : float
        Time ``omega_low`` is held before the ramp (``>= 0``).
    rtol : float
        Solver tolerance (``atol = rtol / 100``), in ``[1e-14, 1e-6]``.

    Returns
    -------
    RampRest
        The windows and the reading.

    Raises
    ------
    ParameterError
        On bad input.
    """
    import pandas as pd

    from ..protocol import check_ramp, up_down

    spatial = _check_spatial(spatial)
    rate, _, lo, hi, offset = check_ramp(rate, 0.0, omega_low, omega_high, offset)
    window = check_finite("window", window, positive=True)
    rtol = check_finite("rtol", rtol, positive=True)
    if not 1e-14 <= rtol <= 1e-6:
        raise ParameterError(f"rtol = {rtol:g} must lie in [1e-14, 1e-6]")
    proto = up_down(lo, hi, rate, t0=offset)
    t_turn = offset + (hi - lo) / rate
    t_end = proto.t_end
    if t_end / window > 1e6:
        raise ParameterError(f"window = {window:g} makes more than 1e6 windows of a ramp lasting {t_end:g}")
    run = simulate_spatial(spatial, protocol=proto, t_end=t_end, rtol=rtol, atol=rtol * 1e-2, stop_on_continuous=False)
    starts, ends, running = _episodes(run)
    stops = ends[:-1] if running else ends
    edges = np.arange(0.0, t_end, window)
    rows = []
    for a in edges:
        b = min(a + window, t_end)
        mid = 0.5 * (a + b)
        leg = "hold" if mid < offset else ("up" if mid < t_turn else "down")
        rows.append(
            {
                "t0": a,
                "t1": b,
                "omega": float(proto(mid)),
                "leg": leg,
                "rest_fraction": _rest_in(starts, ends, a, b) / (b - a),
                "n_stops": int(np.count_nonzero((stops > a) & (stops <= b))),
            }
        )
    up = stops[stops < t_turn]
    down = stops[stops >= t_turn]
    nan = math.nan
    ended_up = (ends <= t_turn) & np.r_[np.ones(len(stops), bool), np.zeros(int(running), bool)]
    return RampRest(
        cells=spatial.cells,
        rate=rate,
        omega_low=lo,
        omega_high=hi,
        offset=offset,
        table=pd.DataFrame(rows),
        omega_plus=float(proto(up[-1])) if up.size else nan,
        omega_minus=float(proto(down[0])) if down.size else nan,
        dplus=rate * float(up[-1] - up[-2]) if up.size > 1 else nan,
        dminus=rate * float(down[1] - down[0]) if down.size > 1 else nan,
        quiet=float((down[0] if down.size else run.t_final) - (up[-1] if up.size else 0.0)),
        longest_up=float(np.max(ends[ended_up] - starts[ended_up])) if np.any(ended_up) else nan,
        n_avalanches=run.n_avalanches,
    )
