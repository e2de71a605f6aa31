"""``drumflow simulate``: run the model and print the avalanche table's summary."""

from __future__ import annotations

import math

import click

from .. import defaults as D
from ._common import (
    DrumCommand,
    OptionError,
    check_distinct_paths,
    check_output_path,
    continuous_note,
    emit_json,
    fmt,
    json_option,
    keep_interrupted,
    make_model,
    model_options,
    overwrite_option,
    quiet_option,
    seed_option,
    warn,
    warn_drive,
    warn_noise,
)
from ._drum import drum_options, physical_summary, resolve_drum, units_block, units_line

#: Options passed to :func:`drumflow.simulate` only when the user gives them: the API
#: refuses an option that the chosen method does not use, and fills in its own defaults.
ONLY_IF_GIVEN = ("dt", "method", "rtol", "atol", "chains")


@click.command("simulate", cls=DrumCommand)
@model_options
@click.option(
    "--omega", type=float, default=None, help="Drive omega (the start of a ramp if --rate is given); or give --rpm."
)
@drum_options
@click.option(
    "--noise", type=float, default=0.0, show_default=True, help="D0: <eta(t) eta(t')> = D0 delta(t-t') on theta."
)
@click.option("--avalanches", "-n", type=int, default=None, help="Stop after N avalanches.")
@click.option("--t-end", type=float, default=None, help="Stop at this time instead.")
@seed_option
@click.option("--dt", type=float, default=None, help=f"Fixed step of --method heun [default: {D.DEFAULT_DT:g}].")
@click.option(
    "--method",
    type=click.Choice(["auto", "dopri5", "heun", "fast"]),
    default=None,
    help="auto: dopri5 without noise; fast for noisy statistics at constant omega with -n; heun otherwise "
    "(a ramp, --t-end, --sample-every, --v0). dopri5: adaptive Dormand-Prince; fast: exact loading and "
    "adaptive slip steps on parallel chains; heun: stochastic Heun at a fixed --dt. [default: auto]",
)
@click.option(
    "--rtol", type=float, default=None, help=f"Relative tolerance (deterministic) [default: {D.DEFAULT_RTOL:g}]."
)
@click.option(
    "--atol", type=float, default=None, help=f"Absolute tolerance (deterministic) [default: {D.DEFAULT_ATOL:g}]."
)
@click.option(
    "--chains",
    type=int,
    default=None,
    help=f"Independent trajectories (noisy runs; 1: one continuous trajectory) [default: {D.DEFAULT_CHAINS} for fast, 1 for heun].",
)
@click.option(
    "--rate", type=float, default=None, help="Ramp omega at |d omega/dt| = RATE from --omega to --omega-stop."
)
@click.option("--omega-stop", type=float, default=None, help="End point of the ramp.")
@click.option("--v0", type=float, default=0.0, show_default=True, help="Initial velocity.")
@click.option("--theta0", type=float, default=None, help="Initial angle [default: theta_r].")
@click.option(
    "--microslip-threshold",
    type=float,
    default=D.MICROSLIP_THRESHOLD,
    show_default=True,
    help="Slips with a lower peak are micro-slips.",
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
    help=f"A slip longer than this is continuous flow [default: max({D.DEFAULT_MAX_SLIP:g}, {D.MAX_SLIP_RHO_MARGIN:g}/rho)].",
)
@click.option(
    "--out", "-o", type=click.Path(dir_okay=False), default=None, help="Write the avalanche table (.csv or .parquet)."
)
@overwrite_option
@json_option
@quiet_option
@click.pass_context
def simulate_cmd(
    ctx, alpha, alpha1, beta, rho, law, omega, grain_diameter, drum_length, rpm, noise, avalanches, t_end, seed, dt, method, rtol, atol, chains, rate,
    omega_stop, v0, theta0, microslip_threshold, sample_every, samples_out, t_max, max_slip, out, as_json, quiet,
):  # fmt: skip
    """Simulate the drum and print the avalanche table's summary (or all of it with --json).

    Ctrl-C stops the run within about a second: the avalanches completed so far are written
    to NAME.interrupted.SUFFIX beside --out (marked "interrupted" in its metadata), --out
    itself is not written, and the exit code is 130. An existing --out is kept unless
    --overwrite is given. Inputs that could not finish (a step too small for the run, a noise
    past the vertical, a count of avalanches at a drive where none come) are refused at once.

    \b
    Examples:
      drumflow simulate --omega 3e-4 --avalanches 5
      drumflow simulate --omega 3e-4 --noise 1e-8 -n 2000 --seed 1 --json
      drumflow simulate --omega 4.5e-4 --rate 1e-9 --omega-stop 4.9e-4 --sample-every 1 --samples-out ramp.csv
      drumflow simulate --grain-diameter 1mm --drum-length 2m --rpm 0.28 -n 5

    With --grain-diameter the summary adds each phase in seconds and --json a "units" block
    (the drum's scales and the drive in rad/s and rpm); --rate, --omega-stop and the other
    options stay in model units (drumflow units converts them).
    """
    from ..interrupt import RunInterrupted
    from ..io import write_table
    from ..limits import check_noise_range
    from ..protocol import constant, ramp

    omega, rho, scales = resolve_drum(ctx, omega, rpm, grain_diameter, drum_length, rho)
    model = make_model(alpha, alpha1, beta, rho, law)
    if (rate is None) != (omega_stop is None):
        raise OptionError("give --rate and --omega-stop together for a ramp")
    if rate is None and math.isfinite(omega) and not omega > 0:
        raise OptionError(
            f"--omega {omega:g} must be > 0 for a constant drive (a drum at rest never avalanches; "
            "a ramp, --rate with --omega-stop, may start or end at 0)"
        )
    if avalanches is None and t_end is None and rate is None:
        raise OptionError("give --avalanches N or --t-end T")
    if samples_out is not None and sample_every is None:
        raise OptionError("--samples-out needs --sample-every")
    if t_max is not None and math.isfinite(t_max) and not t_max > 0:
        raise OptionError(f"--t-max {t_max:g} must be > 0 (the hard time limit of the run)")
    check_distinct_paths(("--out", out), ("--samples-out", samples_out))
    # fail before computing anything, so that nothing computed is lost to a bad path
    for path in (out, samples_out):
        if path is not None:
            check_output_path(path)
    proto = constant(omega) if rate is None else ramp(omega, omega_stop, rate)
    # the fastest drive of the run: if even there the noise swamps the loading, it does everywhere
    check_noise_range(model, omega if rate is None else max(omega, omega_stop), noise)  # an error before a warning
    warn_noise(model, omega if rate is None else max(omega, omega_stop), noise)
    warn_drive(model, omega if rate is None else max(omega, omega_stop))
    given = {"dt": dt, "method": method, "rtol": rtol, "atol": atol, "chains": chains}
    extra = {k: given[k] for k in ONLY_IF_GIVEN if given[k] is not None}
    from ..simulation import simulate

    try:
        run = simulate(
            model,
            protocol=proto,
            noise=noise,
            avalanches=avalanches,
            t_end=t_end,
            seed=seed,
            v0=v0,
            theta0=theta0,
            microslip_threshold=microslip_threshold,
            sample_every=sample_every,
            t_max=t_max,
            max_slip=max_slip,
            progress=not quiet,
            **extra,
        )
    except RunInterrupted as stopped:
        keep_interrupted(stopped.result, out, meta_extra={"seed_int": seed})
        raise click.exceptions.Exit(130) from None
    if avalanches is not None and run.regime == "intermittent" and run.n_avalanches < avalanches:
        # the run met its time limit first: say so, or a short table reads as the answer
        limit = "--t-end" if t_end is not None and run.t_final >= t_end else "--t-max"
        msg = (
            f"the run reached its time limit ({limit}) with {run.n_avalanches} of the {avalanches} avalanches asked for"
        )
        if run.n_microslips:
            msg += (
                f"; {run.n_microslips} slips peaked below --microslip-threshold {microslip_threshold:g} and count as "
                "micro-slips (at slow drives the pile can creep in them instead of avalanching)"
            )
        warn(msg + (f"; give a larger {limit} to go on" if limit == "--t-max" else ""))
    if avalanches is not None and run.regime == "continuous":
        warn(continuous_note(run.n_avalanches, avalanches, run.metadata.get("continuous_by")))
    meta = {**run.metadata, "seed_int": seed if run.metadata.get("seed") is not None else None}
    if scales is not None:
        meta["units"] = units_block(scales, omega)
    written = []
    if out is not None:
        written += write_table(out, run.columns, meta)
    if samples_out is not None:
        written += write_table(samples_out, run.samples, meta)
    if as_json:
        d = run.to_dict()
        d["metadata"] = meta
        if scales is not None:
            d["units"] = meta["units"]
            d["summary_s"] = physical_summary(d["summary"], scales)
        emit_json(d)
        return
    n_chains = run.metadata.get("chains") or 1
    # several chains: their simulated times add up (so that avalanches / t_final is a rate); say so
    t_label = "t_final" if n_chains == 1 else f"t_final (sum over {n_chains} chains)"
    click.echo(
        f"regime: {run.regime}   avalanches: {run.n_avalanches}   micro-slips: {run.n_microslips}   "
        f"{t_label}: {run.t_final:.6g}"
    )
    click.echo(settings_line(meta))
    s = run.summary()
    if scales is not None:
        click.echo(units_line(scales, omega))
    secs = physical_summary(s, scales) if scales is not None else None
    click.echo(f"{'phase':6s} {'mean':>14s} {'std':>12s} {'n':>8s}" + ("   mean [s]    std [s]" if secs else ""))
    for k, v in s.items():
        # fmt gives "n/a" for a missing value: right-align it in the column's width too
        line = f"{k:6s} {fmt(v['mean'], '14.8g'):>14s} {fmt(v['std'], '12.5g'):>12s} {v['n']:8d}"
        if secs:
            line += f" {fmt(secs[k]['mean'], '10.4g'):>10s} {fmt(secs[k]['std'], '10.3g'):>10s}"
        click.echo(line)
    for p in written:
        click.echo(f"wrote {p}")


def settings_line(meta: dict) -> str:
    """The settings a run used, from its metadata: method, and dt, rtol, atol, chains where set."""
    parts = [f"method: {meta.get('method')}"]
    for key in ("dt", "rtol", "atol", "chains"):
        if meta.get(key) is not None:
            parts.append(f"{key}: {meta[key]:g}")
    return "   ".join(parts)
