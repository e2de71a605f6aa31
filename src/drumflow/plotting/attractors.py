"""Figure of the spatial drum's attractors: the rest profiles of each cycle with its basin, and the symmetric cycle's multiplier."""

from __future__ import annotations

import math

import numpy as np

from ..model import ParameterError
from ._figure import new_figure

__all__ = ["attractors_figure"]


def _survey_panel(ax, survey, theta_m: float | None, theta_r: float | None) -> None:
    from ..spatial.attractors import SAMPLED_KINDS

    m = survey.attractors[0].states.shape[1] if survey.attractors else survey.cells - 1
    x = np.arange(m)
    # basins among the perturbed and random starts (the flat start is one point)
    for a, (att, b) in enumerate(zip(survey.attractors, survey.basins(SAMPLED_KINDS), strict=True)):
        k, n_starts, (lo, hi) = b["starts"], b["of"], b["ci"]
        if att.continuous:
            # no rests to draw: a line in the legend only
            ax.plot([], [], " ", label=f"{a}: continuous flow; basin {k}/{n_starts} [{lo:.2f}, {hi:.2f}]")
            continue
        if att.by_symmetry:
            what = "mirror image (no start)"
        elif att.symmetric and k == 0:
            what = "symmetric, flat start only"
        else:
            what = f"basin {k}/{n_starts} [{lo:.2f}, {hi:.2f}]"
        label = f"{a}: period {att.period}, onsets {','.join(map(str, att.onsets))}; {what}"
        style = ":" if att.by_symmetry else "--" if att.symmetric else "-"
        for s_i, state in enumerate(att.states):
            ax.plot(x, np.degrees(state), style, marker="o", ms=3, color=f"C{a % 10}", lw=1.2,
                    label=label if s_i == 0 else None)  # fmt: skip
    for th, name in ((theta_m, r"$\theta_m$"), (theta_r, r"$\theta_r$")):
        if th is not None:
            ax.axhline(math.degrees(th), color="0.6", lw=0.7, ls="-.")
            ax.annotate(name, (1.0, math.degrees(th)), xycoords=("axes fraction", "data"), fontsize=7,
                        xytext=(2, 0), textcoords="offset points", va="center")  # fmt: skip
    ax.set_xticks(x)
    ax.set_xlabel("interface j")
    ax.set_ylabel(r"$\theta_j$ at the end of each avalanche (deg)")
    ax.set_title(rf"N = {survey.cells}, $\omega$ = {survey.omega:g}: cycles of the rest map", fontsize=9)
    ax.grid(alpha=0.3)
    if survey.unresolved:
        ax.plot([], [], " ", label=f"{survey.unresolved} of {len(survey.assignment)} starts: no period "
                f"<= {survey.max_period} after {survey.transient} avalanches")  # fmt: skip
    ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=1, frameon=False)


def attractors_figure(surveys, *, stability=None, fig=None, theta_m: float | None = None, theta_r: float | None = None):
    """The attractors of the rest map (one panel per survey) and the symmetric cycle's multiplier against ``omega``.

    Parameters
    ----------
    surveys : sequence of drumflow.spatial.attractors.AttractorSurvey
        One panel each: every cycle's states (``theta_j`` at the end of each of its
        avalanches), coloured by cycle; dashed: a mirror-symmetric cycle, dotted: a mirror image
        that no start reached. The legend gives the period, the onset interfaces and the basin
        among the perturbed and random starts with its 95 % Wilson interval.
    stability : dict, optional
        ``{N: [SymmetricStability, ...]}``: a last panel, the multiplier per avalanche against ``omega``.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first).
    theta_m, theta_r : float, optional
        Reference angles (radians) drawn as lines.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per survey, and the multiplier's panel last when ``stability`` is given.
    """
    surveys = list(surveys)
    if not surveys and not stability:
        raise ParameterError("nothing to draw: give surveys or stability")
    panels = len(surveys) + (1 if stability else 0)
    fig = new_figure(fig, (4.6 * panels, 5.2))
    axes = np.atleast_1d(fig.subplots(1, panels, squeeze=False)[0])
    for ax, survey in zip(axes, surveys, strict=False):
        _survey_panel(ax, survey, theta_m, theta_r)
    if stability:
        ax = axes[-1]
        for i, (cells, rows) in enumerate(sorted(stability.items())):
            w = [r.omega for r in rows]
            mu = [r.multiplier for r in rows]
            ax.plot(w, mu, "o-", color=f"C{i}", ms=4, label=f"N = {cells}")
        ax.axhline(1.0, color="0.4", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_xscale("log")
        from matplotlib.ticker import NullFormatter

        ws = sorted({r.omega for rows in stability.values() for r in rows})
        ax.set_xticks(ws, [f"{w:g}" for w in ws], rotation=45, fontsize=7)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(r"$\omega$")
        ax.set_ylabel("antisymmetric growth per avalanche")
        ax.set_title("stability of the mirror-symmetric cycle\n(above 1: unstable)", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    return fig
