"""``drumflow series``: measured angle series — detect their avalanches, make synthetic ones, compare with the model.

Three commands (``docs/howto/angle-series.md``):

* ``detect FILE``: the avalanche table of a record (``time_s,angle_deg`` CSV), printed as a
  summary and saved with ``--output``;
* ``synth OUT.csv``: the model filmed at a frame rate with measurement noise, and its true table;
* ``compare FILE``: the record's table beside the model's at the same drive, with two-sample tests.

The module imports click only; the numerical libraries load inside the commands.
"""

from __future__ import annotations

import math

import click

from ._common import (
    DrumCommand,
    OptionError,
    check_distinct_paths,
    check_figure_path,
    check_output_path,
    emit_json,
    fmt,
    json_option,
    make_model,
    model_options,
    overwrite_option,
    save_figure,
    seed_option,
    warn,
    warn_drive,
    warn_noise,
)
from ._drum import drum_options, resolve_drum, units_block, units_line

__all__ = ["series"]


def detection_report(table):
    """:func:`drumflow.series.detection_report`, imported when called (it loads pandas and scipy)."""
    from ..series import detection_report as report

    return report(table)


@click.group("series", context_settings={"help_option_names": ["-h", "--help"]})
def series() -> None:
    """Measured angle series (time_s, angle_deg): their avalanches as the model's table, beside the model.

    The file is a CSV with a header naming time_s (seconds) and angle_deg (degrees), lines starting
    with '#' as comments ('# key: value' before the header as metadata), regular frames.

    Units: --grain-diameter d fixes the model's time unit t0 = sqrt(d/g), --drum-length L (or --rho)
    the coupling rho = 2 d / L, --rpm (or --omega, model units) the drive. Tables are in the model's
    units (time in t0, angles in radians, v in sqrt(d g)); the printed summaries give seconds,
    degrees and m/s beside them.
    """


def _scales(ctx, omega, rpm, grain_diameter, drum_length, rho):
    """The drive (model units) and the drum's scales; a series needs the grain diameter (its time is in s)."""
    if grain_diameter is None:
        raise OptionError("give --grain-diameter: the series' time is in seconds, the model's in sqrt(d/g)")
    omega, rho, scales = resolve_drum(ctx, omega, rpm, grain_diameter, drum_length, rho)
    if not (math.isfinite(omega) and omega > 0):
        raise OptionError(f"--omega {omega:g} must be > 0 (a drum at rest never avalanches)")
    return omega, scales


def _detect_options(f):
    """The detector's options (shared by detect and compare)."""
    for decorator in reversed(
        (
            click.option(
                "--min-drop",
                type=float,
                default=None,
                help="Smallest angle drop of an avalanche, degrees (the prominence of its maximum) "
                "[default: 10 times the measured noise, at least 0.01].",
            ),
            click.option(
                "--angle-noise",
                "angle_noise_deg",
                type=float,
                default=None,
                help="Measurement noise per frame, degrees [default: estimated from the second differences].",
            ),
            click.option(
                "--velocity-tolerance",
                type=float,
                default=0.03,
                show_default=True,
                help="Largest noise of the estimated velocity v = (omega - dtheta/dt)/(rho tan theta), units of "
                "sqrt(d g): the smoothing window grows until it is met.",
            ),
            click.option(
                "--max-window",
                type=float,
                default=60.0,
                show_default=True,
                help="Widest smoothing window, model time units t0.",
            ),
            click.option(
                "--max-relative-error",
                type=float,
                default=0.2,
                show_default=True,
                help="A column whose expected error (on the model) exceeds this fraction of its typical value is NaN.",
            ),
        )
    ):
        f = decorator(f)
    return f


def _check_detect_options(opts: dict) -> None:
    """The detector's options, refused in the command line's words."""
    for key, option, nonneg in (
        ("min_drop", "--min-drop", False), ("angle_noise_deg", "--angle-noise", True),
        ("velocity_tolerance", "--velocity-tolerance", False), ("max_window", "--max-window", False),
        ("max_relative_error", "--max-relative-error", False),
    ):  # fmt: skip
        x = opts.get(key)
        if x is None:
            continue
        if not (math.isfinite(x) and (x >= 0 if nonneg else x > 0)):
            raise OptionError(f"{option} {x:g} must be a finite number {'>= 0' if nonneg else '> 0'}")


def _detect(path, scales, omega, model, opts: dict, *, correct: bool = True, seed: int = 0):
    from ..series import detect_avalanches, read_angle_series

    _check_detect_options(opts)

    record = read_angle_series(path)
    table = detect_avalanches(record, scales, omega, model, correct=correct, seed=seed, **opts)
    return record, table


