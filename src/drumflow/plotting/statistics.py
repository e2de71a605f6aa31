"""Figures of the avalanche statistics: the paper's Fig. 3 and Fig. 4(b).

Both take a :class:`drumflow.analysis.statistics.StatsResult` and return the
:class:`matplotlib.figure.Figure` they drew on.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from ..analysis.statistics import StatsResult
from ..avalanches import PHASES
from ..model import ParameterError
from ._figure import new_figure as _new_figure

__all__ = ["plot_fig3", "plot_fig4b"]

_LABELS = {
    "tau_A": r"$\tau_A$ (loading, A$\to$B)",
    "tau_B": r"$\tau_B$ (rise, B$\to$C)",
    "tau_C": r"$\tau_C$ (slow decrease, C$\to$D)",
    "tau_D": r"$\tau_D$ (final decrease, D$\to$A)",
}


def _check_result(result) -> StatsResult:
    if not isinstance(result, StatsResult):
        raise ParameterError(f"result must be a StatsResult (from analyse_statistics), not {type(result).__name__}")
    return result


def _finite(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return x[np.isfinite(x)]


def _sci(x: float) -> str:
    """``3e-04`` as the TeX ``3 \\times 10^{-4}``."""
    if x == 0:
        return "0"
    e = math.floor(math.log10(abs(x)))
    m = x / 10**e
    return rf"10^{{{e}}}" if abs(m - 1) < 1e-9 else rf"{m:.3g} \times 10^{{{e}}}"


def _title(result: StatsResult) -> str:
    d0 = "?" if result.noise is None else _sci(result.noise)
    return rf"$\omega = {_sci(result.omega)}$, $D_0 = {d0}$, $N = {result.n_avalanches}$ avalanches"


def plot_fig3(result: StatsResult, fig: Figure | None = None, deterministic: dict | None = None) -> Figure:
    """Fig. 3: distributions (densities) of ``tau_A``, ``tau_B``, ``tau_C``, ``tau_D``.

    Each panel is a histogram normalised to unit area, with the sample mean (solid
    line) and the noise-free value at the same ``omega`` (dashed) marked.

    Parameters
    ----------
    result : StatsResult
        From :func:`drumflow.analysis.statistics.analyse_statistics` (the paper uses
        ``omega = paper.FIG3_OMEGA``, ``D0 = paper.STATS_NOISE``).
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first); a new one if omitted.
    deterministic : dict, optional
        Noise-free ``tau_*`` to mark; default ``result.deterministic``.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.

    Raises
    ------
    ParameterError
        If ``result`` is not a StatsResult.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from drumflow.analysis.statistics import analyse_statistics
    >>> res = analyse_statistics(omega=3e-4, noise=1e-8, avalanches=200, seed=1, scan=False)
    >>> fig = plot_fig3(res)
    >>> len(fig.axes)
    4
    >>> plt.close(fig)
    """
    result = _check_result(result)
    det = result.deterministic if deterministic is None else deterministic
    fig = _new_figure(fig, (10.0, 7.5))
    axes = fig.subplots(2, 2)
    for ax, name, letter in zip(axes.ravel(), PHASES, "abcd", strict=True):
        x = _finite(result.table[name])
        st = result.phases[name]
        if x.size == 0:
            ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
        else:
            bins = min(60, max(10, int(round(2 * x.size ** (1 / 3)))))
            ax.hist(x, bins=bins, density=True, color="C0", alpha=0.75, label="simulation")
            ax.axvline(st.mean, color="k", lw=1.5, label=rf"mean {st.mean:.4g} $\pm$ {st.sem:.2g}")
        if det is not None and det.get(name) is not None and math.isfinite(det[name]):
            ax.axvline(det[name], color="C3", ls="--", lw=1.5, label=f"$D_0 = 0$: {det[name]:.4g}")
        if name == "tau_A" and result.tau_A_check is not None:
            paper = result.tau_A_check["paper"]
            ax.axvline(paper, color="C2", ls=":", lw=1.8, label=rf"paper $(\theta_m - \theta_r)/\omega$ = {paper:.4g}")
        ax.set_xlabel(_LABELS[name] + " (time units)")
        ax.set_ylabel(r"density $N(\tau)$")
        ax.set_title(f"({letter}) std {st.std:.3g}, median {st.median:.4g}", fontsize=10)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle("Phase durations with noise (paper Fig. 3): " + _title(result))
    return fig


def _log_hist(x: np.ndarray, n_total: int, bins: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Density on logarithmic bins (centres, density), normalised by ``n_total``; empty bins dropped."""
    edges = np.logspace(math.log10(x.min()), math.log10(x.max() * (1 + 1e-12)), bins + 1)
    counts, _ = np.histogram(x, bins=edges)
    dens = counts / (n_total * np.diff(edges))
    centres = np.sqrt(edges[:-1] * edges[1:])
    keep = counts > 0
    return centres[keep], dens[keep]


