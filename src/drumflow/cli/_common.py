"""What the commands share: model options, output options, printing, figures and errors.

This module imports click, numpy (through :mod:`drumflow.model`) and nothing heavy:
``drumflow --help`` loads every command module, so they all keep heavy imports
(numba, scipy, pandas, matplotlib, dask) inside the functions that need them.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import MISSING, fields

import click

from .. import model as _model
from ..friction import LAWS
from ..model import DrumModel, ParameterError

__all__ = [
    "MODEL_DEFAULTS",
    "OptionError",
    "DrumCommand",
    "model_options",
    "make_model",
    "json_option",
    "quiet_option",
    "figure_option",
    "emit_json",
    "fmt",
    "num",
    "save_figure",
    "check_figure_path",
    "check_output_path",
    "seed_option",
    "keep_interrupted",
    "continuous_note",
    "interrupted_path",
    "overwrite_option",
    "overwriting",
    "noise_warning",
    "NOISE_RATIO_LIMIT",
    "warn",
    "warn_noise",
    "warn_drive",
    "translate",
]


class OptionError(ParameterError):
    """Bad input, in a message that names the command's options already (it is not translated)."""


#: The defaults of :class:`drumflow.model.DrumModel`'s fields (``alpha``, ``alpha1``, ``beta``, ``rho``, ``law``).
MODEL_DEFAULTS: dict = {f.name: f.default for f in fields(DrumModel) if f.default is not MISSING}

_MODEL_HELP = {
    "alpha": "dry-friction coefficient; theta_m = arctan(alpha)",
    "alpha1": "velocity scale of the dry-friction weakening",
    "beta": "collisional friction coefficient",
    "rho": "mass-transport rate coupling v to theta",
}


def model_options(f):
    """``--alpha --alpha1 --beta --rho --law``, defaults those of :class:`drumflow.model.DrumModel`."""
    f = click.option(
        "--law",
        type=click.Choice(list(LAWS)),
        default=MODEL_DEFAULTS["law"],
        show_default=True,
        help="Dry-friction law (drumflow.friction).",
    )(f)
    for name in reversed(list(_MODEL_HELP)):
        f = click.option(
            f"--{name}", type=float, default=MODEL_DEFAULTS[name], show_default=True, help=_MODEL_HELP[name]
        )(f)
    return f


def make_model(alpha: float, alpha1: float, beta: float, rho: float, law: str) -> DrumModel:
    return DrumModel(alpha=alpha, alpha1=alpha1, beta=beta, rho=rho, law=law)


json_option = click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
quiet_option = click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
figure_option = click.option(
    "--figure", type=click.Path(dir_okay=False), default=None, help="Save the figure here (.png/.pdf/.svg)."
)


def emit_json(obj) -> None:
    from ..io import to_jsonable

    click.echo(json.dumps(to_jsonable(obj), indent=2, allow_nan=False))


def fmt(x, spec: str = ".6g") -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def num(x: float) -> str:
    """A number as a person writes it: ``4.76e-4``, ``0.34``, ``1e-9``."""
    s = f"{x:.6g}"
    if "e" not in s and (x == 0 or abs(x) >= 1e-3):
        return s
    m, e = f"{x:.6e}".split("e")
    m = m.rstrip("0").rstrip(".")
    return f"{m}e{int(e)}"


def _keep_overwrite(ctx: click.Context, param, value: bool) -> bool:
    ctx.meta[_OVERWRITE_KEY] = value
    return value


_OVERWRITE_KEY = "drumflow.overwrite"

#: ``--overwrite``: without it, a command refuses to replace a file it would write
#: (:func:`check_output_path`, :func:`check_figure_path` read the flag from the click context).
overwrite_option = click.option(
    "--overwrite",
    is_flag=True,
    expose_value=False,
    callback=_keep_overwrite,
    help="Replace output files that exist (without it, the command refuses before computing anything).",
)


def overwriting() -> bool:
    """Whether the running command was given ``--overwrite`` (``True`` outside a command: the API's habit)."""
    ctx = click.get_current_context(silent=True)
    return True if ctx is None else bool(ctx.meta.get(_OVERWRITE_KEY, False))


def check_distinct_paths(*named) -> None:
    """Refuse two options naming one file: ``named`` are ``(option, path)`` pairs, a ``None`` path is not given.

    Raises
    ------
    OptionError
        ``"A and B are the same file 'p': give two"`` for the first two options that resolve to one path.
    """
    from pathlib import Path

    given = [(o, p) for o, p in named if p is not None]
    for i, (o1, p1) in enumerate(given):
        for o2, p2 in given[i + 1 :]:
            if Path(p1).resolve() == Path(p2).resolve():
                raise OptionError(f"{o1} and {o2} are the same file {p1!r}: give two")


