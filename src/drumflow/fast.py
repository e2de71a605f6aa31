"""The fast path for noisy avalanche statistics at constant drive (``simulate(..., method="fast")``).

:func:`simulate_fast` returns the :class:`~drumflow.run.Run` of :func:`drumflow.simulate`,
with the same avalanche table (columns, phase definitions, micro-slip rule), from many
independent chains run in parallel by :mod:`drumflow._fastkernel`: the loading A -> B is
an exact inverse-Gaussian first-passage time, and the slip B -> A is integrated with
error-controlled steps, short only where the noise decides an event. Chain ``i`` draws
from its own xoshiro256** stream seeded by the ``i``-th child of ``SeedSequence(seed)``, so
a result depends on ``seed``, ``chains`` and ``avalanches`` but not on ``threads``. Every
chain but the first discards ``burn_in`` avalanches. The scheme, why it is exact where it
is, and its step control: ``docs/theory/fast-path.md``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from ._version import __version__
from .avalanches import columns as table_columns
from .defaults import DEFAULT_CHAINS, MICROSLIP_FLOOR, MICROSLIP_THRESHOLD
from .interrupt import RunInterrupted, StopRequest, run_on_threads
from .limits import check_noise_range, default_t_max
from .model import DrumModel, ParameterError, check_count, check_finite
from .options import Bookkeeping, Drive, check_bookkeeping, check_drive, check_theta0
from .run import Run, chain_seed, seed_repr, seed_sequence

__all__ = ["FastSteps", "simulate_fast", "chain_seeds", "check_threads", "DEFAULT_CHAINS"]


@dataclass(frozen=True)
class FastSteps:
    """Step control of the fast path's slip integrator (:mod:`drumflow._fastkernel`).

    The defaults are checked at the precision users get: at 10^5 avalanches the means and
    standard deviations of ``tau_A .. tau_D`` agree with fixed-step Heun extrapolated to
    ``dt -> 0`` within 3 combined standard errors and the KS test passes at 1 %
    (``python benchmarks/bench_fast.py --fidelity``, numbers in ``benchmarks/README.md``).

    Parameters
    ----------
    rtol, atol : float
        Local error tolerances of the noise-free steps on ``v`` and ``theta`` (as in the
        deterministic kernel), used on the slow branch C -> D.
    fast_tol_factor : float
        B -> C and D -> A use tolerances this many times larger: their event times are
        far less sensitive to the local error than the slow drift of ``theta`` from C to D.
    h_min : float
        Shortest step: the resolution of the onset and of micro-slips near ``v = 0``
        (the fixed-step reference resolves them with ``dt = 0.005``).
    h_max : float
        Longest step.
    stability : float
        An explicit step never exceeds ``stability / |d f_v/d v|`` (Dormand-Prince is stable
        up to about 3.3 times the inverse rate of the fast relaxation of ``v``).
    eta : float
        Resolution of the events the noise decides: a step is short enough that the noise
        inside it moves the event function by at most about ``eta`` times its distance from
        zero (onset: ``h <= (eta v / (k_1 sqrt(D0)))^(2/3)``; peak C and fold D:
        ``h <= (eta g / (|dg/dtheta| sqrt(D0)))^2``, ``g`` the event function).
    h_fall : float
        Longest step from D to A (the bottleneck after the fold, whose passage time is
        sensitive to the noise).
    h_rise : float
        Longest step from B to C. A step's noise enters as one kick at its start (Strang
        splitting); while ``v`` is small its growth integrates ``theta - theta_m``, and
        longer kicks there widen the distribution of ``tau_B`` (by 1.7 % in its standard
        deviation without this limit, 6 standard errors at 10^5 avalanches).
    h_slow : float
        Longest Dormand-Prince step from C to D (the part of the slow branch near the fold,
        where ``v`` relaxes slowly onto the branch and so responds to the noise over a long
        time): without this limit the standard deviation of ``tau_D`` is 2.0 % too large.
    slow_v_weight : float
        Weight of the error estimate of ``v`` on the slow branch (Dormand-Prince steps):
        there ``v`` is slaved to ``theta`` and its local errors relax instead of accumulating;
        what matters is the error of ``theta``.
    fold_gap, h_fold : float
        Where ``v - v_r(theta) < fold_gap`` on the way to D the step is at most ``h_fold``:
        near the fold the response of ``v`` to the noise decides when D comes.
    exp_jacobian : float
        The exponential step (exact on the fast relaxation, no stability limit) is used on
        the slow branch where ``d f_v / d v < -exp_jacobian``; closer to the fold, Dormand-Prince.
    exp_v_weight : float
        Weight of the error estimate of ``v`` in the exponential steps (see ``slow_v_weight``;
        the local errors of ``v`` there relax within a step, the step is set by ``theta``).
    h_exp : float
        Longest exponential step.
    """

    rtol: float = 1e-6
    atol: float = 1e-8
    fast_tol_factor: float = 10.0
    h_min: float = 0.005
    h_max: float = 50.0
    stability: float = 3.0
    eta: float = 1.0
    h_fall: float = 2.0
    slow_v_weight: float = 0.1
    fold_gap: float = 0.05
    h_fold: float = 1.0
    exp_jacobian: float = 0.2
    exp_v_weight: float = 0.001
    h_exp: float = 20.0
    h_rise: float = 2.0
    h_slow: float = 3.0

    def __post_init__(self) -> None:
        for f in fields(self):
            positive = f.name not in ("fold_gap", "slow_v_weight", "exp_v_weight")
            object.__setattr__(
                self, f.name, check_finite(f.name, getattr(self, f.name), positive=positive, nonneg=not positive)
            )
        if not 1e-12 <= self.rtol <= 1e-2:
            raise ParameterError(f"rtol = {self.rtol:g} must lie in [1e-12, 1e-2]")
        if self.fast_tol_factor < 1:
            raise ParameterError(f"fast_tol_factor = {self.fast_tol_factor:g} must be >= 1")
        if self.h_max < self.h_min:
            raise ParameterError(f"h_max = {self.h_max:g} must be >= h_min = {self.h_min:g}")
        if self.stability > 3.3:
            raise ParameterError(
                f"stability = {self.stability:g} must be <= 3.3 (Dormand-Prince's real stability limit)"
            )
        for name in ("slow_v_weight", "exp_v_weight"):
            if getattr(self, name) > 1:
                raise ParameterError(f"{name} = {getattr(self, name):g} must lie in [0, 1]")


def chain_seeds(seed, chains: int) -> np.ndarray:
    """The xoshiro256** states of ``chains`` chains: ``(chains, 4)`` uint64.

    Chain ``i`` is seeded from ``SeedSequence(entropy, spawn_key + (i,))``, the
    ``i``-th child that ``SeedSequence.spawn`` would give, without changing ``seed``
    when it is a ``SeedSequence`` (so the same object always gives the same run).

    Parameters
    ----------
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
        The run's seed (:func:`drumflow.run.seed_sequence`).
    chains : int
        Number of chains.

    Returns
    -------
    numpy.ndarray
        ``(chains, 4)`` uint64: each chain's generator state, never all zero.

    Examples
    --------
    >>> s = chain_seeds(1, 3)
    >>> s.shape, s.dtype.name, bool((chain_seeds(1, 2) == s[:2]).all())
    ((3, 4), 'uint64', True)
    """
    ss = seed_sequence(seed)
    out = np.empty((chains, 4), dtype=np.uint64)
    for i in range(chains):
        st = chain_seed(ss, i).generate_state(4, np.uint64)
        if not st.any():  # xoshiro's one forbidden state (probability 2**-256)
            st[0] = np.uint64(0x9E3779B97F4A7C15)
        out[i] = st
    return out


def check_threads(threads) -> int:
    """``threads`` (``None``: all numba may use) as a valid thread count.

    Parameters
    ----------
    threads : int or None
        Threads asked for; ``None`` for all that numba may use (``NUMBA_NUM_THREADS``).

    Returns
    -------
    int
        The thread count, between 1 and ``NUMBA_NUM_THREADS``.

    Raises
    ------
    ParameterError
        For a count that is not an integer in that range.

    Examples
    --------
    >>> check_threads(1)
    1
    """
    import numba

    n_max = numba.config.NUMBA_NUM_THREADS
    if threads is None:
        return n_max
    return check_count("threads", threads, 1, n_max, " (the cores numba may use)")


def _run_chains(model, omega, noise, avalanches, seed, chains, threads, theta0, thr, max_slip, t_max, burn_in, Fc,
                progress):  # fmt: skip
    """Split ``avalanches`` over the chains, run the compiled kernel, wrap the rows in a :class:`Run`."""
    import numba

    from . import _fastkernel as FK

    per = np.full(chains, avalanches // chains, dtype=np.int64)
    per[: avalanches % chains] += 1
    offsets = np.zeros(chains + 1, dtype=np.int64)
    offsets[1:] = np.cumsum(per)
    n_burn = np.full(chains, burn_in, dtype=np.int64)
    n_burn[0] = 0  # chain 0 is the run's own first trajectory: its first row keeps tau_A = NaN
    if t_max is None:
        t_max = default_t_max(model, omega, int(per.max()) + burn_in)  # a chain's share and its burn-in
    Fc[FK.F_THR] = thr
    Fc[FK.F_FLOOR] = MICROSLIP_FLOOR
    Fc[FK.F_MAXSLIP] = max_slip
    Fc[FK.F_TMAX] = t_max
    states = chain_seeds(seed, chains)
    rows = np.full((avalanches, FK.NROW), np.nan)
    outs = np.zeros((chains, FK.NOUT))
    p = model.kernel_params()
    bar = _bar(progress, avalanches)

    def work() -> None:
        # numba's thread count is a property of the calling thread: set it in the worker
        numba.set_num_threads(threads)
        FK.run_fast(p, float(omega), float(noise), Fc, states, rows, offsets, n_burn, float(theta0), outs, stop.flag)

    def show() -> None:
        # the chains keep outs[:, O_NROWS] up to date; a torn read only misdraws the bar once
        if bar is not None:
            bar.update(int(outs[:, FK.O_NROWS].sum()) - bar.n)

    # The kernel runs on a worker thread so that the main thread stays responsive: it moves the
    # bar and takes Ctrl-C, which the chains see through stop.flag within about a millisecond.
    try:
        with StopRequest() as stop:
            run_on_threads([work], 1, stop, show)
    finally:
        if bar is not None:
            bar.close()
    got = outs[:, FK.O_NROWS].astype(np.int64)
    keep = np.concatenate([np.arange(offsets[i], offsets[i] + got[i]) for i in range(chains)])
    chain = np.repeat(np.arange(chains, dtype=np.int64), got)
    status = outs[:, FK.O_STATUS].astype(np.int64)
    regime = "continuous" if np.any(status == FK.STATUS_CONTINUOUS) else "intermittent"
    # a Ctrl-C that came as the chains ended still stops the caller
    interrupted = bool(np.any(status == FK.STATUS_STOPPED)) or stop.requested
    meta = {
        "drumflow_version": __version__,
        "model": model.params(),
        "protocol": {"times": [0.0], "omegas": [float(omega)]},
        "noise": noise,
        "method": "fast",
        "seed": seed_repr(seed_sequence(seed)),
        "chains": chains,
        "initial": {"t0": 0.0, "v0": 0.0, "theta0": theta0},
        "microslip_threshold": thr,
        "max_slip": max_slip,
        "t_max": t_max,
        "avalanches_requested": avalanches,
        "burn_in": burn_in,
        "chain_rows": got.tolist(),
        "chains_continuous": int(np.sum(status == FK.STATUS_CONTINUOUS)),
        "n_loading_draws": int(outs[:, FK.O_NDRAWS].sum()),
        "steps_taken": {
            "B-C": int(outs[:, FK.O_STEPS_BC].sum()),
            "C-D": int(outs[:, FK.O_STEPS_CD].sum()),
            "D-A": int(outs[:, FK.O_STEPS_DA].sum()),
            "retried": int(outs[:, FK.O_NREJ].sum()),
            "exponential": int(outs[:, FK.O_STEPS_EXP].sum()),
        },
    }
    if interrupted:
        meta["interrupted"] = True
    run = Run(
        columns=table_columns(rows[keep], chain),
        regime=regime,
        n_microslips=int(outs[:, FK.O_NMICRO].sum()),
        samples=None,
        t_final=float(outs[:, FK.O_T].sum()),
        v_final=float(outs[0, FK.O_V]),
        theta_final=float(outs[0, FK.O_TH]),
        n_steps=int(outs[:, FK.O_NSTEPS].sum()),
        metadata=meta,
    )
    if interrupted:
        raise RunInterrupted(run)
    return run


def _bar(enabled: bool, total: int):
    if not enabled:
        return None
    import sys

    from tqdm.auto import tqdm

    if not sys.stderr.isatty():
        return None
    return tqdm(total=total, unit="aval", leave=False, dynamic_ncols=True)


def _fast_controls(steps: FastSteps) -> np.ndarray:
    """The kernel's control vector for a :class:`FastSteps` (limits are filled in by :func:`_run_chains`)."""
    from . import _fastkernel as FK

    Fc = np.zeros(FK.NFCTRL)
    Fc[FK.F_RTOL] = steps.rtol
    Fc[FK.F_ATOL] = steps.atol
    Fc[FK.F_FASTW] = 1.0 / steps.fast_tol_factor
    Fc[FK.F_HMIN] = steps.h_min
    Fc[FK.F_HMAX] = steps.h_max
    Fc[FK.F_STAB] = steps.stability
    Fc[FK.F_ETA] = steps.eta
    Fc[FK.F_HFALL] = steps.h_fall
    Fc[FK.F_SLOWW] = steps.slow_v_weight
    Fc[FK.F_FOLDGAP] = steps.fold_gap
    Fc[FK.F_HFOLD] = steps.h_fold
    Fc[FK.F_JEXP] = steps.exp_jacobian
    Fc[FK.F_EXPW] = steps.exp_v_weight
    Fc[FK.F_HEXP] = steps.h_exp
    Fc[FK.F_HRISE] = steps.h_rise
    Fc[FK.F_HSLOW] = steps.h_slow
    return Fc


