"""What a user's first calls cost, measured side by side in one run.

* **The default noisy command**: the whole-process wall time of
  ``drumflow simulate --omega 3e-4 --noise 1e-8 -n 1000000 --seed 1 --out t.parquet`` (its
  defaults: the fast path), as avalanches per second, against the rate of the
  straightforward compiled loop of ``benchmarks/baseline.py`` measured in this process, in
  paired rounds (the baseline timed just before each run of the command; the figure is the
  median of the rounds' ratios). Target: at least 60 times the baseline. With ``--ref SRC`` (the ``src`` folder of an
  earlier checkout) the same command of that checkout runs in alternating rounds with this
  one (both as ``python -m drumflow``), and the ratio of their rates is printed: the
  throughput must not fall.
* **The Heun kernel**: ``simulate(..., method="heun")`` against the baseline, the same
  scheme with the same seed (the tables are bit-identical, checked here too). Target: at
  least 0.8 times the baseline.
* **Start-up**: ``drumflow --help`` and ``drumflow constants --json`` as whole processes
  (``bench_startup.py``). Target: under 0.3 s.
* **Compiled-code cache**: a fresh process's first noise-free and noisy ``simulate`` with the
  on-disk cache warm, for the paper's friction law and for the exponential law (the law is
  a run-time value, so both use the same compiled code), and with an empty cache (the
  one-off compile cost).

    python benchmarks/bench_engine.py                  # about three minutes on 2 cores
    python benchmarks/bench_engine.py --out engine.json
    python benchmarks/bench_engine.py --ref /path/to/old/checkout/src --no-compile
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_startup  # noqa: E402
from baseline import run_baseline  # noqa: E402

import drumflow as df  # noqa: E402

W, D0 = 3e-4, 1e-8


def _cli() -> list[str]:
    exe = shutil.which("drumflow", path=os.path.dirname(sys.executable)) or shutil.which("drumflow")
    return [exe] if exe else [sys.executable, "-m", "drumflow"]


def _best(fn, repeat: int) -> float:
    best = np.inf
    for i in range(repeat):
        t0 = time.perf_counter()
        fn(i)
        best = min(best, time.perf_counter() - t0)
    return best


def baseline_rate(n: int, repeat: int) -> float:
    run_baseline(W, D0, 2, seed=0)  # compile or load
    return n / _best(lambda i: run_baseline(W, D0, n, seed=100 + i), repeat)


def heun_rate(n: int, repeat: int) -> tuple[float, bool]:
    df.simulate(omega=W, noise=D0, avalanches=2, seed=0, method="heun")
    rate = n / _best(lambda i: df.simulate(omega=W, noise=D0, avalanches=n, seed=100 + i, method="heun"), repeat)
    rows, steps = run_baseline(W, D0, 50, seed=9)
    ref = df.simulate(omega=W, noise=D0, avalanches=50, seed=9, method="heun")
    cols = list(df.avalanches.KERNEL_COLUMNS)
    same = bool(np.array_equal(rows, ref.avalanches[cols].to_numpy(), equal_nan=True) and steps == ref.n_steps)
    return rate, same


def _command(n: int, out: Path, src: str | None) -> tuple[list[str], dict]:
    """The timed command line and its environment (``src``: run that checkout's package instead)."""
    args = ["simulate", "--omega", str(W), "--noise", str(D0), "-n", str(n), "--seed", "1", "--out", str(out)]
    env = dict(os.environ)
    if src is None:
        return [*_cli(), *args], env
    env["PYTHONPATH"] = str(Path(src).resolve())
    return [sys.executable, "-m", "drumflow", *args], env


def _timed(argv: list[str], env: dict, out: Path) -> tuple[float, str]:
    out.unlink(missing_ok=True)
    t0 = time.perf_counter()
    r = subprocess.run(argv, capture_output=True, text=True, env=env)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed: {r.stderr[-500:]}")
    return dt, r.stdout


def command_rate(n: int, repeat: int, base_n: int) -> dict:
    """The timed command against the baseline in paired rounds: baseline, then command, in each.

    The machine's speed drifts between minutes (other work on a shared machine moves the
    baseline alone by a factor 1.5), so each round's ratio is taken from a baseline timed
    just before its command, and the median over the rounds is the figure.
    """
    run_baseline(W, D0, 2, seed=0)  # compile or load
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "t.parquet"
        argv, env = _command(n, out, None)
        _timed(argv, env, out)  # the first run warms the file and compiled-code caches
        times, base, ratios = [], [], []
        for i in range(repeat):
            t0 = time.perf_counter()
            run_baseline(W, D0, base_n, seed=100 + i)
            base.append(base_n / (time.perf_counter() - t0))
            dt, stdout = _timed(argv, env, out)
            times.append(dt)
            ratios.append(n / dt / base[-1])
        rows = len(__import__("pandas").read_parquet(out))
        header = stdout.splitlines()[:3]
    return {
        "command": " ".join(argv[1:]),
        "best_s": min(times),
        "times_s": times,
        "baseline_rates": base,
        "ratios": ratios,
        "median_ratio": float(np.median(ratios)),
        "rows": rows,
        "header": header,
    }


def against_ref(n: int, repeat: int, ref: str) -> dict:
    """The command of this checkout and of ``ref`` in alternating rounds, both as ``python -m drumflow``."""
    here = str(Path(__file__).resolve().parents[1] / "src")
    times: dict[str, list[float]] = {"this": [], "ref": []}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "t.parquet"
        for i in range(repeat + 1):
            for key, src in (("this", here), ("ref", ref)):
                dt, _ = _timed(*_command(n, out, src), out)
                if i:  # the first round warms the caches of both
                    times[key].append(dt)
    return {
        "ref": ref,
        "times_s": times,
        "best_s": {k: min(v) for k, v in times.items()},
        "this_over_ref_throughput": min(times["ref"]) / min(times["this"]),
    }


_FIRST_CALLS = """
import time, json
t0 = time.perf_counter()
import drumflow as df
m = df.DrumModel(law={law!r})
df.simulate(m, omega=3e-4, avalanches=1)
t1 = time.perf_counter()
df.simulate(m, omega=3e-4, noise=1e-8, avalanches=64, seed=1)
t2 = time.perf_counter()
print(json.dumps({{"noise_free_s": t1 - t0, "noisy_s": t2 - t1}}))
"""


def first_calls(law: str, cache_dir: str | None) -> dict:
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    r = subprocess.run([sys.executable, "-c", _FIRST_CALLS.format(law=law)], capture_output=True, text=True, env=env)
    if r.returncode != 0:
        raise SystemExit(r.stderr[-800:])
    return json.loads(r.stdout.strip().splitlines()[-1])


def compile_cache() -> dict:
    out = {}
    for law in ("paper", "exponential"):
        first_calls(law, None)  # make sure the default cache holds the kernels
        out[f"warm cache, {law} law"] = first_calls(law, None)
    with tempfile.TemporaryDirectory() as empty:
        out["empty cache, paper law"] = first_calls("paper", empty)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=1_000_000, help="avalanches of the timed command [1000000]")
    ap.add_argument("--baseline-n", type=int, default=2000, help="avalanches per baseline / Heun round [2000]")
    ap.add_argument("--repeat", type=int, default=3, help="rounds; the best is kept [3]")
    ap.add_argument("--no-compile", action="store_true", help="skip the empty-cache compile measurement")
    ap.add_argument("--ref", help="src folder of an earlier checkout: compare the command's throughput with it")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    a = ap.parse_args(argv)

    base = baseline_rate(a.baseline_n, a.repeat)
    heun, same = heun_rate(a.baseline_n, a.repeat)
    cmd = command_rate(a.n, a.repeat, a.baseline_n)
    cmd_rate = cmd["rows"] / cmd["best_s"]
    start = bench_startup.measure(5)["results"]
    res = {
        "baseline_avalanches_per_s": base,
        "command": cmd,
        "command_avalanches_per_s": cmd_rate,
        "command_vs_baseline": cmd["median_ratio"],
        "heun_avalanches_per_s": heun,
        "heun_vs_baseline": heun / base,
        "heun_bit_identical_to_baseline": same,
        "startup_best_s": {k: v["best_s"] for k, v in start.items()},
        "cpus": os.cpu_count(),
    }
    if a.ref:
        res["against_ref"] = against_ref(a.n, a.repeat, a.ref)
    if not a.no_compile:
        res["first_calls_s"] = compile_cache()

    print(f"baseline (benchmarks/baseline.py, 1 thread; the Heun kernel's yardstick): {base:10.0f} avalanches/s")
    print(
        f"drumflow simulate -n {a.n} --out t.parquet: {cmd_rate:10.0f} avalanches/s (whole process, best {cmd['best_s']:.2f} s)"
    )
    lo, hi = min(cmd["ratios"]), max(cmd["ratios"])
    print(f"   ratio to the baseline, median of {a.repeat} paired rounds: {cmd['median_ratio']:.1f}x "
          f"(rounds {lo:.1f}x to {hi:.1f}x; the rounds' baseline {np.median(cmd['baseline_rates']):.0f}/s "
          f"in the median; target >= 60x)")  # fmt: skip
    if a.ref:
        r = res["against_ref"]
        print(f"   against {a.ref}: best {r['best_s']['this']:.2f} s here, {r['best_s']['ref']:.2f} s there: "
              f"throughput ratio {r['this_over_ref_throughput']:.3f} (target >= 1, within the rounds' scatter)")  # fmt: skip
    print(f"simulate(method='heun') kernel: {heun:10.0f} avalanches/s, {heun / base:.2f}x the baseline (target >= 0.8x);"
          f" bit-identical tables: {same}")  # fmt: skip
    for k, v in res["startup_best_s"].items():
        print(f"start-up {k:32s} {v:6.3f} s")
    for k, v in res.get("first_calls_s", {}).items():
        print(f"first calls, {k:28s} noise-free {v['noise_free_s']:6.2f} s   noisy {v['noisy_s']:6.2f} s")
    if a.out:
        a.out.write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
