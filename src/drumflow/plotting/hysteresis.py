"""Figures of the hysteresis loop: the paper's Fig. 1, the loop of the mean flow, ``omega_+-`` against the rate."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .. import paper
from ..analysis.hysteresis import HysteresisResult, RampResult, _stop_times
from ..model import ParameterError
from ._figure import free_region, loop_closes_note, new_figure, notes_below_legend, place_legend

__all__ = ["plot_fig1", "plot_loop", "plot_rate_dependence", "loop_bins"]

_PLUS, _MINUS = "tab:red", "tab:blue"


def _fig_of(ax: Axes) -> Figure:
    fig = ax.get_figure()
    assert isinstance(fig, Figure)
    return fig


def plot_fig1(
    ramp_result: RampResult,
    fig: Figure | None = None,
    t_range: tuple[float, float] | None = None,
    mark_note: str = "",
) -> Figure:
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
    mark_note : str, optional
        Put after the names in the legend, ``"omega_+ (run from offset 0) = ..."`` for
        ``" (run from offset 0)"``: the legend is placed (clear of the ramp) with its
        final text.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from drumflow.analysis.hysteresis import ramp_hysteresis
    >>> r = ramp_hysteresis(rate=1e-8)
    >>> fig = plot_fig1(r)
    >>> len(fig.axes)
    3
    >>> plt.close(fig)
    """
    r = ramp_result
    fig = new_figure(fig, (7.5, 7.0))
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
        axes[2].plot([tm], [wm * 1e4], "o", color=col, ms=5, label=f"{name}{mark_note} = {wm:.4e}")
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
    for label, ax in zip("abc", axes, strict=True):
        ax.set_title(f"({label})", loc="left", fontsize=9)
    noise = "0" if r.noise == 0 else f"{r.noise:.0e}"
    fig.suptitle(
        f"Fig. 1: up-down ramp, $|d\\omega/dt|$ = {r.rate:.2g}, $D_0$ = {noise} ({r.method})",
        fontsize=10,
    )
    # clear of the ramp and of the omega_+- lines; below the panel if no room inside
    cands = [{"loc": loc, "ncols": nc} for nc in (1, 2) for loc in ("upper left", "upper right", "lower center")]
    place_legend(axes[2], locs=cands, outside="below", fontsize=7)
    return fig


def _arrow(ax: Axes, p0: tuple[float, float], p1: tuple[float, float], color: str) -> None:
    ax.annotate(
        "",
        xy=p1,
        xytext=p0,
        arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.4, "mutation_scale": 15, "shrinkA": 0, "shrinkB": 0},
        annotation_clip=True,
    )


def _arrows_along(ax: Axes, x: np.ndarray, y: np.ndarray, color: str, at: tuple[float, ...] = (0.25, 0.75)) -> None:
    """Arrows along a branch in the direction it is run: on its jump (the largest step in
    ``y``) and, spanning a few points, where ``x`` is at the fractions ``at`` of its range."""
    n = len(x)
    if n < 2:
        return
    jump = int(np.argmax(np.abs(np.diff(y))))
    spans = [(jump, jump + 1)]
    for f in at:
        i = int(np.argmin(np.abs(x - (x.min() + f * np.ptp(x)))))
        a, b = max(0, i - 2), min(n - 1, i + 2)
        if b > a and (b < jump - 1 or a > jump + 2):
            spans.append((a, b))
    for a, b in spans:
        ax.annotate(
            "",
            xy=(x[b], y[b]),
            xytext=(x[a], y[a]),
            arrowprops={
                "arrowstyle": "-|>",
                "color": color,
                "lw": 1.6,
                "mutation_scale": 16,
                "shrinkA": 3,
                "shrinkB": 3,
            },
            zorder=4,
        )


