"""Run the model: ``simulate(model, omega=..., noise=..., avalanches=N)``.

One way in for every method (scipy's ``solve_ivp`` habit): ``method="auto"`` takes the
fastest correct one, and an option that the chosen method does not use is refused rather
than ignored.

=========  ==========================================================================
method     what it is
=========  ==========================================================================
dopri5     ``noise = 0``: adaptive Dormand-Prince 5(4), events located on the dense output
fast       ``noise > 0``, constant ``omega``, a count of avalanches: exact loading, adaptive
           slip steps, parallel chains (:mod:`drumflow.fast`)
heun       ``noise > 0``, anything else (protocols, samples, a time span, a start in
           motion): stochastic Heun at a fixed step ``dt``
=========  ==========================================================================

Python only orchestrates: it validates, packs the model and protocol, calls a compiled
kernel (:mod:`drumflow._kernels`, :mod:`drumflow._fastkernel`) in chunks for the progress
bar, and wraps the rows in a :class:`~drumflow.run.Run`. Memory is ``O(avalanches + samples)``.
"""

from __future__ import annotations

import math
import os
import warnings
from functools import partial
from typing import Literal

import numpy as np

from . import _kernels as K
from ._version import __version__
from .avalanches import columns as table_columns
from .defaults import DEFAULT_CHAINS, DEFAULT_DT, MICROSLIP_FLOOR, MICROSLIP_THRESHOLD
from .fast import FastSteps, _simulate_fast, check_threads
from .interrupt import RunInterrupted, StopRequest, run_on_threads
from .limits import DriveWarning, check_creep, check_fixed_run, check_noise_range, default_t_max, drive_warning
from .model import NOISE_RATIO_LIMIT, DrumModel, NoiseWarning, ParameterError, check_finite
from .options import (
    Bookkeeping,
    Drive,
    Span,
    Tolerances,
    check_bookkeeping,
    check_chains,
    check_drive,
    check_span,
    check_theta0,
    check_tolerances,
)
from .protocol import Protocol
from .run import Regime, Run, chain_seed, seed_repr, seed_sequence
from .schema import ROW_TAU_B, ROW_TAU_C, ROW_TAU_D

__all__ = ["Run", "simulate", "METHODS", "stability_limit"]

#: The methods of :func:`simulate`.
METHODS = ("auto", "dopri5", "heun", "fast")

#: A run that does not stop on continuous flow (a ramp) is continuous at its end when the slip in
#: progress has lasted this many times longer than the longest avalanche (B to A) it completed.
_CONTINUOUS_FACTOR = 5.0

#: Steps one kernel call takes at most (a few hundredths of a second): the run then returns to
#: Python, which moves the bar and takes Ctrl-C; the steps themselves do not change.
STEP_CHUNK = 1_000_000

_BUF_ROWS = 1 << 16
_BUF_SAMPLES = 1 << 16

# what each method does not use, and why (for the refusal message)
_UNUSED = {
    "dopri5": {
        "dt": "its steps are error-controlled (rtol, atol); dt is the step of method 'heun'",
        "steps": "steps is the step control of method 'fast'",
        "threads": "a deterministic run is one trajectory",
    },
    "heun": {
        "rtol": "its step is fixed (dt); rtol is the tolerance of method 'dopri5'",
        "atol": "its step is fixed (dt); atol is the tolerance of method 'dopri5'",
        "steps": "steps is the step control of method 'fast'",
    },
    "fast": {
        "dt": "its slip steps are error-controlled (steps=FastSteps(...)); dt is the step of method 'heun'",
        "rtol": "its tolerances are steps=FastSteps(rtol=...); rtol is the tolerance of method 'dopri5'",
        "atol": "its tolerances are steps=FastSteps(atol=...); atol is the tolerance of method 'dopri5'",
    },
}


def stability_limit(model: DrumModel) -> float:
    """Largest stable stochastic-Heun step: ``2 / max |d(dv/dt)/dv|`` (real-axis RK2 limit).

    Parameters
    ----------
    model : DrumModel
        Parameters; the bound of the fast Jacobian comes from them
        (:meth:`~drumflow.model.DrumModel.fast_jacobian_bound`).

    Returns
    -------
    float
        The largest stable fixed step, in time units.
    """
    return 2.0 / model.fast_jacobian_bound()