def check_output_path(path, *, table: bool = True, existing_ok: bool = False):
    """:func:`drumflow.io.check_output_path` (fail before computing anything), and refuse to
    replace an existing file unless the command was given ``--overwrite`` (or ``existing_ok``:
    at the write itself, after the check before computing)."""
    from ..io import check_output_path as check

    p = check(path, table=table)
    if p.exists() and not (existing_ok or overwriting()):
        raise OptionError(f"output file {str(path)!r} exists: give --overwrite to replace it, or another path")
    return p


def check_figure_path(path, *, existing_ok: bool = False):
    """Fail early (before computing) for a figure path that cannot be written or has another suffix."""
    from pathlib import Path

    from ..io import FIGURE_FORMATS

    p = check_output_path(path, table=False, existing_ok=existing_ok)
    if Path(p).suffix.lower() not in FIGURE_FORMATS:
        raise OptionError(f"figure file {str(path)!r}: use a .png, .pdf or .svg suffix")
    return p


def save_figure(fig, path) -> None:
    """Save a figure atomically (:func:`drumflow.io.save_figure`, format from the suffix), failing
    with one line if the path is bad."""
    from ..io import save_figure as save

    check_figure_path(path, existing_ok=True)  # whether it may be replaced was decided before computing
    save(fig, path, dpi=150)


seed_option = click.option(
    "--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Seed of the noise (an integer >= 0)."
)


# ------------------------------------------------------------------ Ctrl-C: keep what was complete


def continuous_note(done: int, asked: int, why: str | None = None, regime: str = "continuous") -> str:
    """The warning of a count of avalanches that ended in another regime than asked."""
    msg = f"the run ended in {regime} flow after {done} of the {asked} avalanches asked for"
    return msg + (f" ({why})" if why else "; the table holds the avalanches before it")


def interrupted_path(path):
    """Where an interrupted run's table goes: ``NAME.interrupted.SUFFIX`` beside ``path``, never
    ``path`` itself (a complete earlier result there stays as it was); ``-2``, ``-3``... if taken."""
    from pathlib import Path

    p = Path(path)
    for k in range(1, 1000):
        tag = "interrupted" if k == 1 else f"interrupted-{k}"
        q = p.with_name(f"{p.stem}.{tag}{p.suffix}")
        if not q.exists():
            return q
    raise OptionError(f"no free name for the interrupted run's table beside {str(path)!r}")


def keep_interrupted(run, out, meta_extra: dict, table=None) -> None:
    """Ctrl-C: write the completed avalanches beside ``out`` (marked interrupted) and say so in one line.

    ``table`` is what to write (default: the run's avalanche table).
    """
    from ..io import write_table

    if table is None:
        table = run.columns if hasattr(run, "columns") else run.avalanches
    n = run.n_avalanches
    asked = run.metadata.get("avalanches_requested")
    done = f"{n} of {asked} avalanches" if asked else f"{n} avalanches (t = {run.t_final:.6g})"
    if out is None or n == 0:
        hint = "" if out is not None else " (with --out, they would be kept in NAME.interrupted.SUFFIX)"
        click.echo(f"drumflow: interrupted after {done}; nothing written{hint}", err=True)
        return
    target = interrupted_path(out)
    write_table(target, table, {**run.metadata, **meta_extra})
    click.echo(
        f"drumflow: interrupted after {done}; they are in {target} (metadata: interrupted); {out} was not written",
        err=True,
    )


# ------------------------------------------------------------------ noise that swamps the model

NOISE_RATIO_LIMIT = _model.NOISE_RATIO_LIMIT


def noise_warning(model: DrumModel, omega: float, noise: float, option: str = "--noise") -> str | None:
    """One line of warning when :meth:`drumflow.DrumModel.noise_ratio` exceeds :data:`NOISE_RATIO_LIMIT`, else ``None``."""
    r = model.noise_ratio(omega, noise)
    if not r > NOISE_RATIO_LIMIT:
        return None
    span = model.theta_m - model.theta_r
    return (
        f"{option} {num(noise)} swamps the model at omega = {num(omega)}: within one loading time "
        f"(theta_m - theta_r)/omega = {num(span / omega)} the noise alone spreads theta by "
        f"sqrt(D0 (theta_m - theta_r)/omega) = {num(math.sqrt(noise * span / omega))}, {r:.3g} times "
        f"theta_m - theta_r = {num(span)} (above {NOISE_RATIO_LIMIT:g} the stick-slip cycle is lost in the noise)"
    )