def loop_bins(ramp_result: RampResult, window: float | None = None) -> pd.DataFrame:
    """The points of the hysteresis loop: time averages of ``v`` over stretches of the ramp.

    ``window=None`` (default): one point per avalanche cycle (from B to the next B) in
    intermittent flow; continuous flow (a slip longer than 1.5 median cycles) is cut into
    windows of half the median B-to-B interval up to its stop. The stick after that stop
    (the loading of the next avalanche), the loading from rest before the first B and a
    cycle cut short by the end of the protocol are left out: they are not whole cycles. A float ``window``: windows of
    that length on each branch, as :attr:`RampResult.loop`.

    Parameters
    ----------
    ramp_result : RampResult
        From :func:`drumflow.analysis.hysteresis.ramp_hysteresis` (with samples).
    window : float, optional
        Fixed window length instead of one point per cycle.

    Returns
    -------
    DataFrame
        Columns ``branch`` (``"up"``/``"down"``), ``t_start``, ``t_stop``, ``omega``
        (time average over the stretch), ``v_mean``, ``kind`` (``"cycle"``, ``"flow"`` or
        ``"window"``), and in ``attrs``: ``window`` (the length used for continuous flow
        or the fixed windows) and ``binning`` (``"cycles"`` or ``"window"``).

    Raises
    ------
    ParameterError
        If ``window`` is not a positive number.

    Examples
    --------
    >>> from drumflow.analysis.hysteresis import ramp_hysteresis
    >>> bins = loop_bins(ramp_hysteresis(rate=1e-8))
    >>> sorted(set(bins["branch"])), bins.attrs["binning"]
    (['down', 'up'], 'cycles')
    """
    r = ramp_result
    cols = ["branch", "t_start", "t_stop", "omega", "v_mean", "kind"]
    s = r.samples
    t = s["t"].to_numpy(float) if len(s) else np.empty(0)
    v = s["v"].to_numpy(float) if len(s) else np.empty(0)
    w = s["omega"].to_numpy(float) if len(s) else np.empty(0)
    t_turn, t_end = float(r.t_turn), float(r.t_end)
    tab = r.avalanches
    tb = tab["t_B"].to_numpy(float) if len(tab) else np.empty(0)
    ta = _stop_times(tab) if len(tab) else np.empty(0)
    order = np.argsort(tb)
    tb, ta = tb[order], ta[order]
    cyc = np.diff(tb)
    rows: list[tuple] = []

    def add(a: float, b: float, kind: str) -> None:
        i, j = np.searchsorted(t, [a, b])
        if j <= i:
            return
        mid = 0.5 * (a + b)
        branch = "up" if mid < t_turn else "down"
        # samples lie on a uniform grid: their mean is the time average
        rows.append((branch, a, b, float(w[i:j].mean()), float(v[i:j].mean()), kind))

    if window is None and len(t) > 1 and len(tb) >= 2:
        period = float(np.median(cyc))
        win = 0.5 * period
        for k in range(len(tb)):
            a = tb[k]
            nxt = tb[k + 1] if k + 1 < len(tb) else math.nan
            stop = ta[k] if math.isfinite(ta[k]) else (nxt if math.isfinite(nxt) else t_end)
            stop = min(stop, t_end)
            if stop - a <= 1.5 * period:  # an avalanche: the whole cycle, B to the next B
                if math.isfinite(nxt):
                    add(a, nxt, "cycle")
                continue
            # continuous flow: windows on each side of the turn; the stick after the stop joins the last
            pieces = [(a, min(stop, t_turn)), (max(a, t_turn), stop)] if a < t_turn < stop else [(a, stop)]
            edges: list[float] = []
            for lo, hi in pieces:
                n = max(1, int(round((hi - lo) / win)))
                e = np.linspace(lo, hi, n + 1)
                edges.extend(e if not edges else e[1:])
            for lo, hi in zip(edges[:-1], edges[1:], strict=True):
                add(lo, hi, "flow")
        out = pd.DataFrame(rows, columns=cols)
        out.attrs.update(window=win, binning="cycles", period=period)
        return out
    win = float(window) if window is not None else max((t_turn - r.offset) / 80.0, 1e-12)
    if not (math.isfinite(win) and win > 0):
        raise ParameterError(f"window = {window!r} must be a positive number")
    for a, b in ((r.offset, t_turn), (t_turn, t_end)):
        n = max(1, int(round((b - a) / win)))
        e = np.linspace(a, b, n + 1)
        for lo, hi in zip(e[:-1], e[1:], strict=True):
            add(lo, hi, "window")
    out = pd.DataFrame(rows, columns=cols)
    out.attrs.update(window=win, binning="window")
    return out


