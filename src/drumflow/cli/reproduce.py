"""``drumflow reproduce``: every result and figure of the paper."""

from __future__ import annotations

import click

from ._common import DrumCommand, emit_json, json_option, quiet_option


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
@click.option("--quick", is_flag=True, help="Smaller sizes (under two minutes).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Seed of the noisy runs (>= 0).")
@json_option
@quiet_option
def reproduce(out_dir, quick, seed, as_json, quiet):
    """Run all analyses on the paper's parameters; write fig1..fig4 (PNG and PDF), extra figures,
    results.json and report.md into the output folder.
    """
    from ..reproduce import reproduce as run_reproduce

    res = run_reproduce(out_dir, quick=quick, progress=not quiet, seed=seed)
    if as_json:
        emit_json(res.results)
        return
    click.echo(f"wrote {len(res.files)} files to {res.out_dir}/ (report.md, results.json, fig1..fig4)")