#: Bytes one avalanche costs in memory: the kernel rows and the table (9 floats and the chain, twice).
_BYTES_PER_AVALANCHE = 2 * (9 * 8 + 8)
#: Bytes one trajectory sample costs (4 floats in the buffer and in the table).
_BYTES_PER_SAMPLE = 2 * 4 * 8


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # not available on this platform
        return None


def _check_memory(avalanches: int | None, n_samples: float) -> None:
    """Refuse up front a run whose table (or samples) cannot fit in this machine's memory."""
    need = (avalanches or 0) * _BYTES_PER_AVALANCHE + n_samples * _BYTES_PER_SAMPLE
    have = _physical_memory()
    if have is not None and need > 0.5 * have:
        what = (
            f"avalanches = {avalanches}"
            if avalanches and avalanches * _BYTES_PER_AVALANCHE >= need / 2
            else (f"{n_samples:.3g} samples (sample_every)")
        )
        raise ParameterError(
            f"{what} needs about {need / 2**30:.3g} GiB for its table, more than half of this machine's "
            f"{have / 2**30:.3g} GiB: ask for fewer, or split the job (drumflow sweep runs chunks and merges "
            "their statistics)"
        )


def _fast_unsupported(
    drive: Drive, span: Span, sample_every: float | None, v0: float, t0: float, stop_on_continuous: bool | None
) -> str | None:
    """Why the fast path cannot run these arguments (``None`` if it can)."""
    if not drive.protocol.is_constant:
        return "a varying protocol (it needs a constant omega)"
    if span.avalanches is None:
        return "a run without a count of avalanches"
    for name, bad in (
        ("t_end", span.t_end is not None),
        ("sample_every", sample_every is not None),
        ("v0", v0 != 0),
        ("t0", t0 != 0),
        ("stop_on_continuous=False", stop_on_continuous is False),
    ):
        if bad:
            return f"{name} (it returns avalanche statistics from rest at t0 = 0)"
    return None