def plot_loop(
    ramp_result: RampResult, ax: Axes | None = None, window: float | None = None, mark_note: str = ""
) -> Figure:
    """The hysteresis loop: time-averaged ``v`` against ``omega`` on the way up and on the way down.

    Each point is the time average of ``v`` over one avalanche cycle (B to the next B) in
    intermittent flow, or over a window of half a cycle in continuous flow
    (:func:`loop_bins`; a float ``window`` gives fixed windows instead). The way up is
    red, the way down blue, with arrows along each; ``omega_+`` and ``omega_-`` are
    dotted lines and the interval between them is shaded. ``mark_note`` goes after their
    names in the legend (as in :func:`plot_fig1`).

    Parameters
    ----------
    ramp_result : RampResult
        From :func:`drumflow.analysis.hysteresis.ramp_hysteresis` (with samples).
    ax : matplotlib.axes.Axes, optional
        Drawn into; a new figure if omitted.
    window : float, optional
        Fixed windows instead of one point per cycle (:func:`loop_bins`).
    mark_note : str
        Put after the names of ``omega_+`` and ``omega_-`` in the legend.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from drumflow.analysis.hysteresis import ramp_hysteresis
    >>> r = ramp_hysteresis(rate=1e-8)
    >>> fig = plot_loop(r)
    >>> len(fig.axes)
    1
    >>> plt.close(fig)
    """
    if ax is None:
        fig = Figure(figsize=(7.0, 5.0), layout="constrained")
        ax = fig.add_subplot()
    r = ramp_result
    lp = loop_bins(r, window)
    tr = r.transitions
    styles = (
        ("up", _PLUS, "^", "-", "full", r"way up ($d\omega/dt > 0$)"),
        ("down", _MINUS, "v", "--", "none", r"way down ($d\omega/dt < 0$)"),
    )
    if math.isfinite(tr.omega_plus) and math.isfinite(tr.omega_minus):
        lo, hi = sorted((tr.omega_minus, tr.omega_plus))
        ax.axvspan(lo * 1e4, hi * 1e4, color="0.92", lw=0, zorder=0, label=r"between $\omega_-$ and $\omega_+$")
    for w, col, name in ((tr.omega_plus, _PLUS, r"$\omega_+$"), (tr.omega_minus, _MINUS, r"$\omega_-$")):
        if math.isfinite(w):
            ax.axvline(w * 1e4, color=col, ls=":", lw=1.0, label=f"{name}{mark_note} = {w:.4e}")
    for branch, col, mk, ls, fill, name in styles:
        d = lp[lp["branch"] == branch].sort_values("t_start")
        x = d["omega"].to_numpy(float) * 1e4
        y = d["v_mean"].to_numpy(float)
        ax.plot(x, y, ls=ls, marker=mk, color=col, ms=4.5, lw=1.1, fillstyle=fill, label=f"{name}: {len(x)} points")
        _arrows_along(ax, x, y, col, at=(0.45, 0.85) if branch == "up" else (0.6, 0.12))
        if branch == "up" and tr.became_continuous and len(d):
            # the first window of continuous flow holds the rise of the avalanche that does not stop
            k = int(np.argmax(np.where(d["kind"].to_numpy() == "flow", y, -np.inf)))
            if d["kind"].iloc[k] == "flow" and y[k] > np.median(y) + 0.5 * np.ptp(y) * 0.2:
                ax.annotate(
                    "first avalanche that does not stop:\nits rise to $v_{peak}$ in the window",
                    (x[k], y[k]),
                    xytext=(12, -4),
                    textcoords="offset points",
                    fontsize=7.5,
                    va="top",
                )
    if not tr.became_continuous:
        ax.text(0.98, 0.03, "flow never became continuous", transform=ax.transAxes, ha="right", fontsize=8)
    ax.set_xlabel(r"$\omega$  ($10^{-4}$)")
    win = lp.attrs.get("window", math.nan)
    if lp.attrs.get("binning") == "cycles":
        ax.set_ylabel(
            r"$\langle v \rangle$: time average over one avalanche cycle"
            + "\n"
            + rf"(B to next B; continuous flow: over $\Delta t = {win:.0f}$)"
        )
    else:
        ax.set_ylabel(r"$\langle v \rangle$: time average" + "\n" + rf"over windows of $\Delta t = {win:.0f}$")
    noise = "0" if r.noise == 0 else f"{r.noise:.0e}"
    ax.set_title(f"Hysteresis loop, $|d\\omega/dt|$ = {r.rate:.2g}, $D_0$ = {noise}", fontsize=10)
    place_legend(ax, locs=("upper left", "lower right", "center left", "center right"), fontsize=8)
    return _fig_of(ax)