def warn(message: str) -> None:
    """One line on stderr: ``drumflow: warning: ...``."""
    click.echo(f"drumflow: warning: {message}", err=True)


def warn_drive(model: DrumModel, omega: float) -> None:
    """:func:`drumflow.limits.drive_warning` on stderr, if there is one (a drive above ``omega_flow``)."""
    from ..limits import drive_warning

    msg = drive_warning(model, omega)
    if msg is not None:
        warn(msg)


def warn_noise(model: DrumModel, omega: float, noise: float, option: str = "--noise") -> None:
    """:func:`noise_warning` on stderr, if there is one."""
    msg = noise_warning(model, omega, noise, option)
    if msg is not None:
        warn(msg)


# ------------------------------------------------------------------ errors in the command line's words

#: API parameter names that an error message may name, where a command has an option for them.
#: The model parameters are left as they are (``c = alpha*alpha1/beta`` reads better without dashes).
API_NAMES = frozenset(
    {
        "avalanches", "t_end", "omega", "noise", "dt", "sample_every", "max_slip", "theta0", "v0", "chains",
        "method", "rtol", "atol", "microslip_threshold", "t_max", "seed", "omega_stop", "omega_low",
        "omega_high", "offset", "offsets", "threads", "observe", "perturbation", "rel_tol", "hist_bins", "rate",
        "cells", "kappa", "theta_m_spread", "disorder_seed", "grain_diameter", "drum_length", "rpm", "gravity",
        "max_period", "transient", "perturbed",
    }
)  # fmt: skip


def option_names(command: click.Command) -> dict[str, str]:
    """``{API name: option as the user writes it}`` for the options of ``command`` that the API names."""
    out = {}
    for p in command.params:
        if isinstance(p, click.Option) and p.name in API_NAMES:
            long = [o for o in p.opts if o.startswith("--")]
            short = [o for o in p.opts if not o.startswith("--")]
            out[p.name] = "/".join(long + short)
    return out


def translate(message: str, names: dict[str, str]) -> str:
    """Replace the API parameter names in ``message`` by the command's options.

    Whole words only (``dt_max``, ``sub-dt`` and ``--dt`` stay). A name that is also an English
    word (``avalanches``, ``noise``, ``seed``, ``cells``, ...) is replaced only where it is used as
    a name: before ``=``, ``<``, ``>``, ``!=``, ``(`` or a quoted value (``avalanches = 0``,
    ``avalanches (a count)``, ``method 'heun'``), quoted itself (``'seed'``), as the subject that
    opens the message (``avalanches: ...``), or listed with another name (``avalanches and t_end``,
    ``noise, seed``). In a sentence it stays a word: ``a drum at rest never avalanches``, ``8 cells: ...``.
    """
    if not names:
        return message
    words = frozenset(
        {
            "avalanches", "noise", "method", "seed", "offset", "offsets", "threads", "observe", "perturbation",
            "rate", "cells", "chains", "chunks", "workers", "law", "layer", "transient", "perturbed",
        }
    )  # fmt: skip
    pattern = re.compile(
        r"(?<![-\w])(" + "|".join(map(re.escape, sorted(names, key=len, reverse=True))) + r")(?![-\w])"
    )
    found = list(pattern.finditer(message))

    def used_as_name(m: re.Match) -> bool:
        before, after = message[: m.start()], message[m.end() :]
        if re.match(r"\s*(?:[=<>(]|!=)|\s+['\"]", after):
            return True
        if before and before[-1] in "'\"`" and after[:1] == before[-1]:
            return True
        return m.start() == 0 and after.startswith(":")

    named = [m.group(1) not in words or used_as_name(m) for m in found]
    changed = True
    while changed:  # a word listed with a name is a name: "avalanches and t_end", "noise, seed"
        changed = False
        for i in range(len(found)):
            for j in (i - 1, i + 1):
                if not named[i] and 0 <= j < len(found) and named[j]:
                    gap = message[found[min(i, j)].end() : found[max(i, j)].start()]
                    if re.fullmatch(r"\s+(?:and|or)\s+|\s*[,/]\s*", gap):
                        named[i] = changed = True
    out, last = [], 0
    for m, is_name in zip(found, named, strict=True):
        out += [message[last : m.start()], names[m.group(1)] if is_name else m.group(1)]
        last = m.end()
    return "".join(out) + message[last:]


class DrumCommand(click.Command):
    """A command whose :class:`ParameterError` messages name its options, not the API's parameters."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except OptionError:
            raise
        except ParameterError as exc:
            raise ParameterError(translate(str(exc), option_names(self))) from None
