"""``drumflow reproduce``: every analysis on the paper's parameters, its figures, ``results.json`` and ``report.md``.

The stages are those of the registry (:func:`drumflow.registry.stages`: constants, the
continuous-flow branch, critical slowing down, hysteresis under ramps, noisy statistics for
Fig. 3 and Fig. 4(b)), each a module of :mod:`drumflow.report.stages`, run in that order;
then the figures of every stage and the report (:mod:`.markdown`).
Everything is written to a staging folder inside the output folder, ``.drumflow-partial/``,
whose ``results.json`` is saved after each stage (an interruption loses nothing computed);
only a complete run is moved into the output folder. So the output folder always holds one
complete run, or what it held before.
The paper's values set beside drumflow's come from :mod:`drumflow.paper`; ``docs/paper.md``
says how the project reads them.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import paper
from .._version import __version__
from ..io import to_jsonable, write_json_atomic
from ..model import DrumModel, ParameterError
from . import stages
from .markdown import derived_numbers, discussion_order, make_report

__all__ = ["reproduce", "ReproduceResult"]

#: The last stage, after the registry's: every stage's figures, then ``report.md``.
FIGURES_TITLE = "figures and report"


@dataclass
class ReproduceResult:
    """Everything ``reproduce`` computed: ``results`` (JSON-ready) and the files written.

    Parameters
    ----------
    out_dir : pathlib.Path
        The output folder.
    results : dict
        Every number computed, JSON-ready (``results.json``).
    files : list of pathlib.Path
        The files written.

    Examples
    --------
    >>> res = reproduce("drumflow-results", quick=True)  # doctest: +SKIP
    >>> sorted(p.name for p in res.files)[:2]  # doctest: +SKIP
    ['fig1.png', 'fig2a.png']

    (Skipped: runs every analysis, minutes even with ``quick``, and writes files.)
    """

    out_dir: Path
    results: dict
    files: list[Path] = field(default_factory=list)


class _Stages:
    """One line per stage on stderr (a tqdm bar on a terminal)."""

    def __init__(self, names: list[str], enabled: bool):
        self.names = names
        self.bar = None
        self.enabled = enabled
        if enabled and sys.stderr.isatty():
            from tqdm.auto import tqdm

            self.bar = tqdm(total=len(names), unit="stage", dynamic_ncols=True)

    def start(self, name: str) -> float:
        if self.bar is not None:
            self.bar.set_description(name)
        elif self.enabled:
            print(f"[{self.names.index(name) + 1}/{len(self.names)}] {name} ...", file=sys.stderr, flush=True)
        return time.perf_counter()

    def done(self, name: str, t0: float) -> float:
        dt = time.perf_counter() - t0
        if self.bar is not None:
            self.bar.write(f"{name}: {dt:.1f} s")
            self.bar.update(1)
        elif self.enabled:
            print(f"      {name}: done in {dt:.1f} s", file=sys.stderr, flush=True)
        return dt

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _save(fig, out: Path, stem: str, files: list[Path]) -> None:
    from ..io import save_figure

    for ext in ("png", "pdf"):
        p = out / f"{stem}.{ext}"
        if ext == "png":
            save_figure(fig, p, dpi=130)
        else:
            save_figure(fig, p)
        files.append(p)
    import matplotlib.pyplot as plt

    plt.close(fig)


#: The staging folder of a run in progress, inside the output folder.
STAGING = ".drumflow-partial"


def holds_complete_run(out: Path) -> bool:
    """Whether folder ``out`` holds a complete ``reproduce`` run (its ``report.md`` and ``results.json``).

    Examples
    --------
    >>> import tempfile
    >>> holds_complete_run(Path(tempfile.mkdtemp()))
    False
    """
    return (out / "report.md").is_file() and (out / "results.json").is_file()


def _commit(staging: Path, out: Path, files: list[Path]) -> list[Path]:
    """Move the staged files into ``out`` (``results.json`` and ``report.md`` last), then remove
    ``staging``. Ctrl-C is held off for these few renames, so the folder is never half replaced."""
    import os

    from ..interrupt import StopRequest

    order = sorted(files, key=lambda p: p.name in ("results.json", "report.md"))
    with StopRequest():
        for p in order:
            os.replace(p, out / p.name)
        for rest in staging.iterdir():  # nothing else is staged; a stray temporary file is dropped
            rest.unlink()
        staging.rmdir()
    return [out / p.name for p in files]


def reproduce(
    out_dir: str | Path = "drumflow-results",
    quick: bool = False,
    progress: bool = True,
    seed: int = 0,
    overwrite: bool = False,
) -> ReproduceResult:
    """Run every analysis on the paper's parameters and write figures, ``results.json`` and ``report.md``.

    The stages are the registry's (:func:`drumflow.registry.stages`), run in its order, each
    followed by a checkpoint of ``results.json`` in the staging folder; then the figures of
    every stage, in the order the report discusses them, ``results.json`` and ``report.md``.

    Parameters
    ----------
    out_dir : path
        Output folder (created if needed).
    quick : bool
        Smaller sizes (for tests): 2,000 noisy avalanches per figure instead of 100,000
        (:mod:`drumflow.report.stages.fig3`), coarser scans; each stage module says what it makes smaller.
    progress : bool
        Stage lines / progress bars on stderr.
    seed : int
        Seed of the noisy runs (Fig. 3 uses ``seed``, Fig. 4(b) ``seed + 1``).
    overwrite : bool
        Replace a complete earlier run in ``out_dir``; without it such a folder is refused
        before anything is computed.

    Returns
    -------
    ReproduceResult
        The results and the files written.

    Raises
    ------
    ParameterError
        ``out_dir`` cannot be created or written, or holds a complete run and ``overwrite`` is not given.
    TypeError
        A registered stage does not follow the protocol of :mod:`drumflow.report.stages`
        (checked before anything runs, and after each stage for the keys it stored).

    Examples
    --------
    >>> res = reproduce("drumflow-results", quick=True)  # doctest: +SKIP
    >>> (res.out_dir / "report.md").exists()  # doctest: +SKIP
    True

    (Skipped: runs every analysis, minutes even with ``quick``, and writes the folder.)
    """
    modules = stages.load()  # a broken registration is refused before the folder is touched
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"output folder {str(out)!r} cannot be created: {exc.strerror or exc}") from None
    if not out.is_dir():
        raise ParameterError(f"output folder {str(out)!r} is not a folder")
    if holds_complete_run(out) and not overwrite:
        raise ParameterError(
            f"output folder {str(out)!r} holds a complete run (report.md, results.json): give --overwrite to "
            "replace it, or another --out"
        )
    import shutil

    staging = out / STAGING
    try:
        if staging.exists():  # an earlier run that was interrupted: its stages are not resumed
            shutil.rmtree(staging)
        staging.mkdir()
    except OSError as exc:
        raise ParameterError(f"output folder {str(out)!r} is not writable: {exc.strerror or exc}") from None

    model = DrumModel()
    files: list[Path] = []
    results: dict = {
        "drumflow_version": __version__,
        "options": {
            "out_dir": str(out),
            "quick": quick,
            "seed": seed,
            "command": "drumflow reproduce" + (" --quick" if quick else "") + f" --out {out} --seed {seed}",
        },
        "model": model.params(),
        "paper": dict(paper.REPORTED),
        "timings_s": {},
    }
    ctx = stages.Context(model=model, quick=quick, seed=seed, progress=progress, results=results)
    st = _Stages([m.TITLE for m in modules] + [FIGURES_TITLE], progress)

    def checkpoint() -> None:
        write_json_atomic(staging / "results.json", results)

    try:
        for m in modules:
            t = st.start(m.TITLE)
            before = set(results)
            m.run(ctx)
            stored = [k for k in results if k not in before]
            if sorted(stored) != sorted(m.KEYS):
                raise TypeError(
                    f"stage module {m.__name__} stored {stored} in results.json, not its KEYS {list(m.KEYS)}"
                )
            results["timings_s"][m.TITLE] = st.done(m.TITLE, t)
            checkpoint()

        t = st.start(FIGURES_TITLE)
        for m in discussion_order(modules, results):
            for stem, fig in m.figures(ctx).items():
                _save(fig, staging, stem, files)
        results["timings_s"][FIGURES_TITLE] = time.perf_counter() - t
        results["timings_s"]["total"] = sum(v for k, v in results["timings_s"].items() if k != "total")
        results["figures"] = [p.name for p in files]
        results["derived"] = derived_numbers(results)
        checkpoint()
        files.append(staging / "results.json")
        report = make_report(results)
        (staging / "report.md").write_text(report)
        files.append(staging / "report.md")
        files = _commit(staging, out, files)
        st.done(FIGURES_TITLE, t)
    finally:
        st.close()
    return ReproduceResult(out_dir=out, results=to_jsonable(results), files=files)
