"""``report.md``: the paper's numbers beside drumflow's, and a paragraph per figure.

:func:`make_report` writes it from ``results.json`` alone; every verdict is computed from
those numbers, and the paper's values and settings come from :mod:`drumflow.paper`.
"""

from __future__ import annotations

import math
from typing import Any

from .. import paper as _paper
from ..analysis.statistics import LR_SIGNIFICANCE, p_value_text
from ..plotting.slowdown import LAW_NAMES
from .numbers import format_pm, format_uncertainty, format_value

__all__ = [
    "make_report",
    "derived_numbers",
    "table_sources",
    "aic_ranking",
    "best_law",
    "p_value_text",
    "GLOSSARY",
    "LAW_NAMES",
]

#: Every symbol and term ``report.md`` uses, defined in its "Symbols" section.
GLOSSARY = {
    "v, θ": "avalanche velocity and surface angle of the pile",
    "α, α_1, β, ρ": "the model's friction parameters (α: static friction, θ_m = arctan α) and ρ, the rate at which flow lowers θ",
    "c": "α α_1/β (4 at the defaults); the friction falls with v at small v only if c > 1",
    "θ_m": "maximum angle of stability, arctan α: an avalanche starts (B) when θ reaches it",
    "θ_r": "angle of repose, where the steady branch meets the fold of the friction curve",
    "v_r, v_m": "velocity at the fold (at θ_r) and at θ_m on the rising branch",
    "ω": "rotation rate of the drum (the drive)",
    "D0": "noise strength, ⟨η(t) η(t')⟩ = D0 δ(t − t')",
    "A, B, C, D": "the stop, the onset, the velocity peak and the fold crossing of an avalanche",
    "τ_A, τ_B, τ_C, τ_D": "durations of loading (A→B), rise (B→C), slow decrease (C→D) and final decrease (D→A)",
    "θ_A": "angle at which an avalanche stops",
    "ω_low, ω_high": "the ends of the up-down ramp (ω_low → ω_high → ω_low)",
    "ω_+": "ω at B of the first avalanche that does not stop on the way up a ramp",
    "ω_−": "ω at the first stop on the way down",
    "ω_+^f, ω_−^f": "the noise-robust transitions from the time stuck: ω_low + ∫ s/g |dω| over each branch "
    "(s = 1 while stuck, g the stuck fraction of the noise-free cycle)",
    "start offset": "time spent at ω_low before the ramp starts, spread over one avalanche period",
    "ω_c": "end of the intermittent regime: largest fixed ω at which an avalanche from stick at θ_m stops (D0 = 0)",
    "ω_creep": "slow-drive end of the intermittent regime: smallest fixed ω at which the slip from stick at θ_m "
    "grows into an avalanche (D0 = 0); below it every slip is a micro-slip",
    "ω_H": "Hopf point: where the steady continuous flow changes stability",
    "ω_e": "the end ω fitted by the near-end power law",
    "p": "exponent of τ_D ~ (ω_+ − ω)^−p (the paper's Eq. 6)",
    "a, b": "coefficients of the logarithmic law τ_D = −a ln(ω_c − ω) + b",
    "canard": "an orbit that follows the repelling branch of the slow manifold sin θ = F(θ, v) before leaving it",
    "canard law": "τ_D = s_x + T0 where Λ(s_x) = ln(1/δ) + C: the exit time s_x from the canard's own growth "
    "Λ(s) = ∫ λ_n, with two fitted constants C and T0 (`docs/theory/slowdown.md`); not a logarithm: its "
    "local coefficient 1/λ_n(s_x) drifts with δ",
    "δ": "distance to the end of the intermittent regime, ω_c − ω",
    "solver sensitivity": "the range of ω_− over the solver tolerances and Heun steps run at the same ramp rate: "
    "differences smaller than it are not resolved",
    "AIC": "Akaike information criterion n ln(RSS/n) + 2k on the residuals in ln τ_D (n points, k parameters); smaller is better",
    "x": "flow exponent of v − v_r ~ (θ − θ_r)^x (the paper's Eq. 7)",
    "α (tail)": "exponent of the fitted power-law density N(τ_D) ~ τ_D^−α above x_min",
    "x_min": "start of the fitted tail",
    "KS": "Kolmogorov–Smirnov distance between the tail and its fit; it rejects at 5% above 1.358/√n_tail",
    "R": "normalised log-likelihood ratio (power law vs exponential, Vuong's test): R > 0 favours the power law",
    "P": "p-value of a test: the probability of a statistic at least as extreme as the one measured if the null "
    "hypothesis held (Vuong's test: both laws fit equally well; nested LR: the power law); below 1e-16 it is printed "
    "as P < 1e-16",
    "nested LR": "2Δln L = 2(ln L_lognormal − ln L_power law), against χ² with 1 degree of freedom: "
    "the power law is the μ → −∞, σ → ∞ limit of the lognormal",
    "μ, σ": "parameters of the lognormal fitted to the tail",
    "σ (z)": "standard deviations (z-score of a difference)",
    "s.e.m.": "standard error of the mean, s/√n",
}


