"""The paper's Fig. 4(a): critical slowing down of ``tau_D`` towards the end of the intermittent regime.

:func:`plot_slowdown` takes a :class:`drumflow.analysis.slowdown.SlowdownResult`
and returns the :class:`matplotlib.figure.Figure` it drew on.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from .. import paper
from ..analysis.slowdown import SlowdownResult
from ..model import ParameterError
from ._figure import new_figure as _new_figure
from ._figure import place_legend

__all__ = ["plot_slowdown", "lowest_aic", "LAW_NAMES"]

_STYLE = {
    "power_law_paper": {"color": "C3", "ls": "--", "label": r"power law, $\omega_+$ fixed (paper)"},
    # the near-end fit (panels b, c); panel (a)'s fit on the paper's window is the "window power law"
    "power_law_fitted": {"color": "C1", "ls": "-.", "label": "near-end power law (end fitted)"},
    "logarithmic": {"color": "C0", "ls": "-", "label": r"logarithm: $-a\ln(\omega_c-\omega)+b$"},
    # the exit time from the canard: not a logarithm (its coefficient 1/lambda_n drifts with delta)
    "canard": {"color": "C4", "ls": (0, (1, 1)), "label": r"canard: $s_x + T_0$, $\Lambda(s_x) = \ln(1/\delta) + C$"},
}

#: The laws' names in the figure and in ``report.md``.
LAW_NAMES = {
    "canard": "canard",
    "logarithmic": "logarithmic",
    "power_law_fitted": "near-end power law",
    "power_law_paper": "paper's power law",
}


def lowest_aic(result: SlowdownResult) -> str | None:
    """The law with the lowest AIC on the near-end points, the canard law included.

    ``result.best_law`` ranks the closed forms only (the two power laws and the
    logarithm); the canard law is fitted on the same points with as many constants,
    so it is ranked with them here.

    Parameters
    ----------
    result : SlowdownResult
        From :func:`drumflow.analysis.slowdown.analyse_slowdown`.

    Returns
    -------
    str or None
        A key of :data:`LAW_NAMES` (``None`` if nothing was fitted).
    """
    aic = {law: f.aic for law, f in result.near_fits.items() if math.isfinite(f.aic)}
    if result.canard_fit is not None and math.isfinite(result.canard_fit.aic):
        aic["canard"] = result.canard_fit.aic
    return min(aic, key=aic.get) if aic else None


def _sci(x: float, digits: int = 4) -> str:
    """``4.76e-4`` as the TeX ``4.76 \\times 10^{-4}``."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    e = math.floor(math.log10(abs(x)))
    return rf"{x / 10**e:.{digits}g} \times 10^{{{e}}}"


