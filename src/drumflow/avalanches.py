"""The avalanche table: one row per avalanche, its four phase durations.

Columns (DESIGN.md section 2):

``t_B``
    time of the stick-to-slip transition that starts the avalanche (B);
``tau_A``
    loading time, B minus the previous stop (``NaN`` for the first avalanche,
    whose loading did not start from a stop);
``tau_B``
    C - B, the sudden rise to the first maximum of ``v``;
``tau_C``
    D - C, the slow decrease along the rising branch of ``F`` down to the
    first downward crossing of the fold ``v = v_r(theta)``;
``tau_D``
    A - D, the final decrease to the stop;
``theta_B``, ``theta_A``
    angle at onset and at the avalanche's own stop;
``v_peak``
    the largest ``v`` of the avalanche;
``omega_B``
    ``omega`` at B (useful under ramps).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ._kernels import ROW_COLUMNS

__all__ = ["COLUMNS", "PHASES", "to_frame", "summary"]

COLUMNS: tuple[str, ...] = ROW_COLUMNS
PHASES: tuple[str, ...] = ("tau_A", "tau_B", "tau_C", "tau_D")


def to_frame(rows: np.ndarray) -> pd.DataFrame:
    """Wrap an ``(n, 9)`` array of kernel rows as the avalanche table."""
    return pd.DataFrame(np.asarray(rows, dtype=np.float64).reshape(-1, len(COLUMNS)), columns=list(COLUMNS))


def summary(table: pd.DataFrame) -> dict[str, dict[str, float | None]]:
    """Mean and standard deviation (``ddof=1``) of each phase, ignoring missing values.

    Returns ``None`` where a statistic has no data (no avalanche, or one value for a std).
    """
    out: dict[str, dict[str, float | None]] = {}
    for name in PHASES:
        x = table[name].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        mean = float(x.mean()) if x.size else None
        std = float(x.std(ddof=1)) if x.size > 1 else None
        out[name] = {"mean": mean, "std": std, "n": int(x.size)}
    return out
