"""Avalanches as space-time clusters of slips (drumflow.spatial.clusters) and the kernels' slip log."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from drumflow.spatial import SpatialModel, simulate_spatial
from drumflow.spatial import simulate as S
from drumflow.spatial.clusters import (
    CLUSTER_TABLE,
    avalanche_clusters,
    cluster_table,
    clusters_per_episode,
    find_clusters,
)

W, D0 = 3e-4, 1e-8


# ---------------------------------------------------------------- the definition
def _partition(labels) -> set:
    groups: dict[int, set] = {}
    for i, k in enumerate(labels):
        groups.setdefault(int(k), set()).add(i)
    return {frozenset(g) for g in groups.values()}


def test_neighbours_that_overlap_in_time_are_one_cluster():
    # 0: [0, 5] and 1: [4, 6] overlap; 0 again at [5.5, 7] overlaps 1 too: all three one cluster
    # 3: [1, 2] is simultaneous but two interfaces away: its own; 4: [2, 3] touches 3 only at t = 2: apart
    j = [0, 1, 0, 3, 4, 2]
    on = [0.0, 4.0, 5.5, 1.0, 2.0, 10.0]
    off = [5.0, 6.0, 7.0, 2.0, 3.0, 11.0]
    lab = find_clusters(j, on, off)
    assert _partition(lab) == {frozenset({0, 1, 2}), frozenset({3}), frozenset({4}), frozenset({5})}
    assert lab.tolist() == [0, 0, 0, 1, 2, 3]  # numbered by the first onset


def test_one_pass_union_find_equals_the_all_pairs_components():
    rng = np.random.default_rng(11)
    for _ in range(30):
        m = int(rng.integers(2, 9))
        j, on, off = [], [], []
        for k in range(m):  # each interface: slips that do not overlap one another
            t = rng.uniform(0, 3)
            for _ in range(int(rng.integers(0, 6))):
                d = rng.exponential(2.0)
                j.append(k)
                on.append(t)
                off.append(t + d)
                t += d + rng.exponential(2.0)
        n = len(j)
        if n == 0:
            continue
        ja, oa, fa = np.array(j), np.array(on), np.array(off)
        adj = (np.abs(ja[:, None] - ja[None, :]) == 1) & (oa[:, None] < fa[None, :]) & (oa[None, :] < fa[:, None])
        seen, ref = -np.ones(n, int), 0
        for s in range(n):  # breadth-first search over all pairs
            if seen[s] >= 0:
                continue
            stack, seen[s] = [s], ref
            while stack:
                a = stack.pop()
                for b in np.flatnonzero(adj[a]):
                    if seen[b] < 0:
                        seen[b] = ref
                        stack.append(b)
            ref += 1
        assert _partition(find_clusters(ja, oa, fa)) == _partition(seen)


def test_cluster_rows_and_episode_assignment_from_a_synthetic_log():
    slips = pd.DataFrame(
        {"j": [0, 1, 3, 1], "t_on": [0.0, 1.0, 0.5, 5.0], "t_off": [2.0, 3.0, 2.5, 6.0],
         "mass": [1.0, 2.0, 4.0, 8.0], "peak": [0.5, 0.3, 0.05, 0.2], "chain": [0, 0, 0, 0]}
    )  # fmt: skip
    episodes = pd.DataFrame({"t_B": [0.0], "duration": [3.0], "chain": [0]})
    c = pd.DataFrame(cluster_table(slips, episodes))
    assert list(c.columns) == list(CLUSTER_TABLE.names)
    assert c["size"].tolist() == [3.0, 4.0, 8.0]
    assert c["j_first"].tolist() == [0, 3, 1] and c["j_last"].tolist() == [1, 3, 1]
    assert c["duration"].tolist() == [3.0, 2.0, 1.0] and c["n_slips"].tolist() == [2, 1, 1]
    assert c["episode"].tolist() == [0, 0, -1]
    s = clusters_per_episode(c, episodes, 0.1)
    assert s == {"episodes": 1, "clusters": 1, "episodes_with_several": 0, "max_per_episode": 1,
                 "micro_clusters": 1, "outside": 1, "running": 0}  # fmt: skip
    # the third cluster (5 to 6, peak 0.2) is in the episode still running: complete if every slip still
    # open began after its stop at 6, still growing if one began before
    assert clusters_per_episode(c, episodes, 0.1, [6.5])["running"] == 1
    assert clusters_per_episode(c, episodes, 0.1, [5.5])["running"] == 0
    assert avalanche_clusters(c, 0.1, [None])["size"].tolist() == [3.0, 8.0]  # at rest at the end: all complete
    assert avalanche_clusters(c, 0.1)["size"].tolist() == [3.0]


# ---------------------------------------------------------------- the kernels' log
def _check_sizes_add_up(run, rel=1e-9):
    """Each episode's clusters carry its mass: exactly where the solver cuts its steps at the stops
    (dopri5), to the step's error where a stop inside a step leaves the rest of the step's flux to
    the total only (``rel``)."""
    tab, cl = run.avalanches, run.clusters
    assert len(tab) > 0
    inside = cl[cl["episode"] >= 0]
    for (chain, ep), g in inside.groupby(["chain", "episode"]):
        row = tab[tab["chain"] == chain].iloc[ep]
        assert g["size"].sum() == pytest.approx(row["size"], rel=rel, abs=1e-9)
        assert g["j_first"].min() == row["j_first"] and g["j_last"].max() == row["j_last"]
        assert g["t_B"].min() == pytest.approx(row["t_B"], abs=1e-12)
        assert (g["t_B"] + g["duration"]).max() == pytest.approx(row["t_B"] + row["duration"], abs=1e-9)
    # every episode row holds at least one cluster that reaches the avalanche threshold
    big = inside[inside["v_peak"] >= run.metadata["microslip_threshold"]]
    assert len(big.groupby(["chain", "episode"])) == len(tab)


@pytest.mark.parametrize("method, rel", [("rk4", 1e-6), ("heun", 1e-4), ("adaptive", 1e-4)])
def test_the_clusters_of_an_episode_carry_its_mass_noisy(method, rel):
    run = simulate_spatial(SpatialModel(cells=8), omega=W, noise=D0, avalanches=12, seed=3, method=method)
    _check_sizes_add_up(run, rel)


def test_the_clusters_of_an_episode_carry_its_mass_noise_free_and_separate_slips_are_found():
    sp = SpatialModel(cells=8)
    th = np.random.default_rng(3).uniform(sp.model.theta_r, sp.model.theta_m, sp.interfaces)
    run = simulate_spatial(sp, omega=W, avalanches=15, theta0=th)
    _check_sizes_add_up(run)
    # from this rough start several episodes hold two or more separate avalanche clusters
    assert run.metadata["clusters"]["episodes_with_several"] >= 2


def test_two_cells_have_one_cluster_per_episode_the_episode_itself():
    run = simulate_spatial(SpatialModel(cells=2), omega=W, noise=D0, avalanches=20, seed=1)
    cl = run.clusters[run.clusters["episode"] >= 0]
    tab = run.avalanches
    big = cl[cl["v_peak"] >= 0.1]
    assert len(big) == len(tab)
    np.testing.assert_allclose(big["t_B"], tab["t_B"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(big["duration"], tab["duration"], rtol=1e-12)
    np.testing.assert_allclose(big["size"], tab["size"], rtol=1e-9)
    np.testing.assert_allclose(big["v_peak"], tab["v_peak"], rtol=1e-12)


def test_chains_drop_the_slips_of_their_burn_in():
    run = simulate_spatial(SpatialModel(cells=6), omega=W, noise=D0, avalanches=12, seed=2, chains=3, threads=1)
    _check_sizes_add_up(run, 1e-6)
    for c in (1, 2):
        first = run.avalanches[run.avalanches["chain"] == c]["t_B"].min()
        assert run.slips[run.slips["chain"] == c]["t_on"].min() >= first


def test_a_full_slip_log_returns_to_python_and_the_run_is_unchanged(monkeypatch):
    kw = dict(omega=W, noise=D0, avalanches=10, seed=4)
    ref = simulate_spatial(SpatialModel(cells=8), **kw)
    monkeypatch.setattr(S, "SLIP_LOG_ROWS", 8)  # 4 N = 32 rows: many returns to Python
    small = simulate_spatial(SpatialModel(cells=8), **kw)
    pd.testing.assert_frame_equal(ref.avalanches, small.avalanches)
    pd.testing.assert_frame_equal(ref.slips, small.slips)
    pd.testing.assert_frame_equal(ref.clusters, small.clusters)
    assert len(ref.slips) > 32


def test_the_avalanche_clusters_are_those_in_an_episode_that_peak_at_the_threshold():
    run = simulate_spatial(SpatialModel(cells=12), omega=3e-4, noise=1e-8, avalanches=25, seed=3, chains=2)
    cl, av = run.clusters, run.avalanche_clusters
    want = cl[(cl["episode"] >= 0) & (cl["v_peak"] >= run.metadata["microslip_threshold"])]
    pd.testing.assert_frame_equal(av, want.reset_index(drop=True))
    assert len(av) == run.metadata["clusters"]["clusters"] >= len(run.avalanches)  # each episode holds >= 1
    assert set(zip(av["chain"], av["episode"], strict=True)) == {
        (c, i) for c in (0, 1) for i in range((run.avalanches["chain"] == c).sum())
    }


def test_the_command_writes_the_clusters_and_refuses_one_file_for_two_tables(tmp_path, capsys):
    from drumflow.cli import main
    from drumflow.io import read_table

    args = [
        "spatial",
        "simulate",
        "--cells",
        "8",
        "--omega",
        "3e-4",
        "--noise",
        "1e-8",
        "-n",
        "12",
        "--seed",
        "2",
        "-q",
    ]
    cl, ep = tmp_path / "cl.csv", tmp_path / "ep.parquet"
    assert main([*args, "--clusters-out", str(cl), "--out", str(ep)]) == 0
    table, meta = read_table(cl)
    assert list(table.columns) == [c.name for c in CLUSTER_TABLE.columns]
    assert len(table) == meta["clusters"]["clusters"] and meta["table_kind"] == "avalanche clusters"
    episodes, _ = read_table(ep)
    # the sizes of an episode's clusters add up to at most its size (micro-slip clusters carry the rest)
    per = table.groupby("episode")["size"].sum()
    assert np.all(per.to_numpy() <= episodes["size"].to_numpy()[per.index] * (1 + 1e-6))
    capsys.readouterr()
    assert main([*args, "--clusters-out", str(cl), "--out", str(cl), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert "--out and --clusters-out are the same file" in err and len(err.strip().splitlines()) == 1


def test_the_complete_clusters_of_the_running_episode_are_those_a_longer_run_has_too():
    # cut a run inside an episode: the clusters of that episode which ended before every open slip began
    # cannot grow, so the same run carried on has them unchanged (same seed, same steps up to the cut)
    sp = SpatialModel(cells=32)
    kw = dict(omega=3e-4, noise=1e-8, seed=4, stop_on_continuous=False)
    short = simulate_spatial(sp, t_end=9000.0, **kw)
    assert short.metadata["open_slip_onset"][0] is not None  # the cut falls inside an episode
    running = short.avalanche_clusters[short.avalanche_clusters["episode"] == -1]
    assert len(running) == short.metadata["clusters"]["running"] > 0
    long = simulate_spatial(sp, t_end=30000.0, **kw)
    cols = ["t_B", "duration", "j_B", "j_first", "j_last", "n_slipped", "n_slips", "size", "v_peak"]
    later = long.clusters.set_index("t_B")
    for _, row in running.iterrows():
        twin = later.loc[row["t_B"]]
        np.testing.assert_allclose(
            twin[cols[1:]].to_numpy(dtype=float), row[cols[1:]].to_numpy(dtype=float), rtol=1e-12
        )
    # and the clusters still growing at the cut are not among them
    end = running["t_B"] + running["duration"]
    assert (end < short.metadata["open_slip_onset"][0]).all()


def test_the_cluster_summary_is_that_of_the_avalanche_clusters():
    run = simulate_spatial(SpatialModel(cells=10), omega=3e-4, noise=1e-8, avalanches=20, seed=8)
    s, tab = run.cluster_summary(), run.avalanche_clusters
    assert s["clusters"] == len(tab) > 0
    short = (tab["j_first"] > 0) | (tab["j_last"] < 8)
    assert s["local"] == pytest.approx(short.mean(), abs=0)
    for name in ("duration", "size", "n_slipped", "v_peak"):
        x = tab[name].to_numpy(dtype=float)
        assert s[name]["mean"] == pytest.approx(x.mean(), rel=1e-12) and s[name]["n"] == x.size
        assert s[name]["std"] == pytest.approx(x.std(ddof=1), rel=1e-12)
