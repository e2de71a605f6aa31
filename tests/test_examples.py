"""Every ``drumflow ...`` command shown in README.md and docs/**/*.md works as written.

The commands are read from the shell code blocks (``bash``, ``sh``, ``shell``, ``console``),
line continuations (``\\``) joined, comments dropped, one call per ``&&``/``;``/``|`` segment.
Each one must parse: the command exists, every option exists and its value is accepted
(``make_context`` of each command on the way, and a sweep's grids through its configuration).

Each one is then run, in order, in a temporary folder per file (so a command finds the files
that the commands before it in the same file wrote): the cheap ones as written, in a process of
their own with a time limit; the expensive ones (:data:`EXPENSIVE`, each with its reason) as a
scaled-down variant where one is cheap, or else up to the point where they start computing (the
analysis itself is replaced by a stub, so every check of the options, paths and input files has
run). A command that reads what an expensive command above it would have written is parsed only.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import click
import pytest

from drumflow.cli import cli, main

ROOT = Path(__file__).resolve().parents[1]
DOC_FILES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
SHELL_LANGS = {"bash", "sh", "shell", "console", "shell-session", "sh-session"}
#: Seconds a cheap example may take (they take 0.3-6 s; the limit catches one that became expensive).
CHEAP_TIMEOUT = 60


@dataclass(frozen=True)
class Example:
    """One ``drumflow`` call in a code block: where it is, and its arguments after ``drumflow``."""

    file: str
    line: int
    args: tuple[str, ...]

    @property
    def text(self) -> str:
        return " ".join(self.args)

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: drumflow {self.text}"


def code_blocks(text: str):
    """``(language, first line number, lines)`` of each fenced code block of a Markdown text."""
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        m = re.match(r"^\s*(`{3,}|~{3,})\s*([^`\s]*)", lines[i])
        if not m:
            i += 1
            continue
        fence, lang = m.group(1), m.group(2).lower()
        body, start = [], i + 2
        i += 1
        while i < len(lines) and not re.match(rf"^\s*{re.escape(fence[0])}{{{len(fence)},}}\s*$", lines[i]):
            body.append(lines[i])
            i += 1
        i += 1
        yield lang, start, body


def _open_quote(line: str) -> bool:
    try:
        shlex.split(line, comments=True)
    except ValueError:  # "No closing quotation": the command goes on on the next line
        return True
    return False


def shell_lines(lang: str, start: int, body: list[str]):
    """``(line number, command line)`` of a shell block: continuations (``\\``) joined, and the lines
    of a quoted string that spans lines (``python -c "..."``); a console block's commands are its
    prompt lines (``$ ``)."""
    pending, first = "", None
    for n, raw in enumerate(body, start):
        line = raw.rstrip()
        if lang in ("console", "shell-session", "sh-session") and not pending:
            if not line.lstrip().startswith("$ "):
                continue  # output
            line = line.lstrip()[2:]
        if first is None:
            first = n
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        if _open_quote(pending + line):
            pending += line + "\n"
            continue
        yield first, pending + line
        pending, first = "", None
    if pending:
        yield first, pending


def drumflow_calls(line: str) -> list[list[str]]:
    """The ``drumflow`` calls of one shell line (``a && drumflow b ; drumflow c | head``), comments dropped;
    a command substitution (``$(hostname)``) becomes ``localhost``."""
    line = re.sub(r"\$\([^)]*\)", "localhost", line)
    lex = shlex.shlex(line, posix=True, punctuation_chars=";&|")
    lex.whitespace_split = True
    lex.commenters = "#"
    calls, current = [], []
    for token in lex:
        if token and set(token) <= set(";&|"):
            calls.append(current)
            current = []
        else:
            current.append(token)
    calls.append(current)
    return [c[1:] for c in calls if c and c[0] == "drumflow"]


def extract(text: str, name: str) -> list[Example]:
    """Every ``drumflow`` call in the shell code blocks of one Markdown text (the file ``name``), in order."""
    out = []
    for lang, start, body in code_blocks(text):
        if lang not in SHELL_LANGS:
            continue
        for n, line in shell_lines(lang, start, body):
            for args in drumflow_calls(line):
                out.append(Example(name, n, tuple(args)))
    return out


EXAMPLES = [ex for path in DOC_FILES for ex in extract(path.read_text(), str(path.relative_to(ROOT)))]
BY_FILE = {f: [ex for ex in EXAMPLES if ex.file == f] for f in dict.fromkeys(ex.file for ex in EXAMPLES)}


def scaled(text: str, **values: str) -> tuple[str, ...]:
    """The command ``text`` with the values of some options replaced (``n="5"`` sets ``-n 5``): a
    cheaper run that keeps every other option as written, so an error in those still shows."""
    args = shlex.split(text)
    for name, value in values.items():
        option = ("-" if len(name) == 1 else "--") + name.replace("_", "-")
        assert option in args, f"{option} is not in the example {text!r}: update its variant"
        args[args.index(option) + 1] = value
    return tuple(args)


#: The expensive examples, as written (the arguments after ``drumflow``): why, and a scaled-down
#: variant that is run instead (``None``: run up to where the computing starts).
EXPENSIVE: dict[str, tuple[str, tuple[str, ...] | None]] = {
    "reproduce": ("every analysis at full size: about 2 minutes on 2 cores", None),
    "steady": ("the whole branch and the bifurcation diagram: about 20 s", None),
    "steady --json": ("the whole branch and the bifurcation diagram: about 20 s", None),
    "steady --bifurcation-figure bifurcation.png --friction-figure fig2.png --figure flow_curve.png": (
        "the whole branch and the bifurcation diagram: about 20 s",
        None,
    ),
    "steady --law exponential --quick --json": ("even --quick computes the branch: about 15 s", None),
    "slowdown": ("omega_c by bisection and three fits: about 15 s", None),
    "slowdown --json --figure fig4a.png": ("omega_c by bisection and three fits: about 15 s", None),
    "stats --omega 4.6e-4 --tail-figure fig4b.png": ("1e4 avalanches and the tail scan: about 20 s", None),
    "stats --from table.parquet": ("the tail scan of 2000 avalanches: about 10 s", None),
    "stats --from table.csv --json": ("the tail scan of 20000 avalanches: about 20 s", None),
    "stats --omega 3e-4 --noise 1e-8 -n 100000 --seed 1 --out fig3.parquet --json": (
        "1e5 avalanches and the tail scan: about a minute",
        None,
    ),
    "stats --omega 4.6e-4 --noise 1e-8 -n 100000 --out fig4b.parquet --tail-figure fig4b.png --json": (
        "1e5 avalanches and the tail scan: about a minute",
        None,
    ),
    "ramp --sweep --rate-figure hysteresis_rate.png --json": ("ramps over decades of rates and noises: minutes", None),
    "spatial figures -o spatial-figures": ("the size distributions of many spatial runs: several minutes", None),
    "sweep -m spatial --cells 2,4,8,16 --omega 3e-4,4.6e-4 --noise 1e-8 --chunks 2 -o sp.nc": (
        "a Dask cluster and 8 spatial points: minutes",
        None,
    ),
    "sweep -m stats --omega 3e-4:4.7e-4:8 --noise 0,1e-9,1e-8 --chunks 4 -o stats.nc": (
        "a Dask cluster and 24 points of 4e4 avalanches: minutes",
        None,
    ),
    "sweep -m regime --omega 3e-4:4.8e-4:10 --omega-window 12 --noise 0,1e-11,1e-10,1e-9,1e-8 --chunks 3 "
    "-o regime.nc": ("a Dask cluster and 50 points: minutes", None),
    "sweep -m ramp --rate 1e-10:1e-8:5:log --noise 0,1e-10,1e-9 --chunks 4 -o ramp.nc": (
        "a Dask cluster, and ramps at 1e-10 are slow: minutes",
        None,
    ),
    "sweep -m regime --omega 3.5e-4:4.8e-4:6 --omega-window 3 --noise 0,1e-10,1e-9 --chunk-size 20 --chunks 2 "
    "--workers 2 -o regime.nc": ("a Dask cluster and 18 points: about 30 s", None),
    "sweep -m stats --omega 3e-4:4.7e-4:8 --noise 1e-9,1e-8 --scheduler tcp://127.0.0.1:8786 -o stats.nc": (
        "needs a running Dask scheduler",
        None,
    ),
    "sweep -m stats --omega 3e-4:4.73e-4:20 --noise 0,1e-10:1e-8:5:log --chunk-size 10000 --chunks 100 "
    "--scheduler tcp://localhost:8786 -o stats.nc": ("needs a running Dask scheduler, and hours of work", None),
}

#: Examples that read what an expensive example before them would write: parsed, not run.
NEEDS_AN_EXPENSIVE_OUTPUT = {
    "sweep plot regime.nc": "draws the results of a sweep above",
    "sweep plot ramp.nc": "draws the results of a sweep above",
    "sweep plot sp.nc": "draws the results of a sweep above",
    "stats --from fig4b.parquet --json": "reads the table of the expensive stats run above",
}

#: Where each command starts computing: run up to there, these raise :class:`Reached`.
COMPUTING = [
    ("drumflow.analysis.statistics", "analyse_statistics"),
    ("drumflow.analysis.steady", "analyse_steady"),
    ("drumflow.analysis.slowdown", "analyse_slowdown"),
    ("drumflow.analysis.hysteresis", "analyse_hysteresis"),
    ("drumflow.analysis.hysteresis", "ramp_hysteresis"),
    ("drumflow.reproduce", "reproduce"),
    ("drumflow.spatial", "simulate_spatial"),
    ("drumflow.spatial.figures", "make_figures"),
    ("drumflow.sweep", "run_sweep"),
]


def expensive(ex: Example) -> tuple[str, tuple[str, ...] | None] | None:
    """Why ``ex`` is expensive and its variant (:data:`EXPENSIVE`), or ``None`` for a cheap example.

    Every ``spatial simulate ... -n N`` (16 or 32 columns, 200 avalanches: 10-20 s) runs with
    ``-n 5``, all its other options as written.
    """
    if ex.text in EXPENSIVE:
        return EXPENSIVE[ex.text]
    if ex.args[:2] == ("spatial", "simulate") and "-n" in ex.args:
        return "a spatial run of many columns: 10-20 s", scaled(ex.text, n="5")
    return None


class Reached(Exception):
    """Raised where a command starts computing, in a run up to there."""


# ----------------------------------------------------------------------------- the examples found


def test_the_examples_are_found():
    assert len(EXAMPLES) >= 40 and {"README.md", "docs/getting-started.md", "docs/spatial.md"} <= set(BY_FILE)
    texts = {ex.text for ex in EXAMPLES}
    # the continuation lines are joined, the comments dropped, `&&` split, `$(...)` replaced
    assert any(t.startswith("sweep -m regime") and t.endswith("-o regime.nc") for t in texts)
    assert "reproduce" in texts and "--help" in texts and "constants --json" in texts
    assert not any("#" in t or "\\" in t or "&&" in t for t in texts)
    stale = (set(EXPENSIVE) | set(NEEDS_AN_EXPENSIVE_OUTPUT)) - texts
    assert not stale, f"listed as expensive but no longer in the docs: {sorted(stale)}"
    spatial = [ex for ex in EXAMPLES if ex.args[:2] == ("spatial", "simulate")]
    assert len(spatial) >= 2 and all(expensive(ex)[1][ex.args.index("-n") + 1] == "5" for ex in spatial)


def test_the_extraction_of_one_block():
    text = (
        "Run\n\n```bash\npip install . && drumflow constants  # a comment\n"
        "drumflow sweep -m stats --omega 3e-4 \\\n    --noise 0 -o s.nc\n```\n\n"
        "```console\n$ drumflow simulate --omega 3e-4 -n 2\nregime: intermittent\n```\n\n"
        "```python\nimport drumflow\n```\n"
        '```bash\npython -c "\nprint(1)  # the paper\'s\n" &\ndrumflow --help\n```\n'
    )
    found = [(ex.line, ex.text) for ex in extract(text, "x.md")]
    assert found == [
        (4, "constants"),
        (5, "sweep -m stats --omega 3e-4 --noise 0 -o s.nc"),
        (10, "simulate --omega 3e-4 -n 2"),
        (21, "--help"),
    ]


# ----------------------------------------------------------------------------- every example parses


def parse(args) -> click.Context:
    """``make_context`` of each command on the path of ``args``: the commands and options exist and the
    values convert; a sweep's grids and options also go through its configuration."""
    from drumflow.cli.sweep import build_config

    command: click.Command = cli
    name, rest, parent = "drumflow", list(args), None
    while True:
        ctx = command.make_context(name, rest, parent=parent)
        if not isinstance(command, click.Group):
            break
        protected = ctx._protected_args if hasattr(ctx, "_protected_args") else ctx.protected_args
        sub = [*protected, *ctx.args]
        if not sub:
            break
        name, command, rest = command.resolve_command(ctx, sub)
        parent = ctx
    if ctx.command.name in ("sweep", "run") and ctx.params.get("out"):
        build_config(ctx.params)
    return ctx


