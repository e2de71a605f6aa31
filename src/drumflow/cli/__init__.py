"""The ``drumflow`` command line. It parses, calls the public API and prints: no science here.

One module per command (``constants``, ``simulate``, ``steady``, ``slowdown``, ``ramp``,
``stats``, ``reproduce``) or group (``sweep``, ``spatial``); :mod:`._common` holds the shared
options, printing and the translation of error messages into option names. An analysis's
command is registered in :data:`drumflow.registry.ANALYSES`, the tools' in :data:`TOOLS`.

Start-up is kept short: the command modules import click and numpy only, and each
command imports the libraries it needs (numba, scipy, pandas, matplotlib, dask) when
it runs, so ``drumflow --help`` and ``drumflow constants`` load none of them.

Errors in the input end the command with one line on stderr and exit code 2.
"""

from __future__ import annotations

import sys

import click

from .. import registry
from .._version import __version__
from ..model import ParameterError

__all__ = ["cli", "main", "make_cli", "TOOLS"]

#: The commands that are not an analysis: running the model, everything at once, sweeps.
#: The analyses' commands come from :data:`drumflow.registry.ANALYSES`.
TOOLS: tuple[str, ...] = (
    "drumflow.cli.simulate:simulate_cmd",
    "drumflow.cli.reproduce:reproduce",
    "drumflow.cli.sweep:sweep",
)


def make_cli(analyses: tuple[registry.Analysis, ...] | None = None) -> click.Group:
    """The ``drumflow`` command group: :data:`TOOLS` and every registered analysis's command.

    Parameters
    ----------
    analyses : tuple of drumflow.registry.Analysis, optional
        The analyses whose commands to add (default :data:`drumflow.registry.ANALYSES`).

    Returns
    -------
    click.Group
        The group; :data:`cli` is the one built from the registry at import.
    """

    @click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
    @click.version_option(__version__, prog_name="drumflow")
    def cli() -> None:
        """Granular avalanches in a rotating drum: the mean-field stick-slip model of
        Benza, Nori & Pla, simulated exactly, analysed and set beside the paper.

        Start with `drumflow constants`, `drumflow simulate --omega 3e-4 --avalanches 5`,
        or run everything: `drumflow reproduce`.
        """

    for path in (*TOOLS, *registry.commands(analyses)):
        cli.add_command(registry.resolve(path))
    return cli


cli = make_cli()


def main(argv: list[str] | None = None) -> int:
    """Console entry point: one line and exit code 2 for bad input, no traceback."""
    import warnings

    from ..limits import DriveWarning
    from ..model import NoiseWarning

    # the commands print their own one-line warnings (_common.warn_noise, warn_drive), in option names
    warnings.filterwarnings("ignore", category=NoiseWarning)
    warnings.filterwarnings("ignore", category=DriveWarning)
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


def _entry() -> None:
    """The ``drumflow`` console script: :func:`main`, and its exit code."""
    sys.exit(main())
