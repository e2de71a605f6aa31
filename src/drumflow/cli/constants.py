"""``drumflow constants``: the derived constants of a model."""

from __future__ import annotations

import click

from ._common import DrumCommand, emit_json, json_option, make_model, model_options


@click.command(cls=DrumCommand)
@model_options
@json_option
def constants(alpha, alpha1, beta, rho, law, as_json):
    """Derived constants of the model: c, theta_m, theta_r, v_r, v_m and the paper's bounds on omega.

    omega_r = rho v_r tan(theta_r) and omega_m = rho v_m tan(theta_m).
    """
    c = make_model(alpha, alpha1, beta, rho, law).constants()
    if as_json:
        emit_json(c)
        return
    for k, v in c.items():
        click.echo(f"{k:8s} = {v:.10g}")
