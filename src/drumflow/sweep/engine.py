"""Running a sweep on Dask (``dask.distributed``): tasks, retries, resuming.

One task is one *chunk*: a fixed batch of work at one grid point (for ``stats``,
``chunk_size`` avalanches of one run; for ``regime`` one pair of runs; for
``ramp`` one ramp). Not one step or one avalanche: a noisy avalanche of the fast
path costs about 20 us on one thread and a Dask task about 1 ms of scheduling, so
the default ``stats`` chunk of 10^4 avalanches (about 0.2 s) keeps the overhead under
1 %, while a lost worker costs at most one chunk per thread and a point of 10^6
avalanches still spreads over 100 tasks.

The client keeps the chunk results of unfinished points in memory, merges a
point's chunks in chunk order as soon as all of them are in, and writes the
point to its own file at once (:class:`drumflow.sweep.store.Store`). A worker
that dies is replaced by its nanny and the scheduler reruns its tasks; a chunk's
seed depends only on the sweep's seed, the point's coordinates and the chunk
index, so a rerun gives the same numbers and the result does not depend on
which worker ran what, how many there were, or the order of completion.
A sweep stopped in any way restarts with the same command and computes only the
points that have no file yet.
"""

from __future__ import annotations

import importlib.util
import logging
import math
import os
import sys
import time
import uuid
from collections import deque
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..model import ParameterError, check_finite
from .config import SweepConfig
from .grid import chunk_seed, point_key
from .measurements import get_measurement
from .store import Store, assemble

__all__ = ["SweepResult", "SweepInterrupted", "run_sweep", "default_workers"]


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`run_sweep`: the points finished so far are saved.

    ``str(exc)`` is the one-line report (points saved, how to resume); ``saved`` and
    ``total`` count grid points.
    """

    def __init__(self, message: str, saved: int, total: int) -> None:
        super().__init__(message)
        self.saved = saved
        self.total = total

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True, eq=False)
class SweepResult:
    """What :func:`run_sweep` did.

    Parameters
    ----------
    dataset : xarray.Dataset
        The results (as written to ``path``).
    path : pathlib.Path
        The merged netCDF file.
    config : SweepConfig
        The configuration that was run.
    n_points : int
        Grid points.
    n_computed : int
        Points computed by this call.
    n_reused : int
        Points found already saved (a resumed sweep).
    n_tasks : int
        Chunks (Dask tasks) run by this call.
    wall_time : float
        Seconds.
    workers : int
        Dask workers seen at the start (0 when nothing had to be computed).
    dashboard : str or None
        The Dask dashboard's address, when there is one.

    Examples
    --------
    >>> from drumflow.sweep import make_config, run_sweep
    >>> cfg = make_config("stats", {"omega": "3e-4:4e-4:3"}, chunk_size=100)
    >>> res = run_sweep(cfg, "stats.nc", workers=2)  # doctest: +SKIP
    >>> res.n_points, res.path.name  # doctest: +SKIP
    (3, 'stats.nc')

    (Skipped: starts a Dask cluster and writes files.)
    """

    dataset: Any
    path: Path
    config: SweepConfig
    n_points: int
    n_computed: int
    n_reused: int
    n_tasks: int
    wall_time: float
    workers: int
    dashboard: str | None

    def to_dict(self) -> dict:
        """JSON-ready summary (the ``drumflow sweep --json`` contract).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> res.to_dict()["n_points"]  # doctest: +SKIP
        3

        (Skipped: ``res`` comes from :func:`run_sweep`, which starts a Dask cluster.)
        """
        return {
            "path": str(self.path),
            "measurement": self.config.measurement,
            "dims": list(self.config.grid.dims),
            "shape": list(self.config.grid.shape),
            "n_points": self.n_points,
            "n_computed": self.n_computed,
            "n_reused": self.n_reused,
            "n_tasks": self.n_tasks,
            "wall_time_s": self.wall_time,
            "workers": self.workers,
            "dashboard": self.dashboard,
            "config": self.config.to_dict(),
        }


def default_workers() -> int:
    """Worker processes of the embedded cluster: the CPU cores this process may use.

    Returns
    -------
    int
        The number of usable CPU cores, ``>= 1``.

    Examples
    --------
    >>> default_workers() >= 1
    True
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _chunk_task(
    measurement: str,
    coords: Mapping[str, float | None],
    chunk: int,
    n_chunks: int,
    seed: int,
    chunk_size: int,
    options: Mapping[str, Any],
) -> dict:
    """One Dask task: chunk ``chunk`` of a point. Runs on a worker."""
    spec = get_measurement(measurement)
    return spec.run(coords, chunk, n_chunks, chunk_seed(seed, coords, chunk), chunk_size, options)


def _warm_kernels() -> None:
    """Compile (or load) the numba kernels once here, before any worker starts.

    The kernels are cached on disk (``cache=True``): workers on this machine then
    load them instead of each compiling its own copy at the same time. For remote
    workers, point ``NUMBA_CACHE_DIR`` at a shared folder (see the README).
    """
    from ..simulation import simulate

    simulate(omega=3e-4, avalanches=1)
    simulate(omega=3e-4, avalanches=1, noise=1e-9, seed=0, method="heun")
    simulate(omega=3e-4, avalanches=1, noise=1e-9, seed=0, threads=1)  # the fast path


