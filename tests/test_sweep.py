"""Parameter sweeps on Dask: grid syntax, seeds, merging, reproducibility, resuming, lost workers, CLI.

The Dask tests use real clusters on loopback: an embedded LocalCluster, a shared
two-process LocalCluster, one in which a worker process is killed, and a
separately started ``dask scheduler`` + ``dask worker`` pair. Grids are tiny
(2 x 2 points, tens of avalanches per chunk) to fit a small machine.
"""

from __future__ import annotations

import errno
import json
import logging
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from drumflow import DrumModel, ParameterError, simulate
from drumflow.avalanches import PHASES
from drumflow.sweep import (
    chunk_seed,
    get_measurement,
    load_sweep,
    make_config,
    parse_axis,
    read_dataset,
    run_sweep,
)
from drumflow.sweep.measurements import QUANTITIES, classify
from drumflow.sweep.store import Store, assemble

ROOT = Path(__file__).resolve().parents[1]

# ----------------------------------------------------------------------------- helpers


def direct(config):
    """The sweep computed serially in this process, without Dask: the reference for every engine test."""
    spec = config.spec
    opts = config.options_dict
    points = {}
    for idx in config.grid.indices():
        coords = config.grid.coords(idx)
        n = config.n_chunks(coords)
        chunks = [spec.run(coords, k, n, chunk_seed(config.seed, coords, k), config.chunk_size, opts) for k in range(n)]
        points[idx] = spec.merge(chunks, opts)
    return assemble(config, points)


def assert_same_numbers(a: xr.Dataset, b: xr.Dataset) -> None:
    """Identical data, coordinates and attributes (NaN == NaN)."""
    xr.testing.assert_identical(a, b)


def small_stats_config(seed: int = 7, **kw):
    """2 x 2: a noise-free and a noisy row, two drives; 25 avalanches per chunk, 2 chunks at the noisy points."""
    return make_config("stats", {"noise": "0,1e-8", "omega": "3e-4,4e-4"}, seed=seed, chunk_size=25, chunks=2, **kw)


def noisy_config(chunk_size: int = 60, seed: int = 3):
    """2 x 2 noisy points with 3 chunks each (12 tasks)."""
    return make_config(
        "stats", {"noise": "1e-9,1e-8", "omega": "3e-4,4e-4"}, seed=seed, chunk_size=chunk_size, chunks=3
    )