def plot_slowdown(result: SlowdownResult, fig: Figure | None = None) -> Figure:
    """Fig. 4(a) and the law close to the end, in four panels.

    (a) ``tau_D`` against ``omega`` on the paper's window with the paper-style
    power law ``A (omega_+ - omega)^-p`` (the paper's ``omega_+``, least squares in
    log-log) and the true end ``omega_c``; (b) ``tau_D`` against the distance
    ``delta = omega_c - omega`` on a log axis: the logarithmic law is a straight
    line there, drawn with the two power laws and the canard law, all fitted to
    the near-end points (shaded range); (c) the residuals ``ln tau - ln law`` of
    those fits; (d) the local log-coefficient ``-d tau_D / d ln delta`` measured and
    ``1 / lambda_n`` of the canard at the exit point, with the fitted constant ``a``.

    Parameters
    ----------
    result : SlowdownResult
        From :func:`drumflow.analysis.slowdown.analyse_slowdown`.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first); a new one if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.

    Raises
    ------
    ParameterError
        If ``result`` is not a SlowdownResult.

    Examples
    --------
    >>> from drumflow.analysis.slowdown import analyse_slowdown
    >>> fig = plot_slowdown(analyse_slowdown(quick=True))  # doctest: +SKIP
    >>> len(fig.axes)  # doctest: +SKIP
    4

    (Skipped: its input, :func:`~drumflow.analysis.slowdown.analyse_slowdown`, takes
    about a minute.)
    """
    if not isinstance(result, SlowdownResult):
        raise ParameterError(f"result must be a SlowdownResult (from analyse_slowdown), not {type(result).__name__}")
    fig = _new_figure(fig, (11.0, 10.0))
    (ax_a, ax_b), (ax_c, ax_d) = fig.subplots(2, 2)
    wc = result.omega_c
    sel = result.selected & np.isfinite(result.tau_D_near)

    # (a) the paper's window
    pp = result.window_fits["power_law_paper"]
    pf = result.window_fits["power_law_fitted"]
    ok = np.isfinite(result.tau_D)
    u = 1e-4  # omega in units of 1e-4 keeps the tick labels short
    ax_a.plot(result.omega[ok] / u, result.tau_D[ok], "o", color="k", ms=5, label=r"$\tau_D$ ($D_0 = 0$)")
    w = np.linspace(result.omega[0], min(result.omega_plus_paper, wc) - 1e-3 * (wc - result.omega[0]), 400)
    ax_a.plot(
        w / u,
        pp.predict(w),
        color="C3",
        ls="--",
        label=rf"$A(\omega_+-\omega)^{{-p}}$, $\omega_+ = {_sci(pp.omega_end, 3)}$: "
        rf"$p = {pp.param('p'):.3f} \pm {pp.err('p'):.3f}$ (paper {paper.P})",
    )
    ax_a.plot(
        w / u,
        pf.predict(w),
        color="C1",
        ls="-.",
        label=rf"window power law, end fitted: ${_sci(pf.param('omega_plus'))}$, $p = {pf.param('p'):.3f}$",
    )
    ax_a.axvline(wc / u, color="C0", lw=1.2, label=rf"$\omega_c = {_sci(wc, 8)}$ (exact end)")
    ax_a.axvline(result.omega_plus_paper / u, color="C3", lw=0.8, ls=":", label=r"paper's $\omega_+$")
    ax_a.set_xlabel(r"drum angular velocity $\omega$ ($10^{-4}$, dimensionless)")
    ax_a.set_ylabel(r"$\tau_D$ (D$\to$A, time units)")
    ax_a.set_title("(a) paper's window: 20 $\\omega$ in $[3, 4.73] \\times 10^{-4}$", fontsize=10)
    ax_a.legend(fontsize=8, loc="upper left")

    # (b) against the distance to the end
    d = result.distance / wc
    okn = np.isfinite(result.tau_D_near)
    # open markers under the curves: every law stays visible across the points
    ax_b.plot(
        d[okn],
        result.tau_D_near[okn],
        "o",
        mfc="none",
        mec="k",
        mew=0.8,
        ms=4.5,
        zorder=2,
        label=r"$\tau_D$ near the end",
    )
    ax_b.plot(
        (wc - result.omega[ok]) / wc, result.tau_D[ok], "s", mfc="none", color="0.5", ms=4, label="paper's window"
    )
    # every law is drawn on the range it was fitted to: outside it is extrapolation
    dd = np.logspace(math.log10(d[sel].min()), math.log10(d[sel].max()), 300)
    ww = wc - dd * wc
    for law, f in result.near_fits.items():
        st = _STYLE[law]
        lab = st["label"] + f", AIC {f.aic:.0f}"
        if law == "logarithmic":
            lab += rf" ($a = {f.param('a'):.2f} \pm {f.err('a'):.2f}$)"
        ax_b.plot(dd, f.predict(ww), color=st["color"], ls=st["ls"], lw=1.4, label=lab, zorder=3)
    if result.canard_fit is not None and result.canard is not None:
        cf = result.canard_fit
        tc = result.canard.exit_time(np.log(1.0 / dd) + cf.param("C")) + cf.param("T0")
        st = _STYLE["canard"]
        ax_b.plot(dd, tc, color=st["color"], ls=st["ls"], lw=2.2, label=st["label"] + f", AIC {cf.aic:.0f}", zorder=4)
    best = lowest_aic(result)
    ax_b.axvspan(
        d[sel].min(),
        d[sel].max(),
        color="C0",
        alpha=0.07,
        label=f"fitted range (lowest AIC: {LAW_NAMES.get(best, 'n/a')})",
    )
    ax_b.set_xscale("log")
    ax_b.set_ylim(0.0, 1.15 * np.nanmax(result.tau_D_near))
    ax_b.set_xlabel(r"distance to the end $\delta/\omega_c = (\omega_c - \omega)/\omega_c$")
    ax_b.set_ylabel(r"$\tau_D$ (time units)")
    ax_b.set_title("(b) close to the end: a logarithm is a straight line here", fontsize=10)
    place_legend(ax_b, locs=("lower left", "upper right", "lower center"), outside="below", fontsize=8)

    # (c) residuals on the fitted range
    for law, f in result.near_fits.items():
        st = _STYLE[law]
        if law == "power_law_paper":
            continue  # off the scale by orders of magnitude; its AIC is in panel (b)
        ax_c.plot(d[sel], f.residuals, color=st["color"], ls=st["ls"], marker=".", ms=3, label=st["label"])
    if result.canard_fit is not None:
        st = _STYLE["canard"]
        ax_c.plot(
            d[sel], result.canard_fit.residuals, color=st["color"], ls=st["ls"], marker=".", ms=3, label=st["label"]
        )
    ax_c.axhline(0.0, color="0.6", lw=0.8)
    ax_c.set_xscale("log")
    ax_c.set_xlabel(r"$\delta/\omega_c$")
    ax_c.set_ylabel(r"residual $\ln\tau_D - \ln(\mathrm{law})$")
    ax_c.set_title(
        f"(c) residuals on the fitted range (power law with the paper's $\\omega_+$: rms "
        f"{math.sqrt(result.near_fits['power_law_paper'].rss / result.near_fits['power_law_paper'].n):.2f}, not shown)",
        fontsize=9,
    )
    ax_c.legend(fontsize=8)

    # (d) the local coefficient of the logarithm
    a_loc = result.local_log_coefficient
    a_can = result.canard_log_coefficient
    m = np.isfinite(a_loc)
    ax_d.plot(d[m], a_loc[m], "o", color="k", ms=3.5, label=r"measured $-d\tau_D/d\ln\delta$")
    m2 = np.isfinite(a_can)
    st = _STYLE["canard"]
    ax_d.plot(
        d[m2],
        a_can[m2],
        color=st["color"],
        ls=st["ls"],
        lw=2.0,
        label=r"canard $1/\lambda_n$ at the exit (no fit of slope)",
    )
    lg = result.near_fits["logarithmic"]
    ax_d.axhline(lg.param("a"), color="C0", lw=1.2, label=rf"fitted constant $a = {lg.param('a'):.2f}$")
    re = result.steady[2]
    if math.isfinite(re) and re != 0.0:
        ax_d.text(
            0.02,
            0.95,
            rf"steady state at $\omega_c$: $\mathrm{{Re}}\,\lambda = {_sci(re, 3)}$ (stable focus), "
            rf"$1/|\mathrm{{Re}}\,\lambda| = {1 / abs(re):.0f}$",
            transform=ax_d.transAxes,
            fontsize=7.5,
            va="top",
        )
    ax_d.set_xscale("log")
    # far from the end the exit is near the fold where lambda_n -> 0: the linear
    # (canard) picture no longer holds there and 1/lambda_n runs off the scale
    ax_d.set_ylim(0.0, 1.4 * np.nanmax(a_loc[m]))
    ax_d.set_xlabel(r"$\delta/\omega_c$")
    ax_d.set_ylabel(r"local coefficient $a(\delta)$ (time units)")
    ax_d.set_title("(d) the coefficient of the logarithm drifts as the repulsion rate grows", fontsize=10)
    ax_d.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, 0.9))

    fig.suptitle(
        rf"Critical slowing down (paper Fig. 4(a)), $D_0 = 0$"
        "\n"
        rf"end of the intermittent regime "
        rf"$\omega_c = {_sci(0.5 * (result.critical.lo + result.critical.hi), 12)}$ "
        rf"(bisection bracket of width ${_sci(result.critical.hi - result.critical.lo, 2)}$)",
        fontsize=11,
    )
    return fig