def simulate_fast(
    model: DrumModel | None = None,
    omega: float | None = None,
    noise: float | None = None,
    avalanches: int | None = None,
    seed: int | np.random.SeedSequence | None = None,
    *,
    chains: int = DEFAULT_CHAINS,
    threads: int | None = None,
    theta0: float | None = None,
    microslip_threshold: float = MICROSLIP_THRESHOLD,
    max_slip: float | None = None,
    t_max: float | None = None,
    burn_in: int = 1,
    steps: FastSteps | None = None,
    progress: bool = False,
) -> Run:
    """Avalanche statistics at constant ``omega`` and noise ``D0 > 0``, fast.

    Parameters
    ----------
    model : DrumModel, optional
        Parameters (the paper's defaults if omitted).
    omega : float
        Constant drive, ``> 0``.
    noise : float
        ``D0 > 0``: ``<eta(t) eta(t')> = D0 delta(t - t')`` on ``theta``.
    avalanches : int
        Number of rows of the table (all chains together).
    seed : int or SeedSequence, optional
        Root seed; chain ``i`` uses its ``i``-th spawned child.
    chains : int
        Independent trajectories (at most ``avalanches``); the result depends on it.
    threads : int, optional
        Threads to run the chains on (default: all numba may use); the result does
        not depend on it.
    theta0 : float, optional
        Angle at rest at the start of every chain (default ``theta_r``).
    microslip_threshold : float
        Slip episodes whose peak stays below it are micro-slips (part of loading).
    max_slip : float, optional
        A slip longer than this is continuous flow (default as :func:`drumflow.simulate`:
        ``max(2e4, 20 / rho)``); the chain stops there, and the regime is ``"continuous"``
        if any chain did.
    t_max : float, optional
        Time limit of each chain (default :func:`drumflow.limits.default_t_max` of a chain's
        avalanches and its burn-in).
    burn_in : int
        Avalanches discarded at the start of every chain but the first.
    steps : FastSteps, optional
        Step control of the slip integrator.
    progress : bool
        Show a progress bar (on a terminal); the chains then run in batches.

    Returns
    -------
    Run
        ``avalanches`` (the table of :func:`drumflow.simulate`), ``regime``,
        ``n_microslips``, ``n_steps`` (slip steps of all chains), ``t_final`` (the
        simulated time of all chains together, so that ``n_avalanches / t_final`` is a
        rate), ``metadata`` (with ``chains``, ``chain_rows``, ``step_control``, and the
        steps taken per phase in ``steps_taken``).

    Examples
    --------
    >>> run = simulate_fast(omega=3e-4, noise=1e-8, avalanches=8, seed=1, chains=2)
    >>> len(run.avalanches), run.regime
    (8, 'intermittent')
    """
    model = DrumModel() if model is None else model
    if not isinstance(model, DrumModel):
        raise ParameterError("model must be a DrumModel")
    if omega is None:
        raise ParameterError("omega (the constant drive) is required")
    drive = check_drive(omega, None, 0.0 if noise is None else noise)
    if drive.noise == 0:
        raise ParameterError(
            "noise = 0: the fast path is for noisy runs; use simulate(..., method='dopri5') for D0 = 0"
        )
    check_noise_range(model, drive.omega, drive.noise)
    avalanches = check_count("avalanches", avalanches)
    book = check_bookkeeping(
        model, drive.protocol, microslip_threshold=microslip_threshold, max_slip=max_slip, t_max=t_max,
        sample_every=None, stop_on_continuous=True,
    )  # fmt: skip
    return _simulate_fast(
        model, drive, avalanches, seed, book, chains=chains, threads=threads, theta0=check_theta0(model, theta0),
        burn_in=burn_in, steps=steps, progress=progress,
    )  # fmt: skip


