"""``drumflow reproduce``: every result and figure of the paper."""

from __future__ import annotations

import click

from ._common import DrumCommand, emit_json, json_option, overwrite_option, overwriting, quiet_option


@click.command(
    cls=DrumCommand, short_help="Reproduce every result and figure of the paper, with a side-by-side report."
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False),
    default="drumflow-results",
    show_default=True,
    help="Output folder.",
)
@click.option(
    "--quick",
    is_flag=True,
    help="Smaller sizes (2,000 noisy avalanches per figure, coarser scans): about 1 to 1.5 minutes on 2 cores.",
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Seed of the noisy runs (>= 0).")
@overwrite_option
@json_option
@quiet_option
def reproduce(out_dir, quick, seed, as_json, quiet):
    """Run all analyses on the paper's parameters; write fig1..fig4 (PNG and PDF), extra figures,
    results.json and report.md into the output folder.

    The run is written to OUT/.drumflow-partial/ (its results.json saved after every stage) and
    moved into OUT only when complete: Ctrl-C (exit code 130) leaves OUT as it was. A folder that
    holds a complete run is refused unless --overwrite is given.
    """
    from ..report.reproduce import STAGING
    from ..reproduce import reproduce as run_reproduce

    try:
        res = run_reproduce(out_dir, quick=quick, progress=not quiet, seed=seed, overwrite=overwriting())
    except KeyboardInterrupt:
        click.echo(
            f"drumflow: interrupted; {out_dir}/ is as it was; the stages done are in {out_dir}/{STAGING}/results.json",
            err=True,
        )
        raise click.exceptions.Exit(130) from None
    if as_json:
        emit_json(res.results)
        return
    click.echo(f"wrote {len(res.files)} files to {res.out_dir}/ (report.md, results.json, fig1..fig4)")
