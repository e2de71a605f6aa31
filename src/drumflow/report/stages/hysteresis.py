"""Stage ``hysteresis``: omega_+ and omega_- under up-down ramps of omega (Fig. 1), and what noise does to the loop.

``results.json`` → hysteresis is :func:`drumflow.analysis.hysteresis.analyse_hysteresis`
without its deprecated aliases. Figures ``fig1``, ``fig1_loop`` and ``hysteresis_rate``;
the table's rows of omega_+ and omega_-; the section of Fig. 1.
"""

from __future__ import annotations

from ... import paper
from ..markdown import paper_rate_index
from ..numbers import (
    format_omega,
    format_or_na,
    format_plain_pm,
    format_pm,
    format_setting,
    format_uncertainty,
    format_value,
)
from . import Context, Row, Section

TITLE = "hysteresis"
KEYS = ("hysteresis",)

#: Deprecated aliases in the analysis's dictionary, kept there for the command line but left
#: out of ``results.json``, where every name says which number it is.
ALIASES = ("omega_plus", "omega_minus")

#: How the figures name the marked omega_+ and omega_-: the report's table gives the mean over
#: start offsets, the figures mark the run from start offset 0.
OFFSET0_NOTE = " (run from offset 0)"


def run(ctx: Context) -> None:
    """``results["hysteresis"]``: the ramps at the paper's settings, the rate and noise sweeps, the limits."""
    from ...analysis.hysteresis import analyse_hysteresis

    hyst = analyse_hysteresis(ctx.model, quick=ctx.quick)
    ctx.results["hysteresis"] = {k: v for k, v in hyst.to_dict().items() if k not in ALIASES}
    ctx.objects["hysteresis"] = hyst


def figures(ctx: Context) -> dict:
    """``fig1`` (the paper's Fig. 1), ``fig1_loop`` (its loop in the (omega, v) plane) and ``hysteresis_rate``."""
    from ...plotting import hysteresis as ph

    hyst = ctx.objects["hysteresis"]
    # the figures mark the run from start offset 0; the report's table gives the mean over offsets
    return {
        "fig1": ph.plot_fig1(hyst.fig1, mark_note=OFFSET0_NOTE),
        "fig1_loop": ph.plot_loop(hyst.fig1, mark_note=OFFSET0_NOTE),
        "hysteresis_rate": ph.plot_rate_dependence(hyst),
    }


def rows(results: dict) -> list[Row]:
    """omega_+ and omega_- at D0 = 0 beside the paper's, each with the scatter it is judged against."""
    hy = results["hysteresis"]
    pm = hy.get("paper") or {}
    i_row = paper_rate_index(hy)
    i_spread = _spread_index(hy)
    lim0 = (hy.get("limits") or {}).get("0.0", {})
    minus_key = "minus_sqrt" if lim0.get("minus_sqrt") else "minus"
    H = ("hysteresis",)
    S = ("hysteresis", "summary", i_row) if i_row is not None else None

    def omega_plus(t) -> str:
        if S is not None:
            plus_cell = (
                f"{t((*S, 'omega_plus'), 'w')} (mean over {t(('hysteresis', 'n_offsets'), 'd')} start offsets) at rate "
                f"{t(('hysteresis', 'paper', 'rate'), '.2g')}; the run from offset 0 (`fig1.png`): "
                f"{t((*H, 'omega_plus_offset0'), 'w')}"
            )
        else:
            plus_cell = "no deterministic ramp at the best rate"
        note = []
        if i_spread is not None:
            note.append(
                f"offsets give {t(('hysteresis', 'spreads', i_spread, 'threshold_hi'), 'w')} … "
                f"{t((*S, 'omega_plus_max'), 'w')}, spread {t(('hysteresis', 'spreads', i_spread, 'spread'), '.2g')} "
                "≈ rate × period"
            )
        if lim0.get("plus"):
            note.append(
                f"rate → 0: {t((*H, 'limits', '0.0', 'plus', 'omega0'), 'w')} ± "
                f"{t((*H, 'limits', '0.0', 'plus', 'omega0_err'), '.2g')}"
            )
        res_txt = f"mean minus paper {t((*H, 'paper', 'residual_plus'), '.2g')}"
        spread_plus = _spread_plus(hy, i_spread)
        if spread_plus and pm.get("residual_plus") is not None:
            res_txt += (
                f", {'within' if abs(pm['residual_plus']) <= spread_plus else 'larger than'} the spread over offsets"
            )
        note.append(res_txt)
        return (
            f"| ω_+ (D0 = 0) | {t(('paper', 'omega_plus'), '.2e')} (rate not given) | {plus_cell} | {'; '.join(note)} |"
        )

    def omega_minus(t) -> str:
        tol = results["derived"].get("tolerance_omega_minus")
        minus_cell = (
            f"{t((*S, 'omega_minus'), 'w')} (mean over the same offsets); offset 0: {t((*H, 'omega_minus_offset0'), 'w')}"
            if S is not None
            else "n/a"
        )
        note = ["set by a delayed loss of stability past the Hopf point"]
        if tol:
            note.append(
                f"solver sensitivity {t(('derived', 'tolerance_omega_minus', 'min'), 'w')} … "
                f"{t(('derived', 'tolerance_omega_minus', 'max'), 'w')} over rtol "
                f"{t(('derived', 'tolerance_omega_minus', 'rtol_max'), 'e')} … "
                f"{t(('derived', 'tolerance_omega_minus', 'rtol_min'), 'e')} "
                f"and Heun's step, at rate {t(('derived', 'tolerance_omega_minus', 'rate'), '.2g')}"
            )
        if lim0.get(minus_key):
            note.append(
                f"rate → 0: {t((*H, 'limits', '0.0', minus_key, 'omega0'), 'w')} ± "
                f"{t((*H, 'limits', '0.0', minus_key, 'omega0_err'), '.2g')}"
            )
        if tol and tol.get("spread") and pm.get("residual_minus") is not None:
            within = abs(pm["residual_minus"]) <= tol["spread"]
            sens = ("derived", "tolerance_omega_minus", "spread")
            note.append(
                f"mean minus paper {t((*H, 'paper', 'residual_minus'), unc=sens)}: "
                f"{'within' if within else 'outside'} the solver sensitivity (a range {t(sens, 'u')} wide): "
                + ("agreement to that precision, a smaller difference is not resolved" if within else "no agreement")
            )
        else:
            note.append(f"mean minus paper {t((*H, 'paper', 'residual_minus'), '.2g')}")
        return f"| ω_− (D0 = 0) | {t(('paper', 'omega_minus'), '.2e')} | {minus_cell} | {'; '.join(note)} |"

    return [Row("ω_+", omega_plus), Row("ω_−", omega_minus)]


