"""``drumflow spatial simulate``: the spatially extended drum (``drumflow.spatial``)."""

from __future__ import annotations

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
    overwriting,
    quiet_option,
    save_figure,
    warn,
)

__all__ = ["spatial"]


@click.group("spatial", context_settings={"help_option_names": ["-h", "--help"]})
def spatial() -> None:
    """The spatially extended drum, theta(x, t): N columns with local stick-slip (docs/spatial.md)."""


@spatial.command("simulate", cls=DrumCommand)
@model_options
@click.option("--cells", "-N", type=int, default=2, show_default=True, help="Columns N >= 2 (N - 1 interfaces).")
@click.option("--omega", type=float, required=True, help="Constant drive omega.")
@click.option(
    "--noise",
    type=float,
    default=0.0,
    show_default=True,
    help="D0, the noise on the mean surface angle (see --noise-mode).",
)
@click.option("--avalanches", "-n", type=int, default=None, help="Stop after N avalanches.")
@click.option("--t-end", type=float, default=None, help="Stop at this time instead.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the noise.")
@click.option("--kappa", type=float, default=0.0, show_default=True, help="Momentum coupling of sliding neighbours.")
@click.option(
    "--theta-m-spread",
    type=float,
    default=0.0,
    show_default=True,
    help="Quenched disorder: interface j has theta_m + s (2 u_j - 1), u_j uniform (radians).",
)
@click.option("--disorder-seed", type=int, default=0, show_default=True, help="Seed of the quenched thresholds u_j.")
@click.option(
    "--layer",
    type=click.Choice(["drum", "cell"]),
    default="drum",
    show_default=True,
    help="Flowing-layer thickness law.",
)
@click.option(
    "--noise-mode",
    type=click.Choice(["drive", "local"]),
    default=D.SPATIAL_NOISE_MODE,
    show_default=True,
    help="drive: the paper's eta, a fluctuation of the rotation common to the whole surface (a rigid rotation "
    "by sqrt(D0 dt) xi each step); local: independent noise on each interface, of intensity D0 (N - 1) each "
    "(the mean angle gets D0 either way).",
)
@click.option(
    "--method",
    type=click.Choice(["rk4", "heun", "adaptive"]),
    default=None,
    help="Noisy solver: rk4 (fixed --dt, 4th order), heun (fixed --dt, 2nd order) or adaptive "
    "(error-controlled Heun steps, at most --dt). [default: the faster at its default step, rk4; heun where "
    "RK4's stability limit caps its step, at many cells]",
)
@click.option(
    "--dt",
    type=float,
    default=None,
    help=f"Step of the noisy solver (adaptive: the longest step) [default: rk4 {D.SPATIAL_RK4_DT:g}, heun "
    f"{D.DEFAULT_DT:g}, or 0.9 of the scheme's stability limit where that is smaller; adaptive 2].",
)
@click.option(
    "--rtol",
    type=float,
    default=None,
    help=f"Tolerance of the noise-free solver [default: {D.DEFAULT_RTOL:g}] or of the adaptive one [default: 1e-4].",
)
@click.option("--atol", type=float, default=None, help="Absolute tolerance of the adaptive solver [default: 1e-5].")
@click.option(
    "--chains", type=int, default=1, show_default=True, help="Independent noisy trajectories sharing the avalanches."
)
@click.option("--threads", type=int, default=None, help="Threads for the chains [default: all numba may use].")
@click.option("--theta0", type=float, default=None, help="Initial angle of every interface [default: theta_r].")
@click.option(
    "--out", "-o", type=click.Path(dir_okay=False), default=None, help="Episode table, rest to rest (.csv/.parquet)."
)
@click.option(
    "--clusters-out",
    type=click.Path(dir_okay=False),
    default=None,
    help="Avalanches as space-time clusters, one row each (.csv/.parquet).",
)
@click.option("--profiles-out", type=click.Path(dir_okay=False), default=None, help="Profiles h(x,t), v(x,t) (.nc).")
@click.option("--sample-every", type=float, default=None, help="Keep profiles at this interval.")
@click.option("--figure", type=click.Path(dir_okay=False), default=None, help="Kymograph of v(x, t) (.png/.pdf/.svg).")
@overwrite_option
@json_option
@quiet_option
def simulate_spatial_cmd(
    alpha, alpha1, beta, rho, law, cells, omega, noise, avalanches, t_end, seed, kappa, theta_m_spread,
    disorder_seed, layer, noise_mode, method, dt, rtol, atol, chains, threads, theta0, out, clusters_out,
    profiles_out, sample_every, figure, as_json, quiet,
):  # fmt: skip
    """Simulate N columns and print the episodes' summary and the avalanche clusters' counts.

    An episode runs from an onset while the whole surface is at rest to the next full rest
    (--out, with the phases A-D); an avalanche is a space-time cluster of neighbouring
    interfaces that slide together (--clusters-out: onset, extent, size, duration), and an
    episode may hold several. -n counts episodes.

    Ctrl-C stops the run within a second or two: the completed avalanches go to
    NAME.interrupted.SUFFIX beside --out (marked "interrupted"), --out is not written, and the
    exit code is 130. Existing output files are kept unless --overwrite is given.

    \b
    Examples:
      drumflow spatial simulate --cells 2 --omega 3e-4 -n 5
      drumflow spatial simulate --cells 32 --omega 3e-4 --noise 1e-8 -n 200 --seed 1 --out table.parquet
      drumflow spatial simulate --cells 64 --omega 3e-4 --noise 1e-8 -n 40 --seed 1 --clusters-out clusters.csv
      drumflow spatial simulate --cells 64 --omega 3e-4 --noise 1e-8 -n 200 --chains 40 --threads 2
      drumflow spatial simulate --cells 32 --omega 3e-4 --noise 1e-8 --t-end 2e4 --sample-every 10 \\
          --profiles-out profiles.nc --figure kymo.png
    """
    if avalanches is None and t_end is None:
        raise OptionError("give --avalanches N or --t-end T")
    if (profiles_out is not None or figure is not None) and sample_every is None:
        raise OptionError("--profiles-out and --figure need --sample-every")
    if profiles_out is not None and not str(profiles_out).endswith(".nc"):
        raise OptionError(f"--profiles-out {profiles_out!r}: use a .nc suffix (netCDF)")
    check_distinct_paths(("--out", out), ("--clusters-out", clusters_out), ("--profiles-out", profiles_out))
    for path in (out, clusters_out):
        if path is not None:
            check_output_path(path)
    if profiles_out is not None:
        check_output_path(profiles_out, table=False)
    if figure is not None:
        check_output_path(figure, table=False)
    from ..spatial import SpatialModel, simulate_spatial

    sp = SpatialModel(
        cells=cells,
        kappa=kappa,
        model=make_model(alpha, alpha1, beta, rho, law),
        layer=layer,
        theta_m_spread=theta_m_spread,
        disorder_seed=disorder_seed,
        noise_mode=noise_mode,
    )
    extra = {k: v for k, v in {"dt": dt, "rtol": rtol, "atol": atol, "method": method}.items() if v is not None}
    from ..interrupt import RunInterrupted

    try:
        run = simulate_spatial(
            sp, omega=omega, noise=noise, avalanches=avalanches, t_end=t_end, seed=seed, theta0=theta0,
            sample_every=sample_every, chains=chains, threads=threads, progress=not quiet, **extra,
        )  # fmt: skip
    except RunInterrupted as stopped:
        part, extra = stopped.result, {"seed_int": seed if noise > 0 else None}
        if out is not None or clusters_out is None:
            keep_interrupted(part, out, meta_extra=extra)
        if clusters_out is not None and part.clusters is not None:
            keep_interrupted(part, clusters_out, meta_extra=extra, table=part.avalanche_clusters)
        raise click.exceptions.Exit(130) from None
    if avalanches is not None and run.regime != "intermittent":
        warn(continuous_note(run.n_avalanches, avalanches, None, run.regime))
    meta = {**run.metadata, "seed_int": seed if noise > 0 else None}
    written = []
    if out is not None:
        from ..io import write_table

        written += write_table(out, run.avalanches, meta)
    if clusters_out is not None:
        from ..io import write_table

        written += write_table(clusters_out, run.avalanche_clusters, {**meta, "table_kind": "avalanche clusters"})
    if profiles_out is not None:
        from ..io import atomic_write

        atomic_write(profiles_out, lambda tmp: run.profiles.to_netcdf(tmp, engine="h5netcdf"), "netCDF file")
        written.append(profiles_out)
    if figure is not None:
        from ..plotting.spatial import kymograph

        save_figure(kymograph(run.profiles, avalanches=run.avalanches, clusters=run.clusters), figure)
        written.append(figure)
    if as_json:
        emit_json({"summary": run.summary(), "clusters": run.cluster_summary(), "metadata": meta,
                   "mass_drift": run.mass_final - run.mass_initial})  # fmt: skip
        return
    click.echo(
        f"regime: {run.regime}   episodes: {run.n_avalanches}   micro-slips: {run.n_microslips}   "
        f"t_final: {run.t_final:.6g}   cells: {cells}"
    )
    for name, stat in run.summary().items():
        if isinstance(stat, dict):  # a column's statistics (the others are the regime and the counts)
            click.echo(f"  {name:10s} mean {fmt(stat['mean'])}   std {fmt(stat['std'])}")
    cl = run.metadata["clusters"]
    click.echo(
        f"space-time clusters: {cl['clusters']} avalanche clusters in {cl['episodes']} episodes; "
        f"{cl['episodes_with_several']} episodes held several (at most {cl['max_per_episode']})"
        + (f"; {cl['running']} more, complete, in the episode still running" if cl["running"] else "")
    )
    cs = run.cluster_summary()
    if cs is not None and cs["clusters"]:
        click.echo(f"  avalanches (clusters): {cs['clusters']}, {100 * cs['local']:.1f} % stop short of a wall")
        for name in ("duration", "size", "n_slipped"):
            click.echo(f"  {name:10s} mean {fmt(cs[name]['mean'])}   std {fmt(cs[name]['std'])}")
    click.echo(f"mass drift: {run.mass_final - run.mass_initial:.3g} (sum of heights, round-off)")
    for path in written:
        click.echo(f"wrote {path}")


