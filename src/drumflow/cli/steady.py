"""``drumflow steady``: the continuous-flow branch, its Hopf point and the flow exponent."""

from __future__ import annotations

import click

from .. import paper
from ._common import (
    DrumCommand,
    check_figure_path,
    emit_json,
    figure_option,
    fmt,
    json_option,
    make_model,
    model_options,
    num,
    overwrite_option,
    save_figure,
)


@click.command(
    cls=DrumCommand, short_help="Continuous-flow branch, its Hopf point, flow exponent, bifurcation diagram."
)
@model_options
@click.option("--quick", is_flag=True, help="Coarser branch and diagram (a few seconds).")
@click.option(
    "--bifurcation-figure", type=click.Path(dir_okay=False), default=None, help="Save the bifurcation diagram."
)
@click.option(
    "--friction-figure",
    type=click.Path(dir_okay=False),
    default=None,
    help="Save Fig. 2(a): F(v) with one avalanche loop.",
)
@figure_option
@overwrite_option
@json_option
def steady(alpha, alpha1, beta, rho, law, quick, bifurcation_figure, friction_figure, figure, as_json):
    """The continuous-flow branch (Eq. 5), its stability change (Hopf point, first Lyapunov coefficient),
    the flow curve v - v_r ~ (theta - theta_r)^x (Eq. 7) and the bifurcation diagram.

    --figure saves the flow curve.
    """
    from ..analysis.steady import analyse_steady

    model = make_model(alpha, alpha1, beta, rho, law)
    for path in (figure, bifurcation_figure, friction_figure):
        if path is not None:
            check_figure_path(path)
    res = analyse_steady(model, quick=quick)
    if figure or bifurcation_figure or friction_figure:
        from ..plotting import steady as ps

        if figure:
            save_figure(ps.plot_flow_curve(res), figure)
        if bifurcation_figure:
            save_figure(ps.plot_bifurcation(res), bifurcation_figure)
        if friction_figure:
            save_figure(ps.plot_friction_loop(model), friction_figure)
    written = [p for p in (figure, bifurcation_figure, friction_figure) if p]
    d = res.to_dict()
    if as_json:
        emit_json(d)
        return
    from ..report.numbers import format_value

    click.echo(f"Hopf point: omega = {d['omega_hopf']:.10g}, theta = {d['theta_hopf']:.10g}, v = {d['v_hopf']:.10g}")
    click.echo(f"  first Lyapunov coefficient l1 = {d['lyapunov_coefficient']:.4g}: {d['hopf_kind']}")
    click.echo(f"  paper's bounds: omega_r = {d['omega_r']:.6g}, omega_m = {d['omega_m']:.6g}")
    click.echo(
        f"avalanche cycle ends at omega = {format_value(d['omega_cycle_end'], d.get('omega_cycle_end_uncertainty'))}; "
        f"bistable window width {fmt(d['coexistence_width'], '.4g')}"
    )
    click.echo(
        f"flow exponent x = {d['flow_exponent']:.6f} +- {d['flow_exponent_stderr']:.2g} (Eq. 7: {num(paper.FLOW_EXPONENT)})"
    )
    for path in written:
        click.echo(f"wrote {path}")
