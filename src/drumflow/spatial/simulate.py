"""Run the spatial drum: ``simulate_spatial(SpatialModel(cells=N), omega=..., noise=..., avalanches=K)``.

Python validates, packs the state and the protocol, calls a compiled kernel of
:mod:`drumflow.spatial._kernels` in chunks (growing the sample buffer when it fills) and
wraps the rows (a pandas table) and the profiles (an xarray Dataset) in a :class:`SpatialRun`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Literal

import numpy as np

from .._version import __version__
from ..avalanches import summary
from ..defaults import DEFAULT_DT, MICROSLIP_FLOOR, MICROSLIP_THRESHOLD, SPATIAL_RK4_DT
from ..interrupt import RunInterrupted, StopRequest, run_on_threads
from ..limits import check_creep, check_fixed_run, default_t_max
from ..model import ParameterError, check_count, check_finite
from ..options import check_bookkeeping, check_chains, check_drive, check_span, check_tolerances
from ..protocol import Protocol
from ..run import chain_seed, seed_repr, seed_sequence
from ..schema import SPATIAL_TABLE
from .model import SpatialModel

__all__ = [
    "SpatialRun",
    "simulate_spatial",
    "step_limit",
    "heun_step_limit",
    "default_step",
    "default_method",
    "COLUMNS",
    "METHODS",
]

#: Columns of the spatial avalanche table (``docs/spatial.md``; defined in
#: :data:`drumflow.schema.SPATIAL_TABLE`, with their dtypes and units).
COLUMNS: tuple[str, ...] = SPATIAL_TABLE.names
#: The columns :meth:`SpatialRun.summary` summarises (the phases, the extent of the avalanche, its peak).
SUMMARY_COLUMNS: tuple[str, ...] = ("tau_A", "tau_B", "tau_C", "tau_D", "duration", "size", "n_slipped", "v_peak")

Regime = Literal["intermittent", "continuous", "vertical"]
Method = Literal["heun", "rk4", "adaptive", "dopri5"]
METHODS = ("heun", "rk4", "adaptive", "dopri5")

#: Real-axis stability bounds ``h |lambda| <=`` of the fixed-step schemes: Heun (RK2) and the
#: classical RK4 (the root of ``|1 + z + z^2/2 + z^3/6 + z^4/24| = 1`` on the negative axis).
STABILITY_BOUND = {"heun": 2.0, "rk4": 2.785293563405282}
#: Default fixed steps before the stability cap (:func:`default_step`).
FIXED_STEP = {"heun": DEFAULT_DT, "rk4": SPATIAL_RK4_DT}

#: Defaults of ``method="adaptive"``: tolerances of the error estimate, longest step, shortest step,
#: the onset rule's ``eta`` (``h <= (eta v / (k_1 sqrt(D0)))^(2/3)``) and the longest step from onset to C.
ADAPTIVE_RTOL = 1e-4
ADAPTIVE_ATOL = 1e-5
ADAPTIVE_DT_MAX = 2.0
ADAPTIVE_HMIN = 1e-4
ADAPTIVE_ETA = 1.0
ADAPTIVE_HPEAK = 0.05


@dataclass
class SpatialRun:
    """The result of :func:`simulate_spatial`.

    Parameters
    ----------
    model : SpatialModel
        The drum that was run.
    avalanches : pandas.DataFrame
        One row per episode, onset at full rest to the next full rest (:data:`COLUMNS`).
    regime : {"intermittent", "continuous", "vertical"}
        ``"continuous"`` if the last episode lasted longer than ``max_slip``, ``"vertical"`` if
        the surface became vertical somewhere (outside the model).
    n_microslips : int
        Episodes whose peak stayed below the micro-slip threshold (counted from 1e-3).
    t_final : float
        The time at the end (summed over the chains).
    h_final, v_final, sliding_final : numpy.ndarray
        The final heights, velocities and which interfaces slide (chain 0's).
    mass_initial, mass_final : float
        ``sum_i h_i`` at the start and the end (conserved to round-off).
    n_steps : int
        Steps taken (summed over the chains).
    metadata : dict
        The run's settings and counts (``metadata["clusters"]``: the clusters per episode).
    profiles : xarray.Dataset or None
        ``h(x, t)``, ``v(x, t)`` and ``theta(x, t)`` when ``sample_every`` was given.
    episode_start : float
        Onset time of the episode still running at the end (NaN if the surface ended at rest; chain 0's).
    open_episode_time : float or None
        How long the episodes still running at the end had lasted, all chains together.
    slips : pandas.DataFrame or None
        Every finished slip of every interface after each chain's burn-in
        (:data:`drumflow.spatial.clusters.SLIP_COLUMNS` and ``chain``).
    clusters : pandas.DataFrame or None
        The avalanches as space-time clusters of those slips
        (:data:`drumflow.spatial.clusters.CLUSTER_TABLE`), each with the episode row it lies in.
    """

    model: SpatialModel
    avalanches: Any
    regime: Regime
    n_microslips: int
    t_final: float
    h_final: np.ndarray
    v_final: np.ndarray
    sliding_final: np.ndarray
    mass_initial: float
    mass_final: float
    n_steps: int
    metadata: dict = field(default_factory=dict)
    profiles: Any = None
    #: Onset time of the episode still running at the end (NaN if the surface ended at rest; chain 0's).
    episode_start: float = math.nan
    open_episode_time: float | None = None
    slips: Any = None
    clusters: Any = None

    @property
    def n_avalanches(self) -> int:
        return len(self.avalanches)

    @property
    def avalanche_clusters(self):
        """The avalanches as space-time clusters: the complete :attr:`clusters` that peak at the threshold.

        What the analyses of sizes, extents and tails read (:func:`drumflow.spatial.clusters.avalanche_clusters`
        with the run's ``microslip_threshold`` and ``open_slip_onset``: the clusters inside the episodes, and
        those of the episode still running that can no longer grow); ``None`` when the run kept no clusters.

        Returns
        -------
        pandas.DataFrame or None
            Rows of :data:`drumflow.spatial.clusters.CLUSTER_TABLE`.
        """
        from .clusters import avalanche_clusters

        if self.clusters is None:
            return None
        return avalanche_clusters(
            self.clusters, self.metadata["microslip_threshold"], self.metadata.get("open_slip_onset")
        )

    @property
    def sliding_time(self) -> float:
        """Time during which some interface slid in an avalanche: the durations, plus the episodes running at the end (all chains)."""
        d = float(np.sum(self.avalanches["duration"].to_numpy(dtype=float)))
        if self.open_episode_time is not None:
            return d + self.open_episode_time
        return d + (self.t_final - self.episode_start if math.isfinite(self.episode_start) else 0.0)

    @property
    def theta_final(self) -> np.ndarray:
        """Final interface angles."""
        return np.arcsin((self.h_final[:-1] - self.h_final[1:]) / self.model.spacing)

    def summary(self) -> dict:
        """The regime, the counts, and :func:`drumflow.avalanches.summary` of :data:`SUMMARY_COLUMNS`.

        Returns
        -------
        dict
            ``regime``, ``avalanches``, ``micro_slips`` and each column's statistics.
        """
        out = {"regime": self.regime, "avalanches": self.n_avalanches, "micro_slips": self.n_microslips}
        out.update(summary(self.avalanches, SUMMARY_COLUMNS))
        return out

    def cluster_summary(self) -> dict | None:
        """The avalanche clusters' count, local share and statistics (:func:`drumflow.avalanches.summary`).

        Returns
        -------
        dict or None
            ``clusters``, ``local`` (the share that stops short of a wall: ``j_first > 0`` or
            ``j_last < N - 2``) and the statistics of ``duration``, ``size``, ``n_slipped`` and
            ``v_peak`` of :attr:`avalanche_clusters`; ``None`` when the run kept no clusters.
        """
        from .clusters import wall_to_wall

        tab = self.avalanche_clusters
        if tab is None:
            return None
        short = ~wall_to_wall(tab, self.model.interfaces)
        out = {"clusters": len(tab), "local": float(short.mean()) if len(tab) else float("nan")}
        out.update(summary(tab, ("duration", "size", "n_slipped", "v_peak")))
        return out


def step_limit(spatial: SpatialModel, method: str = "heun") -> float:
    """Largest stable fixed step: ``b / (max |d(dv/dt)/dv| + 4 kappa + 4 coupling v_max)``.

    A bound of the eigenvalues of the drift the kernels integrate
    (:func:`drumflow.spatial._kernels.equations.drift`), from the parameters it reads
    (``kappa`` and ``coupling = lambda / l`` of :meth:`SpatialModel.surface_params
    <drumflow.spatial.model.SpatialModel.surface_params>`). ``b`` is the scheme's real-axis bound
    (:data:`STABILITY_BOUND`: 2 for Heun, 2.785 for RK4). The friction's rate is
    :meth:`~drumflow.model.DrumModel.fast_jacobian_bound`; the lateral viscosity's second
    difference ``kappa (v_{j-1} - 2 v_j + v_{j+1})`` has eigenvalues down to ``-4 kappa``; the last
    term is the angles' second difference ``coupling (Q_{j-1} - 2 Q_j + Q_{j+1})`` of the flux law
    :func:`drumflow.spatial.surface.flux` linearised (``dQ/dtheta = v cos``, eigenvalues down to
    ``-4``), with ``v_max = 1 / sqrt(beta)`` (``beta v^2 <= sin theta <= 1`` on a flowing
    interface). It falls as ``(N - 1)^{-2}`` for the ``"drum"`` layer.

    Parameters
    ----------
    spatial : SpatialModel
        The spatial model.
    method : {"heun", "rk4"}
        The fixed-step scheme.

    Returns
    -------
    float
        The step bound.

    Examples
    --------
    >>> round(step_limit(SpatialModel(cells=64)), 4), round(step_limit(SpatialModel(cells=64), "rk4"), 4)
    (0.1517, 0.2113)
    """
    m = spatial.model
    surf = spatial.surface_params()
    rate = m.fast_jacobian_bound() + 4.0 * surf.kappa + 4.0 * surf.coupling / math.sqrt(m.beta)
    return STABILITY_BOUND[method] / rate


def heun_step_limit(spatial: SpatialModel) -> float:
    """:func:`step_limit` of the Heun scheme (``2 / (...)``).

    Parameters
    ----------
    spatial : SpatialModel
        The spatial model.

    Returns
    -------
    float
        The largest stable Heun step.
    """
    return step_limit(spatial, "heun")


#: The largest fraction of :func:`step_limit` a default step takes. The bound assumes
#: ``v_max = 1 / sqrt(beta)`` (1.41) on every interface; measured peaks stay below 1.03.
STEP_FRACTION = 0.9


def default_step(spatial: SpatialModel, method: str = "heun") -> float:
    """The default fixed step of a noisy scheme: :data:`FIXED_STEP`, capped at ``0.9`` of :func:`step_limit`.

    Parameters
    ----------
    spatial : SpatialModel
        The spatial model.
    method : {"heun", "rk4"}
        The fixed-step scheme.

    Returns
    -------
    float
        ``min(FIXED_STEP[method], STEP_FRACTION * step_limit(spatial, method))``.

    Examples
    --------
    >>> default_step(SpatialModel(cells=16)), round(default_step(SpatialModel(cells=128)), 4)
    (0.05, 0.0378)
    >>> default_step(SpatialModel(cells=16), "rk4"), round(default_step(SpatialModel(cells=64), "rk4"), 3)
    (0.2, 0.19)
    """
    return min(FIXED_STEP[method], STEP_FRACTION * step_limit(spatial, method))


#: RK4's cost per step over Heun's (four drift evaluations and the interpolant against two; the event
#: scan): 2.4 from N = 32, 1.7 at N = 2, measured by ``benchmarks/bench_spatial.py`` (2026-12-16).
RK4_COST_RATIO = 2.4


def default_method(spatial: SpatialModel) -> str:
    """The faster fixed-step noisy scheme at its default step: ``"rk4"``, unless its stability limit caps its step.

    RK4 is chosen while its default step is more than :data:`RK4_COST_RATIO` times Heun's, which is
    up to ``N = 82`` for the paper's parameters and the drum layer. Beyond, both steps are capped by
    stability and Heun's cheaper step covers a time span faster (0.59 of the time at ``N = 128``).

    Parameters
    ----------
    spatial : SpatialModel
        The spatial model.

    Returns
    -------
    str
        ``"rk4"`` or ``"heun"``.

    Examples
    --------
    >>> default_method(SpatialModel(cells=64)), default_method(SpatialModel(cells=128))
    ('rk4', 'heun')
    """
    return "rk4" if default_step(spatial, "rk4") > RK4_COST_RATIO * default_step(spatial, "heun") else "heun"


def simulate_spatial(
    spatial: SpatialModel | None = None,
    omega: float | None = None,
    *,
    protocol: Protocol | None = None,
    noise: float = 0.0,
    avalanches: int | None = None,
    t_end: float | None = None,
    seed: int | np.random.SeedSequence | None = None,
    dt: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    theta0=None,
    microslip_threshold: float = MICROSLIP_THRESHOLD,
    sample_every: float | None = None,
    t_max: float | None = None,
    max_slip: float | None = None,
    stop_on_continuous: bool | None = None,
    max_samples: int = 2_000_000,
    method: Method | None = None,
    chains: int = 1,
    threads: int | None = None,
    burn_in: int = 1,
    progress: bool = False,
) -> SpatialRun:
    """Simulate the spatial stick-slip drum from rest.

    Parameters
    ----------
    spatial : SpatialModel
        Columns, coupling and the local model (default ``SpatialModel()``: ``N = 2``, the paper's).
    omega : float, optional
        Constant drive ``omega > 0`` (give this or ``protocol``, exactly one).
    protocol : drumflow.protocol.Protocol, optional
        A drive protocol (ramps, steps) instead of a constant ``omega``.
    noise : float
        ``D0 >= 0``, the intensity of the noise on the mean angle: the drive's noise turns every
        interface by one increment of variance ``D0 dt``; local noise gives each interface its own,
        of variance ``D0 (N - 1) dt`` (:meth:`SpatialModel.interface_noise`).
        ``0``: adaptive Dormand-Prince (``rtol``, ``atol``); ``> 0``: a noisy scheme (``method``).
    avalanches : int, optional
        Stop after this many avalanches (episodes).
    t_end : float, optional
        Or stop at this time (a protocol alone runs to its end).
    seed : int or numpy.random.SeedSequence, optional
        Seed of the noise.
    dt, rtol, atol : float, optional
        The noisy solvers' step (``heun``: fixed, default :func:`default_step`, refused above
        :func:`heun_step_limit`; ``adaptive``: the longest, default :data:`ADAPTIVE_DT_MAX`) and the
        tolerances of the noise-free and the adaptive solvers.
    theta0 : float or array, optional
        Initial interface angles (default ``theta_r`` everywhere), at rest. The flat start is
        mirror-symmetric, and the drive's noise turns every interface alike: the surface leaves
        the symmetric orbit only as round-off grows, within about 10 episodes at ``N = 64``.
        Statistics leave that transient out (``burn_in`` on chains 1 and up; chain 0 keeps it).
    microslip_threshold : float
        Episodes whose peak velocity (all interfaces) stays below it are micro-slips.
    sample_every : float, optional
        Keep ``h``, ``v`` at this interval: ``run.profiles`` (xarray Dataset).
    t_max : float, optional
        The longest a run may last (as in :func:`drumflow.simulate`).
    max_slip : float, optional
        An episode longer than this (default ``max(2e4, 20 / rho)``) is continuous flow.
    stop_on_continuous : bool, optional
        Whether such an episode ends the run (default: for a constant drive).
    max_samples : int
        Refuse a run that would keep more profile samples than this.
    method : {"rk4", "heun", "adaptive", "dopri5"}, optional
        Default: ``"dopri5"`` without noise, :func:`default_method` with (``"rk4"`` up to ``N = 82``,
        then ``"heun"``). ``"rk4"``: the classical Runge-Kutta
        method on the noise's piecewise-linear path at the fixed step ``dt``
        (:func:`drumflow.spatial._kernels.run_sde_rk4`; fourth order in the drift, events on the
        step's cubic interpolant). ``"heun"``: stochastic Heun at the fixed step ``dt``, the
        reference of the checks. ``"adaptive"``: the Heun step, its length set by an error estimate
        (``rtol``, ``atol``; defaults :data:`ADAPTIVE_RTOL`, :data:`ADAPTIVE_ATOL`), at most ``dt``
        (default :data:`ADAPTIVE_DT_MAX`) and at most the stability limit at the current state,
        on one Brownian path (:func:`drumflow.spatial._kernels.run_sde_adaptive`).
    chains : int
        Independent trajectories from rest (noisy runs), ``avalanches`` shared among them
        (the first chains take the remainder); ``t_end`` applies to each. Chain 0 draws from
        ``seed`` itself, so ``chains = 1`` is the single trajectory; chain ``i > 0`` from the
        ``i``-th child of ``SeedSequence(seed)``. The table's ``chain`` column says which.
    threads : int, optional
        Threads that run the chains (default: all numba may use); the result does not depend on it.
    burn_in : int
        Avalanches discarded at the start of every chain but the first (the relaxation from the
        flat initial surface).
    progress : bool
        Show a progress bar on a terminal (avalanches of the table, or the chains' mean time). The
        kernels then return every :data:`PROGRESS_EVERY` time units and resume where they were,
        so the result is the same.

    Returns
    -------
    SpatialRun
        With several chains: ``t_final``, ``n_steps`` and ``n_microslips`` add up over the
        chains, the final state and ``episode_start`` are chain 0's, and ``regime`` is
        ``"continuous"`` (``"vertical"``) if any chain ended so. ``avalanches`` has one row per
        episode (onset at full rest to the next full rest); ``slips`` every finished slip of every
        interface, and ``clusters`` the avalanches as space-time clusters of those slips
        (:mod:`drumflow.spatial.clusters`), counted in ``metadata["clusters"]``.
    """
    from . import _kernels as K

    spatial = SpatialModel() if spatial is None else spatial
    if not isinstance(spatial, SpatialModel):
        raise ParameterError(f"spatial must be a SpatialModel, not {type(spatial).__name__}")
    model = spatial.model
    # the settings drumflow.simulate shares (drumflow.options), then the method and its own settings
    drive = check_drive(omega, protocol, noise)
    proto, noise = drive.protocol, drive.noise
    if method is None:
        method = default_method(spatial) if noise > 0 else "dopri5"
    if method not in METHODS:
        raise ParameterError(f"method = {method!r} must be one of {', '.join(METHODS)}")
    if (method == "dopri5") != (noise == 0):
        raise ParameterError(
            f"method = {method!r} needs noise {'= 0' if method == 'dopri5' else '> 0'} "
            "(dopri5 is the noise-free solver; heun, rk4 and adaptive are the noisy ones)"
        )
    span = check_span(avalanches, t_end, proto)  # a run from rest at t = 0
    avalanches, t_end = span.avalanches, span.t_end
    chains = check_chains(chains, span, noise_free=method == "dopri5")
    from ..fast import check_threads

    threads = check_threads(threads)
    burn_in = check_count("burn_in", burn_in, 0)
    use_sde = noise > 0
    if method == "adaptive":
        dt = check_finite("dt", ADAPTIVE_DT_MAX if dt is None else dt, positive=True)
        rtol = check_finite("rtol", ADAPTIVE_RTOL if rtol is None else rtol, nonneg=True)
        atol = check_finite("atol", ADAPTIVE_ATOL if atol is None else atol, positive=True)
    elif use_sde:
        if rtol is not None or atol is not None:
            raise ParameterError(
                f"rtol/atol are the tolerances of the noise-free and the adaptive solvers; a {method} run uses dt"
            )
        dt = check_finite("dt", default_step(spatial, method) if dt is None else dt, positive=True)
        limit = step_limit(spatial, method)
        if dt > limit:
            name = "stochastic Heun" if method == "heun" else "RK4"
            raise ParameterError(
                f"dt = {dt:g} is too large for {spatial.cells} cells: {name} is stable only for "
                f"dt <= {limit:.4g} ({STABILITY_BOUND[method]:.4g} / (fastest friction rate + 4 kappa + 4 coupling v_max))"
            )
        # the work and the stiffness of fast continuous flow, as for the 0-D model (drumflow.limits)
        check_fixed_run(model, float(np.max(proto.omegas)), dt, t_span=t_end, avalanches=avalanches)
    else:
        if dt is not None:
            raise ParameterError("dt is the step of the noisy solver; a noise-free run uses rtol and atol")
        tol = check_tolerances(rtol, atol)
        rtol, atol = tol.rtol, tol.atol
    bad_theta = f"theta0 must be one angle or {spatial.interfaces} angles in (0, pi/2)"
    try:
        th0 = np.asarray(model.theta_r if theta0 is None else theta0, dtype=float)
        th0 = np.broadcast_to(th0, (spatial.interfaces,)) if th0.ndim == 0 else th0
    except (TypeError, ValueError):
        raise ParameterError(bad_theta) from None
    if (
        th0.shape != (spatial.interfaces,)
        or not np.all(np.isfinite(th0))
        or np.any(th0 <= 0)
        or np.any(th0 >= math.pi / 2)
    ):
        raise ParameterError(bad_theta)
    book = check_bookkeeping(
        model, proto, microslip_threshold=microslip_threshold, max_slip=max_slip, t_max=t_max,
        sample_every=sample_every, stop_on_continuous=stop_on_continuous,
    )  # fmt: skip
    thr, max_slip, t_max, sample_every = book.microslip_threshold, book.max_slip, book.t_max, book.sample_every
    stop_on_continuous = book.stop_on_continuous
    if t_max is None and avalanches is not None and noise == 0 and proto.is_constant:
        # the 0-D model's creep end (exact at N = 2): below it a count of avalanches would run to t_max
        check_creep(model, float(proto.omegas[0]))
    if t_max is None:
        if t_end is not None:
            t_max = t_end
        else:
            # the longest chain's share of the count (the first chains take the remainder) and its burn-in
            share = -(-avalanches // chains)
            t_max = default_t_max(model, float(np.mean(proto.omegas)), share + burn_in)
    tstop = min(t_max, t_end) if t_end is not None else t_max
    if sample_every is not None and tstop / sample_every > max_samples:
        raise ParameterError(
            f"sample_every = {sample_every:g} keeps about {tstop / sample_every:.3g} profiles, more than "
            f"max_samples = {max_samples}: sample less often or run shorter"
        )
    ss = seed_sequence(seed) if use_sde else None
    if chains > 1 and sample_every is not None:
        raise ParameterError("sample_every keeps the profiles of one trajectory: give chains = 1")

    n = spatial.cells
    h0 = spatial.heights(th0)
    mass0 = float(np.sum(h0))
    Cc = np.zeros(K.NCTRL)
    Cc[K.C_RTOL] = rtol or 0.0
    Cc[K.C_ATOL] = atol or 0.0
    Cc[K.C_HMAX] = 1e3 if method != "adaptive" else dt
    Cc[K.C_HMIN] = ADAPTIVE_HMIN
    Cc[K.C_JV] = model.fast_jacobian_bound()
    if method == "adaptive":
        # v_s = k1 sqrt(D0) / eta, k1 = d(dv/dt)/dtheta at rest at theta_m (the onset rule)
        Cc[K.C_VSCALE] = _onset_rate(model) * math.sqrt(spatial.interface_noise(noise)) / ADAPTIVE_ETA
        Cc[K.C_HPEAK] = ADAPTIVE_HPEAK
    Cc[K.C_TSTOP] = tstop
    Cc[K.C_MAXSLIP] = max_slip if stop_on_continuous else math.inf
    Cc[K.C_THR] = thr
    Cc[K.C_FLOOR] = MICROSLIP_FLOOR
    Cc[K.C_SAMPLE] = sample_every or 0.0
    Cc[K.C_NTARGET] = avalanches if avalanches is not None else np.inf
    Cc[K.C_DT] = dt or 0.0
    Cc[K.C_D0] = spatial.interface_noise(noise)  # per interface: D0, or D0 (N - 1) for local noise
    Cc[K.C_COMMON] = 1.0 if spatial.noise_mode == "drive" else 0.0
    Cc[K.C_TPAUSE] = np.inf
    p = model.kernel_params()
    surf = spatial.surface_params()
    pt = np.ascontiguousarray(proto.times, dtype=np.float64)
    pw = np.ascontiguousarray(proto.omegas, dtype=np.float64)
    width = 2 + n + (n - 1)
    # avalanches per chain (the first chains take the remainder), and the burn-in of each
    per = [avalanches // chains + (i < avalanches % chains) for i in range(chains)] if avalanches is not None else None
    burn = [0] + [burn_in] * (chains - 1)
    # chain 0 draws from the run's own SeedSequence (so chains = 1 is the single trajectory of
    # before), chain i > 0 from its i-th spawned child
    seeds = [ss] + [chain_seed(ss, i) for i in range(1, chains)] if use_sde else [None]
    jobs = [
        _Chain(
            n=n, h0=h0, sample_every=sample_every, tstop=tstop, avalanches=None if per is None else per[i] + burn[i],
            burn=burn[i], seed=seeds[i], Cc=Cc.copy(), width=width,
        )
        for i in range(chains)
    ]  # fmt: skip
    dis = spatial.disorder_table()
    if spatial.disordered:
        # the stability bound of the friction over all interfaces' laws
        Cc[K.C_JV] = max(spatial._interface_model(a).fast_jacobian_bound() for a in (dis[:, 0].min(), dis[:, 0].max()))
        for job in jobs:
            job.Cc[K.C_JV] = Cc[K.C_JV]
    kernel = {"dopri5": K.run_det, "heun": K.run_sde, "rk4": K.run_sde_rk4, "adaptive": K.run_sde_adaptive}[method]
    from ..simulation import _progress

    bar = _progress(progress, avalanches, 0.0, tstop)
    tracker = None if bar is None else _Progress(bar, jobs, by_time=avalanches is None)
    # the kernels return to Python every `chunk` time units (Ctrl-C, the bar); they resume exactly
    chunk = PROGRESS_EVERY if method in ("dopri5", "adaptive") else min(PROGRESS_EVERY, STEP_CHUNK * dt)
    try:
        with StopRequest() as stop:
            runs = [
                partial(job.run, K, kernel, p, pt, pw, dis, surf, stop, chunk, tracker, i) for i, job in enumerate(jobs)
            ]
            if chains == 1 or threads == 1:
                for run_chain in runs:
                    run_chain()
            else:
                # the kernels release the GIL (nogil): each chain runs whole on one Python thread
                run_on_threads(runs, min(threads, chains), stop)
    finally:
        if bar is not None:
            bar.close()
    interrupted = any(job.stopped for job in jobs) or stop.requested  # a late Ctrl-C still stops the caller
    first = jobs[0]
    y, slip, R = first.y, first.slip, first.R
    regimes = [_regime(K, job.status, job.R, stop_on_continuous, max_slip) for job in jobs]
    regime: Regime = (
        "vertical" if "vertical" in regimes else "continuous" if "continuous" in regimes else "intermittent"
    )
    import pandas as pd

    blocks = [job.table_rows() for job in jobs]
    allrows = np.concatenate(blocks) if blocks else np.empty((0, K.NROW))
    chain = np.repeat(np.arange(chains, dtype=np.int64), [len(b) for b in blocks])
    table = pd.DataFrame(SPATIAL_TABLE.arrays(allrows, chain=chain))  # each column of its schema dtype
    from .clusters import SLIP_COLUMNS, cluster_table, clusters_per_episode

    slip_blocks = [job.table_slips(i) for i, job in enumerate(jobs)]
    slips = pd.DataFrame(np.concatenate(slip_blocks) if slip_blocks else np.empty((0, 6)),
                         columns=[*SLIP_COLUMNS, "chain"])  # fmt: skip
    slips = slips.astype({"j": np.int64, "chain": np.int64})
    clusters = pd.DataFrame(cluster_table(slips, table))
    meta = {
        "drumflow_version": __version__,
        "spatial": spatial.params(),
        "protocol": proto.describe(),
        "noise": noise,
        "interface_noise": spatial.interface_noise(noise),
        "method": method,
        "seed": seed_repr(ss),
        "theta0": th0.tolist() if np.ptp(th0) > 0 else float(th0[0]),
        "microslip_threshold": thr,
        "max_slip": max_slip,
        "t_max": t_max,
        "avalanches_requested": avalanches,
        "t_end": t_end,
    }
    if method in ("heun", "rk4"):
        meta["dt"] = dt
    elif method == "adaptive":
        meta["dt_max"], meta["rtol"], meta["atol"] = dt, rtol, atol
        meta["steps_rejected"] = int(sum(job.R[K.R_N_REJ] for job in jobs))
        meta["steps_at_stability_limit"] = int(sum(job.R[K.R_N_CAPPED] for job in jobs))
    else:
        meta["rtol"], meta["atol"] = rtol, atol
    # per chain, the earliest onset of a slip still open at the end: the running episode's clusters that
    # ended before it are complete avalanches (clusters.avalanche_clusters)
    meta["open_slip_onset"] = [job.open_slip_onset() for job in jobs]
    meta["clusters"] = clusters_per_episode(clusters, table, thr, meta["open_slip_onset"])
    if chains > 1:
        meta.update(chains=chains, burn_in=burn_in, chain_rows=[len(b) for b in blocks], chain_regimes=regimes)
    if interrupted:
        meta["interrupted"] = True
    profiles = None
    if sample_every is not None:
        samp = first.samp_chunks
        profiles = _profiles(spatial, np.concatenate(samp) if samp else np.empty((0, width)), meta)
    result = SpatialRun(
        model=spatial,
        avalanches=table,
        regime=regime,
        n_microslips=int(sum(job.R[K.R_N_MICRO] for job in jobs)),
        t_final=float(sum(job.R[K.R_T] for job in jobs)),
        h_final=y[:n].copy(),
        v_final=y[n : 2 * n - 1].copy(),
        sliding_final=slip.astype(bool),
        mass_initial=mass0,
        mass_final=float(np.sum(y[:n])),
        n_steps=int(sum(job.R[K.R_N_STEPS] for job in jobs)),
        metadata=meta,
        profiles=profiles,
        episode_start=float(R[K.R_T_B]) if R[K.R_INAV] != 0.0 else math.nan,
        open_episode_time=float(sum(job.R[K.R_T] - job.R[K.R_T_B] for job in jobs if job.R[K.R_INAV] != 0.0)),
        slips=slips,
        clusters=clusters,
    )
    if interrupted:
        raise RunInterrupted(result)
    return result


def _onset_rate(model) -> float:
    """``k1 = d(dv/dt)/d theta`` at ``v = 0``, ``theta = theta_m``: how fast a just-started interface accelerates per radian."""
    from .._equations import jacobian

    p = model.kernel_params()
    return float(jacobian(0.0, math.sin(p.theta_m), math.cos(p.theta_m), p)[1])


def _regime(K, status: int, R: np.ndarray, stop_on_continuous: bool, max_slip: float) -> Regime:
    """The regime of one chain from its kernel's last status."""
    if status == K.STATUS_CONTINUOUS:
        return "continuous"
    if status == K.STATUS_VERTICAL:
        return "vertical"
    if R[K.R_INAV] != 0.0 and not stop_on_continuous and R[K.R_T] - R[K.R_T_B] > max_slip:
        return "continuous"
    return "intermittent"


#: Rows of a chain's log of finished slips (the kernels return to Python to empty it when it fills;
#: 160 kB a chain, so that many chains stay small).
SLIP_LOG_ROWS = 1 << 12
#: Simulated time between the kernels' returns to Python (the progress bar, Ctrl-C).
PROGRESS_EVERY = 1000.0
#: A fixed-step kernel returns to Python after at most this many steps (a few hundredths of a second).
STEP_CHUNK = 100_000


class _Progress:
    """One progress bar for all chains: the table's avalanches so far, or the chains' mean time.

    Chains call :meth:`update` from their threads when their kernel pauses.
    """

    def __init__(self, bar, jobs: list, *, by_time: bool) -> None:
        import threading

        self.bar = bar
        self.by_time = by_time
        self.done = [0.0] * len(jobs)
        self.lock = threading.Lock()

    def update(self, index: int, t: float, n_kept: float) -> None:
        with self.lock:
            self.done[index] = t if self.by_time else max(0.0, n_kept)
            total = sum(self.done)
            self.bar.update_to(total / len(self.done) if self.by_time else total)


class _Chain:
    """One trajectory from rest: its state, its random stream, and the rows and samples it made.

    :meth:`run` calls the compiled kernel in chunks (the row and sample buffers are emptied
    when they fill) until a limit is met; the kernels hold no Python object but the
    ``Generator``, so several chains run on several threads at once.
    """

    def __init__(self, *, n, h0, sample_every, tstop, avalanches, burn, seed, Cc, width) -> None:
        from . import _kernels as K

        self.y = np.zeros(K.state_size(n))
        self.y[:n] = h0
        self.slip = np.zeros(n - 1, dtype=np.uint8)
        self.ever = np.zeros(n - 1, dtype=np.uint8)
        # the open slip of each interface, and the log of finished ones (the space-time clusters)
        self.iv = np.zeros((n - 1, K.NIV))
        self.ilog = np.empty((max(SLIP_LOG_ROWS, 4 * n), K.NSLIP))
        self.slip_chunks: list[np.ndarray] = []
        R = np.zeros(K.NREC)
        R[K.R_T_LASTA] = np.nan
        R[K.R_T_B] = np.nan
        R[K.R_J_B] = -1
        R[K.R_H] = 1e-3 if seed is None else min(Cc[K.C_DT], 0.05)
        R[K.R_NEXT_SAMPLE] = 0.0 if sample_every is not None else np.inf
        self.R = R
        self.Cc = Cc
        Cc[K.C_NTARGET] = avalanches if avalanches is not None else np.inf
        self.burn = burn
        self.rows = np.empty((avalanches if avalanches is not None else 4096, K.NROW))
        cap = 1 if sample_every is None else int(min(max(16, tstop / sample_every + 2), 1 << 16))
        self.samples = np.empty((cap, width))
        self.stack = np.empty((K.BRIDGE_DEPTH, n))
        self.rng = None if seed is None else np.random.Generator(np.random.PCG64(seed))
        self.row_chunks: list[np.ndarray] = []
        self.samp_chunks: list[np.ndarray] = []
        self.status = -1
        self.stopped = False

    def run(
        self, K, kernel, p, pt, pw, dis, surf, stop, chunk: float, tracker: _Progress | None = None, index: int = 0
    ):
        """Run the chain until a limit is met or ``stop`` is requested (then :attr:`stopped` is true).

        ``p``, ``dis`` and ``surf`` are the model as the kernels receive it: the friction
        parameters, the disorder table and the :class:`~drumflow.spatial.surface.Surface`.
        """
        y, slip, ever, R, Cc, rows, samples = self.y, self.slip, self.ever, self.R, self.Cc, self.rows, self.samples
        while True:
            # return to Python every `chunk` time units (Ctrl-C, the bar); the kernels resume exactly
            Cc[K.C_TPAUSE] = R[K.R_T] + chunk
            iv, ilog = self.iv, self.ilog
            if kernel is K.run_det:
                status = kernel(p, pt, pw, y, slip, ever, R, Cc, rows, samples, dis, surf, iv, ilog)
            elif kernel is K.run_sde or kernel is K.run_sde_rk4:
                status = kernel(p, pt, pw, y, slip, ever, R, Cc, rows, samples, self.rng, dis, surf, iv, ilog)
            else:
                status = kernel(
                    p, pt, pw, y, slip, ever, R, Cc, rows, samples, self.rng, self.stack, dis, surf, iv, ilog
                )  # fmt: skip
            if R[K.R_N_SLIPS] > 0:
                self.slip_chunks.append(ilog[: int(R[K.R_N_SLIPS])].copy())
                R[K.R_N_SLIPS] = 0
            if R[K.R_N_ROWS] > 0:
                self.row_chunks.append(rows[: int(R[K.R_N_ROWS])].copy())
                R[K.R_N_ROWS] = 0
            if R[K.R_N_SAMP] > 0:
                self.samp_chunks.append(samples[: int(R[K.R_N_SAMP])].copy())
                R[K.R_N_SAMP] = 0
            if tracker is not None:
                tracker.update(index, R[K.R_T], R[K.R_N_AV] - self.burn)
            if status in (K.STATUS_ROWS_FULL, K.STATUS_SAMPLES_FULL, K.STATUS_PAUSE):
                if stop.requested:
                    self.stopped = True
                    break
                continue
            break
        self.status = status

    def open_slip_onset(self) -> float | None:
        """The earliest onset among the interfaces sliding at the end (``None`` if the surface is at rest)."""
        from . import _kernels as K

        on = self.iv[self.slip != 0, K.IV_T_ON]
        return float(on.min()) if on.size else None

    def table_slips(self, index: int) -> np.ndarray:
        """The slips after the burn-in (from the first kept avalanche's onset on), with the chain ``index`` as a last column."""
        from . import _kernels as K

        s = np.concatenate(self.slip_chunks) if self.slip_chunks else np.empty((0, K.NSLIP))
        if self.burn:
            rows = np.concatenate(self.row_chunks) if self.row_chunks else np.empty((0, K.NROW))
            start = rows[self.burn, K.ROW_COLUMNS.index("t_B")] if len(rows) > self.burn else np.inf
            s = s[s[:, K.SL_T_ON] >= start]
        return np.column_stack([s, np.full(len(s), float(index))])

    def table_rows(self) -> np.ndarray:
        """The rows after the burn-in (the burnt-in avalanches are the relaxation from the initial flat surface)."""
        from . import _kernels as K

        rows = np.concatenate(self.row_chunks) if self.row_chunks else np.empty((0, K.NROW))
        return rows[self.burn :]


def _profiles(spatial: SpatialModel, S: np.ndarray, meta: dict):
    """The samples as an xarray Dataset: ``h(t, x)``, ``v(t, x_if)``, ``theta(t, x_if)``, ``omega(t)``, ``mass(t)``."""
    import xarray as xr

    n = spatial.cells
    h = S[:, 2 : 2 + n]
    v = S[:, 2 + n : 2 + 2 * n - 1]
    theta = np.arcsin(np.clip((h[:, :-1] - h[:, 1:]) / spatial.spacing, -1.0, 1.0))
    from ..io import units_of

    attrs = {k: str(v_) if isinstance(v_, (dict, list)) else v_ for k, v_ in meta.items() if v_ is not None}

    def var(dims, values, long_name: str, name: str):
        return (dims, values, {"long_name": long_name, "units": units_of(name)})

    return xr.Dataset(
        {
            "h": var(("t", "x"), h, "column height (mean 0)", "h"),
            "v": var(("t", "x_if"), v, "flowing-layer velocity at the interface", "v"),
            "theta": var(("t", "x_if"), theta, "local surface angle", "theta"),
            "omega": var(("t",), S[:, 1], "drive omega", "omega"),
            "mass": var(("t",), h.sum(axis=1), "sum of the column heights", "mass"),
        },
        coords={
            "t": var(("t",), S[:, 0], "time", "t"),
            "x": var(("x",), spatial.positions(), "position of the column along the surface", "x"),
            "x_if": var(("x_if",), spatial.interface_positions(), "position of the interface", "x_if"),
        },
        attrs=attrs,
    )
