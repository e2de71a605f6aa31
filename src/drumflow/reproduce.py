"""``drumflow reproduce``: every result and figure of the paper, beside the paper's numbers.

Stages (each with its own progress line, each saved as soon as it is done so an
interruption loses nothing computed): constants, the continuous-flow branch,
critical slowing down, hysteresis under ramps, noisy statistics at
``omega = 3e-4`` (Fig. 3) and ``omega = 4.6e-4`` (Fig. 4(b)). Outputs in ``DIR``:
``fig1.png .. fig4.png`` (and PDF), extra figures, ``results.json`` and ``report.md``.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ._version import __version__
from .io import to_jsonable, write_json_atomic
from .model import DrumModel, ParameterError

__all__ = ["reproduce", "ReproduceResult", "PAPER"]

#: What the paper reports (Benza, Nori & Pla; DESIGN.md section 3).
PAPER = {
    "theta_m": 0.8,
    "theta_r": 0.65,
    "omega_plus": 4.76e-4,
    "omega_minus": 4.66e-4,
    "p": 0.34,
    "flow_exponent": 0.5,
}

FIG3_OMEGA, FIG4B_OMEGA, STATS_NOISE = 3e-4, 4.6e-4, 1e-8


@dataclass
class ReproduceResult:
    """Everything ``reproduce`` computed: ``results`` (JSON-ready) and the files written."""

    out_dir: Path
    results: dict
    files: list[Path] = field(default_factory=list)


def _g(x, spec=".4g") -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def _w(x) -> str:
    """An angular velocity, in the 4.7412e-04 style of the paper's values."""
    return _g(x, ".5e")


def _pm(x, e, spec=".4g") -> str:
    return f"{_g(x, spec)} ± {_g(e, '.2g')}" if e is not None else _g(x, spec)


class _Stages:
    """One line per stage on stderr (a tqdm bar on a terminal)."""

    def __init__(self, names: list[str], enabled: bool):
        self.names = names
        self.bar = None
        self.enabled = enabled
        if enabled and sys.stderr.isatty():
            from tqdm.auto import tqdm

            self.bar = tqdm(total=len(names), unit="stage", dynamic_ncols=True)

    def start(self, name: str) -> float:
        if self.bar is not None:
            self.bar.set_description(name)
        elif self.enabled:
            print(f"[{self.names.index(name) + 1}/{len(self.names)}] {name} ...", file=sys.stderr, flush=True)
        return time.perf_counter()

    def done(self, name: str, t0: float) -> float:
        dt = time.perf_counter() - t0
        if self.bar is not None:
            self.bar.write(f"{name}: {dt:.1f} s")
            self.bar.update(1)
        elif self.enabled:
            print(f"      {name}: done in {dt:.1f} s", file=sys.stderr, flush=True)
        return dt

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _save(fig, out: Path, stem: str, files: list[Path]) -> None:
    for ext in ("png", "pdf"):
        p = out / f"{stem}.{ext}"
        fig.savefig(p, dpi=130 if ext == "png" else None)
        files.append(p)
    import matplotlib.pyplot as plt

    plt.close(fig)