def simulate(
    model: DrumModel | None = None,
    omega: float | None = None,
    *,
    protocol: Protocol | None = None,
    noise: float = 0.0,
    avalanches: int | None = None,
    t_end: float | None = None,
    seed: int | np.random.SeedSequence | None = None,
    method: Literal["auto", "dopri5", "heun", "fast"] = "auto",
    chains: int | None = None,
    dt: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    steps: FastSteps | None = None,
    threads: int | None = None,
    v0: float = 0.0,
    theta0: float | None = None,
    t0: float = 0.0,
    microslip_threshold: float = MICROSLIP_THRESHOLD,
    sample_every: float | None = None,
    t_max: float | None = None,
    max_slip: float | None = None,
    stop_on_continuous: bool | None = None,
    progress: bool = False,
) -> Run:
    """Simulate the stick-slip drum model.

    Parameters
    ----------
    model : DrumModel, optional
        Parameters (the paper's defaults if omitted).
    omega : float, optional
        Constant drive, ``> 0``. Exactly one of ``omega`` and ``protocol``.
    protocol : Protocol, optional
        A piecewise-linear drive ``omega(t)`` (see :mod:`drumflow.protocol`).
    noise : float
        ``D0 >= 0``: ``<eta(t) eta(t')> = D0 delta(t - t')`` on ``theta``.
    avalanches : int, optional
        Stop after this many avalanches (the first, without ``tau_A``, counts).
    t_end : float, optional
        Stop at this time instead. With a protocol and neither given, the protocol's last
        breakpoint.
    seed : int or SeedSequence, optional
        Seed of the noise; the same seed gives identical results. Chain ``i`` of a run
        with several chains uses the ``i``-th child of ``SeedSequence(seed)``.
    method : {"auto", "dopri5", "heun", "fast"}
        ``auto``: ``dopri5`` for ``noise = 0``; ``fast`` for ``noise > 0`` at constant
        ``omega`` with a count of avalanches from rest (and no samples); ``heun`` otherwise.
    chains : int, optional
        Independent trajectories, each from rest at ``theta0``; the table's ``chain``
        column says which row belongs to which. Default 64 for ``fast`` (at most
        ``avalanches``), 1 for ``heun``; ``chains=1`` is one continuous trajectory. Every
        chain but the first discards its first avalanche, so that every row but the very
        first has a real ``tau_A``.
    dt : float, optional
        Fixed step of ``heun`` (default 0.05).
    rtol, atol : float, optional
        Tolerances of ``dopri5`` (defaults 1e-10, 1e-12).
    steps : FastSteps, optional
        Step control of ``fast``.
    threads : int, optional
        Threads for several chains (default: all cores numba may use). Results do not
        depend on it.
    v0, theta0, t0 : float
        Initial state (default: at rest at ``theta_r``, ``t0 = 0``). A run that starts
        sliding (``v0 > 0``) does not count that first slip as an avalanche.
    microslip_threshold : float
        Slip episodes whose peak stays below it are micro-slips (part of loading).
    sample_every : float, optional
        Store ``t, v, theta, omega`` at this interval (one trajectory).
    t_max : float, optional
        Hard time limit, ``> 0`` (default :func:`drumflow.limits.default_t_max`: ten times the
        expected span of ``avalanches``, at most ``1e12``; ``t_end`` for a run to a time).
    max_slip : float, optional
        A slip longer than this is continuous flow (``inf``: never). Default ``max(2e4, 20 / rho)``
        (:func:`drumflow.limits.default_max_slip`). A run that goes on through continuous flow
        (``stop_on_continuous=False``, the default for a protocol) also ends ``"continuous"``
        when its last slip has lasted more than 5 times the longest avalanche it completed.
    stop_on_continuous : bool, optional
        Stop as soon as the flow is continuous (default: for constant drive only).
    progress : bool
        Show a progress bar (on a terminal).

    Returns
    -------
    Run
        ``metadata["method"]`` and the settings that method used (``dt`` for ``heun``,
        ``rtol``/``atol`` for ``dopri5``, ``step_control`` for ``fast``, ``chains``).

    Raises
    ------
    ParameterError
        For a value out of range, or an option the chosen method does not use. The settings
        shared with :func:`drumflow.spatial.simulate_spatial` are checked by :mod:`drumflow.options`:
        one mistake, one message in both.

    Examples
    --------
    >>> run = simulate(omega=3e-4, avalanches=3)
    >>> run.regime, len(run.avalanches), run.metadata["method"]
    ('intermittent', 3, 'dopri5')
    >>> simulate(omega=3e-4, noise=1e-8, avalanches=100, seed=1).metadata["method"]
    'fast'
    """
    model = DrumModel() if model is None else model
    if not isinstance(model, DrumModel):
        raise ParameterError("model must be a DrumModel")
    # the settings every method shares (drumflow.options), the method, then the method's own settings
    drive = check_drive(omega, protocol, noise)
    v0 = check_finite("v0", v0, nonneg=True)
    t0 = check_finite("t0", t0)
    span = check_span(avalanches, t_end, drive.protocol, t0=t0)
    book = check_bookkeeping(
        model, drive.protocol, microslip_threshold=microslip_threshold, max_slip=max_slip, t_max=t_max,
        sample_every=sample_every, stop_on_continuous=stop_on_continuous,
    )  # fmt: skip
    theta0 = check_theta0(model, theta0)
    why_not_fast = _fast_unsupported(drive, span, book.sample_every, v0, t0, stop_on_continuous)
    given = {"dt": dt, "rtol": rtol, "atol": atol, "steps": steps, "threads": threads}
    chosen = _choose_method(method, drive.noise, why_not_fast, given)
    chains = check_chains(chains, span, noise_free=chosen == "dopri5")
    if chosen == "heun" and chains not in (None, 1) and why_not_fast is not None:
        raise ParameterError(f"chains = {chains} does not support {why_not_fast}; use chains=1")
    dt = _heun_step(model, dt) if chosen == "heun" else None
    tol = check_tolerances(rtol, atol) if chosen == "dopri5" else None
    _check_run(model, drive, span, book, t0)

    w_const = drive.constant_omega  # a constant drive, given as omega or as a constant protocol
    if w_const is not None and span.avalanches is not None:
        if v0 == 0 and _flow_is_certain(model, w_const, drive.noise):
            return _certain_flow(model, w_const, drive.noise, chosen, seed, theta0, t0, span.avalanches)
        if drive.noise == 0 and book.t_max is None:
            check_creep(model, w_const)  # with its own t_max a run is bounded: it may look for creep
    if chosen == "fast":
        return _simulate_fast(
            model, drive, span.avalanches, seed, book, chains=DEFAULT_CHAINS if chains is None else chains,
            threads=threads, theta0=theta0, steps=steps, progress=progress,
        )  # fmt: skip
    return _simulate_trajectories(
        model, drive, span, book, chosen, seed=seed, chains=chains or 1, dt=dt, tol=tol, threads=threads, v0=v0,
        theta0=theta0, t0=t0, progress=progress,
    )  # fmt: skip


