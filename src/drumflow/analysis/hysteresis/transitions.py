"""Reading ``omega_plus`` and ``omega_minus`` off the avalanche table of one up-down ramp.

:func:`read_transitions` finds the continuous episode (the first slip that outlasts the turn
of the ramp) in the table, with fall-backs to the next row and to the trajectory samples;
:class:`Transitions` is what it reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...io import to_jsonable as _json
from ...model import ParameterError, check_finite
from ...protocol import Protocol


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
    >>> from drumflow.analysis.hysteresis import ramp_hysteresis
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
        >>> from drumflow.analysis.hysteresis import ramp_hysteresis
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
    >>> from drumflow.analysis.hysteresis import ramp_hysteresis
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