@pytest.fixture(scope="module")
def cluster2():
    """A two-process LocalCluster shared by the tests that do not kill its workers."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.ERROR
    )
    client = Client(cluster, set_as_default=False)
    yield client
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def stats_reference():
    cfg = small_stats_config()
    return cfg, direct(cfg)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ----------------------------------------------------------------------------- grid syntax


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("3e-4", (3e-4,)),
        ("3e-4:4e-4:3", (3e-4, 3.5e-4, 4e-4)),
        ("1e-9:1e-7:3:log", (1e-9, 1e-8, 1e-7)),
        ("0,1e-9,1e-8", (0.0, 1e-9, 1e-8)),
        ("1e-8, 0 ,1e-9", (0.0, 1e-9, 1e-8)),
        ("0,1e-9:1e-7:3:log", (0.0, 1e-9, 1e-8, 1e-7)),
        ("4e-4:3e-4:2", (3e-4, 4e-4)),
    ],
)
def test_parse_axis(text, expected):
    np.testing.assert_allclose(parse_axis("noise" if "e-9" in text else "omega", text), expected, rtol=1e-14)


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        ("omega", "", "empty"),
        ("omega", "3e-4,", "empty"),
        ("omega", "abc", "not a number"),
        ("omega", "3e-4:4e-4", "not a number or a range"),
        ("omega", "3e-4:4e-4:1", "count >= 2"),
        ("omega", "3e-4:3e-4:4", "must differ"),
        ("omega", "0:1e-4:3:log", "log spacing"),
        ("omega", "3e-4,3e-4", "appears twice"),
        ("omega", "0", "must be > 0"),
        ("noise", "-1e-9", "must be >= 0"),
        ("omega", "nan", "not a number"),
        ("omega", "1e-4:1e-3:1000001", "exceeds"),
        ("speed", "1", "unknown grid dimension"),
    ],
)
def test_parse_axis_rejects(name, text, match):
    with pytest.raises(ParameterError, match=match):
        parse_axis(name, text)


def test_grid_points_and_base():
    cfg = make_config("stats", {"omega": "3e-4:4e-4:3", "noise": "0,1e-9"}, base={"rho": 2e-3})
    g = cfg.grid
    assert g.dims == ("noise", "omega") and g.shape == (2, 3) and g.size == 6
    c = g.coords((1, 2))
    assert c["noise"] == 1e-9 and c["omega"] == 4e-4 and c["rho"] == 2e-3 and c["alpha"] == 1.0
    assert c["rate"] is None  # not used by stats: no part of the seed
    assert len(list(g.indices())) == 6


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"measurement": "nope", "axes": {"omega": "3e-4"}}, "unknown"),
        ({"measurement": "stats", "axes": {}}, "grid is empty"),
        ({"measurement": "stats", "axes": {"noise": "0,1e-9"}}, "needs --omega"),
        ({"measurement": "stats", "axes": {"omega": "3e-4", "rate": "1e-9"}}, "not used by the 'stats'"),
        ({"measurement": "ramp", "axes": {"omega": "3e-4"}}, "not used by the 'ramp'"),
        ({"measurement": "stats", "axes": {"omega": "3e-4"}, "options": {"observe": 1.0}}, "not used by the 'stats'"),
        ({"measurement": "stats", "axes": {"omega": "3e-4"}, "chunk_size": 0}, "chunk_size"),
        ({"measurement": "stats", "axes": {"omega": "3e-4"}, "chunks": 1.5}, "chunks"),
        ({"measurement": "stats", "axes": {"omega": "3e-4"}, "seed": -1}, "seed"),
        ({"measurement": "stats", "axes": {"omega": "3e-4", "beta": "4"}}, "c = alpha"),
        ({"measurement": "stats", "axes": {"omega": "3e-4"}, "options": {"hist_min": 10.0, "hist_max": 1.0}}, "range"),
    ],
)
def test_make_config_rejects(kw, match):
    kw = dict(kw)
    with pytest.raises(ParameterError, match=match):
        make_config(kw.pop("measurement"), kw.pop("axes"), **kw)


# ----------------------------------------------------------------------------- seeds


def test_chunk_seed_depends_on_values_not_grid_position():
    a = make_config("stats", {"omega": "3e-4,4e-4", "noise": "1e-9,1e-8"})
    b = make_config("stats", {"omega": "2e-4,3e-4,4e-4", "noise": "1e-8"})
    ca, cb = a.grid.coords((1, 0)), b.grid.coords((0, 1))  # both (noise 1e-8, omega 3e-4)
    assert ca == cb
    state = chunk_seed(5, ca, 2).generate_state(4)
    np.testing.assert_array_equal(state, chunk_seed(5, cb, 2).generate_state(4))
    others = [chunk_seed(5, ca, 3), chunk_seed(6, ca, 2), chunk_seed(5, a.grid.coords((0, 0)), 2)]
    for o in others:
        assert not np.array_equal(state, o.generate_state(4))


def test_same_point_in_different_grids_gives_same_numbers():
    spec = get_measurement("stats")
    a = make_config("stats", {"omega": "3e-4,4e-4", "noise": "1e-8"}, chunk_size=10)
    b = make_config("stats", {"omega": "4e-4", "noise": "0,1e-8"}, chunk_size=10)
    ca, cb = a.grid.coords((0, 1)), b.grid.coords((1, 0))
    ra = spec.run(ca, 0, 1, chunk_seed(0, ca, 0), 10, a.options_dict)
    rb = spec.run(cb, 0, 1, chunk_seed(0, cb, 0), 10, b.options_dict)
    assert ra == rb


# ----------------------------------------------------------------------------- measurements


@pytest.mark.parametrize("method", ["fast", "heun"])
def test_stats_merge_equals_statistics_of_the_concatenated_tables(method):
    """Chunked sums/Chan merge vs numpy on the concatenated avalanche tables of the same seeded runs."""
    from drumflow.fast import simulate_fast

    cfg = make_config(
        "stats", {"omega": "3.5e-4", "noise": "1e-8"}, seed=11, chunk_size=30, chunks=3, options={"method": method}
    )
    coords = cfg.grid.coords((0, 0))
    opts = cfg.options_dict
    spec = cfg.spec
    merged = spec.merge([spec.run(coords, k, 3, chunk_seed(11, coords, k), 30, opts) for k in range(3)], opts)
    if method == "fast":
        runs = [
            simulate_fast(
                DrumModel(), omega=3.5e-4, noise=1e-8, avalanches=30, seed=chunk_seed(11, coords, k), threads=1
            )
            for k in range(3)
        ]
    else:
        runs = [
            simulate(
                DrumModel(), omega=3.5e-4, noise=1e-8, avalanches=30, seed=chunk_seed(11, coords, k), method="heun"
            )
            for k in range(3)
        ]
    tab = np.concatenate([r.avalanches[list(QUANTITIES)].to_numpy() for r in runs])
    for j, q in enumerate(QUANTITIES):
        x = tab[:, j][np.isfinite(tab[:, j])]
        assert merged[f"{q}_n"] == x.size
        np.testing.assert_allclose(merged[f"{q}_mean"], x.mean(), rtol=1e-12)
        np.testing.assert_allclose(merged[f"{q}_std"], x.std(ddof=1), rtol=1e-9)
    edges = np.geomspace(opts["hist_min"], opts["hist_max"], opts["hist_bins"] + 1)
    for j, p in enumerate(PHASES):
        x = tab[:, QUANTITIES.index(p)]
        np.testing.assert_array_equal(merged["hist"][j], np.histogram(x[np.isfinite(x)], bins=edges)[0])
    assert merged["n_avalanches"] == 90 and merged["n_chunks"] == 3
    assert (
        merged["tau_A_n"] == 87
    )  # the first avalanche of each run (each fast run: of its chain 0) has no loading time
    assert merged["n_microslips"] == sum(r.n_microslips for r in runs)


def test_stats_noise_free_point_is_one_chunk_and_matches_the_measured_cycle():
    cfg = make_config("stats", {"omega": "3e-4"}, chunk_size=5, chunks=4)
    assert cfg.n_tasks() == 1  # periodic and deterministic: more chunks would repeat it
    ds = direct(cfg)
    # the reference numbers of the deterministic cycle at omega = 3e-4 (adaptive solver, 1e-8 agreement)
    np.testing.assert_allclose(ds.tau_A_mean.item(), 489.36, atol=0.01)
    np.testing.assert_allclose(ds.tau_D_mean.item(), 20.904, atol=0.001)
    assert ds.n_continuous.item() == 0


def test_regime_classification_matches_the_analyses():
    """Intermittent below the Hopf point, bistable between it and the end of stick-slip, continuous above.

    The window's ends come from the linear stability of the steady branch (Hopf point)
    and a bisection of runs from rest: they are computed independently of the sweep.
    """
    from drumflow.analysis.steady import find_cycle_end, hopf_point

    m = DrumModel()
    wh = hopf_point(m).omega_hopf
    we = find_cycle_end(m, tol=1e-11)
    assert 5e-8 < we - wh < 5e-7  # the narrow coexistence window
    omegas = [4.5e-4, wh - 0.3 * (we - wh), 0.5 * (wh + we), we + 0.3 * (we - wh), 4.8e-4]
    cfg = make_config("regime", {"omega": omegas})
    ds = direct(cfg)
    assert ds.regime.values.tolist() == [0, 0, 2, 1, 1]
    assert ds.steady_stable.values.tolist() == [0, 0, 1, 1, 1]
    assert np.isfinite(ds.tau_D_mean.values[:3]).all() and np.isnan(ds.tau_D_mean.values[3:]).all()


def test_classify_codes():
    assert classify(0.0, 0.0) == 0 and classify(1.0, 1.0) == 1 and classify(0.0, 1.0) == 2 and classify(1.0, 0.0) == 3
    assert classify(0.25, 0.75) == 2


def test_ramp_measurement_reads_omega_plus_minus():
    from drumflow.analysis.hysteresis import ramp_hysteresis

    cfg = make_config("ramp", {"rate": "1e-8"}, chunks=2)
    ds = direct(cfg)
    # the same two ramps called directly: offsets 0 and half an avalanche period
    r0 = ramp_hysteresis(DrumModel(), rate=1e-8, offset=0.0)
    assert ds.omega_plus_min.item() <= r0.omega_plus <= ds.omega_plus_max.item()
    assert ds.omega_minus_n.item() == 2 and ds.omega_minus_mean.item() < ds.omega_plus_mean.item()


# ----------------------------------------------------------------------------- engine


def test_embedded_cluster_one_worker_equals_serial_and_two_workers(tmp_path, stats_reference, cluster2):
    cfg, ref = stats_reference
    logs = []
    r1 = run_sweep(cfg, tmp_path / "one.nc", workers=1, log=logs.append)
    assert r1.workers == 1 and r1.n_computed == 4 and r1.n_tasks == 6  # noise 0: one chunk; noisy: two
    assert_same_numbers(read_dataset(tmp_path / "one.nc"), ref)
    r2 = run_sweep(cfg, tmp_path / "two.nc", client=cluster2)
    assert r2.workers == 2
    assert_same_numbers(read_dataset(tmp_path / "two.nc"), ref)
    ds, back = load_sweep(tmp_path / "two.nc")
    assert back.identity == cfg.identity
    attrs = json.loads(ds.attrs["config"])
    assert (
        attrs["seed"] == 7 and attrs["chunk_size"] == 25 and attrs["drumflow_version"] == ds.attrs["drumflow_version"]
    )
    assert ds.attrs["complete"] == 1 and int(ds.done.sum()) == 4


def test_rerun_reuses_and_different_configuration_is_refused(tmp_path, stats_reference, cluster2):
    cfg, ref = stats_reference
    out = tmp_path / "r.nc"
    run_sweep(cfg, out, client=cluster2)
    again = run_sweep(cfg, out, client=cluster2)
    assert again.n_computed == 0 and again.n_reused == 4 and again.n_tasks == 0
    other = small_stats_config(seed=8)
    with pytest.raises(ParameterError, match=r"different sweep configuration \(differs in: seed\).*--overwrite"):
        run_sweep(other, out, client=cluster2)
    assert_same_numbers(read_dataset(out), ref)  # untouched
    res = run_sweep(other, out, client=cluster2, overwrite=True)
    assert res.n_computed == 4 and json.loads(res.dataset.attrs["config"])["seed"] == 8


def test_interrupted_sweep_resumes_with_only_the_missing_points(tmp_path, stats_reference, cluster2):
    cfg, ref = stats_reference
    out = tmp_path / "i.nc"
    seen = []

    def stop_after_two(idx, client):
        seen.append(idx)
        if len(seen) == 2:
            raise KeyboardInterrupt

    logs = []
    with pytest.raises(KeyboardInterrupt):
        run_sweep(cfg, out, client=cluster2, on_point=stop_after_two, log=logs.append)
    assert any("interrupted: 2 of 4 points are saved" in s for s in logs)
    partial = read_dataset(out)
    assert partial.attrs["complete"] == 0 and int(partial.done.sum()) == 2
    later = []
    res = run_sweep(cfg, out, client=cluster2, on_point=lambda idx, c: later.append(idx))
    assert res.n_reused == 2 and res.n_computed == 2
    assert sorted(seen + later) == sorted(cfg.grid.indices())  # each point computed exactly once
    assert_same_numbers(read_dataset(out), ref)


def test_parts_folder_deleted_is_recovered_from_the_merged_file(tmp_path, stats_reference, cluster2):
    import shutil

    cfg, ref = stats_reference
    out = tmp_path / "m.nc"
    run_sweep(cfg, out, client=cluster2)
    shutil.rmtree(str(out) + ".parts")
    res = run_sweep(cfg, out, client=cluster2)
    assert res.n_reused == 4 and res.n_computed == 0
    assert_same_numbers(read_dataset(out), ref)


def test_full_disk_keeps_what_was_computed(tmp_path, stats_reference, cluster2, monkeypatch):
    cfg, ref = stats_reference
    out = tmp_path / "d.nc"
    from drumflow.sweep import store as store_mod

    real = store_mod._write_json
    writes = []

    def flaky(path, obj, what):
        if path.name.startswith("p"):
            writes.append(path.name)
            if len(writes) == 3:
                raise store_mod._oserror(what, path, OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))
        real(path, obj, what)

    monkeypatch.setattr(store_mod, "_write_json", flaky)
    with pytest.raises(ParameterError, match="no space left on device") as exc:
        run_sweep(cfg, out, client=cluster2)
    assert "\n" not in str(exc.value)
    assert len(list(Path(str(out) + ".parts").glob("p*.json"))) == 2
    assert not list(Path(str(out) + ".parts").glob(".*.tmp"))
    monkeypatch.setattr(store_mod, "_write_json", real)
    res = run_sweep(cfg, out, client=cluster2)
    assert res.n_reused == 2 and res.n_computed == 2
    assert_same_numbers(read_dataset(out), ref)


def test_workers_load_the_compiled_kernels_from_the_shared_cache(cluster2):
    """No worker compiles: each finds the kernels compiled by the first process in numba's on-disk cache."""

    def probe():
        from drumflow import _kernels as K
        from drumflow import simulate as sim

        sim(omega=3e-4, avalanches=1)
        sim(omega=3e-4, avalanches=1, noise=1e-9, seed=0, method="heun")
        sim(omega=3e-4, avalanches=1, noise=1e-9, seed=0)  # the fast path
        from drumflow import _fastkernel as FK

        kernels = (K.run_det, K.run_sde, FK.run_fast)
        return [(sum(f.stats.cache_hits.values()), sum(f.stats.cache_misses.values())) for f in kernels]

    from drumflow.sweep.engine import _warm_kernels

    _warm_kernels()
    for stats in cluster2.run(probe).values():
        for hits, misses in stats:
            assert misses == 0 and hits >= 1


