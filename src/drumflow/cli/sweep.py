"""``drumflow sweep``: parameter sweeps on Dask, and ``drumflow sweep plot`` for their figures.

The group runs a sweep when called with options (``drumflow sweep --omega ...``);
``drumflow sweep run`` is the same command by name. Bad input raises
:class:`drumflow.model.ParameterError`; the main entry point prints it as one
line and exits with code 2.
"""

from __future__ import annotations

import json
from pathlib import Path

import click
from click.core import ParameterSource

from .. import paper, registry
from ..friction import LAWS
from ..io import to_jsonable
from ..model import ParameterError
from ._common import MODEL_DEFAULTS, num, translate, warn_noise

__all__ = ["sweep"]

_GRID_HELP = "grid: v | start:stop:count[:log] | a,b,c (e.g. {ex})"
_AXES = (
    ("omega", "3e-4:4.8e-4:16", "drum angular velocity omega"),
    ("noise", "0,1e-9,1e-8", "noise D0"),
    ("cells", "2,4,8,16", "columns N of the spatial drum (spatial)"),
    ("rate", "1e-10:1e-8:5:log", "ramp rate |d omega/dt| (ramp)"),
    ("alpha", "0.9:1.1:3", "model parameter alpha"),
    ("alpha1", "2", "model parameter alpha1"),
    ("beta", "0.5", "model parameter beta"),
    ("rho", "1e-3", "model parameter rho"),
)
#: option name -> (measurement option, type, help)
_MEASURE_OPTIONS = (
    ("method", "method", str, "integrator of noisy stats chunks: fast (exact loading, adaptive steps) or heun [fast]"),
    ("dt", "dt", float, "step of the heun scheme (stats with --method heun, regime, ramp)"),
    ("microslip-threshold", "microslip_threshold", float, "slips with a lower peak are micro-slips (stats)"),
    ("max-slip", "max_slip", float, "a slip longer than this is continuous flow (stats) [max(2e4, 20/rho)]"),
    ("hist-bins", "hist_bins", int, "log-spaced histogram bins of tau (stats) [64]"),
    ("hist-range", None, str, "histogram range LO:HI of tau (stats) [0.1:1e5]"),
    (
        "observe",
        "observe",
        float,
        "a run that slides this long is continuous flow, from either start (regime) [200/rho]",
    ),
    ("perturbation", "perturbation", float, "theta offset of the start from the steady state (regime) [1e-4]"),
    ("omega-low", "omega_low", float, f"lower end of the ramp (ramp) [{num(paper.RAMP_LOW)}]"),
    ("omega-high", "omega_high", float, f"upper end of the ramp (ramp) [{num(paper.RAMP_HIGH)}]"),
    ("rel-tol", "rel_tol", float, "relative width of the bracket of omega_c (slowdown) [1e-12]"),
    ("layer", "layer", str, "flowing-layer thickness law, drum or cell (spatial) [drum]"),
    ("kappa", "kappa", float, "momentum coupling of sliding neighbours (spatial) [0]"),
)


