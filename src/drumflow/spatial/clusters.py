"""Avalanches as space-time clusters: the slips of the interfaces joined where neighbours slide together.

An **episode** (the rows of :attr:`SpatialRun.avalanches <drumflow.spatial.SpatialRun>`) runs from an
onset while the whole surface is at rest until it is at rest again, so two slips far apart that
happen to overlap in time, or follow one another without a full rest, are one episode. A
**cluster** is what a camera would call one avalanche: a connected set of slips in space and
time. Each interface's slip runs from its onset to its stop; two slips belong to one cluster when
they are on neighbouring interfaces (``|j - k| = 1``) and overlap in time, and clusters are the
connected components of that relation.

The kernels log every finished slip (interface, onset, stop, the mass ``int q_j dt`` it carried,
its peak velocity; :mod:`drumflow.spatial._kernels.layout`), so a cluster's size is the mass its
slips carried, and the sizes of the clusters of an episode add up to the episode's size.
``docs/spatial.md`` (section *Avalanches as clusters*) states the definition.
"""

from __future__ import annotations

import numpy as np

from ..schema import FLOAT, INT, LENGTH_UNITS, TIME_UNITS, VELOCITY_UNITS, Column, Table

__all__ = [
    "CLUSTER_TABLE",
    "SLIP_COLUMNS",
    "find_clusters",
    "cluster_table",
    "avalanche_clusters",
    "clusters_per_episode",
    "wall_to_wall",
]

#: The columns of a slip log (one row per slip of one interface): what the kernels write, and the chain.
SLIP_COLUMNS = ("j", "t_on", "t_off", "mass", "peak")

#: One row per cluster (:func:`cluster_table`), in the order of the chains, then of their first onsets.
CLUSTER_TABLE = Table(
    "cluster",
    (
        Column("t_B", FLOAT, "time", TIME_UNITS, "time of the cluster's first onset (within its chain)", kernel=False),
        Column("duration", FLOAT, "duration", TIME_UNITS, "last stop minus first onset of the cluster's slips", kernel=False),
        Column("j_B", INT, "index", "1", "interface of the cluster's first onset", kernel=False),
        Column("j_first", INT, "index", "1", "first interface that slid in the cluster", kernel=False),
        Column("j_last", INT, "index", "1", "last interface that slid in the cluster", kernel=False),
        Column("n_slipped", INT, "count", "1", "distinct interfaces that slid in the cluster", kernel=False),
        Column("n_slips", INT, "count", "1", "slips in the cluster (an interface may slip more than once)", kernel=False),
        Column("size", FLOAT, "mass", LENGTH_UNITS, "mass its slips carried, sum int q_j dt (height units)", kernel=False),
        Column("v_peak", FLOAT, "velocity", VELOCITY_UNITS, "largest velocity of its slips", kernel=False),
        Column("episode", INT, "index", "1", "row of the episode table it lies in (within its chain)", kernel=False),
        Column("chain", INT, "index", "1", "independent trajectory of the cluster", kernel=False),
    ),
)  # fmt: skip