def _get(r: dict, path: tuple) -> Any:
    x: Any = r
    for k in path:
        x = x[k]
    return x


class _Row:
    """Numbers of one table row: each printed from a ``results.json`` path, recorded for the tests."""

    def __init__(self, r: dict, label: str, sources: dict | None):
        self.r = r
        self.items: list = []
        if sources is not None:
            sources[label] = self.items

    def __call__(self, path: tuple, spec: str = ".4g", *, scale: float = 1.0, unc: tuple | None = None) -> str:
        v = _get(self.r, path)
        if unc is not None:
            text = format_value(v * scale, _get(self.r, unc) * scale)
        elif spec == "u":  # an uncertainty, as format_pm prints it
            text = format_uncertainty(v)
        elif spec == "w":
            text = _w(v)
        elif spec == "e":
            text = _e(v)
        else:
            text = _g(None if v is None else (v * scale if scale != 1.0 else v), spec)
        self.items.append({"path": list(path), "text": text, "scale": scale})
        return text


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


def derived_numbers(r: dict) -> dict:
    """The numbers ``report.md`` prints that are not stored elsewhere in ``results.json``."""
    hy = r["hysteresis"]
    rows = [x for x in hy.get("tolerance") or [] if x.get("noise") == 0.0 and x.get("omega_minus") is not None]
    rate = (hy.get("paper") or {}).get("rate")
    out: dict = {"window_points": len(r["slowdown"].get("omega") or [])}
    if rows and rate:
        near = min({x["rate"] for x in rows}, key=lambda q: abs(math.log(q / rate)))
        sel = [x for x in rows if x["rate"] == near]
        rt = [x["rtol"] for x in sel if x.get("rtol") is not None]
        lo, hi = min(x["omega_minus"] for x in sel), max(x["omega_minus"] for x in sel)
        out["tolerance_omega_minus"] = {
            "rate": near,
            "min": lo,
            "max": hi,
            "spread": hi - lo,
            "rtol_min": min(rt) if rt else None,
            "rtol_max": max(rt) if rt else None,
        }
    return out


def aic_ranking(sl: dict) -> list[tuple[str, float]]:
    """The laws fitted close to ``omega_c`` with their AIC, lowest (best) first.

    The four of ``results.json`` → slowdown: ``aic_canard``, ``aic_logarithmic``,
    ``aic_power_law_fitted``, ``aic_power_law_paper`` (a missing or non-finite one is left out).

    Parameters
    ----------
    sl : dict
        ``results.json`` → slowdown.

    Returns
    -------
    list of tuple of (str, float)
        ``(law, AIC)`` pairs, sorted by AIC; the first is the best law.

    Examples
    --------
    >>> aic_ranking({"aic_canard": -805.0, "aic_logarithmic": -520.0, "aic_power_law_paper": -60.0})
    [('canard', -805.0), ('logarithmic', -520.0), ('power_law_paper', -60.0)]
    """
    out = []
    for law in LAW_NAMES:
        a = sl.get(f"aic_{law}")
        if isinstance(a, (int, float)) and math.isfinite(a):
            out.append((law, float(a)))
    return sorted(out, key=lambda q: q[1])


def best_law(sl: dict) -> str | None:
    """The law with the lowest AIC close to ``omega_c`` (:func:`aic_ranking`), or ``None`` if none was fitted.

    Parameters
    ----------
    sl : dict
        ``results.json`` → slowdown.

    Returns
    -------
    str or None
        A key of :data:`LAW_NAMES`.
    """
    rank = aic_ranking(sl)
    return rank[0][0] if rank else None