def test_a_killed_worker_is_survived_with_no_point_lost_or_duplicated(tmp_path):
    from distributed import Client, LocalCluster

    cfg = noisy_config(chunk_size=60)
    ref = direct(cfg)
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL
    )
    client = Client(cluster, set_as_default=False)
    killed = {}
    points = []

    def kill_one(idx, cl):
        points.append(idx)
        if killed:
            return
        busy = {w: ts for w, ts in cl.processing().items() if ts}
        assert busy, "no worker was running a task"
        victim = sorted(busy)[0]
        pid = cl.run(os.getpid, workers=[victim])[victim]
        killed.update(worker=victim, pid=pid, tasks=list(busy[victim]))
        os.kill(pid, signal.SIGKILL)

    try:
        before = set(client.run(os.getpid).values())
        res = run_sweep(cfg, tmp_path / "k.nc", client=client, on_point=kill_one)
        client.wait_for_workers(2, timeout=60)
        after = set(client.run(os.getpid).values())
    finally:
        client.close()
        cluster.close()
    assert killed["pid"] in before and killed["pid"] not in after  # it really died (and was replaced)
    assert killed["tasks"]  # while it was running a chunk, which had to be rerun elsewhere
    assert sorted(points) == sorted(cfg.grid.indices())  # every point saved once
    assert res.n_computed == 4 and len(list(Path(str(res.path) + ".parts").glob("p*.json"))) == 4
    assert_same_numbers(read_dataset(res.path), ref)


