"""The stages of ``drumflow reproduce``: one module per stage, listed in :mod:`drumflow.registry`.

A stage computes one part of the paper on its parameters and says how ``reproduce`` shows
it: its entries of ``results.json``, its figures, its rows of ``report.md``'s table and its
paragraphs. :func:`drumflow.report.reproduce` runs the stages of
:func:`drumflow.registry.stages` in that order, then draws every stage's figures and writes
the report; :func:`drumflow.report.make_report` builds ``report.md`` from ``results.json``
alone, through the same modules. What belongs to no one stage stays in
:mod:`drumflow.report.markdown`: the header, the order of the table's rows and of the
sections (:data:`~drumflow.report.markdown.TABLE_ORDER`,
:data:`~drumflow.report.markdown.SECTION_ORDER`), the verdicts, the symbols and
:func:`~drumflow.report.markdown.derived_numbers`.

The protocol
------------
A stage module defines

``TITLE : str``
    Its progress line (``[2/7] steady branch ...``) and its key in ``results.json`` →
    ``timings_s``; unique among the stages.
``KEYS : tuple of str``
    The ``results.json`` entries :func:`run` stores, each written by this stage alone.
``run(ctx: Context) -> None``
    Computes, on the paper's parameters, and stores ``ctx.results[key]`` for each of
    ``KEYS`` (JSON-ready: what :func:`drumflow.io.to_jsonable` turns into JSON), and in
    ``ctx.objects`` what its figures need (the analysis's result object, under its
    ``results.json`` key). It may read what earlier stages stored. The settings it uses
    (which ``omega``, which noise, the sizes under ``quick``) are module constants, each with
    its source in :mod:`drumflow.paper`.
``figures(ctx: Context) -> dict[str, matplotlib.figure.Figure]``
    ``{stem: figure}``, drawn once every stage has run; ``reproduce`` writes
    ``stem.png`` and ``stem.pdf`` and closes each figure. ``{}`` if it draws none.
``rows(results: dict) -> list[Row]``
    Its rows of the table (the paper's number beside drumflow's), read from ``results``.
``section(results: dict) -> Section | None``
    Its paragraphs, read from ``results``, or ``None``.

:func:`rows` and :func:`section` may read any entry of ``results`` of an earlier stage;
``make_report`` leaves out the rows and section of a stage whose ``KEYS`` are not all in
``results`` (a ``results.json`` from a run without it).

So a new analysis adds a stage by writing its module and listing it in its
:class:`drumflow.registry.Analysis` entry; ``tests/report/test_stages.py``
(``test_adding_an_analysis``) does exactly that with a toy stage, and
``docs/howto/adding-an-analysis.md`` is the recipe.

Examples
--------
A stage with one number, one row and one paragraph (the figures and the computation are
left out here):

>>> from drumflow.report.stages import Row, Section
>>> def rows(results):
...     return [Row("toy", lambda t: f"| toy | — | {t(('toy', 'value'), '.3f')} | a toy |")]
>>> def section(results):
...     return Section("Toy", "Toy — a toy analysis", (f"The toy value is {results['toy']['value']:.3f}.",))
>>> from drumflow.report.markdown import Cells
>>> r = {"toy": {"value": 0.25}}
>>> rows(r)[0].build(Cells(r))
'| toy | — | 0.250 | a toy |'
>>> section(r).paragraphs
('The toy value is 0.250.',)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from types import ModuleType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ...model import DrumModel
    from ..markdown import Cells

__all__ = ["Context", "Row", "Section", "PROTOCOL", "load"]

#: The names a stage module defines (their meaning is in the docstring of this module).
PROTOCOL = ("TITLE", "KEYS", "run", "figures", "rows", "section")


@dataclass
class Context:
    """What the stages of one ``reproduce`` run share.

    Parameters
    ----------
    model : DrumModel
        The model on the paper's parameters.
    quick : bool
        Smaller sizes (for tests); each stage says what it makes smaller.
    seed : int
        The seed of the run's noisy stages (each stage says which seed it derives from it).
    progress : bool
        Progress bars on stderr, for the stages that have them.
    results : dict
        ``results.json`` as it grows: the run's header, then each stage's ``KEYS``.
    objects : dict
        What the figures need and ``results.json`` does not hold: each stage's analysis
        result objects, under their ``results.json`` keys.
    """

    model: DrumModel
    quick: bool
    seed: int
    progress: bool
    results: dict
    objects: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Row:
    """One row of the table of ``report.md``: the paper's number beside drumflow's.

    Parameters
    ----------
    label : str
        The row's name, unique in the table: its place in
        :data:`drumflow.report.markdown.TABLE_ORDER` (a label not listed there goes after
        those listed, in the order of the stages) and its key in
        :func:`drumflow.report.markdown.table_sources`.
    build : callable
        ``build(t) -> str``, the row's Markdown line ``| quantity | paper | drumflow | note |``.
        Every number of the line is printed by ``t`` (a :class:`drumflow.report.markdown.Cells`)
        from its ``results.json`` path, so that the tests can check each against its source.
    """

    label: str
    build: Callable[[Cells], str]


@dataclass(frozen=True)
class Section:
    """A stage's paragraphs of ``report.md``, under a ``##`` heading.

    Parameters
    ----------
    key : str
        Which section: the paper's figure it reproduces (``"Fig. 1"``), placed by
        :data:`drumflow.report.markdown.SECTION_ORDER`, or any other name (placed after
        those, in the order of the stages). Stages that give the same key share one section,
        their paragraphs in the order of the stages (Fig. 4: slowing down, then the τ_D tail).
    heading : str or None
        The heading, without ``##``; ``None`` for paragraphs that continue a section whose
        heading another stage gives (the key if none does).
    paragraphs : tuple of str
        Markdown paragraphs (a table is one paragraph), each followed by a blank line.
    """

    key: str
    heading: str | None
    paragraphs: tuple[str, ...]


def load(paths: tuple[str, ...] | None = None) -> list[ModuleType]:
    """The stage modules, in the order they run: :func:`drumflow.registry.stages`, resolved and checked.

    Parameters
    ----------
    paths : tuple of str, optional
        Module paths; by default those of the registry.

    Returns
    -------
    list of module
        The modules, each checked to define everything of :data:`PROTOCOL`.

    Raises
    ------
    TypeError
        A module lacks a name of the protocol, or two stages share a ``TITLE`` or a key of
        ``KEYS`` (checked before anything runs, so a broken registration costs no computation).

    Examples
    --------
    >>> [m.TITLE for m in load()][:2]
    ['constants', 'steady branch']
    """
    from ... import registry

    modules = [registry.resolve(p) for p in (registry.stages() if paths is None else paths)]
    titles: dict[str, str] = {}
    keys: dict[str, str] = {}
    for m in modules:
        missing = [name for name in PROTOCOL if not hasattr(m, name)]
        if missing:
            raise TypeError(
                f"stage module {m.__name__} lacks {', '.join(missing)}; a stage defines {', '.join(PROTOCOL)}"
            )
        if m.TITLE in titles:
            raise TypeError(f"stage modules {titles[m.TITLE]} and {m.__name__} share the TITLE {m.TITLE!r}")
        titles[m.TITLE] = m.__name__
        for k in m.KEYS:
            if k in keys:
                raise TypeError(f"stage modules {keys[k]} and {m.__name__} both store results.json key {k!r}")
            keys[k] = m.__name__
    return modules
