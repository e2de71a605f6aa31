"""``drumflow slowdown``: critical slowing down of tau_D and the exact end omega_c."""

from __future__ import annotations

import click

from .. import paper
from ._common import (
    DrumCommand,
    check_figure_path,
    emit_json,
    figure_option,
    json_option,
    make_model,
    model_options,
    num,
    overwrite_option,
    save_figure,
)


@click.command(cls=DrumCommand, short_help="Critical slowing down of tau_D and the exact end omega_c (paper Fig. 4a).")
@model_options
@click.option("--quick", is_flag=True, help="Fewer points.")
@click.option("--rtol", type=float, default=1e-12, show_default=True, help="Tolerance of the deterministic runs.")
@figure_option
@overwrite_option
@json_option
def slowdown(alpha, alpha1, beta, rho, law, quick, rtol, figure, as_json):
    """Critical slowing down (Fig. 4(a)): tau_D as omega approaches the exact end omega_c of the
    intermittent regime (D0 = 0), with the paper's power law, a fitted power law and a logarithmic law
    compared by AIC; and the regime's other end omega_creep, below which no avalanche starts.
    """
    from ..analysis.creep import omega_creep
    from ..analysis.slowdown import analyse_slowdown

    model = make_model(alpha, alpha1, beta, rho, law)
    if figure is not None:
        check_figure_path(figure)
    res = analyse_slowdown(model, quick=quick, rtol=rtol)
    if figure is not None:
        from ..plotting.slowdown import plot_slowdown

        save_figure(plot_slowdown(res), figure)
    d = {**res.to_dict(), **omega_creep(model).to_dict()}
    if as_json:
        emit_json(d)
        return
    from ..report.numbers import format_pm

    names = d["fit_names"]
    click.echo(f"omega_c = {format_pm(d['omega_c'], d['omega_c_uncertainty'])}")
    click.echo(
        f"omega_creep = {format_pm(d['omega_creep'], d['omega_creep_uncertainty'])}  (the slow-drive end: below it "
        f"the noise-free pile creeps in micro-slips; onset normal form {d['omega_creep_estimate']:.5e})"
    )
    click.echo(
        f"paper's law, omega_+ = {num(paper.OMEGA_PLUS)}:  p = {d['p_paper_omega_plus']:.4f} "
        f"+- {d['p_paper_omega_plus_stderr']:.2g} (paper: {num(paper.P)})"
    )
    click.echo(
        f"{names['window_p_fitted']}: "
        f"p = {format_pm(d['window_p_fitted'], d['window_p_fitted_stderr'], style='f')}, "
        f"end = {format_pm(d['window_omega_plus_fitted'], d['window_omega_plus_fitted_stderr'])}"
    )
    click.echo(
        f"{names['near_end_p']}: "
        f"p = {format_pm(d['near_end_p'], d['near_end_p_stderr'], style='f')}, "
        f"end = {format_pm(d['near_end_omega_end'], d['near_end_omega_end_stderr'])}"
    )
    click.echo(
        f"logarithmic law: tau_D = -a ln(omega_c - omega) + b,  a = {d['log_coefficient']:.4g} +- {d['log_coefficient_stderr']:.2g}"
    )
    from ..report.markdown import LAW_NAMES, aic_ranking

    rank = aic_ranking(d)  # the canard law ranked with the closed forms, as in report.md and Fig. 4(a)
    click.echo(
        "laws close to omega_c by AIC (lowest first): "
        + ", ".join(f"{LAW_NAMES[law]} {aic:.1f}" for law, aic in rank)
        + (f"; best: {LAW_NAMES[rank[0][0]]}" if rank else "")
    )
    if figure is not None:
        click.echo(f"wrote {figure}")