def run_options(f):
    """All options of a sweep run (shared by the group and ``sweep run``)."""
    opts = [
        click.option(
            "--measure",
            "-m",
            type=click.Choice(list(registry.measurement_names())),  # names only: --help imports no measurement
            default="stats",
            show_default=True,
            help="stats: avalanche table summary and histograms; regime: intermittent/continuous/bistable "
            "from stick and from the steady state; ramp: omega_+-; slowdown: omega_c; spatial: the spatial drum "
            "of --cells columns (avalanche durations, sizes, extents, regime).",
        ),
    ]
    for name, ex, text in _AXES:
        opts.append(click.option(f"--{name}", type=str, default=None, help=f"{text}; {_GRID_HELP.format(ex=ex)}"))
    opts.append(
        click.option(
            "--law",
            type=click.Choice(list(LAWS)),
            default=None,
            help=f"Dry-friction law of every model of the grid (drumflow.friction) [{MODEL_DEFAULTS['law']}].",
        )
    )
    opts += [
        click.option("--replicates", type=int, default=None, help="N replicate seeds per point (a 'replicate' axis)."),
        click.option(
            "--omega-window",
            type=int,
            default=None,
            help="Add N omega points across the window where intermittent and continuous flow coexist "
            "(from the Hopf point to the end of stick-slip, D0 = 0, computed for the model).",
        ),
        click.option(
            "--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Seed of the sweep (>= 0)."
        ),
        click.option("--chunk-size", type=int, default=None, help="Work per task [stats: 10000 avalanches]."),
        click.option("--chunks", type=int, default=None, help="Tasks per grid point [stats: 1; ramp: 4 offsets]."),
    ]
    for name, _key, typ, text in _MEASURE_OPTIONS:
        opts.append(click.option(f"--{name}", type=typ, default=None, help=text.capitalize() + "."))
    opts.append(
        click.option(
            "--set",
            "set_options",
            metavar="NAME=VALUE",
            multiple=True,
            default=(),
            help="Any option of the measurement by its API name (repeatable), e.g. --set hist_bins=32: "
            "for a measurement's options without a flag of their own. The value is read as a number, "
            "true/false/none, or else text.",
        )
    )
    opts += [
        click.option("--out", "-o", type=click.Path(dir_okay=False), default=None, help="Results file (.nc)."),
        click.option("--workers", "-w", type=int, default=None, help="Worker processes of the embedded cluster."),
        click.option("--scheduler", type=str, default=None, help="Address of a running Dask scheduler (tcp://...)."),
        click.option(
            "--connect-timeout", type=float, default=10.0, show_default=True, help="Seconds to reach --scheduler."
        ),
        click.option("--overwrite", is_flag=True, help="Replace results of a different configuration at --out."),
        click.option("--quiet", "-q", is_flag=True, help="No progress bar."),
        click.option("--json", "as_json", is_flag=True, help="Print a JSON summary on stdout."),
    ]
    for o in reversed(opts):
        f = o(f)
    return f


def _hist_range(text: str) -> tuple[float, float]:
    parts = text.split(":")
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise ParameterError(f"--hist-range {text!r} must be LO:HI, e.g. 0.1:1e5") from None
    return lo, hi