def find_clusters(j, t_on, t_off) -> np.ndarray:
    """Cluster labels of slips: neighbours (``|j - k| = 1``) that overlap in time are joined.

    Two slips ``a`` and ``b`` overlap when ``t_on[a] < t_off[b]`` and ``t_on[b] < t_off[a]``
    (slips that only touch at one instant are apart). The slips of one interface do not overlap one
    another, so a slip ``s`` on ``j`` overlaps a slip on ``j +- 1`` that started before it only if
    that is the latest slip there to have started by ``t_on[s]``: these edges (found by a sorted
    search per interface), and the same from the other side, give the graph whose connected
    components (:func:`scipy.sparse.csgraph.connected_components`) are the clusters.

    Parameters
    ----------
    j, t_on, t_off : array_like
        Per slip: the interface and the onset and stop times.

    Returns
    -------
    numpy.ndarray
        ``int64`` labels, ``0 .. K - 1`` numbered by each cluster's earliest onset.

    Examples
    --------
    >>> # interfaces 0 and 1 overlap, 3 slips alone at the same time, 1 again later (apart)
    >>> find_clusters([0, 1, 3, 1], [0.0, 1.0, 0.5, 5.0], [2.0, 3.0, 2.5, 6.0]).tolist()
    [0, 0, 1, 2]
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    jj = np.asarray(j, dtype=np.int64)
    on = np.asarray(t_on, dtype=float)
    off = np.asarray(t_off, dtype=float)
    if not (on.shape == off.shape == jj.shape) or jj.ndim != 1:
        raise ValueError("j, t_on and t_off must be 1-D arrays of one length")
    n = jj.size
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    # the slips sorted by interface, then onset: each interface's slips are one contiguous run
    order = np.lexsort((on, jj))
    js, ons, offs = jj[order], on[order], off[order]
    ifaces, starts = np.unique(js, return_index=True)
    runs = {int(k): (int(a), int(b)) for k, a, b in zip(ifaces, starts, np.append(starts[1:], n), strict=True)}
    src, dst = [np.zeros(0, dtype=np.int64)], [np.zeros(0, dtype=np.int64)]
    for k, (a, b) in runs.items():
        for nb in (k - 1, k + 1):
            if nb not in runs:
                continue
            q = np.arange(*runs[nb])
            # the latest slip of interface k to have started by each onset on its neighbour
            pos = np.searchsorted(ons[a:b], ons[q], side="right") - 1
            ok = pos >= 0
            cand, qq = pos[ok] + a, q[ok]
            hit = ons[qq] < offs[cand]
            src.append(qq[hit])
            dst.append(cand[hit])
    s_, d_ = np.concatenate(src), np.concatenate(dst)
    graph = coo_matrix((np.ones(s_.size), (s_, d_)), shape=(n, n))
    _, lab_sorted = connected_components(graph, directed=False)
    lab = np.empty(n, dtype=np.int64)
    lab[order] = lab_sorted
    # number the clusters by their earliest onset (ties: the lower interface)
    seq = lab[np.lexsort((jj, on))]
    uniq, first = np.unique(seq, return_index=True)
    new_id = np.empty(uniq.size, dtype=np.int64)
    new_id[np.argsort(first)] = np.arange(uniq.size)
    return new_id[np.searchsorted(uniq, lab)]


def cluster_table(slips, episodes=None) -> dict[str, np.ndarray]:
    """The clusters of a slip log, one row each (:data:`CLUSTER_TABLE`).

    Parameters
    ----------
    slips : pandas.DataFrame
        :data:`SLIP_COLUMNS` and ``chain``.
    episodes : pandas.DataFrame, optional
        The episode table (``t_B``, ``duration``, ``chain``): each cluster's ``episode`` is the row
        (counted within its chain) whose ``[t_B, t_B + duration]`` holds the cluster's first onset,
        ``-1`` if none does (a micro-slip, or the episode still running at the end).

    Returns
    -------
    dict of str to numpy.ndarray
        The columns of :data:`CLUSTER_TABLE`.
    """
    import pandas as pd

    parts = []
    for chain in np.unique(slips["chain"].to_numpy()) if len(slips) else ():
        s = slips[slips["chain"].to_numpy() == chain]
        j, on, off = (s[c].to_numpy() for c in ("j", "t_on", "t_off"))
        d = pd.DataFrame({"lab": find_clusters(j, on, off), "j": j, "on": on, "off": off,
                          "mass": s["mass"].to_numpy(dtype=float), "peak": s["peak"].to_numpy(dtype=float)})  # fmt: skip
        # the first onset of each cluster (ties: the lower interface), then the aggregates
        firsts = d.sort_values(["lab", "on", "j"]).groupby("lab", sort=True).first()
        g = d.groupby("lab", sort=True)
        t_b = firsts["on"].to_numpy()
        ep = np.full(t_b.size, -1, dtype=np.int64)
        if episodes is not None and len(episodes):
            e = episodes[episodes["chain"].to_numpy() == chain]
            ep_t = e["t_B"].to_numpy(dtype=float)
            ep_end = ep_t + e["duration"].to_numpy(dtype=float)
            r = np.searchsorted(ep_t, t_b, side="right") - 1
            inside = (r >= 0) & (t_b <= ep_end[np.maximum(r, 0)])
            ep = np.where(inside, r, -1)
        parts.append({
            "t_B": t_b, "duration": g["off"].max().to_numpy() - t_b, "j_B": firsts["j"].to_numpy(),
            "j_first": g["j"].min().to_numpy(), "j_last": g["j"].max().to_numpy(), "n_slipped": g["j"].nunique().to_numpy(),
            "n_slips": g.size().to_numpy(), "size": g["mass"].sum().to_numpy(), "v_peak": g["peak"].max().to_numpy(),
            "episode": ep, "chain": np.full(t_b.size, int(chain)),
        })  # fmt: skip
    return {
        c.name: np.concatenate([p[c.name] for p in parts]).astype(c.dtype) if parts else np.zeros(0, dtype=c.dtype)
        for c in CLUSTER_TABLE.columns
    }


def avalanche_clusters(clusters, threshold: float, open_since=None):
    """The clusters that are avalanches: complete, with ``v_peak >= threshold``.

    A cluster inside an episode row is complete. One in no episode row belongs to a micro-slip
    episode (its peak is below the threshold) or to the episode still running at the end; there it
    is complete when its last stop came before the onset of every slip still open at the end
    (``open_since``): a later slip cannot overlap it, so it cannot grow. A cluster whose peak stays
    below the micro-slip threshold is a micro-slip, part of the loading, as for the episodes.

    Parameters
    ----------
    clusters : pandas.DataFrame
        A cluster table (:data:`CLUSTER_TABLE`).
    threshold : float
        The micro-slip threshold of the run (``metadata["microslip_threshold"]``).
    open_since : sequence of float or None, optional
        Per chain, the earliest onset of the slips still open at the end of the run (``None``
        where none is: the surface ended at rest); ``metadata["open_slip_onset"]``. Without it the
        clusters of the running episode are left out.

    Returns
    -------
    pandas.DataFrame
        Those rows, with a fresh index.
    """
    inside, running = _complete(clusters, threshold, open_since)
    return clusters[inside | running].reset_index(drop=True)


def _complete(clusters, threshold: float, open_since):
    """Masks of the avalanche clusters inside an episode row, and of the complete ones of the running episode."""
    big = clusters["v_peak"].to_numpy() >= threshold
    inside = (clusters["episode"].to_numpy() >= 0) & big
    running = np.zeros(len(clusters), dtype=bool)
    if open_since is not None and len(clusters):
        limit = np.array([np.inf if x is None else float(x) for x in open_since])
        end = clusters["t_B"].to_numpy() + clusters["duration"].to_numpy()
        running = ~inside & big & (end < limit[clusters["chain"].to_numpy()])
    return inside, running


def wall_to_wall(tab, interfaces: int) -> np.ndarray:
    """Which avalanches (rows of a cluster or episode table) reached both walls: ``j_first = 0`` and ``j_last = N - 2``.

    The others stop short of a wall: the local avalanches.

    Parameters
    ----------
    tab : pandas.DataFrame
        A table with ``j_first`` and ``j_last``.
    interfaces : int
        ``N - 1``.

    Returns
    -------
    numpy.ndarray
        One bool per row.
    """
    return (tab["j_first"].to_numpy() == 0) & (tab["j_last"].to_numpy() == interfaces - 1)


def clusters_per_episode(clusters, episodes, threshold: float, open_since=None) -> dict:
    """How many clusters the episodes held: the avalanche clusters (``v_peak >= threshold``) of each episode row.

    Returns ``{"episodes", "clusters", "episodes_with_several", "max_per_episode", "micro_clusters",
    "outside", "running"}``: the episode rows, the avalanche clusters inside them, the episodes holding
    two or more, the most in one, the clusters inside episodes whose peak stays below ``threshold``
    (micro-slips there), the clusters in no episode row (micro-slip episodes, the running one), and
    the complete avalanche clusters of the episode still running (:func:`avalanche_clusters` with
    ``open_since``).
    """
    in_row = clusters["episode"].to_numpy() >= 0
    inside, running = _complete(clusters, threshold, open_since)
    big = clusters[inside]
    counts = big.groupby(["chain", "episode"]).size() if len(big) else None
    return {
        "episodes": int(len(episodes)),
        "clusters": int(inside.sum()),
        "episodes_with_several": int((counts >= 2).sum()) if counts is not None else 0,
        "max_per_episode": int(counts.max()) if counts is not None else 0,
        "micro_clusters": int(in_row.sum() - inside.sum()),
        "outside": int(len(clusters) - in_row.sum()),
        "running": int(running.sum()),
    }