@spatial.command("figures", cls=DrumCommand)
@click.option(
    "--out", "-o", "out_dir", type=click.Path(file_okay=False), required=True, help="Directory of the figures."
)
@click.option("--avalanches", "-n", type=int, default=1000, show_default=True, help="Avalanches per size run.")
@click.option("--seed", type=int, default=1, show_default=True, help="Seed of the noisy runs.")
@click.option("--quick", is_flag=True, help="Fewer runs (300 avalanches, N <= 8): about a minute.")
@overwrite_option
@json_option
def figures_cmd(out_dir, avalanches, seed, quick, as_json):
    """Write the kymograph, the steady profiles, the size distributions (with their tail fits) and
    omega_c against N, with results.json (a few minutes).

    \b
    Example:
      drumflow spatial figures -o figs/spatial
    """
    if avalanches < 100:
        raise OptionError(f"--avalanches {avalanches} must be >= 100 (the tail fit needs 100 sizes)")
    from pathlib import Path

    if (Path(out_dir) / "results.json").exists() and not overwriting():
        raise OptionError(
            f"--out {out_dir!r} holds an earlier set of figures (results.json): give --overwrite to replace it, "
            "or another --out"
        )
    from ..spatial.figures import make_figures

    res = make_figures(out_dir, avalanches=avalanches, seed=seed, quick=quick, log=lambda s: click.echo(s, err=True))
    if as_json:
        emit_json(res)
        return
    for path in [*res["figures"], f"{out_dir}/results.json"]:
        click.echo(f"wrote {path}")


