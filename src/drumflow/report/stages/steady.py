"""Stage ``steady branch``: the continuous-flow branch, its Hopf point, the flow exponent, and the friction loop of Fig. 2(a).

``results.json`` → steady is :func:`drumflow.analysis.steady.analyse_steady`;
``results.json`` → fig2 the phases of the one deterministic avalanche that ``fig2.png``
draws on the friction curve. Figures ``fig2`` (the paper's Fig. 2(a)), ``bifurcation`` and
``flow_curve``; the table's rows of the flow exponent (Eq. 7) and of the Hopf point; the
section of Fig. 2(a).
"""

from __future__ import annotations

from ... import paper
from ..numbers import format_setting
from . import Context, Row, Section

TITLE = "steady branch"
KEYS = ("steady", "fig2")

#: The drive of the avalanche of Fig. 2(a): the paper draws it schematically at no stated
#: omega; drumflow draws the one of Fig. 3 (:data:`drumflow.paper.FIG3_OMEGA`).
FRICTION_LOOP_OMEGA = paper.FIG3_OMEGA
#: Its phases stored in ``results.json`` → fig2 (columns of the avalanche table).
FRICTION_LOOP_COLUMNS = ("tau_A", "tau_B", "tau_C", "tau_D", "theta_A", "v_peak")


def run(ctx: Context) -> None:
    """``results["steady"]`` (the branch and its bifurcations) and ``results["fig2"]`` (one avalanche)."""
    # imported here, when the stage runs: the registry's modules load no numerical library on import
    from ...analysis.steady import analyse_steady
    from ...simulation import simulate

    steady = analyse_steady(ctx.model, quick=ctx.quick)
    ctx.results["steady"] = steady.to_dict()
    ctx.objects["steady"] = steady
    # the second avalanche of a run from rest: the first starts from the initial state, not from a stop
    det = simulate(ctx.model, omega=FRICTION_LOOP_OMEGA, avalanches=2).avalanches.iloc[1]
    ctx.results["fig2"] = {"omega": FRICTION_LOOP_OMEGA, **{k: float(det[k]) for k in FRICTION_LOOP_COLUMNS}}


def figures(ctx: Context) -> dict:
    """``fig2`` (the friction loop), ``bifurcation`` and ``flow_curve``."""
    from ...plotting import steady as pss

    steady = ctx.objects["steady"]
    return {
        "fig2": pss.plot_friction_loop(ctx.model, omega=FRICTION_LOOP_OMEGA),
        "bifurcation": pss.plot_bifurcation(steady),
        "flow_curve": pss.plot_flow_curve(steady),
    }


def rows(results: dict) -> list[Row]:
    """The flow exponent beside the paper's 1/2, and the stability change of the branch (the paper gives none)."""
    sd = results["steady"]

    def flow_exponent(t) -> str:
        return (
            f"| flow exponent x, v − v_r ~ (θ − θ_r)^x | {t(('paper', 'flow_exponent'), 'g')} | "
            f"{t(('steady', 'flow_exponent'), '.5f')} ± {t(('steady', 'flow_exponent_stderr'), '.2g')} | fit for θ − θ_r in "
            f"[{t(('steady', 'flow_window', 0), 'e')}, {t(('steady', 'flow_window', 1), 'e')}]; → 1/2 as the window shrinks |"
        )

    def stability_change(t) -> str:
        return (
            f"| stability change of the steady branch | — | ω_H = {t(('steady', 'omega_hopf'), '.7e')} | Hopf, first "
            f"Lyapunov coefficient {t(('steady', 'lyapunov_coefficient'), '.3g')}: **{sd['hopf_kind']}**; "
            f"{t(('steady', 'omega_r_minus_hopf'), '.3g')} below ρ v_r tan θ_r |"
        )

    return [Row("flow exponent", flow_exponent), Row("stability change", stability_change)]


def section(results: dict) -> Section:
    """Fig. 2(a): the friction loop, and what the bifurcation diagram adds."""
    c, sd, f2 = results["constants"], results["steady"], results["fig2"]
    return Section(
        "Fig. 2(a)",
        "Fig. 2(a) — the friction loop (`fig2.png`)",
        (
            f"One deterministic avalanche at ω = {format_setting(f2['omega'])} drawn on F(v): loading A→B on v = 0 "
            f"(static friction), the jump B→C to the rising branch (v_peak = {f2['v_peak']:.5f}), "
            f"the slow decrease C→D along it and the final decrease D→A from the fold (v_r = {c['v_r']:.4f}). The shape "
            f"is the paper's schematic. The bifurcation diagram (`bifurcation.png`) adds what the paper only sketches: "
            f"the steady branch loses stability at a subcritical Hopf point, {sd['omega_r_minus_hopf']:.3g} below the "
            f"paper's bound ρ v_r tan θ_r, an unstable cycle separates the two attractors, and the avalanche cycle ends "
            f"at ω_c, also below that bound.",
        ),
    )
