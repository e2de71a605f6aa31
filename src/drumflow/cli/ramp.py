"""``drumflow ramp``: hysteresis under up-down ramps of omega (paper Fig. 1)."""

from __future__ import annotations

import json

import click

from .. import defaults as D
from .. import paper
from ._common import (
    DrumCommand,
    OptionError,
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
    seed_option,
    warn,
    warn_noise,
)


@click.command("ramp", cls=DrumCommand, short_help="Hysteresis under up-down ramps of omega: omega_+ and omega_- (paper Fig. 1).")  # fmt: skip
@model_options
@click.option("--rate", type=float, default=1e-9, show_default=True, help="Ramp rate |d omega/dt| (the paper's units).")
@click.option("--noise", type=float, default=0.0, show_default=True, help="D0.")
@seed_option
@click.option(
    "--omega-low", type=float, default=paper.RAMP_LOW, show_default=True, help="Start and end of the up-down ramp."
)
@click.option("--omega-high", type=float, default=paper.RAMP_HIGH, show_default=True, help="Turning point of the ramp.")
@click.option("--offset", type=float, default=0.0, show_default=True, help="Hold omega-low this long before ramping.")
@click.option(
    "--offsets",
    type=int,
    default=5,
    show_default=True,
    help="Start offsets over one avalanche period for the spread of omega_+ (1: none).",
)
@click.option("--dt", type=float, default=None, help=f"Step of the stochastic scheme [default: {D.DEFAULT_DT:g}].")
@click.option(
    "--rtol", type=float, default=None, help=f"Tolerance of the deterministic scheme [default: {D.DEFAULT_RTOL:g}]."
)
@click.option("--sweep", is_flag=True, help="The full study instead: rates over decades, noises, limits, paper match.")
@click.option("--quick", is_flag=True, help="With --sweep: fewer rates and seeds.")
@click.option(
    "--loop-figure", type=click.Path(dir_okay=False), default=None, help="Save the loop: mean flow against omega."
)
@click.option(
    "--rate-figure", type=click.Path(dir_okay=False), default=None, help="With --sweep: omega_+- against the rate."
)
@figure_option
@overwrite_option
@json_option
@click.pass_context
def ramp_cmd(ctx, alpha, alpha1, beta, rho, law, rate, noise, seed, omega_low, omega_high, offset, offsets, dt, rtol, sweep, quick, loop_figure, rate_figure, figure, as_json):  # fmt: skip
    """Hysteresis: ramp omega up through the transition and back down (Fig. 1).

    omega_+ is omega at the onset of the first avalanche that does not stop on the way up,
    omega_- omega at the first stop on the way down. --figure saves Fig. 1 (v, theta, omega against t).
    """
    from ..analysis import hysteresis as hy
    from ..io import to_jsonable

    model = make_model(alpha, alpha1, beta, rho, law)
    for path in (figure, loop_figure, rate_figure):
        if path is not None:
            check_figure_path(path)
    if rate_figure is not None and not sweep:
        raise OptionError("--rate-figure needs --sweep")
    if offsets < 1:
        raise OptionError(f"--offsets {offsets} must be >= 1")
    if sweep:
        ignored = [f"--{k.replace('_', '-')}" for k in _SINGLE_RAMP if _given(ctx, k)]
        if ignored:
            raise OptionError(
                f"{', '.join(ignored)}: not used by --sweep, which runs its own rates, noises and offsets "
                "(drop them, or run one ramp without --sweep)"
            )
    else:
        from ..model import check_finite

        rate = check_finite("rate", rate, positive=True)  # before 1/rate below
        if quick:
            raise OptionError("--quick needs --sweep (one ramp has no smaller size)")
        if omega_low == 0:
            raise OptionError(
                "--omega-low 0 must be > 0: the ramp starts at rest at --omega-low, and at omega = 0 "
                "no avalanche starts"
            )
        if noise == 0 and dt is not None:
            raise OptionError("--dt is the step of the stochastic scheme: not used with --noise 0 (give --rtol)")
        if noise > 0 and rtol is not None:
            raise OptionError(
                "--rtol is the tolerance of the deterministic scheme: not used with --noise > 0 (give --dt)"
            )
        warn_noise(model, omega_high, noise)
    if sweep:
        res = hy.analyse_hysteresis(model, quick=quick)
        d = res.to_dict()
        single = res.fig1
    else:
        single = hy.ramp_hysteresis(
            model, rate=rate, noise=noise, seed=seed, omega_low=omega_low, omega_high=omega_high, offset=offset,
            dt=dt, rtol=rtol, sample_every=max(0.5, min(50.0, 1e-6 / rate)) if (figure or loop_figure) else None,
        )  # fmt: skip
        d = single.to_dict()
        if offsets > 1:
            sp = hy.offset_spread(
                model, rate=rate, n_offsets=offsets, noise=noise, seed=seed, omega_low=omega_low,
                omega_high=omega_high, rtol=rtol, dt=dt,
            )  # fmt: skip
            d["offset_spread"] = sp.to_dict()
    written = []
    if figure is not None:
        from ..plotting.hysteresis import plot_fig1

        save_figure(plot_fig1(single), figure)
        written.append(figure)
    if loop_figure is not None:
        from ..plotting.hysteresis import plot_loop

        save_figure(plot_loop(single), loop_figure)
        written.append(loop_figure)
    if rate_figure is not None:
        from ..plotting.hysteresis import plot_rate_dependence

        save_figure(plot_rate_dependence(res), rate_figure)
        written.append(rate_figure)
    regime = None
    if not sweep:
        regime, problem = ramp_regime(single.transitions, omega_low, omega_high)
        if problem is not None:
            warn(problem)
    if as_json:
        emit_json(d)
        return
    click.echo(f"rate = {fmt(d['rate'], '.3g')}   D0 = {fmt(d['noise'], '.3g')}")
    if regime is not None:
        click.echo(f"regime: {regime}")
    click.echo(
        f"omega_+ = {fmt(d['omega_plus'], '.8g')}   (this run, start offset {fmt(d.get('offset', 0.0), '.4g')}; paper: {num(paper.OMEGA_PLUS)})"
    )
    click.echo(f"omega_- = {fmt(d['omega_minus'], '.8g')}   (this run; paper: {num(paper.OMEGA_MINUS)})")
    if "offset_spread" in d:
        sp = d["offset_spread"]
        click.echo(
            f"spread of omega_+ over {offsets} start offsets: {fmt(sp['spread'], '.3g')} (rate x period bound {fmt(sp['bound'], '.3g')})"
        )
    if sweep:
        click.echo(json.dumps(to_jsonable(d.get("paper")), indent=1)[:2000])
    for path in written:
        click.echo(f"wrote {path}")