@pytest.mark.parametrize("example", EXAMPLES, ids=str)
def test_every_example_parses(example, capsys):
    try:
        parse(example.args)
    except click.exceptions.Exit as exc:  # --help
        assert exc.exit_code == 0, str(example)
    except (click.ClickException, click.exceptions.Abort) as exc:
        pytest.fail(f"{example}: {exc.format_message() if hasattr(exc, 'format_message') else exc}")
    except ValueError as exc:  # a ParameterError of a sweep's configuration
        pytest.fail(f"{example}: {exc}")
    capsys.readouterr()


@pytest.mark.parametrize(
    "args, words",
    [
        (("simulate", "--omega", "3e-4", "--avalanche", "5"), ["--avalanche"]),
        (("stats", "--omega", "fast"), ["--omega", "fast"]),
        (("spatial", "simulat", "--cells", "2"), ["simulat"]),
        (("sweep", "-m", "stats", "--omega", "3e-4:4e-4", "-o", "s.nc"), ["count"]),
    ],
)
def test_a_wrong_example_does_not_parse(args, words):
    with pytest.raises((click.ClickException, ValueError)) as exc:
        parse(args)
    msg = exc.value.format_message() if isinstance(exc.value, click.ClickException) else str(exc.value)
    assert all(w in msg for w in words), msg