def reproduce(
    out_dir: str | Path = "drumflow-results", quick: bool = False, progress: bool = True, seed: int = 0
) -> ReproduceResult:
    """Run every analysis on the paper's parameters and write figures, ``results.json`` and ``report.md``.

    Parameters
    ----------
    out_dir : path
        Output folder (created if needed).
    quick : bool
        Smaller sizes (for tests; under two minutes).
    progress : bool
        Stage lines / progress bars on stderr.
    seed : int
        Seed of the noisy runs (Fig. 3 uses ``seed``, Fig. 4(b) ``seed + 1``).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from .analysis.hysteresis import analyse_hysteresis
    from .analysis.slowdown import analyse_slowdown
    from .analysis.statistics import analyse_statistics
    from .analysis.steady import analyse_steady
    from .plotting import hysteresis as ph
    from .plotting import slowdown as psd
    from .plotting import statistics as pst
    from .plotting import steady as pss

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"output folder {str(out)!r} cannot be created: {exc.strerror or exc}") from None
    if not out.is_dir():
        raise ParameterError(f"output folder {str(out)!r} is not a folder")
    probe = out / ".drumflow-write-test"
    try:
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ParameterError(f"output folder {str(out)!r} is not writable: {exc.strerror or exc}") from None

    model = DrumModel()
    files: list[Path] = []
    n_stats = 2_000 if quick else 100_000  # the fast path: ~10 s for 1e5 noisy avalanches
    results: dict = {
        "drumflow_version": __version__,
        "options": {
            "out_dir": str(out),
            "quick": quick,
            "seed": seed,
            "command": "drumflow reproduce" + (" --quick" if quick else "") + f" --out {out} --seed {seed}",
        },
        "model": model.params(),
        "paper": PAPER,
        "timings_s": {},
    }
    names = [
        "constants",
        "steady branch",
        "slowing down",
        "hysteresis",
        "statistics (Fig. 3)",
        "statistics (Fig. 4b)",
        "figures and report",
    ]
    st = _Stages(names, progress)

    def checkpoint() -> None:
        write_json_atomic(out / "results.json", results)

    try:
        t = st.start(names[0])
        results["constants"] = model.constants()
        results["timings_s"][names[0]] = st.done(names[0], t)

        t = st.start(names[1])
        steady = analyse_steady(model, quick=quick)
        results["steady"] = steady.to_dict()
        results["timings_s"][names[1]] = st.done(names[1], t)
        checkpoint()

        t = st.start(names[2])
        slow = analyse_slowdown(model, quick=quick)
        results["slowdown"] = slow.to_dict()
        results["timings_s"][names[2]] = st.done(names[2], t)
        checkpoint()

        t = st.start(names[3])
        hyst = analyse_hysteresis(model, quick=quick)
        results["hysteresis"] = hyst.to_dict()
        results["timings_s"][names[3]] = st.done(names[3], t)
        checkpoint()

        t = st.start(names[4])
        s3 = analyse_statistics(
            model, omega=FIG3_OMEGA, noise=STATS_NOISE, avalanches=n_stats, seed=seed, progress=progress
        )
        results["stats_fig3"] = s3.to_dict()
        results["timings_s"][names[4]] = st.done(names[4], t)
        checkpoint()

        t = st.start(names[5])
        p_measured = results["slowdown"].get("p_paper_omega_plus") or PAPER["p"]
        s4 = analyse_statistics(
            model,
            omega=FIG4B_OMEGA,
            noise=STATS_NOISE,
            avalanches=n_stats,
            seed=seed + 1,
            p=PAPER["p"],
            progress=progress,
        )
        results["stats_fig4b"] = s4.to_dict()
        results["stats_fig4b"]["one_plus_one_over_p_measured"] = 1.0 + 1.0 / p_measured
        results["timings_s"][names[5]] = st.done(names[5], t)
        checkpoint()

        t = st.start(names[6])
        from .simulate import simulate

        det = simulate(model, omega=FIG3_OMEGA, avalanches=2).avalanches.iloc[1]
        results["fig2"] = {
            "omega": FIG3_OMEGA,
            **{k: float(det[k]) for k in ("tau_A", "tau_B", "tau_C", "tau_D", "theta_A", "v_peak")},
        }
        _save(ph.plot_fig1(hyst.fig1), out, "fig1", files)
        _save(ph.plot_loop(hyst.fig1), out, "fig1_loop", files)
        _save(ph.plot_rate_dependence(hyst), out, "hysteresis_rate", files)
        _save(pss.plot_friction_loop(model, omega=FIG3_OMEGA), out, "fig2", files)
        _save(pss.plot_bifurcation(steady), out, "bifurcation", files)
        _save(pss.plot_flow_curve(steady), out, "flow_curve", files)
        _save(pst.plot_fig3(s3, deterministic=s3.deterministic), out, "fig3", files)
        fig4 = Figure(figsize=(14, 17), layout="constrained")
        top, bottom = fig4.subfigures(2, 1, height_ratios=[2.2, 1.0])
        psd.plot_slowdown(slow, fig=top)
        pst.plot_fig4b(s4, fig=bottom)
        _save(fig4, out, "fig4", files)
        _save(psd.plot_slowdown(slow), out, "fig4a", files)
        _save(pst.plot_fig4b(s4), out, "fig4b", files)
        results["timings_s"][names[6]] = time.perf_counter() - t
        results["timings_s"]["total"] = sum(v for k, v in results["timings_s"].items() if k != "total")
        results["figures"] = [p.name for p in files]
        checkpoint()
        files.append(out / "results.json")
        report = make_report(results)
        (out / "report.md.tmp").write_text(report)
        (out / "report.md.tmp").replace(out / "report.md")
        files.append(out / "report.md")
        st.done(names[6], t)
    finally:
        st.close()
    return ReproduceResult(out_dir=out, results=to_jsonable(results), files=files)


# ---------------------------------------------------------------------- the report


def _hyst_at_rate(h: dict, rate: float) -> dict | None:
    for row in h.get("summary") or []:
        if row.get("noise") == 0.0 and row.get("rate") is not None and abs(row["rate"] - rate) <= 1e-9 * rate:
            return row
    return None


def _spread_at_rate(h: dict, rate: float) -> dict | None:
    for row in h.get("spreads") or []:
        if row.get("rate") is not None and abs(row["rate"] - rate) <= 1e-9 * rate:
            return row
    return None


def _tolerance_range(h: dict, rate: float | None) -> str:
    """Spread of omega_- at D0 = 0 over solver settings, at the sensitivity-study rate nearest ``rate``."""
    rows = [x for x in h.get("tolerance") or [] if x.get("noise") == 0.0 and x.get("omega_minus") is not None]
    if not rows or rate is None:
        return "n/a"
    near = min({x["rate"] for x in rows}, key=lambda q: abs(math.log(q / rate)))
    w = [x["omega_minus"] for x in rows if x["rate"] == near]
    return f"{min(w):.5e} … {max(w):.5e} over rtol 1e-8…1e-12 and Heun dt at rate {near:.2g}"


def make_report(r: dict) -> str:
    """``report.md`` from ``results``: the side-by-side table and a paragraph per figure.

    Every number comes from ``r`` (computed by the model); the verdicts are computed
    from those numbers, not written in advance.
    """
    c, sd, sl, hy, s3, s4 = (
        r["constants"],
        r["steady"],
        r["slowdown"],
        r["hysteresis"],
        r["stats_fig3"],
        r["stats_fig4b"],
    )
    paper = r["paper"]
    pm = hy.get("paper") or {}
    rate = pm.get("rate")
    row = _hyst_at_rate(hy, rate) if rate else None
    spread = _spread_at_rate(hy, rate) if rate else None
    lim0 = (hy.get("limits") or {}).get("0.0", {})
    lim_plus = lim0.get("plus") or {}
    lim_minus = lim0.get("minus_sqrt") or lim0.get("minus") or {}
    tail = s4["tail"]
    tac = s3["tau_A_check"]
    p_fit = sl["p_paper_omega_plus"]
    one_plus = 1 + 1 / paper["p"]

    lines = [
        "# drumflow: the paper reproduced",
        "",
        f"drumflow {r['drumflow_version']}, `{r['options']['command']}`, model {r['model']}. "
        f"Total time {r['timings_s'].get('total', float('nan')):.0f} s. All numbers below are computed by the model "
        "(`results.json` has every one, with its inputs); ± are standard errors (fits: covariance; means: s/√n).",
        "",
        "| quantity | paper | drumflow | note |",
        "|---|---|---|---|",
        f"| θ_m | ≈ {paper['theta_m']} | {c['theta_m']:.6f} | arctan α |",
        f"| θ_r | ≈ {paper['theta_r']} | {c['theta_r']:.6f} | arctan(α(2√c − 1)/c) |",
        f"| ω_+ (D0 = 0) | {paper['omega_plus']:.2e} (rate not given) | {_w(row and row['omega_plus'])} at rate {_g(rate, '.2g')} "
        f"(offsets: {_w(row and row['omega_plus_min'])} … {_w(row and row['omega_plus_max'])}) | spread over start offsets "
        f"{_g(spread and spread['spread'], '.2g')} ≈ rate × period; rate → 0: {_pm(lim_plus.get('omega0'), lim_plus.get('omega0_err'), '.5e')}; "
        f"residual to paper {_g(pm.get('residual_plus'), '.2g')} |",
        f"| ω_− (D0 = 0) | {paper['omega_minus']:.2e} | {_w(row and row['omega_minus'])} at the same rate | set by a delayed loss of "
        f"stability past the Hopf point; solver sensitivity {_tolerance_range(hy, rate)}; rate → 0: "
        f"{_pm(lim_minus.get('omega0'), lim_minus.get('omega0_err'), '.5e')}; residual {_g(pm.get('residual_minus'), '.2g')} |",
        f"| p in τ_D ~ (ω_+ − ω)^−p | {paper['p']} | {_pm(p_fit, sl['p_paper_omega_plus_stderr'])} | paper's ω_+ = 4.76e-4, 20 ω in "
        f"[3e-4, 4.73e-4]; close to the true end the best law (AIC) is **{sl['best_law']}**, "
        f"τ_D = −a ln(ω_c − ω) + b with a = {_pm(sl['log_coefficient'], sl['log_coefficient_stderr'])} |",
        f"| τ_D tail exponent at ω = 4.6e-4, D0 = 1e-8 | N ~ τ_D^−p, p = {paper['p']} | α = {_pm(tail['alpha'], tail.get('sigma'))} "
        f"(x_min = {_g(tail['xmin'])}) | the paper's argument gives 1 + 1/p = {one_plus:.3g}; KS {'rejects' if tail.get('ks_rejects') else 'accepts'} "
        f"the power law; R(lognormal) = {_g(tail['R_lognormal'], '.3g')} (p = {_g(tail['p_lognormal'], '.2g')}), "
        f"R(exponential) = {_g(tail['R_exponential'], '.3g')} (p = {_g(tail['p_exponential'], '.2g')}) |",
        f"| flow exponent x, v − v_r ~ (θ − θ_r)^x | {paper['flow_exponent']} | {_pm(sd['flow_exponent'], sd['flow_exponent_stderr'], '.5f')} | "
        "fit for θ − θ_r in [1e-6, 1e-3]; → 1/2 as the window shrinks |",
        f"| ⟨τ_A⟩ at ω = 3e-4, D0 = 1e-8 | (θ_m − θ_r)/ω = {tac['paper']:.2f} | {_pm(tac['measured_mean'], tac['measured_sem'], '.2f')} | "
        f"off by {100 * tac['paper_rel_dev']:.1f}% ({tac['paper_z']:.0f} σ): the pile stops at ⟨θ_A⟩ = {tac['theta_A_mean']:.5f}, "
        f"not θ_r; (θ_m − ⟨θ_A⟩)/ω = {tac['stop_angle']:.2f} agrees ({tac['stop_angle_z']:.1f} σ) |",
        f"| stability change of the steady branch | — | ω_H = {sd['omega_hopf']:.7e} | Hopf, first Lyapunov coefficient "
        f"{sd['lyapunov_coefficient']:.3g}: **{sd['hopf_kind']}**; {sd['omega_r_minus_hopf']:.3g} below ρ v_r tan θ_r |",
        f"| end of the intermittent regime ω_c | — | {sl['omega_c']:.11e} | largest fixed ω at which an avalanche from stick at θ_m "
        f"stops (bracket width {sl['omega_c_rel_width']:.1g} rel.); bistable with the stable branch on "
        f"[ω_H, ω_c], width {sd['coexistence_width']:.3g} |",
        f"| paper's bound ρ v_r tan θ_r | intermittent for ω ≪ this | {c['omega_r']:.7e} | ω_c lies "
        f"{'below' if sl['omega_c'] < c['omega_r'] else 'above'} it: at ω = ρ v_r tan θ_r the flow is "
        f"{'continuous' if not sl.get('omega_r_stops') else 'intermittent'} |",
        f"| paper's bound ρ v_m tan θ_m | continuous above | {c['omega_m']:.7e} | a loose bound: continuous flow is the only state "
        f"from ω_c = {_w(sl['omega_c'])} on |",
        "",
    ]

    # ------------------------------------------------------------------ paragraphs
    agrees_plus = row is not None and abs(row["omega_plus"] - paper["omega_plus"]) < 0.5 * abs(
        paper["omega_plus"] - paper["omega_minus"]
    )
    lines += [
        "## Fig. 1 — hysteresis under a ramp (`fig1.png`, `fig1_loop.png`, `hysteresis_rate.png`)",
        "",
        f"Ramping ω from 4.5e-4 to 4.9e-4 and back at D0 = 0 reproduces the paper's picture: periodic avalanches whose "
        f"period grows towards the transition, continuous flow above ω_+, and a return to avalanches at ω_− < ω_+. "
        f"No rate reproduces both of the paper's values: the best match (rate {_g(rate, '.2g')}) gives ω_+ = "
        f"{_w(row and row['omega_plus'])} and ω_− = {_w(row and row['omega_minus'])} (residuals {_g(pm.get('residual_plus'), '.2g')}, "
        f"{_g(pm.get('residual_minus'), '.2g')}); ω_+ {'is' if agrees_plus else 'is not'} within half the paper's loop width of "
        f"4.76e-4. At D0 = 0 every avalanche starts from the same state, so ω_+ is set by the first onset past a "
        f"threshold just below ω_c = {_w(sl['omega_c'])}: it tends to ω_c as the rate goes to 0 "
        f"({_pm(lim_plus.get('omega0'), lim_plus.get('omega0_err'), '.5e')}) and scatters by about rate × period with the "
        f"start offset. ω_− is set by the slow passage through the subcritical Hopf point ω_H = {_w(sd['omega_hopf'])}: the "
        "continuous flow stays on the now unstable branch until the smallest perturbation present has grown (round-off "
        "and solver error at D0 = 0, which is why ω_− moves with the tolerance, see `results.json` → hysteresis → "
        "tolerance). " + _noise_sentence(hy),
        "",
        "## Fig. 2(a) — the friction loop (`fig2.png`)",
        "",
        f"One deterministic avalanche at ω = 3e-4 drawn on F(v): loading A→B on v = 0 (static friction), the jump B→C to "
        f"the rising branch (v_peak = {r['fig2']['v_peak']:.5f}), "
        f"the slow decrease C→D along it and the final decrease D→A from the fold (v_r = {c['v_r']:.4f}). The shape is the "
        f"paper's schematic. The bifurcation diagram (`bifurcation.png`) adds what the paper only sketches: the steady branch "
        f"loses stability at a subcritical Hopf point, {sd['omega_r_minus_hopf']:.3g} below the paper's bound ρ v_r tan θ_r, "
        f"an unstable cycle separates the two attractors, and the avalanche cycle ends at ω_c, also below that bound.",
        "",
        "## Fig. 3 — phase statistics at ω = 3e-4, D0 = 1e-8 (`fig3.png`)",
        "",
        f"{s3['n_avalanches']} avalanches. Means (± s.e.m.): τ_A = {_pm(s3['tau_A']['mean'], s3['tau_A'].get('sem'), '.5g')}, "
        f"τ_B = {_pm(s3['tau_B']['mean'], s3['tau_B'].get('sem'), '.5g')}, τ_C = {_pm(s3['tau_C']['mean'], s3['tau_C'].get('sem'), '.5g')}, "
        f"τ_D = {_pm(s3['tau_D']['mean'], s3['tau_D'].get('sem'), '.5g')}; the noise-free values are "
        + ", ".join(f"{k} = {v:.5g}" for k, v in (s3.get("deterministic") or {}).items() if k.startswith("tau"))
        + ". Relative widths std/mean: "
        + ", ".join(f"{k} {100 * s3[k]['std'] / s3[k]['mean']:.2g}%" for k in ("tau_A", "tau_B", "tau_C", "tau_D"))
        + ": at D0 = 1e-8 the distributions are narrow and centred on the noise-free values (the paper shows broad ones but "
        "gives no numbers to compare). The loading time is the first passage of θ (Brownian motion with drift ω) from θ_A "
        "to θ_m, whose mean is (θ_m − θ_A)/ω, not the (θ_m − θ_r)/ω of the paper's caption (table).",
        "",
        "## Fig. 4 — critical slowing down and the τ_D distribution (`fig4.png`, `fig4a.png`, `fig4b.png`)",
        "",
        f"(a) On the paper's window the paper's law with ω_+ = 4.76e-4 fits with p = {_pm(p_fit, sl['p_paper_omega_plus_stderr'])} "
        f"(paper 0.34); with ω_+ free on the window it gives ω_+ = {_w(sl['window_omega_plus_fitted'])}, a fake end above the true "
        f"one, ω_c = {sl['omega_c']:.10e}. Close to ω_c (distances down to 1e-12 ω_c) AIC prefers the **{sl['best_law']}** law "
        f"(AIC: paper power law {sl['aic_power_law_paper']:.0f}, fitted power law {sl['aic_power_law_fitted']:.0f}, logarithmic "
        f"{sl['aic_logarithmic']:.0f}); the fitted power law needs p = {sl['p_fitted']:.3g}, an exponent going to zero, which is "
        "the signature of a logarithm. The coefficient of the logarithm drifts slowly because the orbit follows the repelling "
        "branch of the slow manifold (a canard) whose repulsion rate grows along it; a law built on that rate fits better "
        f"still (AIC {sl.get('aic_canard', float('nan')):.0f}). τ_C does not diverge (→ {sl['tau_C_near_end']['nearest']:.4g}).",
        "",
        f"(b) At ω = 4.6e-4, D0 = 1e-8 ({s4['n_avalanches']} avalanches) the τ_D distribution has a long tail, but not the "
        f"paper's N ~ τ_D^−{paper['p']}: the best power law from x_min = {_g(tail['xmin'])} has α = {_pm(tail['alpha'], tail.get('sigma'))}, "
        f"the KS test {'rejects' if tail.get('ks_rejects') else 'does not reject'} it, and the paper's own argument would give "
        f"1 + 1/p = {one_plus:.3g} (with the measured p: {s4['one_plus_one_over_p_measured']:.3g}). "
        f"Likelihood ratios against lognormal R = {_g(tail['R_lognormal'], '.3g')} (p = {_g(tail['p_lognormal'], '.2g')}) and "
        f"exponential R = {_g(tail['R_exponential'], '.3g')} (p = {_g(tail['p_exponential'], '.2g')}) (R > 0 favours the power law); "
        f"verdict: {tail.get('verdict', 'n/a')}. The fitted exponent also depends on x_min (`results.json` → stats_fig4b → "
        "tail_scan), which a true power law would not.",
        "",
        "## What holds and what does not",
        "",
    ]
    holds, fails = _verdicts(r, row)
    lines += ["- Holds: " + "; ".join(holds) + "." if holds else "- Holds: none of the checked claims.", ""]
    lines += [
        "- Does not hold: " + "; ".join(fails) + "." if fails else "- Does not hold: none of the checked claims.",
        "",
    ]
    return "\n".join(lines)


def _noise_sentence(hy: dict) -> str:
    """How the loop width omega_+ - omega_- changes with the noise, at the rates run with noise."""
    rows = [x for x in hy.get("summary") or [] if x.get("omega_plus") is not None and x.get("omega_minus") is not None]
    by_rate: dict[float, dict[float, float]] = {}
    for x in rows:
        by_rate.setdefault(x["rate"], {})[x["noise"]] = x["omega_plus"] - x["omega_minus"]
    parts = []
    for rate, widths in sorted(by_rate.items()):
        if 0.0 in widths and len(widths) > 1:
            parts.append(f"rate {rate:.2g}: " + ", ".join(f"D0 = {n:.2g}: {w:.3g}" for n, w in sorted(widths.items())))
    if not parts:
        return "No rate was run both with and without noise, so the effect of noise on the loop is not measured here."
    shrinks = all(
        all(w < widths[0.0] for n, w in widths.items() if n > 0)
        for widths in by_rate.values()
        if 0.0 in widths and len(widths) > 1
    )
    verdict = (
        "noise reduces the hysteresis, as the paper says" if shrinks else "noise does not reduce the loop at every rate"
    )
    return f"Loop width ω_+ − ω_− ({'; '.join(parts)}): {verdict}."


def _verdicts(r: dict, row: dict | None) -> tuple[list[str], list[str]]:
    """Each claim of the paper checked against the computed numbers."""
    c, sd, sl, s3, s4, paper = r["constants"], r["steady"], r["slowdown"], r["stats_fig3"], r["stats_fig4b"], r["paper"]
    holds: list[str] = []
    fails: list[str] = []

    def check(ok: bool, text_ok: str, text_fail: str) -> None:
        (holds if ok else fails).append(text_ok if ok else text_fail)

    check(
        abs(c["theta_m"] - paper["theta_m"]) < 0.05,
        f"θ_m ≈ 0.8 ({c['theta_m']:.4f})",
        f"θ_m ≈ 0.8 ({c['theta_m']:.4f})",
    )
    check(
        abs(c["theta_r"] - paper["theta_r"]) < 0.05,
        f"θ_r ≈ 0.65 ({c['theta_r']:.4f})",
        f"θ_r ≈ 0.65 ({c['theta_r']:.4f})",
    )
    hy = r["hysteresis"].get("fig1", {})
    check(
        bool(hy.get("became_continuous"))
        and bool(hy.get("stopped"))
        and (row is None or row["omega_minus"] < row["omega_plus"]),
        "hysteresis between intermittent and continuous flow under a ramp (ω_− < ω_+)",
        "hysteresis under a ramp (the ramp did not show both transitions)",
    )
    pw = sl["window_fits"]["power_law_paper"]["params"]["p"] if "window_fits" in sl else sl["p_paper_omega_plus"]
    se = sl["p_paper_omega_plus_stderr"]
    check(
        abs(pw - paper["p"]) < 0.05 * paper["p"],
        f"p ≈ 0.34 on the paper's window with the paper's ω_+ ({pw:.3f} ± {se:.1g})",
        f"p ≈ 0.34 on the paper's window ({pw:.3f} ± {se:.1g})",
    )
    check(
        sl["best_law"] != "logarithmic",
        "a power-law divergence of τ_D at the end of the intermittent regime",
        f"a power-law divergence of τ_D at the true end ω_c: the data close to it prefer the {sl['best_law']} law (AIC)",
    )
    x, xe = sd["flow_exponent"], sd["flow_exponent_stderr"]
    check(
        abs(x - 0.5) < 0.01,
        f"the flow exponent 1/2 of Eq. 7 ({x:.4f})",
        f"the flow exponent 1/2 of Eq. 7 ({x:.4f} ± {xe:.1g})",
    )
    tac = s3["tau_A_check"]
    check(
        abs(tac["paper_z"]) < 3,
        "⟨τ_A⟩ = (θ_m − θ_r)/ω",
        f"⟨τ_A⟩ = (θ_m − θ_r)/ω ({tac['measured_mean']:.1f} measured, {tac['paper']:.1f} claimed: the pile stops at θ_A ≠ θ_r)",
    )
    check(
        sl["omega_c"] >= c["omega_r"],
        "avalanches stop for every ω below ρ v_r tan θ_r",
        f"avalanches surely stop below ρ v_r tan θ_r = {c['omega_r']:.5e}: they stop only below ω_c = {sl['omega_c']:.5e}",
    )
    t = s4["tail"]
    alpha = t.get("alpha")
    if alpha is not None:
        z = abs(alpha - paper["p"]) / (t.get("sigma") or float("inf"))
        check(
            z < 3,
            f"N(τ_D) ~ τ_D^−p (α = {alpha:.3g})",
            f"N(τ_D) ~ τ_D^−0.34 (the best power law has α = {alpha:.3g} ± {t.get('sigma') or float('nan'):.2g})",
        )
    pm = r["hysteresis"].get("paper") or {}
    if pm.get("residual_plus") is not None:
        ok = abs(pm["residual_plus"]) < 2e-7 and abs(pm["residual_minus"]) < 2e-7
        check(
            ok,
            "one ramp rate gives both ω_+ = 4.76e-4 and ω_− = 4.66e-4 at D0 = 0",
            "one ramp rate giving both ω_+ = 4.76e-4 and ω_− = 4.66e-4 at D0 = 0 "
            f"(best: residuals {pm['residual_plus']:.2g}, {pm['residual_minus']:.2g})",
        )
    return holds, fails