def table_sources(r: dict) -> dict:
    """``{row label: [{"path", "text", "scale"}, ...]}``: where each number of the table comes from.

    The numbers of the *paper*, *drumflow* and *note* columns of each row, in the order
    printed; ``tests/test_reproduce.py`` parses ``report.md`` and checks every one
    against ``results.json``.
    """
    sources: dict = {}
    make_report(r, sources=sources)
    return sources


def make_report(r: dict, sources: dict | None = None) -> str:
    """``report.md`` from ``results``: the side-by-side table, a paragraph per figure and the symbols.

    Every number comes from ``r`` (computed by the model); the verdicts are computed
    from those numbers, not written in advance. ``sources``, if given, is filled with
    the ``results.json`` path of every number of the table (:func:`table_sources`).

    Parameters
    ----------
    r : dict
        The ``results`` of :func:`drumflow.report.reproduce` (``results.json``).
    sources : dict, optional
        Filled in place with the ``results.json`` path of every number of the table.

    Returns
    -------
    str
        The Markdown text of ``report.md``.

    Examples
    --------
    >>> import json
    >>> r = json.load(open("drumflow-results/results.json"))  # doctest: +SKIP
    >>> make_report(r).splitlines()[0]  # doctest: +SKIP
    '# drumflow: the paper reproduced'

    (Skipped: needs the ``results.json`` that :func:`drumflow.report.reproduce` writes.)
    """
    r = {**r, "derived": derived_numbers(r)}  # recomputed: a results.json of an older version may lack some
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
    i_row = _hyst_index(hy, rate) if rate else None
    i_spread = _spread_index(hy, rate) if rate else None
    lim0 = (hy.get("limits") or {}).get("0.0", {})
    minus_key = "minus_sqrt" if lim0.get("minus_sqrt") else "minus"
    tail = s4["tail"]
    scan = s4.get("xmin_scan") or {}
    p_fit = sl["p_paper_omega_plus"]
    one_plus = 1 + 1 / paper["p"]
    wc_txt = format_pm(sl["omega_c"], sl.get("omega_c_uncertainty"))
    # the settings each figure was computed at, as results.json records them
    w_plus = _e(paper["omega_plus"])
    f1 = hy.get("fig1") or {}
    ramp = f"{_e(f1.get('omega_low', _paper.RAMP_LOW))} to {_e(f1.get('omega_high', _paper.RAMP_HIGH))}"
    fig3 = f"ω = {_e(s3['omega'])}, D0 = {_e(s3['noise'])}"
    fig4b = f"ω = {_e(s4['omega'])}, D0 = {_e(s4['noise'])}"
    n_off = hy.get("n_offsets")
    aic_n = sl.get("aic_n", sl.get("n_selected"))
    rank = aic_ranking(sl)
    best = rank[0][0] if rank else None

    H = ("hysteresis",)
    S = ("hysteresis", "summary", i_row) if i_row is not None else None
    lines = [
        "# drumflow: the paper reproduced",
        "",
        f"drumflow {r['drumflow_version']}, `{r['options']['command']}`, model {r['model']}. "
        f"Total time {r['timings_s'].get('total', float('nan')):.0f} s. All numbers below are computed by the model "
        "(`results.json` has every one, with its inputs); ± are standard errors (fits: covariance; means: s/√n), "
        "except for ω_c, whose ± is its numerical uncertainty. Symbols are defined at the end.",
        "",
        "| quantity | paper | drumflow | note |",
        "|---|---|---|---|",
    ]
    t = _Row(r, "θ_m", sources)
    lines.append(f"| θ_m | ≈ {t(('paper', 'theta_m'), 'g')} | {t(('constants', 'theta_m'), '.6f')} | arctan α |")
    t = _Row(r, "θ_r", sources)
    lines.append(
        f"| θ_r | ≈ {t(('paper', 'theta_r'), 'g')} | {t(('constants', 'theta_r'), '.6f')} | arctan(α(2√c − 1)/c) |"
    )
    t = _Row(r, "ω_+", sources)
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
            f"{t((*S, 'omega_plus_max'), 'w')}, spread {t(('hysteresis', 'spreads', i_spread, 'spread'), '.2g')} ≈ rate × period"
        )
    if lim0.get("plus"):
        note.append(
            f"rate → 0: {t((*H, 'limits', '0.0', 'plus', 'omega0'), 'w')} ± {t((*H, 'limits', '0.0', 'plus', 'omega0_err'), '.2g')}"
        )
    res_txt = f"mean minus paper {t((*H, 'paper', 'residual_plus'), '.2g')}"
    spread_plus = _spread_plus(hy, i_spread)
    if spread_plus and pm.get("residual_plus") is not None:
        res_txt += f", {'within' if abs(pm['residual_plus']) <= spread_plus else 'larger than'} the spread over offsets"
    note.append(res_txt)
    lines.append(
        f"| ω_+ (D0 = 0) | {t(('paper', 'omega_plus'), '.2e')} (rate not given) | {plus_cell} | {'; '.join(note)} |"
    )
    t = _Row(r, "ω_−", sources)
    tol = r["derived"].get("tolerance_omega_minus")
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
            f"{t(('derived', 'tolerance_omega_minus', 'rtol_max'), 'e')} … {t(('derived', 'tolerance_omega_minus', 'rtol_min'), 'e')} "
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
    lines.append(f"| ω_− (D0 = 0) | {t(('paper', 'omega_minus'), '.2e')} | {minus_cell} | {'; '.join(note)} |")
    t = _Row(r, "p in τ_D", sources)
    lines.append(
        f"| p in τ_D ~ (ω_+ − ω)^−p | {t(('paper', 'p'), 'g')} | {t(('slowdown', 'p_paper_omega_plus'), '.4g')} ± "
        f"{t(('slowdown', 'p_paper_omega_plus_stderr'), '.2g')} | the paper's law with its ω_+ = "
        f"{t(('slowdown', 'omega_plus_paper'), 'e')}, on {t(('derived', 'window_points'), 'd')} ω in "
        f"[{t(('slowdown', 'omega', 0), 'e')}, {t(('slowdown', 'omega', -1), 'e')}]; close to the true end (AIC, n = "
        f"{t(('slowdown', 'aic_n'), 'd')} points: "
        + ", ".join(f"{LAW_NAMES[k]} {t(('slowdown', f'aic_{k}'), '.0f')}" for k, _ in rank)
        + f") the best law is the **{LAW_NAMES.get(best, 'n/a')}** law; the logarithm τ_D = −a ln(ω_c − ω) + b has a = "
        f"{t(('slowdown', 'log_coefficient'), '.4g')} ± {t(('slowdown', 'log_coefficient_stderr'), '.2g')} |"
    )
    t = _Row(r, "τ_D tail exponent", sources)
    lines.append(
        f"| τ_D tail exponent at {fig4b} | N ~ τ_D^−p, p = {t(('paper', 'p'), 'g')} | α = "
        f"{t(('stats_fig4b', 'tail', 'alpha'), '.4g')} ± {t(('stats_fig4b', 'tail', 'sigma'), '.2g')} (x_min = "
        f"{t(('stats_fig4b', 'tail', 'xmin'), '.4g')}); over the x_min scan α runs from "
        f"{t(('stats_fig4b', 'xmin_scan', 'alpha', _argext(scan.get('alpha'), min)), '.3g')} to "
        f"{t(('stats_fig4b', 'xmin_scan', 'alpha', _argext(scan.get('alpha'), max)), '.3g')} | "
        f"the paper's argument gives 1 + 1/p = {t(('stats_fig4b', 'tail', 'one_plus_one_over_p'), '.3g')}; "
        f"KS {'rejects' if tail.get('ks_rejects') else 'accepts'} the power law at x_min; "
        f"{_lognormal_phrase(tail, t)}; x_min scan: {_scan_head(scan)} |"
    )
    t = _Row(r, "flow exponent", sources)
    lines.append(
        f"| flow exponent x, v − v_r ~ (θ − θ_r)^x | {t(('paper', 'flow_exponent'), 'g')} | "
        f"{t(('steady', 'flow_exponent'), '.5f')} ± {t(('steady', 'flow_exponent_stderr'), '.2g')} | fit for θ − θ_r in "
        f"[{t(('steady', 'flow_window', 0), 'e')}, {t(('steady', 'flow_window', 1), 'e')}]; → 1/2 as the window shrinks |"
    )
    t = _Row(r, "⟨τ_A⟩", sources)
    A = ("stats_fig3", "tau_A_check")
    lines.append(
        f"| ⟨τ_A⟩ at {fig3} | (θ_m − θ_r)/ω = {t((*A, 'paper'), '.2f')} | {t((*A, 'measured_mean'), '.2f')} ± "
        f"{t((*A, 'measured_sem'), '.2g')} | off by {t((*A, 'paper_rel_dev'), '.1f', scale=100.0)}% "
        f"({t((*A, 'paper_z'), '.0f')} σ): the pile stops at ⟨θ_A⟩ = {t((*A, 'theta_A_mean'), '.5f')}, not θ_r; "
        f"(θ_m − ⟨θ_A⟩)/ω = {t((*A, 'stop_angle'), '.2f')} agrees ({t((*A, 'stop_angle_z'), '.1f')} σ) |"
    )
    t = _Row(r, "stability change", sources)
    lines.append(
        f"| stability change of the steady branch | — | ω_H = {t(('steady', 'omega_hopf'), '.7e')} | Hopf, first "
        f"Lyapunov coefficient {t(('steady', 'lyapunov_coefficient'), '.3g')}: **{sd['hopf_kind']}**; "
        f"{t(('steady', 'omega_r_minus_hopf'), '.3g')} below ρ v_r tan θ_r |"
    )
    t = _Row(r, "end of the intermittent regime ω_c", sources)
    unc = ("slowdown", "omega_c_uncertainty")
    lines.append(
        f"| end of the intermittent regime ω_c | — | {t(('slowdown', 'omega_c'), unc=unc)} ± "
        f"{t(unc, 'u')} | largest fixed ω at which an avalanche from stick at θ_m stops; ± is the change "
        f"between solver tolerances {t(('slowdown', 'omega_c_rtol'), 'e')} and {t(('slowdown', 'omega_c_fine_rtol'), 'e')} "
        f"(bisection bracket {t(('slowdown', 'omega_c_rel_width'), '.1g')} relative); the same value in `drumflow steady`, "
        f"`ramp` and `slowdown`; bistable with the stable branch on [ω_H, ω_c], width "
        f"{t(('steady', 'coexistence_width'), '.3g')} |"
    )
    if sl.get("omega_creep") is not None:
        t = _Row(r, "slow-drive end of the intermittent regime ω_creep", sources)
        unc_creep = ("slowdown", "omega_creep_uncertainty")
        lines.append(
            f"| slow-drive end of the intermittent regime ω_creep | — (intermittent for ω ≪ ρ v_r tan θ_r) | "
            f"{t(('slowdown', 'omega_creep'), unc=unc_creep)} ± {t(unc_creep, 'u')} | below it the noise-free pile never avalanches: "
            f"every slip from θ_m is a micro-slip and it creeps; the normal form at onset gives "
            f"{t(('slowdown', 'omega_creep_estimate'), '.5e')} (leading order in ρ, `docs/theory/creep.md`) |"
        )
    t = _Row(r, "paper's bound ρ v_r tan θ_r", sources)
    lines.append(
        f"| paper's bound ρ v_r tan θ_r | intermittent for ω ≪ this | {t(('constants', 'omega_r'), '.7e')} | ω_c lies "
        f"{'below' if sl['omega_c'] < c['omega_r'] else 'above'} it: at ω = ρ v_r tan θ_r the flow is "
        f"{'continuous' if not sl.get('omega_r_stops') else 'intermittent'} |"
    )
    t = _Row(r, "paper's bound ρ v_m tan θ_m", sources)
    lines.append(
        f"| paper's bound ρ v_m tan θ_m | continuous above | {t(('constants', 'omega_m'), '.7e')} | a loose bound: "
        f"continuous flow is the only state from ω_c = {t(('slowdown', 'omega_c'), unc=unc)} on |"
    )
    lines.append("")

    # ------------------------------------------------------------------ paragraphs
    row = hy["summary"][i_row] if i_row is not None else None
    agrees_plus = row is not None and abs(row["omega_plus"] - paper["omega_plus"]) < 0.5 * abs(
        paper["omega_plus"] - paper["omega_minus"]
    )
    lines += [
        "## Fig. 1 — hysteresis under a ramp (`fig1.png`, `fig1_loop.png`, `hysteresis_rate.png`)",
        "",
        f"Ramping ω from {ramp} and back at D0 = 0 reproduces the paper's picture: periodic avalanches whose "
        f"period grows towards the transition, continuous flow above ω_+, and a return to avalanches at ω_− < ω_+. "
        f"No rate reproduces both of the paper's values: the best match (rate {_g(rate, '.2g')}) gives, as the mean over "
        f"{n_off} start offsets, ω_+ = {_w(row and row['omega_plus'])} and ω_− = {_w(row and row['omega_minus'])} "
        f"(minus the paper's: {_residual_words(pm, hy, i_spread, r['derived'].get('tolerance_omega_minus'))}); the run from "
        f"offset 0 drawn in `fig1.png` and `fig1_loop.png` has ω_+ = {_w(hy.get('omega_plus_offset0'))} and ω_− = "
        f"{_w(hy.get('omega_minus_offset0'))}. The mean ω_+ {'is' if agrees_plus else 'is not'} within half the paper's "
        f"loop width of {w_plus}. At D0 = 0 every avalanche starts from the same state, so ω_+ is set by the first onset "
        f"past a threshold just below ω_c = {wc_txt}: it tends to ω_c as the rate goes to 0 "
        f"({_pm(lim0.get('plus', {}).get('omega0'), lim0.get('plus', {}).get('omega0_err'), '.5e')}) and scatters by "
        f"about rate × period with the start offset. ω_− is set by the slow passage through the subcritical Hopf point "
        f"ω_H = {_w(sd['omega_hopf'])}: the continuous flow stays on the now unstable branch until the smallest "
        "perturbation present has grown (round-off and solver error at D0 = 0, which is why ω_− moves with the "
        "tolerance, see `results.json` → hysteresis → tolerance).",
        "",
        _noise_paragraph(hy),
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
        + ", ".join(f"{_SYM[k]} = {v:.5g}" for k, v in (s3.get("deterministic") or {}).items() if k.startswith("tau"))
        + ". Relative widths std/mean: "
        + ", ".join(
            f"{_SYM[k]} {100 * s3[k]['std'] / s3[k]['mean']:.2g}%" for k in ("tau_A", "tau_B", "tau_C", "tau_D")
        )
        + f": at D0 = {_e(s3['noise'])} the distributions are narrow and centred on the noise-free values (the paper shows broad ones but "
        "gives no numbers to compare). The loading time is the first passage of θ (Brownian motion with drift ω) from θ_A "
        "to θ_m, whose mean is (θ_m − θ_A)/ω, not the (θ_m − θ_r)/ω of the paper's caption (table).",
        "",
        "## Fig. 4 — critical slowing down and the τ_D distribution (`fig4a.png`, `fig4b.png`)",
        "",
        f"(a) On the paper's window the paper's law with ω_+ = {w_plus} fits with p = {_pm(p_fit, sl['p_paper_omega_plus_stderr'])} "
        f"(paper {paper['p']}). The same law with ω_+ free, fitted on the paper's window (the *window power law*), gives "
        f"p = {_pm(sl.get('window_p_fitted'), sl.get('window_p_fitted_stderr'))} and ω_+ = {_w(sl['window_omega_plus_fitted'])}, "
        f"a fake end above the true one, ω_c = {wc_txt}. Close to ω_c (distances down to 1e-12 ω_c; the "
        f"n = {aic_n} points with ω_c − ω ≤ {_g(sl.get('select_max_distance'), 'g')} ω_c) the laws rank by AIC "
        f"(n = {aic_n}, smaller is better) as {_ranking_words(sl, rank)}: the best is the "
        f"**{LAW_NAMES.get(best, 'n/a')}** law. The *near-end power "
        f"law*, the same law with its end ω_e fitted on those points, needs p = {_pm(sl.get('near_end_p'), sl.get('near_end_p_stderr'))}, "
        "an exponent going to zero, which is the signature of a logarithm. A logarithm τ_D = −a ln(ω_c − ω) + b with one "
        f"coefficient (a = {_pm(sl.get('log_coefficient'), sl.get('log_coefficient_stderr'))}) is only an approximation: "
        "the coefficient drifts slowly, because the orbit follows the repelling branch of the slow manifold (a canard) "
        "whose repulsion rate grows along it. The canard law is built on that rate (the exit time from the canard, "
        f"with two fitted constants like the logarithm's) and follows the drift{_canard_words(rank)}. "
        f"τ_C does not diverge (→ {sl['tau_C_near_end']['nearest']:.4g}).",
        "",
        _tail_paragraph(s4, fig4b, paper, one_plus),
        "",
        "## What holds and what does not",
        "",
    ]
    holds, fails = _verdicts(r, row)
    lines += ["- Holds: " + "; ".join(holds) + "." if holds else "- Holds: none of the checked claims.", ""]
    lines += [
        "- Does not hold: " + "; ".join(fails) + "." if fails else "- Does not hold: none of the checked claims.",
        "",
        "## Symbols",
        "",
    ]
    lines += [f"- {k}: {v}." for k, v in GLOSSARY.items()]
    lines.append("")
    return "\n".join(lines)


