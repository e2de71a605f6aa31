"""Throughput and statistical fidelity of the fast path; prints one JSON object.

    python benchmarks/bench_fast.py            # full: about 10 minutes on 2 cores
    python benchmarks/bench_fast.py --quick    # smaller sizes, about 1 minute
    python benchmarks/bench_fast.py --figure /tmp/fast_vs_reference.png
    python benchmarks/bench_fast.py --fidelity --cache /tmp/ref   # 1e5 avalanches against Heun, dt -> 0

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

``--fidelity`` runs only the comparison at the precision users get: ``--n`` (10^5)
fast-path avalanches at each of ``--omegas`` (3e-4, 4.6e-4, 4.7e-4) against as many of
fixed-step Heun at each of ``--dts`` (0.02, 0.01, 0.005; tables cached as parquet in
``--cache`` and reused) and against their extrapolation ``dt -> 0`` (weighted linear fit:
Heun's weak error in the event times is O(dt)). For the mean and the sd of each of
``tau_A .. tau_D`` it prints the difference in combined standard errors
(``se(sd) = sd sqrt((kurtosis - 1) / (4 n))``) and the two-sample KS p-value against the
finest step; it passes at ``|z| < 3`` and ``p > 0.01``. ``--steps '{"h_rise": 1e9}'``
runs it for other step control. Heun at ``dt = 0.005`` costs about 5 ms per avalanche
on one core: the references of the full check take hours, so make them once
(``--reference-only``, in the background) and re-analyse from the cache.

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
from dataclasses import asdict
from pathlib import Path

import numba
import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent))

import baseline  # noqa: E402

import drumflow as df  # noqa: E402
from drumflow.fast import FastSteps, simulate_fast  # noqa: E402
from drumflow.simulation import simulate  # noqa: E402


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
    "h_rise/2": dict(h_rise=1.0),
    "h_slow/2": dict(h_slow=1.5),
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


# ---------------------------------------------------------------- fidelity at 1e5 avalanches (--fidelity)
FID_OMEGAS = (3e-4, 4.6e-4, 4.7e-4)
FID_DTS = (0.02, 0.01, 0.005)
FID_N = 100_000
FID_STATS = ("mean", "sd")


def _ref_seed(w: float, dt: float) -> int:
    """A seed of its own for every reference table (omega, dt), stable across runs."""
    return int(round(w * 1e8)) * 10_000 + int(round(dt * 1e4))


def reference_table(w: float, dt: float, n: int, cache: Path | None, log=print):
    """Fixed-step Heun at ``dt``, ``n`` avalanches on 64 chains; cached as parquet in ``cache``."""
    import pandas as pd

    path = None if cache is None else cache / f"heun_w{w:g}_dt{dt:g}_n{n}.parquet"
    if path is not None and path.exists():
        return pd.read_parquet(path)
    run, el = _timed(simulate_fixed_chains, omega=w, noise=D0, avalanches=n, seed=_ref_seed(w, dt), dt=dt)
    log(f"# reference omega={w:g} dt={dt:g} n={n}: {el:.0f} s")
    a = run.avalanches
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        a.to_parquet(path)
    return a


def moments(x: np.ndarray) -> dict:
    """Mean and sd with their standard errors (``se(sd) = sd sqrt((kurtosis - 1) / (4 n))``)."""
    n = x.size
    m = x.mean()
    d = x - m
    m2 = np.mean(d * d)
    kurt = np.mean(d**4) / m2**2
    sd = x.std(ddof=1)
    return {"n": n, "mean": m, "se_mean": sd / math.sqrt(n), "sd": sd, "se_sd": sd * math.sqrt((kurt - 1) / (4 * n))}


def extrapolate(dts, values, ses) -> tuple[float, float, float, float]:
    """Weighted least-squares line ``value = a + b dt``: ``(a, se(a), b, chi2 per degree of freedom)``."""
    x = np.asarray(dts, float)
    y = np.asarray(values, float)
    w = 1.0 / np.asarray(ses, float) ** 2
    A = np.vstack([np.ones_like(x), x]).T
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    a, b = cov @ (A.T @ (w * y))
    dof = x.size - 2
    chi2 = float(np.sum(w * (y - a - b * x) ** 2) / dof) if dof > 0 else float("nan")
    return float(a), float(math.sqrt(cov[0, 0])), float(b), chi2


def fidelity_compare(fast, refs: dict) -> dict:
    """The fast table against the fixed-step tables ``refs`` ({dt: table}), per phase.

    For the mean and the sd of each of ``tau_A .. tau_D``: the value of each table, the
    reference extrapolated to ``dt -> 0`` (a weighted linear fit in ``dt``; Heun's weak
    error in the event times is O(dt)) and the differences in combined standard errors,
    against the finest step and against the extrapolation; the two-sample KS test
    against the finest step.
    """
    dts = sorted(refs)
    fine = dts[0]
    out = {}
    for k in PHASES:
        x = fast[k].dropna().to_numpy()
        mf = moments(x)
        mr = {dt: moments(refs[dt][k].dropna().to_numpy()) for dt in dts}
        row = {"fast": mf, "ref": {f"{dt:g}": mr[dt] for dt in dts}}
        for s in FID_STATS:
            se = "se_" + s
            z_fine = (mf[s] - mr[fine][s]) / math.hypot(mf[se], mr[fine][se])
            row[f"{s}_rel_vs_dt{fine:g}"] = mf[s] / mr[fine][s] - 1
            row[f"{s}_z_vs_dt{fine:g}"] = z_fine
            if len(dts) >= 2:
                a, sea, b, chi2 = extrapolate(dts, [mr[d][s] for d in dts], [mr[d][se] for d in dts])
                row[f"{s}_extrapolated"] = {"value": a, "se": sea, "slope_per_dt": b, "chi2_per_dof": chi2}
                row[f"{s}_rel_vs_extrapolated"] = mf[s] / a - 1
                row[f"{s}_z_vs_extrapolated"] = (mf[s] - a) / math.hypot(mf[se], sea)
        ks = stats.ks_2samp(x, refs[fine][k].dropna().to_numpy())
        row["ks"] = float(ks.statistic)
        row["ks_pvalue"] = float(ks.pvalue)
        zs = [abs(row[f"{s}_z_vs_extrapolated" if len(dts) >= 2 else f"{s}_z_vs_dt{fine:g}"]) for s in FID_STATS]
        row["passed"] = bool(max(zs) < 3.0 and row["ks_pvalue"] > 0.01)
        out[k] = row
    return out


def _lag1(table, k) -> float:
    """Lag-1 autocorrelation of column ``k`` within chains (the standard errors assume independent rows)."""
    x = table[k].to_numpy()
    c = table["chain"].to_numpy()
    same = (c[1:] == c[:-1]) & np.isfinite(x[1:]) & np.isfinite(x[:-1])
    return float(np.corrcoef(x[1:][same], x[:-1][same])[0, 1])


def _cached(w: float, dt: float, n: int, cache: Path | None) -> bool:
    return cache is not None and (cache / f"heun_w{w:g}_dt{dt:g}_n{n}.parquet").exists()


def fidelity(
    n: int, omegas, dts, cache: Path | None, steps: FastSteps | None, seed: int = 2024, log=print, cached_only=False
) -> dict:
    """Fast path against fixed-step Heun at several ``dt`` (and their extrapolation), ``n`` avalanches each.

    ``cached_only``: use only the reference tables already in ``cache`` (at least one per omega).
    """
    out = {"n": n, "dts": list(dts), "steps": asdict(steps or FastSteps()), "omegas": {}}
    for w in omegas:
        use = [dt for dt in dts if _cached(w, dt, n, cache)] if cached_only else list(dts)
        if not use:
            raise SystemExit(f"no cached reference table for omega = {w:g} in {cache}")
        refs = {dt: reference_table(w, dt, n, cache, log) for dt in use}
        run, el = _timed(simulate_fast, omega=w, noise=D0, avalanches=n, seed=seed, steps=steps)
        res = {
            "dts": use,
            "fast_seconds": el,
            "fast_steps_per_avalanche": run.n_steps / n,
            "fast_steps_by_phase_per_avalanche": {k: v / n for k, v in run.metadata["steps_taken"].items()},
            "phases": fidelity_compare(run.avalanches, refs),
            "lag1_autocorrelation_fast": {k: _lag1(run.avalanches, k) for k in PHASES},
        }
        res["passed"] = all(v["passed"] for v in res["phases"].values())
        out["omegas"][f"{w:g}"] = res
    out["passed"] = all(v["passed"] for v in out["omegas"].values())
    return out


def fidelity_table(fid: dict) -> str:
    """Markdown tables of :func:`fidelity`'s result."""
    lines = []
    for w, res in fid["omegas"].items():
        dts = res["dts"]
        fine = f"{min(dts):g}"
        ext = len(dts) >= 2
        lines.append(
            f"\n**omega = {w}**, n = {fid['n']} each; fast path {res['fast_seconds']:.2f} s, "
            f"{res['fast_steps_per_avalanche']:.0f} steps/avalanche\n"
        )
        head = "| phase | stat | fast | " + " | ".join(f"Heun dt={d:g}" for d in dts)
        head += " | dt -> 0 | rel. diff. | z |" if ext else f" | rel. diff. | z (vs dt={fine}) |"
        lines.append(head)
        lines.append("|" + "---|" * (head.count("|") - 1))
        for k, row in res["phases"].items():
            for s in FID_STATS:
                se = "se_" + s
                cells = [k, s, f"{row['fast'][s]:.4f} ± {row['fast'][se]:.4f}"]
                cells += [f"{row['ref'][f'{d:g}'][s]:.4f} ± {row['ref'][f'{d:g}'][se]:.4f}" for d in dts]
                if ext:
                    e = row[f"{s}_extrapolated"]
                    cells += [
                        f"{e['value']:.4f} ± {e['se']:.4f}",
                        f"{row[f'{s}_rel_vs_extrapolated']:+.4f}",
                        f"{row[f'{s}_z_vs_extrapolated']:+.2f}",
                    ]
                else:
                    cells += [f"{row[f'{s}_rel_vs_dt{fine}']:+.4f}", f"{row[f'{s}_z_vs_dt{fine}']:+.2f}"]
                lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
        lines.append(f"| phase | KS vs dt={fine} | p-value | z(mean) vs dt={fine} | z(sd) vs dt={fine} | passed |")
        lines.append("|---|---|---|---|---|---|")
        for k, row in res["phases"].items():
            lines.append(
                f"| {k} | {row['ks']:.4f} | {row['ks_pvalue']:.3f} | {row[f'mean_z_vs_dt{fine}']:+.2f} | "
                f"{row[f'sd_z_vs_dt{fine}']:+.2f} | {row['passed']} |"
            )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes (about a minute)")
    ap.add_argument("--figure", type=Path, help="write the comparison figure (PNG) here")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    ap.add_argument("--no-convergence", action="store_true", help="skip the step-control convergence check")
    ap.add_argument(
        "--fidelity",
        action="store_true",
        help="only the comparison at 1e5 avalanches against fixed-step Heun at several dt (and dt -> 0)",
    )
    ap.add_argument("--n", type=int, default=FID_N, help="--fidelity: avalanches per table (default 1e5)")
    ap.add_argument("--omegas", default=",".join(f"{w:g}" for w in FID_OMEGAS), help="--fidelity: omegas")
    ap.add_argument("--dts", default=",".join(f"{d:g}" for d in FID_DTS), help="--fidelity: Heun steps")
    ap.add_argument("--cache", type=Path, help="--fidelity: directory of reference tables (parquet), reused")
    ap.add_argument("--steps", default="{}", help="--fidelity: FastSteps overrides as JSON")
    ap.add_argument("--reference-only", action="store_true", help="--fidelity: only make the reference tables")
    ap.add_argument("--cached-only", action="store_true", help="--fidelity: only the reference tables in --cache")
    ap.add_argument("--seed", type=int, default=2024, help="--fidelity: seed of the fast-path runs")
    args = ap.parse_args(argv)
    if args.fidelity:
        return main_fidelity(args)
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


def main_fidelity(args) -> int:
    omegas = [float(w) for w in args.omegas.split(",")]
    dts = sorted((float(d) for d in args.dts.split(",")), reverse=True)
    log = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    if args.reference_only:
        for w in omegas:
            for dt in dts:
                reference_table(w, dt, args.n, args.cache, log)
        return 0
    t0 = time.perf_counter()
    steps = FastSteps(**json.loads(args.steps))
    fid = fidelity(args.n, omegas, dts, args.cache, steps, seed=args.seed, log=log, cached_only=args.cached_only)
    fid["wall_seconds"] = time.perf_counter() - t0
    fid["machine"] = {"cores": os.cpu_count(), "numba_threads": numba.config.NUMBA_NUM_THREADS}
    print(fidelity_table(fid), file=sys.stderr)
    text = json.dumps(fid, indent=1, default=float)
    if args.out:
        args.out.write_text(text + "\n")
    print(text)
    return 0 if fid["passed"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
