"""The ``drumflow`` command line. It parses, calls the public API and prints: no science here.

Errors in the input end the command with one line on stderr and exit code 2.
"""

from __future__ import annotations

import json
import math
import sys

import click

from ._version import __version__
from .io import check_output_path, to_jsonable, write_table
from .model import DrumModel, ParameterError
from .protocol import constant, ramp
from .simulate import DEFAULT_ATOL, DEFAULT_DT, DEFAULT_RTOL, simulate

# ------------------------------------------------------------------ shared options


def model_options(f):
    """``--alpha --alpha1 --beta --rho`` (the paper's defaults)."""
    for name, default, text in reversed(
        [
            ("alpha", 1.0, "dry-friction coefficient; theta_m = arctan(alpha)"),
            ("alpha1", 2.0, "velocity scale of the dry-friction weakening"),
            ("beta", 0.5, "collisional friction coefficient"),
            ("rho", 1e-3, "mass-transport rate coupling v to theta"),
        ]
    ):
        f = click.option(f"--{name}", type=float, default=default, show_default=True, help=text)(f)
    return f


def make_model(alpha: float, alpha1: float, beta: float, rho: float) -> DrumModel:
    return DrumModel(alpha=alpha, alpha1=alpha1, beta=beta, rho=rho)


json_option = click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
quiet_option = click.option("--quiet", "-q", is_flag=True, help="No progress bar.")


def emit_json(obj) -> None:
    click.echo(json.dumps(to_jsonable(obj), indent=2, allow_nan=False))


def fmt(x, spec: str = ".6g") -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


# ------------------------------------------------------------------ the group


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="drumflow")
def cli() -> None:
    """Granular avalanches in a rotating drum: the mean-field stick-slip model of
    Benza, Nori & Pla, simulated exactly, analysed and set beside the paper.

    Start with `drumflow constants`, `drumflow simulate --omega 3e-4 --avalanches 5`,
    or run everything: `drumflow reproduce`.
    """


@cli.command()
@model_options
@json_option
def constants(alpha, alpha1, beta, rho, as_json):
    """Derived constants of the model: c, theta_m, theta_r, v_r, v_m and the paper's bounds on omega.

    omega_r = rho v_r tan(theta_r) and omega_m = rho v_m tan(theta_m).
    """
    c = make_model(alpha, alpha1, beta, rho).constants()
    if as_json:
        emit_json(c)
        return
    for k, v in c.items():
        click.echo(f"{k:8s} = {v:.10g}")