@contextmanager
def _connect(scheduler: str | None, workers: int | None, timeout: float):
    """A Dask client: to ``scheduler`` if given, else to an embedded LocalCluster of ``workers`` processes."""
    from distributed import Client, LocalCluster

    cluster = None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=timeout, set_as_default=False)
        except Exception as exc:  # OSError, TimeoutError, ValueError for a malformed address
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ParameterError(
                f"cannot reach the Dask scheduler at {scheduler!r} within {timeout:g} s: {msg}"
            ) from None
    else:
        n = default_workers() if workers is None else workers
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,  # the kernels are serial; one process per core avoids the GIL
            processes=True,
            dashboard_address=":0",  # any free port: several sweeps may run on one machine
            # a failed task is reported once, as one line, by the client (_task_failure): the
            # workers' own log of it (a traceback) would only repeat it
            silence_logs=logging.CRITICAL,
            preload=["drumflow.sweep._worker"],  # workers leave Ctrl-C to the client
        )
        client = Client(cluster, set_as_default=False)
    try:
        yield client, cluster
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _dashboard(client, cluster) -> str | None:
    try:
        services = client.scheduler_info().get("services", {})
    except Exception:  # pragma: no cover - the scheduler went away
        return None
    if "dashboard" not in services:
        return None
    if cluster is not None and importlib.util.find_spec("bokeh") is None:
        return None
    return client.dashboard_link


def run_sweep(
    config: SweepConfig,
    out: str | os.PathLike,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    client=None,
    overwrite: bool = False,
    progress: bool = False,
    connect_timeout: float = 10.0,
    log: Callable[[str], None] | None = None,
    on_point: Callable[[tuple[int, ...], Any], None] | None = None,
) -> SweepResult:
    """Run (or resume) a sweep and write its results to ``out`` (netCDF).

    Parameters
    ----------
    config : SweepConfig
        From :func:`drumflow.sweep.make_config`.
    out : path
        The merged results, ``*.nc``; points are saved as they finish in ``<out>.parts/``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``); default: an
        embedded ``LocalCluster``.
    workers : int, optional
        Worker processes of the embedded cluster (default: the usable CPU cores).
    client : distributed.Client, optional
        Use this client instead (it is left open).
    overwrite : bool
        Replace results of a different configuration found at ``out``.
    progress : bool
        A progress bar over grid points (stderr, and only when it is a terminal).
    connect_timeout : float
        Seconds to wait for ``scheduler``.
    log : callable, optional
        Receives one-line messages (the dashboard's address, an interruption).
    on_point : callable, optional
        Called as ``on_point(index, client)`` after each point is saved.

    Returns
    -------
    SweepResult
        The results and what was computed or reused.

    Raises
    ------
    ParameterError
        Bad output path, a different configuration at ``out`` (without
        ``overwrite``), an unreachable scheduler (nothing is left at ``out``), a
        failed write (points saved before it are kept) or a task that failed.
    SweepInterrupted
        Ctrl-C (a :class:`KeyboardInterrupt`): the finished points are saved and
        the merged file is written; the same call resumes.

    Examples
    --------
    >>> from drumflow.sweep import make_config
    >>> cfg = make_config("stats", {"omega": "3e-4:4e-4:3", "noise": "1e-9"}, chunk_size=100)
    >>> res = run_sweep(cfg, "stats.nc", workers=2)  # doctest: +SKIP
    >>> res.dataset["tau_D_mean"].shape  # doctest: +SKIP
    (3,)

    (Skipped: starts a Dask cluster and writes ``stats.nc`` and its parts.)
    """
    t_start = time.perf_counter()
    log = log or (lambda s: None)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ParameterError(f"workers = {workers!r} must be an integer >= 1")
    if scheduler is not None and (workers is not None or client is not None):
        raise ParameterError("give only one of --scheduler and --workers (the scheduler's cluster has its workers)")
    connect_timeout = check_finite("connect_timeout", connect_timeout, positive=True)
    store = Store.open(config, out, overwrite=overwrite)
    done = store.done()
    n_reused = len(done)
    todo = [idx for idx in config.grid.indices() if idx not in done]
    g = config.grid
    shape = " x ".join(f"{d} ({n})" for d, n in zip(g.dims, g.shape, strict=True))
    plan = (
        f"sweep: {config.measurement} over {shape} = {g.size} points, {config.n_tasks()} tasks; "
        f"{n_reused} saved, {len(todo)} to compute"
    )
    if not todo:
        log(plan)
    n_tasks = 0
    n_workers = 0
    dash = None
    if todo:
        ctx = _connect(scheduler, workers, connect_timeout) if client is None else _given(client)
        try:
            _warm_kernels()
            with ctx as (cl, cluster):
                log(plan)  # once connected: an unreachable scheduler is one line, the error
                n_workers = len(cl.scheduler_info().get("workers", {}))
                dash = _dashboard(cl, cluster)
                if dash:
                    log(f"Dask dashboard: {dash}")
                if n_workers == 0:
                    log("the Dask cluster has no workers yet: tasks wait for them")
                n_tasks = _compute(cl, config, store, todo, done, progress, on_point)
        except KeyboardInterrupt:
            saved = store.done()
            if store.discard_if_empty():
                msg = (
                    f"interrupted: 0 of {config.grid.size} points are saved (none had finished, nothing was "
                    "written); run the same command again to start"
                )
            else:
                msg = (
                    f"interrupted: {len(saved)} of {config.grid.size} points are saved in {str(store.parts)!r}; "
                    "run the same command again to compute the rest"
                )
                try:
                    store.write_dataset(assemble(config, saved))
                except ParameterError:
                    pass
            log(msg)
            raise SweepInterrupted(msg, len(saved), config.grid.size) from None
        except BaseException:
            store.discard_if_empty()  # e.g. an unreachable scheduler: leave nothing behind
            raise
        done = store.done()
    ds = assemble(config, done)
    store.write_dataset(ds)
    return SweepResult(
        dataset=ds,
        path=store.out,
        config=config,
        n_points=config.grid.size,
        n_computed=len(todo),
        n_reused=n_reused,
        n_tasks=n_tasks,
        wall_time=time.perf_counter() - t_start,
        workers=n_workers,
        dashboard=dash,
    )


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or replaced stream
        return False