def _stat_rows(table, scales) -> list[tuple[str, str, dict]]:
    """``(name, physical unit, {n, mean, std, mean_phys, std_phys, factor})`` of the summarised quantities
    (``factor``: the physical value of one model unit)."""
    import numpy as np

    from ..series import durations

    t0 = scales.time_unit
    out = []
    spec = (
        ("tau_A", "s", t0), ("duration", "s", t0), ("tau_B", "s", t0), ("tau_C", "s", t0), ("tau_D", "s", t0),
        ("theta_B", "deg", 180.0 / math.pi), ("theta_A", "deg", 180.0 / math.pi),
        ("v_peak", "m/s", scales.velocity_unit),
    )  # fmt: skip
    for name, unit, factor in spec:
        x = durations(table) if name == "duration" else table[name].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        mean = float(np.mean(x)) if x.size else float("nan")
        std = float(np.std(x, ddof=1)) if x.size > 1 else float("nan")
        stats = {"n": int(x.size), "mean": mean, "std": std, "mean_phys": mean * factor, "std_phys": std * factor}
        out.append((name, unit, {**stats, "factor": factor}))
    return out


def _echo_detection(record, table, report, scales, omega) -> None:
    click.echo(
        f"series: {record.n_frames} frames at {record.frame_rate:.6g} frames/s "
        f"(interval {record.frame_interval:.6g} s = {report.frame_interval:.4g} t0) over {record.duration:.6g} s"
    )
    click.echo(units_line(scales, omega))
    click.echo(
        f"noise: {report.angle_noise_deg:.3g} deg per frame   min drop: {report.min_drop_deg:.3g} deg   window: "
        f"{report.window_frames} frames ({report.window:.3g} t0)   v-hat noise: {report.velocity_noise:.3g} "
        f"(tolerance {report.velocity_tolerance:g})   D0 of the loading: {fmt(report.loading_noise['D0'], '.3g')}"
    )
    corr = "yes (on the model)" if report.corrected else "no"
    click.echo(f"avalanches: {report.n_avalanches}   dropped at the ends: {report.rejected}   corrected: {corr}")
    unit_model = {"s": "t0", "deg": "rad", "m/s": "sqrt(dg)"}
    click.echo(
        f"{'quantity':9s} {'mean':>11s} {'std':>10s} {'':9s} {'mean':>10s} {'std':>9s} {'error':>9s} {'':4s} {'n':>5s}"
    )
    for name, unit, s in _stat_rows(table, scales):
        # the expected error (found on the model) in the physical unit, beside the std
        err = report.expected_error.get(name, float("nan")) * s["factor"]
        click.echo(
            f"{name:9s} {fmt(s['mean'], '.6g'):>11s} {fmt(s['std'], '.4g'):>10s} {unit_model[unit]:9s} "
            f"{fmt(s['mean_phys'], '.5g'):>10s} {fmt(s['std_phys'], '.3g'):>9s} {fmt(err, '.3g'):>9s} {unit:4s} "
            f"{s['n']:5d}"
        )
    if report.corrected:
        click.echo("(error: the expected error of one value after the correction, found on the model)")
    ratio = report.loading_rate_ratio
    if math.isfinite(ratio) and abs(ratio - 1.0) > 0.1:
        warn(
            f"the angle rises at {ratio:.3g} times the drive during loading: the drum's rpm is not the one given, "
            "or the angle is not the drum's"
        )
    for note in report.notes:
        click.echo(f"note: {note}")


