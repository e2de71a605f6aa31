"""Hysteresis between intermittent and continuous flow under up-down ramps of ``omega`` (Fig. 1).

From rest at ``theta_r``, ``omega`` is held at ``omega_low`` for a start offset, ramped up to
``omega_high`` and back at a constant ``|d omega/dt|``. ``omega_plus`` is ``omega`` at B of the
first avalanche that does not stop on the way up, ``omega_minus`` ``omega`` at the first stop
on the way down, both read off the avalanche table (:func:`read_transitions`). At ``D0 = 0``
``omega_plus`` lies within ``rate x period`` above a threshold below ``omega_c``; ``omega_minus``
is set by the delayed loss of stability past the subcritical Hopf point,
``omega_H - omega_minus ~ sqrt(2 rate ln(1/epsilon) / s)``. See ``docs/theory/hysteresis.md``.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import curve_fit

from .. import paper
from ..io import to_jsonable as _json
from ..model import DrumModel, ParameterError, check_count, check_finite
from ..protocol import Protocol, up_down
from ..simulation import DEFAULT_DT, DEFAULT_RTOL, simulate
from ._checks import check_model as _check_model

__all__ = [
    "Transitions",
    "RampResult",
    "OffsetSpread",
    "LimitFit",
    "PaperMatch",
    "HysteresisResult",
    "read_transitions",
    "ramp_hysteresis",
    "stuck_fraction_transitions",
    "avalanche_period",
    "fixed_omega_limit",
    "offset_spread",
    "ramp_sweep",
    "fit_rate_limit",
    "tolerance_sensitivity",
    "paper_match",
    "analyse_hysteresis",
]


# ----------------------------------------------------------------------------- helpers
def _check_ramp(rate: float, noise: float, omega_low: float, omega_high: float, offset: float) -> tuple:
    rate = check_finite("rate", rate, positive=True)
    noise = check_finite("noise", noise, nonneg=True)
    lo = check_finite("omega_low", omega_low, nonneg=True)
    hi = check_finite("omega_high", omega_high, nonneg=True)
    if not hi > lo:
        raise ParameterError(f"omega_high = {hi:g} must be > omega_low = {lo:g}")
    offset = check_finite("offset", offset, nonneg=True)
    return rate, noise, lo, hi, offset


def _stop_times(tab: pd.DataFrame) -> np.ndarray:
    """Stop time ``t_A`` of each row; ``NaN`` where the row has no D (``tau_C``, ``tau_D`` missing).

    A row without D still stopped; its stop is recovered from the next row, whose
    ``tau_A`` is measured from it: ``t_A(i) = t_B(i+1) - tau_A(i+1)``.
    """
    tb = tab["t_B"].to_numpy(float)
    dur = tab["tau_B"].to_numpy(float) + tab["tau_C"].to_numpy(float) + tab["tau_D"].to_numpy(float)
    ta = tb + dur
    nxt = np.full(tb.shape, np.nan)
    if tb.size > 1:
        nxt[:-1] = tb[1:] - tab["tau_A"].to_numpy(float)[1:]
    return np.where(np.isfinite(ta), ta, nxt)


# ----------------------------------------------------------------------------- reading omega_+-
@dataclass(frozen=True)
class Transitions:
    """``omega_plus`` and ``omega_minus`` read from one ramp.

    Parameters
    ----------
    omega_plus, omega_minus : float
        ``NaN`` when the flow never became continuous on the way up (both) or never
        stopped on the way down (``omega_minus``).
    t_plus, t_minus : float
        B of the continuous episode and its stop.
    became_continuous, stopped : bool
        Whether a slip outlasted the turn of the ramp, and whether it stopped before
        the end of the protocol.
    plus_source, minus_source : str
        ``"table"`` (B and the stop from the row), ``"next_row"`` (the stop from the
        next row's ``tau_A``, the row having no D), ``"samples"`` (from the trajectory
        samples, to ``sample_every``) or ``"none"``.
    n_up : int
        Avalanches that stopped before the turn.
    omega_prev : float
        ``omega_B`` of the last avalanche that stopped on the way up (``NaN`` if none):
        with ``D0 = 0`` the continuation threshold lies in ``(omega_prev, omega_plus]``.
    t_cycle : float
        ``t_plus`` minus B of that avalanche: the last B-to-B interval before the transition.
    longest_before : float
        Longest slip (B to stop) of the avalanches before the continuous episode.
    omega_plus_seen : float
        ``omega`` when the continuous episode has outlasted every earlier slip,
        ``omega(t_plus + longest_before)``: where a plot of ``v(t)`` first shows that
        the flow is not stopping. Not the project's definition; shown for comparison.
    samples_consistent : bool or None
        ``v > 0`` at every sample strictly inside ``(t_plus, t_minus)`` (``None``
        without samples or without an episode).
    straddling : bool
        A slip ran across the turn but had not, by then, lasted as long as the longest
        earlier avalanche: it is not counted as continuous flow (``became_continuous``
        is False). The turn came too soon to tell, or the flow stayed intermittent.

    Examples
    --------
    >>> tr = ramp_hysteresis(rate=1e-8).transitions
    >>> tr.became_continuous, tr.stopped, round(tr.omega_plus, 7)
    (True, True, 0.0004737)
    """

    omega_plus: float
    omega_minus: float
    t_plus: float
    t_minus: float
    became_continuous: bool
    stopped: bool
    plus_source: str
    minus_source: str
    n_up: int
    omega_prev: float
    t_cycle: float
    longest_before: float
    omega_plus_seen: float
    samples_consistent: bool | None
    straddling: bool = False

    def to_dict(self) -> dict:
        """JSON-safe dictionary.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> r = ramp_hysteresis(rate=1e-8)
        >>> r.transitions.to_dict()["became_continuous"]
        True
        """
        return _json(dict(self.__dict__))


def _onset_from_samples(samples: pd.DataFrame, after: float) -> float:
    """Last sample time with ``v == 0`` (stuck) after ``after``: the onset of the slip running at the end."""
    t = samples["t"].to_numpy(float)
    v = samples["v"].to_numpy(float)
    sel = (t >= after) & (v <= 0.0)
    return float(t[sel][-1]) if np.any(sel) else float(after)


def read_transitions(
    avalanches: pd.DataFrame,
    protocol: Protocol,
    t_turn: float,
    *,
    t_end: float,
    samples: pd.DataFrame | None = None,
    sliding_at_end: bool = False,
) -> Transitions:
    """Read ``omega_plus`` and ``omega_minus`` from the avalanche table of one up-down ramp.

    The continuous episode is the first row with ``t_B < t_turn`` whose stop
    ``t_A = t_B + tau_B + tau_C + tau_D`` is later than ``t_turn``; then
    ``omega_plus = omega(t_B)`` and ``omega_minus = omega(t_A)``. A row without D
    (``tau_C``/``tau_D`` missing) gets its stop from the next row's ``tau_A``, else
    from the samples. A slip still running at ``t_end`` has no row: its onset comes
    from the samples (the last stuck sample) and ``omega_minus`` is ``NaN``.

    A slip that runs across the turn counts as continuous flow only if, at the turn,
    it has already lasted longer than every earlier avalanche (``t_turn - t_B`` above
    their longest B-to-stop time); otherwise nothing is read (``straddling``): an
    ordinary avalanche that starts just before the turn does not stop "on the way up"
    either, and with strong noise the flow may stay intermittent up to ``omega_high``.

    Parameters
    ----------
    avalanches : DataFrame
        The avalanche table of the run (:data:`drumflow.avalanches.COLUMNS`).
    protocol : Protocol
        The drive ``omega(t)`` of the run.
    t_turn : float
        Time at which ``omega`` reaches ``omega_high``.
    t_end : float
        End of the run.
    samples : DataFrame, optional
        Trajectory samples ``t, v, theta, omega``; used for the fall-backs and the check.
    sliding_at_end : bool
        ``v > 0`` at the end of the run.

    Returns
    -------
    Transitions
        ``omega_plus``, ``omega_minus`` and how they were read.

    Raises
    ------
    ParameterError
        If ``t_turn`` or ``t_end`` is not finite or ``avalanches`` lacks columns of the avalanche table.

    Examples
    --------
    >>> r = ramp_hysteresis(rate=1e-8)
    >>> import drumflow as df
    >>> p = df.up_down(r.omega_low, r.omega_high, r.rate)
    >>> tr = read_transitions(r.avalanches, p, r.t_turn, t_end=r.t_end, samples=r.samples)
    >>> round(tr.omega_plus, 7)
    0.0004737
    """
    t_turn = check_finite("t_turn", t_turn)
    t_end = check_finite("t_end", t_end)
    missing = {"t_B", "tau_A", "tau_B", "tau_C", "tau_D"} - set(getattr(avalanches, "columns", ()))
    if missing:
        raise ParameterError(f"avalanches: not an avalanche table, missing columns {sorted(missing)}")
    tab = avalanches.reset_index(drop=True)
    tb = tab["t_B"].to_numpy(float)
    ta = _stop_times(tab)
    minus_src = np.where(
        np.isfinite(tab["tau_C"].to_numpy(float) + tab["tau_D"].to_numpy(float)), "table", "next_row"
    ).astype(object)
    if samples is not None and len(samples):
        # a stopped row without D and without a next row: its stop is the first stuck sample after its peak
        ts, vs = samples["t"].to_numpy(float), samples["v"].to_numpy(float)
        for i in np.flatnonzero(~np.isfinite(ta)):
            after = tb[i] + tab["tau_B"].to_numpy(float)[i]
            sel = (ts > after) & (vs <= 0.0)
            if np.any(sel):
                ta[i] = ts[sel][0]
                minus_src[i] = "samples"

    up = tb < t_turn

    def durations_before(k: int) -> float:
        # longest slip among the first k rows (0 when there is none: nothing to outlast)
        d = ta[:k] - tb[:k]
        d = d[np.isfinite(d)]
        return float(d.max()) if d.size else 0.0

    # rows whose stop is unknown are treated as not stopping before the turn only if they start before it
    cont = np.flatnonzero(up & ~(ta <= t_turn))
    n_rows_up_stopped = int(np.sum(up & (ta <= t_turn)))

    straddling = False
    if cont.size and not t_turn - tb[int(cont[0])] > durations_before(int(cont[0])):
        # the slip merely runs across the turn: when omega_high is reached it has not yet
        # lasted as long as earlier avalanches did, so its not stopping says nothing
        straddling, cont = True, cont[:0]
    if cont.size:
        k = int(cont[0])
        t_plus, t_minus = float(tb[k]), float(ta[k])
        # a row is written only when its slip stops; its stop time may still be unknown
        stopped = True
        became, plus_src = True, "table"
        m_src = str(minus_src[k]) if np.isfinite(t_minus) else "none"
        n_up = int(np.sum(ta[:k] <= t_turn))
    elif sliding_at_end:
        last_stop = float(np.nanmax(ta)) if ta.size and np.any(np.isfinite(ta)) else -math.inf
        if samples is None or not len(samples):
            t_plus = math.nan
        else:
            t_plus = _onset_from_samples(samples, max(last_stop, float(samples["t"].iloc[0])))
        became = bool(np.isfinite(t_plus) and t_plus < t_turn)
        if became and not t_turn - t_plus > durations_before(tb.size):
            became, straddling = False, True
        t_minus, stopped, m_src = math.nan, False, "none"
        plus_src = "samples" if became else "none"
        k, n_up = tb.size, n_rows_up_stopped
        if not became:
            t_plus = math.nan
    else:
        t_plus = t_minus = math.nan
        became = stopped = False
        plus_src = m_src = "none"
        k, n_up = tb.size, n_rows_up_stopped

    prev = np.flatnonzero(ta[:k] <= t_turn) if became else np.array([], dtype=int)
    omega_prev = float(protocol(tb[prev[-1]])) if prev.size else math.nan
    t_cycle = float(t_plus - tb[prev[-1]]) if prev.size else math.nan
    longest = durations_before(k) if became else math.nan
    seen = float(protocol(t_plus + longest)) if became else math.nan

    consistent: bool | None = None
    if became and samples is not None and len(samples):
        ts, vs = samples["t"].to_numpy(float), samples["v"].to_numpy(float)
        hi = t_minus if math.isfinite(t_minus) else t_end
        inside = (ts > t_plus) & (ts < hi)
        consistent = bool(np.all(vs[inside] > 0.0)) if np.any(inside) else None

    return Transitions(
        omega_plus=float(protocol(t_plus)) if became else math.nan,
        omega_minus=float(protocol(t_minus)) if stopped and math.isfinite(t_minus) else math.nan,
        t_plus=t_plus,
        t_minus=t_minus,
        became_continuous=became,
        stopped=stopped,
        plus_source=plus_src,
        minus_source=m_src,
        n_up=n_up,
        omega_prev=omega_prev,
        t_cycle=t_cycle,
        longest_before=longest,
        omega_plus_seen=seen,
        samples_consistent=consistent,
        straddling=straddling,
    )


# ----------------------------------------------------------------------------- one ramp
@dataclass(frozen=True, eq=False)
class RampResult:
    """One up-down ramp: ``omega_plus``, ``omega_minus``, the loop and the trajectory.

    Parameters
    ----------
    model : DrumModel
        The parameters.
    rate, noise, offset, omega_low, omega_high : float
        The ramp (``offset`` holds ``omega_low`` before the ramp starts).
    seed : object
        The noise seed (``None`` for ``D0 = 0``).
    method : str
        ``"dopri5"`` or ``"heun"``; ``rtol`` or ``dt`` its accuracy (the other ``NaN``).
    t_turn, t_end : float
        Time of ``omega_high`` and end of the protocol.
    transitions : Transitions
        ``omega_plus``, ``omega_minus`` and how they were read.
    loop : DataFrame
        Columns ``branch`` (``"up"``/``"down"``), ``t_start``, ``t_stop``, ``omega``
        (at the window's middle), ``v_mean`` (time average of ``v`` over the window).
    samples : DataFrame
        ``t, v, theta, omega`` every ``sample_every``.
    avalanches : DataFrame
        The run's avalanche table.
    n_microslips : int
        Micro-slips of the run.
    elapsed : float
        Wall time of the run in seconds.
    omega_plus_frac, omega_minus_frac : float
        The noise-robust transitions from the fraction of time stuck
        (:func:`stuck_fraction_transitions`); ``NaN`` when ``omega_low`` is not
        intermittent.
    rtol, dt : float
        Accuracy of the solver: ``rtol`` for ``dopri5``, ``dt`` for ``heun`` (the other ``NaN``).
    sample_every : float
        Sampling interval of ``samples``.

    Examples
    --------
    >>> r = ramp_hysteresis(rate=1e-8)
    >>> round(r.omega_plus, 7), round(r.omega_minus, 7), r.method
    (0.0004737, 0.0004556, 'dopri5')
    """

    model: DrumModel
    rate: float
    noise: float
    offset: float
    omega_low: float
    omega_high: float
    seed: Any
    method: str
    rtol: float
    dt: float
    sample_every: float
    t_turn: float
    t_end: float
    transitions: Transitions
    loop: pd.DataFrame
    samples: pd.DataFrame
    avalanches: pd.DataFrame
    n_microslips: int
    elapsed: float
    omega_plus_frac: float = math.nan
    omega_minus_frac: float = math.nan

    @property
    def omega_plus(self) -> float:
        """``omega`` at B of the first avalanche that does not stop on the way up.

        Examples
        --------
        >>> r = ramp_hysteresis(rate=1e-8)
        >>> round(r.omega_plus, 7)
        0.0004737
        """
        return self.transitions.omega_plus

    @property
    def omega_minus(self) -> float:
        """``omega`` at the first stop on the way down.

        Examples
        --------
        >>> r = ramp_hysteresis(rate=1e-8)
        >>> round(r.omega_minus, 7)
        0.0004556
        """
        return self.transitions.omega_minus

    def to_dict(self, include_loop: bool = True) -> dict:
        """JSON-safe dictionary: ``omega_plus``, ``omega_minus``, ``rate``, ``noise``, the ramp, flags, loop.

        Parameters
        ----------
        include_loop : bool
            Include the binned loop table (:attr:`loop`) as a list of records.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> d = ramp_hysteresis(rate=1e-8).to_dict(include_loop=False)
        >>> round(d["omega_plus"], 7), "loop" in d
        (0.0004737, False)
        """
        tr = self.transitions
        out = {
            "omega_plus": tr.omega_plus,
            "omega_minus": tr.omega_minus,
            "rate": self.rate,
            "noise": self.noise,
            "offset": self.offset,
            "omega_low": self.omega_low,
            "omega_high": self.omega_high,
            "method": self.method,
            "rtol": self.rtol,
            "dt": self.dt,
            "t_turn": self.t_turn,
            "t_end": self.t_end,
            "t_plus": tr.t_plus,
            "t_minus": tr.t_minus,
            "became_continuous": tr.became_continuous,
            "stopped": tr.stopped,
            "plus_source": tr.plus_source,
            "minus_source": tr.minus_source,
            "samples_consistent": tr.samples_consistent,
            "straddling": tr.straddling,
            "n_up": tr.n_up,
            "omega_prev": tr.omega_prev,
            "t_cycle": tr.t_cycle,
            "omega_plus_seen": tr.omega_plus_seen,
            "omega_plus_frac": self.omega_plus_frac,
            "omega_minus_frac": self.omega_minus_frac,
            "n_avalanches": len(self.avalanches),
            "n_microslips": self.n_microslips,
            "elapsed_s": self.elapsed,
            "model": self.model.params(),
        }
        if include_loop:
            out["loop"] = {c: self.loop[c].tolist() for c in self.loop.columns}
        return _json(out)


def _loop_table(samples: pd.DataFrame, t0: float, t_turn: float, t_end: float, window: float) -> pd.DataFrame:
    """Time average of ``v`` over windows of length ~``window`` on each branch of the ramp."""
    cols = ["branch", "t_start", "t_stop", "omega", "v_mean"]
    if len(samples) == 0:
        return pd.DataFrame(columns=cols)
    t = samples["t"].to_numpy(float)
    v = samples["v"].to_numpy(float)
    w = samples["omega"].to_numpy(float)
    rows = []
    for branch, a, b in (("up", t0, t_turn), ("down", t_turn, t_end)):
        n = max(1, int(round((b - a) / window)))
        edges = np.linspace(a, b, n + 1)
        # searchsorted: samples are on a uniform grid, so the mean over a window is its time average
        idx = np.searchsorted(t, edges)
        for k in range(n):
            i, j = idx[k], idx[k + 1]
            if j <= i:
                continue
            mid = 0.5 * (edges[k] + edges[k + 1])
            rows.append((branch, edges[k], edges[k + 1], float(np.interp(mid, t, w)), float(v[i:j].mean())))
    return pd.DataFrame(rows, columns=cols)


def ramp_hysteresis(
    model: DrumModel | None = None,
    rate: float = 1e-9,
    noise: float = 0.0,
    seed: int | np.random.SeedSequence | None = 0,
    omega_low: float = paper.RAMP_LOW,
    omega_high: float = paper.RAMP_HIGH,
    offset: float = 0.0,
    dt: float | None = None,
    rtol: float | None = None,
    sample_every: float | None = None,
    method: str = "auto",
    loop_window: float | None = None,
) -> RampResult:
    """Run one up-down ramp from rest at ``theta_r`` and read ``omega_plus``, ``omega_minus``.

    ``omega(t) = omega_low`` for ``t < offset``, then up to ``omega_high`` at
    ``d omega/dt = rate`` (reached at ``t_turn = offset + (omega_high - omega_low)/rate``)
    and back down to ``omega_low`` at ``-rate`` (``t_end = offset + 2 (omega_high - omega_low)/rate``).

    Parameters
    ----------
    model : DrumModel, optional
        Defaults to the paper's parameters.
    rate : float
        ``|d omega / dt| > 0``.
    noise : float
        ``D0 >= 0``.
    seed : int or SeedSequence, optional
        Noise seed (ignored for ``D0 = 0``).
    omega_low, omega_high : float
        The ramp's ends, ``0 <= omega_low < omega_high``.
    offset : float
        Time ``>= 0`` spent at ``omega_low`` before the ramp: sets where in the
        avalanche cycle the ramp starts.
    dt : float, optional
        Step of the stochastic scheme (default :data:`drumflow.defaults.DEFAULT_DT`).
    rtol : float, optional
        Tolerance of the adaptive solver (``atol = rtol / 100``; default 1e-10).
    sample_every : float, optional
        Sampling interval of ``v, theta, omega`` (default ``t_end / 4e4`` clipped to ``[0.5, 10]``).
    method : {"auto", "dopri5", "heun"}
        Passed to :func:`drumflow.simulate` (``"heun"`` with ``D0 = 0`` is
        the stochastic scheme without noise, to compare integrators).
    loop_window : float, optional
        Averaging window of the loop (default: two avalanche periods at
        ``omega_low``, at least 1/80 of a branch).

    Returns
    -------
    RampResult
        The transitions, the loop and the trajectory.

    Raises
    ------
    ParameterError
        For ``rate <= 0``, ``omega_high <= omega_low``, ``noise < 0``, ``offset < 0``
        or bad solver settings.

    Examples
    --------
    >>> r = ramp_hysteresis(rate=1e-9)
    >>> bool(r.omega_minus < r.omega_plus)
    True
    """
    model = _check_model(model)
    rate, noise, lo, hi, offset = _check_ramp(rate, noise, omega_low, omega_high, offset)
    if method not in ("auto", "dopri5", "heun"):
        raise ParameterError(f"method = {method!r} must be one of auto, dopri5, heun")
    proto = up_down(lo, hi, rate, t0=offset)
    t_turn = offset + (hi - lo) / rate
    t_end = proto.t_end
    if sample_every is None:
        sample_every = float(np.clip(t_end / 4e4, 0.5, 10.0))
    sample_every = check_finite("sample_every", sample_every, positive=True)
    use_sde = method == "heun" or (method == "auto" and noise > 0)
    rtol_v = DEFAULT_RTOL if rtol is None else check_finite("rtol", rtol, positive=True)
    dt_v = DEFAULT_DT if dt is None else check_finite("dt", dt, positive=True)
    kw: dict[str, Any] = {"method": method}
    if use_sde:
        kw["dt"] = dt_v
        kw["seed"] = seed
    else:
        kw["rtol"] = rtol_v
        kw["atol"] = rtol_v * 1e-2
    t_start = time.perf_counter()
    # t_max: the default limit of simulate is scaled for a count of avalanches, not for
    # a protocol's length; a slow ramp must run to its end.
    run = simulate(
        model,
        protocol=proto,
        noise=noise,
        t_end=t_end,
        t_max=t_end,
        sample_every=sample_every,
        stop_on_continuous=False,
        **kw,
    )
    elapsed = time.perf_counter() - t_start
    samples = run.samples if run.samples is not None else pd.DataFrame(columns=["t", "v", "theta", "omega"])
    tr = read_transitions(run.avalanches, proto, t_turn, t_end=t_end, samples=samples, sliding_at_end=run.v_final > 0.0)
    if loop_window is None:
        period = avalanche_period(model, lo) if lo > 0 else (t_turn - offset) / 20.0
        loop_window = max(2.0 * period, (t_turn - offset) / 80.0)
    loop_window = check_finite("loop_window", loop_window, positive=True)
    loop = _loop_table(samples, offset, t_turn, t_end, min(loop_window, (t_turn - offset)))
    w_plus_f, w_minus_f = stuck_fraction_transitions(model, samples, offset, t_turn, t_end, lo, hi, rate)
    return RampResult(
        model=model,
        rate=rate,
        noise=noise,
        offset=offset,
        omega_low=lo,
        omega_high=hi,
        seed=_seed_repr(seed) if use_sde else None,
        method="heun" if use_sde else "dopri5",
        rtol=math.nan if use_sde else rtol_v,
        dt=dt_v if use_sde else math.nan,
        sample_every=sample_every,
        t_turn=t_turn,
        t_end=t_end,
        transitions=tr,
        loop=loop,
        samples=samples,
        avalanches=run.avalanches,
        n_microslips=run.n_microslips,
        elapsed=elapsed,
        omega_plus_frac=w_plus_f,
        omega_minus_frac=w_minus_f,
    )


def _seed_repr(seed: Any) -> Any:
    if isinstance(seed, np.random.SeedSequence):
        return {"entropy": int(seed.entropy), "spawn_key": list(seed.spawn_key)}
    return seed


# ----------------------------------------------------------------------------- noise-robust transitions
#: Drives of the deterministic cycle's stuck fraction, as fractions of ``[omega_low, omega_c]``.
_STUCK_GRID = 12


@functools.lru_cache(maxsize=16)
def _stuck_reference(model: DrumModel, omega_low: float) -> tuple[np.ndarray, np.ndarray] | None:
    """``(omega, g)``: the stuck fraction ``tau_A / period`` of the noise-free cycle at fixed ``omega``.

    On ``omega_low ... omega_c`` (the last point from the avalanche at the lower end of
    the ``omega_c`` bracket). ``None`` if ``omega_low`` is not below ``omega_c``. The arrays are
    read-only (cached, shared by every caller).
    """
    from .slowdown import omega_c

    crit = omega_c(model)
    wc = crit.omega_c
    if not omega_low < wc:
        return None
    ws = omega_low + (wc - omega_low) * (1.0 - np.geomspace(1.0, 1e-6, _STUCK_GRID))
    g = []
    for w in ws[:-1]:
        run = simulate(model, omega=float(w), avalanches=3)
        row = run.avalanches.iloc[-1]
        g.append(row["tau_A"] / (row["tau_A"] + row["tau_B"] + row["tau_C"] + row["tau_D"]))
    a = crit.at_lo
    tau_a = (model.theta_m - a.theta_A) / crit.lo
    g.append(tau_a / (tau_a + a.slip_duration))
    g = np.asarray(g, float)
    # the cache hands the same arrays to every caller: read-only, so that none can change them for the others
    ws.setflags(write=False)
    g.setflags(write=False)
    return ws, g


def stuck_fraction_transitions(
    model: DrumModel,
    samples: pd.DataFrame,
    t0: float,
    t_turn: float,
    t_end: float,
    omega_low: float,
    omega_high: float,
    rate: float,
) -> tuple[float, float]:
    """Noise-robust ``omega_+`` and ``omega_-`` from the fraction of time stuck (``v = 0``).

    With ``s(t) = 1`` while the pile is stuck and ``g(omega)`` the stuck fraction
    ``tau_A / period`` of the noise-free avalanche cycle at fixed ``omega`` (held at its
    value at ``omega_c`` above ``omega_c``)::

        omega_+^f = omega_low + ∫_up   s(t) / g(omega(t)) |d omega|,
        omega_-^f = omega_low + ∫_down s(t) / g(omega(t)) |d omega|.

    A branch that is intermittent below some ``omega_*`` and continuous above gives
    ``omega_low + (omega_* - omega_low)``, i.e. ``omega_*``: at ``D0 = 0`` these are the
    event-based ``omega_+`` and ``omega_-`` to within a period's worth of drive. They use
    every stuck interval of the ramp, not one first event, so with noise they measure
    where the flow is continuous on average; ``omega_+^f - omega_-^f`` is the loop's
    area in the plane (``omega``, stuck fraction / ``g``). A branch with no continuous
    flow gives about ``omega_high`` or more (with strong noise the pile may be stuck a
    larger share of the time than in the noise-free cycle); the values are not clipped,
    so that the width stays the area. The boundary cycles bias both by up to
    ``rate x period`` (the same way, so the width much less).

    Parameters
    ----------
    model : DrumModel
        The parameters.
    samples : pandas.DataFrame
        Trajectory samples ``t, v, theta, omega`` of the ramp.
    t0 : float
        Start of the up ramp.
    t_turn : float
        Time of ``omega_high``.
    t_end : float
        End of the down ramp.
    omega_low, omega_high : float
        The ramp's ends, ``0 <= omega_low < omega_high``.
    rate : float
        ``|d omega / dt|``.

    Returns
    -------
    (float, float)
        ``NaN`` without samples or when ``omega_low`` is not intermittent.

    Examples
    --------
    >>> r = ramp_hysteresis(rate=1e-8)
    >>> w = stuck_fraction_transitions(r.model, r.samples, 0.0, r.t_turn, r.t_end, r.omega_low, r.omega_high, r.rate)
    >>> [round(x, 7) for x in w]
    [0.0004811, 0.0004598]
    """
    ref = _stuck_reference(model, float(omega_low))
    if ref is None or samples is None or len(samples) < 2:
        return math.nan, math.nan
    ws, g = ref
    t = samples["t"].to_numpy(float)
    v = samples["v"].to_numpy(float)
    w = samples["omega"].to_numpy(float)
    # each sample stands for the interval up to the next one (uniform sampling)
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    weight = (v <= 0.0) * dt / np.interp(w, ws, g)
    up = (t >= t0) & (t < t_turn)
    down = (t >= t_turn) & (t < t_end)
    plus = omega_low + rate * float(np.sum(weight[up]))
    minus = omega_low + rate * float(np.sum(weight[down]))
    return plus, minus


# ----------------------------------------------------------------------------- fixed-omega references
def avalanche_period(model: DrumModel | None, omega: float) -> float:
    """B-to-B interval of the periodic avalanches at fixed ``omega`` (``D0 = 0``).

    Measured on the second cycle (the first starts from ``theta_r``, not from a stop).
    ``NaN`` if the flow is continuous at this ``omega``.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    omega : float
        The fixed drive, ``> 0``.

    Returns
    -------
    float
        The period (time from one onset B to the next); ``NaN`` for continuous flow.

    Raises
    ------
    ParameterError
        If ``model`` is not a DrumModel or ``omega`` is not finite and positive.

    Examples
    --------
    >>> round(avalanche_period(DrumModel(), 3e-4), 2)
    875.94
    """
    model = _check_model(model)
    omega = check_finite("omega", omega, positive=True)
    run = simulate(model, omega=omega, avalanches=3)
    if run.regime == "continuous" or len(run.avalanches) < 3:
        return math.nan
    tb = run.avalanches["t_B"].to_numpy(float)
    return float(tb[2] - tb[1])


def fixed_omega_limit(
    model: DrumModel | None = None,
    lo: float = paper.RAMP_LOW,
    hi: float = paper.RAMP_HIGH,
    xtol: float | None = None,
) -> tuple[float, float]:
    """Bracket ``(w_lo, w_hi)`` of the end of the intermittent regime at fixed ``omega``, ``D0 = 0``.

    The bisection bracket of :func:`drumflow.analysis.slowdown.omega_c`, the one
    computation of this end in the package (its midpoint is the ``omega_c`` of
    ``drumflow slowdown`` and ``drumflow steady``; its uncertainty, ``~2e-16``, is
    ``omega_c(model).uncertainty``). ``xtol`` is accepted for compatibility and ignored.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    lo, hi : float
        Where ``omega_c`` must lie (a check).
    xtol : float, optional
        Ignored (compatibility).

    Returns
    -------
    tuple of float
        ``(w_lo, w_hi)``, intermittent at ``w_lo``, continuous at ``w_hi``.

    Raises
    ------
    ParameterError
        If ``omega_c`` does not lie in ``[lo, hi]``.

    Examples
    --------
    >>> lo, hi = fixed_omega_limit(DrumModel())
    >>> round(lo, 10), hi - lo < 1e-14
    (0.0004741227, True)
    """
    from .slowdown import omega_c

    model = _check_model(model)
    lo = check_finite("lo", lo, positive=True)
    hi = check_finite("hi", hi, positive=True)
    if xtol is not None:
        check_finite("xtol", xtol, positive=True)
    crit = omega_c(model)
    if not (hi > lo and lo < crit.lo and crit.hi < hi):
        raise ParameterError(f"[lo, hi] = [{lo:g}, {hi:g}] does not bracket the end of the intermittent regime")
    return float(crit.lo), float(crit.hi)


def _hopf(model: DrumModel) -> tuple[float, float]:
    """Hopf point and the slope ``s = -d Re(lambda)/d omega`` there (from :func:`.steady.hopf_point`)."""
    from .steady import hopf_point

    h = hopf_point(model)
    return float(h.omega_hopf), float(-h.trace_slope / 2.0)


# ----------------------------------------------------------------------------- offsets
@dataclass(frozen=True)
class OffsetSpread:
    """``omega_plus`` and ``omega_minus`` over start offsets spread over one avalanche period.

    Parameters
    ----------
    rate, noise, period : float
        ``period`` is the B-to-B interval at ``omega_low`` (the offsets are ``k period / n``).
    offsets, omega_plus, omega_minus, omega_prev, t_cycle : tuple of float
        Per offset.
    spread : float
        ``max - min`` of ``omega_plus``.
    bound : float
        ``rate x max(t_cycle)``: with ``D0 = 0`` the fate of an avalanche depends on
        ``omega_B`` only, successive ``omega_B`` are ``rate x t_cycle`` apart, so
        ``omega_plus`` lies in ``[omega_*, omega_* + rate t_cycle)`` for every offset.
    threshold_bracket : tuple of float
        ``(max omega_prev, min omega_plus)``: brackets the continuation threshold ``omega_*``
        (consistent when the first is below the second).

    Examples
    --------
    >>> s = offset_spread(rate=1e-8, n_offsets=2)
    >>> len(s.offsets), round(s.period, 1)
    (2, 967.3)
    """

    rate: float
    noise: float
    period: float
    offsets: tuple[float, ...]
    omega_plus: tuple[float, ...]
    omega_minus: tuple[float, ...]
    omega_prev: tuple[float, ...]
    t_cycle: tuple[float, ...]
    spread: float
    bound: float
    threshold_bracket: tuple[float, float]

    def to_dict(self) -> dict:
        """JSON-safe dictionary.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> offset_spread(rate=1e-8, n_offsets=2).to_dict()["offsets"][0]
        0.0
        """
        return _json(dict(self.__dict__))


def offset_spread(
    model: DrumModel | None = None,
    rate: float = 1e-9,
    n_offsets: int = 5,
    noise: float = 0.0,
    seed: int = 0,
    omega_low: float = paper.RAMP_LOW,
    omega_high: float = paper.RAMP_HIGH,
    rtol: float | None = None,
    dt: float | None = None,
) -> OffsetSpread:
    """Run the ramp for ``n_offsets`` start offsets ``k T / n`` (``T`` the period at ``omega_low``).

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    rate : float
        ``|d omega / dt| > 0``.
    n_offsets : int
        Start offsets ``k T / n``, ``k = 0 .. n - 1``.
    noise : float
        ``D0 >= 0``.
    seed : int
        Noise seed.
    omega_low, omega_high : float
        The ramp's ends, ``0 <= omega_low < omega_high``.
    rtol, dt : float, optional
        Solver accuracy (:func:`ramp_hysteresis`).

    Returns
    -------
    OffsetSpread
        ``omega_plus``, ``omega_minus`` per offset and their spread.

    Raises
    ------
    ParameterError
        For bad ramp settings (:func:`ramp_hysteresis`), ``n_offsets < 1``, or an ``omega_low`` in the
        continuous regime (no period).

    Examples
    --------
    >>> s = offset_spread(rate=1e-8, n_offsets=2)
    >>> [round(w, 7) for w in s.omega_minus]
    [0.0004556, 0.0004556]
    """
    model = _check_model(model)
    n_offsets = check_count("n_offsets", n_offsets, 1)
    _check_ramp(rate, noise, omega_low, omega_high, 0.0)
    period = avalanche_period(model, omega_low)
    if not math.isfinite(period):
        raise ParameterError(f"omega_low = {omega_low:g} is in the continuous regime: no avalanche period")
    seeds = np.random.SeedSequence(seed).spawn(n_offsets)
    offs = tuple(float(period * k / n_offsets) for k in range(n_offsets))
    res = [
        ramp_hysteresis(model, rate, noise, seeds[k], omega_low, omega_high, offs[k], dt=dt, rtol=rtol)
        for k in range(n_offsets)
    ]
    wp = np.array([r.omega_plus for r in res])
    wm = np.array([r.omega_minus for r in res])
    prev = np.array([r.transitions.omega_prev for r in res])
    cyc = np.array([r.transitions.t_cycle for r in res])
    with np.errstate(invalid="ignore"):
        spread = float(np.nanmax(wp) - np.nanmin(wp)) if np.any(np.isfinite(wp)) else math.nan
        bound = float(rate * np.nanmax(cyc)) if np.any(np.isfinite(cyc)) else math.nan
        brk = (
            float(np.nanmax(prev)) if np.any(np.isfinite(prev)) else math.nan,
            float(np.nanmin(wp)) if np.any(np.isfinite(wp)) else math.nan,
        )
    return OffsetSpread(
        rate=float(rate),
        noise=float(noise),
        period=period,
        offsets=offs,
        omega_plus=tuple(wp.tolist()),
        omega_minus=tuple(wm.tolist()),
        omega_prev=tuple(prev.tolist()),
        t_cycle=tuple(cyc.tolist()),
        spread=spread,
        bound=bound,
        threshold_bracket=brk,
    )


# ----------------------------------------------------------------------------- sweeps
def ramp_sweep(
    model: DrumModel | None = None,
    rates: Any = (1e-10, 1e-9, 1e-8),
    noises: Any = (0.0, 1e-9, 1e-8),
    n_offsets: int = 3,
    n_seeds: int = 2,
    seed: int = 0,
    omega_low: float = paper.RAMP_LOW,
    omega_high: float = paper.RAMP_HIGH,
    rtol: float | None = None,
    dt: float | None = None,
) -> pd.DataFrame:
    """``omega_plus`` and ``omega_minus`` for every ``(rate, noise)``.

    With ``D0 = 0`` each rate is run for ``n_offsets`` start offsets over one period
    (:func:`offset_spread`); with ``D0 > 0`` for ``n_seeds`` independent seeds at
    offset 0 (the noise randomises the phase).

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    rates : array_like of float
        Ramp rates.
    noises : array_like of float
        Noise intensities ``D0 >= 0``.
    n_offsets : int
        Start offsets per rate at ``D0 = 0``.
    n_seeds : int
        Seeds per ``(rate, noise)`` at ``D0 > 0``.
    seed : int
        Base seed of the noisy ramps.
    omega_low, omega_high : float
        The ramp's ends, ``0 <= omega_low < omega_high``.
    rtol, dt : float, optional
        Solver accuracy (:func:`ramp_hysteresis`).

    Returns
    -------
    DataFrame
        One row per ramp: ``rate, noise, offset, replica, omega_plus, omega_minus,
        omega_prev, t_cycle, omega_plus_seen, omega_plus_frac, omega_minus_frac
        (:func:`stuck_fraction_transitions`), became_continuous, stopped, n_up,
        samples_consistent, straddling, elapsed_s``.

    Raises
    ------
    ParameterError
        For a rate ``<= 0``, a noise ``< 0``, or an ``omega_low`` in the continuous regime.

    Examples
    --------
    >>> sw = ramp_sweep(rates=[1e-8], noises=[0.0], n_offsets=1)
    >>> len(sw), round(float(sw["omega_plus"].iloc[0]), 7)
    (1, 0.0004737)
    """
    model = _check_model(model)
    rates = np.atleast_1d(np.asarray(rates, dtype=float))
    noises = np.atleast_1d(np.asarray(noises, dtype=float))
    for r in rates:
        check_finite("rate", r, positive=True)
    for d in noises:
        check_finite("noise", d, nonneg=True)
    period = avalanche_period(model, omega_low)
    if not math.isfinite(period):
        raise ParameterError(f"omega_low = {omega_low:g} is in the continuous regime: no avalanche period")
    root = np.random.SeedSequence(seed)
    rows = []
    for d in noises:
        for r in rates:
            if d == 0.0:
                jobs = [(period * k / n_offsets, None, k) for k in range(n_offsets)]
            else:
                jobs = [(0.0, ss, k) for k, ss in enumerate(root.spawn(n_seeds))]
            for off, ss, k in jobs:
                res = ramp_hysteresis(model, r, d, ss, omega_low, omega_high, off, dt=dt, rtol=rtol)
                tr = res.transitions
                rows.append(
                    {
                        "rate": float(r),
                        "noise": float(d),
                        "offset": off,
                        "replica": k,
                        "omega_plus": tr.omega_plus,
                        "omega_minus": tr.omega_minus,
                        "omega_prev": tr.omega_prev,
                        "t_cycle": tr.t_cycle,
                        "omega_plus_seen": tr.omega_plus_seen,
                        "omega_plus_frac": res.omega_plus_frac,
                        "omega_minus_frac": res.omega_minus_frac,
                        "became_continuous": tr.became_continuous,
                        "stopped": tr.stopped,
                        "n_up": tr.n_up,
                        "samples_consistent": tr.samples_consistent,
                        "straddling": tr.straddling,
                        "elapsed_s": res.elapsed,
                    }
                )
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class LimitFit:
    """Fit ``omega(rate) = omega0 + k rate^q`` (least squares).

    Parameters
    ----------
    omega0, k, q : float
        The rate -> 0 limit, the amplitude and the exponent (``q`` fixed or fitted).
    q_fixed : bool
        Whether ``q`` was given rather than fitted.
    rates : tuple of float
        The rates used.
    rms : float
        Root-mean-square residual.
    omega0_err : float
        Standard error of ``omega0`` from the fit's covariance (``NaN`` if undetermined).

    Examples
    --------
    >>> fit = fit_rate_limit([1e-9, 1e-8, 1e-7], [1.01, 1.1, 2.0], q=1)
    >>> round(fit.omega0, 4), round(float(fit(0.0)), 4), fit.q_fixed
    (1.0, 1.0, True)
    """

    omega0: float
    k: float
    q: float
    q_fixed: bool
    rates: tuple[float, ...]
    rms: float
    omega0_err: float

    def __call__(self, rate):
        """The fitted ``omega(rate)``.

        Parameters
        ----------
        rate : float or array of float
            Ramp rate(s).

        Returns
        -------
        float or numpy.ndarray
            ``omega0 + k rate^q``.

        Examples
        --------
        >>> fit = fit_rate_limit([1e-9, 1e-8, 1e-7], [1.01, 1.1, 2.0], q=1)
        >>> round(float(fit(1e-7)), 4)
        2.0
        """
        return self.omega0 + self.k * np.asarray(rate, float) ** self.q

    def to_dict(self) -> dict:
        """JSON-safe dictionary.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> fit_rate_limit([1e-9, 1e-8, 1e-7], [1.01, 1.1, 2.0], q=1).to_dict()["q"]
        1.0
        """
        return _json(dict(self.__dict__))


def fit_rate_limit(rates: Any, values: Any, q: float | None = None, max_rate: float | None = None) -> LimitFit:
    """Fit ``omega(rate) = omega0 + k rate^q`` and return the rate -> 0 limit ``omega0``.

    Parameters
    ----------
    rates, values : array_like
        Ramp rates and ``omega_plus`` or ``omega_minus`` (several values per rate are
        fine; non-finite values are dropped).
    q : float, optional
        Fixed exponent (``1``: linear in the rate; ``1/2``: the slow passage through
        the Hopf point). Fitted when omitted (needs at least four distinct rates).
    max_rate : float, optional
        Use only rates up to this.

    Returns
    -------
    LimitFit
        ``omega0`` (the limit), ``k``, ``q`` and the fit's quality.

    Raises
    ------
    ParameterError
        If ``rates`` and ``values`` differ in length, there are too few distinct rates (4 to fit ``q``, 2 with
        it fixed), or ``q`` or ``max_rate`` is not positive.

    Examples
    --------
    >>> fit = fit_rate_limit([1e-9, 1e-8, 1e-7], [1.01, 1.1, 2.0], q=1)
    >>> round(fit.omega0, 4), round(fit.k / 1e7, 4)
    (1.0, 1.0)
    """
    r = np.asarray(rates, dtype=float).ravel()
    y = np.asarray(values, dtype=float).ravel()
    if r.shape != y.shape:
        raise ParameterError("rates and values must have the same length")
    ok = np.isfinite(r) & np.isfinite(y) & (r > 0)
    if max_rate is not None:
        ok &= r <= check_finite("max_rate", max_rate, positive=True)
    r, y = r[ok], y[ok]
    n_rates = np.unique(r).size
    if q is not None:
        q = check_finite("q", q, positive=True)
        if n_rates < 2:
            raise ParameterError(f"need at least 2 distinct rates for a fit with fixed q, got {n_rates}")
        A = np.column_stack([np.ones_like(r), r**q])
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        res = y - A @ coef
        dof = max(1, y.size - 2)
        cov = (res @ res / dof) * np.linalg.pinv(A.T @ A)
        return LimitFit(
            float(coef[0]),
            float(coef[1]),
            q,
            True,
            tuple(np.unique(r).tolist()),
            float(np.sqrt(np.mean(res**2))),
            float(np.sqrt(cov[0, 0])),
        )
    if n_rates < 4:
        raise ParameterError(f"need at least 4 distinct rates to fit the exponent q, got {n_rates}")
    # scale to O(1) numbers so that the optimiser sees a well-conditioned problem
    ys, rs = 1e-4, float(np.max(r))

    def f(x, a, b, qq):
        return a + b * (x / rs) ** qq

    first = fit_rate_limit(r, y, q=0.5)
    p0 = (first.omega0 / ys, first.k * rs**0.5 / ys, 0.5)
    try:
        p, cov = curve_fit(f, r, y / ys, p0=p0, bounds=([-np.inf, -np.inf, 0.05], [np.inf, np.inf, 3.0]), maxfev=20000)
    except RuntimeError:
        return first
    res = y - ys * f(r, *p)
    err = float(ys * np.sqrt(cov[0, 0])) if np.all(np.isfinite(cov)) else math.nan
    return LimitFit(
        float(ys * p[0]),
        float(ys * p[1] / rs ** p[2]),
        float(p[2]),
        False,
        tuple(np.unique(r).tolist()),
        float(np.sqrt(np.mean(res**2))),
        err,
    )


def tolerance_sensitivity(
    model: DrumModel | None = None,
    rates: Any = (1e-10, 1e-9),
    rtols: Any = (1e-8, 1e-10, 1e-12),
    dts: Any = (0.1, 0.05, 0.025),
    noises: Any = (0.0, 1e-9),
    n_seeds: int = 2,
    seed: int = 0,
    omega_low: float = paper.RAMP_LOW,
    omega_high: float = paper.RAMP_HIGH,
) -> pd.DataFrame:
    """``omega_plus`` and ``omega_minus`` against the solver's accuracy.

    ``D0 = 0``: the adaptive solver at each ``rtol`` (``atol = rtol/100``), and the
    fixed-step Heun scheme without noise at each ``dt``. ``D0 > 0``: Heun at each
    ``dt`` for ``n_seeds`` seeds, the same seeds at every ``dt``.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    rates : array_like of float
        Ramp rates.
    rtols : array_like of float
        Tolerances of the adaptive solver.
    dts : array_like of float
        Steps of the Heun scheme.
    noises : array_like of float
        Noise intensities (``0`` runs both solvers).
    n_seeds : int
        Seeds per noisy setting.
    seed : int
        Base seed.
    omega_low, omega_high : float
        The ramp's ends, ``0 <= omega_low < omega_high``.

    Returns
    -------
    DataFrame
        ``rate, noise, method, rtol, dt, replica, omega_plus, omega_minus, elapsed_s``.

    Raises
    ------
    ParameterError
        If ``model`` is not a DrumModel, or for bad ramp settings.

    Examples
    --------
    >>> t = tolerance_sensitivity(rates=[1e-8], rtols=[1e-8], dts=[0.1], noises=[0.0])
    >>> sorted(t["method"].tolist())
    ['dopri5', 'heun']
    """
    model = _check_model(model)
    rows = []
    for r in np.atleast_1d(np.asarray(rates, float)):
        for d in np.atleast_1d(np.asarray(noises, float)):
            jobs: list[tuple[str, float, float, Any, int]] = []
            if d == 0.0:
                jobs += [("dopri5", float(tol), math.nan, None, 0) for tol in np.atleast_1d(rtols)]
                jobs += [("heun", math.nan, float(h), None, 0) for h in np.atleast_1d(dts)]
            else:
                ss = np.random.SeedSequence(seed).spawn(n_seeds)
                jobs += [("heun", math.nan, float(h), ss[k], k) for h in np.atleast_1d(dts) for k in range(n_seeds)]
            for meth, tol, h, s, k in jobs:
                res = ramp_hysteresis(
                    model,
                    float(r),
                    float(d),
                    s,
                    omega_low,
                    omega_high,
                    rtol=None if meth == "heun" else tol,
                    dt=None if meth == "dopri5" else h,
                    method=meth,
                )
                rows.append(
                    {
                        "rate": float(r),
                        "noise": float(d),
                        "method": meth,
                        "rtol": tol,
                        "dt": h,
                        "replica": k,
                        "omega_plus": res.omega_plus,
                        "omega_minus": res.omega_minus,
                        "elapsed_s": res.elapsed,
                    }
                )
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- the paper's numbers
@dataclass(frozen=True)
class PaperMatch:
    """How well some ramp rate reproduces the paper's ``omega_+`` and ``omega_-`` (:mod:`drumflow.paper`) at ``D0 = 0``.

    Two readings of ``omega_+`` are scored against the paper: the project's
    definition (``omega`` at B of the continuous episode) and ``omega_plus_seen``
    (``omega`` when that episode has outlasted every earlier avalanche, where a plot of
    ``v(t)`` first shows the flow not stopping). ``omega_-`` is the first stop on the
    way down in both. Values are averaged over the start offsets of each rate.

    Parameters
    ----------
    rate, omega_plus, omega_minus, residual_plus, residual_minus : float
        Best rate of the grid for the definition (least ``d_plus^2 + d_minus^2``,
        ``d`` = model minus paper), its values and residuals.
    seen_rate, seen_omega_plus, seen_omega_minus, seen_residual_plus, seen_residual_minus : float
        The same for the ``omega_plus_seen`` reading.
    rate_minus_only : float
        Rate at which ``omega_minus`` alone equals the paper's value (log-interpolated
        on the grid; ``NaN`` if not bracketed).
    omega_plus_at_rate_minus, seen_at_rate_minus : float
        Both readings of ``omega_+`` at ``rate_minus_only`` (interpolated).
    omega_plus_max : float
        Largest ``omega_plus`` of any single ramp of the scan (any offset).
    rates : tuple of float
        The scanned grid (rates with at least one avalanche before the transition).
    table : DataFrame
        Per rate: mean, min and max of ``omega_plus``, mean ``omega_minus`` and ``omega_plus_seen``.

    Examples
    --------
    >>> pm = paper_match(rates=[1e-8], n_offsets=1)
    >>> pm.rate, len(pm.table)
    (1e-08, 1)
    """

    rate: float
    omega_plus: float
    omega_minus: float
    residual_plus: float
    residual_minus: float
    seen_rate: float
    seen_omega_plus: float
    seen_omega_minus: float
    seen_residual_plus: float
    seen_residual_minus: float
    rate_minus_only: float
    omega_plus_at_rate_minus: float
    seen_at_rate_minus: float
    omega_plus_max: float
    rates: tuple[float, ...]
    table: pd.DataFrame = field(repr=False)

    def to_dict(self) -> dict:
        """JSON-safe dictionary (the per-rate table as a list of records).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> paper_match(rates=[1e-8], n_offsets=1).to_dict()["rate"]
        1e-08
        """
        d = dict(self.__dict__)
        d["paper_omega_plus"] = paper.OMEGA_PLUS
        d["paper_omega_minus"] = paper.OMEGA_MINUS
        return _json(d)


def _best(rates: np.ndarray, plus: np.ndarray, minus: np.ndarray) -> tuple[float, float, float, float, float]:
    """Grid point minimising the squared residuals to the paper: ``(rate, plus, minus, d_plus, d_minus)``."""
    dp, dm = plus - paper.OMEGA_PLUS, minus - paper.OMEGA_MINUS
    cost = np.where(np.isfinite(dp + dm), dp**2 + dm**2, np.inf)
    if not np.any(np.isfinite(cost)):
        return (math.nan,) * 5
    i = int(np.argmin(cost))
    return float(rates[i]), float(plus[i]), float(minus[i]), float(dp[i]), float(dm[i])


def paper_match(
    model: DrumModel | None = None,
    rates: Any = None,
    n_offsets: int = 3,
    omega_low: float = paper.RAMP_LOW,
    omega_high: float = paper.RAMP_HIGH,
    sweep: pd.DataFrame | None = None,
) -> PaperMatch:
    """Scan the ramp rate at ``D0 = 0`` for the paper's ``omega_+`` and ``omega_-``.

    Parameters
    ----------
    rates : array_like, optional
        Grid of rates (default 12 log-spaced in ``[1e-10, 3e-8]``).
    n_offsets : int
        Start offsets per rate.
    sweep : DataFrame, optional
        Reuse :func:`ramp_sweep` rows (those with ``noise == 0``) instead of running.
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    omega_low, omega_high : float
        The ramp's ends, ``0 <= omega_low < omega_high``.

    Returns
    -------
    PaperMatch
        The best-matching rate and the per-rate table.

    Raises
    ------
    ParameterError
        If ``model`` is not a DrumModel or no ramp had an avalanche before its transition.

    Examples
    --------
    >>> pm = paper_match(rates=[1e-8], n_offsets=1)
    >>> pm.table["rate"].tolist()
    [1e-08]
    """
    model = _check_model(model)
    if sweep is None:
        rates = np.geomspace(1e-10, 3e-8, 12) if rates is None else np.asarray(rates, float)
        sweep = ramp_sweep(model, rates, (0.0,), n_offsets=n_offsets, omega_low=omega_low, omega_high=omega_high)
    d = sweep[(sweep["noise"] == 0.0) & (sweep["n_up"] > 0)]
    if d.empty:
        raise ParameterError("paper_match: no deterministic ramp with an avalanche before the transition")
    g = d.groupby("rate")
    tab = pd.DataFrame(
        {
            "omega_plus": g["omega_plus"].mean(),
            "omega_plus_min": g["omega_plus"].min(),
            "omega_plus_max": g["omega_plus"].max(),
            "omega_minus": g["omega_minus"].mean(),
            "omega_plus_seen": g["omega_plus_seen"].mean(),
        }
    ).reset_index()
    r = tab["rate"].to_numpy(float)
    wp, wm, ws = (tab[c].to_numpy(float) for c in ("omega_plus", "omega_minus", "omega_plus_seen"))
    best = _best(r, wp, wm)
    seen = _best(r, ws, wm)
    # omega_minus falls with the rate: bracket the paper's value and interpolate in log rate
    rm = wpm = wsm = math.nan
    dm = wm - paper.OMEGA_MINUS
    lr = np.log(r)
    for j in range(len(tab) - 1):
        a, b = dm[j], dm[j + 1]
        if np.isfinite(a) and np.isfinite(b) and a * b <= 0 and a != b:
            x = a / (a - b)
            rm = float(np.exp(lr[j] + x * (lr[j + 1] - lr[j])))
            wpm = float(wp[j] + x * (wp[j + 1] - wp[j]))
            wsm = float(ws[j] + x * (ws[j + 1] - ws[j]))
            break
    return PaperMatch(
        rate=best[0],
        omega_plus=best[1],
        omega_minus=best[2],
        residual_plus=best[3],
        residual_minus=best[4],
        seen_rate=seen[0],
        seen_omega_plus=seen[1],
        seen_omega_minus=seen[2],
        seen_residual_plus=seen[3],
        seen_residual_minus=seen[4],
        rate_minus_only=rm,
        omega_plus_at_rate_minus=wpm,
        seen_at_rate_minus=wsm,
        omega_plus_max=float(d["omega_plus"].max()),
        rates=tuple(r.tolist()),
        table=tab,
    )


# ----------------------------------------------------------------------------- everything
@dataclass(frozen=True, eq=False)
class HysteresisResult:
    """Everything about the hysteresis loop (``drumflow ramp``, ``drumflow reproduce``).

    Parameters
    ----------
    model : DrumModel
        The parameters.
    quick : bool
        Whether the reduced grids of ``quick=True`` were used.
    omega_c : tuple of float
        Bracket of the fixed-``omega`` end of the intermittent regime (from rest, ``D0 = 0``).
    omega_hopf : float
        Hopf point of the steady branch (Eq. 5).
    hopf_slope : float
        ``s = -d Re(lambda)/d omega`` at the Hopf point.
    period_low : float
        Avalanche period at ``omega_low``.
    fig1 : RampResult
        A slow deterministic ramp for the figure (rate ``fig1_rate``).
    sweep : DataFrame
        :func:`ramp_sweep` over rates and noises.
    spreads : DataFrame
        Per ``(rate, noise = 0)``: ``spread`` of ``omega_plus`` over offsets, ``bound = rate x max t_cycle``,
        ``rate_x_period = rate x period_low``, the threshold bracket.
    limits : dict
        ``{noise: {"plus": LimitFit, "minus": LimitFit, "minus_sqrt": LimitFit}}`` (a fit that failed
        is absent and its reason is under ``"plus_failed"`` etc.):
        ``omega_plus`` linear in the rate (rates ``<= 1e-9``), ``omega_minus`` with a
        fitted exponent and with ``q = 1/2`` (rates ``<= 1e-8``); a key is missing when
        there are too few finite values.
    tolerance : DataFrame
        :func:`tolerance_sensitivity`.
    paper : PaperMatch
        The scan of the rate for the paper's values (:func:`paper_match`).
    elapsed : float
        Wall time in seconds.

    Examples
    --------
    >>> res = analyse_hysteresis(quick=True)  # doctest: +SKIP
    >>> res.summary()[["noise", "rate", "width"]]  # doctest: +SKIP

    (Skipped: the whole study runs hundreds of ramps, minutes even with ``quick``; the
    pieces run in the examples of :func:`ramp_hysteresis`, :func:`ramp_sweep` and
    :func:`fit_rate_limit`.)
    """

    model: DrumModel
    quick: bool
    omega_c: tuple[float, float]
    omega_hopf: float
    hopf_slope: float
    period_low: float
    fig1: RampResult
    sweep: pd.DataFrame
    spreads: pd.DataFrame
    limits: dict
    tolerance: pd.DataFrame
    paper: PaperMatch
    elapsed: float

    def summary(self) -> pd.DataFrame:
        """Per ``(noise, rate)``: mean, min and max of ``omega_plus`` and ``omega_minus``, and the loop widths.

        ``omega_plus`` etc. are over the ramps that showed the transition (``n_plus``,
        ``n_minus`` of ``n``; ``NaN`` where none did: no transition within the ramp).
        ``width`` is the mean of ``omega_plus - omega_minus`` over the ramps with both,
        ``width_sem`` its standard error; ``omega_plus_frac``, ``omega_minus_frac`` and
        ``width_frac`` (with ``width_frac_sem``) the same for the noise-robust form
        (:func:`stuck_fraction_transitions`), defined for every ramp; ``frac_transition``
        is False where either of them lies within one period's worth of drive
        (``rate period_low``) of ``omega_high`` or above it: the flow stayed intermittent
        on that branch, on average, and the robust width means nothing.

        Returns
        -------
        pandas.DataFrame
            One row per ``(noise, rate)`` with the columns above.

        Examples
        --------
        >>> res = analyse_hysteresis(quick=True)  # doctest: +SKIP
        >>> res.summary()[["noise", "rate", "width_frac"]]  # doctest: +SKIP

        (Skipped: ``res`` is the whole hysteresis study, minutes of ramps.)
        """
        sw = self.sweep.copy()
        sw["width"] = sw["omega_plus"] - sw["omega_minus"]
        if "omega_plus_frac" not in sw:
            sw["omega_plus_frac"] = sw["omega_minus_frac"] = math.nan
        sw["width_frac"] = sw["omega_plus_frac"] - sw["omega_minus_frac"]
        g = sw.groupby(["noise", "rate"])

        def sem(x: pd.Series) -> float:
            x = x.dropna()
            return float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan

        out = pd.DataFrame(
            {
                "omega_plus": g["omega_plus"].mean(),
                "omega_plus_min": g["omega_plus"].min(),
                "omega_plus_max": g["omega_plus"].max(),
                "omega_minus": g["omega_minus"].mean(),
                "omega_minus_min": g["omega_minus"].min(),
                "omega_minus_max": g["omega_minus"].max(),
                "n": g["omega_plus"].size(),
                "n_plus": g["omega_plus"].count(),
                "n_minus": g["omega_minus"].count(),
                "width": g["width"].mean(),
                "width_sem": g["width"].agg(sem),
                "omega_plus_frac": g["omega_plus_frac"].mean(),
                "omega_minus_frac": g["omega_minus_frac"].mean(),
                "width_frac": g["width_frac"].mean(),
                "width_frac_sem": g["width_frac"].agg(sem),
            }
        ).reset_index()
        # the robust form resolves a transition only if, on average, both branches have continuous
        # flow for more than one period's worth of drive below omega_high
        top = self.fig1.omega_high - out["rate"] * self.period_low
        out["frac_transition"] = (out["omega_plus_frac"] < top) & (out["omega_minus_frac"] < top)
        return out

    def noise_effect(self) -> dict:
        """How the noise changes the loop, per rate run with and without noise, from the robust width.

        ``{"by_rate": {rate: {noise: "smaller" | "larger" | "not distinguished"}}}`` (keys
        as ``f"{x:g}"`` strings) comparing
        ``width_frac`` at each ``D0 > 0`` with ``D0 = 0`` (different by more than twice
        the combined standard error; at ``D0 = 0`` the spread over start offsets), and
        ``"overall"``: ``"reduces"`` if every comparison is ``"smaller"``, ``"enlarges"``
        if every one is ``"larger"``, else ``"mixed"`` (``None`` without comparisons).

        Returns
        -------
        dict
            ``by_rate`` and ``overall`` as above.

        Examples
        --------
        >>> res = analyse_hysteresis(quick=True)  # doctest: +SKIP
        >>> res.noise_effect()["overall"]  # doctest: +SKIP

        (Skipped: ``res`` is the whole hysteresis study, minutes of ramps.)
        """
        sm = self.summary()
        out: dict = {}
        verdicts = []
        for rate, d in sm.groupby("rate"):
            base = d[d["noise"] == 0.0]
            if base.empty or len(d) < 2:
                continue
            w0 = float(base["width_frac"].iloc[0])
            e0 = float(base["width_frac_sem"].iloc[0])
            row = {}
            for _, x in d[d["noise"] > 0].iterrows():
                w, e = float(x["width_frac"]), float(x["width_frac_sem"])
                if not (math.isfinite(w) and math.isfinite(w0)):
                    continue
                if not bool(x["frac_transition"]):
                    row[f"{float(x['noise']):g}"] = "no transition resolved within the ramp"
                    continue
                err = math.hypot(e if math.isfinite(e) else 0.0, e0 if math.isfinite(e0) else 0.0)
                v = "not distinguished"
                if w < w0 - 2 * err:
                    v = "smaller"
                elif w > w0 + 2 * err:
                    v = "larger"
                row[f"{float(x['noise']):g}"] = v
                verdicts.append(v)
            out[f"{float(rate):g}"] = row
        overall = None
        if verdicts:
            if all(v == "smaller" for v in verdicts):
                overall = "reduces"
            elif all(v == "larger" for v in verdicts):
                overall = "enlarges"
            else:
                overall = "mixed"
        return {"by_rate": out, "overall": overall, "n_compared": len(verdicts)}

    def offsets_mean(self) -> dict:
        """``omega_+``, ``omega_-`` at the Fig. 1 rate and ``D0 = 0``, averaged over the start offsets of the sweep.

        Returns
        -------
        dict
            ``omega_plus_offsets_mean``, ``omega_minus_offsets_mean`` and ``n_offsets``.

        Examples
        --------
        >>> res = analyse_hysteresis(quick=True)  # doctest: +SKIP
        >>> res.offsets_mean()["n_offsets"]  # doctest: +SKIP

        (Skipped: ``res`` is the whole hysteresis study, minutes of ramps.)
        """
        d = self.sweep[
            (self.sweep["noise"] == 0.0) & np.isclose(self.sweep["rate"], self.fig1.rate, rtol=1e-9, atol=0.0)
        ]
        return {
            "omega_plus_offsets_mean": float(d["omega_plus"].mean()) if len(d) else math.nan,
            "omega_minus_offsets_mean": float(d["omega_minus"].mean()) if len(d) else math.nan,
            "n_offsets": int(len(d)),
        }

    def to_dict(self) -> dict:
        """JSON-safe dictionary (NaN -> None).

        Keys: ``omega_plus_offset0``, ``omega_minus_offset0`` (the Fig. 1 ramp, started at
        offset 0: what ``fig1.png`` and ``fig1_loop.png`` mark), ``omega_plus_offsets_mean``,
        ``omega_minus_offsets_mean``, ``n_offsets`` (the mean over the sweep's start offsets
        at the same rate, ``D0 = 0``: what the report's table gives), ``rate``, ``noise``,
        ``fig1``, ``omega_c`` (the bracket of :func:`drumflow.analysis.slowdown.omega_c`),
        ``omega_c_value``, ``omega_c_uncertainty``, ``omega_hopf``, ``hopf_slope``,
        ``period_low``, ``summary`` (with the loop widths), ``noise_effect``, ``sweep``,
        ``spreads``, ``limits``, ``tolerance``, ``paper``, ``paper_omega_plus``,
        ``paper_omega_minus``, ``quick``, ``elapsed_s``, ``model``; and ``omega_plus``,
        ``omega_minus``: deprecated aliases of ``omega_plus_offset0`` and
        ``omega_minus_offset0``, kept for ``drumflow ramp --sweep`` until it reads the new
        keys (``drumflow reproduce`` leaves them out of ``results.json``).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> res = analyse_hysteresis(quick=True)  # doctest: +SKIP
        >>> sorted(res.to_dict())  # doctest: +SKIP

        (Skipped: ``res`` is the whole hysteresis study, minutes of ramps.)
        """
        from .slowdown import omega_c as _omega_c

        crit = _omega_c(self.model)
        return _json(
            {
                "omega_plus_offset0": self.fig1.omega_plus,
                "omega_minus_offset0": self.fig1.omega_minus,
                **self.offsets_mean(),
                "omega_plus": self.fig1.omega_plus,
                "omega_minus": self.fig1.omega_minus,
                "rate": self.fig1.rate,
                "noise": self.fig1.noise,
                "fig1": self.fig1.to_dict(include_loop=False),
                "omega_c": list(self.omega_c),
                "omega_c_value": crit.omega_c,
                "omega_c_uncertainty": crit.uncertainty,
                "omega_hopf": self.omega_hopf,
                "hopf_slope": self.hopf_slope,
                "period_low": self.period_low,
                "summary": self.summary(),
                "noise_effect": self.noise_effect(),
                "sweep": self.sweep,
                "spreads": self.spreads,
                # a fit that failed is recorded as its reason (key "<name>_failed"), not left out in silence
                "limits": {
                    str(k): {b: f if isinstance(f, str) else f.to_dict() for b, f in v.items()}
                    for k, v in self.limits.items()
                },
                "tolerance": self.tolerance,
                "paper": self.paper.to_dict(),
                "paper_omega_plus": paper.OMEGA_PLUS,
                "paper_omega_minus": paper.OMEGA_MINUS,
                "quick": self.quick,
                "elapsed_s": self.elapsed,
                "model": self.model.params(),
            }
        )


def _spreads(sweep: pd.DataFrame, period: float) -> pd.DataFrame:
    rows = []
    for r, d in sweep[sweep["noise"] == 0.0].groupby("rate"):
        wp = d["omega_plus"].to_numpy(float)
        cyc = d["t_cycle"].to_numpy(float)
        prev = d["omega_prev"].to_numpy(float)
        fin = np.isfinite(wp)
        rows.append(
            {
                "rate": float(r),
                "n_offsets": int(len(d)),
                "spread": float(wp[fin].max() - wp[fin].min()) if fin.any() else math.nan,
                "bound": float(r * np.nanmax(cyc)) if np.isfinite(cyc).any() else math.nan,
                "rate_x_period": float(r * period),
                "threshold_lo": float(np.nanmax(prev)) if np.isfinite(prev).any() else math.nan,
                "threshold_hi": float(wp[fin].min()) if fin.any() else math.nan,
            }
        )
    return pd.DataFrame(rows)


def analyse_hysteresis(model: DrumModel | None = None, quick: bool = False) -> HysteresisResult:
    """The whole hysteresis study: Fig. 1, ``omega_+-`` against rate and noise, limits, the paper's values.

    ``quick=False``: deterministic rates ``1e-11 ... 3e-8`` (11 rates,
    5 offsets each), noises ``1e-10, 1e-9, 1e-8`` at rates ``3e-10 ... 1e-8`` (3 seeds),
    solver sensitivity (``rtol`` at rates ``1e-10`` and ``1e-9``, Heun's ``dt`` with and
    without noise). ``quick=True``: rates ``1e-10 ... 1e-8``, 3 offsets,
    noises ``1e-9, 1e-8`` at ``1e-9, 1e-8`` with 2 seeds, sensitivity at ``1e-9``.
    The Fig. 1 ramp is run at the rate that best matches the paper (:func:`paper_match`).

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    quick : bool
        The reduced grids described above.

    Returns
    -------
    HysteresisResult
        Every part of the study; :meth:`HysteresisResult.to_dict` is the JSON contract.

    Raises
    ------
    ParameterError
        If ``model`` is not a DrumModel.

    Examples
    --------
    >>> res = analyse_hysteresis(quick=True)  # doctest: +SKIP
    >>> res.fig1.omega_plus > res.fig1.omega_minus  # doctest: +SKIP
    True

    (Skipped: minutes of ramps even with ``quick``; see :class:`HysteresisResult`.)
    """
    model = _check_model(model)
    t_start = time.perf_counter()
    lo, hi = paper.RAMP_LOW, paper.RAMP_HIGH
    omega_c = fixed_omega_limit(model, lo, hi)
    wh, s = _hopf(model)
    period = avalanche_period(model, lo)
    if quick:
        det_rates = [1e-10, 1e-9, 3e-9, 1e-8]
        noisy_rates = [1e-9, 1e-8]
        noises, n_off, n_seeds = [1e-9, 1e-8], 3, 2
        tol = tolerance_sensitivity(model, rates=(1e-9,), noises=(0.0,), dts=(0.1, 0.05))
    else:
        det_rates = [1e-11, 3e-11, 1e-10, 3e-10, 1e-9, 1.5e-9, 2e-9, 3e-9, 5e-9, 1e-8, 3e-8]
        noisy_rates = [3e-10, 1e-9, 3e-9, 1e-8]
        noises, n_off, n_seeds = [1e-10, 1e-9, 1e-8], 5, 3
        tol = pd.concat(
            [
                tolerance_sensitivity(model, rates=(1e-10,), noises=(0.0,), dts=(0.1, 0.05)),
                tolerance_sensitivity(model, rates=(1e-9,), noises=(0.0,)),
                tolerance_sensitivity(model, rates=(1e-9,), noises=(1e-9,), n_seeds=3),
            ],
            ignore_index=True,
        )
    sweep = pd.concat(
        [
            ramp_sweep(model, det_rates, (0.0,), n_offsets=n_off, omega_low=lo, omega_high=hi),
            ramp_sweep(model, noisy_rates, noises, n_seeds=n_seeds, omega_low=lo, omega_high=hi, seed=1),
        ],
        ignore_index=True,
    )
    limits: dict = {}
    for d, g in sweep.groupby("noise"):
        small = g[g["rate"] <= 1e-9]
        entry: dict = {}
        try:
            entry["plus"] = fit_rate_limit(small["rate"], small["omega_plus"], q=1.0)
        except ParameterError as exc:  # too few ramps with a transition: the fit is absent, and says why
            entry["plus_failed"] = str(exc)
        # the slow passage through the Hopf point predicts q = 1/2 (up to a log factor): fit it
        # both with q fixed and free, and compare both limits with omega_hopf
        for key, q in (("minus", None), ("minus_sqrt", 0.5)):
            try:
                entry[key] = fit_rate_limit(g["rate"], g["omega_minus"], q=q, max_rate=1e-8)
            except ParameterError as exc:
                entry[f"{key}_failed"] = str(exc)
        limits[float(d)] = entry
    match = paper_match(model, sweep=sweep)
    fig1 = ramp_hysteresis(model, rate=match.rate if math.isfinite(match.rate) else 2e-9, omega_low=lo, omega_high=hi)
    return HysteresisResult(
        model=model,
        quick=bool(quick),
        omega_c=omega_c,
        omega_hopf=wh,
        hopf_slope=s,
        period_low=period,
        fig1=fig1,
        sweep=sweep,
        spreads=_spreads(sweep, period),
        limits=limits,
        tolerance=tol,
        paper=match,
        elapsed=time.perf_counter() - t_start,
    )