def section(results: dict) -> Section:
    """Fig. 1: the ramp at D0 = 0 against the paper's omega_+ and omega_-, what sets each, and the loop under noise."""
    hy, sd, sl, paper_r = results["hysteresis"], results["steady"], results["slowdown"], results["paper"]
    pm = hy.get("paper") or {}
    rate = pm.get("rate")
    i_row = paper_rate_index(hy)
    i_spread = _spread_index(hy)
    lim0 = (hy.get("limits") or {}).get("0.0", {})
    f1 = hy.get("fig1") or {}
    ramp = f"{format_setting(f1.get('omega_low', paper.RAMP_LOW))} to {format_setting(f1.get('omega_high', paper.RAMP_HIGH))}"
    wc_txt = format_pm(sl["omega_c"], sl.get("omega_c_uncertainty"))
    row = hy["summary"][i_row] if i_row is not None else None
    agrees_plus = row is not None and abs(row["omega_plus"] - paper_r["omega_plus"]) < 0.5 * abs(
        paper_r["omega_plus"] - paper_r["omega_minus"]
    )
    residuals = _residual_words(pm, hy, i_spread, results["derived"].get("tolerance_omega_minus"))
    return Section(
        "Fig. 1",
        "Fig. 1 — hysteresis under a ramp (`fig1.png`, `fig1_loop.png`, `hysteresis_rate.png`)",
        (
            f"Ramping ω from {ramp} and back at D0 = 0 reproduces the paper's picture: periodic avalanches whose "
            f"period grows towards the transition, continuous flow above ω_+, and a return to avalanches at ω_− < ω_+. "
            f"No rate reproduces both of the paper's values: the best match (rate {format_or_na(rate, '.2g')}) gives, as "
            f"the mean over {hy.get('n_offsets')} start offsets, ω_+ = {format_omega(row and row['omega_plus'])} and "
            f"ω_− = {format_omega(row and row['omega_minus'])} (minus the paper's: {residuals}); the run from "
            f"offset 0 drawn in `fig1.png` and `fig1_loop.png` has ω_+ = {format_omega(hy.get('omega_plus_offset0'))} "
            f"and ω_− = {format_omega(hy.get('omega_minus_offset0'))}. The mean ω_+ {'is' if agrees_plus else 'is not'} "
            f"within half the paper's loop width of {format_setting(paper_r['omega_plus'])}. At D0 = 0 every avalanche "
            f"starts from the same state, so ω_+ is set by the first onset past a threshold just below ω_c = {wc_txt}: "
            "it tends to ω_c as the rate goes to 0 "
            f"({format_plain_pm(lim0.get('plus', {}).get('omega0'), lim0.get('plus', {}).get('omega0_err'), '.5e')}) "
            "and scatters by about rate × period with the start offset. ω_− is set by the slow passage through the "
            f"subcritical Hopf point ω_H = {format_omega(sd['omega_hopf'])}: the continuous flow stays on the now "
            "unstable branch until the smallest perturbation present has grown (round-off and solver error at D0 = 0, "
            "which is why ω_− moves with the tolerance, see `results.json` → hysteresis → tolerance).",
            _noise_paragraph(hy),
        ),
    )