def _far_tail(result: StatsResult):
    """The scan fit nearest the 95th percentile of ``tau_D`` (the far tail), if it has an exponential fit."""
    fits = [f for f in result.tail_scan if math.isfinite(f.exponential_lambda) and f.exponential_lambda > 0]
    if not fits:
        return None
    q95 = float(np.quantile(_finite(result.table["tau_D"]), 0.95))
    return min(fits, key=lambda f: abs(math.log(f.xmin / q95)))


def plot_fig4b(result: StatsResult, fig: Figure | None = None, bins: int = 60) -> Figure:
    """Fig. 4(b): the distribution of ``tau_D`` in linear, semi-log and log-log scales, and the ``x_min`` scan.

    (a) Histogram (density) up to the 98th percentile (the few larger values are
    counted in the caption). (b) The same on a logarithmic density axis over the whole
    range, with the exponential ``N ~ exp(-lambda tau_D)`` fitted to the far tail (above
    the threshold of ``result.tail_scan`` nearest the 95th percentile). (c) Log-log on
    logarithmic bins with the fitted power law ``N ~ tau_D^-alpha`` from ``x_min`` and,
    for reference, the paper's slope ``-p`` and ``-(1 + 1/p)`` (the exponent the paper's
    argument gives), drawn through the fitted law at ``x_min``. (d) The fitted ``alpha``
    against ``x_min`` (:func:`drumflow.analysis.statistics.tail_scan`), marked by the
    KS test and the lognormal comparison at each threshold, with the scan's verdict.

    Parameters
    ----------
    result : StatsResult
        From :func:`drumflow.analysis.statistics.analyse_statistics` (the paper uses
        ``omega = paper.FIG4B_OMEGA``, ``D0 = paper.STATS_NOISE``).
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first); a new one if omitted.
    bins : int
        Bins of the semi-log histogram.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.

    Raises
    ------
    ParameterError
        If ``result`` is not a StatsResult.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from drumflow.analysis.statistics import analyse_statistics
    >>> res = analyse_statistics(omega=3e-4, noise=1e-8, avalanches=200, seed=1, scan=False)
    >>> fig = plot_fig4b(res)
    >>> len(fig.axes)
    4
    >>> plt.close(fig)
    """
    from matplotlib.ticker import FuncFormatter, LogLocator

    from ..analysis.statistics import scan_verdict

    result = _check_result(result)
    # two panels a row: at the width of a text column the labels stay readable
    fig = _new_figure(fig, (10.0, 8.0))
    (ax_lin, ax_semi), (ax_log, ax_scan) = fig.subplots(2, 2)
    x = _finite(result.table["tau_D"])
    x = x[x > 0]
    n = x.size
    tail = result.tail
    det = result.deterministic
    if n == 0:
        for ax in (ax_lin, ax_semi, ax_log, ax_scan):
            ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
        fig.suptitle(r"Distribution of $\tau_D$ (paper Fig. 4(b)): " + _title(result))
        return fig

    # (a) linear: the bulk, up to the 99.5th percentile, on Freedman-Diaconis bins
    x_hi = float(np.quantile(x, 0.98)) if n > 20 else float(x.max())
    bulk = x[x <= x_hi]
    edges_lin = np.histogram_bin_edges(bulk, bins="fd") if bulk.size > 1 and np.ptp(bulk) > 0 else bins
    if not np.isscalar(edges_lin) and len(edges_lin) > 121:
        edges_lin = 120
    counts, e = np.histogram(bulk, bins=edges_lin)
    ax_lin.bar(
        e[:-1], counts / (n * np.diff(e)), width=np.diff(e), align="edge", color="C0", alpha=0.75, label="simulation"
    )
    ax_lin.set_xlim(float(x.min()) - 0.02 * (x_hi - float(x.min())), x_hi)
    ax_lin.set_title(f"(a) linear, up to the 98th percentile ({n - bulk.size} of {n} beyond)", fontsize=10)
    ax_semi.hist(x, bins=bins, density=True, color="C0", alpha=0.75, label="simulation")
    ax_semi.set_yscale("log")
    ax_semi.set_title("(b) semi-log (an exponential is straight)", fontsize=10)
    dens_min = 1.0 / (n * np.ptp(x) / bins) if np.ptp(x) > 0 else 1.0
    ax_semi.set_ylim(dens_min / 3, None)
    for ax in (ax_lin, ax_semi):
        if det is not None:
            ax.axvline(det["tau_D"], color="C3", ls="--", lw=1.2, label=rf"$D_0 = 0$: $\tau_D$ = {det['tau_D']:.4g}")
        ax.set_xlabel(r"$\tau_D$ (time units)")
        ax.set_ylabel(r"density $N(\tau_D)$")

    c, d = _log_hist(x, n)
    ax_log.loglog(c, d, "o", ms=4, color="C0", label="simulation (log bins)")
    ax_log.set_xlabel(r"$\tau_D$ (time units)")
    ax_log.set_ylabel(r"density $N(\tau_D)$")
    ax_log.set_title("(c) log-log (a power law is straight)", fontsize=10)
    if tail is not None:
        xs = np.geomspace(tail.xmin, x.max(), 100)
        pl = tail.pdf(xs, n_total=n)
        ax_log.loglog(
            xs, pl, "k-", lw=1.8, label=rf"power law $\alpha = {tail.alpha:.2f} \pm {tail.sigma:.2f}$ from $x_{{min}}$"
        )
        y0 = pl[0]
        for expo, style, lab in (
            (tail.paper_p, "C2:", rf"paper: slope $-p = -{tail.paper_p:.2g}$"),
            (tail.one_plus_one_over_p, "C1--", rf"slope $-(1 + 1/p) = -{tail.one_plus_one_over_p:.3g}$"),
        ):
            ax_log.loglog(xs, y0 * (xs / tail.xmin) ** (-expo), style, lw=1.5, label=lab)
        ax_log.axvline(tail.xmin, color="0.5", lw=0.8, ls=":")
        # room above the data for the paper's (shallow) slope, which starts at the top left
        ax_log.set_ylim(d.min() / 3, d.max() * 3)
    # the range spans about one decade: label 1, 2, 5 x 10^k, as plain numbers
    ax_log.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax_log.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax_log.xaxis.set_minor_formatter(NullFormatter())
    far = _far_tail(result)
    if far is not None:
        lam = far.exponential_lambda
        xe = np.linspace(far.xmin, x.max(), 200)
        ax_semi.plot(
            xe,
            far.n_tail / n * lam * np.exp(-lam * (xe - far.xmin)),
            "k-",
            lw=1.5,
            label=rf"exponential fit above {far.xmin:.3g}: $1/\lambda = {1 / lam:.3g}$",
        )
        ax_semi.axvline(far.xmin, color="0.5", lw=0.8, ls=":")

    # (d) the x_min scan
    fits = [f for f in result.tail_scan if math.isfinite(f.alpha)]
    ax_scan.set_title(r"(d) fitted $\alpha$ against $x_{min}$", fontsize=10)
    if fits:
        xm = np.array([f.xmin for f in fits])
        al = np.array([f.alpha for f in fits])
        er = np.array([f.sigma for f in fits])
        ax_scan.errorbar(xm, al, yerr=er, fmt="-", color="0.5", lw=0.8, capsize=2, zorder=1)
        for f in fits:
            ln_fav = math.isfinite(f.nested_p) and f.nested_p < 0.1 and not f.lognormal_at_boundary
            mk = "s" if f.lognormal_at_boundary else ("v" if ln_fav else "o")
            col = "C3" if f.ks_rejects else "C2"
            ax_scan.plot(f.xmin, f.alpha, mk, color=col, ms=7, zorder=2)
        if tail is not None:
            ax_scan.axhline(tail.one_plus_one_over_p, color="C1", ls="--", lw=1.2, label=r"$1 + 1/p$")
        for mk, lab in (
            ("o", "lognormal not better"),
            ("v", "lognormal favoured"),
            ("s", "lognormal = power-law limit"),
        ):
            ax_scan.plot([], [], mk, color="0.3", label=lab)
        ax_scan.plot([], [], "o", color="C3", label="KS rejects (red) / accepts (green)")
        ax_scan.set_xscale("log")
        ax_scan.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax_scan.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax_scan.xaxis.set_minor_formatter(NullFormatter())
        words = scan_verdict(fits)["verdict"].split(":")[0]
        ax_scan.text(
            0.03,
            0.03,
            f"paper's p = {fits[0].paper_p:.2g} is off the scale\nscan: {words}",
            transform=ax_scan.transAxes,
            fontsize=8,
            va="bottom",
            ha="left",
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.9},
        )
        ax_scan.legend(fontsize=8, loc="upper right")
    else:
        ax_scan.text(0.5, 0.5, "no scan", ha="center", va="center", transform=ax_scan.transAxes)
    ax_scan.set_xlabel(r"$x_{min}$ (time units)")
    ax_scan.set_ylabel(r"$\alpha$")
    ax_lin.legend(fontsize=8, loc="upper right")
    ax_semi.legend(fontsize=8, loc="upper right")
    # the paper's slope runs along the top from x_min: keep the legend at the bottom left
    ax_log.legend(fontsize=8, loc="lower left")
    fig.suptitle(r"Distribution of $\tau_D$ (paper Fig. 4(b)): " + _title(result))
    return fig