@pytest.fixture
def external_cluster():
    """``dask scheduler`` and one ``dask worker`` started as separate processes on loopback."""
    port = _free_port()
    env = dict(os.environ)
    py = sys.executable
    sched = subprocess.Popen(
        [py, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    address = f"tcp://127.0.0.1:{port}"
    worker = subprocess.Popen(
        [py, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,  # its own process group: the nanny's worker process goes with it
    )
    try:
        from distributed import Client

        with Client(address, timeout=60, set_as_default=False) as c:
            c.wait_for_workers(1, timeout=60)
        yield address
    finally:
        for p in (worker, sched):
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)


def test_external_scheduler_and_worker(tmp_path, external_cluster, stats_reference):
    cfg, ref = stats_reference
    res = run_sweep(cfg, tmp_path / "x.nc", scheduler=external_cluster)
    assert res.workers == 1 and res.n_computed == 4
    assert_same_numbers(read_dataset(tmp_path / "x.nc"), ref)


def test_unreachable_scheduler_fails_fast_with_one_line(tmp_path, stats_reference):
    cfg, _ = stats_reference
    port = _free_port()  # nothing listens there
    t0 = time.perf_counter()
    with pytest.raises(
        ParameterError, match=rf"cannot reach the Dask scheduler at 'tcp://127.0.0.1:{port}' within 2 s"
    ):
        run_sweep(cfg, tmp_path / "u.nc", scheduler=f"tcp://127.0.0.1:{port}", connect_timeout=2)
    assert time.perf_counter() - t0 < 30
    assert list(tmp_path.iterdir()) == []  # nothing was computed: nothing is left behind
    Store.open(small_stats_config(seed=99), tmp_path / "u.nc")  # nothing to protect


# ----------------------------------------------------------------------------- command line


@pytest.fixture(scope="module")
def main():
    """``drumflow.cli.main`` with the sweep group attached (as the package's CLI does once integrated)."""
    from drumflow.cli import cli
    from drumflow.cli import main as entry
    from drumflow.cli.sweep import sweep

    if "sweep" not in cli.commands:
        cli.add_command(sweep)
    return entry


@pytest.mark.parametrize(
    "args",
    [
        ["--omega", "3e-4:4e-4:1"],
        ["--omega", "abc"],
        ["--omega", ""],
        ["--omega", "3e-4", "--noise", "-1"],
        ["--omega", "3e-4", "--rate", "1e-9"],
        ["-m", "ramp", "--noise", "0"],
        ["--omega", "3e-4", "--observe", "10"],
        ["--omega", "3e-4", "--hist-range", "1:2:3"],
        ["--omega", "3e-4", "--workers", "0"],
        ["--omega", "3e-4", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
        ["--noise", "0,1e-9"],
        ["--omega", "3e-4", "--dt", "0.01"],
        ["--omega", "3e-4", "--seed", "-1"],
        ["--omega", "3e-4", "--chunk-size", "0"],
        ["--omega", "3e-4", "--hist-range", "0:1"],
        ["--omega", "3e-4", "--omega-window", "1"],
        ["--omega", "3e-4", "--connect-timeout", "nan"],
        ["-m", "ramp", "--rate", "1e-9", "--omega-low", "0"],
        ["-m", "regime", "--omega", "3e-4", "--observe", "0"],
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(main, tmp_path, capsys, args):
    (tmp_path / "b.nc").write_bytes(b"an earlier file")
    rc = main(["sweep", *args, "-q", "-o", str(tmp_path / "b.nc")])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert err.startswith("drumflow: error:") and "\n" not in err and "Traceback" not in err
    assert [p.name for p in tmp_path.iterdir()] == ["b.nc"] and (tmp_path / "b.nc").read_bytes() == b"an earlier file"


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--omega", "3e-4", "--dt", "0.01"], ["--dt = 0.01 is not used by --method 'fast'"]),
        (["--omega", "3e-4", "--chunk-size", "0"], ["--chunk-size = 0"]),
        (["--omega", "3e-4", "--hist-range", "0:1"], ["--hist-range LO = 0"]),
        (["--omega", "3e-4", "--omega-window", "1"], ["--omega-window 1"]),
        (["--omega", "3e-4", "--workers", "0"], ["--workers/-w 0"]),
        (["--omega", "3e-4", "--method", "euler"], ["--method = 'euler'"]),
        (
            ["-m", "ramp", "--rate", "1e-9", "--omega-low", "5e-4", "--omega-high", "4e-4"],
            ["--omega-high", "--omega-low"],
        ),
        (["-m", "ramp", "--rate", "1e-9", "--omega-low", "0"], ["--omega-low = 0 must be > 0"]),
    ],
)
def test_cli_errors_name_the_options(main, tmp_path, capsys, args, words):
    rc = main(["sweep", *args, "-q", "-o", str(tmp_path / "b.nc")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and all(w in err for w in words), err


@pytest.mark.parametrize(
    ("out", "match"),
    [("missing/dir/r.nc", "does not exist"), ("r.csv", "must end in .nc"), ("file/r.nc", "does not exist")],
)
def test_cli_unusable_output_path(main, tmp_path, capsys, out, match):
    (tmp_path / "file").write_text("x")
    rc = main(["sweep", "--omega", "3e-4", "-q", "-o", str(tmp_path / out)])
    err = capsys.readouterr().err
    assert rc == 2 and match in err and err.count("\n") == 1


def test_cli_unreachable_scheduler(main, tmp_path, capsys):
    port = _free_port()
    rc = main(["sweep", "--omega", "3e-4", "-q", "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "1",
               "-o", str(tmp_path / "s.nc")])  # fmt: skip
    lines = capsys.readouterr().err.splitlines()
    assert rc == 2 and len(lines) == 1, lines
    assert lines[0].startswith("drumflow: error: cannot reach the Dask scheduler")
    assert list(tmp_path.iterdir()) == []  # no .parts folder, no results file


def test_cli_runs_a_2d_grid_resumes_refuses_and_plots(main, tmp_path, capsys):
    out = tmp_path / "cli.nc"
    args = ["sweep", "-m", "stats", "--omega", "3e-4,4e-4", "--noise", "0,1e-8", "--seed", "7", "--chunk-size", "25",
            "--chunks", "2", "--workers", "2", "-q", "-o", str(out)]  # fmt: skip
    assert main(args) == 0
    text = capsys.readouterr()
    assert "stats over noise (2) x omega (2) = 4 points, 6 tasks; 0 saved, 4 to compute" in text.err
    assert "4 computed, 0 reused" in text.out
    assert_same_numbers(read_dataset(out), direct(small_stats_config()))
    assert main([*args[:-2], "--json", "-o", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_computed"] == 0 and summary["n_reused"] == 4 and summary["shape"] == [2, 2]
    rc = main([a if a != "7" else "8" for a in args])
    err = capsys.readouterr().err
    assert rc == 2 and "differs in: seed" in err and "--overwrite" in err
    assert main(["sweep", "plot", str(out), "-o", str(tmp_path / "cli.png")]) == 0
    assert (tmp_path / "cli.png").stat().st_size > 10_000
    assert main(["sweep", "plot", str(tmp_path / "nope.nc")]) == 2


def test_cli_ctrl_c_then_killed_process_then_resume(main, tmp_path, capsys):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it), then SIGKILL of the whole
    command (client and its embedded cluster); each time the same command computes only what is missing."""
    out = tmp_path / "kill.nc"
    args = ["sweep", "--omega", "3e-4,3.5e-4,4e-4", "--noise", "1e-9,1e-8", "--chunk-size", "100", "--chunks", "2",
            "--seed", "3", "--workers", "1", "-q", "-o", str(out)]  # fmt: skip
    code = (
        "import sys; from drumflow.cli import cli, main; from drumflow.cli.sweep import sweep; "
        "cli.add_command(sweep); sys.exit(main(sys.argv[1:]))"
    )
    parts = Path(str(out) + ".parts")

    def n_saved() -> int:
        return len(list(parts.glob("p*.json")))

    def run_until_one_more_point(sig: int) -> tuple[int, str, int]:
        before = n_saved()
        proc = subprocess.Popen(
            [sys.executable, "-c", code, *args], start_new_session=True, stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )  # fmt: skip
        try:
            deadline = time.monotonic() + 300  # a first compile on a loaded machine can take minutes
            while time.monotonic() < deadline and n_saved() == before and proc.poll() is None:
                time.sleep(0.02)
            os.killpg(proc.pid, sig)
            _, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        return proc.returncode, err.decode(), n_saved()

    rc, err, saved = run_until_one_more_point(signal.SIGINT)
    assert rc == 130 and "Traceback" not in err, err[-2000:]
    said = [line for line in err.splitlines() if "interrupted" in line]
    assert said == [line for line in said if line.startswith(f"drumflow: interrupted: {saved} of 6 points are saved")]
    assert len(said) == 1 and "run the same command again" in said[0], err[-2000:]
    assert all(line.startswith(("sweep: ", "Dask dashboard", "drumflow: interrupted")) for line in err.splitlines()), (
        err
    )
    assert 1 <= saved < 6
    rc, err, saved2 = run_until_one_more_point(signal.SIGKILL)
    assert rc == -signal.SIGKILL and saved < saved2 < 6, err[-2000:]
    assert main(args) == 0
    assert f"{6 - saved2} computed, {saved2} reused" in capsys.readouterr().out
    cfg = make_config("stats", {"omega": "3e-4,3.5e-4,4e-4", "noise": "1e-9,1e-8"}, seed=3, chunk_size=100, chunks=2)
    assert_same_numbers(read_dataset(out), direct(cfg))


def test_cli_help(main, capsys):
    assert main(["sweep"]) == 0
    assert "--omega" in capsys.readouterr().out
    assert main(["sweep", "--omega", "3e-4", "plot", "x.nc"]) == 2


# ----------------------------------------------------------------------------- figures


@pytest.fixture(scope="module")
def regime_dataset():
    """A regime grid with points in the coexistence window (computed serially: no cluster needed)."""
    from drumflow.sweep import window_omegas

    extra, notes = window_omegas(4)
    cfg = make_config(
        "regime", {"omega": sorted({4.5e-4, 4.7e-4, 4.8e-4, *extra}), "noise": "0,1e-9"}, notes=notes, chunk_size=3
    )
    return direct(cfg)


def test_phase_diagram_figure(regime_dataset):
    from drumflow.plotting.sweep import plot_phase_diagram

    ds = regime_dataset
    # D0 = 0: intermittent, bistable inside the window, continuous above it
    row = ds.regime.sel(noise=0.0).values.tolist()
    assert row[0] == 0 and 2 in row and row[-1] == 1
    fig = plot_phase_diagram(ds)
    axs = fig.axes
    assert len(axs) == 3
    assert "omega" in axs[0].get_xlabel() and "tau_D" in axs[2].get_ylabel()
    labels = [t.get_text() for t in axs[0].get_legend().get_texts()]
    assert {"intermittent", "continuous", "bistable"} <= set(labels)
    os.makedirs("/tmp/sweep", exist_ok=True)
    fig.savefig("/tmp/sweep/test_phase_diagram.png", dpi=90)


def test_hysteresis_figure():
    from drumflow.plotting.sweep import plot_hysteresis

    cfg = make_config("ramp", {"rate": "3e-9,1e-8", "noise": "0,1e-9"}, chunks=2)
    ds = direct(cfg)
    assert np.isfinite(ds.omega_plus_mean.values).all()
    fig = plot_hysteresis(ds)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log" and "rate" in ax.get_xlabel()
    os.makedirs("/tmp/sweep", exist_ok=True)
    fig.savefig("/tmp/sweep/test_hysteresis.png", dpi=90)


def test_figures_refuse_the_wrong_results(regime_dataset):
    from drumflow.plotting.sweep import plot_hysteresis, plot_sweep

    with pytest.raises(ParameterError, match="needs a 'ramp' sweep"):
        plot_hysteresis(regime_dataset)
    with pytest.raises(ParameterError, match="not a drumflow sweep"):
        plot_sweep(xr.Dataset())


def test_store_refuses_a_foreign_netcdf(tmp_path):
    out = tmp_path / "foreign.nc"
    xr.Dataset({"x": ("i", np.arange(3.0))}).to_netcdf(out, engine="scipy")
    cfg = make_config("stats", {"omega": "3e-4"})
    with pytest.raises(ParameterError, match="different sweep configuration"):
        Store.open(cfg, out)
    assert math.isfinite(float(read_dataset(out).x.sum()))


# ----------------------------------------------------------------------------- plot, progress bar


@pytest.fixture(scope="module")
def small_results(tmp_path_factory):
    from drumflow.sweep.store import netcdf_engine

    cfg = make_config("stats", {"omega": "3e-4,4e-4"}, chunk_size=4)
    path = tmp_path_factory.mktemp("plot") / "s.nc"
    direct(cfg).to_netcdf(path, engine=netcdf_engine())
    return path


def test_plot_refuses_to_overwrite_a_figure_unless_asked(main, small_results, tmp_path, capsys):
    fig = tmp_path / "s.png"
    fig.write_bytes(b"an earlier figure")
    os.chmod(fig, 0o640)
    rc = main(["sweep", "plot", str(small_results), "-o", str(fig)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and "exists" in lines[0] and "--overwrite" in lines[0]
    assert fig.read_bytes() == b"an earlier figure" and [p.name for p in tmp_path.iterdir()] == ["s.png"]
    rc = main(["sweep", "plot", str(small_results), "-o", str(fig), "--overwrite", "--json"])
    out = capsys.readouterr().out
    d = json.loads(out)
    assert rc == 0 and d["figure"] == str(fig) and d["measurement"] == "stats" and d["n_points"] == 2
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and stat_mode(fig) == 0o640  # replaced, mode kept
    assert [p.name for p in tmp_path.iterdir()] == ["s.png"]  # no temporary left


def test_plot_json_and_new_figure_mode(main, small_results, tmp_path, capsys):
    old = os.umask(0o022)
    try:
        rc = main(["sweep", "plot", str(small_results), "-o", str(tmp_path / "n.svg"), "--json"])
    finally:
        os.umask(old)
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["shape"] == [2] and stat_mode(tmp_path / "n.svg") == 0o644


def stat_mode(path) -> int:
    import stat

    return stat.S_IMODE(os.stat(path).st_mode)


def test_progress_bar_only_on_a_terminal(tmp_path, cluster2, capsys, monkeypatch):
    from drumflow.sweep import engine

    cfg = make_config("stats", {"omega": "3e-4,4e-4"}, chunk_size=3)
    run_sweep(cfg, tmp_path / "a.nc", client=cluster2, progress=True)
    assert capsys.readouterr().err == ""  # stderr is not a terminal here: no bar
    monkeypatch.setattr(engine, "_isatty", lambda stream: True)
    run_sweep(
        make_config("stats", {"omega": "3e-4,4e-4"}, chunk_size=4), tmp_path / "b.nc", client=cluster2, progress=True
    )
    assert "2/2" in capsys.readouterr().err


def test_result_files_honour_the_umask(tmp_path, cluster2):
    old = os.umask(0o027)
    try:
        run_sweep(make_config("stats", {"omega": "3e-4"}, chunk_size=3), tmp_path / "m.nc", client=cluster2)
    finally:
        os.umask(old)
    files = [tmp_path / "m.nc", *(tmp_path / "m.nc.parts").iterdir()]
    assert len(files) == 3 and all(stat_mode(f) == 0o640 for f in files)
