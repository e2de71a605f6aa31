"""The whole hysteresis study: :class:`HysteresisResult` and the driver :func:`analyse_hysteresis`.

The driver runs Fig. 1's ramp, :func:`.sweeps.ramp_sweep` over rates and noises,
:func:`.sweeps.tolerance_sensitivity`, the rate -> 0 fits (:func:`.limits.fit_rate_limit`) and
:func:`.paper_scan.paper_match` on the grids below (:data:`FULL` and, for ``quick=True``,
:data:`QUICK`); the result summarises the loop widths and the effect of the noise.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
import pandas as pd

from ... import paper
from ...io import to_jsonable as _json
from ...model import DrumModel, ParameterError
from .._checks import check_model as _check_model
from .limits import fit_rate_limit
from .paper_scan import PaperMatch, paper_match
from .ramp import RampResult, ramp_hysteresis
from .references import _hopf, avalanche_period, fixed_omega_limit
from .sweeps import ramp_sweep, tolerance_sensitivity


# ----------------------------------------------------------------------------- the grids
@dataclass(frozen=True)
class _Grids:
    """The ramps of one size of the study (:data:`FULL`, :data:`QUICK`).

    Parameters
    ----------
    det_rates : tuple of float
        Rates of the deterministic sweep (``D0 = 0``, ``n_offsets`` start offsets each).
    noisy_rates : tuple of float
        Rates run with each of ``noises`` (``n_seeds`` seeds each).
    noises : tuple of float
        Noise intensities ``D0 > 0``.
    n_offsets, n_seeds : int
        Start offsets per deterministic rate, seeds per noisy ``(rate, noise)``.
    tolerance : tuple of mapping
        Keyword sets of :func:`.sweeps.tolerance_sensitivity`, one table each, concatenated.
    """

    det_rates: tuple[float, ...]
    noisy_rates: tuple[float, ...]
    noises: tuple[float, ...]
    n_offsets: int
    n_seeds: int
    tolerance: tuple[Mapping[str, Any], ...]


#: The full study (``drumflow reproduce``, ``drumflow ramp --sweep``).
FULL = _Grids(
    # three and a half decades. The slow end (five rates <= PLUS_FIT_MAX_RATE) carries the linear
    # fit of omega_plus to its rate -> 0 limit, omega_c; the rates up to MINUS_FIT_MAX_RATE the
    # fits of omega_minus (q free, q = 1/2). 1.5e-9 ... 5e-9 fill in the rates around the paper's
    # values: paper_match picks its best rate and interpolates rate_minus_only (~1.4e-9 at the
    # paper's parameters) on this grid, and FIG1_FALLBACK_RATE is one of them. 3e-8 is the fast
    # end of paper_match's own default grid.
    det_rates=(1e-11, 3e-11, 1e-10, 3e-10, 1e-9, 1.5e-9, 2e-9, 3e-9, 5e-9, 1e-8, 3e-8),
    # a subset of det_rates: every noisy (rate, noise) has its D0 = 0 reference at the same rate,
    # which HysteresisResult.noise_effect compares it with
    noisy_rates=(3e-10, 1e-9, 3e-9, 1e-8),
    # decades of D0 up to the noise of the paper's statistics (paper.STATS_NOISE = 1e-8)
    noises=(1e-10, 1e-9, 1e-8),
    # omega_plus depends on the phase of the avalanche cycle at the start (a spread up to
    # rate x period): 5 offsets sample it at spacing rate x period / 5
    n_offsets=5,
    # the noise randomises the phase: seeds give the standard errors of the widths (2 at least)
    n_seeds=3,
    tolerance=(
        # the slow rate: every default rtol, and Heun without its finest step dt = 0.025
        # (t_end = 8e5 at this rate: 3.2e7 steps)
        MappingProxyType({"rates": (1e-10,), "noises": (0.0,), "dts": (0.1, 0.05)}),
        # at 1e-9: every default rtol and dt without noise, every default dt with D0 = 1e-9
        # (3 seeds, the same at every dt)
        MappingProxyType({"rates": (1e-9,), "noises": (0.0,)}),
        MappingProxyType({"rates": (1e-9,), "noises": (1e-9,), "n_seeds": 3}),
    ),
)

#: ``quick=True``: the same study on fewer ramps (the tests, ``--quick``).
QUICK = _Grids(
    # a decade each side of 1e-9 (and 3e-9); at D0 = 0 two rates <= PLUS_FIT_MAX_RATE, the fewest
    # the linear fit of omega_plus takes (the noisy sweep has one: its fit is "plus_failed")
    det_rates=(1e-10, 1e-9, 3e-9, 1e-8),
    noisy_rates=(1e-9, 1e-8),
    noises=(1e-9, 1e-8),
    n_offsets=3,
    n_seeds=2,
    tolerance=(MappingProxyType({"rates": (1e-9,), "noises": (0.0,), "dts": (0.1, 0.05)}),),
)

#: The linear fit of ``omega_plus`` uses the rates up to this: the slow end, where ``omega_plus``
#: approaches ``omega_c`` linearly (``docs/theory/hysteresis.md``).
PLUS_FIT_MAX_RATE = 1e-9
#: The fits of ``omega_minus`` (``q`` free and ``q = 1/2``, the slow passage through the Hopf
#: point) use the rates up to this.
MINUS_FIT_MAX_RATE = 1e-8
#: Rate of the Fig. 1 ramp when :func:`.paper_scan.paper_match` finds no best rate.
FIG1_FALLBACK_RATE = 2e-9
#: Base seed of the noisy sweep (:func:`.sweeps.tolerance_sensitivity` runs with its default, 0).
NOISY_SWEEP_SEED = 1


# ----------------------------------------------------------------------------- the result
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
        from ..slowdown import omega_c as _omega_c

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
    grids = QUICK if quick else FULL
    tol = pd.concat([tolerance_sensitivity(model, **kw) for kw in grids.tolerance], ignore_index=True)
    sweep = pd.concat(
        [
            ramp_sweep(model, grids.det_rates, (0.0,), n_offsets=grids.n_offsets, omega_low=lo, omega_high=hi),
            ramp_sweep(
                model,
                grids.noisy_rates,
                grids.noises,
                n_seeds=grids.n_seeds,
                omega_low=lo,
                omega_high=hi,
                seed=NOISY_SWEEP_SEED,
            ),
        ],
        ignore_index=True,
    )
    limits: dict = {}
    for d, g in sweep.groupby("noise"):
        small = g[g["rate"] <= PLUS_FIT_MAX_RATE]
        entry: dict = {}
        try:
            entry["plus"] = fit_rate_limit(small["rate"], small["omega_plus"], q=1.0)
        except ParameterError as exc:  # too few ramps with a transition: the fit is absent, and says why
            entry["plus_failed"] = str(exc)
        # the slow passage through the Hopf point predicts q = 1/2 (up to a log factor): fit it
        # both with q fixed and free, and compare both limits with omega_hopf
        for key, q in (("minus", None), ("minus_sqrt", 0.5)):
            try:
                entry[key] = fit_rate_limit(g["rate"], g["omega_minus"], q=q, max_rate=MINUS_FIT_MAX_RATE)
            except ParameterError as exc:
                entry[f"{key}_failed"] = str(exc)
        limits[float(d)] = entry
    match = paper_match(model, sweep=sweep)
    rate = match.rate if math.isfinite(match.rate) else FIG1_FALLBACK_RATE
    fig1 = ramp_hysteresis(model, rate=rate, omega_low=lo, omega_high=hi)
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
