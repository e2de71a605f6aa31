"""The avalanche table: one row per avalanche, its four phase durations.

Its columns, with their dtypes, units and meanings, are defined once in :mod:`drumflow.schema`
(:data:`drumflow.schema.TABLE`); :data:`COLUMNS` and :data:`KERNEL_COLUMNS` are its names.
``tau_A`` is B minus the previous stop, ``NaN`` for the first avalanche, whose loading did not
start from a stop; ``tau_C`` and ``tau_D`` are ``NaN`` for a slip that stopped without crossing
the fold. Rows are ordered by ``chain`` (the independent trajectory, 0 for a single one), then
by time; ``t_B`` is the time within the chain.

The definitions of the phases, micro-slips and the first row are in ``docs/model.md``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from .schema import TABLE

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["COLUMNS", "KERNEL_COLUMNS", "PHASES", "columns", "to_frame", "summary"]

#: The columns the compiled kernels write, in their order (:data:`drumflow.schema.TABLE`).
KERNEL_COLUMNS: tuple[str, ...] = TABLE.kernel_names
#: The columns of the avalanche table (:data:`drumflow.schema.TABLE`).
COLUMNS: tuple[str, ...] = TABLE.names
#: The four phase durations. A choice by meaning, not by kind (another duration column would
#: not be a phase); ``tests/test_schema.py`` checks that they are columns of the table.
PHASES: tuple[str, ...] = ("tau_A", "tau_B", "tau_C", "tau_D")


def columns(rows: np.ndarray, chain=None) -> dict[str, np.ndarray]:
    """An ``(n, NROW)`` array of kernel rows as the avalanche table's columns, without pandas.

    The command line writes and summarises a run from these arrays, so that a run that
    only writes a Parquet file never imports pandas (a sixth of the process's fixed cost).

    Parameters
    ----------
    rows : array_like of float
        Kernel rows, reshaped to ``(n, NROW)`` (columns :data:`KERNEL_COLUMNS`;
        ``NROW = len(KERNEL_COLUMNS)``).
    chain : array_like of int, optional
        Each row's chain (length ``n``); all rows are chain 0 when it is omitted.

    Returns
    -------
    dict of str to numpy.ndarray
        ``{column: values}`` in the order of :data:`COLUMNS`, each of its dtype in
        :data:`drumflow.schema.TABLE` (float64, and int64 for ``chain``).

    Examples
    --------
    >>> import numpy as np
    >>> cols = columns(np.arange(18.0))
    >>> list(cols) == list(COLUMNS), cols["tau_A"].tolist(), cols["chain"].tolist()
    (True, [1.0, 10.0], [0, 0])
    """
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, TABLE.nrow)
    return TABLE.arrays(rows, chain=np.zeros(len(rows), dtype=np.int64) if chain is None else chain)


def to_frame(rows: np.ndarray, chain=None) -> pd.DataFrame:
    """Wrap an ``(n, NROW)`` array of kernel rows as the avalanche table.

    Parameters
    ----------
    rows : array_like of float
        Kernel rows, reshaped to ``(n, NROW)`` (columns :data:`KERNEL_COLUMNS`;
        ``NROW = len(KERNEL_COLUMNS)``).
    chain : array_like of int, optional
        Each row's chain (length ``n``); all rows are chain 0 when it is omitted.

    Returns
    -------
    pandas.DataFrame
        The avalanche table, columns :data:`COLUMNS` (the arrays of :func:`columns`).

    Examples
    --------
    >>> import numpy as np
    >>> frame = to_frame(np.zeros(18))
    >>> frame.shape, frame["chain"].tolist()
    ((2, 10), [0, 0])
    """
    import pandas as pd

    return pd.DataFrame(columns(rows, chain))


def summary(
    table: pd.DataFrame | Mapping[str, np.ndarray], names: Sequence[str] = PHASES
) -> dict[str, dict[str, float | None]]:
    """Mean and standard deviation (``ddof=1``) of each phase, ignoring missing values.

    The one summary of an avalanche table: :meth:`drumflow.Run.summary` and the spatial
    run's summary (with its own columns) are this function.

    Parameters
    ----------
    table : pandas.DataFrame or mapping of str to array_like
        An avalanche table (at least the columns ``names``), as a frame or as the
        arrays of :func:`columns`.
    names : sequence of str
        The columns to summarise (default :data:`PHASES`).

    Returns
    -------
    dict
        ``{name: {"mean": float or None, "std": float or None, "n": int}}`` for each
        column; ``None`` where a statistic has no data (no avalanche, or one value for a std).

    Examples
    --------
    >>> import numpy as np
    >>> table = to_frame([[0, np.nan, 1, 2, 3, 0, 0, 1, 0], [5, 4, 3, 2, 3, 0, 0, 1, 0]])
    >>> summary(table)["tau_A"], summary(table)["tau_B"]["mean"]
    ({'mean': 4.0, 'std': None, 'n': 1}, 2.0)
    """
    out: dict[str, dict[str, float | None]] = {}
    for name in names:
        x = np.asarray(table[name], dtype=float)
        x = x[np.isfinite(x)]
        mean = float(x.mean()) if x.size else None
        std = float(x.std(ddof=1)) if x.size > 1 else None
        out[name] = {"mean": mean, "std": std, "n": int(x.size)}
    return out
