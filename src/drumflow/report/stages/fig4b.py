"""Stage ``statistics (Fig. 4b)``: the tail of the tau_D distribution of noisy avalanches close to the transition.

``results.json`` → stats_fig4b is :func:`drumflow.analysis.statistics.analyse_statistics`
at ``omega`` = :data:`OMEGA`, ``D0`` = :data:`NOISE`, with the tail tested against the
paper's ``p``, and ``one_plus_one_over_p_measured``: the paper's ``1 + 1/p`` with the ``p``
the slowing-down stage measured. Figure ``fig4b``; the table's row of the tail exponent;
panel (b) of the section of Fig. 4 (whose heading is the slowing-down stage's).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ... import paper
from ...analysis.statistics import LR_SIGNIFICANCE, p_value_text
from ..numbers import format_or_na, format_plain_pm
from . import Context, Row, Section
from .fig3 import avalanches, settings

if TYPE_CHECKING:
    from ..markdown import Cells

TITLE = "statistics (Fig. 4b)"
KEYS = ("stats_fig4b",)

#: The drive of Fig. 4(b) (see :data:`drumflow.paper.FIG4B_OMEGA`) and its noise, that of Fig. 3.
OMEGA = paper.FIG4B_OMEGA
NOISE = paper.STATS_NOISE
#: The exponent the tail is tested against: the paper's ``p`` of ``tau_D ~ (omega_+ - omega)^-p``.
P = paper.P


def run(ctx: Context) -> None:
    """``results["stats_fig4b"]``: the phases' statistics and the tail of tau_D, seed ``ctx.seed + 1``.

    The seed is one above Fig. 3's, so that the two figures do not draw the same noise.
    """
    from ...analysis.statistics import analyse_statistics

    # the p measured by the slowing-down stage, if it ran; the paper's otherwise
    p_measured = (ctx.results.get("slowdown") or {}).get("p_paper_omega_plus") or P
    s4 = analyse_statistics(
        ctx.model,
        omega=OMEGA,
        noise=NOISE,
        avalanches=avalanches(ctx.quick),
        seed=ctx.seed + 1,
        p=P,
        progress=ctx.progress,
    )
    ctx.results["stats_fig4b"] = s4.to_dict()
    ctx.results["stats_fig4b"]["one_plus_one_over_p_measured"] = 1.0 + 1.0 / p_measured
    ctx.objects["stats_fig4b"] = s4


def figures(ctx: Context) -> dict:
    """``fig4b``: panel (b) of Fig. 4, the tau_D distribution and its tail fits."""
    from ...plotting import statistics as pst

    return {"fig4b": pst.plot_fig4b(ctx.objects["stats_fig4b"])}


def rows(results: dict) -> list[Row]:
    """The tail exponent of tau_D beside the paper's p."""
    s4 = results["stats_fig4b"]
    tail = s4["tail"]
    scan = s4.get("xmin_scan") or {}

    def tail_exponent(t) -> str:
        return (
            f"| τ_D tail exponent at {settings(s4)} | N ~ τ_D^−p, p = {t(('paper', 'p'), 'g')} | α = "
            f"{t(('stats_fig4b', 'tail', 'alpha'), '.4g')} ± {t(('stats_fig4b', 'tail', 'sigma'), '.2g')} (x_min = "
            f"{t(('stats_fig4b', 'tail', 'xmin'), '.4g')}); over the x_min scan α runs from "
            f"{t(('stats_fig4b', 'xmin_scan', 'alpha', _argext(scan.get('alpha'), min)), '.3g')} to "
            f"{t(('stats_fig4b', 'xmin_scan', 'alpha', _argext(scan.get('alpha'), max)), '.3g')} | "
            f"the paper's argument gives 1 + 1/p = {t(('stats_fig4b', 'tail', 'one_plus_one_over_p'), '.3g')}; "
            f"KS {'rejects' if tail.get('ks_rejects') else 'accepts'} the power law at x_min; "
            f"{_lognormal_phrase(tail, t)}; x_min scan: {_scan_head(scan)} |"
        )

    return [Row("τ_D tail exponent", tail_exponent)]


def section(results: dict) -> Section:
    """Fig. 4, panel (b): the tail of tau_D against the paper's power law, at x_min and over the x_min scan."""
    s4, paper_r = results["stats_fig4b"], results["paper"]
    return Section("Fig. 4", None, (_tail_paragraph(s4, settings(s4), paper_r, 1 + 1 / paper_r["p"]),))


def _argext(values, fn) -> int:
    """Index of the smallest (``fn=min``) or largest value of a list (0 if empty)."""
    if not values:
        return 0
    return (
        max(range(len(values)), key=lambda i: values[i])
        if fn is max
        else min(range(len(values)), key=lambda i: values[i])
    )


def _scan_head(scan: dict) -> str:
    v = scan.get("verdict") or "no x_min scan"
    return v.split(":")[0]


