"""The result of a simulation, and how seeds become random streams.

:class:`Run` is what :func:`drumflow.simulate` returns, whatever the method; the
seeding helpers are shared by every method so that the same seed means the same thing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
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

    Attributes
    ----------
    avalanches : pandas.DataFrame
        The avalanche table (columns :data:`drumflow.avalanches.COLUMNS`), ordered by
        chain, then by time.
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
    sliding_for: float = 0.0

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
    """``seed`` (a non-negative integer, a ``SeedSequence`` or ``None``) as a ``SeedSequence``."""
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
    """
    return np.random.SeedSequence(ss.entropy, spawn_key=tuple(ss.spawn_key) + (i,), pool_size=ss.pool_size)


def seed_repr(ss: np.random.SeedSequence | None):
    """JSON form of a ``SeedSequence`` (``entropy`` and ``spawn_key``), ``None`` for none."""
    if ss is None:
        return None
    ent = ss.entropy
    return {
        "entropy": int(ent) if not isinstance(ent, (list, tuple)) else [int(e) for e in ent],
        "spawn_key": list(ss.spawn_key),
    }
