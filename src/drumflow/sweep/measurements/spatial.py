"""The ``spatial`` measurement: avalanches of the spatial drum at each ``(cells, omega, D0)``.

The spatial drum (:func:`drumflow.spatial.simulate_spatial`) of ``cells`` columns from rest at
``theta_r``, ``burn_in + chunk_size`` episodes per chunk, the first ``burn_in`` left out (from the
flat start the drive's noise keeps the surface mirror-symmetric until round-off breaks the
symmetry: ``docs/spatial.md``). The avalanches are the space-time clusters of the kept episodes
(:attr:`drumflow.spatial.SpatialRun.avalanche_clusters`): their number, means and standard
deviations of ``duration``, ``size`` and extent (``n_slipped / (N - 1)``), the fraction that do
not reach both walls; beside them the number of episodes, the fraction of time sliding and the
regime (intermittent, continuous, mixed over chunks, vertical). Options ``layer``, ``kappa`` and
``burn_in``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...model import ParameterError, check_count, check_finite
from ..grid import MODEL_DIMS
from .base import Measurement, Result, Variable
from .common import check_run_point, combine, mean_std, model_of, moments

__all__ = ["MEASUREMENT", "SPATIAL_REGIME_CODES", "SPATIAL_QUANTITIES", "spatial_model_of", "spatial_chunk_values"]

#: Codes of the ``spatial`` measurement's ``regime``: ``mixed`` where some chunks ended in
#: continuous flow and others did not; ``vertical`` where a chunk reached the vertical (outside the model).
SPATIAL_REGIME_CODES: dict[str, int] = {"intermittent": 0, "continuous": 1, "mixed": 4, "vertical": 5}
#: Episodes each chunk runs before it records (the flat start's transient; ``--set burn_in=K``).
SPATIAL_BURN_IN = 20
#: Quantities whose mean and standard deviation ``spatial`` reports.
SPATIAL_QUANTITIES: tuple[str, ...] = ("duration", "size", "extent", "v_peak")


def _check(opts: dict[str, Any], given: frozenset[str]) -> dict[str, Any]:
    from ...spatial.model import LAYERS

    if opts["layer"] not in LAYERS:
        raise ParameterError(f"layer = {opts['layer']!r} must be one of {', '.join(LAYERS)}")
    opts["kappa"] = check_finite("kappa", opts["kappa"], nonneg=True)
    if opts["dt"] is not None:  # None: simulate_spatial's default step of its default scheme
        opts["dt"] = check_finite("dt", opts["dt"], positive=True)
    opts["microslip_threshold"] = check_finite("microslip_threshold", opts["microslip_threshold"], positive=True)
    opts["burn_in"] = check_count("burn_in", opts["burn_in"], 0)
    if opts["max_slip"] is not None:  # None: simulate_spatial's default, max(2e4, 20 / rho)
        opts["max_slip"] = check_finite("max_slip", opts["max_slip"], positive=True)
    return opts


def _check_point(coords, opts: Mapping[str, Any], chunk_size: int) -> None:
    # no check of the angle's range: the spatial drum reports a surface that became vertical as its regime
    check_run_point(coords, opts, chunk_size, dt=opts["dt"], angle_range=False)


def spatial_model_of(coords: Mapping[str, float | None], opts: Mapping[str, Any]):
    """The :class:`drumflow.spatial.SpatialModel` of a grid point of a ``spatial`` sweep."""
    from ...spatial import SpatialModel

    return SpatialModel(
        cells=int(coords["cells"]), kappa=float(opts["kappa"]), model=model_of(coords, opts), layer=opts["layer"]
    )


def spatial_chunk_values(run, burn_in: int = 0) -> Result:
    """The chunk result of one :class:`drumflow.spatial.SpatialRun` (what ``spatial`` merges).

    The first ``burn_in`` episodes of the run are left out: its avalanches are the complete
    space-time clusters (:attr:`~drumflow.spatial.SpatialRun.avalanche_clusters`) from the onset of
    episode ``burn_in`` on.
    """
    from ...spatial.clusters import wall_to_wall

    episodes = run.avalanches
    n_if = run.model.interfaces
    tab = run.avalanche_clusters
    if burn_in:
        start = episodes["t_B"].to_numpy()[burn_in] if len(episodes) > burn_in else np.inf
        tab = tab[tab["t_B"].to_numpy() >= start]
    cols = {
        "duration": tab["duration"].to_numpy(dtype=float),
        "size": tab["size"].to_numpy(dtype=float),
        "extent": tab["n_slipped"].to_numpy(dtype=float) / n_if,
        "v_peak": tab["v_peak"].to_numpy(dtype=float),
    }
    walls = wall_to_wall(tab, n_if)
    return {
        "n_avalanches": len(tab),
        "n_episodes": max(len(episodes) - burn_in, 0),
        "n_local": int(np.sum(~walls)),
        "n_microslips": run.n_microslips,
        "continuous": int(run.regime == "continuous"),
        "vertical": int(run.regime == "vertical"),
        "t_simulated": run.t_final,
        "t_sliding": run.sliding_time,
        "moments": {q: moments(cols[q]) for q in SPATIAL_QUANTITIES},
    }


def _run(coords, chunk: int, n_chunks: int, seed: np.random.SeedSequence, chunk_size: int, opts) -> Result:
    from ...spatial import simulate_spatial

    noise = float(coords["noise"])
    run = simulate_spatial(
        spatial_model_of(coords, opts),
        omega=float(coords["omega"]),
        noise=noise,
        avalanches=int(chunk_size) + int(opts["burn_in"]),
        seed=seed,
        microslip_threshold=opts["microslip_threshold"],
        max_slip=opts["max_slip"],
        **({"dt": opts["dt"]} if noise > 0 and opts["dt"] is not None else {}),
    )
    return spatial_chunk_values(run, int(opts["burn_in"]))


def _merge(chunks: Sequence[Result], opts) -> Result:
    mom = {q: (0, 0.0, 0.0) for q in SPATIAL_QUANTITIES}
    for c in chunks:
        for q in SPATIAL_QUANTITIES:
            mom[q] = combine(mom[q], tuple(c["moments"][q]))
    out: Result = {}
    for q in SPATIAL_QUANTITIES:
        mean, std = mean_std(mom[q])
        out[f"{q}_mean"], out[f"{q}_std"] = mean, std
    n = sum(c["n_avalanches"] for c in chunks)
    n_local = sum(c["n_local"] for c in chunks)
    n_cont = sum(c["continuous"] for c in chunks)
    n_vert = sum(c["vertical"] for c in chunks)
    t_sim = math.fsum(c["t_simulated"] for c in chunks)
    t_sl = math.fsum(c["t_sliding"] for c in chunks)
    if n_vert:
        key = "vertical"
    elif n_cont == 0:
        key = "intermittent"
    else:
        key = "continuous" if n_cont == len(chunks) else "mixed"
    out.update(
        regime=SPATIAL_REGIME_CODES[key],
        n_avalanches=float(n),
        n_episodes=float(sum(c["n_episodes"] for c in chunks)),
        n_local=float(n_local),
        frac_local=n_local / n if n else math.nan,
        frac_sliding=t_sl / t_sim if t_sim > 0 else math.nan,
        n_microslips=float(sum(c["n_microslips"] for c in chunks)),
        n_continuous=float(n_cont),
        n_chunks=float(len(chunks)),
        t_simulated=t_sim,
    )
    return out


def _variables(opts) -> dict[str, Variable]:
    what = {
        "duration": "avalanche duration (the space-time cluster's first onset to its last stop)",
        "size": "avalanche size (mass its slips carried across interfaces)",
        "extent": "avalanche extent (fraction of the interfaces that slipped)",
        "v_peak": "largest interface velocity of the avalanche",
    }
    v: dict[str, Variable] = {}
    for q in SPATIAL_QUANTITIES:
        v[f"{q}_mean"] = Variable(attrs={"long_name": f"mean {what[q]}"})
        v[f"{q}_std"] = Variable(attrs={"long_name": f"standard deviation of the {what[q]} (ddof=1)"})
    v["regime"] = Variable(
        attrs={
            "long_name": "flow regime of the chunks (-1: not computed)",
            "flag_values": np.array(list(SPATIAL_REGIME_CODES.values()), dtype=np.int8),
            "flag_meanings": " ".join(SPATIAL_REGIME_CODES),
        },
        dtype="int8",
        fill=-1,
    )
    v["n_avalanches"] = Variable(attrs={"long_name": "avalanches: space-time clusters (all chunks)"})
    v["n_episodes"] = Variable(attrs={"long_name": "episodes, onset at full rest to the next full rest (all chunks)"})
    v["n_local"] = Variable(attrs={"long_name": "avalanches that do not reach both walls"})
    v["frac_local"] = Variable(attrs={"long_name": "fraction of the avalanches that do not reach both walls"})
    v["frac_sliding"] = Variable(attrs={"long_name": "fraction of the simulated time during which an avalanche runs"})
    v["n_microslips"] = Variable(attrs={"long_name": "micro-slips with a peak in [1e-3, microslip_threshold)"})
    v["n_continuous"] = Variable(attrs={"long_name": "chunks that ended in continuous flow"})
    v["n_chunks"] = Variable(attrs={"long_name": "chunks (independent runs from rest)"})
    v["t_simulated"] = Variable(attrs={"long_name": "simulated time, all chunks"})
    return v


MEASUREMENT = Measurement(
    name="spatial",
    uses=(*MODEL_DIMS, "noise", "omega", "replicate", "cells"),
    needs=("omega", "cells"),
    chunk_size=200,
    chunk_unit="episodes",
    chunks=1,
    deterministic_one_chunk=True,
    defaults={
        "layer": "drum",
        "kappa": 0.0,
        "dt": None,
        "microslip_threshold": 0.1,
        "max_slip": None,
        "burn_in": SPATIAL_BURN_IN,
    },
    run=_run,
    merge=_merge,
    variables=_variables,
    plot="drumflow.plotting.spatial:plot_spatial_sweep",
    check=_check,
    check_point=_check_point,
)
