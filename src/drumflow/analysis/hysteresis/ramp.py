"""One up-down ramp of ``omega``: run it, read ``omega_plus`` and ``omega_minus``, bin the loop.

:func:`ramp_hysteresis` runs the ramp from rest at ``theta_r`` and returns a
:class:`RampResult`: the transitions (:func:`.transitions.read_transitions`), their
noise-robust form (:func:`.stuck.stuck_fraction_transitions`), the loop of the mean flow
and the trajectory.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ... import paper
from ...defaults import DEFAULT_DT, DEFAULT_RTOL
from ...io import to_jsonable as _json
from ...model import DrumModel, ParameterError, check_finite
from ...protocol import check_ramp, up_down
from ...run import seed_repr
from ...simulation import simulate
from .._checks import check_model as _check_model
from .references import avalanche_period
from .stuck import stuck_fraction_transitions
from .transitions import Transitions, read_transitions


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
    rate, noise, lo, hi, offset = check_ramp(rate, noise, omega_low, omega_high, offset)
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
        # a SeedSequence in the package's JSON form (list entropy too); an int or None as given
        seed=(seed_repr(seed) if isinstance(seed, np.random.SeedSequence) else seed) if use_sde else None,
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