# ----------------------------------------------------------------------------- every example runs


def run_process(args, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "drumflow", *args], cwd=cwd, env=env, capture_output=True, text=True,
        timeout=CHEAP_TIMEOUT,
    )  # fmt: skip


def run_up_to_computing(args, monkeypatch, capsys) -> tuple[int | None, str]:
    """Run the command in this process, its computing replaced by :class:`Reached`: ``(None, "")``
    when it got there (or its exit code and stderr when it ended before)."""
    import importlib

    def reached(*a, **k):
        raise Reached

    for module, name in COMPUTING:
        monkeypatch.setattr(importlib.import_module(module), name, reached)
    try:
        code = main(list(args))
    except Reached:
        capsys.readouterr()
        return None, ""
    return code, capsys.readouterr().err


#: Runs that passed: a command shown in two files (``simulate --omega 3e-4 --avalanches 5``) runs once.
_PASSED: set[tuple[str, ...]] = set()


@pytest.mark.slow
@pytest.mark.parametrize("doc", list(BY_FILE))
def test_every_example_runs(doc, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    failures = []
    for ex in BY_FILE[doc]:
        if ex.text in NEEDS_AN_EXPENSIVE_OUTPUT:
            continue
        reason, variant = expensive(ex) or (None, ex.args)
        if variant is not None:
            if variant in _PASSED and not any(Path(a).suffix in (".nc", ".csv", ".parquet") for a in variant):
                continue  # the same command, reading and writing no table, passed already
            try:
                r = run_process(variant, tmp_path)
            except subprocess.TimeoutExpired:
                failures.append(f"{ex}: still running after {CHEAP_TIMEOUT} s (list it in EXPENSIVE)")
                continue
            if r.returncode != 0 or "Traceback" in r.stderr:
                ran = "" if variant == ex.args else f" (run as: drumflow {' '.join(variant)})"
                failures.append(f"{ex}{ran}: exit {r.returncode}: {r.stderr.strip()[-500:]}")
            else:
                _PASSED.add(variant)
        else:
            code, err = run_up_to_computing(ex.args, monkeypatch, capsys)
            if code is not None:  # it failed, or ended without computing: COMPUTING misses its entry
                failures.append(f"{ex} (run up to its computing: {reason}): exit {code}: {err.strip()[-500:]}")
    assert not failures, "\n".join(failures)