def _set_option(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` of ``--set`` as ``(name, value)``: an int, a float, a bool, None, or the text."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not name.isidentifier():
        # a usage error, not a ParameterError: its text is the user's, not to be translated into option names
        raise click.UsageError(f"--set {text!r} must be NAME=VALUE, NAME an option's API name (e.g. NAME=32)")
    value = value.strip()
    words = {"true": True, "false": False, "none": None}
    if value.lower() in words:
        return name, words[value.lower()]
    for kind in (int, float):
        try:
            return name, kind(value)
        except ValueError:
            pass
    return name, value


def build_config(kw: dict):
    """The :class:`drumflow.sweep.SweepConfig` of the command-line options."""
    from ..sweep import make_config, window_omegas
    from ..sweep.grid import MODEL_DIMS, parse_axis

    measure = kw["measure"]
    axes = {name: kw[name] for name, _, _ in _AXES if kw.get(name) is not None}
    if kw.get("replicates") is not None:
        n = kw["replicates"]
        if n < 1:
            raise ParameterError(f"--replicates {n} must be >= 1")
        axes["replicate"] = list(range(n))
    notes: dict = {}
    win = kw.get("omega_window")
    if win is not None:
        if not 2 <= win <= 10_000:
            raise ParameterError(f"--omega-window {win} must be an integer in [2, 10000]")
        if measure not in ("stats", "regime"):
            raise ParameterError("--omega-window places omega points: it needs --measure stats or regime")
        model = _single_model(axes, MODEL_DIMS, law=kw.get("law"))
        extra, info = window_omegas(win, model)
        notes.update(info)
        base = list(parse_axis("omega", axes["omega"])) if "omega" in axes else []
        axes["omega"] = sorted(set(base) | set(extra))
    elif measure in ("regime", "ramp"):
        model = _single_model(axes, MODEL_DIMS, required=False, law=kw.get("law"))
        if model is not None:
            from ..sweep import coexistence_window

            wh, we = coexistence_window(model)
            notes.update(omega_hopf=wh, omega_cycle_end=we)
    options = {} if kw.get("law") is None else {"law": kw["law"]}
    for name, key, _typ, _ in _MEASURE_OPTIONS:
        val = kw.get(name.replace("-", "_"))
        if val is None:
            continue
        if key is None:
            options["hist_min"], options["hist_max"] = _hist_range(val)
        else:
            options[key] = val
    for text in kw.get("set_options") or ():
        key, value = _set_option(text)
        if key in options:
            raise click.UsageError(f"--set {text!r}: {key!r} is already given (by its own option or another --set)")
        options[key] = value
    return make_config(
        measure,
        axes,
        seed=kw["seed"],
        chunk_size=kw.get("chunk_size"),
        chunks=kw.get("chunks"),
        options=options,
        notes=notes,
    )


def _single_model(axes: dict, model_dims, required: bool = True, law: str | None = None):
    from ..model import DrumModel
    from ..sweep.grid import parse_axis

    vals = {}
    for d in model_dims:
        if d in axes:
            v = parse_axis(d, axes[d])
            if len(v) > 1:
                if required:
                    raise ParameterError(f"--omega-window needs one model: --{d} has {len(v)} values")
                return None
            vals[d] = v[0]
    return DrumModel(**vals) if law is None else DrumModel(**vals, law=law)


#: API names in the messages of the configuration's checks -> the options of ``drumflow sweep``.
SWEEP_NAMES = {
    **{key: f"--{name}" for name, key, _typ, _ in _MEASURE_OPTIONS if key is not None},
    "hist_min": "--hist-range LO",
    "hist_max": "--hist-range HI",
    "chunk_size": "--chunk-size",
    "chunks": "--chunks",
    "seed": "--seed",
    "workers": "--workers/-w",
    "connect_timeout": "--connect-timeout",
    "omega window points": "--omega-window",
    "law": "--law",
}


def _in_options(fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, its :class:`ParameterError` messages in the command's option names."""
    try:
        return fn(*args, **kwargs)
    except ParameterError as exc:
        raise ParameterError(translate(str(exc), SWEEP_NAMES)) from None


def _warn_noise(config) -> None:
    """One warning for the grid point where the noise swamps the model most (see ``DrumModel.noise_ratio``)."""
    from ..sweep.measurements import model_of

    opts = config.options_dict
    worst = None
    for idx in config.grid.indices():
        c = config.grid.coords(idx)
        noise = c.get("noise") or 0.0
        omega = c.get("omega") if c.get("omega") is not None else opts.get("omega_high")
        if noise > 0 and omega:
            model = model_of(c, opts)
            r = model.noise_ratio(omega, noise)
            if worst is None or r > worst[0]:
                worst = (r, model, omega, noise)
    if worst is not None:
        warn_noise(*worst[1:])


def _run(kw: dict) -> None:
    from ..model import check_finite
    from ..sweep import run_sweep
    from ..sweep.engine import SweepInterrupted

    if not kw.get("out"):
        raise ParameterError("give --out RESULTS.nc (where the results go)")
    if kw["workers"] is not None and kw["workers"] < 1:
        raise ParameterError(f"--workers/-w {kw['workers']} must be >= 1")
    if kw["scheduler"] is not None and kw["workers"] is not None:
        raise ParameterError("give only one of --scheduler and --workers (the scheduler's cluster has its workers)")
    _in_options(check_finite, "connect_timeout", kw["connect_timeout"], positive=True)
    config = _in_options(build_config, kw)
    if not kw["as_json"]:
        _warn_noise(config)

    def info(line: str) -> None:
        if not line.startswith("interrupted:"):  # reported once, below
            click.echo(line, err=True)

    try:
        res = run_sweep(
            config,
            kw["out"],
            scheduler=kw["scheduler"],
            workers=kw["workers"],
            overwrite=kw["overwrite"],
            progress=not kw["quiet"] and not kw["as_json"],
            connect_timeout=kw["connect_timeout"],
            log=None if kw["as_json"] else info,
        )
    except SweepInterrupted as exc:
        click.echo(f"drumflow: {exc}", err=True)
        raise click.exceptions.Exit(130) from None
    if kw["as_json"]:
        click.echo(json.dumps(to_jsonable(res.to_dict()), indent=2, allow_nan=False))
        return
    click.echo(
        f"wrote {res.path} ({res.n_points} points: {res.n_computed} computed, {res.n_reused} reused; "
        f"{res.n_tasks} tasks on {res.workers} workers) in {res.wall_time:.1f} s"
    )


@click.group("sweep", invoke_without_command=True, context_settings={"help_option_names": ["-h", "--help"]})
@run_options
@click.pass_context
def sweep(ctx: click.Context, **kw) -> None:
    """Parameter sweeps on Dask: a grid over omega, noise, ramp rate, model parameters and seeds.

    \b
    Examples:
      drumflow sweep -m stats  --omega 3e-4:4.7e-4:8 --noise 0,1e-9,1e-8 --chunk-size 500 -o stats.nc
      drumflow sweep -m regime --omega 4.6e-4:4.8e-4:11 --omega-window 12 --noise 0,1e-10,1e-9 -o regime.nc
      drumflow sweep -m ramp   --rate 1e-10:1e-8:5:log --noise 0,1e-9 -o ramp.nc
      drumflow sweep plot regime.nc

    Each point's work is split into chunks (--chunks tasks of --chunk-size), each
    with its own seed: results do not depend on the number of workers. Points are
    saved as they finish; the same command resumes an interrupted sweep.
    By default an embedded Dask cluster with one worker per core (--workers N);
    --scheduler tcp://HOST:PORT uses a running cluster.
    """
    if ctx.invoked_subcommand is not None:
        given = [k for k in kw if ctx.get_parameter_source(k) == ParameterSource.COMMANDLINE]
        if given:
            raise ParameterError(f"options {', '.join('--' + g.replace('_', '-') for g in given)} go after 'run'")
        return
    if all(ctx.get_parameter_source(k) != ParameterSource.COMMANDLINE for k in kw):
        click.echo(ctx.get_help())
        return
    _run(kw)


@sweep.command("run")
@run_options
def run_cmd(**kw) -> None:
    """Run (or resume) a sweep; the same as `drumflow sweep` with options."""
    _run(kw)


@sweep.command("plot")
@click.argument("results", type=click.Path(dir_okay=False))
@click.option("--out", "-o", type=click.Path(dir_okay=False), default=None, help="Figure file [RESULTS.png].")
@click.option("--dpi", type=int, default=130, show_default=True)
@click.option("--overwrite", is_flag=True, help="Replace an existing figure file.")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON summary (the figure written, the sweep) on stdout.")
def plot_cmd(results: str, out: str | None, dpi: int, overwrite: bool, as_json: bool) -> None:
    """Draw a sweep's figure: the phase diagram (regime), omega_+- against the ramp rate (ramp),
    the mean phase durations (stats), omega_c (slowdown), or the avalanches' durations, sizes,
    extent and time sliding against the number of columns N (spatial, a grid over --cells).

    An existing figure file is kept unless --overwrite is given.
    """
    from ..io import FIGURE_FORMATS, check_output_path, save_figure

    if not Path(results).is_file():
        raise ParameterError(f"results file {results!r} does not exist")
    target = Path(out) if out else Path(results).with_suffix(".png")
    if target.suffix.lower() not in FIGURE_FORMATS:
        raise ParameterError(f"--out {str(target)!r}: use .png, .pdf or .svg")
    if not (isinstance(dpi, int) and 20 <= dpi <= 1200):
        raise ParameterError(f"--dpi {dpi} must lie in [20, 1200]")
    if Path(results).resolve() == target.resolve():
        raise ParameterError(f"--out {str(target)!r} is the results file itself")
    check_output_path(target, table=False)
    if target.exists() and not overwrite:
        raise ParameterError(f"figure file {str(target)!r} exists: give --overwrite to replace it, or another --out")
    from ..plotting.sweep import plot_sweep
    from ..sweep import load_sweep

    ds, config = load_sweep(results)
    fig = plot_sweep(ds)
    save_figure(fig, target, dpi=dpi)
    if as_json:
        click.echo(
            json.dumps(
                to_jsonable(
                    {
                        "figure": str(target),
                        "results": str(results),
                        "measurement": config.measurement,
                        "dims": list(config.grid.dims),
                        "shape": list(config.grid.shape),
                        "n_points": config.grid.size,
                        "n_points_done": int(ds.attrs.get("n_points_done", int(ds["done"].sum()))),
                    }
                ),
                indent=2,
                allow_nan=False,
            )
        )
        return
    click.echo(f"wrote {target}")