@cli.command("simulate")
@model_options
@click.option("--omega", type=float, required=True, help="Drive omega (the start of a ramp if --rate is given).")
@click.option(
    "--noise", type=float, default=0.0, show_default=True, help="D0: <eta(t) eta(t')> = D0 delta(t-t') on theta."
)
@click.option("--avalanches", "-n", type=int, default=None, help="Stop after N avalanches.")
@click.option("--t-end", type=float, default=None, help="Stop at this time instead.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the noise.")
@click.option("--dt", type=float, default=DEFAULT_DT, show_default=True, help="Step of the stochastic scheme.")
@click.option(
    "--method",
    type=click.Choice(["auto", "dopri5", "heun", "fast"]),
    default="auto",
    show_default=True,
    help="auto: adaptive Dormand-Prince without noise, stochastic Heun with noise; "
    "fast: exact loading and adaptive slip steps on parallel chains (noisy statistics, constant omega).",
)
@click.option("--rtol", type=float, default=DEFAULT_RTOL, show_default=True, help="Relative tolerance (deterministic).")
@click.option("--atol", type=float, default=DEFAULT_ATOL, show_default=True, help="Absolute tolerance (deterministic).")
@click.option(
    "--rate", type=float, default=None, help="Ramp omega at |d omega/dt| = RATE from --omega to --omega-stop."
)
@click.option("--omega-stop", type=float, default=None, help="End point of the ramp.")
@click.option("--v0", type=float, default=0.0, show_default=True, help="Initial velocity.")
@click.option("--theta0", type=float, default=None, help="Initial angle [default: theta_r].")
@click.option(
    "--microslip-threshold", type=float, default=0.1, show_default=True, help="Slips with a lower peak are micro-slips."
)
@click.option("--sample-every", type=float, default=None, help="Keep trajectory samples at this interval.")
@click.option(
    "--samples-out", type=click.Path(dir_okay=False), default=None, help="Write the samples here (.csv/.parquet)."
)
@click.option("--t-max", type=float, default=None, help="Hard time limit [default: scaled with N].")
@click.option(
    "--max-slip",
    type=float,
    default=None,
    help="A slip longer than this is continuous flow [default: max(2e4, 20/rho)].",
)
@click.option(
    "--out", "-o", type=click.Path(dir_okay=False), default=None, help="Write the avalanche table (.csv or .parquet)."
)
@json_option
@quiet_option
def simulate_cmd(
    alpha, alpha1, beta, rho, omega, noise, avalanches, t_end, seed, dt, method, rtol, atol, rate, omega_stop,
    v0, theta0, microslip_threshold, sample_every, samples_out, t_max, max_slip, out, as_json, quiet,
):  # fmt: skip
    """Simulate the drum and print the avalanche table's summary (or all of it with --json).

    \b
    Examples:
      drumflow simulate --omega 3e-4 --avalanches 5
      drumflow simulate --omega 3e-4 --noise 1e-8 -n 2000 --seed 1 --json
      drumflow simulate --omega 4.5e-4 --rate 1e-9 --omega-stop 4.9e-4 --sample-every 1 --samples-out ramp.csv
    """
    model = make_model(alpha, alpha1, beta, rho)
    if (rate is None) != (omega_stop is None):
        raise ParameterError("give --rate and --omega-stop together for a ramp")
    if avalanches is None and t_end is None and rate is None:
        raise ParameterError("give --avalanches N or --t-end T")
    if samples_out is not None and sample_every is None:
        raise ParameterError("--samples-out needs --sample-every")
    # fail before computing anything, so that nothing computed is lost to a bad path
    for path in (out, samples_out):
        if path is not None:
            check_output_path(path)
    proto = constant(omega) if rate is None else ramp(omega, omega_stop, rate)
    run = simulate(
        model,
        protocol=proto,
        noise=noise,
        avalanches=avalanches,
        t_end=t_end,
        seed=seed,
        dt=dt,
        method=method,
        rtol=rtol,
        atol=atol,
        v0=v0,
        theta0=theta0,
        microslip_threshold=microslip_threshold,
        sample_every=sample_every,
        t_max=t_max,
        max_slip=max_slip,
        progress=not quiet,
    )
    meta = {**run.metadata, "seed_int": seed if run.metadata["seed"] is not None else None}
    written = []
    if out is not None:
        written += write_table(out, run.avalanches, meta)
    if samples_out is not None:
        written += write_table(samples_out, run.samples, meta)
    if as_json:
        d = run.to_dict()
        d["metadata"] = meta
        emit_json(d)
        return
    click.echo(
        f"regime: {run.regime}   avalanches: {run.n_avalanches}   micro-slips: {run.n_microslips}   t_final: {run.t_final:.6g}"
    )
    click.echo(f"method: {meta['method']}   " + (f"dt: {dt:g}" if meta["method"] == "heun" else f"rtol: {rtol:g}"))
    s = run.summary()
    click.echo(f"{'phase':6s} {'mean':>14s} {'std':>12s} {'n':>8s}")
    for k, v in s.items():
        click.echo(f"{k:6s} {fmt(v['mean'], '14.8g')} {fmt(v['std'], '12.5g')} {v['n']:8d}")
    for p in written:
        click.echo(f"wrote {p}")


def save_figure(fig, path) -> None:
    """Save a figure (format from the suffix), failing with one line if the path is bad."""
    from pathlib import Path

    p = check_output_path(path, table=False)
    if Path(p).suffix.lower() not in (".png", ".pdf", ".svg"):
        raise ParameterError(f"figure file {str(path)!r}: use a .png, .pdf or .svg suffix")
    fig.savefig(p, dpi=150)


figure_option = click.option(
    "--figure", type=click.Path(dir_okay=False), default=None, help="Save the figure here (.png/.pdf/.svg)."
)