_SYM = {"tau_A": "τ_A", "tau_B": "τ_B", "tau_C": "τ_C", "tau_D": "τ_D"}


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


def _lognormal_phrase(tail: dict, t: _Row | None = None) -> str:
    """The lognormal comparison of the tail fit, with the ``powerlaw`` package's diverged fit named as such."""

    def num(key: str, spec: str) -> str:
        if t is not None:
            return t(("stats_fig4b", "tail", key), spec)
        return _g(tail.get(key), spec)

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
        f"x_min = {_g(tail['xmin'])} with α = {_pm(tail['alpha'], tail.get('sigma'))}, the KS test "
        f"{'rejects' if tail.get('ks_rejects') else 'does not reject'} it, and the paper's own argument would give "
        f"1 + 1/p = {one_plus:.3g} (with the measured p: {s4['one_plus_one_over_p_measured']:.3g}). Against the lognormal: "
        f"{_lognormal_phrase(tail)} (R > 0 favours the power law). The lognormal contains the power law as its "
        "μ → −∞, σ → ∞ limit, so the two are nested: the normalised (Vuong) ratio, which assumes non-nested models, is "
        "not a valid comparison, and a lognormal fit that runs to that limit is a power law, not evidence for or against "
        f"one. Verdict at x_min: {_xmin_verdict(tail)}. The scan over x_min ({table}; `results.json` → stats_fig4b → "
        f"xmin_scan, panel (d) of `fig4b.png`) decides: {_scan_verdict(scan)}."
    )