@series.command("detect", cls=DrumCommand)
@click.argument("file", type=click.Path(dir_okay=False))
@drum_options
@click.option("--omega", type=float, default=None, help="Drive in model units, instead of --rpm.")
@model_options
@click.option(
    "--model/--no-model",
    "use_model",
    default=True,
    show_default=True,
    help="Use the model (the options above) for D (the fold) and to correct the detector's bias.",
)
@_detect_options
@click.option(
    "--no-correct", is_flag=True, help="Report the events as the frames show them (no correction on the model)."
)
@seed_option
@click.option(
    "--output",
    "-o",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the avalanche table (.csv or .parquet).",
)
@click.option(
    "--figure",
    type=click.Path(dir_okay=False),
    default=None,
    help="Save the record with its avalanches and their distributions (.png/.pdf/.svg).",
)
@overwrite_option
@json_option
@click.pass_context
def detect_cmd(
    ctx, file, rpm, drum_length, grain_diameter, omega, alpha, alpha1, beta, rho, law, use_model, min_drop,
    angle_noise_deg, velocity_tolerance, max_window, max_relative_error, no_correct, seed, output, figure, as_json,
):  # fmt: skip
    """The avalanches of a measured angle series, as the model's avalanche table.

    B (onset), C (peak of the velocity), D (the fold) and A (stop) are the model's definitions
    (docs/model.md); the velocity is estimated from the angle, v = (omega - dtheta/dt)/(rho tan theta).
    Columns that the frame rate and the noise cannot resolve are NaN; the summary says which,
    with each column's expected error found on the model.

    \b
    Examples:
      drumflow series detect run1.csv --grain-diameter 1mm --drum-length 2m --rpm 0.28
      drumflow series detect run1.csv --grain-diameter 1mm --rpm 0.28 -o run1-avalanches.parquet --json
    """
    omega, scales = _scales(ctx, omega, rpm, grain_diameter, drum_length, rho)
    model = make_model(alpha, alpha1, beta, scales.rho, law) if use_model else None
    for path in (output,):
        if path is not None:
            check_output_path(path)
    if figure is not None:
        check_figure_path(figure)
    opts = {
        "min_drop": min_drop, "angle_noise_deg": angle_noise_deg, "velocity_tolerance": velocity_tolerance,
        "max_window": max_window, "max_relative_error": max_relative_error,
    }  # fmt: skip
    record, table = _detect(file, scales, omega, model, opts, correct=not no_correct, seed=seed)
    report = detection_report(table)
    meta = _metadata(file, scales, omega, model, report)
    written = []
    if output is not None:
        from ..io import write_table

        written += write_table(output, table, meta)
    if figure is not None:
        from ..plotting.series import plot_series_comparison

        if len(table):
            save_figure(plot_series_comparison(record, table, scales=scales), figure)
            written.append(figure)
        else:
            warn("no avalanches detected: no figure")
    if as_json:
        emit_json(
            {
                "file": str(file),
                "n_avalanches": len(table),
                "units": units_block(scales, omega),
                "model": None if model is None else model.params(),
                "detection": report.to_dict(),
                "summary": {name: {**s, "unit": unit} for name, unit, s in _stat_rows(table, scales)},
            }
        )
        return
    _echo_detection(record, table, report, scales, omega)
    for p in written:
        click.echo(f"wrote {p}")


def _metadata(file, scales, omega, model, report) -> dict:
    from .._version import __version__

    return {
        "drumflow_version": __version__,
        "source": "drumflow series detect",
        "series_file": str(file),
        "units": units_block(scales, omega),
        "model": None if model is None else model.params(),
        "omega": omega,
        "detection": report.to_dict(),
    }