@cli.command(short_help="Continuous-flow branch, its Hopf point, flow exponent, bifurcation diagram.")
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
@json_option
def steady(alpha, alpha1, beta, rho, quick, bifurcation_figure, friction_figure, figure, as_json):
    """The continuous-flow branch (Eq. 5), its stability change (Hopf point, first Lyapunov coefficient),
    the flow curve v - v_r ~ (theta - theta_r)^x (Eq. 7) and the bifurcation diagram.

    --figure saves the flow curve.
    """
    from .analysis.steady import analyse_steady

    model = make_model(alpha, alpha1, beta, rho)
    for path in (figure, bifurcation_figure, friction_figure):
        if path is not None:
            check_output_path(path, table=False)
    res = analyse_steady(model, quick=quick)
    if figure or bifurcation_figure or friction_figure:
        from .plotting import steady as ps

        if figure:
            save_figure(ps.plot_flow_curve(res), figure)
        if bifurcation_figure:
            save_figure(ps.plot_bifurcation(res), bifurcation_figure)
        if friction_figure:
            save_figure(ps.plot_friction_loop(model), friction_figure)
    d = res.to_dict()
    if as_json:
        emit_json(d)
        return
    click.echo(f"Hopf point: omega = {d['omega_hopf']:.10g}, theta = {d['theta_hopf']:.10g}, v = {d['v_hopf']:.10g}")
    click.echo(f"  first Lyapunov coefficient l1 = {d['lyapunov_coefficient']:.4g}: {d['hopf_kind']}")
    click.echo(f"  paper's bounds: omega_r = {d['omega_r']:.6g}, omega_m = {d['omega_m']:.6g}")
    click.echo(
        f"avalanche cycle ends at omega = {fmt(d['omega_cycle_end'], '.10g')}; bistable window width {fmt(d['coexistence_width'], '.4g')}"
    )
    click.echo(f"flow exponent x = {d['flow_exponent']:.6f} +- {d['flow_exponent_stderr']:.2g} (Eq. 7: 1/2)")


