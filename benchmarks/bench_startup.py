"""Start-up time of the command line and of ``import drumflow``, as whole processes.

Each command runs once to warm the file cache, then ``--repeat`` times (default 5);
the best wall time is reported (the least disturbed by other load on the machine).

    python benchmarks/bench_startup.py                 # a table
    python benchmarks/bench_startup.py --out startup.json

Targets: ``drumflow --help`` and ``drumflow constants --json`` under 0.3 s.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time


def commands() -> dict[str, list[str]]:
    """The processes to time. ``drumflow`` is the console script next to this Python, else ``python -m drumflow``."""
    exe = shutil.which("drumflow", path=os.path.dirname(sys.executable)) or shutil.which("drumflow")
    cli = [exe] if exe else [sys.executable, "-m", "drumflow"]
    return {
        "drumflow --help": [*cli, "--help"],
        "drumflow constants --json": [*cli, "constants", "--json"],
        'python -c "import drumflow"': [sys.executable, "-c", "import drumflow"],
        'python -c "pass"': [sys.executable, "-c", "pass"],
    }


def wall_time(argv: list[str]) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({r.returncode}): {r.stderr.decode()[-500:]}")
    return dt


def measure(repeat: int = 5) -> dict:
    rows = {}
    for name, argv in commands().items():
        wall_time(argv)  # warm-up: file cache, .pyc files
        times = [wall_time(argv) for _ in range(repeat)]
        rows[name] = {"best_s": min(times), "median_s": sorted(times)[len(times) // 2], "times_s": times}
    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "repeat": repeat,
        "results": rows,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed runs after one warm-up [5]")
    ap.add_argument("--out", default=None, help="also write the results as JSON here")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    res = measure(args.repeat)
    width = max(map(len, res["results"]))
    print(f"{'process':{width}s}  {'best [s]':>9s}  {'median [s]':>10s}")
    for name, r in res["results"].items():
        print(f"{name:{width}s}  {r['best_s']:9.3f}  {r['median_s']:10.3f}")
    text = json.dumps(res, indent=2)
    print(text)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
