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
    """Fig. 4(b): the distribution of ``tau_D`` in linear, semi-log and log-log scales.

    Left: histogram (density). Middle: the same on a logarithmic density axis, with
    the exponential ``N ~ exp(-lambda tau_D)`` fitted (by ``powerlaw``) to the far
    tail, above the threshold of ``result.tail_scan`` nearest the 95th percentile.
    Right: log-log on logarithmic bins, with the fitted power law
    ``N ~ tau_D^-alpha`` from ``xmin`` and, for reference, the paper's slope ``-p``
    and ``-(1 + 1/p)`` (the exponent the paper's argument gives), drawn through the
    fitted law at ``xmin``.

    Parameters
    ----------
    result : StatsResult
        From :func:`drumflow.analysis.statistics.analyse_statistics` (the paper uses
        ``omega = paper.FIG4B_OMEGA``, ``D0 = paper.STATS_NOISE``).
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first); a new one if omitted.
    bins : int
        Bins of the linear histograms.

    Returns
    -------
    matplotlib.figure.Figure
    """
    result = _check_result(result)
    fig = _new_figure(fig, (15.0, 4.8))
    ax_lin, ax_semi, ax_log = fig.subplots(1, 3)
    x = _finite(result.table["tau_D"])
    x = x[x > 0]
    n = x.size
    tail = result.tail
    det = result.deterministic
    if n == 0:
        for ax in (ax_lin, ax_semi, ax_log):
            ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
        fig.suptitle(r"Distribution of $\tau_D$ (paper Fig. 4(b)): " + _title(result))
        return fig

    # the linear panel resolves the peak (Freedman-Diaconis bins); the semi-log one uses
    # fewer, wider bins so that the sparse far tail is not all empty bins
    edges_lin = np.histogram_bin_edges(x, bins="fd") if n > 1 and np.ptp(x) > 0 else bins
    if not np.isscalar(edges_lin) and len(edges_lin) > 301:
        edges_lin = 300
    for ax, b in ((ax_lin, edges_lin), (ax_semi, bins)):
        ax.hist(x, bins=b, density=True, color="C0", alpha=0.75, label="simulation")
        if det is not None:
            ax.axvline(det["tau_D"], color="C3", ls="--", lw=1.2, label=rf"$D_0 = 0$: $\tau_D$ = {det['tau_D']:.4g}")
        ax.set_xlabel(r"$\tau_D$ (time units)")
        ax.set_ylabel(r"density $N(\tau_D)$")
    ax_lin.set_title("linear", fontsize=10)
    ax_semi.set_yscale("log")
    ax_semi.set_title("semi-log (an exponential is straight)", fontsize=10)
    dens_min = 1.0 / (n * np.ptp(x) / bins) if np.ptp(x) > 0 else 1.0
    ax_semi.set_ylim(dens_min / 3, None)

    c, d = _log_hist(x, n)
    ax_log.loglog(c, d, "o", ms=4, color="C0", label="simulation (log bins)")
    ax_log.set_xlabel(r"$\tau_D$ (time units)")
    ax_log.set_ylabel(r"density $N(\tau_D)$")
    ax_log.set_title("log-log (a power law is straight)", fontsize=10)

    if tail is not None:
        xs = np.geomspace(tail.xmin, x.max(), 100)
        pl = tail.pdf(xs, n_total=n)
        ax_log.loglog(
            xs,
            pl,
            "k-",
            lw=1.8,
            label=rf"power-law fit $\alpha = {tail.alpha:.2f} \pm {tail.sigma:.2f}$ from $x_{{min}}$",
        )
        y0 = pl[0]
        for expo, style, lab in (
            (tail.paper_p, "C2:", rf"paper: slope $-p = -{tail.paper_p:.2g}$"),
            (tail.one_plus_one_over_p, "C1--", rf"slope $-(1 + 1/p) = -{tail.one_plus_one_over_p:.3g}$"),
        ):
            ax_log.loglog(xs, y0 * (xs / tail.xmin) ** (-expo), style, lw=1.5, label=lab)
        ax_log.axvline(tail.xmin, color="0.5", lw=0.8, ls=":")
        # the paper's slope is far shallower than the data: keep the data in view
        ax_log.set_ylim(d.min() / 3, d.max() * 3)
        ks = "rejects" if tail.ks_rejects else "does not reject"
        text = (
            f"$x_{{min}}$ = {tail.xmin:.3g} ({tail.n_tail} of {n})\n"
            f"KS D = {tail.D:.3f} vs {tail.D_crit:.3f} (5%): {ks}\n"
            f"R(lognormal) = {tail.R_lognormal:+.2f}, p = {tail.p_lognormal:.2g}\n"
            f"R(exponential) = {tail.R_exponential:+.2f}, p = {tail.p_exponential:.2g}\n"
            f"{tail.verdict.split(':')[0]}"
        )
        ax_log.text(
            0.03,
            0.03,
            text,
            transform=ax_log.transAxes,
            fontsize=7.5,
            va="bottom",
            ha="left",
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.9},
        )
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
    # after all loglog calls (each resets the scale's formatters): label decades only
    ax_log.xaxis.set_minor_formatter(NullFormatter())
    for ax in (ax_lin, ax_semi, ax_log):
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(r"Distribution of $\tau_D$ (paper Fig. 4(b)): " + _title(result))
    return fig