def _spread_index(hy: dict) -> int | None:
    """The index in ``hysteresis → spreads`` of the paper-matching rate, or ``None``."""
    rate = (hy.get("paper") or {}).get("rate")
    if not rate:
        return None
    for i, row in enumerate(hy.get("spreads") or []):
        if row.get("rate") is not None and abs(row["rate"] - rate) <= 1e-9 * rate:
            return i
    return None


def _noise_paragraph(hy: dict) -> str:
    """The loop width omega_+ - omega_- against the noise, in both forms (a table), and what the noise does to it."""
    rows = hy.get("summary") or []
    by_rate: dict[float, list[dict]] = {}
    for x in rows:
        by_rate.setdefault(x["rate"], []).append(x)
    table = []
    for rate, xs in sorted(by_rate.items()):
        if len(xs) < 2 or not any(x["noise"] == 0.0 for x in xs):
            continue
        for x in sorted(xs, key=lambda q: q["noise"]):
            if x.get("width") is None or not x.get("n_plus"):
                ev = "no transition within the ramp"
            else:
                ev = format_plain_pm(x["width"], x.get("width_sem"), ".2e")
            if x.get("width_frac") is None:
                rb = "n/a"
            elif not x.get("frac_transition", True):
                rb = "no transition resolved within the ramp"
            else:
                rb = format_plain_pm(x["width_frac"], x.get("width_frac_sem"), ".2e")
            n_ramps = f"{x.get('n_plus', 0)} of {x.get('n', 0)}"
            table.append(f"| {format_setting(rate)} | {format_setting(x['noise'])} | {ev} | {rb} | {n_ramps} |")
    if not table:
        return "No rate was run both with and without noise, so the effect of noise on the loop is not measured here."
    ne = hy.get("noise_effect") or {}
    eff, k = ne.get("overall"), ne.get("n_compared", 0)
    where = f"at each of the {k} (rate, D0) pairs where both transitions are resolved with and without noise"
    verdict = {
        "reduces": f"{where}, the noise-robust width is smaller than at D0 = 0: noise reduces the hysteresis, as the paper says",
        "enlarges": f"{where}, the noise-robust width is larger than at D0 = 0: noise enlarges the loop, against the paper",
        "mixed": f"{where}, the noise-robust width is not smaller in every case: the paper's statement that noise "
        "reduces the hysteresis holds only in part",
        None: "no comparison of the noise-robust widths with and without noise is possible here",
    }[eff]
    head = [
        "Loop width ω_+ − ω_− (mean ± s.e.m. over ramps: start offsets at D0 = 0, seeds with noise), from the first "
        "events and from the noise-robust ω_+^f − ω_−^f (the time stuck):",
        "",
        "| rate | D0 | ω_+ − ω_− (first events) | ω_+^f − ω_−^f (time stuck) | ramps with a transition |",
        "|---|---|---|---|---|",
        *table,
        "",
        "",
    ]
    return "\n".join(head) + (
        "With noise the event-based width can be negative: ω_+ (the first slip on the way up that does not stop) and "
        "ω_− (the first stop on the way down) are then single first-passage events of a flow that switches at random "
        "between sliding and sticking, each taken at the earliest switch on its branch; ω_− > ω_+ means the flow, "
        "once continuous, was knocked out of it on the way down at a larger ω than the one at which it first caught on "
        "the way up: no bistability is being measured, and when it never catches within the ramp there is no ω_+ at all. "
        "The noise-robust form ω_±^f uses all the time the pile spends stuck on each branch (`docs/theory/hysteresis.md`); "
        "it equals the event-based one at D0 = 0 to within about rate × period, and its difference is the area of the "
        f"loop. Conclusion, computed from these numbers: {verdict}."
    )


def _spread_plus(hy: dict, i_spread: int | None) -> float | None:
    """The spread of omega_+ over the start offsets at the paper-matching rate."""
    if i_spread is None:
        return None
    return (hy.get("spreads") or [])[i_spread].get("spread")


def _residual_words(pm: dict, hy: dict, i_spread: int | None, tol: dict | None) -> str:
    """omega_+- minus the paper's, each beside the scatter it must be judged against."""
    rp, rm = pm.get("residual_plus"), pm.get("residual_minus")
    sp = _spread_plus(hy, i_spread)
    plus = f"ω_+ {format_or_na(rp, '.2g')}"
    if rp is not None and sp:
        plus += f", {'within' if abs(rp) <= sp else 'larger than'} the spread over start offsets ({format_or_na(sp, '.2g')})"
    minus = f"ω_− {format_or_na(rm, '.2g')}"
    if rm is not None and tol and tol.get("spread"):
        u = tol["spread"]
        minus = f"ω_− {format_value(rm, u)}, " + (
            f"within the solver sensitivity ({format_uncertainty(u)}): agreement to that precision"
            if abs(rm) <= u
            else f"outside the solver sensitivity ({format_uncertainty(u)}): no agreement"
        )
    return f"{plus}; {minus}"
