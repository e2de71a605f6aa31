"""The ``drumflow`` command line. It parses, calls the public API and prints: no science here.

One module per command (``constants``, ``simulate``, ``steady``, ``slowdown``, ``ramp``,
``stats``, ``reproduce``) or group (``sweep``); :mod:`._common` holds the shared options,
printing and the translation of error messages into option names.

Start-up is kept short: the command modules import click and numpy only, and each
command imports the libraries it needs (numba, scipy, pandas, matplotlib, dask) when
it runs, so ``drumflow --help`` and ``drumflow constants`` load none of them.

Errors in the input end the command with one line on stderr and exit code 2.
"""

from __future__ import annotations

import sys

import click

from .._version import __version__
from ..model import ParameterError
from . import constants as _constants
from . import ramp as _ramp
from . import reproduce as _reproduce
from . import simulate as _simulate
from . import slowdown as _slowdown
from . import spatial as _spatial
from . import stats as _stats
from . import steady as _steady
from . import sweep as _sweep

__all__ = ["cli", "main"]


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="drumflow")
def cli() -> None:
    """Granular avalanches in a rotating drum: the mean-field stick-slip model of
    Benza, Nori & Pla, simulated exactly, analysed and set beside the paper.

    Start with `drumflow constants`, `drumflow simulate --omega 3e-4 --avalanches 5`,
    or run everything: `drumflow reproduce`.
    """


for _command in (
    _constants.constants,
    _simulate.simulate_cmd,
    _steady.steady,
    _ramp.ramp_cmd,
    _slowdown.slowdown,
    _stats.stats,
    _reproduce.reproduce,
    _sweep.sweep,
    _spatial.spatial,
):
    cli.add_command(_command)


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
