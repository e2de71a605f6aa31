"""The ``ramp`` measurement: ``omega_+`` and ``omega_-`` of up-down ramps at each ``(rate, D0)``.

One up-down ramp per chunk (:func:`drumflow.analysis.hysteresis.ramp_hysteresis`), chunk ``k``
of ``n`` starting ``k/n`` of an avalanche period (at ``omega_low``) late: ``omega_+``,
``omega_-``, their mean and spread over start offsets.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ... import paper
from ...defaults import DEFAULT_DT
from ...model import ParameterError, check_finite
from ..grid import MODEL_DIMS
from .base import Measurement, Result, Variable
from .common import mean_std, model_of, moments

__all__ = ["MEASUREMENT"]


def _check(opts: dict[str, Any], given: frozenset[str]) -> dict[str, Any]:
    lo = check_finite("omega_low", opts["omega_low"], nonneg=True)
    if lo == 0:
        raise ParameterError(
            "omega_low = 0 must be > 0: the ramp starts at rest at omega_low, and at omega = 0 no avalanche starts"
        )
    hi = check_finite("omega_high", opts["omega_high"], positive=True)
    if not hi > lo:
        raise ParameterError(f"omega_high = {hi:g} must be > omega_low = {lo:g}")
    opts["omega_low"], opts["omega_high"] = lo, hi
    opts["dt"] = check_finite("dt", opts["dt"], positive=True)
    return opts


def _run(coords, chunk: int, n_chunks: int, seed: np.random.SeedSequence, chunk_size: int, opts) -> Result:
    from ...analysis import hysteresis as hy  # imported late: workers load it only for ramp sweeps

    model = model_of(coords, opts)
    # chunk k of n starts k/n of an avalanche period late: omega_+ depends on where in
    # the avalanche cycle the ramp starts (``docs/paper.md``), so the chunks sample that spread
    period = hy.avalanche_period(model, opts["omega_low"]) if opts["omega_low"] > 0 else math.nan
    offset = chunk * period / n_chunks if math.isfinite(period) else 0.0
    r = hy.ramp_hysteresis(
        model,
        rate=float(coords["rate"]),
        noise=float(coords["noise"]),
        seed=seed,
        omega_low=opts["omega_low"],
        omega_high=opts["omega_high"],
        offset=offset,
        dt=opts["dt"],
    )
    return {"omega_plus": float(r.omega_plus), "omega_minus": float(r.omega_minus), "offset": offset}


def _merge(chunks: Sequence[Result], opts) -> Result:
    out: Result = {}
    for q in ("omega_plus", "omega_minus"):
        x = np.array([c[q] for c in chunks], dtype=float)
        x = x[np.isfinite(x)]
        m = moments(x)
        mean, std = mean_std(m)
        out[f"{q}_mean"], out[f"{q}_std"], out[f"{q}_n"] = mean, std, float(m[0])
        out[f"{q}_min"] = float(x.min()) if x.size else math.nan
        out[f"{q}_max"] = float(x.max()) if x.size else math.nan
    out["n_ramps"] = float(len(chunks))
    return out


def _variables(opts) -> dict[str, Variable]:
    v: dict[str, Variable] = {}
    for q, what in (("omega_plus", "omega at B of the first avalanche that does not stop (up)"),
                    ("omega_minus", "omega at the first stop on the way down")):  # fmt: skip
        v[f"{q}_mean"] = Variable(attrs={"long_name": f"{q}: {what}; mean over ramps"})
        v[f"{q}_std"] = Variable(attrs={"long_name": f"{q}: standard deviation over ramps"})
        v[f"{q}_min"] = Variable(attrs={"long_name": f"{q}: smallest over ramps"})
        v[f"{q}_max"] = Variable(attrs={"long_name": f"{q}: largest over ramps"})
        v[f"{q}_n"] = Variable(attrs={"long_name": f"ramps with a finite {q}"})
    v["n_ramps"] = Variable(attrs={"long_name": "ramps (start offsets x noise seeds)"})
    return v


MEASUREMENT = Measurement(
    name="ramp",
    uses=(*MODEL_DIMS, "noise", "rate", "replicate"),
    needs=("rate",),
    chunk_size=1,
    chunk_unit="ramp",
    chunks=4,
    deterministic_one_chunk=False,
    defaults={"omega_low": paper.RAMP_LOW, "omega_high": paper.RAMP_HIGH, "dt": DEFAULT_DT},
    run=_run,
    merge=_merge,
    variables=_variables,
    plot="drumflow.plotting.sweep:plot_hysteresis",
    check=_check,
)
