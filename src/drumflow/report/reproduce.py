"""``drumflow reproduce``: every analysis on the paper's parameters, its figures, ``results.json`` and ``report.md``.

Stages: constants, the continuous-flow branch, critical slowing down, hysteresis under
ramps, noisy statistics for Fig. 3 and Fig. 4(b), figures and the report (:mod:`.markdown`).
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
from .markdown import derived_numbers, make_report

__all__ = ["reproduce", "ReproduceResult"]

#: Deprecated aliases in the analyses' dictionaries, kept there for the command line but left
#: out of ``results.json``, where every name says which number it is.
_SLOWDOWN_ALIASES = (
    "p_fitted",
    "p_fitted_stderr",
    "omega_plus_fitted",
    "omega_plus_fitted_stderr",
    "omega_plus_fitted_minus_omega_c",
    "p_fitted_data",
)
_HYSTERESIS_ALIASES = ("omega_plus", "omega_minus")


def _drop(d: dict, keys) -> dict:
    return {k: v for k, v in d.items() if k not in keys}


#: How the figures name the marked omega_+ and omega_-: the report's table gives the mean over
#: start offsets, the figures mark the run from start offset 0.
OFFSET0_NOTE = " (run from offset 0)"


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

    Parameters
    ----------
    out_dir : path
        Output folder (created if needed).
    quick : bool
        Smaller sizes (for tests): 2,000 noisy avalanches per figure instead of 100,000, coarser scans.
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

    Examples
    --------
    >>> res = reproduce("drumflow-results", quick=True)  # doctest: +SKIP
    >>> (res.out_dir / "report.md").exists()  # doctest: +SKIP
    True

    (Skipped: runs every analysis, minutes even with ``quick``, and writes the folder.)
    """
    from ..analysis.creep import omega_creep
    from ..analysis.hysteresis import analyse_hysteresis
    from ..analysis.slowdown import analyse_slowdown
    from ..analysis.statistics import analyse_statistics
    from ..analysis.steady import analyse_steady
    from ..plotting import hysteresis as ph
    from ..plotting import slowdown as psd
    from ..plotting import statistics as pst
    from ..plotting import steady as pss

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
    n_stats = 2_000 if quick else 100_000  # noisy avalanches per figure (the fast path)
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
    names = [
        "constants",
        "steady branch",
        "slowing down",
        "hysteresis",
        "statistics (Fig. 3)",
        "statistics (Fig. 4b)",
        "figures and report",
    ]
    st = _Stages(names, progress)

    def checkpoint() -> None:
        write_json_atomic(staging / "results.json", results)

    try:
        t = st.start(names[0])
        results["constants"] = model.constants()
        results["timings_s"][names[0]] = st.done(names[0], t)

        t = st.start(names[1])
        steady = analyse_steady(model, quick=quick)
        results["steady"] = steady.to_dict()
        results["timings_s"][names[1]] = st.done(names[1], t)
        checkpoint()

        t = st.start(names[2])
        slow = analyse_slowdown(model, quick=quick)
        results["slowdown"] = _drop(slow.to_dict(), _SLOWDOWN_ALIASES)
        results["slowdown"].update(omega_creep(model).to_dict())  # the other end of the intermittent regime
        results["timings_s"][names[2]] = st.done(names[2], t)
        checkpoint()

        t = st.start(names[3])
        hyst = analyse_hysteresis(model, quick=quick)
        results["hysteresis"] = _drop(hyst.to_dict(), _HYSTERESIS_ALIASES)
        results["timings_s"][names[3]] = st.done(names[3], t)
        checkpoint()

        t = st.start(names[4])
        s3 = analyse_statistics(
            model, omega=paper.FIG3_OMEGA, noise=paper.STATS_NOISE, avalanches=n_stats, seed=seed, progress=progress
        )
        results["stats_fig3"] = s3.to_dict()
        results["timings_s"][names[4]] = st.done(names[4], t)
        checkpoint()

        t = st.start(names[5])
        p_measured = results["slowdown"].get("p_paper_omega_plus") or paper.P
        s4 = analyse_statistics(
            model,
            omega=paper.FIG4B_OMEGA,
            noise=paper.STATS_NOISE,
            avalanches=n_stats,
            seed=seed + 1,
            p=paper.P,
            progress=progress,
        )
        results["stats_fig4b"] = s4.to_dict()
        results["stats_fig4b"]["one_plus_one_over_p_measured"] = 1.0 + 1.0 / p_measured
        results["timings_s"][names[5]] = st.done(names[5], t)
        checkpoint()

        t = st.start(names[6])
        from ..simulation import simulate

        det = simulate(model, omega=paper.FIG3_OMEGA, avalanches=2).avalanches.iloc[1]
        results["fig2"] = {
            "omega": paper.FIG3_OMEGA,
            **{k: float(det[k]) for k in ("tau_A", "tau_B", "tau_C", "tau_D", "theta_A", "v_peak")},
        }
        # the figures mark the run from start offset 0; the report's table gives the mean over offsets
        _save(ph.plot_fig1(hyst.fig1, mark_note=OFFSET0_NOTE), staging, "fig1", files)
        _save(ph.plot_loop(hyst.fig1, mark_note=OFFSET0_NOTE), staging, "fig1_loop", files)
        _save(ph.plot_rate_dependence(hyst), staging, "hysteresis_rate", files)
        _save(pss.plot_friction_loop(model, omega=paper.FIG3_OMEGA), staging, "fig2", files)
        _save(pss.plot_bifurcation(steady), staging, "bifurcation", files)
        _save(pss.plot_flow_curve(steady), staging, "flow_curve", files)
        _save(pst.plot_fig3(s3, deterministic=s3.deterministic), staging, "fig3", files)
        # Fig. 4 as its two panels, each a figure of its own (one set of files, each readable)
        _save(psd.plot_slowdown(slow), staging, "fig4a", files)
        _save(pst.plot_fig4b(s4), staging, "fig4b", files)
        results["timings_s"][names[6]] = time.perf_counter() - t
        results["timings_s"]["total"] = sum(v for k, v in results["timings_s"].items() if k != "total")
        results["figures"] = [p.name for p in files]
        results["derived"] = derived_numbers(results)
        checkpoint()
        files.append(staging / "results.json")
        report = make_report(results)
        (staging / "report.md").write_text(report)
        files.append(staging / "report.md")
        files = _commit(staging, out, files)
        st.done(names[6], t)
    finally:
        st.close()
    return ReproduceResult(out_dir=out, results=to_jsonable(results), files=files)