def _simulate_fast(
    model: DrumModel, drive: Drive, avalanches: int, seed, book: Bookkeeping, *, chains: int, threads: int | None,
    theta0: float, burn_in: int = 1, steps: FastSteps | None = None, progress: bool = False,
) -> Run:  # fmt: skip
    """The fast path on validated settings (:mod:`drumflow.options`), for :func:`simulate_fast` and :func:`drumflow.simulate`.

    ``drive`` is constant and noisy (within :func:`drumflow.limits.check_noise_range`),
    ``avalanches`` a count and ``theta0`` an angle; what only the fast path takes (``chains``, at
    most ``avalanches``, ``threads``, ``burn_in``, ``steps``) is checked here.
    """
    steps = FastSteps() if steps is None else steps
    if not isinstance(steps, FastSteps):
        raise ParameterError("steps must be a FastSteps")
    chains = min(check_count("chains", chains), avalanches)
    threads = check_threads(threads)
    burn_in = check_count("burn_in", burn_in, 0)
    Fc = _fast_controls(steps)
    run = _run_chains(
        model, drive.constant_omega, drive.noise, avalanches, seed, chains, threads, theta0, book.microslip_threshold,
        book.max_slip, book.t_max, burn_in, Fc, progress,
    )  # fmt: skip
    run.metadata["step_control"] = asdict(steps)
    return run
