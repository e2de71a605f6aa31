"""Figures of the continuous-flow branch: flow curve, bifurcation diagram, and the paper's Fig. 2(a).

``plot_flow_curve`` and ``plot_bifurcation`` take a
:class:`drumflow.analysis.steady.SteadyResult`; ``plot_friction_loop`` runs one
deterministic avalanche itself. Each returns the :class:`matplotlib.figure.Figure`
it drew on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .. import paper
from ..analysis.steady import SteadyResult
from ..model import DrumModel, ParameterError, check_finite
from ..simulation import simulate
from ._figure import free_region, place_legend, sci_tex

__all__ = ["plot_flow_curve", "plot_bifurcation", "plot_friction_loop"]


def _check_result(result) -> SteadyResult:
    if not isinstance(result, SteadyResult):
        raise ParameterError(f"result must be a SteadyResult (from analyse_steady), not {type(result).__name__}")
    return result


def _axes(ax: Axes | None, size: tuple[float, float]) -> tuple[Figure, Axes]:
    if ax is None:
        # a bare Figure (no pyplot): nothing global, safe in any backend
        fig = Figure(figsize=size, layout="constrained")
        return fig, fig.add_subplot()
    if not isinstance(ax, Axes):
        raise ParameterError(f"ax must be a matplotlib Axes, not {type(ax).__name__}")
    return ax.get_figure(), ax


def _segments(x: np.ndarray, y: np.ndarray, mask: np.ndarray):
    """Split ``(x, y)`` into runs where ``mask`` is constant: ``[(x_run, y_run, value), ...]``.

    Neighbouring runs share their boundary point so that the line has no gap.
    """
    out = []
    if x.size == 0:
        return out
    start = 0
    for i in range(1, x.size + 1):
        if i == x.size or mask[i] != mask[start]:
            stop = min(i + 1, x.size)
            out.append((x[start:stop], y[start:stop], bool(mask[start])))
            start = i
    return out


# ------------------------------------------------------------------------ flow curve
def plot_flow_curve(result: SteadyResult, ax: Axes | None = None) -> Figure:
    """Flow curve ``v*(theta*)`` on the rising branch near ``theta_r`` with the fitted power law.

    Main panel: ``v*`` against ``theta* - theta_r`` (linear axes), the computed
    steady states and the fit ``v_r + A (theta - theta_r)^x``; inset (placed clear of the
    data): log-log of ``v - v_r`` against ``theta - theta_r`` with the fit and Eq. 7's
    leading order ``A_0 delta^(1/2)``, whose symbols a caption under the axes defines.

    Parameters
    ----------
    result : SteadyResult
        From :func:`drumflow.analysis.steady.analyse_steady` (its ``flow``).
    ax : matplotlib.axes.Axes, optional
        Drawn into; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of the axes.

    Raises
    ------
    ParameterError
        If ``result`` is not a SteadyResult.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from drumflow import DrumModel
    >>> from drumflow.analysis import steady as st
    >>> m = DrumModel()
    >>> res = st.SteadyResult(m, st.steady_branch(m, [3e-4, 6e-4]), st.hopf_point(m), st.flow_exponent(m),
    ...                       st.bifurcation_diagram(m, [3e-4, 6e-4], unstable=False), quick=True)

    >>> fig = plot_flow_curve(res)
    >>> fig.axes[0].get_xlabel() != ""
    True
    >>> plt.close(fig)
    """
    result = _check_result(result)
    fig, ax = _axes(ax, (6.6, 5.2))
    f = result.flow
    d = f.delta
    dd = np.geomspace(d[0], d[-1], 200)
    fit = f.prefactor * dd**f.exponent
    # decimals down to the first significant digit of the standard error
    nd = max(2, 1 - math.floor(math.log10(f.stderr))) if f.stderr > 0 else 4
    ax.plot(d * 1e3, f.v, "o", ms=4, color="C0", label=r"steady states, $\sin\theta = F(\theta, v)$, $v > v_r(\theta)$")
    ax.plot(
        dd * 1e3,
        f.v_r + fit,
        "-",
        color="C1",
        label=rf"fit $v_r + A(\theta-\theta_r)^x$, $x = {f.exponent:.{nd}f} \pm {f.stderr:.{nd}f}$",
    )
    ax.axhline(f.v_r, color="0.4", ls=":", lw=1, label=rf"$v_r = v_r(\theta_r) = {f.v_r:.4f}$")
    ax.set_xlabel(r"$\theta^* - \theta_r$  ($10^{-3}$ rad)")
    ax.set_ylabel(r"$v^*$  (units of $\sqrt{dg}$)")
    ax.set_title(rf"Flow curve near the angle of repose $\theta_r = {f.theta_r:.4f}$ (Eq. 7)")
    ax.set_xlim(-0.02 * d[-1] * 1e3, 1.02 * d[-1] * 1e3)

    # the inset where it hides no data (below the rising curve), the legend where it hides
    # neither data nor the inset
    size = (0.40, 0.40)
    box = free_region(
        ax, size, [(0.55, 0.15), (0.55, 0.10), (0.50, 0.10), (0.15, 0.52)], margin=(0.09, 0.10, 0.01, 0.01)
    ) or (0.55, 0.10, *size)
    ins = ax.inset_axes(box)
    ins.loglog(d, f.v - f.v_r, "o", ms=2.5, color="C0")
    ins.loglog(dd, fit, "-", color="C1", lw=1)
    ins.loglog(dd, f.prefactor_theory * dd**0.5, "--", color="C2", lw=1, label=r"Eq. 7: $A_0\,\delta^{1/2}$")
    ins.set_xlabel(r"$\delta = \theta - \theta_r$", fontsize=8, labelpad=1)
    ins.set_ylabel(r"$v - v_r$", fontsize=8, labelpad=1)
    ins.tick_params(labelsize=7)
    ins.legend(fontsize=7, loc="upper left")
    ins.set_title("log-log", fontsize=8, pad=2)
    place_legend(ax, locs=("upper left", "center left", "upper center"), avoid=[ins], fontsize=8)
    # the symbols of Eq. 7, defined (the figure stands alone)
    ax.annotate(
        rf"Eq. 7, leading order: $v - v_r = A_0\,\delta^{{1/2}}$, $A_0 = \sqrt{{2 G_\theta / F_{{vv}}}}$ "
        rf"$= {f.prefactor_theory:.4f}$, with $G = \sin\theta - F(\theta, v)$," + "\n"
        r"$G_\theta = \partial G/\partial\theta$ and $F_{vv} = \partial^2 F/\partial v^2$ at the fold "
        r"$(\theta_r, v_r)$ where $\partial F/\partial v = 0$.",
        (0.0, 0.0),
        xycoords="axes fraction",
        xytext=(0, -34),
        textcoords="offset points",
        va="top",
        fontsize=8,
    )
    return fig


# ----------------------------------------------------------------- bifurcation diagram
def plot_bifurcation(result: SteadyResult, axes: Sequence[Axes] | None = None) -> Figure:
    """Bifurcation diagram against the fixed drive ``omega``.

    Four panels: ``v`` (top) and ``theta`` (bottom), the full range (left) and a
    zoom on the Hopf point and the coexistence window (right, against
    ``omega - omega_hopf``). Steady branch: solid where stable, dashed where
    unstable; avalanche cycle: its max (and min) over one cycle; the unstable
    (canard) cycle in the window; the Hopf point; the window where the stable flow
    and the stopping cycle coexist (shaded); the paper's bounds ``omega_r`` and
    ``omega_m``.

    Parameters
    ----------
    result : SteadyResult
        From :func:`drumflow.analysis.steady.analyse_steady`.
    axes : sequence of 4 Axes, optional
        In the order v-full, v-zoom, theta-full, theta-zoom.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of the axes.

    Raises
    ------
    ParameterError
        If ``result`` is not a SteadyResult or ``axes`` not 4 Axes.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from drumflow import DrumModel
    >>> from drumflow.analysis import steady as st
    >>> m = DrumModel()
    >>> res = st.SteadyResult(m, st.steady_branch(m, [3e-4, 6e-4]), st.hopf_point(m), st.flow_exponent(m),
    ...                       st.bifurcation_diagram(m, [3e-4, 6e-4], unstable=False), quick=True)

    >>> fig = plot_bifurcation(res)
    >>> len(fig.axes)
    4
    >>> plt.close(fig)
    """
    result = _check_result(result)
    own = axes is None
    if axes is None:
        fig = Figure(figsize=(10.5, 9.0), layout="constrained")
        axs = fig.subplots(2, 2, gridspec_kw={"width_ratios": [1.25, 1.0]})
        axes = [axs[0, 0], axs[0, 1], axs[1, 0], axs[1, 1]]
    else:
        axes = list(axes)
        if len(axes) != 4 or not all(isinstance(a, Axes) for a in axes):
            raise ParameterError(
                "axes must be a sequence of 4 matplotlib Axes (v-full, v-zoom, theta-full, theta-zoom)"
            )
        fig = axes[0].get_figure()
    m, h, b, dg = result.model, result.hopf, result.branch, result.diagram
    oh, oc = h.omega_hopf, dg.omega_cycle_end
    width = max(oc - oh, 1e-9)
    zlo, zhi = oh - 1.5 * width, max(oh + 3.0 * width, m.omega_r + 0.5 * width)
    scale_full, scale_zoom = 1e4, 1e7

    # the zoom's y-range: the branch and the unstable cycle, not the whole avalanche
    in_zoom = (b.omega >= zlo) & (b.omega <= zhi)
    zoom_ylim = []
    for lo_arr, hi_arr, y_b in [
        (dg.ucycle_v_min, dg.ucycle_v_max, b.v),
        (dg.ucycle_theta_min, dg.ucycle_theta_max, b.theta),
    ]:
        vals = np.concatenate([y_b[in_zoom], lo_arr[np.isfinite(lo_arr)], hi_arr[np.isfinite(hi_arr)]])
        if vals.size:
            lo, hi = float(vals.min()), float(vals.max())
            pad = 0.12 * (hi - lo) + 1e-9
            zoom_ylim.append((lo - pad, hi + 2.0 * pad))
        else:
            zoom_ylim.append(None)

    def x_full(w):
        return np.asarray(w) * scale_full

    def x_zoom(w):
        return (np.asarray(w) - oh) * scale_zoom

    for row, (var_b, cyc_lo, cyc_hi, ucyc_lo, ucyc_hi, label) in enumerate(
        [
            (b.v, dg.cycle_v_min, dg.cycle_v_max, dg.ucycle_v_min, dg.ucycle_v_max, r"$v$"),
            (
                b.theta,
                dg.cycle_theta_min,
                dg.cycle_theta_max,
                dg.ucycle_theta_min,
                dg.ucycle_theta_max,
                r"$\theta$ (rad)",
            ),
        ]
    ):
        for col, (xf, sel_b, sel_d) in enumerate(
            [
                (x_full, np.ones(b.omega.size, bool), np.ones(dg.omega.size, bool)),
                (x_zoom, (b.omega >= zlo) & (b.omega <= zhi), (dg.omega >= zlo) & (dg.omega <= zhi)),
            ]
        ):
            ax = axes[2 * row + col]
            ob, yb, st = b.omega[sel_b], var_b[sel_b], b.stable[sel_b]
            order = np.argsort(ob)
            first = {True: True, False: True}
            for xs, ys, s in _segments(ob[order], yb[order], st[order]):
                ax.plot(
                    xf(xs),
                    ys,
                    "-" if s else "--",
                    color="C0",
                    lw=1.6,
                    label=("steady flow, stable" if s else "steady flow, unstable") if first[s] else None,
                )
                first[s] = False
            od = dg.omega[sel_d]
            has = dg.cycle[sel_d]
            if col == 0:
                ax.plot(xf(od[has]), cyc_hi[sel_d][has], "^", color="C3", ms=4, label="avalanche cycle: max")
                ax.plot(
                    xf(od[has]), cyc_lo[sel_d][has], "v", color="C3", ms=4, mfc="none", label="avalanche cycle: min"
                )
            else:
                # the avalanche cycle spans far beyond the zoom's range: what lies inside is drawn
                # as data, what lies outside as arrows on the edge it is beyond, labelled "off scale"
                ylo, yhi = zoom_ylim[row] if zoom_ylim[row] is not None else (-np.inf, np.inf)
                sym = "v" if row == 0 else r"\theta"
                for arr, name, mk_in, fill in ((cyc_hi, "max", "^", "full"), (cyc_lo, "min", "v", "none")):
                    yv = arr[sel_d][has]
                    xv = xf(od[has])
                    inside = (yv >= ylo) & (yv <= yhi)
                    if inside.any():
                        ax.plot(
                            xv[inside],
                            yv[inside],
                            mk_in,
                            color="C3",
                            ms=4,
                            fillstyle=fill,
                            label=f"avalanche cycle: {name}",
                        )
                    for beyond, edge, arrow in ((yv > yhi, 1.0, r"$\Uparrow$"), (yv < ylo, 0.0, r"$\Downarrow$")):
                        if not beyond.any():
                            continue
                        ax.plot(
                            xv[beyond],
                            np.full(int(beyond.sum()), edge),
                            ls="none",
                            marker=arrow,
                            color="C3",
                            ms=9,
                            transform=ax.get_xaxis_transform(),
                            clip_on=False,
                            zorder=6,
                            label=f"avalanche cycle: {name}, off the zoom's scale "
                            f"({'above' if edge == 1.0 else 'below'} the edge)",
                        )
                        ax.annotate(
                            f"cycle {name} off scale: ${sym} \\approx {np.nanmedian(yv[beyond]):.3g}$",
                            (float(np.nanmax(xv[beyond])), edge),
                            xycoords=ax.get_xaxis_transform(),
                            xytext=(10, -12 if edge == 1.0 else 12),
                            textcoords="offset points",
                            fontsize=7.5,
                            color="C3",
                            va="center",
                            bbox={"fc": "white", "ec": "none", "pad": 0.5, "alpha": 0.9},
                        )
            uh = np.isfinite(ucyc_hi[sel_d])
            if np.any(uh):
                ax.plot(xf(od[uh]), ucyc_hi[sel_d][uh], ".:", color="C4", ms=5, label="unstable cycle: max / min")
                ax.plot(xf(od[uh]), ucyc_lo[sel_d][uh], ".:", color="C4", ms=5)
            y_h = h.v_hopf if row == 0 else h.theta_hopf
            ax.plot(
                xf(oh),
                y_h,
                "o",
                color="k",
                ms=6,
                zorder=5,
                label=rf"Hopf ({h.hopf_kind}, $l_1 = {h.lyapunov_coefficient:.3g}$)",
            )
            if dg.window is not None:
                ax.axvspan(xf(dg.window[0]), xf(dg.window[1]), color="C2", alpha=0.25, lw=0, label="bistable window")
            for w, name, ls in [(m.omega_r, r"$\omega_r$", "-."), (m.omega_m, r"$\omega_m$", ":")]:
                if col == 0 or zlo <= w <= zhi:
                    ax.axvline(xf(w), color="0.35", ls=ls, lw=1, label=f"paper's bound {name}")
            ax.axvline(xf(oc), color="C3", ls="--", lw=0.8, alpha=0.6, label=r"$\omega_c$: end of the cycle")
            ax.set_ylabel(label)
            if col == 1:
                ax.set_xlim(xf(zlo), xf(zhi))
            if row == 1:
                ax.set_xlabel(r"$\omega$  ($10^{-4}$)" if col == 0 else r"$(\omega - \omega_H)$  ($10^{-7}$)")
    axes[0].set_title("Steady branch and avalanche cycle at fixed $\\omega$ ($D_0 = 0$)")
    # the pad keeps the title clear of the off-scale arrows drawn on the top edge
    axes[1].set_title(
        rf"Zoom on the Hopf point $\omega_H = {sci_tex(oh, 7)}$" "\n" rf"bistable window width ${sci_tex(oc - oh, 4)}$",
        fontsize=10,
        pad=16,
    )
    for ax, lim in zip((axes[1], axes[3]), zoom_ylim, strict=True):
        if lim is not None:
            ax.set_ylim(*lim)
    # one legend for the four panels, outside them: inside it would hide the branches
    seen: dict[str, object] = {}
    for ax in axes:
        for hnd, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(lab, hnd)
    if own:
        fig.legend(list(seen.values()), list(seen.keys()), loc="outside lower center", ncols=3, fontsize=8)
    else:
        place_legend(axes[0], handles=list(seen.values()), labels=list(seen.keys()), fontsize=7)
    return fig


# ------------------------------------------------------------------------ Fig. 2(a)
def plot_friction_loop(
    model: DrumModel | None = None, omega: float = paper.FIG3_OMEGA, ax: Axes | None = None
) -> Figure:
    """The paper's Fig. 2(a): friction against velocity, with one avalanche drawn as the loop A-B-C-D.

    Curves ``F(theta, v)`` at ``theta_m`` and ``theta_r`` with the levels
    ``sin(theta_m)``, ``sin(theta_r)``; the second avalanche of a deterministic run
    from rest at fixed ``omega`` (samples every 0.05) in the plane
    ``(v, F_eff)``. During slip ``F_eff = F(theta, v)``; during stick (``v = 0``)
    the friction is static and balances gravity, ``F_eff = sin(theta)`` -- the
    vertical segment A -> B of the paper. At the stop the dynamic friction
    ``F(theta_A, 0) = alpha cos(theta_A)`` exceeds ``sin(theta_A)``; on sticking it
    drops to the static value, which the loop shows as a vertical step on ``v = 0``
    down to A. Points: B = ``t_B``, C = B + ``tau_B``,
    D = C + ``tau_C``, A = D + ``tau_D`` (interpolated in the samples); arrows give the
    direction A -> B -> C -> D -> A; the fold ``(v_r, sin theta_r)``, next to D, is a
    large open square drawn over D.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    omega : float
        The fixed drive of the avalanche drawn, ``> 0``.
    ax : matplotlib.axes.Axes, optional
        Drawn into; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of the axes.

    Raises
    ------
    ParameterError
        If ``model`` is not a DrumModel, ``omega`` not finite and positive, or the run at ``omega`` does not
        give two stopping avalanches.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> fig = plot_friction_loop()
    >>> len(fig.axes)
    1
    >>> plt.close(fig)
    """
    model = DrumModel() if model is None else model
    if not isinstance(model, DrumModel):
        raise ParameterError(f"model = {model!r} must be a DrumModel")
    omega = check_finite("omega", omega, positive=True)
    fig, ax = _axes(ax, (6.8, 5.0))
    run = simulate(model, omega, avalanches=2, sample_every=0.05)
    if run.regime != "intermittent" or len(run.avalanches) < 2:
        raise ParameterError(f"omega = {omega:g}: the run does not give two stopping avalanches (continuous flow)")
    row = run.avalanches.iloc[1]
    t_prev = float(row.t_B - row.tau_A)
    tB = float(row.t_B)
    tC = tB + float(row.tau_B)
    tD = tC + float(row.tau_C)
    tA = tD + float(row.tau_D)
    s = run.samples
    s = s[(s.t >= t_prev) & (s.t <= tA + 0.05)]
    t, v, th = s.t.to_numpy(), s.v.to_numpy(), s.theta.to_numpy()

    def f_eff(v_, th_):
        v_ = np.asarray(v_, dtype=float)
        th_ = np.asarray(th_, dtype=float)
        return np.where(v_ > 0, model.friction(th_, v_), np.sin(th_))

    vmax = 1.25 * max(float(row.v_peak), model.v_m)
    vv = np.linspace(0.0, vmax, 400)
    for theta, name, col in [(model.theta_m, r"\theta_m", "C0"), (model.theta_r, r"\theta_r", "C2")]:
        ax.plot(vv, model.friction(theta, vv), color=col, lw=1.4, label=rf"$F({name}, v)$, ${name} = {theta:.4f}$")
        ax.axhline(math.sin(theta), color=col, ls="--", lw=0.9, label=rf"$\sin {name} = {math.sin(theta):.4f}$")
    # the loop, closed: the last slip sample is a hair above v = 0; at the stop (v = 0) the
    # dynamic friction F(theta_A, 0) = alpha cos(theta_A) drops to the static sin(theta_A) = A
    th_stop = float(np.interp(tA, t, th))
    f_loop = np.concatenate([f_eff(v, th), [float(model.friction(th_stop, 0.0)), math.sin(th_stop)]])
    v_loop = np.concatenate([v, [0.0, 0.0]])
    t_loop = np.concatenate([t, [tA, tA]])
    ax.plot(v_loop, f_loop, color="C3", lw=1.6, label=rf"avalanche at $\omega = {omega:g}$, $D_0 = 0$")
    # arrows of direction: one per phase, and one on the drop at the stop
    arrow = {"arrowstyle": "-|>", "color": "C3", "lw": 1.6, "mutation_scale": 16, "shrinkA": 0, "shrinkB": 0}

    def arrow_at(t_mid: float, dt_frac: float) -> None:
        i = int(np.clip(np.searchsorted(t_loop, t_mid), 1, len(t_loop) - 2))
        j = int(np.clip(np.searchsorted(t_loop, t_mid + dt_frac), i + 1, len(t_loop) - 1))
        ax.annotate("", xy=(v_loop[j], f_loop[j]), xytext=(v_loop[i], f_loop[i]), arrowprops=arrow, zorder=6)

    for a, b in ((tB, tC), (tC, tD), (tD, tA)):
        arrow_at(a + 0.5 * (b - a), 0.02 * (b - a))
    s_b, s_a = math.sin(float(np.interp(tB, t, th))), math.sin(th_stop)
    f_a0 = float(model.friction(th_stop, 0.0))
    # A -> B: loading at rest, up; then the drop at the stop, down to A
    ax.annotate(
        "", xy=(0.0, s_a + 0.62 * (s_b - s_a)), xytext=(0.0, s_a + 0.38 * (s_b - s_a)), arrowprops=arrow, zorder=6
    )
    ax.annotate(
        "", xy=(0.0, s_b + 0.3 * (f_a0 - s_b)), xytext=(0.0, s_b + 0.7 * (f_a0 - s_b)), arrowprops=arrow, zorder=6
    )
    ax.annotate(
        r"stop at $v = 0$: $F$ drops from $\alpha\cos\theta_A$ to $\sin\theta_A$",
        (0.0, 0.55 * s_b + 0.45 * f_a0),
        xytext=(14, 36),
        textcoords="offset points",
        fontsize=8,
        va="bottom",
        color="C3",
        arrowprops={"arrowstyle": "->", "color": "C3", "lw": 0.8},
    )
    pts = {"B": tB, "C": tC, "D": tD, "A": tA}
    offs = {"B": (8, 4), "C": (6, 6), "D": (-6, -20), "A": (8, -12)}
    for name, tp in pts.items():
        vp = float(np.interp(tp, t, v))
        thp = float(np.interp(tp, t, th))
        if name in ("A", "B"):
            vp = 0.0  # stop and onset lie on v = 0 exactly
        fp = float(f_eff(vp, thp))
        ax.plot(vp, fp, "o", color="k", ms=5, zorder=5)
        ax.annotate(name, (vp, fp), textcoords="offset points", xytext=offs[name], fontsize=12, fontweight="bold")
    # the fold: D lies on it (D is where the slow branch crosses the fold), so a large open
    # marker drawn over D's dot keeps both in sight
    ax.plot(
        model.v_r,
        math.sin(model.theta_r),
        "s",
        color="C2",
        ms=13,
        mfc="none",
        mew=1.6,
        zorder=7,
        label=r"fold $(v_r, \sin\theta_r)$, next to D",
    )
    ax.set_xlim(-0.03 * vmax, vmax)
    ax.set_xlabel(r"$v$  (units of $\sqrt{dg}$)")
    ax.set_ylabel(r"friction $F$  (static: $\sin\theta$ on $v = 0$)")
    ax.set_title(
        rf"Fig. 2(a): one avalanche, $\tau_A = {row.tau_A:.1f}$, $\tau_B = {row.tau_B:.1f}$, "
        rf"$\tau_C = {row.tau_C:.1f}$, $\tau_D = {row.tau_D:.1f}$",
        fontsize=10,
    )
    ax.legend(fontsize=8, loc="upper left")
    return fig