@spatial.command("attractors", cls=DrumCommand)
@model_options
@click.option("--cells", "-N", type=int, default=3, show_default=True, help="Columns N >= 2 (N - 1 interfaces).")
@click.option("--omega", type=float, required=True, help="Constant drive omega.")
@click.option(
    "--perturbed", type=int, default=8, show_default=True, help="Starts near the flat surface (tilts ~1e-6 rad)."
)
@click.option(
    "--random",
    "random_",
    type=int,
    default=32,
    show_default=True,
    help="Random rest profiles (angles in [theta_r, theta_m)).",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the starts.")
@click.option("--transient", type=int, default=200, show_default=True, help="Avalanches before the period is read.")
@click.option("--max-period", type=int, default=12, show_default=True, help="Longest period looked for.")
@click.option("--stability/--no-stability", default=True, show_default=True,
              help="Also measure the mirror-symmetric cycle's multiplier (N >= 3).")  # fmt: skip
@click.option(
    "--figure", type=click.Path(dir_okay=False), default=None, help="The cycles' rest profiles (.png/.pdf/.svg)."
)
@overwrite_option
@json_option
@quiet_option
def attractors_cmd(
    alpha, alpha1, beta, rho, law, cells, omega, perturbed, random_, seed, transient, max_period, stability, figure,
    as_json, quiet,
):  # fmt: skip
    """The noise-free drum's avalanche cycles from many starts, with their basins.

    The rest map takes the surface at the end of one avalanche to the end of the next. Every
    start (the flat surface, --perturbed tilts of it, --random rest profiles) runs --transient
    avalanches; the period of what follows is read, and the cycles are grouped, each with the
    share of the starts that end on it (95 % Wilson interval). The mirror-symmetric cycle of
    the flat start is tested against an antisymmetric tilt (its growth per avalanche; above 1 it
    is unstable). docs/spatial.md, section Attractors.

    \b
    Examples:
      drumflow spatial attractors --cells 3 --omega 3e-4
      drumflow spatial attractors --cells 4 --omega 3e-4 --random 100 --figure attractors.png --json
    """
    if figure is not None:
        check_output_path(figure, table=False)
    from ..spatial import SpatialModel
    from ..spatial.attractors import SAMPLED_KINDS, survey_attractors, symmetric_stability

    sp = SpatialModel(cells=cells, model=make_model(alpha, alpha1, beta, rho, law))
    total = 1 + max(perturbed, 0) + max(random_, 0)
    bar = None
    import sys

    if not quiet and sys.stderr.isatty():
        from tqdm.auto import tqdm

        bar = tqdm(total=total, unit="start", leave=False, dynamic_ncols=True)
    try:
        survey = survey_attractors(
            sp, omega, perturbed=perturbed, random=random_, seed=seed, transient=transient, max_period=max_period,
            progress=None if bar is None else (lambda k: bar.update(k - bar.n)),
        )  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
    sym = (
        symmetric_stability(sp, omega, transient=transient, max_period=max_period) if stability and cells > 2 else None
    )
    if figure is not None:
        from ..plotting.attractors import attractors_figure

        save_figure(attractors_figure([survey], theta_m=sp.model.theta_m, theta_r=sp.model.theta_r), figure)
    if as_json:
        emit_json({"survey": survey.to_dict(), "symmetric_cycle": None if sym is None else sym.to_dict()})
        return
    click.echo(
        f"N = {cells}, omega = {omega:g}: {len(survey.attractors)} cycle{'' if len(survey.attractors) == 1 else 's'} from {len(survey.assignment)} starts "
        f"({survey.unresolved} without a period <= {max_period} after {transient} avalanches)"
    )
    # basins among the perturbed and random starts (the flat start is one point)
    for b, att in zip(survey.basins(SAMPLED_KINDS), survey.attractors, strict=True):
        k, n, (lo, hi) = b["starts"], b["of"], b["ci"]
        flat = " (the flat start's)" if survey.assignment[0] == b["attractor"] else ""
        if att.continuous:
            click.echo(f"  {b['attractor']}: continuous flow{flat}; basin {k}/{n} [{lo:.2f}, {hi:.2f}]")
            continue
        if att.by_symmetry:
            basin = "mirror image of a reached cycle (no start)"
        else:
            basin = f"basin {k}/{n} = {b['fraction']:.2f} [{lo:.2f}, {hi:.2f}]"
        kind = "symmetric" if att.symmetric else "self-mirror" if att.self_mirror else f"mirror of {att.mirror_of}"
        click.echo(f"  {b['attractor']}: period {att.period}, {kind}{flat}; {basin}")
        for j in range(att.period):
            click.echo(
                f"       onset {att.onsets[j]}  interfaces {att.first[j]}..{att.last[j]}  size {fmt(att.sizes[j])}  "
                f"duration {fmt(att.durations[j])}"
            )
    if sym is not None:
        state = "unstable" if not sym.stable else "stable"
        click.echo(
            f"symmetric cycle (flat start, in the mirror-symmetric subspace): period {sym.period or '> ' + str(max_period)}, "
            f"antisymmetric growth {sym.multiplier:.4g} per avalanche ({state})"
        )
    if figure is not None:
        click.echo(f"wrote {figure}")
