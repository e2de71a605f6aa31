"""The ``slowdown`` measurement: ``omega_c``, the end of the intermittent regime, at each model.

``omega_c`` and its bisection bracket (:func:`drumflow.analysis.slowdown.omega_c`), noise-free:
one chunk per point.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ...model import check_finite
from ..grid import MODEL_DIMS
from .base import Measurement, Result, Variable
from .common import model_of

__all__ = ["MEASUREMENT"]


def _check(opts: dict[str, Any], given: frozenset[str]) -> dict[str, Any]:
    opts["rel_tol"] = check_finite("rel_tol", opts["rel_tol"], positive=True)
    return opts


def _run(coords, chunk: int, n_chunks: int, seed: np.random.SeedSequence, chunk_size: int, opts) -> Result:
    from ...analysis.slowdown import omega_c

    w = omega_c(model_of(coords, opts), rel_tol=opts["rel_tol"])
    return {"omega_c": float(w.omega_c), "lo": float(w.lo), "hi": float(w.hi)}


def _merge(chunks: Sequence[Result], opts) -> Result:
    c = chunks[0]
    return {"omega_c": c["omega_c"], "omega_c_lo": c["lo"], "omega_c_hi": c["hi"]}


def _variables(opts) -> dict[str, Variable]:
    return {
        "omega_c": Variable(
            attrs={"long_name": "largest fixed omega at which the avalanche from stick stops (D0 = 0)"}
        ),
        "omega_c_lo": Variable(attrs={"long_name": "lower end of the bisection bracket of omega_c (stops)"}),
        "omega_c_hi": Variable(attrs={"long_name": "upper end of the bisection bracket of omega_c (flows on)"}),
    }


MEASUREMENT = Measurement(
    name="slowdown",
    uses=MODEL_DIMS,
    needs=(),
    chunk_size=1,
    chunk_unit="(one computation)",
    chunks=1,
    deterministic_one_chunk=True,
    defaults={"rel_tol": 1e-12},
    run=_run,
    merge=_merge,
    variables=_variables,
    plot="drumflow.plotting.sweep:plot_slowdown",
    check=_check,
)
