"""The result of a simulation, and how seeds become random streams.

:class:`Run` is what :func:`drumflow.simulate` returns, whatever the method; the
seeding helpers are shared by every method so that the same seed means the same thing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Literal

import numpy as np

from .avalanches import summary
from .model import ParameterError

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["Run", "Regime", "seed_sequence", "seed_repr", "chain_seed"]

Regime = Literal["intermittent", "continuous"]


@dataclass
class Run:
    """The result of :func:`drumflow.simulate`.

    Parameters
    ----------
    columns : dict of str to numpy.ndarray
        The avalanche table as arrays (:func:`drumflow.avalanches.columns`), ordered by
        chain, then by time. :attr:`avalanches` is the same table as a pandas frame.
    regime : {"intermittent", "continuous"}
        ``"continuous"`` when the run (or any of its chains) ended in a slip longer than ``max_slip``.
    n_microslips : int
        Slip episodes with a peak in ``[1e-3, microslip_threshold)``, merged into loading.
    samples : pandas.DataFrame or None
        Trajectory samples ``t, v, theta, omega`` every ``sample_every``, if asked.
    t_final : float
        Where the run stopped; for several chains, their simulated times added up (so that
        ``n_avalanches / t_final`` is a rate).
    v_final, theta_final : float
        The state at the end (of chain 0).
    n_steps : int
        Accepted integrator steps (all chains).
    metadata : dict
        Package version, parameters, protocol, seed, the method and the settings it used.
    sliding_for : float
        How long the slip in progress at the end had lasted (chain 0; 0 when the pile was at rest).

    Examples
    --------
    >>> import drumflow as df
    >>> run = df.simulate(omega=3e-4, avalanches=3)
    >>> run.regime, run.n_avalanches, round(float(run.avalanches["tau_C"].iloc[-1]), 2)
    ('intermittent', 3, 333.77)
    """

    columns: dict[str, np.ndarray]
    regime: Regime
    n_microslips: int
    samples: pd.DataFrame | None
    t_final: float
    v_final: float
    theta_final: float
    n_steps: int
    metadata: dict = field(default_factory=dict)
    sliding_for: float = 0.0

    @cached_property
    def avalanches(self) -> pd.DataFrame:
        """The avalanche table (columns :data:`drumflow.avalanches.COLUMNS`), one row per avalanche.

        Built from :attr:`columns` on first use, so that a run that is only written to
        Parquet or summarised never imports pandas.

        Examples
        --------
        >>> import drumflow as df
        >>> df.simulate(omega=3e-4, avalanches=2).avalanches.shape
        (2, 10)
        """
        import pandas as pd

        return pd.DataFrame(self.columns)

    @property
    def n_avalanches(self) -> int:
        """Number of rows of the avalanche table.

        Examples
        --------
        >>> import drumflow as df
        >>> df.simulate(omega=3e-4, avalanches=2).n_avalanches
        2
        """
        return len(self.columns["t_B"])

    def summary(self) -> dict:
        """Mean and standard deviation of each ``tau_*``.

        Returns
        -------
        dict
            ``{phase: {"mean", "std", "n"}}`` as :func:`drumflow.avalanches.summary`.

        Examples
        --------
        >>> import drumflow as df
        >>> s = df.simulate(omega=3e-4, avalanches=3).summary()
        >>> round(s["tau_B"]["mean"], 2), s["tau_A"]["n"]
        (31.91, 2)
        """
        return summary(self.columns)

    def to_dict(self, include_rows: bool = True) -> dict:
        """JSON-ready dictionary (the ``drumflow simulate --json`` contract).

        Parameters
        ----------
        include_rows : bool
            Include the avalanche table as a list of records under ``"avalanches"``
            (non-finite values as ``None``).

        Returns
        -------
        dict
            ``regime``, ``n_avalanches``, ``n_microslips``, ``t_final``, ``sliding_for``,
            ``summary``, ``metadata`` and, if asked, ``avalanches``.

        Examples
        --------
        >>> import drumflow as df
        >>> d = df.simulate(omega=3e-4, avalanches=2).to_dict()
        >>> d["n_avalanches"], d["avalanches"][0]["tau_A"]
        (2, None)
        """
        out = {
            "regime": self.regime,
            "n_avalanches": self.n_avalanches,
            "n_microslips": self.n_microslips,
            "t_final": self.t_final,
            "sliding_for": self.sliding_for,
            "summary": self.summary(),
            "metadata": self.metadata,
        }
        if include_rows:
            recs = self.avalanches.to_dict(orient="records")
            out["avalanches"] = [
                {k: (None if isinstance(x, float) and not math.isfinite(x) else x) for k, x in r.items()} for r in recs
            ]
        return out


def seed_sequence(seed) -> np.random.SeedSequence:
    """Turn ``seed`` (a non-negative integer, a ``SeedSequence`` or ``None``) into a ``SeedSequence``.

    Parameters
    ----------
    seed : int, numpy.random.SeedSequence or None
        ``None`` draws fresh entropy; a ``SeedSequence`` is returned as it is.

    Returns
    -------
    numpy.random.SeedSequence
        The seed.

    Raises
    ------
    ParameterError
        If ``seed`` is a negative integer, a float, a bool or anything else.

    Examples
    --------
    >>> seed_sequence(7).entropy
    7
    """
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if seed is None:
        return np.random.SeedSequence()
    if isinstance(seed, (bool, float)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed = {seed!r} must be a non-negative integer")
    return np.random.SeedSequence(int(seed))


def chain_seed(ss: np.random.SeedSequence, i: int) -> np.random.SeedSequence:
    """The seed of chain ``i``: the ``i``-th child ``SeedSequence.spawn`` would give, without spawning.

    ``ss`` itself is not changed, so the same object always gives the same run.

    Parameters
    ----------
    ss : numpy.random.SeedSequence
        The run's seed.
    i : int
        Index of the chain, ``>= 0``.

    Returns
    -------
    numpy.random.SeedSequence
        The seed of chain ``i``.

    Examples
    --------
    >>> import numpy as np
    >>> ss = np.random.SeedSequence(7)
    >>> chain_seed(ss, 2).spawn_key == ss.spawn(3)[2].spawn_key
    True
    """
    return np.random.SeedSequence(ss.entropy, spawn_key=tuple(ss.spawn_key) + (i,), pool_size=ss.pool_size)


def seed_repr(ss: np.random.SeedSequence | None):
    """JSON form of a ``SeedSequence`` (``entropy`` and ``spawn_key``), ``None`` for none.

    Parameters
    ----------
    ss : numpy.random.SeedSequence or None
        The seed.

    Returns
    -------
    dict or None
        ``{"entropy": int or list of int, "spawn_key": list of int}``.

    Examples
    --------
    >>> seed_repr(chain_seed(seed_sequence(7), 1))
    {'entropy': 7, 'spawn_key': [1]}
    """
    if ss is None:
        return None
    ent = ss.entropy
    return {
        "entropy": int(ent) if not isinstance(ent, (list, tuple)) else [int(e) for e in ent],
        "spawn_key": list(ss.spawn_key),
    }