def _lognormal_phrase(tail: dict, t: Cells | None = None) -> str:
    """The lognormal comparison of the tail fit, with the ``powerlaw`` package's diverged fit named as such."""

    def num(key: str, spec: str) -> str:
        if t is not None:
            return t(("stats_fig4b", "tail", key), spec)
        return format_or_na(tail.get(key), spec)

    def pval(key: str) -> str:
        v = tail.get(key)
        if isinstance(v, (int, float)) and math.isfinite(v) and v >= 1e-16:
            return f"P = {num(key, '.2g')}"
        return p_value_text(v)  # "P < 1e-16": not a printed value of the p-value, so not recorded

    parts = []
    if tail.get("lognormal_powerlaw_pkg_failed"):
        parts.append(
            f"the powerlaw package's lognormal fit diverged towards its power-law limit (μ = "
            f"{num('powerlaw_pkg_mu', '.3g')}), so its likelihood ratio is not used"
        )
    if tail.get("lognormal_at_boundary"):
        parts.append(
            "drumflow's own lognormal fit also runs to that limit: the two are not distinguished and no LR test applies"
        )
    elif tail.get("nested_p") is not None:
        parts.append(
            f"nested LR against drumflow's lognormal fit: 2Δln L = {num('nested_lr', '.3g')}, {pval('nested_p')}"
        )
    parts.append(f"R(exponential) = {num('R_exponential', '+.3g')} ({pval('p_exponential')})")
    return "; ".join(parts)


def _tail_paragraph(s4: dict, fig4b: str, paper: dict, one_plus: float) -> str:
    tail = s4["tail"]
    scan = s4.get("xmin_scan") or {}
    if tail.get("alpha") is None:
        return f"(b) At {fig4b} too few avalanches for a tail fit."
    xs, al = scan.get("xmin") or [], scan.get("alpha") or []
    table = ", ".join(f"x_min = {x:.3g}: α = {a:.3g}" for x, a in zip(xs, al, strict=False))
    return (
        f"(b) At {fig4b} ({s4['n_avalanches']} avalanches) the τ_D distribution has a long tail, but not the "
        f"paper's N ~ τ_D^−{paper['p']}: the best power law (x_min chosen by the smallest KS distance) starts at "
        f"x_min = {format_or_na(tail['xmin'])} with α = {format_plain_pm(tail['alpha'], tail.get('sigma'))}, the KS test "
        f"{'rejects' if tail.get('ks_rejects') else 'does not reject'} it, and the paper's own argument would give "
        f"1 + 1/p = {one_plus:.3g} (with the measured p: {s4['one_plus_one_over_p_measured']:.3g}). Against the lognormal: "
        f"{_lognormal_phrase(tail)} (R > 0 favours the power law). The lognormal contains the power law as its "
        "μ → −∞, σ → ∞ limit, so the two are nested: the normalised (Vuong) ratio, which assumes non-nested models, is "
        "not a valid comparison, and a lognormal fit that runs to that limit is a power law, not evidence for or against "
        f"one. Verdict at x_min: {_xmin_verdict(tail)}. The scan over x_min ({table}; `results.json` → stats_fig4b → "
        f"xmin_scan, panel (d) of `fig4b.png`) decides: {_scan_verdict(scan)}."
    )


def _xmin_verdict(tail: dict) -> str:
    """The verdict of the tail fit at x_min, from its numbers, with p-values written P."""
    head = (tail.get("verdict") or "n/a").split(":")[0]
    thr = LR_SIGNIFICANCE
    lp = tail.get("nested_p")
    if tail.get("lognormal_at_boundary"):
        ln = "the best lognormal is the power law itself (the nested limit): no likelihood-ratio test applies"
    elif isinstance(lp, (int, float)) and math.isfinite(lp):
        ln = (
            "lognormal favoured over the power law" if lp < thr else "power law and lognormal not distinguished"
        ) + f" (nested LR, {p_value_text(lp)})"
    else:
        ln = "no test against the lognormal"
    R, pe = tail.get("R_exponential"), tail.get("p_exponential")
    if not all(isinstance(q, (int, float)) and math.isfinite(q) for q in (R, pe)):
        ex = "no test against the exponential"
    else:
        if pe >= thr:
            words = "power law and exponential not distinguished"
        elif R > 0:
            words = "power law favoured over exponential"
        else:
            words = "exponential favoured over power law"
        ex = f"{words} (R = {R:+.3g}, {p_value_text(pe)})"
    return f"{head}: {ln}; {ex}"


def _scan_verdict(scan: dict) -> str:
    """The verdict of the x_min scan, from its lists (``results.json`` → stats_fig4b → xmin_scan)."""
    a, xs = scan.get("alpha") or [], scan.get("xmin") or []
    if not a:
        return scan.get("verdict") or "no x_min scan"
    head = (scan.get("verdict") or "n/a").split(":")[0]
    m = len(a)
    z = scan.get("alpha_drift_z") or 0.0
    ks = sum(bool(q) for q in scan.get("ks_rejects") or [])
    fav = sum(bool(q) for q in scan.get("lognormal_favoured") or [])
    lim = sum(bool(q) for q in scan.get("lognormal_at_limit") or [])
    parts = [
        f"α runs from {min(a):.3g} to {max(a):.3g} over x_min = {xs[0]:.3g} … {xs[-1]:.3g}"
        + (f" ({z:.0f} standard errors apart)" if z >= 3 else " (within 3 standard errors)"),
        f"the KS test rejects the power law at {ks} of {m} thresholds",
        f"the lognormal is favoured (nested LR, P < {LR_SIGNIFICANCE:g}) at {fav} of {m}",
    ]
    if lim:
        parts.append(f"at {lim} of {m} the best lognormal is the power-law limit (no test)")
    return f"{head}: " + "; ".join(parts)
