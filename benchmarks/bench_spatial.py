"""Cost of the spatial drum's noisy kernel: per cell-step against the 0-D fixed-step kernel, against N, and avalanches/s.

    python benchmarks/bench_spatial.py [--json] [--quick]

* 0-D reference: ``drumflow.simulate(..., method="heun")`` at ``omega = 3e-4, D0 = 1e-8``:
  wall time / ``n_steps``.
* spatial: ``simulate_spatial`` at the same drive and noise over a fixed time span for each
  ``N``: wall time / (``n_steps`` x ``(N - 1)`` interfaces), the cost of one interface for one step.
  ``dt = 0.05`` where stable, else 0.9 of :func:`drumflow.spatial.simulate.heun_step_limit`.
* ``N = 64``: avalanches per second (each run warm: compilation excluded).
"""

from __future__ import annotations

import argparse
import json
import time

import drumflow as df
from drumflow.spatial import SpatialModel, simulate_spatial
from drumflow.spatial.simulate import heun_step_limit


def _best(f, repeat=3):
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    omega, d0 = 3e-4, 1e-8
    m = df.DrumModel()
    df.simulate(m, omega=omega, noise=d0, avalanches=20, seed=1, method="heun")  # compile
    n0 = 200 if a.quick else 1000
    t0, r0 = _best(lambda: df.simulate(m, omega=omega, noise=d0, avalanches=n0, seed=1, method="heun"))
    ref = t0 / r0.n_steps
    res = {"zero_d": {"ns_per_step": ref * 1e9, "steps": r0.n_steps, "seconds": t0}, "spatial": []}
    span = 4e3 if a.quick else 2e4
    for n in (2, 4, 8, 16, 32, 64, 128, 256):
        sp = SpatialModel(cells=n)
        dt = min(0.05, 0.9 * heun_step_limit(sp))
        simulate_spatial(sp, omega=omega, noise=d0, t_end=10 * dt, seed=1, dt=dt)  # compile
        tn = span * (0.05 / dt) ** -1 if n <= 64 else span / 4
        t, r = _best(lambda sp=sp, dt=dt, tn=tn: simulate_spatial(sp, omega=omega, noise=d0, t_end=tn, seed=1, dt=dt))
        per = t / (r.n_steps * (n - 1))
        res["spatial"].append(
            {
                "cells": n,
                "dt": dt,
                "ns_per_step": t / r.n_steps * 1e9,
                "ns_per_cell_step": per * 1e9,
                "ratio_to_0d": per / ref,
            }
        )
    sp = SpatialModel(cells=64)
    k = 50 if a.quick else 200
    t, r = _best(lambda: simulate_spatial(sp, omega=omega, noise=d0, avalanches=k, seed=1), repeat=1)
    res["n64"] = {"avalanches": r.n_avalanches, "regime": r.regime, "seconds": t, "avalanches_per_s": r.n_avalanches / t,
                  "micro_slips": r.n_microslips, "t_final": r.t_final}  # fmt: skip
    if a.json:
        print(json.dumps(res, indent=2))
        return
    print(f"0-D heun: {res['zero_d']['ns_per_step']:.1f} ns/step ({r0.n_steps} steps)")
    print(f"{'N':>5} {'dt':>8} {'ns/step':>10} {'ns/cell-step':>13} {'/ 0-D step':>11}")
    for row in res["spatial"]:
        print(
            f"{row['cells']:5d} {row['dt']:8.4f} {row['ns_per_step']:10.1f} {row['ns_per_cell_step']:13.1f} "
            f"{row['ratio_to_0d']:11.2f}"
        )
    x = res["n64"]
    print(
        f"N = 64, omega = 3e-4, D0 = 1e-8: {x['avalanches']} avalanches in {x['seconds']:.2f} s = "
        f"{x['avalanches_per_s']:.1f} avalanches/s (regime {x['regime']}, t_final {x['t_final']:.4g})"
    )


if __name__ == "__main__":
    main()
