"""Stage ``slowing down``: critical slowing down of tau_D (Fig. 4(a)) and both ends of the intermittent regime.

``results.json`` → slowdown is :func:`drumflow.analysis.slowdown.analyse_slowdown` without
its deprecated aliases, with :func:`drumflow.analysis.creep.omega_creep` (the slow-drive
end of the regime) merged in. Figure ``fig4a``; the table's rows of p, omega_c, omega_creep
and the paper's two bounds on omega (set against omega_c); panel (a) of the section of Fig. 4.
"""

from __future__ import annotations

from ...plotting.slowdown import LAW_NAMES
from ..markdown import aic_ranking
from ..numbers import format_omega, format_or_na, format_plain_pm, format_pm, format_setting
from . import Context, Row, Section

TITLE = "slowing down"
KEYS = ("slowdown",)

#: Deprecated aliases in the analysis's dictionary, kept there for the command line but left
#: out of ``results.json``, where every name says which number it is.
ALIASES = (
    "p_fitted",
    "p_fitted_stderr",
    "omega_plus_fitted",
    "omega_plus_fitted_stderr",
    "omega_plus_fitted_minus_omega_c",
    "p_fitted_data",
)


def run(ctx: Context) -> None:
    """``results["slowdown"]``: the fits of tau_D on the paper's window and close to omega_c, omega_c and omega_creep."""
    from ...analysis.creep import omega_creep
    from ...analysis.slowdown import analyse_slowdown

    slow = analyse_slowdown(ctx.model, quick=ctx.quick)
    d = {k: v for k, v in slow.to_dict().items() if k not in ALIASES}
    d.update(omega_creep(ctx.model).to_dict())  # the other end of the intermittent regime
    ctx.results["slowdown"] = d
    ctx.objects["slowdown"] = slow


def figures(ctx: Context) -> dict:
    """``fig4a``: Fig. 4 as its two panels, each a figure of its own (panel (b) is :mod:`.fig4b`'s)."""
    from ...plotting import slowdown as psd

    return {"fig4a": psd.plot_slowdown(ctx.objects["slowdown"])}


def rows(results: dict) -> list[Row]:
    """p beside the paper's, omega_c and omega_creep (the paper gives neither), and the paper's bounds on omega."""
    c, sl = results["constants"], results["slowdown"]
    rank = aic_ranking(sl)
    best = rank[0][0] if rank else None
    unc = ("slowdown", "omega_c_uncertainty")

    def p(t) -> str:
        return (
            f"| p in τ_D ~ (ω_+ − ω)^−p | {t(('paper', 'p'), 'g')} | {t(('slowdown', 'p_paper_omega_plus'), '.4g')} ± "
            f"{t(('slowdown', 'p_paper_omega_plus_stderr'), '.2g')} | the paper's law with its ω_+ = "
            f"{t(('slowdown', 'omega_plus_paper'), 'e')}, on {t(('derived', 'window_points'), 'd')} ω in "
            f"[{t(('slowdown', 'omega', 0), 'e')}, {t(('slowdown', 'omega', -1), 'e')}]; close to the true end (AIC, n = "
            f"{t(('slowdown', 'aic_n'), 'd')} points: "
            + ", ".join(f"{LAW_NAMES[k]} {t(('slowdown', f'aic_{k}'), '.0f')}" for k, _ in rank)
            + f") the best law is the **{LAW_NAMES.get(best, 'n/a')}** law; the logarithm τ_D = −a ln(ω_c − ω) + b has "
            f"a = {t(('slowdown', 'log_coefficient'), '.4g')} ± {t(('slowdown', 'log_coefficient_stderr'), '.2g')} |"
        )

    def omega_c(t) -> str:
        return (
            f"| end of the intermittent regime ω_c | — | {t(('slowdown', 'omega_c'), unc=unc)} ± "
            f"{t(unc, 'u')} | largest fixed ω at which an avalanche from stick at θ_m stops; ± is the change "
            f"between solver tolerances {t(('slowdown', 'omega_c_rtol'), 'e')} and "
            f"{t(('slowdown', 'omega_c_fine_rtol'), 'e')} (bisection bracket {t(('slowdown', 'omega_c_rel_width'), '.1g')} "
            f"relative); the same value in `drumflow steady`, `ramp` and `slowdown`; bistable with the stable branch on "
            f"[ω_H, ω_c], width {t(('steady', 'coexistence_width'), '.3g')} |"
        )

    def omega_creep(t) -> str:
        unc_creep = ("slowdown", "omega_creep_uncertainty")
        return (
            f"| slow-drive end of the intermittent regime ω_creep | — (intermittent for ω ≪ ρ v_r tan θ_r) | "
            f"{t(('slowdown', 'omega_creep'), unc=unc_creep)} ± {t(unc_creep, 'u')} | below it the noise-free pile never "
            f"avalanches: every slip from θ_m is a micro-slip and it creeps; the normal form at onset gives "
            f"{t(('slowdown', 'omega_creep_estimate'), '.5e')} (leading order in ρ, `docs/theory/creep.md`) |"
        )

    def bound_r(t) -> str:
        return (
            f"| paper's bound ρ v_r tan θ_r | intermittent for ω ≪ this | {t(('constants', 'omega_r'), '.7e')} | ω_c lies "
            f"{'below' if sl['omega_c'] < c['omega_r'] else 'above'} it: at ω = ρ v_r tan θ_r the flow is "
            f"{'continuous' if not sl.get('omega_r_stops') else 'intermittent'} |"
        )

    def bound_m(t) -> str:
        return (
            f"| paper's bound ρ v_m tan θ_m | continuous above | {t(('constants', 'omega_m'), '.7e')} | a loose bound: "
            f"continuous flow is the only state from ω_c = {t(('slowdown', 'omega_c'), unc=unc)} on |"
        )

    out = [Row("p in τ_D", p), Row("end of the intermittent regime ω_c", omega_c)]
    if sl.get("omega_creep") is not None:
        out.append(Row("slow-drive end of the intermittent regime ω_creep", omega_creep))
    return [*out, Row("paper's bound ρ v_r tan θ_r", bound_r), Row("paper's bound ρ v_m tan θ_m", bound_m)]


