"""Cost of the spatial drum's noisy kernels: per cell-step against the 0-D fixed-step kernel, against N,
the adaptive solver against the fixed step, the chains on several threads, and N = 64 avalanches/s.

    python benchmarks/bench_spatial.py [--json] [--quick]

* 0-D reference: ``drumflow.simulate(..., method="heun")`` at ``omega = 3e-4, D0 = 1e-8``:
  wall time / ``n_steps``.
* spatial: ``simulate_spatial(method="heun")`` at the same drive and noise over a fixed time span for
  each ``N``: wall time / (``n_steps`` x ``(N - 1)`` interfaces), the cost of one interface for one step,
  at :func:`drumflow.spatial.simulate.default_step` (``dt = 0.05`` where stable, else 0.9 of the limit).
  A least-squares line ``ns/step = a + b (N - 1)`` over ``N >= 4`` gives the cost per interface ``b``.
  The default scheme, ``method="rk4"`` at its default step, over the same span: its ns per step and
  its speed-up (Heun's wall time over its own).
* ``method="adaptive"`` (default tolerances) over the same span: its wall time and steps as a
  ratio of the fixed step's, ``N = 2 .. 64``.
* chains: the same run (``N = 32``, 8 chains) on 1 thread and on all threads; the tables are
  checked equal, the ratio of the wall times is the parallel speed-up, and CPU time / wall time
  the cores the run actually got (on a shared machine, less than the threads).
* ``N = 64``: avalanches per second with the chains on all threads, with the default scheme (rk4,
  ``dt = 0.19``) and with Heun at ``dt = 0.05``, ``stop_on_continuous=False``
  (an episode that comes to rest is an avalanche however long it lasted), and the time this
  gives for 10^4 avalanches; also how many avalanches a chain makes before its first episode
  longer than ``max_slip`` with the default ``stop_on_continuous``. The CPU time over the
  threads gives the rate on that many cores of its own.

Every ratio is between runs made in this process, one after the other (each run warm:
compilation excluded).
"""

from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np

import drumflow as df
from drumflow.spatial import SpatialModel, simulate_spatial
from drumflow.spatial.simulate import default_step

OMEGA, D0 = 3e-4, 1e-8