def ramp_regime(tr, omega_low: float, omega_high: float) -> tuple[str, str | None]:
    """The regimes one up-down ramp went through, and a warning where it did not go through continuous
    flow and back (then omega_+ or omega_- is missing), else ``None``."""
    if not tr.became_continuous:
        why = (
            " (a slip ran across the turn, but not yet as long as the longest avalanche before it: "
            "the turn came too soon to tell)"
            if tr.straddling
            else ""
        )
        return (
            f"intermittent throughout (no continuous flow up to --omega-high {num(omega_high)})",
            f"the ramp stayed intermittent up to --omega-high {num(omega_high)}{why}: it has no omega_+ and no "
            "omega_- (give a larger --omega-high)",
        )
    if not tr.stopped:
        return (
            "intermittent, then continuous from omega_+ to the end (no stop on the way down)",
            f"the flow did not stop on the way down to --omega-low {num(omega_low)}: the ramp has no omega_- "
            "(give a smaller --omega-low)",
        )
    return "intermittent, continuous from omega_+, intermittent again from omega_-", None


#: Options of one ramp, which --sweep does not use.
_SINGLE_RAMP = ("rate", "noise", "seed", "omega_low", "omega_high", "offset", "offsets", "dt", "rtol")


def _given(ctx: click.Context, name: str) -> bool:
    from click.core import ParameterSource

    return ctx.get_parameter_source(name) == ParameterSource.COMMANDLINE