@series.command("synth", cls=DrumCommand)
@click.argument("out", type=click.Path(dir_okay=False))
@drum_options
@click.option("--omega", type=float, default=None, help="Drive in model units, instead of --rpm.")
@model_options
@click.option("--frame-rate", type=float, required=True, help="Frames per second.")
@click.option(
    "--angle-noise",
    type=float,
    default=0.05,
    show_default=True,
    help="Measurement noise: standard deviation per frame, degrees.",
)
@click.option("--avalanches", "-n", type=int, required=True, help="Avalanches in the record.")
@click.option(
    "--noise",
    type=float,
    default=0.0,
    show_default=True,
    help="The model's noise D0: <eta(t) eta(t')> = D0 delta(t - t') on theta (rad^2 per t0).",
)
@seed_option
@click.option(
    "--truth",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the model's avalanche table (.csv or .parquet).",
)
@overwrite_option
@json_option
@click.pass_context
def synth_cmd(
    ctx, out, rpm, drum_length, grain_diameter, omega, alpha, alpha1, beta, rho, law, frame_rate, angle_noise,
    avalanches, noise, seed, truth, as_json,
):  # fmt: skip
    """Film the model: its surface angle at a frame rate (time_s, angle_deg), with measurement noise.

    The record holds AVALANCHES complete avalanches and stops half-way through the loading
    after the last; --truth writes the model's own table of them (model units).

    \b
    Examples:
      drumflow series synth run1.csv --grain-diameter 1mm --drum-length 2m --rpm 0.28 --frame-rate 25 -n 100
      drumflow series synth noisy.csv --grain-diameter 1mm --rpm 0.28 --frame-rate 100 --angle-noise 0.1 \\
          --noise 1e-8 -n 200 --seed 1 --truth noisy-truth.csv
    """
    from pathlib import Path

    omega, scales = _scales(ctx, omega, rpm, grain_diameter, drum_length, rho)
    model = make_model(alpha, alpha1, beta, scales.rho, law)
    if not (math.isfinite(frame_rate) and frame_rate > 0):
        raise OptionError(f"--frame-rate {frame_rate:g} must be > 0 (frames per second)")
    if not (math.isfinite(angle_noise) and angle_noise >= 0):
        raise OptionError(f"--angle-noise {angle_noise:g} must be >= 0 (degrees)")
    if avalanches < 1:
        raise OptionError(f"--avalanches {avalanches} must be >= 1")
    check_output_path(out, table=False)
    if Path(out).suffix.lower() != ".csv":
        raise OptionError(f"OUT {out!r}: an angle series is a .csv file")
    if truth is not None:
        check_output_path(truth)
        check_distinct_paths(("OUT", out), ("--truth", truth))
    warn_noise(model, omega, noise)
    warn_drive(model, omega)
    from ..series import synthetic_series, write_angle_series

    record, table = synthetic_series(
        model, omega, scales, frame_rate=frame_rate, angle_noise_deg=angle_noise, avalanches=avalanches,
        noise=noise, seed=seed,
    )  # fmt: skip
    written = [write_angle_series(out, record)]
    if truth is not None:
        from .._version import __version__
        from ..io import write_table

        meta = {
            "drumflow_version": __version__, "source": "drumflow series synth", "series_file": str(out),
            "units": units_block(scales, omega), "model": model.params(), "omega": omega, "noise": noise,
            "seed_int": seed, "frame_rate_hz": frame_rate, "angle_noise_deg": angle_noise,
        }  # fmt: skip
        written += write_table(truth, table, meta)
    if as_json:
        emit_json(
            {
                "file": str(out),
                "frames": record.n_frames,
                "frame_rate_hz": record.frame_rate,
                "duration_s": record.duration,
                "n_avalanches": len(table),
                "units": units_block(scales, omega),
                "model": model.params(),
                "noise": noise,
                "angle_noise_deg": angle_noise,
                "seed": seed,
            }
        )
        return
    click.echo(
        f"{record.n_frames} frames at {record.frame_rate:g} frames/s over {record.duration:.6g} s: "
        f"{len(table)} avalanches, angle noise {angle_noise:g} deg, D0 = {noise:g}"
    )
    click.echo(units_line(scales, omega))
    for p in written:
        click.echo(f"wrote {p}")


def _noise_value(text: str) -> float | None:
    """``--noise``: a number, or ``estimate`` (``None``: the D0 fitted to the record's loading phases)."""
    if text.strip().lower() == "estimate":
        return None
    try:
        value = float(text)
    except ValueError:
        raise OptionError(f"--noise {text!r} is neither a number (D0) nor 'estimate'") from None
    if not (math.isfinite(value) and value >= 0):
        raise OptionError(f"--noise {text} must be a finite number >= 0 (D0), or 'estimate'")
    return value


