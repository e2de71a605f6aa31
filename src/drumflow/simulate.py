"""Run the model: ``simulate(model, omega=..., noise=..., avalanches=N)``.

Python only orchestrates here: it validates, packs the model and protocol into
arrays, calls a compiled kernel from :mod:`drumflow._kernels` in chunks (for the
progress bar and to empty the output buffers) and wraps the result in a
:class:`Run`. Memory is ``O(avalanches + samples)``, never ``O(steps)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pandas as pd

from . import _kernels as K
from ._version import __version__
from .avalanches import summary, to_frame
from .model import DrumModel, ParameterError, check_finite
from .protocol import Protocol, constant

__all__ = ["Run", "simulate", "DEFAULT_DT", "DEFAULT_RTOL", "DEFAULT_ATOL", "DEFAULT_MAX_SLIP"]

#: Default stochastic step. ``tests/test_stochastic.py::test_default_dt_converged``
#: shows the phase statistics at this step agree with ``dt/4`` within their error bars.
DEFAULT_DT = 0.05
#: Default tolerances of the adaptive deterministic solver.
DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-12
#: A slip lasting longer than this (time units) is continuous flow: avalanches of
#: the default model last at most about 1e3 near the end of the intermittent regime.
DEFAULT_MAX_SLIP = 2e4
#: Peaks at or above this count as micro-slips in ``n_microslips`` (DESIGN.md section 2).
MICROSLIP_FLOOR = 1e-3

_BUF_ROWS = 1 << 16
_BUF_SAMPLES = 1 << 16

Regime = Literal["intermittent", "continuous"]


@dataclass
class Run:
    """The result of :func:`simulate`.

    Attributes
    ----------
    avalanches : pandas.DataFrame
        The avalanche table (columns in :data:`drumflow.avalanches.COLUMNS`).
    regime : {"intermittent", "continuous"}
        ``"continuous"`` when the run ended in a slip longer than ``max_slip``.
    n_microslips : int
        Slip episodes with a peak in ``[1e-3, microslip_threshold)``, merged into loading.
    samples : pandas.DataFrame or None
        Trajectory samples ``t, v, theta, omega`` every ``sample_every``, if asked.
    t_final, v_final, theta_final : float
        Where the run stopped.
    n_steps : int
        Accepted integrator steps.
    metadata : dict
        Package version, parameters, protocol, seed, step, tolerances.
    """

    avalanches: pd.DataFrame
    regime: Regime
    n_microslips: int
    samples: pd.DataFrame | None
    t_final: float
    v_final: float
    theta_final: float
    n_steps: int
    metadata: dict = field(default_factory=dict)

    @property
    def n_avalanches(self) -> int:
        """Number of rows of the avalanche table."""
        return len(self.avalanches)

    def summary(self) -> dict:
        """Mean and standard deviation of each ``tau_*``."""
        return summary(self.avalanches)

    def to_dict(self, include_rows: bool = True) -> dict:
        """JSON-ready dictionary (the ``drumflow simulate --json`` contract)."""
        out = {
            "regime": self.regime,
            "n_avalanches": self.n_avalanches,
            "n_microslips": self.n_microslips,
            "t_final": self.t_final,
            "summary": self.summary(),
            "metadata": self.metadata,
        }
        if include_rows:
            recs = self.avalanches.to_dict(orient="records")
            out["avalanches"] = [
                {k: (None if isinstance(x, float) and not math.isfinite(x) else x) for k, x in r.items()} for r in recs
            ]
        return out


def _seed_sequence(seed) -> np.random.SeedSequence:
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if seed is None:
        return np.random.SeedSequence()
    if isinstance(seed, (bool, float)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed = {seed!r} must be a non-negative integer")
    return np.random.SeedSequence(int(seed))


def stability_limit(model: DrumModel) -> float:
    """Largest stable stochastic-Heun step: ``2 / max |d(dv/dt)/dv|`` (real-axis RK2 limit)."""
    return 2.0 / model.fast_jacobian_bound()


def simulate(
    model: DrumModel | None = None,
    omega: float | None = None,
    *,
    protocol: Protocol | None = None,
    noise: float = 0.0,
    avalanches: int | None = None,
    t_end: float | None = None,
    seed: int | np.random.SeedSequence | None = None,
    dt: float | None = None,
    method: Literal["auto", "dopri5", "heun", "fast"] = "auto",
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    v0: float = 0.0,
    theta0: float | None = None,
    t0: float = 0.0,
    microslip_threshold: float = 0.1,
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
        Constant drive. Exactly one of ``omega`` and ``protocol``.
    protocol : Protocol, optional
        A piecewise-linear drive ``omega(t)`` (see :mod:`drumflow.protocol`).
    noise : float
        ``D0 >= 0``: ``<eta(t) eta(t')> = D0 delta(t - t')`` on ``theta``.
    avalanches : int, optional
        Stop after this many avalanches (the first, without ``tau_A``, counts).
    t_end : float, optional
        Stop at this time instead. With a protocol and neither given, the
        protocol's last breakpoint.
    seed : int or SeedSequence, optional
        Seed of the noise (``PCG64``); the same seed gives identical results.
    dt : float, optional
        Fixed step of the stochastic scheme (default :data:`DEFAULT_DT`).
    method : {"auto", "dopri5", "heun", "fast"}
        ``auto``: adaptive Dormand-Prince when ``noise == 0``, stochastic Heun otherwise.
        ``fast``: :func:`drumflow.fast.simulate_fast` (parallel chains, exact loading;
        constant ``omega > 0``, ``noise > 0`` and ``avalanches`` only).
    rtol, atol : float
        Tolerances of the adaptive solver.
    v0, theta0, t0 : float
        Initial state (default: at rest at ``theta_r``, ``t0 = 0``). A run that
        starts sliding (``v0 > 0``) does not count that first slip as an avalanche.
    microslip_threshold : float
        Slip episodes whose peak stays below it are micro-slips (part of loading).
    sample_every : float, optional
        Store ``t, v, theta, omega`` at this interval.
    t_max : float, optional
        Hard time limit (default generous, scaled with ``avalanches``).
    max_slip : float, optional
        A slip longer than this is continuous flow. Default ``max(2e4, 20 / rho)``:
        avalanches of the default model last at most ~1e3 even next to the end of
        the intermittent regime, and their slow phase scales like ``1 / rho``.
    stop_on_continuous : bool, optional
        Stop as soon as the flow is continuous (default: for constant drive only).
    progress : bool
        Show a progress bar (on a terminal).

    Returns
    -------
    Run

    Examples
    --------
    >>> run = simulate(omega=3e-4, avalanches=3)
    >>> run.regime, len(run.avalanches)
    ('intermittent', 3)
    """
    model = DrumModel() if model is None else model
    if not isinstance(model, DrumModel):
        raise ParameterError("model must be a DrumModel")
    if (omega is None) == (protocol is None):
        raise ParameterError("give exactly one of omega (constant drive) and protocol")
    proto = constant(omega) if protocol is None else protocol
    noise = check_finite("noise", noise, nonneg=True)
    if method not in ("auto", "dopri5", "heun", "fast"):
        raise ParameterError(f"method = {method!r} must be one of auto, dopri5, heun, fast")
    if method == "fast":
        from .fast import from_simulate_arguments  # here: fast imports this module

        return from_simulate_arguments(
            model, omega=omega, protocol=protocol, noise=noise, avalanches=avalanches, t_end=t_end, seed=seed,
            dt=dt, v0=v0, theta0=theta0, t0=t0, microslip_threshold=microslip_threshold,
            sample_every=sample_every, t_max=t_max, max_slip=max_slip, stop_on_continuous=stop_on_continuous,
        )  # fmt: skip
    use_sde = method == "heun" or (method == "auto" and noise > 0)
    if method == "dopri5" and noise > 0:
        raise ParameterError("method = 'dopri5' is deterministic: it needs noise = 0")
    if avalanches is not None and t_end is not None:
        raise ParameterError("give only one of avalanches and t_end")
    if avalanches is None and t_end is None:
        if proto.is_constant:
            raise ParameterError("give avalanches (a count) or t_end (a time)")
        t_end = proto.t_end
    if avalanches is not None:
        if isinstance(avalanches, bool) or not isinstance(avalanches, (int, np.integer)) or avalanches < 1:
            raise ParameterError(f"avalanches = {avalanches!r} must be an integer >= 1")
        avalanches = int(avalanches)
    t0 = check_finite("t0", t0)
    if t_end is not None:
        t_end = check_finite("t_end", t_end)
        if not t_end > t0:
            raise ParameterError(f"t_end = {t_end:g} must be > t0 = {t0:g}")
    if dt is None:
        dt = DEFAULT_DT
    dt = check_finite("dt", dt, positive=True)
    if use_sde and dt > stability_limit(model):
        raise ParameterError(
            f"dt = {dt:g} is too large: stochastic Heun is stable only for dt <= {stability_limit(model):.4g} "
            "(2 / the fastest rate of the model)"
        )
    rtol = check_finite("rtol", rtol, positive=True)
    atol = check_finite("atol", atol, positive=True)
    if not use_sde and not (1e-14 <= rtol <= 1e-2):
        raise ParameterError(f"rtol = {rtol:g} must lie in [1e-14, 1e-2]")
    v0 = check_finite("v0", v0, nonneg=True)
    theta0 = model.theta_r if theta0 is None else check_finite("theta0", theta0)
    if not (0.0 < theta0 < math.pi / 2):
        raise ParameterError(f"theta0 = {theta0:g} must lie in (0, pi/2)")
    thr = check_finite("microslip_threshold", microslip_threshold, positive=True)
    if sample_every is not None:
        sample_every = check_finite("sample_every", sample_every, positive=True)
    if max_slip is None:
        max_slip = max(DEFAULT_MAX_SLIP, 20.0 / model.rho)
    elif not (isinstance(max_slip, float) and math.isinf(max_slip) and max_slip > 0):
        max_slip = check_finite("max_slip", max_slip, positive=True)
    if stop_on_continuous is None:
        stop_on_continuous = proto.is_constant
    if t_max is None and t_end is not None:
        t_max = t_end  # a time-limited run (a ramp, say) runs to its end
    elif t_max is None:
        w = float(np.mean(proto.omegas))
        period = (model.theta_m - model.theta_r) / w + 2e3 if w > 0 else 1e6
        t_max = t0 + min(1e12, 1e6 + 10.0 * (avalanches or 1) * period)
    t_max = check_finite("t_max", t_max)
    tstop = min(t_max, t_end) if t_end is not None else t_max
    ss = _seed_sequence(seed) if use_sde else (_seed_sequence(seed) if seed is not None else None)

    P = model.as_array()
    pt = np.ascontiguousarray(proto.times, dtype=np.float64)
    pw = np.ascontiguousarray(proto.omegas, dtype=np.float64)
    S = np.zeros(K.NSTATE)
    S[K.T] = t0
    S[K.V] = v0
    S[K.TH] = theta0
    S[K.T_LASTA] = np.nan
    S[K.T_B] = S[K.T_C] = S[K.T_D] = np.nan
    S[K.H] = 1e-3
    S[K.NEXT_SAMPLE] = t0 if sample_every is not None else np.inf
    if v0 > 0:
        K.begin_slip(S, t0, theta0, float(proto(t0)), False)
    else:
        S[K.STUCK] = 1.0

    Cc = np.zeros(K.NCTRL)
    Cc[K.C_RTOL] = rtol
    Cc[K.C_ATOL] = atol
    Cc[K.C_HMAX] = 1e3
    Cc[K.C_MAXSLIP] = max_slip if stop_on_continuous else math.inf
    Cc[K.C_THR] = thr
    Cc[K.C_FLOOR] = MICROSLIP_FLOOR
    Cc[K.C_SAMPLE] = sample_every or 0.0
    Cc[K.C_DT] = dt
    Cc[K.C_D0] = noise

    n_target = avalanches if avalanches is not None else np.inf
    rows_buf = np.empty((min(_BUF_ROWS, avalanches or _BUF_ROWS), K.NROW))
    samp_buf = np.empty((_BUF_SAMPLES if sample_every else 1, 4))
    rng = np.random.Generator(np.random.PCG64(ss)) if use_sde else None

    row_chunks: list[np.ndarray] = []
    samp_chunks: list[np.ndarray] = []
    bar = _progress(progress, avalanches, t0, tstop)
    # chunks of ~1% of the job so that the bar moves; the chunking changes no number
    n_chunk = max(1, (avalanches or 0) // 100)
    t_chunk = (tstop - t0) / 100.0
    try:
        while True:
            Cc[K.C_TSTOP] = tstop
            if avalanches is not None:
                Cc[K.C_NTARGET] = min(n_target, S[K.N_TOTAL] + n_chunk)
                Cc[K.C_TPAUSE] = np.inf
            else:
                Cc[K.C_NTARGET] = np.inf
                Cc[K.C_TPAUSE] = S[K.T] + t_chunk
            if use_sde:
                status = K.run_sde(P, pt, pw, S, Cc, rows_buf, samp_buf, rng)
            else:
                status = K.run_det(P, pt, pw, S, Cc, rows_buf, samp_buf)
            if S[K.N_ROWS] > 0:
                row_chunks.append(rows_buf[: int(S[K.N_ROWS])].copy())
                S[K.N_ROWS] = 0
            if S[K.N_SAMP] > 0:
                samp_chunks.append(samp_buf[: int(S[K.N_SAMP])].copy())
                S[K.N_SAMP] = 0
            if bar is not None:
                bar.update_to(S[K.N_TOTAL] if avalanches is not None else S[K.T] - t0)
            if status == K.STATUS_CONTINUOUS:
                break
            if status == K.STATUS_TARGET and S[K.N_TOTAL] >= n_target:
                break
            if status == K.STATUS_TSTOP and S[K.T] >= tstop:
                break
    finally:
        if bar is not None:
            bar.close()

    rows = np.concatenate(row_chunks) if row_chunks else np.empty((0, K.NROW))
    sliding = S[K.STUCK] == 0.0
    regime: Regime = "continuous" if sliding and S[K.T] - S[K.SLIP_START] > max_slip else "intermittent"
    samples = None
    if sample_every is not None:
        arr = np.concatenate(samp_chunks) if samp_chunks else np.empty((0, 4))
        samples = pd.DataFrame(arr, columns=list(K.SAMPLE_COLUMNS))
    meta = {
        "drumflow_version": __version__,
        "model": model.params(),
        "protocol": proto.describe(),
        "noise": noise,
        "method": "heun" if use_sde else "dopri5",
        "dt": dt if use_sde else None,
        "rtol": None if use_sde else rtol,
        "atol": None if use_sde else atol,
        "seed": _seed_repr(ss),
        "initial": {"t0": t0, "v0": v0, "theta0": theta0},
        "microslip_threshold": thr,
        "max_slip": max_slip,
        "t_max": t_max,
        "avalanches_requested": avalanches,
        "t_end": t_end,
    }
    return Run(
        avalanches=to_frame(rows),
        regime=regime,
        n_microslips=int(S[K.N_MICRO]),
        samples=samples,
        t_final=float(S[K.T]),
        v_final=float(S[K.V]),
        theta_final=float(S[K.TH]),
        n_steps=int(S[K.N_STEPS]),
        metadata=meta,
    )


def _seed_repr(ss: np.random.SeedSequence | None):
    if ss is None:
        return None
    ent = ss.entropy
    return {
        "entropy": int(ent) if not isinstance(ent, (list, tuple)) else [int(e) for e in ent],
        "spawn_key": list(ss.spawn_key),
    }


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