def _choose_method(method: str, noise: float, why_not_fast: str | None, given: dict) -> str:
    """The method that runs: ``method``, or the one ``"auto"`` takes.

    Refuses a method the arguments do not fit, and an option in ``given`` (``dt``, ``rtol``,
    ``atol``, ``steps``, ``threads``) that the method does not use (:data:`_UNUSED`).
    """
    if method not in METHODS:
        raise ParameterError(f"method = {method!r} must be one of {', '.join(METHODS)}")
    chosen = method
    if method == "auto":
        chosen = "dopri5" if noise == 0 else ("fast" if why_not_fast is None else "heun")
    how = f"method '{chosen}'" + (" (chosen by method='auto')" if method == "auto" else "")
    if chosen == "dopri5" and noise > 0:
        raise ParameterError("method = 'dopri5' is deterministic: it needs noise = 0")
    if chosen == "fast":
        if noise == 0:
            raise ParameterError("method = 'fast' is for noisy runs: it needs noise > 0 (use method 'dopri5')")
        if why_not_fast is not None:
            raise ParameterError(f"method = 'fast' does not support {why_not_fast}")
    for name, why in _UNUSED[chosen].items():
        if given[name] is not None:
            raise ParameterError(f"{name} = {given[name]!r} is not used by {how}: {why}")
    return chosen


def _heun_step(model: DrumModel, dt: float | None) -> float:
    """The fixed step of ``heun``: ``dt`` (default :data:`~drumflow.defaults.DEFAULT_DT`), ``> 0`` and stable."""
    dt = check_finite("dt", DEFAULT_DT if dt is None else dt, positive=True)
    limit = stability_limit(model)
    if dt > limit:
        raise ParameterError(
            f"dt = {dt:g} is too large: stochastic Heun is stable only for dt <= {limit:.4g} "
            "(2 / the fastest rate of the model)"
        )
    return dt


def _check_run(model: DrumModel, drive: Drive, span: Span, book: Bookkeeping, t0: float) -> None:
    """Refuse a run that cannot fit in memory or leaves the model's range; warn where it is outside the model's regime.

    The limits of :mod:`drumflow.limits` at the fastest drive of the run; the warnings point at
    the caller of :func:`simulate`.
    """
    # the time span sampled: t_end, or a protocol's end
    n_samples = (
        (span.t_end - t0) / book.sample_every if book.sample_every is not None and span.t_end is not None else 0.0
    )
    _check_memory(span.avalanches, max(n_samples, 0.0))
    w_ref, noise = drive.omega_max, drive.noise
    ratio = model.noise_ratio(w_ref, noise) if w_ref > 0 else math.nan
    if ratio > NOISE_RATIO_LIMIT:
        warnings.warn(
            f"noise = {noise:g} swamps the model at omega = {w_ref:g}: within one loading time the noise alone "
            f"spreads theta by {ratio:.3g} times theta_m - theta_r (DrumModel.noise_ratio; above "
            f"{NOISE_RATIO_LIMIT:g} the stick-slip cycle is lost in the noise)",
            NoiseWarning,
            stacklevel=3,
        )
    check_noise_range(model, w_ref, noise)  # refuse what leaves the model's range
    flow_msg = drive_warning(model, w_ref)
    if flow_msg is not None:
        warnings.warn(flow_msg, DriveWarning, stacklevel=3)


