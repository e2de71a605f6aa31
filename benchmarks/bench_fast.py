"""Throughput and statistical fidelity of the fast path; prints one JSON object.

    python benchmarks/bench_fast.py            # full: about 10 minutes on 2 cores
    python benchmarks/bench_fast.py --quick    # smaller sizes, about 1 minute
    python benchmarks/bench_fast.py --figure /tmp/fast_vs_reference.png

Everything is measured in this one run, side by side:

* ``avalanches_per_s``: :func:`drumflow.fast.simulate_fast` at ``omega = 3e-4``,
  ``D0 = 1e-8``, default settings, on all the cores numba may use;
* ``baseline_avalanches_per_s``: the straightforward compiled loop of
  ``benchmarks/baseline.py`` (one trajectory, stochastic Heun at ``dt = 0.05`` on every
  step, one thread; bit-identical to ``drumflow.simulate(method="heun")``);
* ``sdeint_avalanches_per_s``: ``sdeint.stratHeun`` (the same Heun scheme) timed for a
  fixed number of steps at ``dt = 0.05`` and converted with the number of steps an
  avalanche takes at that step. sdeint has no stick-slip or event handling, so this
  is an upper bound on its throughput;
* the statistical comparison at ``2e4`` avalanches of the fast path against the
  fixed-step Heun at ``dt = 0.005`` (every step simulated; run on parallel chains with
  ``drumflow.simulate(..., method="heun", chains=64)``): for each of ``tau_A .. tau_D`` at
  ``omega = 3e-4`` the relative difference of the means, the difference of the means in
  reference standard deviations, the relative difference of the standard deviations and
  the two-sample KS distance; at ``omega = 4.6e-4`` the median and the 99th percentile
  of ``tau_D`` (heavy tail);
* a scaling table: cost against the number of avalanches and against ``omega`` towards
  the end of the intermittent regime.

Speed ratios are medians over rounds that time the baseline and the fast path one
after the other, so that a change of the machine's load hits both.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import numba
import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent))

import baseline  # noqa: E402

import drumflow as df  # noqa: E402
from drumflow.fast import FastSteps, simulate_fast  # noqa: E402
from drumflow.simulate import simulate  # noqa: E402


def simulate_fixed_chains(**kw):
    """The fixed-step reference on 64 parallel chains (every step simulated)."""
    return simulate(method="heun", chains=64, **kw)


W0, D0 = 3e-4, 1e-8
W_TAIL = 4.6e-4
DT_BASE, DT_REF = 0.05, 0.005
PHASES = list(df.PHASES)

CRITERIA = {
    "mean_rel": 0.005,  # |mean_fast / mean_ref - 1|
    "mean_in_sd": 0.25,  # |mean_fast - mean_ref| / sd_ref
    "sd_rel": 0.05,  # |sd_fast / sd_ref - 1|
    "ks": 0.05,  # two-sample Kolmogorov-Smirnov distance
    "tail_median_rel": 0.01,  # tau_D at omega = 4.6e-4
    "tail_p99_rel": 0.05,
}


def _timed(fn, *args, **kw):
    t = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t


def throughput(n_base: int, n_fast: int, rounds: int) -> dict:
    """Median avalanches per second of the baseline (1 thread) and the fast path (all threads), paired by round."""
    baseline.run_baseline(W0, D0, 2, seed=0)  # compile (or load the cache) outside the timings
    simulate_fast(omega=W0, noise=D0, avalanches=64, seed=0)
    base, fast, ratio = [], [], []
    for r in range(rounds):
        (_, steps), tb = _timed(baseline.run_baseline, W0, D0, n_base, seed=100 + r)
        run, tf = _timed(simulate_fast, omega=W0, noise=D0, avalanches=n_fast, seed=200 + r)
        base.append(n_base / tb)
        fast.append(n_fast / tf)
        ratio.append(fast[-1] / base[-1])
    one, t1 = _timed(simulate_fast, omega=W0, noise=D0, avalanches=n_fast // 4, seed=300, threads=1)
    heun, th = _timed(df.simulate, omega=W0, noise=D0, avalanches=max(50, n_base // 4), seed=301, method="heun")
    return {
        "baseline_avalanches_per_s": float(np.median(base)),
        "avalanches_per_s": float(np.median(fast)),
        "speedup_vs_baseline": float(np.median(ratio)),
        "rounds": {"baseline": base, "fast": fast, "ratio": ratio},
        "fast_one_thread_avalanches_per_s": (n_fast // 4) / t1,
        "simulate_heun_avalanches_per_s": len(heun.avalanches) / th,
        "baseline_steps_per_avalanche": steps / n_base,
        "fast_steps_per_avalanche": run.n_steps / n_fast,
        "fast_steps_by_phase_per_avalanche": {k: v / n_fast for k, v in run.metadata["steps_taken"].items()},
        "fast_loading_draws_per_avalanche": run.metadata["n_loading_draws"] / n_fast,
        "period": float(run.avalanches[PHASES].sum(axis=1).mean()),
    }


def sdeint_rate(n_steps: int, period: float) -> dict:
    """``sdeint.stratHeun`` on the slip drift with additive noise on theta, ``n_steps`` steps of ``dt = 0.05``."""
    import sdeint

    m = df.DrumModel()

    def f(y, t):
        dv, dth = m.drift(y[1], max(y[0], 0.0), W0)
        return np.array([float(dv), float(dth)])

    g = np.array([[0.0], [math.sqrt(D0)]])

    def G(y, t):
        return g

    tspan = np.linspace(0.0, n_steps * DT_BASE, n_steps + 1)
    _, el = _timed(sdeint.stratHeun, f, G, np.array([1.0, 0.72]), tspan, generator=np.random.default_rng(1))
    steps_per_s = n_steps / el
    return {
        "sdeint_steps_per_s": steps_per_s,
        "sdeint_avalanches_per_s": steps_per_s / (period / DT_BASE),
        "sdeint_version": getattr(sdeint, "__version__", "unknown"),
    }


def compare(fast, ref) -> dict:
    out = {}
    for k in PHASES:
        x = fast[k].dropna().to_numpy()
        y = ref[k].dropna().to_numpy()
        mx, my, sx, sy = x.mean(), y.mean(), x.std(ddof=1), y.std(ddof=1)
        out[k] = {
            "mean_fast": mx,
            "mean_ref": my,
            "sd_fast": sx,
            "sd_ref": sy,
            "mean_rel": mx / my - 1,
            "mean_in_sd": (mx - my) / sy,
            "sd_rel": sx / sy - 1,
            "ks": float(stats.ks_2samp(x, y).statistic),
            "n_fast": int(x.size),
            "n_ref": int(y.size),
        }
        d = out[k]
        d["passed"] = bool(
            abs(d["mean_rel"]) < CRITERIA["mean_rel"]
            and abs(d["mean_in_sd"]) < CRITERIA["mean_in_sd"]
            and abs(d["sd_rel"]) < CRITERIA["sd_rel"]
            and d["ks"] < CRITERIA["ks"]
        )
    return out


def tail(fast, ref, rng) -> dict:
    x = fast["tau_D"].dropna().to_numpy()
    y = ref["tau_D"].dropna().to_numpy()
    med_rel = np.median(x) / np.median(y) - 1
    p99_rel = np.quantile(x, 0.99) / np.quantile(y, 0.99) - 1
    # sampling error of the reference's 99th percentile (bootstrap), to read p99_rel against
    boot = [np.quantile(rng.choice(y, y.size), 0.99) for _ in range(200)]
    return {
        "median_fast": float(np.median(x)),
        "median_ref": float(np.median(y)),
        "p99_fast": float(np.quantile(x, 0.99)),
        "p99_ref": float(np.quantile(y, 0.99)),
        "median_rel": float(med_rel),
        "p99_rel": float(p99_rel),
        "p99_ref_bootstrap_rel_se": float(np.std(boot) / np.quantile(y, 0.99)),
        "passed": bool(abs(med_rel) < CRITERIA["tail_median_rel"] and abs(p99_rel) < CRITERIA["tail_p99_rel"]),
    }


def statistics(n: int) -> tuple[dict, dict]:
    out, tables = {}, {}
    rng = np.random.default_rng(5)
    for w, seed in ((W0, 11), (W_TAIL, 13)):
        ref, t_ref = _timed(simulate_fixed_chains, omega=w, noise=D0, avalanches=n, seed=seed, dt=DT_REF)
        fast, t_fast = _timed(simulate_fast, omega=w, noise=D0, avalanches=n, seed=seed + 1)
        res = {
            "n": n,
            "reference": f"fixed-step stochastic Heun, dt = {DT_REF}, every step, {ref.metadata['chains']} chains",
            "reference_seconds": t_ref,
            "fast_seconds": t_fast,
            "phases": compare(fast.avalanches, ref.avalanches),
            "microslips_per_avalanche": {"fast": fast.n_microslips / n, "ref": ref.n_microslips / n},
        }
        if w == W_TAIL:
            res["tau_D_tail"] = tail(fast.avalanches, ref.avalanches, rng)
            res["passed"] = res["tau_D_tail"]["passed"]
        else:
            res["passed"] = all(v["passed"] for v in res["phases"].values())
        out[f"omega_{w:g}"] = res
        tables[w] = (fast.avalanches, ref.avalanches)
    return out, tables


def scaling(ns: list[int], omegas: list[float], n_omega: int, n_base: int) -> dict:
    """Cost against the number of avalanches (omega = 3e-4) and against omega (paired with the baseline).

    Each time is the best of two runs (the machine is shared: the minimum is the least disturbed).
    """
    vs_n = []
    for n in ns:
        el = min(_timed(simulate_fast, omega=W0, noise=D0, avalanches=n, seed=7)[1] for _ in range(2))
        vs_n.append({"avalanches": n, "seconds": el, "avalanches_per_s": n / el, "us_per_avalanche": 1e6 * el / n})
    big = [r for r in vs_n if r["avalanches"] >= 4000]
    slope = None
    if len(big) >= 2:
        slope = float(np.polyfit(np.log([r["avalanches"] for r in big]), np.log([r["seconds"] for r in big]), 1)[0])
    vs_w = []
    for w in omegas:
        runs = [_timed(simulate_fast, omega=w, noise=D0, avalanches=n_omega, seed=8) for _ in range(2)]
        run, el = runs[0][0], min(r[1] for r in runs)
        tb = min(_timed(baseline.run_baseline, w, D0, n_base, seed=9)[1] for _ in range(2))
        a = run.avalanches
        n = max(len(a), 1)
        vs_w.append(
            {
                "omega": w,
                "avalanches": len(a),
                "regime": run.regime,
                "chains_continuous": run.metadata["chains_continuous"],
                "us_per_avalanche": 1e6 * el / n,
                "baseline_us_per_avalanche": 1e6 * tb / n_base,
                "speedup_vs_baseline": (tb / n_base) / (el / n),
                "steps_per_avalanche": run.n_steps / n,
                "steps_by_phase_per_avalanche": {k: v / n for k, v in run.metadata["steps_taken"].items()},
                "period": float(a[PHASES].sum(axis=1).mean()),
                "tau_C_mean": float(a["tau_C"].mean()),
                "tau_D_mean": float(a["tau_D"].mean()),
                "tau_D_p99": float(a["tau_D"].quantile(0.99)),
            }
        )
    return {"vs_avalanches": vs_n, "log_log_slope_cost_vs_avalanches": slope, "vs_omega": vs_w}


#: step-control variants of the convergence check: each halves a step limit or tightens a tolerance
VARIANTS = {
    "rtol/10, atol/10": dict(rtol=1e-7, atol=1e-9),
    "fast_tol_factor=1": dict(fast_tol_factor=1.0),
    "h_min/2": dict(h_min=0.0025),
    "eta/2": dict(eta=0.5),
    "h_fall/2": dict(h_fall=1.0),
    "h_fold/2": dict(h_fold=0.5),
    "fold_gap*2": dict(fold_gap=0.1),
    "h_exp/2": dict(h_exp=10.0),
    "slow_v_weight=1, exp_v_weight=1": dict(slow_v_weight=1.0, exp_v_weight=1.0),
    "no exponential steps": dict(exp_jacobian=1e9),
}


def convergence(n: int, tables: dict) -> dict:
    """Each variant of :data:`VARIANTS` against the defaults (and the reference), ``n`` avalanches each.

    With both samples of size ``n`` the sampling errors are about ``1.4 / sqrt(n)`` in
    mean / sd, ``1 / sqrt(n)`` in relative sd, and a KS distance of ``1.36 sqrt(2 / n)``
    is the 5% critical value.
    """
    out = {"n": n, "ks_critical_5pc": 1.36 * math.sqrt(2.0 / n), "omegas": {}}
    for w, seed in ((W0, 31), (W_TAIL, 33)):
        ref = tables[w][1]
        base, t_base = _timed(simulate_fast, omega=w, noise=D0, avalanches=n, seed=seed)
        rows = {"defaults": {"seconds": t_base, "steps_per_avalanche": base.n_steps / n}}
        rows["defaults"]["vs_reference"] = _brief(compare(base.avalanches, ref))
        for name, kw in VARIANTS.items():
            run, el = _timed(simulate_fast, omega=w, noise=D0, avalanches=n, seed=seed + 100, steps=FastSteps(**kw))
            rows[name] = {
                "seconds": el,
                "steps_per_avalanche": run.n_steps / n,
                "vs_defaults": _brief(compare(run.avalanches, base.avalanches)),
            }
            if w == W_TAIL:
                x = run.avalanches["tau_D"].to_numpy()
                y = base.avalanches["tau_D"].to_numpy()
                rows[name]["tau_D_p99_rel_vs_defaults"] = float(np.quantile(x, 0.99) / np.quantile(y, 0.99) - 1)
        out["omegas"][f"{w:g}"] = rows
    return out


def _brief(c: dict) -> dict:
    return {k: {m: round(float(v[m]), 4) for m in ("mean_in_sd", "sd_rel", "ks")} for k, v in c.items()}


def plot_comparison(tables: dict, fig=None):
    """Histograms of ``tau_A .. tau_D`` (fast path against the fixed-step reference) and the ``tau_D`` tail.

    Returns the Figure.
    """
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    if fig is None:
        fig = plt.figure(figsize=(13, 6.5))
    axes = fig.subplots(2, 3)
    fast, ref = tables[W0]
    for ax, k in zip(axes.flat[:4], PHASES, strict=True):
        x, y = fast[k].dropna(), ref[k].dropna()
        bins = np.linspace(min(x.min(), y.min()), max(x.max(), y.max()), 60)
        ax.hist(y, bins=bins, density=True, alpha=0.45, color="C0", label=f"Heun dt={DT_REF} (n={y.size})")
        ax.hist(x, bins=bins, density=True, histtype="step", lw=1.6, color="C3", label=f"fast path (n={x.size})")
        ax.set_xlabel(f"$\\{k}$ (time units)")
        ax.set_ylabel("probability density")
        ax.set_title(f"${k}$ at $\\omega$ = {W0:g}, $D_0$ = {D0:g}".replace("tau_", "\\tau_"))
        ax.legend(fontsize=7)
    fast, ref = tables[W_TAIL]
    ax = axes.flat[4]
    for data, lab, c in ((ref, f"Heun dt={DT_REF}", "C0"), (fast, "fast path", "C3")):
        x = np.sort(data["tau_D"].dropna().to_numpy())
        ax.loglog(x, 1.0 - np.arange(x.size) / x.size, color=c, label=lab)
    ax.set_xticks([30, 50, 100, 200, 400])
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(r"$\tau_D$ (time units)")
    ax.set_ylabel(r"$P(\tau_D' \geq \tau_D)$")
    ax.set_title(rf"$\tau_D$ tail at $\omega$ = {W_TAIL:g}")
    ax.legend(fontsize=7)
    ax = axes.flat[5]
    qs = np.linspace(0.01, 0.99, 99)
    n = min(len(tables[W0][0]), len(tables[W0][1]))
    # sampling error of a difference of two quantiles of Gaussian samples of size n, in sd
    band = 2.0 * np.sqrt(2.0 * qs * (1 - qs) / n) / stats.norm.pdf(stats.norm.ppf(qs))
    ax.fill_between(qs, -band, band, color="0.85", label="$\\pm 2$ s.e. (Gaussian)")
    for k, c in zip(PHASES, ("C0", "C1", "C2", "C3"), strict=True):
        f0, r0 = tables[W0]
        xf, xr = np.quantile(f0[k].dropna(), qs), np.quantile(r0[k].dropna(), qs)
        sd = r0[k].std()
        ax.plot(qs, (xf - xr) / sd, color=c, label=f"${k}$".replace("tau_", "\\tau_"))
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("quantile level")
    ax.set_ylabel("(fast - reference) / sd of reference")
    ax.set_title(rf"quantile differences at $\omega$ = {W0:g}")
    ax.legend(fontsize=7)
    fig.suptitle("Fast path against the fixed-step stochastic Heun (every step simulated)")
    fig.tight_layout()
    return fig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes (about a minute)")
    ap.add_argument("--figure", type=Path, help="write the comparison figure (PNG) here")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    ap.add_argument("--no-convergence", action="store_true", help="skip the step-control convergence check")
    args = ap.parse_args(argv)
    q = args.quick
    t0 = time.perf_counter()
    load0 = os.getloadavg()
    tp = throughput(n_base=300 if q else 1000, n_fast=10000 if q else 50000, rounds=2 if q else 3)
    sd = sdeint_rate(2000 if q else 10000, tp["period"])
    st, tables = statistics(2000 if q else 20000)
    sc = scaling(
        [1000, 4000] if q else [1000, 4000, 16000, 64000, 256000],
        [3e-4, 4.6e-4, 4.7e-4] if q else [3e-4, 4e-4, 4.5e-4, 4.6e-4, 4.65e-4, 4.7e-4, 4.72e-4],
        1000 if q else 8000,
        100 if q else 300,
    )
    conv = None if (q or args.no_convergence) else convergence(60000, tables)
    speed_ok = tp["speedup_vs_baseline"] >= 30
    result = {
        "avalanches_per_s": tp["avalanches_per_s"],
        "baseline_avalanches_per_s": tp["baseline_avalanches_per_s"],
        "sdeint_avalanches_per_s": sd["sdeint_avalanches_per_s"],
        "speedup_vs_baseline": tp["speedup_vs_baseline"],
        "speedup_vs_sdeint": tp["avalanches_per_s"] / sd["sdeint_avalanches_per_s"],
        "statistics": st,
        "criteria": CRITERIA,
        "passed": {
            "speedup_vs_baseline_ge_30": speed_ok,
            "statistics": all(v["passed"] for v in st.values()),
        },
        "throughput": tp,
        "sdeint": sd,
        "scaling": sc,
        "step_convergence": conv,
        "settings": {
            "omega": W0,
            "noise": D0,
            "baseline_dt": DT_BASE,
            "reference_dt": DT_REF,
            "fast_steps": FastSteps().__dict__,
            "quick": q,
        },
        "machine": {
            "cores": os.cpu_count(),
            "numba_threads": numba.config.NUMBA_NUM_THREADS,
            "threading_layer": numba.threading_layer(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
            "numba": numba.__version__,
            "numpy": np.__version__,
            "loadavg_start": load0,
            "loadavg_end": os.getloadavg(),
        },
        "wall_seconds": time.perf_counter() - t0,
    }
    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        fig = plot_comparison(tables)
        fig.savefig(args.figure, dpi=110)
        result["figure"] = str(args.figure)
    text = json.dumps(result, indent=1, default=float)
    if args.out:
        args.out.write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
