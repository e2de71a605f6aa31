"""What stoppability costs: throughput of this checkout against an earlier one, in paired rounds.

Every run became stoppable with Ctrl-C (the fast path's chains poll a stop flag, the resumable
kernels return to Python every ``STEP_CHUNK`` steps). This measures what that costs where it
would show: the fast path's throughput (the default noisy method), stochastic Heun on one
chain, and the noise-free solver, each timed inside its own process after a warm-up call,
alternating between the two checkouts so that a change of load hits both.

    git worktree add /tmp/drumflow-ref c365d40        # the commit before the change
    python benchmarks/bench_stop.py --ref /tmp/drumflow-ref/src [--rounds 5]

Prints one JSON object: per case, the rate of each checkout (median over rounds, avalanches/s)
and ``ratio`` = this checkout / the reference (1.0: no cost).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1] / "src"

CASES = {
    "fast (64 chains, all threads)": "dict(omega=3e-4, noise=1e-8, avalanches=200_000, seed=1)",
    "heun (1 chain)": "dict(omega=3e-4, noise=1e-8, avalanches=1_000, seed=1, method='heun')",
    "dopri5": "dict(omega=3e-4, avalanches=20_000)",
}

PROBE = """
import time, drumflow as df
kw = {kw}
df.simulate(**{{**kw, "avalanches": 64}})  # compile or load the kernels
t = time.perf_counter(); run = df.simulate(**kw); dt = time.perf_counter() - t
print(run.n_avalanches / dt)
"""


def rate(src: Path, kw: str) -> float:
    env = {**os.environ, "PYTHONPATH": str(src)}
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(kw=kw)], env=env, capture_output=True, text=True, check=True
    )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", type=Path, required=True, help="the src/ folder of the reference checkout")
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    result = {"reference": str(a.ref), "rounds": a.rounds, "load_start": os.getloadavg()[0], "cases": {}}
    for name, kw in CASES.items():
        new, ref = [], []
        for _ in range(a.rounds):
            ref.append(rate(a.ref, kw))
            new.append(rate(HERE, kw))
        result["cases"][name] = {
            "this_checkout": statistics.median(new),
            "reference": statistics.median(ref),
            "ratio": statistics.median(n / r for n, r in zip(new, ref, strict=True)),
            "ratio_range": [min(n / r for n, r in zip(new, ref, strict=True)),
                            max(n / r for n, r in zip(new, ref, strict=True))],
        }  # fmt: skip
    result["load_end"] = os.getloadavg()[0]
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