def _simulate_trajectories(
    model: DrumModel, drive: Drive, span: Span, book: Bookkeeping, method: str, *, seed, chains: int,
    dt: float | None, tol: Tolerances | None, threads: int | None, v0: float, theta0: float, t0: float,
    progress: bool,
) -> Run:  # fmt: skip
    """``dopri5`` (``tol``) and ``heun`` (``dt``) on validated settings: one trajectory, or independent ``heun`` chains."""
    use_sde = method == "heun"
    proto, noise, avalanches, t_end = drive.protocol, drive.noise, span.avalanches, span.t_end
    thr, max_slip, sample_every = book.microslip_threshold, book.max_slip, book.sample_every
    stop_on_continuous = book.stop_on_continuous
    rtol, atol = (tol.rtol, tol.atol) if tol is not None else (None, None)
    if use_sde:
        # the work and the stiffness of the run (drumflow.limits): a run that could not finish is refused
        check_fixed_run(
            model, drive.omega_max, dt, t_span=t_end - t0 if t_end is not None else None, avalanches=avalanches
        )
    per = _split(avalanches, chains) if avalanches is not None else np.array([0])
    t_max = book.t_max
    if t_max is None and t_end is not None:
        t_max = t_end  # a time-limited run (a ramp, say) runs to its end
    elif t_max is None:
        t_max = default_t_max(model, float(np.mean(proto.omegas)), int(per.max()) + 1, t0=t0)
    tstop = min(t_max, t_end) if t_end is not None else t_max
    ss = seed_sequence(seed) if use_sde else (seed_sequence(seed) if seed is not None else None)
    threads = check_threads(threads) if chains > 1 else 1

    Cc = np.zeros(K.NCTRL)
    Cc[K.C_RTOL] = rtol or 0.0
    Cc[K.C_ATOL] = atol or 0.0
    Cc[K.C_HMAX] = 1e3
    Cc[K.C_MAXSLIP] = max_slip if stop_on_continuous else math.inf
    Cc[K.C_THR] = thr
    Cc[K.C_FLOOR] = MICROSLIP_FLOOR
    Cc[K.C_SAMPLE] = sample_every or 0.0
    Cc[K.C_DT] = dt or 0.0
    Cc[K.C_D0] = noise
    Cc[K.C_TSTOP] = tstop
    job = _Trajectory(model, proto, use_sde, Cc, t0, v0, theta0, sample_every)

    bar = _progress(progress, avalanches, t0, tstop)
    try:
        with StopRequest() as stop:
            if chains == 1:
                rng = np.random.Generator(np.random.PCG64(ss)) if use_sde else None
                results = [job.run(avalanches, 0, rng, stop, bar)]
            else:
                results = _run_chain_threads(job, per, ss, threads, stop, bar)
    finally:
        if bar is not None:
            bar.close()
    # a Ctrl-C that came after the last check (the run had just ended) still stops the caller
    interrupted = any(r[3] for r in results) or stop.requested

    rows = np.concatenate([r[0] for r in results]) if results else np.empty((0, K.NROW))
    chain_col = np.concatenate([np.full(len(r[0]), i, dtype=np.int64) for i, r in enumerate(results)])
    S0 = results[0][2]
    sliding = [float(r[2][K.T] - r[2][K.E_T_B]) if r[2][K.E_PHASE] != K.PH_STICK else 0.0 for r in results]
    continuous = [d > max_slip for d in sliding]
    if not stop_on_continuous and rows.size:
        # a run that goes on through continuous flow (a ramp) can end in a slip shorter than max_slip
        # that is still far longer than any avalanche it completed: that is continuous flow too
        longest = float(np.nanmax(np.nansum(rows[:, [ROW_TAU_B, ROW_TAU_C, ROW_TAU_D]], axis=1)))  # B to A
        continuous = [c or d > _CONTINUOUS_FACTOR * longest for c, d in zip(continuous, sliding, strict=True)]
    if proto.is_constant and _flow_is_certain(model, float(proto.omegas[0]), noise):
        continuous = [c or d > 0 for c, d in zip(continuous, sliding, strict=True)]  # sliding: it never stops
    regime: Regime = "continuous" if any(continuous) else "intermittent"
    samples = None
    if sample_every is not None:
        import pandas as pd

        samples = pd.DataFrame(results[0][1], columns=list(K.SAMPLE_COLUMNS))
    meta = {
        "drumflow_version": __version__,
        "model": model.params(),
        "protocol": proto.describe(),
        "noise": noise,
        "method": method,
        "seed": seed_repr(ss),
        "chains": chains,
        "initial": {"t0": t0, "v0": v0, "theta0": theta0},
        "microslip_threshold": thr,
        "max_slip": max_slip,
        "t_max": t_max,
        "avalanches_requested": avalanches,
        "t_end": t_end,
    }
    if use_sde:
        meta["dt"] = dt
    else:
        meta["rtol"] = rtol
        meta["atol"] = atol
    if chains > 1:
        meta["burn_in"] = 1
        meta["chain_rows"] = [len(r[0]) for r in results]
        meta["chains_continuous"] = int(sum(continuous))
    if interrupted:
        meta["interrupted"] = True
    run = Run(
        columns=table_columns(rows, chain_col),
        regime=regime,
        n_microslips=int(sum(r[2][K.N_MICRO] for r in results)),
        samples=samples,
        t_final=float(sum(r[2][K.T] - t0 for r in results) + t0) if chains > 1 else float(S0[K.T]),
        v_final=float(S0[K.V]),
        theta_final=float(S0[K.TH]),
        n_steps=int(sum(r[2][K.N_STEPS] for r in results)),
        metadata=meta,
        sliding_for=sliding[0],
    )
    if interrupted:
        raise RunInterrupted(run)
    return run