@contextmanager
def _given(client):
    yield client, None


def _compute(client, config: SweepConfig, store: Store, todo, done, progress: bool, on_point) -> int:
    """Submit the chunks of the points in ``todo`` (a bounded window), save each point when complete."""
    from distributed import as_completed
    from tqdm.auto import tqdm

    grid = config.grid
    spec = config.spec
    opts = config.options_dict
    pending: deque[tuple[tuple[int, ...], int, int]] = deque()
    need: dict[tuple[int, ...], int] = {}
    for idx in todo:
        n = config.n_chunks(grid.coords(idx))
        need[idx] = n
        pending.extend((idx, k, n) for k in range(n))
    n_tasks = len(pending)
    results: dict[tuple[int, ...], dict[int, dict]] = {idx: {} for idx in todo}
    in_flight: dict[str, tuple[tuple[int, ...], int]] = {}
    futures: dict[str, Any] = {}
    # a key of its own for every run: a rerun on the same client right after a failed one must not
    # meet the cancelled futures of that run under the same keys (Dask reports them as cancelled)
    tag = f"{config.identity[:12]}-{uuid.uuid4().hex[:8]}"
    ac = as_completed(loop=client.loop)
    threads = [0, -math.inf]  # [count, time of the last look]

    def window() -> int:
        now = time.monotonic()
        if now - threads[1] > 1.0:
            threads[0] = sum(client.nthreads().values())
            threads[1] = now
        # enough queued work to keep every thread busy, little to cancel on an interrupt
        return max(8, 2 * threads[0])

    def submit_more() -> None:
        while pending and len(in_flight) < window():
            idx, k, n = pending.popleft()
            key = f"drumflow-sweep-{tag}-{point_key(idx)}-c{k}"
            fut = client.submit(
                _chunk_task, config.measurement, grid.coords(idx), k, n, config.seed, config.chunk_size, opts,
                key=key, pure=False,
            )  # fmt: skip
            in_flight[key] = (idx, k)
            futures[key] = fut
            ac.add(fut)

    bar = tqdm(
        total=grid.size,
        initial=len(done),
        unit="point",
        disable=not (progress and _isatty(sys.stderr)),  # a bar only on a terminal, not in a log file
        dynamic_ncols=True,
        file=sys.stderr,
    )
    try:
        submit_more()
        for fut in ac:
            idx, k = in_flight.pop(fut.key)
            futures.pop(fut.key, None)
            try:
                res = fut.result()
            except ParameterError:
                raise
            except Exception as exc:
                raise ParameterError(_task_failure(exc, grid.coords(idx), k, store)) from None
            finally:
                fut.release()
            results[idx][k] = res
            if len(results[idx]) == need[idx]:
                chunks = [results[idx][j] for j in range(need[idx])]
                store.write_point(idx, spec.merge(chunks, opts))
                del results[idx]
                bar.update(1)
                if on_point is not None:
                    on_point(idx, client)
            submit_more()
    finally:
        bar.close()
        if futures:
            client.cancel(list(futures.values()))
    return n_tasks


def _task_failure(exc: Exception, coords: Mapping, chunk: int, store: Store) -> str:
    where = ", ".join(f"{d}={v:g}" for d, v in coords.items() if v is not None)
    kind = type(exc).__name__
    if kind == "KilledWorker":
        why = "the workers running it died too often (KilledWorker)"
    elif kind == "CancelledError":
        why = "it was cancelled (the scheduler was lost?)"
    else:
        first = str(exc).splitlines()[0] if str(exc) else ""
        why = f"{kind}: {first}"
    return (
        f"chunk {chunk} of the point ({where}) failed: {why}; the points already finished are saved in "
        f"{str(store.parts)!r}, rerun the same command to resume"
    )