def section(results: dict) -> Section:
    """Fig. 4, panel (a): the paper's law on its window, and the laws close to the true end omega_c."""
    sl, paper = results["slowdown"], results["paper"]
    rank = aic_ranking(sl)
    best = rank[0][0] if rank else None
    aic_n = sl.get("aic_n", sl.get("n_selected"))
    wc_txt = format_pm(sl["omega_c"], sl.get("omega_c_uncertainty"))
    return Section(
        "Fig. 4",
        "Fig. 4 — critical slowing down and the τ_D distribution (`fig4a.png`, `fig4b.png`)",
        (
            f"(a) On the paper's window the paper's law with ω_+ = {format_setting(paper['omega_plus'])} fits with p = "
            f"{format_plain_pm(sl['p_paper_omega_plus'], sl['p_paper_omega_plus_stderr'])} "
            f"(paper {paper['p']}). The same law with ω_+ free, fitted on the paper's window (the *window power law*), "
            f"gives p = {format_plain_pm(sl.get('window_p_fitted'), sl.get('window_p_fitted_stderr'))} and ω_+ = "
            f"{format_omega(sl['window_omega_plus_fitted'])}, a fake end above the true one, ω_c = {wc_txt}. Close to "
            f"ω_c (distances down to 1e-12 ω_c; the n = {aic_n} points with ω_c − ω ≤ "
            f"{format_or_na(sl.get('select_max_distance'), 'g')} ω_c) the laws rank by AIC (n = {aic_n}, smaller is "
            f"better) as {_ranking_words(sl, rank)}: the best is the **{LAW_NAMES.get(best, 'n/a')}** law. The "
            f"*near-end power law*, the same law with its end ω_e fitted on those points, needs p = "
            f"{format_plain_pm(sl.get('near_end_p'), sl.get('near_end_p_stderr'))}, "
            "an exponent going to zero, which is the signature of a logarithm. A logarithm τ_D = −a ln(ω_c − ω) + b with "
            f"one coefficient (a = {format_plain_pm(sl.get('log_coefficient'), sl.get('log_coefficient_stderr'))}) is "
            "only an approximation: the coefficient drifts slowly, because the orbit follows the repelling branch of the "
            "slow manifold (a canard) whose repulsion rate grows along it. The canard law is built on that rate (the exit "
            "time from the canard, with two fitted constants like the logarithm's) and follows the drift"
            f"{_canard_words(rank)}. τ_C does not diverge (→ {sl['tau_C_near_end']['nearest']:.4g}).",
        ),
    )


def _ranking_words(sl: dict, rank: list[tuple[str, float]]) -> str:
    """``canard -805 (k = 2), logarithmic -520 (k = 2), ...``: the laws by AIC, best first, with their parameters."""
    ks = {**(sl.get("aic_k") or {}), "canard": sl.get("aic_canard_k")}
    return ", ".join(
        f"{LAW_NAMES[law]} {a:.0f}" + (f" (k = {ks[law]})" if ks.get(law) is not None else "") for law, a in rank
    )


def _canard_words(rank: list[tuple[str, float]]) -> str:
    if not any(law == "canard" for law, _ in rank):
        return " (not fitted here)"
    return ", and fits best of the four" if rank[0][0] == "canard" else ", but another law fits better here"