def _run_chain_threads(job, per, ss, threads, stop, bar) -> list:
    """Independent chains of ``job`` on ``threads`` threads; the main thread moves the bar and takes Ctrl-C."""
    chains = len(per)
    # one generator per chain from its own child seed: results do not depend on the threads
    rngs = [np.random.Generator(np.random.PCG64(chain_seed(ss, i))) for i in range(chains)]
    done = np.zeros(chains)  # avalanches kept so far, per chain (each chain writes its own entry)
    tasks = [partial(job.run, int(per[i]), 1 if i else 0, rngs[i], stop, None, done, i) for i in range(chains)]
    return run_on_threads(tasks, threads, stop, None if bar is None else lambda: bar.update_to(float(done.sum())))


def _flow_is_certain(model: DrumModel, omega: float, noise: float) -> bool:
    """Whether a sliding pile can never stop at this constant drive (:attr:`DrumModel.omega_flow`).

    Exact without noise; with a noise that does not swamp the cycle (:data:`NOISE_RATIO_LIMIT`)
    the noise cannot hold the angle down against a drift that carries it away from ``theta_m``.
    """
    return omega >= model.omega_flow and not model.noise_ratio(omega, noise) > NOISE_RATIO_LIMIT


def _certain_flow(model, omega, noise, method, seed, theta0, t0, avalanches) -> Run:
    """The run at ``omega >= omega_flow`` from rest: continuous from its onset (:mod:`drumflow.limits`).

    No kernel runs: the first slip can never stop. The run ends at the (mean) onset time,
    ``t0 + (theta_m - theta0) / omega``, with no avalanche in its table.
    """
    t_b = t0 + max(model.theta_m - theta0, 0.0) / omega
    meta = {
        "drumflow_version": __version__,
        "model": model.params(),
        "protocol": {"times": [0.0], "omegas": [float(omega)]},
        "noise": noise,
        "method": "bound",
        "method_not_run": method,
        "continuous_by": f"omega = {omega:g} >= omega_flow = rho alpha/sqrt(beta) = {model.omega_flow:.6g}: "
        "a sliding pile can never stop (drumflow.limits)",
        "seed": seed_repr(seed_sequence(seed)) if seed is not None else None,
        "chains": 1,
        "initial": {"t0": t0, "v0": 0.0, "theta0": theta0},
        "avalanches_requested": avalanches,
    }
    return Run(
        columns=table_columns(np.empty((0, K.NROW)), np.empty(0, dtype=np.int64)),
        regime="continuous",
        n_microslips=0,
        samples=None,
        t_final=float(t_b),
        v_final=0.0,
        theta_final=float(max(model.theta_m, theta0)),
        n_steps=0,
        metadata=meta,
    )


