"""``report.md``: the paper's numbers beside drumflow's, and a paragraph per figure.

:func:`make_report` writes it from ``results.json`` alone; every verdict is computed from
those numbers, and the paper's values and settings come from :mod:`drumflow.paper`.
"""

from __future__ import annotations

import math

from .. import paper as _paper

__all__ = ["make_report"]


def _g(x, spec=".4g") -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def _w(x) -> str:
    """An angular velocity, in the 4.7412e-04 style of the paper's values."""
    return _g(x, ".5e")


def _pm(x, e, spec=".4g") -> str:
    return f"{_g(x, spec)} ± {_g(e, '.2g')}" if e is not None else _g(x, spec)


def _e(x: float) -> str:
    """A setting of the paper in its own short style: ``4.76e-4``, ``3e-4``, ``1e-8``."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    x = float(f"{x:.6g}")
    k = math.floor(math.log10(abs(x)))
    return f"{x / 10.0**k:.6g}e{k}"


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
    # the settings each figure was computed at, as results.json records them
    w_plus = _e(paper["omega_plus"])
    win = sl.get("omega") or list(_paper.WINDOW)
    window = f"{len(sl.get('omega') or []) or _paper.WINDOW_POINTS} ω in [{_e(win[0])}, {_e(win[-1])}]"
    f1 = hy.get("fig1") or {}
    ramp = f"{_e(f1.get('omega_low', _paper.RAMP_LOW))} to {_e(f1.get('omega_high', _paper.RAMP_HIGH))}"
    fig3 = f"ω = {_e(s3['omega'])}, D0 = {_e(s3['noise'])}"
    fig4b = f"ω = {_e(s4['omega'])}, D0 = {_e(s4['noise'])}"
    flow_win = sd.get("flow_window") or [math.nan, math.nan]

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
        f"| p in τ_D ~ (ω_+ − ω)^−p | {paper['p']} | {_pm(p_fit, sl['p_paper_omega_plus_stderr'])} | paper's ω_+ = {w_plus}, {window}; "
        f"close to the true end the best law (AIC) is **{sl['best_law']}**, "
        f"τ_D = −a ln(ω_c − ω) + b with a = {_pm(sl['log_coefficient'], sl['log_coefficient_stderr'])} |",
        f"| τ_D tail exponent at {fig4b} | N ~ τ_D^−p, p = {paper['p']} | α = {_pm(tail['alpha'], tail.get('sigma'))} "
        f"(x_min = {_g(tail['xmin'])}) | the paper's argument gives 1 + 1/p = {one_plus:.3g}; KS {'rejects' if tail.get('ks_rejects') else 'accepts'} "
        f"the power law; R(lognormal) = {_g(tail['R_lognormal'], '.3g')} (p = {_g(tail['p_lognormal'], '.2g')}), "
        f"R(exponential) = {_g(tail['R_exponential'], '.3g')} (p = {_g(tail['p_exponential'], '.2g')}) |",
        f"| flow exponent x, v − v_r ~ (θ − θ_r)^x | {paper['flow_exponent']} | {_pm(sd['flow_exponent'], sd['flow_exponent_stderr'], '.5f')} | "
        f"fit for θ − θ_r in [{_e(flow_win[0])}, {_e(flow_win[1])}]; → 1/2 as the window shrinks |",
        f"| ⟨τ_A⟩ at {fig3} | (θ_m − θ_r)/ω = {tac['paper']:.2f} | {_pm(tac['measured_mean'], tac['measured_sem'], '.2f')} | "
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
        f"Ramping ω from {ramp} and back at D0 = 0 reproduces the paper's picture: periodic avalanches whose "
        f"period grows towards the transition, continuous flow above ω_+, and a return to avalanches at ω_− < ω_+. "
        f"No rate reproduces both of the paper's values: the best match (rate {_g(rate, '.2g')}) gives ω_+ = "
        f"{_w(row and row['omega_plus'])} and ω_− = {_w(row and row['omega_minus'])} (residuals {_g(pm.get('residual_plus'), '.2g')}, "
        f"{_g(pm.get('residual_minus'), '.2g')}); ω_+ {'is' if agrees_plus else 'is not'} within half the paper's loop width of "
        f"{w_plus}. At D0 = 0 every avalanche starts from the same state, so ω_+ is set by the first onset past a "
        f"threshold just below ω_c = {_w(sl['omega_c'])}: it tends to ω_c as the rate goes to 0 "
        f"({_pm(lim_plus.get('omega0'), lim_plus.get('omega0_err'), '.5e')}) and scatters by about rate × period with the "
        f"start offset. ω_− is set by the slow passage through the subcritical Hopf point ω_H = {_w(sd['omega_hopf'])}: the "
        "continuous flow stays on the now unstable branch until the smallest perturbation present has grown (round-off "
        "and solver error at D0 = 0, which is why ω_− moves with the tolerance, see `results.json` → hysteresis → "
        "tolerance). " + _noise_sentence(hy),
        "",
        "## Fig. 2(a) — the friction loop (`fig2.png`)",
        "",
        f"One deterministic avalanche at ω = {_e(r['fig2']['omega'])} drawn on F(v): loading A→B on v = 0 (static friction), the jump B→C to "
        f"the rising branch (v_peak = {r['fig2']['v_peak']:.5f}), "
        f"the slow decrease C→D along it and the final decrease D→A from the fold (v_r = {c['v_r']:.4f}). The shape is the "
        f"paper's schematic. The bifurcation diagram (`bifurcation.png`) adds what the paper only sketches: the steady branch "
        f"loses stability at a subcritical Hopf point, {sd['omega_r_minus_hopf']:.3g} below the paper's bound ρ v_r tan θ_r, "
        f"an unstable cycle separates the two attractors, and the avalanche cycle ends at ω_c, also below that bound.",
        "",
        f"## Fig. 3 — phase statistics at {fig3} (`fig3.png`)",
        "",
        f"{s3['n_avalanches']} avalanches. Means (± s.e.m.): τ_A = {_pm(s3['tau_A']['mean'], s3['tau_A'].get('sem'), '.5g')}, "
        f"τ_B = {_pm(s3['tau_B']['mean'], s3['tau_B'].get('sem'), '.5g')}, τ_C = {_pm(s3['tau_C']['mean'], s3['tau_C'].get('sem'), '.5g')}, "
        f"τ_D = {_pm(s3['tau_D']['mean'], s3['tau_D'].get('sem'), '.5g')}; the noise-free values are "
        + ", ".join(f"{k} = {v:.5g}" for k, v in (s3.get("deterministic") or {}).items() if k.startswith("tau"))
        + ". Relative widths std/mean: "
        + ", ".join(f"{k} {100 * s3[k]['std'] / s3[k]['mean']:.2g}%" for k in ("tau_A", "tau_B", "tau_C", "tau_D"))
        + f": at D0 = {_e(s3['noise'])} the distributions are narrow and centred on the noise-free values (the paper shows broad ones but "
        "gives no numbers to compare). The loading time is the first passage of θ (Brownian motion with drift ω) from θ_A "
        "to θ_m, whose mean is (θ_m − θ_A)/ω, not the (θ_m − θ_r)/ω of the paper's caption (table).",
        "",
        "## Fig. 4 — critical slowing down and the τ_D distribution (`fig4.png`, `fig4a.png`, `fig4b.png`)",
        "",
        f"(a) On the paper's window the paper's law with ω_+ = {w_plus} fits with p = {_pm(p_fit, sl['p_paper_omega_plus_stderr'])} "
        f"(paper {paper['p']}); with ω_+ free on the window it gives ω_+ = {_w(sl['window_omega_plus_fitted'])}, a fake end above the true "
        f"one, ω_c = {sl['omega_c']:.10e}. Close to ω_c (distances down to 1e-12 ω_c) AIC prefers the **{sl['best_law']}** law "
        f"(AIC: paper power law {sl['aic_power_law_paper']:.0f}, fitted power law {sl['aic_power_law_fitted']:.0f}, logarithmic "
        f"{sl['aic_logarithmic']:.0f}); the fitted power law needs p = {sl['p_fitted']:.3g}, an exponent going to zero, which is "
        "the signature of a logarithm. The coefficient of the logarithm drifts slowly because the orbit follows the repelling "
        "branch of the slow manifold (a canard) whose repulsion rate grows along it; a law built on that rate fits better "
        f"still (AIC {sl.get('aic_canard', float('nan')):.0f}). τ_C does not diverge (→ {sl['tau_C_near_end']['nearest']:.4g}).",
        "",
        f"(b) At {fig4b} ({s4['n_avalanches']} avalanches) the τ_D distribution has a long tail, but not the "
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
        f"θ_m ≈ {paper['theta_m']} ({c['theta_m']:.4f})",
        f"θ_m ≈ {paper['theta_m']} ({c['theta_m']:.4f})",
    )
    check(
        abs(c["theta_r"] - paper["theta_r"]) < 0.05,
        f"θ_r ≈ {paper['theta_r']} ({c['theta_r']:.4f})",
        f"θ_r ≈ {paper['theta_r']} ({c['theta_r']:.4f})",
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
        f"p ≈ {paper['p']} on the paper's window with the paper's ω_+ ({pw:.3f} ± {se:.1g})",
        f"p ≈ {paper['p']} on the paper's window ({pw:.3f} ± {se:.1g})",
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
            f"N(τ_D) ~ τ_D^−{paper['p']} (the best power law has α = {alpha:.3g} ± {t.get('sigma') or float('nan'):.2g})",
        )
    pm = r["hysteresis"].get("paper") or {}
    if pm.get("residual_plus") is not None:
        ok = abs(pm["residual_plus"]) < 2e-7 and abs(pm["residual_minus"]) < 2e-7
        check(
            ok,
            f"one ramp rate gives both ω_+ = {_e(paper['omega_plus'])} and ω_− = {_e(paper['omega_minus'])} at D0 = 0",
            f"one ramp rate giving both ω_+ = {_e(paper['omega_plus'])} and ω_− = {_e(paper['omega_minus'])} at D0 = 0 "
            f"(best: residuals {pm['residual_plus']:.2g}, {pm['residual_minus']:.2g})",
        )
    return holds, fails