def _hyst_index(h: dict, rate: float) -> int | None:
    for i, row in enumerate(h.get("summary") or []):
        if row.get("noise") == 0.0 and row.get("rate") is not None and abs(row["rate"] - rate) <= 1e-9 * rate:
            return i
    return None


def _spread_index(h: dict, rate: float) -> int | None:
    for i, row in enumerate(h.get("spreads") or []):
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
                ev = _pm(x["width"], x.get("width_sem"), ".2e")
            if x.get("width_frac") is None:
                rb = "n/a"
            elif not x.get("frac_transition", True):
                rb = "no transition resolved within the ramp"
            else:
                rb = _pm(x["width_frac"], x.get("width_frac_sem"), ".2e")
            n_ramps = f"{x.get('n_plus', 0)} of {x.get('n', 0)}"
            table.append(f"| {_e(rate)} | {_e(x['noise'])} | {ev} | {rb} | {n_ramps} |")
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
    plus = f"ω_+ {_g(rp, '.2g')}"
    if rp is not None and sp:
        plus += f", {'within' if abs(rp) <= sp else 'larger than'} the spread over start offsets ({_g(sp, '.2g')})"
    minus = f"ω_− {_g(rm, '.2g')}"
    if rm is not None and tol and tol.get("spread"):
        u = tol["spread"]
        minus = f"ω_− {format_value(rm, u)}, " + (
            f"within the solver sensitivity ({format_uncertainty(u)}): agreement to that precision"
            if abs(rm) <= u
            else f"outside the solver sensitivity ({format_uncertainty(u)}): no agreement"
        )
    return f"{plus}; {minus}"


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
    best = best_law(sl)
    check(
        best in ("power_law_paper", "power_law_fitted"),
        "a power-law divergence of τ_D at the end of the intermittent regime",
        f"a power-law divergence of τ_D at the true end ω_c: the data close to it prefer the "
        f"{LAW_NAMES.get(best, 'n/a')} law (lowest AIC, n = {sl.get('aic_n', sl.get('n_selected'))} points)",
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
        f"avalanches surely stop below ρ v_r tan θ_r = {c['omega_r']:.5e}: they stop only below ω_c = "
        f"{format_value(sl['omega_c'], sl.get('omega_c_uncertainty'))}",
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
