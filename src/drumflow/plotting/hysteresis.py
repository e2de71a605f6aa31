"""Figures of the hysteresis loop: the paper's Fig. 1, the loop of the mean flow, ``omega_+-`` against the rate."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .. import paper
from ..analysis.hysteresis import HysteresisResult, RampResult

__all__ = ["plot_fig1", "plot_loop", "plot_rate_dependence"]

_PLUS, _MINUS = "tab:red", "tab:blue"


def _fig_of(ax: Axes) -> Figure:
    fig = ax.get_figure()
    assert isinstance(fig, Figure)
    return fig


def plot_fig1(ramp_result: RampResult, fig: Figure | None = None, t_range: tuple[float, float] | None = None) -> Figure:
    """The paper's Fig. 1: ``v(t)``, ``theta(t)`` and ``omega(t)`` for one up-down ramp.

    ``omega_+`` (B of the first avalanche that does not stop on the way up) and
    ``omega_-`` (the first stop on the way down) are marked by vertical lines in all
    panels and by horizontal lines in the ``omega`` panel; ``theta_m`` and ``theta_r``
    by dotted lines in the ``theta`` panel.

    Parameters
    ----------
    ramp_result : RampResult
        From :func:`drumflow.analysis.hysteresis.ramp_hysteresis`.
    fig : Figure, optional
        Drawn into (cleared first); a new 7 x 7 inch figure if omitted.
    t_range : (float, float), optional
        Time window to show (default: the whole protocol).

    Returns
    -------
    Figure
    """
    r = ramp_result
    if fig is None:
        fig = plt.figure(figsize=(7.5, 7.0))
    else:
        fig.clear()
    axes = fig.subplots(3, 1, sharex=True)
    s = r.samples
    t = s["t"].to_numpy(float)
    sel = np.ones(t.shape, bool) if t_range is None else (t >= t_range[0]) & (t <= t_range[1])
    tr = r.transitions
    axes[0].plot(t[sel], s["v"].to_numpy(float)[sel], lw=0.7, color="k")
    axes[1].plot(t[sel], s["theta"].to_numpy(float)[sel], lw=0.7, color="k")
    axes[2].plot(t[sel], s["omega"].to_numpy(float)[sel] * 1e4, lw=1.2, color="k")
    axes[1].axhline(r.model.theta_m, ls=":", color="0.4", lw=0.8)
    axes[1].axhline(r.model.theta_r, ls=":", color="0.4", lw=0.8)
    axes[1].annotate(
        r"$\theta_m$",
        (1.0, r.model.theta_m),
        xycoords=("axes fraction", "data"),
        xytext=(3, 0),
        textcoords="offset points",
        va="center",
        fontsize=8,
    )
    axes[1].annotate(
        r"$\theta_r$",
        (1.0, r.model.theta_r),
        xycoords=("axes fraction", "data"),
        xytext=(3, 0),
        textcoords="offset points",
        va="center",
        fontsize=8,
    )
    marks = [
        (tr.t_plus, tr.omega_plus, _PLUS, r"$\omega_+$"),
        (tr.t_minus, tr.omega_minus, _MINUS, r"$\omega_-$"),
    ]
    for tm, wm, col, name in marks:
        if not (math.isfinite(tm) and math.isfinite(wm)):
            continue
        for ax in axes:
            ax.axvline(tm, color=col, ls="--", lw=0.9)
        axes[2].axhline(wm * 1e4, color=col, ls="--", lw=0.9)
        axes[2].plot([tm], [wm * 1e4], "o", color=col, ms=5, label=f"{name} = {wm:.4e}")
    axes[2].axhline(
        paper.OMEGA_PLUS * 1e4, color=_PLUS, ls=":", lw=0.8, label=f"paper $\\omega_+$ = {paper.OMEGA_PLUS:.3e}"
    )
    axes[2].axhline(
        paper.OMEGA_MINUS * 1e4, color=_MINUS, ls=":", lw=0.8, label=f"paper $\\omega_-$ = {paper.OMEGA_MINUS:.3e}"
    )
    if t_range is not None:
        axes[2].set_xlim(*t_range)
    if not tr.became_continuous:
        axes[0].text(0.02, 0.9, "flow never became continuous", transform=axes[0].transAxes, fontsize=8, va="top")
    elif not tr.stopped:
        axes[0].text(0.02, 0.9, "continuous flow never stopped", transform=axes[0].transAxes, fontsize=8, va="top")
    axes[0].set_ylabel(r"$v$  (flow velocity)")
    axes[1].set_ylabel(r"$\theta$  (rad)")
    axes[2].set_ylabel(r"$\omega$  ($10^{-4}$)")
    axes[2].set_xlabel(r"$t$  (dimensionless time)")
    axes[2].legend(fontsize=7, loc="upper left", ncol=2)
    for label, ax in zip("abc", axes, strict=True):
        ax.text(-0.1, 1.0, f"({label})", transform=ax.transAxes, fontsize=9, va="top")
    noise = "0" if r.noise == 0 else f"{r.noise:.0e}"
    fig.suptitle(
        f"Fig. 1: up-down ramp, $|d\\omega/dt|$ = {r.rate:.2g}, $D_0$ = {noise} ({r.method})",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def _arrow_along(ax: Axes, x: np.ndarray, y: np.ndarray, color: str) -> None:
    """Arrow heads at a third and two thirds of a branch, pointing the way it is run."""
    n = len(x)
    if n < 3:
        return
    for f in (1 / 3, 2 / 3):
        i = min(n - 2, max(0, int(f * n)))
        ax.annotate(
            "",
            xy=(x[i + 1], y[i + 1]),
            xytext=(x[i], y[i]),
            arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.2, "mutation_scale": 14},
        )


def plot_loop(ramp_result: RampResult, ax: Axes | None = None) -> Figure:
    """The hysteresis loop: time-averaged ``v`` against ``omega`` on the way up and on the way down.

    Each point is the mean of ``v`` over a window of the ramp (``RampResult.loop``);
    arrows give the direction, dashed lines mark ``omega_+`` and ``omega_-``.

    Returns
    -------
    Figure
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6.0, 4.2))
    r = ramp_result
    lp = r.loop
    for branch, col, name in (
        ("up", _PLUS, r"ramp up ($\dot\omega > 0$)"),
        ("down", _MINUS, r"ramp down ($\dot\omega < 0$)"),
    ):
        d = lp[lp["branch"] == branch]
        x = d["omega"].to_numpy(float) * 1e4
        y = d["v_mean"].to_numpy(float)
        ax.plot(x, y, "o-", color=col, ms=3, lw=1.0, label=name)
        _arrow_along(ax, x, y, col)
    tr = r.transitions
    for w, col, name in ((tr.omega_plus, _PLUS, r"$\omega_+$"), (tr.omega_minus, _MINUS, r"$\omega_-$")):
        if math.isfinite(w):
            ax.axvline(w * 1e4, color=col, ls="--", lw=0.9, label=f"{name} = {w:.4e}")
    if not tr.became_continuous:
        ax.text(0.98, 0.03, "flow never became continuous", transform=ax.transAxes, ha="right", fontsize=8)
    ax.set_xlabel(r"$\omega$  ($10^{-4}$)")
    ax.set_ylabel(r"$\langle v \rangle$  (time average over a window)")
    noise = "0" if r.noise == 0 else f"{r.noise:.0e}"
    ax.set_title(f"Hysteresis loop, $|d\\omega/dt|$ = {r.rate:.2g}, $D_0$ = {noise}", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    return _fig_of(ax)


def plot_rate_dependence(result: HysteresisResult, ax: Axes | None = None) -> Figure:
    """``omega_+`` and ``omega_-`` against the ramp rate (log x), one colour per noise.

    Markers are means over start offsets (``D0 = 0``) or seeds (``D0 > 0``); bars
    their min-max; rates at which the flow never became continuous are left out.
    Horizontal lines: the paper's values (dotted), the fixed-``omega`` end of the
    intermittent regime ``omega_c`` and the Hopf point ``omega_H`` (thin grey), and the
    fitted ``rate -> 0`` limits at ``D0 = 0`` (dashed curves: the fits, drawn over
    the rates they use).

    Returns
    -------
    Figure
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(11.0, 5.0), layout="constrained")
    summ = result.summary()
    noises = sorted(summ["noise"].unique())
    cmap = plt.get_cmap("viridis")
    for j, d0 in enumerate(noises):
        col = "k" if d0 == 0 else cmap(0.15 + 0.7 * j / max(1, len(noises) - 1))
        d = summ[summ["noise"] == d0]
        lab = "0" if d0 == 0 else f"{d0:.0e}"
        for key, mk, ls in (("omega_plus", "^", "-"), ("omega_minus", "v", "--")):
            y = d[key].to_numpy(float)
            ok = np.isfinite(y)
            if not ok.any():
                continue
            x = d["rate"].to_numpy(float)[ok]
            lo = d[key + "_min"].to_numpy(float)[ok]
            hi = d[key + "_max"].to_numpy(float)[ok]
            yv = y[ok]
            sign = "+" if key == "omega_plus" else "-"
            ax.errorbar(
                x,
                yv * 1e4,
                yerr=[(yv - lo) * 1e4, (hi - yv) * 1e4],
                fmt=mk + ls,
                color=col,
                ms=5,
                lw=1.0,
                capsize=2,
                label=f"$\\omega_{sign}$, $D_0$ = {lab}",
            )
    lim = result.limits.get(0.0, {})
    for key, ls in (("plus", "-."), ("minus_sqrt", (0, (1, 1, 4, 1)))):
        f = lim.get(key)
        if f is None:
            continue
        xr = np.geomspace(min(f.rates) / 10, max(f.rates), 100)
        name = r"$\omega_+$" if key == "plus" else r"$\omega_-$"
        form = "linear" if f.q == 1 else f"$\\propto$ rate$^{{{f.q:.2g}}}$"
        ax.plot(
            xr,
            f(xr) * 1e4,
            ls=ls,
            color="0.35",
            lw=0.9,
            label=f"fit {name}, $D_0$ = 0 ({form}): {name}(0) = {f.omega0:.5e}",
        )
    ax.axhline(paper.OMEGA_PLUS * 1e4, color=_PLUS, ls=":", lw=1.2, label=f"paper $\\omega_+$ = {paper.OMEGA_PLUS:.3e}")
    ax.axhline(
        paper.OMEGA_MINUS * 1e4, color=_MINUS, ls=":", lw=1.2, label=f"paper $\\omega_-$ = {paper.OMEGA_MINUS:.3e}"
    )
    wc = 0.5 * (result.omega_c[0] + result.omega_c[1])
    ax.axhline(wc * 1e4, color="0.6", lw=0.8, label=f"$\\omega_c$ = {wc:.5e} (end of intermittency, fixed $\\omega$)")
    ax.axhline(
        result.omega_hopf * 1e4,
        color="0.6",
        lw=0.8,
        ls="--",
        label=f"$\\omega_H$ = {result.omega_hopf:.5e} (Hopf point, Eq. 5)",
    )
    ax.set_xscale("log")
    ax.set_xlabel(r"ramp rate $|d\omega/dt|$")
    ax.set_ylabel(r"$\omega$  ($10^{-4}$)")
    ax.set_title(r"$\omega_+$ (up) and $\omega_-$ (down) against the ramp rate and the noise $D_0$", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return _fig_of(ax)