@cli.command("ramp", short_help="Hysteresis under up-down ramps of omega: omega_+ and omega_- (paper Fig. 1).")
@model_options
@click.option("--rate", type=float, default=1e-9, show_default=True, help="Ramp rate |d omega/dt| (the paper's units).")
@click.option("--noise", type=float, default=0.0, show_default=True, help="D0.")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--omega-low", type=float, default=4.5e-4, show_default=True, help="Start and end of the up-down ramp.")
@click.option("--omega-high", type=float, default=4.9e-4, show_default=True, help="Turning point of the ramp.")
@click.option("--offset", type=float, default=0.0, show_default=True, help="Hold omega-low this long before ramping.")
@click.option(
    "--offsets",
    type=int,
    default=5,
    show_default=True,
    help="Start offsets over one avalanche period for the spread of omega_+ (1: none).",
)
@click.option("--dt", type=float, default=None, help=f"Step of the stochastic scheme [default: {DEFAULT_DT}].")
@click.option(
    "--rtol", type=float, default=None, help=f"Tolerance of the deterministic scheme [default: {DEFAULT_RTOL}]."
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
@json_option
def ramp_cmd(alpha, alpha1, beta, rho, rate, noise, seed, omega_low, omega_high, offset, offsets, dt, rtol, sweep, quick, loop_figure, rate_figure, figure, as_json):  # fmt: skip
    """Hysteresis: ramp omega up through the transition and back down (Fig. 1).

    omega_+ is omega at the onset of the first avalanche that does not stop on the way up,
    omega_- omega at the first stop on the way down. --figure saves Fig. 1 (v, theta, omega against t).
    """
    from .analysis import hysteresis as hy

    model = make_model(alpha, alpha1, beta, rho)
    for path in (figure, loop_figure, rate_figure):
        if path is not None:
            check_output_path(path, table=False)
    if rate_figure is not None and not sweep:
        raise ParameterError("--rate-figure needs --sweep")
    if offsets < 1:
        raise ParameterError(f"offsets = {offsets} must be >= 1")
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
    if figure is not None:
        from .plotting.hysteresis import plot_fig1

        save_figure(plot_fig1(single), figure)
    if loop_figure is not None:
        from .plotting.hysteresis import plot_loop

        save_figure(plot_loop(single), loop_figure)
    if rate_figure is not None:
        from .plotting.hysteresis import plot_rate_dependence

        save_figure(plot_rate_dependence(res), rate_figure)
    if as_json:
        emit_json(d)
        return
    click.echo(f"rate = {fmt(d['rate'], '.3g')}   D0 = {fmt(d['noise'], '.3g')}")
    click.echo(f"omega_+ = {fmt(d['omega_plus'], '.8g')}   (paper: 4.76e-4)")
    click.echo(f"omega_- = {fmt(d['omega_minus'], '.8g')}   (paper: 4.66e-4)")
    if "offset_spread" in d:
        sp = d["offset_spread"]
        click.echo(
            f"spread of omega_+ over {offsets} start offsets: {fmt(sp['spread'], '.3g')} (rate x period bound {fmt(sp['bound'], '.3g')})"
        )
    if sweep:
        click.echo(json.dumps(to_jsonable(d.get("paper")), indent=1)[:2000])


@cli.command(short_help="Critical slowing down of tau_D and the exact end omega_c (paper Fig. 4a).")
@model_options
@click.option("--quick", is_flag=True, help="Fewer points.")
@click.option("--rtol", type=float, default=1e-12, show_default=True, help="Tolerance of the deterministic runs.")
@figure_option
@json_option
def slowdown(alpha, alpha1, beta, rho, quick, rtol, figure, as_json):
    """Critical slowing down (Fig. 4(a)): tau_D as omega approaches the exact end omega_c of the
    intermittent regime (D0 = 0), with the paper's power law, a fitted power law and a logarithmic law
    compared by AIC.
    """
    from .analysis.slowdown import analyse_slowdown

    model = make_model(alpha, alpha1, beta, rho)
    if figure is not None:
        check_output_path(figure, table=False)
    res = analyse_slowdown(model, quick=quick, rtol=rtol)
    if figure is not None:
        from .plotting.slowdown import plot_slowdown

        save_figure(plot_slowdown(res), figure)
    d = res.to_dict()
    if as_json:
        emit_json(d)
        return
    lo, hi = d["omega_c_bracket"]
    click.echo(f"omega_c = {d['omega_c']:.14g}  (bracket [{lo:.15g}, {hi:.15g}])")
    click.echo(
        f"paper's law, omega_+ = 4.76e-4:  p = {d['p_paper_omega_plus']:.4f} +- {d['p_paper_omega_plus_stderr']:.2g} (paper: 0.34)"
    )
    click.echo(
        f"power law, omega_+ fitted:        p = {d['p_fitted']:.4g} +- {fmt(d['p_fitted_stderr'], '.2g')}, omega_+ = {d['omega_plus_fitted']:.12g}"
    )
    click.echo(
        f"logarithmic law: tau_D = -a ln(omega_c - omega) + b,  a = {d['log_coefficient']:.4g} +- {d['log_coefficient_stderr']:.2g}"
    )
    click.echo(f"best law close to omega_c (AIC): {d['best_law']}")


@cli.command(short_help="Noisy phase statistics (paper Fig. 3) and the tau_D tail fit (Fig. 4b).")
@model_options
@click.option("--omega", type=float, default=None, help="Constant drive [default: 3e-4; with --from, the table's].")
@click.option("--noise", type=float, default=None, help="D0 [default: 1e-8; with --from, the table's metadata].")
@click.option(
    "--avalanches", "-n", type=int, default=None, help="Avalanches to simulate [default: 10000, --quick: 500]."
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--dt", type=float, default=None, help=f"Step of the heun scheme [default: {DEFAULT_DT}].")
@click.option(
    "--method",
    type=click.Choice(["fast", "heun"]),
    default="fast",
    show_default=True,
    help="fast: exact loading, adaptive slip steps, all cores (same distributions, see benchmarks/); heun: fixed dt.",
)
@click.option(
    "--from",
    "from_file",
    type=click.Path(dir_okay=False),
    default=None,
    help="Analyse a saved avalanche table (.csv/.parquet) instead.",
)
@click.option(
    "--p",
    "p",
    type=float,
    default=0.34,
    show_default=True,
    help="The paper's slowing-down exponent, set beside the tail.",
)
@click.option(
    "--out", "-o", type=click.Path(dir_okay=False), default=None, help="Also write the simulated table (.csv/.parquet)."
)
@click.option(
    "--tail-figure",
    type=click.Path(dir_okay=False),
    default=None,
    help="Save the tau_D distribution figure (Fig. 4(b) style).",
)
@figure_option
@click.option("--quick", is_flag=True, help="Small sizes.")
@json_option
@quiet_option
def stats(
    alpha,
    alpha1,
    beta,
    rho,
    omega,
    noise,
    avalanches,
    seed,
    dt,
    method,
    from_file,
    p,
    out,
    tail_figure,
    figure,
    quick,
    as_json,
    quiet,
):
    """Distributions of tau_A..tau_D with noise (Fig. 3) and the power-law test of the tau_D tail (Fig. 4(b)).

    \b
    Examples:
      drumflow stats --json                               # omega = 3e-4, D0 = 1e-8, 1e4 avalanches
      drumflow stats --omega 4.6e-4 --tail-figure fig4b.png
      drumflow stats --from table.parquet --json
    """
    from .analysis.statistics import analyse_statistics
    from .io import read_table

    model = make_model(alpha, alpha1, beta, rho)
    for path in (out, figure, tail_figure):
        if path is not None:
            check_output_path(path, table=path is out)
    table = meta = None
    if from_file is not None:
        if avalanches is not None or out is not None:
            raise ParameterError("--from analyses a saved table: --avalanches and --out do not apply")
        table, meta = read_table(from_file)
    res = analyse_statistics(
        model, omega=omega, noise=noise, avalanches=avalanches, seed=seed, table=table, p=p, quick=quick,
        metadata=meta, dt=dt, method=method, progress=not quiet,
    )  # fmt: skip
    if out is not None and res.table is not None:
        write_table(
            out,
            res.table,
            {
                "drumflow_version": __version__,
                "model": model.params(),
                "omega": res.omega,
                "noise": res.noise,
                "seed": seed,
                "dt": dt or DEFAULT_DT,
            },
        )
    if figure is not None:
        from .plotting.statistics import plot_fig3

        save_figure(plot_fig3(res, deterministic=res.deterministic), figure)
    if tail_figure is not None:
        from .plotting.statistics import plot_fig4b

        save_figure(plot_fig4b(res), tail_figure)
    d = res.to_dict()
    if as_json:
        emit_json(d)
        return
    click.echo(f"omega = {fmt(d['omega'])}   D0 = {fmt(d['noise'])}   avalanches = {d['n_avalanches']}")
    click.echo(f"{'phase':6s} {'mean':>12s} {'std':>10s} {'median':>12s} {'p99':>12s}")
    for k in ("tau_A", "tau_B", "tau_C", "tau_D"):
        x = d[k]
        click.echo(
            f"{k:6s} {fmt(x['mean'], '12.6g')} {fmt(x['std'], '10.4g')} {fmt(x['median'], '12.6g')} {fmt(x['p99'], '12.6g')}"
        )
    t = d["tail"]
    click.echo(
        f"tau_D tail: alpha = {fmt(t['alpha'], '.4g')} from xmin = {fmt(t['xmin'], '.4g')};  "
        f"R(lognormal) = {fmt(t['R_lognormal'], '.3g')} (p = {fmt(t['p_lognormal'], '.2g')}),  "
        f"R(exponential) = {fmt(t['R_exponential'], '.3g')} (p = {fmt(t['p_exponential'], '.2g')});  "
        f"paper: p = {p:g}, its argument: 1 + 1/p = {1 + 1 / p:.3g}"
    )


@cli.command(short_help="Reproduce every result and figure of the paper, with a side-by-side report.")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False),
    default="drumflow-results",
    show_default=True,
    help="Output folder.",
)
@click.option("--quick", is_flag=True, help="Smaller sizes (under two minutes).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the noisy runs.")
@json_option
@quiet_option
def reproduce(out_dir, quick, seed, as_json, quiet):
    """Run all analyses on the paper's parameters; write fig1..fig4 (PNG and PDF), extra figures,
    results.json and report.md into the output folder.
    """
    from .reproduce import reproduce as run_reproduce

    res = run_reproduce(out_dir, quick=quick, progress=not quiet, seed=seed)
    if as_json:
        emit_json(res.results)
        return
    click.echo(f"wrote {len(res.files)} files to {res.out_dir}/ (report.md, results.json, fig1..fig4)")