def _best(f, repeat=3):
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def _timed(f):
    """Wall time, CPU time of this process (all threads), result: their ratio is the cores a run got."""
    t, c = time.perf_counter(), time.process_time()
    out = f()
    return time.perf_counter() - t, time.process_time() - c, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    omega, d0 = OMEGA, D0
    m = df.DrumModel()
    df.simulate(m, omega=omega, noise=d0, avalanches=20, seed=1, method="heun")  # compile
    n0 = 200 if a.quick else 1000
    t0, r0 = _best(lambda: df.simulate(m, omega=omega, noise=d0, avalanches=n0, seed=1, method="heun"))
    ref = t0 / r0.n_steps
    res = {"zero_d": {"ns_per_step": ref * 1e9, "steps": r0.n_steps, "seconds": t0}, "spatial": [], "adaptive": []}
    span = 4e3 if a.quick else 2e4
    for n in (2, 4, 8, 16, 32, 64, 128, 256):
        sp = SpatialModel(cells=n)
        dt = default_step(sp, "heun")
        drk = default_step(sp, "rk4")
        for method, step in (("heun", dt), ("rk4", drk)):
            simulate_spatial(sp, omega=omega, noise=d0, t_end=10 * step, seed=1, dt=step, method=method)  # compile
        tn = span * (0.05 / dt) ** -1 if n <= 64 else span / 4
        t, r = _best(
            lambda sp=sp, dt=dt, tn=tn: simulate_spatial(
                sp, omega=omega, noise=d0, t_end=tn, seed=1, dt=dt, method="heun"
            )
        )
        t4, r4 = _best(lambda sp=sp, tn=tn: simulate_spatial(sp, omega=omega, noise=d0, t_end=tn, seed=1, method="rk4"))
        per = t / (r.n_steps * (n - 1))
        res["spatial"].append(
            {
                "cells": n,
                "dt": dt,
                "ns_per_step": t / r.n_steps * 1e9,
                "ns_per_cell_step": per * 1e9,
                "ratio_to_0d": per / ref,
                "rk4_dt": drk,
                "rk4_ns_per_step": t4 / r4.n_steps * 1e9,
                # the same simulated span: how much faster the default scheme covers it
                "rk4_speedup": t / t4,
            }
        )
        if n <= 64:
            kw = {"omega": omega, "noise": d0, "t_end": tn, "seed": 1, "stop_on_continuous": False}
            simulate_spatial(sp, method="adaptive", **{**kw, "t_end": 1.0})  # compile
            th, rh = _best(lambda sp=sp, kw=kw, dt=dt: simulate_spatial(sp, dt=dt, method="heun", **kw), repeat=2)
            ta, ra = _best(lambda sp=sp, kw=kw: simulate_spatial(sp, method="adaptive", **kw), repeat=2)
            res["adaptive"].append(
                {
                    "cells": n,
                    "mean_step": ra.t_final / ra.n_steps,
                    "steps_ratio": ra.n_steps / rh.n_steps,
                    "time_ratio": ta / th,
                    "rejected": ra.metadata["steps_rejected"] / ra.n_steps,
                }
            )
    rows = [x for x in res["spatial"] if x["cells"] >= 4]
    b, a0 = np.polyfit([x["cells"] - 1 for x in rows], [x["ns_per_step"] for x in rows], 1)
    res["linear_fit"] = {"ns_per_interface": b, "ns_fixed": a0}
    # chains: the same work on one thread and on all
    threads = numba.config.NUMBA_NUM_THREADS
    sp = SpatialModel(cells=32)
    k = 16 if a.quick else 64
    kw = {"omega": omega, "noise": d0, "avalanches": k, "seed": 2, "chains": 8}
    simulate_spatial(sp, **{**kw, "avalanches": 8})
    t1, c1, r1 = _timed(lambda: simulate_spatial(sp, threads=1, **kw))
    tk, ck, rk = _timed(lambda: simulate_spatial(sp, threads=threads, **kw))
    same = bool(r1.avalanches.equals(rk.avalanches))
    res["chains"] = {"cells": 32, "chains": 8, "threads": threads, "seconds_1": t1, "seconds_all": tk,
                     "speedup": t1 / tk, "cores_used_1": c1 / t1, "cores_used_all": ck / tk,
                     "tables_equal": same}  # fmt: skip
    # N = 64: avalanches per second on all threads, at the default step and at dt = 0.125 (the
    # largest step checked against dt -> 0 there, docs/spatial.md)
    sp = SpatialModel(cells=64)
    k = 2 * threads * (2 if a.quick else 10)
    chains = 2 * threads
    for key, method in (("n64", "rk4"), ("n64_heun", "heun")):
        t, cpu, r = _timed(
            lambda method=method: simulate_spatial(
                sp, omega=omega, noise=d0, avalanches=k, seed=1, chains=chains, stop_on_continuous=False, method=method
            )
        )
        dt = r.metadata["dt"]
        rate = r.n_avalanches / t
        # the same work on `threads` cores of its own: the CPU time per avalanche over the threads
        rate_free = r.n_avalanches / (cpu / threads)
        res[key] = {"method": method, "dt": dt, "avalanches": r.n_avalanches, "chains": chains, "threads": threads,
                    "regime": r.regime, "seconds": t, "cpu_seconds": cpu, "cores_used": cpu / t,
                    "avalanches_per_s": rate, "seconds_for_1e4": 1e4 / rate, "avalanches_per_s_free_cores": rate_free,
                    "seconds_for_1e4_free_cores": 1e4 / rate_free, "ns_per_step_cpu": cpu / r.n_steps * 1e9,
                    "mean_duration": float(r.avalanches["duration"].mean()), "t_final": r.t_final,
                    "micro_slips": r.n_microslips}  # fmt: skip
    kd = (1 if a.quick else 4) * threads
    t, r = _best(
        lambda: simulate_spatial(sp, omega=omega, noise=d0, avalanches=40 * kd, seed=3, chains=kd, burn_in=0),
        repeat=1,
    )
    res["n64_default"] = {"chains": kd, "avalanches": r.n_avalanches, "regime": r.regime, "seconds": t,
                          "chains_continuous": r.metadata["chain_regimes"].count("continuous"),
                          "avalanches_per_chain_before_continuous": r.n_avalanches / kd}  # fmt: skip
    if a.json:
        print(json.dumps(res, indent=2))
        return
    print(f"0-D heun: {res['zero_d']['ns_per_step']:.1f} ns/step ({r0.n_steps} steps)")
    print(
        f"{'N':>5} {'heun dt':>8} {'ns/step':>10} {'ns/cell-step':>13} {'/ 0-D step':>11} | {'rk4 dt':>7} "
        f"{'ns/step':>9} {'rk4 speed-up':>13}"
    )
    for row in res["spatial"]:
        print(
            f"{row['cells']:5d} {row['dt']:8.4f} {row['ns_per_step']:10.1f} {row['ns_per_cell_step']:13.1f} "
            f"{row['ratio_to_0d']:11.2f} | {row['rk4_dt']:7.4f} {row['rk4_ns_per_step']:9.1f} {row['rk4_speedup']:13.2f}"
        )
    lf = res["linear_fit"]
    print(f"heun: ns/step = {lf['ns_fixed']:.0f} + {lf['ns_per_interface']:.1f} (N - 1)   (least squares, N >= 4)")
    print("rk4 speed-up: heun's wall time over rk4's (the default scheme, at its default step) for the same span")
    print(
        f"adaptive against heun dt = 0.05, same span:\n{'N':>5} {'mean step':>10} {'steps':>8} {'time':>8} {'rejected':>9}"
    )
    for row in res["adaptive"]:
        print(
            f"{row['cells']:5d} {row['mean_step']:10.4f} {row['steps_ratio']:8.2f} {row['time_ratio']:8.2f} "
            f"{row['rejected']:9.3f}"
        )
    c = res["chains"]
    print(
        f"chains: N = 32, 8 chains: {c['seconds_1']:.2f} s on 1 thread, {c['seconds_all']:.2f} s on {c['threads']}: "
        f"speed-up {c['speedup']:.2f}, cores used {c['cores_used_1']:.2f} and {c['cores_used_all']:.2f} "
        f"(tables equal: {c['tables_equal']})"
    )
    for key in ("n64", "n64_heun"):
        x = res[key]
        print(
            f"N = 64, omega = 3e-4, D0 = 1e-8, {x['method']} dt = {x['dt']:.3g}, {x['chains']} chains on "
            f"{x['threads']} threads, "
            f"stop_on_continuous=False: {x['avalanches']} avalanches in {x['seconds']:.2f} s = "
            f"{x['avalanches_per_s']:.2f} avalanches/s (mean duration {x['mean_duration']:.4g}, cores used "
            f"{x['cores_used']:.2f}); 10^4 avalanches: {x['seconds_for_1e4'] / 60:.1f} min; on {x['threads']} cores "
            f"of its own (CPU time / threads): {x['avalanches_per_s_free_cores']:.2f} avalanches/s, 10^4 in "
            f"{x['seconds_for_1e4_free_cores'] / 60:.1f} min"
        )
    y = res["n64_default"]
    print(
        f"N = 64, default stop_on_continuous: {y['chains']} chains made {y['avalanches']} avalanches in "
        f"{y['seconds']:.2f} s, {y['chains_continuous']} chains ended continuous "
        f"({y['avalanches_per_chain_before_continuous']:.1f} avalanches per chain)"
    )


if __name__ == "__main__":
    main()