def _rate_series(summ: pd.DataFrame, noises: list[float]):
    """``(noise, key, colour, marker, ls, label, x, y, lo, hi)`` of every drawable series."""
    cmap = plt.get_cmap("viridis")
    out = []
    for j, d0 in enumerate(noises):
        col = "k" if d0 == 0 else cmap(0.15 + 0.7 * j / max(1, len(noises) - 1))
        d = summ[summ["noise"] == d0]
        lab = "0" if d0 == 0 else f"{d0:.0e}"
        for key, mk, ls in (("omega_plus", "^", "-"), ("omega_minus", "v", "--")):
            y = d[key].to_numpy(float)
            ok = np.isfinite(y)
            if not ok.any():
                continue
            sign = "+" if key == "omega_plus" else "-"
            out.append(
                (
                    d0,
                    key,
                    col,
                    mk,
                    ls,
                    f"$\\omega_{sign}$, $D_0$ = {lab}",
                    d["rate"].to_numpy(float)[ok],
                    y[ok],
                    d[key + "_min"].to_numpy(float)[ok],
                    d[key + "_max"].to_numpy(float)[ok],
                )
            )
    return out


def plot_rate_dependence(result: HysteresisResult, ax: Axes | None = None) -> Figure:
    """``omega_+`` and ``omega_-`` against the ramp rate (log x), one colour per noise.

    Markers are means over start offsets (``D0 = 0``) or seeds (``D0 > 0``); bars
    their min-max; noises at which the flow never became continuous are named in a
    note. Horizontal lines: the paper's values (dotted), the fixed-``omega`` end of the
    intermittent regime ``omega_c`` and the Hopf point ``omega_H`` (grey; they are
    ``1.5e-7`` apart, so an inset zooms on them where there is room), and the fitted
    ``rate -> 0`` limits at ``D0 = 0`` (dashed curves: the fits, drawn over the rates
    they use). Points where ``omega_- > omega_+`` (strong noise) are circled and a
    note says what that means.

    Parameters
    ----------
    result : HysteresisResult
        From :func:`drumflow.analysis.hysteresis.analyse_hysteresis`.
    ax : matplotlib.axes.Axes, optional
        Drawn into; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.

    Examples
    --------
    >>> from drumflow.analysis.hysteresis import analyse_hysteresis
    >>> fig = plot_rate_dependence(analyse_hysteresis(quick=True))  # doctest: +SKIP

    (Skipped: its input, the whole hysteresis study, takes minutes to compute.)
    """
    if ax is None:
        # the legend and the notes go below the axes: the figure fits a text column
        fig = Figure(figsize=(8.5, 9.6), layout="constrained")
        ax = fig.add_subplot()
    summ = result.summary()
    noises = sorted(summ["noise"].unique())
    series = _rate_series(summ, noises)
    wc = 0.5 * (result.omega_c[0] + result.omega_c[1])
    wh = float(result.omega_hopf)
    gap = wc - wh
    lim = result.limits.get(0.0, {})
    fits = []
    for key, ls in (("plus", "-."), ("minus_sqrt", (0, (1, 1, 4, 1)))):
        f = lim.get(key)
        if f is None:
            continue
        name = r"$\omega_+$" if key == "plus" else r"$\omega_-$"
        form = "linear" if f.q == 1 else f"$\\propto$ rate$^{{{f.q:.2g}}}$"
        fits.append((f, ls, f"fit {name}, $D_0$ = 0 ({form}): {name}(0) = {f.omega0:.5e}"))

    def draw(a: Axes, labels: bool) -> list:
        handles = []
        for _, _, col, mk, ls, lab, x, y, lo, hi in series:
            h = a.errorbar(
                x,
                y * 1e4,
                yerr=[(y - lo) * 1e4, (hi - y) * 1e4],
                fmt=mk + ls,
                color=col,
                ms=5,
                lw=1.0,
                capsize=2,
                label=lab if labels else None,
            )
            handles.append(h)
        for f, ls, lab in fits:
            xr = np.geomspace(min(f.rates) / 10, max(f.rates), 100)
            handles += a.plot(xr, f(xr) * 1e4, ls=ls, color="0.35", lw=0.9, label=lab if labels else None)
        handles.append(
            a.axhline(
                wc * 1e4,
                color="0.45",
                lw=0.9,
                label=(f"$\\omega_c$ = {wc:.6e} (end of intermittency, fixed $\\omega$)" if labels else None),
            )
        )
        handles.append(
            a.axhline(
                wh * 1e4,
                color="0.45",
                lw=0.9,
                ls="--",
                label=(f"$\\omega_H$ = {wh:.6e} (Hopf point, Eq. 5)" if labels else None),
            )
        )
        return handles

    handles = draw(ax, True)
    refs = []
    for w, col, name in ((paper.OMEGA_PLUS, _PLUS, r"$\omega_+$"), (paper.OMEGA_MINUS, _MINUS, r"$\omega_-$")):
        refs.append(ax.axhline(w * 1e4, color=col, ls=":", lw=1.2, label=f"paper {name} = {w:.3e}"))
    handles += refs
    ax.set_xscale("log")
    ax.set_xlabel(r"ramp rate $|d\omega/dt|$")
    ax.set_ylabel(r"$\omega$  ($10^{-4}$)")
    ax.set_title(r"$\omega_+$ (up) and $\omega_-$ (down) against the ramp rate and the noise $D_0$", fontsize=10)

    notes = []
    never = [d0 for d0 in noises if not np.isfinite(summ[summ["noise"] == d0]["omega_plus"].to_numpy(float)).any()]
    if never:
        names = ", ".join("0" if d0 == 0 else f"{d0:.0e}" for d0 in never)
        notes.append(f"$D_0$ = {names}: the flow never became continuous\non these ramps (no $\\omega_\\pm$ to draw).")
    # omega_- > omega_+: the loop closes (or inverts) at strong noise
    closes = []
    for d0 in noises:
        d = summ[summ["noise"] == d0]
        m = np.isfinite(d["omega_plus"]) & np.isfinite(d["omega_minus"]) & (d["omega_minus"] > d["omega_plus"])
        if m.any():
            closes.append((d0, d[m]))
    for _, d in closes:
        ax.plot(
            d["rate"].to_numpy(float),
            d["omega_minus"].to_numpy(float) * 1e4,
            "o",
            ms=13,
            mfc="none",
            mec="C3",
            mew=1.2,
            zorder=5,
        )
    if closes:
        handles += ax.plot(
            [], [], "o", ms=9, mfc="none", mec="C3", mew=1.2, label=r"$\omega_- > \omega_+$: see the note"
        )

    # the inset: omega_c and omega_H apart, with what falls between them
    half = max(0.8 * gap, 1e-12)
    box = free_region(
        ax,
        (0.28, 0.30),
        [(0.07, 0.06), (0.38, 0.06), (0.66, 0.06), (0.07, 0.62), (0.38, 0.62)],
        margin=(0.06, 0.06, 0.0, 0.05),
        ignore=refs,
    )
    if box is not None:
        ins = ax.inset_axes(box)
        draw(ins, False)
        ins.set_xscale("log")
        x0, x1 = ax.get_xlim()
        slow = [x for *_, xs, _y, _lo, _hi in series for x in xs if x <= 1.5e-9]
        ins.set_xlim(x0, min(x1, 2.0 * max(slow)) if slow else x1)
        ins.set_ylim((wh - half) * 1e4, (wc + half) * 1e4)
        for w, name in ((wc, r"$\omega_c$"), (wh, r"$\omega_H$")):
            ins.annotate(
                name,
                (0.02, w * 1e4),
                xycoords=("axes fraction", "data"),
                xytext=(0, 2),
                textcoords="offset points",
                fontsize=8,
                va="bottom",
                color="0.25",
            )
        ins.set_title(
            rf"zoom on $\omega_H$ ... $\omega_c$: $\omega_c - \omega_H$ = {gap:.2e}",
            fontsize=8,
            bbox={"fc": "white", "ec": "none", "pad": 1.0},
        )
        ins.tick_params(labelsize=6.5)
        ins.yaxis.get_offset_text().set_fontsize(6.5)
        where = "inset"
    else:
        where = "not resolved on this scale"
    notes.insert(0, f"$\\omega_c - \\omega_H$ = {gap:.2e}: the two grey lines look as one ({where}).")
    if closes:
        lab = ", ".join("0" if d0 == 0 else f"{d0:.0e}" for d0, _ in closes)
        notes.append(loop_closes_note(lab))
    # the data first, then fits and reference lines
    tight = ax.get_tightbbox().transformed(ax.transAxes.inverted())  # below the x label
    leg = ax.legend(
        handles=handles,
        fontsize=8,
        ncols=2,
        loc="upper left",
        bbox_to_anchor=(0.0, tight.y0 - 0.03),
        borderaxespad=0.0,
    )
    notes_below_legend(ax, leg, notes, fontsize=8)
    return _fig_of(ax)
