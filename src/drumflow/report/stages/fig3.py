"""Stage ``statistics (Fig. 3)``: the phase statistics of noisy avalanches at the paper's Fig. 3 drive and noise.

``results.json`` → stats_fig3 is :func:`drumflow.analysis.statistics.analyse_statistics`
at ``omega`` = :data:`OMEGA`, ``D0`` = :data:`NOISE`. Figure ``fig3``; the table's row of
the mean loading time; the section of Fig. 3.
"""

from __future__ import annotations

from ... import paper
from ..numbers import format_plain_pm, format_setting
from . import Context, Row, Section

TITLE = "statistics (Fig. 3)"
KEYS = ("stats_fig3",)

#: The drive and noise of Fig. 3 (its caption).
OMEGA = paper.FIG3_OMEGA
NOISE = paper.STATS_NOISE
#: Noisy avalanches per figure (the fast path), here and in Fig. 4(b) (:mod:`.fig4b`); with ``quick``, fewer.
AVALANCHES = 100_000
QUICK_AVALANCHES = 2_000

_SYM = {"tau_A": "τ_A", "tau_B": "τ_B", "tau_C": "τ_C", "tau_D": "τ_D"}


def avalanches(quick: bool) -> int:
    """The number of noisy avalanches of a statistics figure: :data:`AVALANCHES`, or :data:`QUICK_AVALANCHES` with ``quick``."""
    return QUICK_AVALANCHES if quick else AVALANCHES


def settings(stats: dict) -> str:
    """``"ω = 3e-4, D0 = 1e-8"``: the drive and noise a statistics entry of ``results.json`` was computed at."""
    return f"ω = {format_setting(stats['omega'])}, D0 = {format_setting(stats['noise'])}"


def run(ctx: Context) -> None:
    """``results["stats_fig3"]``: the four phases' statistics, seed ``ctx.seed``."""
    from ...analysis.statistics import analyse_statistics

    s3 = analyse_statistics(
        ctx.model, omega=OMEGA, noise=NOISE, avalanches=avalanches(ctx.quick), seed=ctx.seed, progress=ctx.progress
    )
    ctx.results["stats_fig3"] = s3.to_dict()
    ctx.objects["stats_fig3"] = s3


def figures(ctx: Context) -> dict:
    """``fig3``: the distributions of the four phases, with the noise-free values."""
    from ...plotting import statistics as pst

    s3 = ctx.objects["stats_fig3"]
    return {"fig3": pst.plot_fig3(s3, deterministic=s3.deterministic)}


def rows(results: dict) -> list[Row]:
    """The mean loading time beside the paper's (theta_m - theta_r)/omega."""
    A = ("stats_fig3", "tau_A_check")
    at = settings(results["stats_fig3"])

    def tau_a(t) -> str:
        return (
            f"| ⟨τ_A⟩ at {at} | (θ_m − θ_r)/ω = {t((*A, 'paper'), '.2f')} | {t((*A, 'measured_mean'), '.2f')} ± "
            f"{t((*A, 'measured_sem'), '.2g')} | off by {t((*A, 'paper_rel_dev'), '.1f', scale=100.0)}% "
            f"({t((*A, 'paper_z'), '.0f')} σ): the pile stops at ⟨θ_A⟩ = {t((*A, 'theta_A_mean'), '.5f')}, not θ_r; "
            f"(θ_m − ⟨θ_A⟩)/ω = {t((*A, 'stop_angle'), '.2f')} agrees ({t((*A, 'stop_angle_z'), '.1f')} σ) |"
        )

    return [Row("⟨τ_A⟩", tau_a)]


def section(results: dict) -> Section:
    """Fig. 3: the phases' means and widths against the noise-free values, and what sets the loading time."""
    s3 = results["stats_fig3"]

    def mean(k: str) -> str:
        return format_plain_pm(s3[k]["mean"], s3[k].get("sem"), ".5g")

    return Section(
        "Fig. 3",
        f"Fig. 3 — phase statistics at {settings(s3)} (`fig3.png`)",
        (
            f"{s3['n_avalanches']} avalanches. Means (± s.e.m.): τ_A = {mean('tau_A')}, τ_B = {mean('tau_B')}, "
            f"τ_C = {mean('tau_C')}, τ_D = {mean('tau_D')}; the noise-free values are "
            + ", ".join(
                f"{_SYM[k]} = {v:.5g}" for k, v in (s3.get("deterministic") or {}).items() if k.startswith("tau")
            )
            + ". Relative widths std/mean: "
            + ", ".join(
                f"{_SYM[k]} {100 * s3[k]['std'] / s3[k]['mean']:.2g}%" for k in ("tau_A", "tau_B", "tau_C", "tau_D")
            )
            + f": at D0 = {format_setting(s3['noise'])} the distributions are narrow and centred on the noise-free values "
            "(the paper shows broad ones but gives no numbers to compare). The loading time is the first passage of θ "
            "(Brownian motion with drift ω) from θ_A to θ_m, whose mean is (θ_m − θ_A)/ω, not the (θ_m − θ_r)/ω of the "
            "paper's caption (table).",
        ),
    )