def _split(n: int, chains: int) -> np.ndarray:
    """``n`` avalanches over ``chains`` chains, the first ``n % chains`` one more."""
    per = np.full(chains, n // chains, dtype=np.int64)
    per[: n % chains] += 1
    return per


class _Trajectory:
    """One trajectory of the resumable kernels, run in chunks (progress bar, output buffers)."""

    def __init__(self, model, proto, use_sde, Cc, t0, v0, theta0, sample_every):
        self.p = model.kernel_params()
        self.pt = np.ascontiguousarray(proto.times, dtype=np.float64)
        self.pw = np.ascontiguousarray(proto.omegas, dtype=np.float64)
        self.proto = proto
        self.use_sde = use_sde
        self.Cc = Cc
        self.t0, self.v0, self.theta0 = t0, v0, theta0
        self.sample_every = sample_every

    def run(self, avalanches, burn_in, rng, stop, bar=None, done=None, index=0):
        """Rows, samples, the final state ``S`` of one trajectory (``burn_in`` avalanches discarded),
        and whether ``stop`` ended it early.

        Progress goes to ``bar`` (one trajectory in the main thread) or to ``done[index]`` (the
        avalanches kept so far, for a chain on a worker thread).
        """
        Cc = self.Cc.copy()
        tstop = Cc[K.C_TSTOP]
        S = np.zeros(K.NSTATE)
        S[K.T] = self.t0
        S[K.V] = self.v0
        S[K.TH] = self.theta0
        S[K.E_T_LASTA] = np.nan
        S[K.E_T_B] = S[K.E_T_C] = S[K.E_T_D] = np.nan
        S[K.E_BURN] = burn_in
        S[K.H] = 1e-3
        S[K.NEXT_SAMPLE] = self.t0 if self.sample_every is not None else np.inf
        S[K.E_PHASE] = K.PH_STICK
        if self.v0 > 0:
            K.ep_begin(S[: K.NEP], self.t0, self.theta0, float(self.proto(self.t0)), False)
        n_target = avalanches + burn_in if avalanches is not None else np.inf
        rows_buf = np.empty((min(_BUF_ROWS, avalanches or _BUF_ROWS), K.NROW))
        samp_buf = np.empty((_BUF_SAMPLES if self.sample_every else 1, 4))
        row_chunks: list[np.ndarray] = []
        samp_chunks: list[np.ndarray] = []
        # chunks of ~1% of the job so that the bar moves; the chunking changes no number
        n_chunk = max(1, (avalanches or 0) // 100)
        t_chunk = (tstop - self.t0) / 100.0
        # and at most STEP_CHUNK steps per call, so that a call is short whatever the step (Ctrl-C)
        Cc[K.C_STEP_PAUSE] = STEP_CHUNK
        n_kept = 0
        stopped = False
        while True:
            if avalanches is not None:
                Cc[K.C_NTARGET] = min(n_target, S[K.N_TOTAL] + n_chunk)
                Cc[K.C_TPAUSE] = np.inf
            else:
                Cc[K.C_NTARGET] = np.inf
                Cc[K.C_TPAUSE] = S[K.T] + t_chunk
            if self.use_sde:
                status = K.run_sde(self.p, self.pt, self.pw, S, Cc, rows_buf, samp_buf, rng)
            else:
                status = K.run_det(self.p, self.pt, self.pw, S, Cc, rows_buf, samp_buf)
            if S[K.N_ROWS] > 0:
                row_chunks.append(rows_buf[: int(S[K.N_ROWS])].copy())
                n_kept += int(S[K.N_ROWS])
                S[K.N_ROWS] = 0
            if S[K.N_SAMP] > 0:
                samp_chunks.append(samp_buf[: int(S[K.N_SAMP])].copy())
                S[K.N_SAMP] = 0
            if bar is not None:
                bar.update_to(S[K.N_TOTAL] if avalanches is not None else S[K.T] - self.t0)
            if done is not None:
                done[index] = n_kept
            if status == K.STATUS_CONTINUOUS:
                break
            if status == K.STATUS_TARGET and S[K.N_TOTAL] >= n_target:
                break
            if status == K.STATUS_TSTOP and S[K.T] >= tstop:
                break
            if stop.requested:
                stopped = True
                break
        rows = np.concatenate(row_chunks) if row_chunks else np.empty((0, K.NROW))
        samples = np.concatenate(samp_chunks) if samp_chunks else np.empty((0, 4))
        return rows, samples, S, stopped


def _progress(enabled: bool, avalanches: int | None, t0: float, tstop: float):
    """A tqdm bar counting avalanches or time; ``None`` when disabled or not a terminal."""
    if not enabled:
        return None
    import sys

    from tqdm.auto import tqdm

    if not sys.stderr.isatty():
        return None
    total = avalanches if avalanches is not None else tstop - t0
    unit = "aval" if avalanches is not None else "t"
    bar = tqdm(
        total=total,
        unit=unit,
        leave=False,
        dynamic_ncols=True,
        bar_format=None if avalanches else "{l_bar}{bar}| {n:.4g}/{total:.4g} [{elapsed}<{remaining}]",
    )

    def update_to(x: float) -> None:
        bar.update(x - bar.n)

    bar.update_to = update_to  # type: ignore[attr-defined]
    return bar