def _attach_sweep() -> None:
    from .cli_sweep import sweep

    cli.add_command(sweep)


_attach_sweep()


# ------------------------------------------------------------------ entry point


def main(argv: list[str] | None = None) -> int:
    """Console entry point: one line and exit code 2 for bad input, no traceback."""
    try:
        rv = cli.main(args=argv, prog_name="drumflow", standalone_mode=False)
    except ParameterError as exc:
        click.echo(f"drumflow: error: {exc}", err=True)
        return 2
    except click.exceptions.NoArgsIsHelpError as exc:
        click.echo(exc.ctx.get_help() if exc.ctx else str(exc))
        return 0
    except click.UsageError as exc:
        hint = (
            f" (see 'drumflow {exc.ctx.command_path.split(' ', 1)[1]} --help')"
            if exc.ctx and " " in exc.ctx.command_path
            else ""
        )
        click.echo(f"drumflow: error: {exc.format_message()}{hint}", err=True)
        return 2
    except click.ClickException as exc:
        click.echo(f"drumflow: error: {exc.format_message()}", err=True)
        return 2
    except click.exceptions.Abort:
        click.echo("drumflow: interrupted", err=True)
        return 130
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except KeyboardInterrupt:
        click.echo("drumflow: interrupted", err=True)
        return 130
    return rv if isinstance(rv, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


def _entry() -> None:
    sys.exit(main())