@series.command("compare", cls=DrumCommand)
@click.argument("file", type=click.Path(dir_okay=False))
@drum_options
@click.option("--omega", type=float, default=None, help="Drive in model units, instead of --rpm.")
@model_options
@click.option(
    "--noise",
    "noise_text",
    default="estimate",
    show_default=True,
    help="The model's D0 (rad^2 per t0), or 'estimate': the D0 fitted to the record's loading phases.",
)
@click.option(
    "--avalanches", "-n", type=int, default=None, help="Avalanches of the model [default: as many as detected]."
)
@click.option(
    "--model-table",
    type=click.Choice(["detected", "true"]),
    default="detected",
    show_default=True,
    help="detected: the model filmed at the record's frame rate and noise and read by the same detector "
    "(the same measurement errors on both sides); true: the model's own table.",
)
@_detect_options
@seed_option
@click.option("--figure", type=click.Path(dir_okay=False), default=None, help="Save the comparison (.png/.pdf/.svg).")
@overwrite_option
@json_option
@click.pass_context
def compare_cmd(
    ctx, file, rpm, drum_length, grain_diameter, omega, alpha, alpha1, beta, rho, law, noise_text, avalanches,
    model_table, min_drop, angle_noise_deg, velocity_tolerance, max_window, max_relative_error, seed, figure,
    as_json,
):  # fmt: skip
    """A record's avalanches beside the model's at the same drive: the same statistics, two-sample tests.

    The record is read as by 'detect' (with the model); the model is run at the same drive for
    as many avalanches (with its noise D0 given or fitted to the record's loading phases). For
    each quantity (tau_A, the duration t_A - t_B, theta_B, theta_A, and tau_B, tau_C, tau_D,
    v_peak where both have them) the summary gives the mean and standard deviation of both and
    the p-values of the Kolmogorov-Smirnov and Anderson-Darling two-sample tests.

    \b
    Examples:
      drumflow series compare run1.csv --grain-diameter 1mm --drum-length 2m --rpm 0.28 --figure run1.png
      drumflow series compare run1.csv --grain-diameter 1mm --rpm 0.28 --noise 1e-8 --model-table true --json
    """
    omega, scales = _scales(ctx, omega, rpm, grain_diameter, drum_length, rho)
    model = make_model(alpha, alpha1, beta, scales.rho, law)
    noise = _noise_value(noise_text)
    if avalanches is not None and avalanches < 2:
        raise OptionError(f"--avalanches {avalanches} must be >= 2 (a sample to compare)")
    if figure is not None:
        check_figure_path(figure)
    opts = {
        "min_drop": min_drop, "angle_noise_deg": angle_noise_deg, "velocity_tolerance": velocity_tolerance,
        "max_window": max_window, "max_relative_error": max_relative_error,
    }  # fmt: skip
    record, table = _detect(file, scales, omega, model, opts, seed=seed)
    report = detection_report(table)
    if len(table) < 2:
        raise OptionError(f"{len(table)} avalanche(s) detected in {file!r}: too few to compare")
    if noise is None:
        d0 = report.loading_noise.get("D0")
        noise = float(d0) if d0 is not None and math.isfinite(d0) else 0.0
    n = avalanches or len(table)
    warn_noise(model, omega, noise)
    warn_drive(model, omega)
    from ..series import compare, detect_avalanches, synthetic_series

    if model_table == "detected":
        sigma = report.loading_noise.get("sigma")
        sigma_deg = math.degrees(sigma) if sigma is not None and math.isfinite(sigma) else report.angle_noise_deg
        filmed, _ = synthetic_series(
            model, omega, scales, frame_rate=record.frame_rate, angle_noise_deg=sigma_deg, avalanches=n,
            noise=noise, seed=seed + 1,
        )  # fmt: skip
        other = detect_avalanches(filmed, scales, omega, model, seed=seed, **opts)
    else:
        from ..simulation import simulate

        other = simulate(model, omega=omega, avalanches=n, noise=noise, seed=seed + 1).avalanches
    result = compare(table, other, omega=omega, model=model)
    if figure is not None:
        from ..plotting.series import plot_series_comparison

        save_figure(
            plot_series_comparison(
                record, table, other, scales=scales, comparison=result, labels=("measured", f"model ({model_table})")
            ),
            figure,
        )
    if as_json:
        emit_json(
            {
                "file": str(file),
                "units": units_block(scales, omega),
                "model": model.params(),
                "noise": noise,
                "model_table": model_table,
                "detection": report.to_dict(),
                "comparison": result.to_dict(),
            }
        )
        return
    click.echo(units_line(scales, omega))
    click.echo(
        f"measured: {result.n_measured} avalanches ({record.frame_rate:g} frames/s, noise "
        f"{report.angle_noise_deg:.3g} deg)   model: {result.n_model} ({model_table}, D0 = {noise:.3g})"
    )
    t0 = scales.time_unit
    factor = {"tau_A": t0, "duration": t0, "tau_B": t0, "tau_C": t0, "tau_D": t0, "v_peak": scales.velocity_unit}
    unit = {"v_peak": "m/s", "theta_B": "deg", "theta_A": "deg"}
    click.echo(
        f"{'quantity':9s} {'unit':4s} {'measured mean':>14s} {'std':>9s} {'model mean':>12s} {'std':>9s} "
        f"{'KS p':>9s} {'AD p':>9s}"
    )
    for q in result.quantities:
        f = factor.get(q.name, 180.0 / math.pi)
        u = unit.get(q.name, "s")
        ad = fmt(q.ad_pvalue, ".3g") + ("*" if q.ad_pvalue_capped else "")
        click.echo(
            f"{q.name:9s} {u:4s} {fmt(q.measured['mean'] * f, '.6g'):>14s} {fmt(q.measured['std'] * f, '.3g'):>9s} "
            f"{fmt(q.model['mean'] * f, '.6g'):>12s} {fmt(q.model['std'] * f, '.3g'):>9s} "
            f"{fmt(q.ks_pvalue, '.3g'):>9s} {ad:>9s}"
        )
    click.echo("(*: the Anderson-Darling p-value is capped to [0.001, 0.25])")
    if figure is not None:
        click.echo(f"wrote {figure}")
