"""The figure functions, rendered on small inputs: what a reader must be able to see.

Each figure is drawn (``savefig`` into memory, so the layout is final) and checked for
properties a test can hold: legends and insets clear of the data, branches in distinct
colours with arrows, closed loops, off-scale values marked as such, symbols defined.
"""

from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.text import Annotation, Text
from matplotlib.transforms import Bbox

from drumflow import paper
from drumflow.analysis.hysteresis import analyse_hysteresis
from drumflow.analysis.slowdown import analyse_slowdown
from drumflow.analysis.steady import analyse_steady
from drumflow.model import DrumModel, ParameterError
from drumflow.plotting import hysteresis as ph
from drumflow.plotting import slowdown as psd
from drumflow.plotting import steady as pss
from drumflow.plotting import sweep as psw


# ----------------------------------------------------------------------------- helpers
def _render(fig: Figure) -> Figure:
    fig.savefig(io.BytesIO(), format="png", dpi=80)
    return fig


def _points(line: Line2D, step: float = 2.0) -> np.ndarray:
    """Display coordinates of a drawn line: vertices and points along its segments."""
    xy = line.get_transform().transform(np.asarray(line.get_xydata(), float))
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if line.get_linestyle() in ("None", "none", "", " ") or len(xy) < 2:
        return xy
    out = [xy]
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        n = int(min(400, max(1, np.hypot(*(b - a)) // step)))
        out.append(a + np.linspace(0, 1, n + 1)[:, None] * (b - a))
    return np.concatenate(out)


def _data_lines(ax: Axes) -> list[Line2D]:
    return [ln for ln in ax.get_lines() if ln.get_visible() and len(ln.get_xydata())]


def _inside(bb: Bbox, pts: np.ndarray, pad: float = 0.0) -> np.ndarray:
    return (pts[:, 0] > bb.x0 + pad) & (pts[:, 0] < bb.x1 - pad) & (pts[:, 1] > bb.y0 + pad) & (pts[:, 1] < bb.y1 - pad)


def _covered(bb: Bbox, lines: list[Line2D], pad: float = 1.0) -> list[str]:
    """Labels of the lines with a point strictly inside ``bb`` (shrunk by ``pad`` pixels)."""
    return [str(ln.get_label()) for ln in lines if _inside(bb, _points(ln), pad).any()]


def _legends(ax: Axes) -> list[Legend]:
    return [c for c in ax.get_children() if isinstance(c, Legend)]


def _assert_legends_clear(fig: Figure) -> None:
    """No legend drawn inside an axes covers a point of that axes' lines."""
    for ax in fig.get_axes():
        for leg in _legends(ax):
            bb = leg.get_window_extent()
            if not bb.overlaps(ax.get_window_extent()):
                continue
            hit = _covered(bb, _data_lines(ax))
            assert not hit, f"legend of {ax.get_title()!r} covers {hit}"


def _texts(fig: Figure) -> str:
    out = [t.get_text() for t in fig.findobj(Text)]
    return "\n".join(out)


def _arrows(ax: Axes) -> list[Annotation]:
    return [c for c in ax.get_children() if isinstance(c, Annotation) and c.arrow_patch is not None]


def _drawn(axes: list[Axes]) -> list[tuple]:
    """What each axes shows: title, axis labels, and the data of every line, in drawing order."""
    return [
        (
            ax.get_title(),
            ax.get_xlabel(),
            ax.get_ylabel(),
            [np.asarray(ln.get_xydata(), float) for ln in ax.get_lines()],
        )
        for ax in axes
    ]


def _assert_same_drawing(got: list[Axes], ref: list[Axes]) -> None:
    """``got`` shows panel for panel what ``ref`` (the figure the function makes on its own) shows."""
    a, b = _drawn(got), _drawn(ref)
    assert [p[:3] for p in a] == [p[:3] for p in b]
    for (title, _, _, lines), (_, _, _, ref_lines) in zip(a, b, strict=True):
        assert len(lines) == len(ref_lines), f"{title!r}: {len(lines)} lines drawn, {len(ref_lines)} expected"
        for x, y in zip(lines, ref_lines, strict=True):
            assert x.shape == y.shape and np.array_equal(x, y, equal_nan=True), f"{title!r}: a line differs"


# ----------------------------------------------------------------------------- inputs
@pytest.fixture(scope="module")
def steady():
    return analyse_steady(DrumModel(), quick=True)


@pytest.fixture(scope="module")
def slow():
    return analyse_slowdown(DrumModel(), quick=True)


@pytest.fixture(scope="module")
def hyst():
    return analyse_hysteresis(DrumModel(), quick=True)


# ----------------------------------------------------------------------------- Fig. 1
@pytest.mark.parametrize("note", ["", " (run from offset 0)"])
def test_fig1_legend_clear_of_the_ramp(hyst, note):
    fig = _render(ph.plot_fig1(hyst.fig1, mark_note=note))
    axes = [a for a in fig.get_axes() if a.get_ylabel()]
    assert len(axes) == 3
    ramp = axes[2].get_lines()[0]
    assert len(ramp.get_xydata()) > 100  # the omega(t) curve, drawn first
    leg = axes[2].get_legend()
    assert leg is not None
    bb = leg.get_window_extent()
    assert not _inside(bb, _points(ramp)).any(), "the legend of panel (c) covers the ramp"
    assert any(note + " = " in t.get_text() for t in leg.get_texts())
    _assert_legends_clear(fig)


def test_fig1_into_a_given_figure(hyst):
    """Drawn into the given figure, cleared first: the same three panels as a figure of its own."""
    fig = Figure(figsize=(7, 7))
    fig.add_subplot().plot([0.0, 1.0], [0.0, 1.0], label="stale")
    assert ph.plot_fig1(hyst.fig1, fig=fig) is fig
    _render(fig)
    assert "stale" not in [ln.get_label() for ax in fig.get_axes() for ln in ax.get_lines()]
    _assert_same_drawing(fig.get_axes(), _render(ph.plot_fig1(hyst.fig1)).get_axes())
    # the first panel is the run's v(t), as sampled
    v = fig.get_axes()[0].get_lines()[0].get_xydata()
    np.testing.assert_array_equal(v[:, 1], hyst.fig1.samples["v"].to_numpy(float))


def test_loop_branches_distinct_with_arrows_and_window(hyst):
    r = hyst.fig1
    fig = _render(ph.plot_loop(r))
    ax = fig.get_axes()[0]
    branches = [ln for ln in ax.get_lines() if str(ln.get_label()).startswith("way")]
    assert len(branches) == 2
    up, down = branches
    assert to_rgba(up.get_color()) != to_rgba(down.get_color())
    assert up.get_marker() != down.get_marker()
    for ln in branches:
        assert len(ln.get_xydata()) >= 30, "too few points on a branch"
    # arrows along each branch, in its colour, pointing the way it is run
    for ln, sign in ((up, 1), (down, -1)):
        arrs = [a for a in _arrows(ax) if to_rgba(a.arrow_patch.get_edgecolor()) == to_rgba(ln.get_color())]
        assert len(arrs) >= 2
        dx = [a.xy[0] - a.xyann[0] for a in arrs if abs(a.xy[0] - a.xyann[0]) > 1e-9]
        assert dx and all(np.sign(d) == sign for d in dx), "an arrow points against its branch"
    # the averaging window is stated
    assert "average over" in ax.get_ylabel() and r"\Delta t" in ax.get_ylabel()
    _assert_legends_clear(fig)


def test_loop_bins_are_whole_cycles(hyst):
    r = hyst.fig1
    lp = ph.loop_bins(r)
    assert set(lp["kind"]) <= {"cycle", "flow"}
    cyc = lp[lp["kind"] == "cycle"]
    # a cycle runs from one B to the next: its ends are onsets of the table
    tb = r.avalanches["t_B"].to_numpy(float)
    assert np.all(np.min(np.abs(cyc["t_start"].to_numpy()[:, None] - tb[None, :]), axis=1) < 1e-9)
    assert np.all(np.min(np.abs(cyc["t_stop"].to_numpy()[:, None] - tb[None, :]), axis=1) < 1e-9)
    # below omega_- and above omega_+ the two branches agree (one attractor there)
    tr = r.transitions
    up = lp[(lp.branch == "up") & (lp.omega < tr.omega_minus - 2e-7)]
    down = lp[(lp.branch == "down") & (lp.omega < tr.omega_minus - 2e-7)]
    assert abs(up.v_mean.mean() - down.v_mean.mean()) < 0.02
    # between them the way down (flowing) lies above the way up (avalanches)
    mid = (lp.omega > tr.omega_minus + 2e-7) & (lp.omega < tr.omega_plus - 2e-7)
    assert lp[mid & (lp.branch == "down")].v_mean.min() > lp[mid & (lp.branch == "up")].v_mean.max()
    fixed = ph.loop_bins(r, window=1000.0)
    assert set(fixed["kind"]) == {"window"} and fixed.attrs["window"] == 1000.0


def test_loop_old_call_with_axes(hyst):
    """plot_loop(result, ax) draws both branches of loop_bins into that axes and adds none."""
    fig = Figure()
    ax = fig.add_subplot()
    assert ph.plot_loop(hyst.fig1, ax) is fig
    _render(fig)
    assert fig.get_axes() == [ax]
    lp = ph.loop_bins(hyst.fig1)
    for branch, name in (("up", "way up"), ("down", "way down")):
        d = lp[lp["branch"] == branch].sort_values("t_start")
        (line,) = [ln for ln in ax.get_lines() if str(ln.get_label()).startswith(name)]
        np.testing.assert_allclose(line.get_xdata(), d["omega"].to_numpy(float) * 1e4, rtol=1e-15)
        np.testing.assert_array_equal(line.get_ydata(), d["v_mean"].to_numpy(float))
        assert line.get_label().endswith(f": {len(d)} points")
    _assert_same_drawing([ax], _render(ph.plot_loop(hyst.fig1)).get_axes())


def test_rate_dependence_resolves_omega_c_and_omega_h(hyst):
    fig = _render(ph.plot_rate_dependence(hyst))
    ax = fig.get_axes()[0]
    wc = 0.5 * (hyst.omega_c[0] + hyst.omega_c[1]) * 1e4
    wh = hyst.omega_hopf * 1e4
    text = _texts(fig)
    assert f"{(wc - wh) * 1e-4:.2e}" in text, "the distance omega_c - omega_H is not stated"
    insets = ax.child_axes
    if insets:
        lo, hi = insets[0].get_ylim()
        assert lo < wh < wc < hi and (hi - lo) < 5 * (wc - wh), "the inset does not separate the two lines"
        data = [ln for ln in _data_lines(ax) if ln.get_transform() == ax.transData]  # not the reference lines
        assert not _covered(insets[0].get_tightbbox(), data), "the inset covers data"
    summ = hyst.summary()
    if (summ["omega_minus"] > summ["omega_plus"]).any():
        assert "loop closes" in text and "first stop on the way down" in text
    _assert_legends_clear(fig)


# ----------------------------------------------------------------------------- Fig. 2 and the steady branch
def test_fig2_loop_closes_with_arrows_and_visible_fold():
    m = DrumModel()
    fig = _render(pss.plot_friction_loop(m, omega=paper.FIG3_OMEGA))
    ax = fig.get_axes()[0]
    loop = next(ln for ln in ax.get_lines() if str(ln.get_label()).startswith("avalanche"))
    xy = np.asarray(loop.get_xydata())
    # starts at A (v = 0, static friction) and ends there, after the drop at the stop
    assert xy[0, 0] == 0.0 and xy[-1, 0] == 0.0
    assert abs(xy[-1, 1] - xy[0, 1]) < 2e-3, "D -> A does not come back to A"
    assert xy[-2, 1] > xy[-1, 1] + 0.1  # the drop alpha cos(theta_A) -> sin(theta_A)
    assert len(_arrows(ax)) >= 5  # A->B, B->C, C->D, D->A and the drop
    fold = next(ln for ln in ax.get_lines() if str(ln.get_label()).startswith("fold"))
    dots = [ln for ln in ax.get_lines() if ln.get_marker() == "o" and ln.get_color() == "k"]
    assert len(dots) == 4
    assert fold.get_zorder() > max(d.get_zorder() for d in dots)
    assert fold.get_markersize() > 2 * max(d.get_markersize() for d in dots)
    assert fold.get_markerfacecolor() == "none"
    _assert_legends_clear(fig)


def test_bifurcation_legend_outside_and_off_scale_marked(steady):
    fig = _render(pss.plot_bifurcation(steady))
    axes = fig.get_axes()
    assert len(axes) == 4
    assert all(a.get_legend() is None for a in axes)
    assert fig.legends, "the figure has no legend"
    lb = fig.legends[0].get_window_extent()
    for a in axes:
        assert not lb.overlaps(a.get_window_extent()), "the legend overlaps a panel"
    for zoom in (axes[1], axes[3]):
        ylo, yhi = zoom.get_ylim()
        for ln in zoom.get_lines():
            if ln.get_marker() in ("None", None, "") or not len(ln.get_xydata()):
                continue
            if ln.get_transform() == zoom.transData:
                y = np.asarray(ln.get_ydata(), float)
                y = y[np.isfinite(y)]
                assert np.all((y >= ylo) & (y <= yhi)), f"{ln.get_label()}: data drawn outside the limits"
            else:  # drawn on an edge: must say it is off scale
                assert "off" in str(ln.get_label())
                assert str(ln.get_marker()) in ("$\\Uparrow$", "$\\Downarrow$"), "an edge marker that reads as data"
    # the unstable cycle near omega_c is visible: nothing covers it
    text = _texts(fig)
    assert "off scale" in text
    # the zoom's title: omega_H in math, not "4.739715e-04" (rendered "e − 04"), and clear of the edge arrows
    zoom_title = axes[1].title
    assert "\\times 10^{-4}" in zoom_title.get_text() and "e-0" not in zoom_title.get_text()
    tb = zoom_title.get_window_extent()
    arrows = [ln for ln in axes[1].get_lines() if str(ln.get_marker()) == "$\\Uparrow$"]
    assert arrows, "no off-scale arrow on the top edge to keep clear of"
    for ln in arrows:
        assert not tb.overlaps(ln.get_window_extent()), "the title touches the off-scale arrows"


def test_bifurcation_into_given_axes(steady):
    """The four given axes, in the order v-full, v-zoom, theta-full, theta-zoom, show the four panels of
    the figure plot_bifurcation makes on its own; the one legend goes inside, clear of the data."""
    fig = Figure(figsize=(11, 8), layout="constrained")
    axs = fig.subplots(2, 2).ravel()
    assert pss.plot_bifurcation(steady, axes=list(axs)) is fig
    _render(fig)
    assert fig.get_axes() == list(axs)
    _assert_same_drawing(list(axs), _render(pss.plot_bifurcation(steady)).get_axes())
    assert not fig.legends and axs[0].get_legend() is not None
    _assert_legends_clear(fig)


def test_flow_curve_inset_clear_and_symbols_defined(steady):
    fig = _render(pss.plot_flow_curve(steady))
    ax = fig.get_axes()[0]
    assert len(ax.child_axes) == 1
    ins = ax.child_axes[0]
    assert not _covered(ins.get_tightbbox(), _data_lines(ax)), "the inset covers data"
    leg = ax.get_legend()
    assert not leg.get_window_extent().overlaps(ins.get_tightbbox())
    text = _texts(fig)
    assert "G_\\theta" in text and "F_{vv}" in text
    assert "\\partial G/\\partial\\theta" in text and "\\partial^2 F/\\partial v^2" in text
    _assert_legends_clear(fig)


# ----------------------------------------------------------------------------- Fig. 4(a)
def test_slowdown_panel_b_canard_visible_legend_clear(slow):
    fig = _render(psd.plot_slowdown(slow))
    ax_b = fig.get_axes()[1]
    dots = next(ln for ln in ax_b.get_lines() if str(ln.get_label()).startswith(r"$\tau_D$ near"))
    canard = next(ln for ln in ax_b.get_lines() if str(ln.get_label()).startswith("canard"))
    assert to_rgba(canard.get_color()) != to_rgba(dots.get_markeredgecolor())
    assert dots.get_markerfacecolor() == "none"
    assert canard.get_zorder() > dots.get_zorder()
    _assert_legends_clear(fig)
    title = fig.get_suptitle() if hasattr(fig, "get_suptitle") else ""
    assert "bracket" in title


def test_slowdown_names_the_lowest_aic_and_tells_the_canard_from_the_logarithm(slow):
    fig = _render(psd.plot_slowdown(slow))
    ax_b = fig.get_axes()[1]
    labels = [str(a.get_label()) for a in ax_b.get_children() if hasattr(a, "get_label")]
    aic = {law: f.aic for law, f in slow.near_fits.items()}
    aic["canard"] = slow.canard_fit.aic
    best = min(aic, key=aic.get)
    assert psd.lowest_aic(slow) == best
    assert any(lab.startswith("fitted range (lowest AIC: " + psd.LAW_NAMES[best]) for lab in labels)
    canard = next(lab for lab in labels if lab.startswith("canard"))
    log = next(lab for lab in labels if lab.startswith("logarithm"))
    assert "s_x" in canard and "\\Lambda(s_x)" in canard  # an exit time, not a coefficient times a logarithm
    assert "\\ln(\\omega_c" in log and "\\ln(\\omega_c" not in canard


def test_slowdown_into_a_subfigure(slow):
    """Drawn into the top subfigure only: its four panels are those of a figure of its own."""
    fig = Figure(figsize=(14, 17), layout="constrained")
    top, bottom = fig.subfigures(2, 1)
    assert psd.plot_slowdown(slow, fig=top) is top
    _render(fig)
    assert len(top.get_axes()) == 4 and not bottom.get_axes()
    _assert_same_drawing(top.get_axes(), _render(psd.plot_slowdown(slow)).get_axes())


# ----------------------------------------------------------------------------- sweeps
def _regime_ds(omega, noise, window: bool = True) -> xr.Dataset:
    wh, we = 4.7397151657811465e-4, 4.7412266246741404e-4
    reg = np.zeros((len(noise), len(omega)), np.int8)
    reg[0, np.asarray(omega) > we] = 1
    reg[0, (np.asarray(omega) > wh) & (np.asarray(omega) <= we)] = 2
    tau = np.where(reg == 0, 20.0 + 1e5 * (np.asarray(omega)[None, :] - 2e-4), np.nan)
    ds = xr.Dataset(
        {
            "regime": (("noise", "omega"), reg),
            "tau_D_mean": (("noise", "omega"), tau),
            "done": (("noise", "omega"), np.ones_like(reg)),
        },
        coords={"noise": np.asarray(noise, float), "omega": np.asarray(omega, float)},
        attrs={"measurement": "regime", "seed": 0},
    )
    if window:
        ds.attrs.update(omega_hopf=wh, omega_cycle_end=we)
    return ds


def test_phase_diagram_marks_points_and_empty_window():
    om = np.linspace(4.6e-4, 4.8e-4, 4)
    fig = _render(psw.plot_phase_diagram(_regime_ds(om, [0.0, 1e-9])))
    ax0, ax1, _ = fig.get_axes()
    pts = [ln for ln in ax0.get_lines() if ln.get_label() == "computed point"]
    assert pts and len(pts[0].get_xydata()) == 8
    assert "no grid point in this window" in _texts(fig)
    om2 = np.sort(np.concatenate([om, np.linspace(4.7390e-4, 4.7416e-4, 8)]))
    fig2 = _render(psw.plot_phase_diagram(_regime_ds(om2, [0.0, 1e-9])))
    assert "no grid point" not in _texts(fig2)
    _assert_legends_clear(fig2)


def _ramp_ds() -> xr.Dataset:
    rate = np.array([1e-9, 3e-9, 1e-8])
    noise = np.array([0.0, 1e-9])
    wp = np.array([[4.742e-4, 4.728e-4, 4.71e-4], [4.77e-4, 4.79e-4, 4.707e-4]])
    wm = np.array([[4.675e-4, 4.625e-4, 4.556e-4], [4.76e-4, 4.78e-4, 4.742e-4]])  # last: omega_- > omega_+
    v = {}
    for q, a in (("omega_plus", wp), ("omega_minus", wm)):
        v[f"{q}_mean"] = (("noise", "rate"), a)
        v[f"{q}_min"] = (("noise", "rate"), a - 1e-7)
        v[f"{q}_max"] = (("noise", "rate"), a + 1e-7)
    v["n_ramps"] = (("noise", "rate"), np.full((2, 3), 4.0))
    v["done"] = (("noise", "rate"), np.ones((2, 3), np.int8))
    return xr.Dataset(
        v,
        coords={"noise": noise, "rate": rate},
        attrs={"measurement": "ramp", "seed": 0, "omega_hopf": 4.7397e-4, "omega_cycle_end": 4.7412e-4},
    )


def test_sweep_hysteresis_explains_omega_minus_above_plus():
    fig = _render(psw.plot_hysteresis(_ramp_ds()))
    ax = fig.get_axes()[0]
    circles = [ln for ln in ax.get_lines() if ln.get_marker() == "o" and ln.get_markerfacecolor() == "none"]
    assert circles and len(circles[0].get_xydata()) == 1
    text = _texts(fig)
    assert "loop closes" in text and "mean over 4 ramps" in text and "1.5 \\times 10^{-7}" in text
    leg = ax.get_legend()
    assert leg.get_window_extent().x0 >= ax.get_window_extent().x1  # beside the axes, not on the data


def _stats_ds(log: bool = False) -> xr.Dataset:
    om = np.linspace(3e-4, 4.7e-4, 5)
    noise = np.array([0.0, 1e-9])
    v = {}
    for k, p in enumerate(("tau_A", "tau_B", "tau_C", "tau_D")):
        # each phase its own means (a panel showing another phase's would be seen); both noises alike
        mean = (k + 1) * (100.0 + 1e5 * om) if not log else np.geomspace(10.0, 1e4, 5)  # decades: a log axis
        v[f"{p}_mean"] = (("noise", "omega"), np.tile(mean, (2, 1)))
        v[f"{p}_std"] = (("noise", "omega"), np.ones((2, 5)) if not log else np.tile(2.0 * mean, (2, 1)))
    v["n_avalanches"] = (("noise", "omega"), np.full((2, 5), 100.0))
    v["done"] = (("noise", "omega"), np.ones((2, 5), np.int8))
    return xr.Dataset(v, coords={"noise": noise, "omega": om}, attrs={"measurement": "stats", "seed": 0})


def test_sweep_stats_curves_stay_visible():
    """One panel a phase, one curve a noise at the sweep's means; coinciding curves stay apart."""
    ds = _stats_ds()
    fig = _render(psw.plot_stats(ds))
    axes = fig.get_axes()
    assert len(axes) == 4
    for ax, p in zip(axes, ("tau_A", "tau_B", "tau_C", "tau_D"), strict=True):
        assert f"\\{p}" in ax.get_title()
        lines = [ln for ln in ax.get_lines() if ln.get_marker() not in ("None", "_", None, "")]
        assert len(lines) == ds.sizes["noise"]
        for ln, mean in zip(lines, ds[f"{p}_mean"].values, strict=True):
            np.testing.assert_allclose(ln.get_xdata(), ds["omega"].values * 1e4, rtol=1e-15)
            np.testing.assert_array_equal(ln.get_ydata(), mean)
        markers = {(ln.get_marker(), ln.get_markersize()) for ln in lines}
        assert len(markers) == len(lines)  # coinciding curves differ in marker and size
        assert all(ln.get_markerfacecolor() == "none" for ln in lines)


@pytest.mark.parametrize("measurement", ["regime", "ramp"])
def test_plot_sweep_dispatch(measurement):
    """plot_sweep draws the figure of the results' own measurement, and refuses results of none."""
    ds = _regime_ds(np.linspace(4.6e-4, 4.8e-4, 4), [0.0]) if measurement == "regime" else _ramp_ds()
    own = {"regime": psw.plot_phase_diagram, "ramp": psw.plot_hysteresis}[measurement]
    fig, ref = _render(psw.plot_sweep(ds)), _render(own(ds))
    assert len(fig.get_axes()) == len(ref.get_axes())
    assert [a.get_title() for a in fig.get_axes()] == [a.get_title() for a in ref.get_axes()]
    assert fig.get_suptitle() == ref.get_suptitle()
    with pytest.raises(ParameterError, match="not a drumflow sweep"):
        psw.plot_sweep(ds.assign_attrs(measurement="nothing"))


# ----------------------------------------------------------------------------- sizes on the site
@pytest.mark.parametrize("name", ["fig4b", "phase_diagram", "stats_sweep"])
def test_multi_panel_figures_fit_a_text_column(name, slow):
    """At most two panels a row, at most 11 inches wide: shown in a text column the labels stay readable."""
    if name == "fig4b":
        from drumflow.analysis.statistics import analyse_statistics
        from drumflow.plotting.statistics import plot_fig4b

        fig = plot_fig4b(analyse_statistics(omega=3e-4, noise=1e-8, avalanches=200, seed=1, scan=False))
    elif name == "phase_diagram":
        fig = psw.plot_phase_diagram(_regime_ds(np.linspace(4.6e-4, 4.8e-4, 4), [0.0, 1e-9]))
    else:
        fig = psw.plot_stats(_stats_ds())
    _render(fig)
    assert fig.get_size_inches()[0] <= 11.0
    rows = {}
    for ax in fig.get_axes():
        bb = ax.get_position()
        rows.setdefault(round(bb.y0, 2), []).append(ax)
    assert max(len(r) for r in rows.values()) <= 2, "more than two panels side by side"


def test_rate_dependence_legend_below_the_axes(hyst):
    fig = _render(ph.plot_rate_dependence(hyst))
    ax = fig.get_axes()[0]
    assert fig.get_size_inches()[0] <= 9.0
    leg = ax.get_legend()
    assert leg.get_window_extent().y1 <= ax.get_window_extent().y0  # under the axes, not beside them
    assert leg.get_window_extent().x1 <= fig.bbox.x1 + 1


# ----------------------------------------------------------------------------- the spatial drum
@pytest.fixture(scope="module")
def spatial_run():
    from drumflow.spatial import SpatialModel, simulate_spatial

    return simulate_spatial(SpatialModel(cells=4), 3e-4, avalanches=6, sample_every=2.0)


def test_kymograph_counts_what_ends_in_view_and_keeps_the_band_clear(spatial_run):
    from drumflow.plotting.spatial import avalanche_ends, burst_count, kymograph

    run = spatial_run
    tab = run.avalanches
    end = tab["t_B"].to_numpy() + tab["duration"].to_numpy()
    # a window that cuts the run: some avalanches end inside it, others after it
    t_range = (0.0, float(0.5 * (end[2] + end[3])))
    fig = _render(kymograph(run.profiles, t_range=t_range, avalanches=tab))
    ax, ax2 = fig.get_axes()[:2]
    title = ax.get_title()
    expected = int(((end >= 0.0) & (end <= run.profiles["t"].sel(t=slice(*t_range))[-1].item())).sum())
    assert 0 < expected < len(tab)
    assert f"{expected} avalanches ended in view" in title
    assert len(avalanche_ends(tab, t_range)) == expected
    ends = [ln for ln in ax2.get_lines() if ln.get_linestyle() == "--"]
    assert len(ends) == expected  # each end is marked
    view = run.profiles.sel(t=slice(*t_range))
    assert f"{burst_count(view)} bursts" in title and burst_count(view) >= expected
    # radians: the angles lie between 0 and pi/2, and the axis says so
    assert "rad" in ax2.get_ylabel()
    lo, hi = ax2.get_ylim()
    assert 0.0 < lo < hi < math.pi / 2
    # the legend covers neither panel (the grey band of local angles fills the lower one)
    assert not ax2.get_legend() and fig.legends
    lb = fig.legends[0].get_window_extent()
    for a in (ax, ax2):
        assert not lb.overlaps(a.get_window_extent())


def test_kymograph_counts_bursts_joined_by_creep_once():
    from drumflow.plotting.spatial import burst_count

    v = np.array([0, 0.5, 0.08, 0.3, 0.06, 0.0, 0.2, 0.0])[:, None] * np.ones((1, 3))
    ds = xr.Dataset({"v": (("t", "x_if"), v)}, attrs={"microslip_threshold": 0.1})
    # 0.08 and 0.06 stay above half the threshold: the jitter of one burst, not new ones
    assert burst_count(ds) == 2
    # a higher threshold: 0.08 and 0.06 fall below its half, so the three peaks above it are three bursts
    assert burst_count(ds, threshold=0.18) == 3


def test_profiles_reference_angles_labelled_in_math_and_not_clipped():
    from drumflow.plotting.spatial import profiles

    x = np.arange(8.0)
    th = 0.66 + 0.2 * np.sin(np.pi * (x[:-1] + 0.5) / 7)
    curve = {"x": x, "h": -np.cumsum(np.r_[0, np.sin(th)]), "x_if": x[:-1] + 0.5, "theta": th, "label": "a"}
    m = DrumModel()
    fig = _render(profiles([curve], theta_m=m.theta_m, theta_r=m.theta_r))
    ax2 = fig.get_axes()[1]
    labels = {t.get_text(): t for t in ax2.texts}
    assert set(labels) >= {r"$\theta_m$", r"$\theta_r$"}
    lo, hi = ax2.get_ylim()
    assert lo < m.theta_r < m.theta_m < hi  # the reference lines are inside the axes
    for t in labels.values():
        bb = t.get_window_extent()  # with the renderer of the last draw
        assert fig.bbox.x0 <= bb.x0 and bb.x1 <= fig.bbox.x1 and fig.bbox.y0 <= bb.y0 and bb.y1 <= fig.bbox.y1
    assert "rad" in ax2.get_ylabel()
    _assert_legends_clear(fig)


def test_rest_fraction_ramp_legend_clear_of_the_curves():
    from drumflow.plotting.spatial import rest_fraction_vs_omega

    w = np.array([8e-4, 1.2e-3, 1.6e-3, 2e-3])
    scan = pd.DataFrame(
        {"omega": w, "rest_mean": [0.2, 0.02, 1e-4, 0.0], "rest_min": [0.1, 0.01, 5e-5, 0.0],
         "rest_max": [0.3, 0.03, 2e-4, 0.0], "stop_rate": [1e-3, 1e-4, 1e-6, 0.0]}
    )  # fmt: skip

    def ramp(lo, hi, peak):
        om = np.linspace(lo, hi, 24)
        up = np.maximum(1e-6, peak * np.exp(-(((om - lo) / (hi - lo) - 0.4) ** 2) / 0.02))
        return pd.DataFrame(
            {"omega": np.r_[om, om[::-1]], "leg": ["up"] * 24 + ["down"] * 24, "rest_fraction": np.r_[up, up[::-1]]}
        )

    # N = 16 starts at the floor on the left, where a legend at the lower left would hide it
    ramps = {"N = 8": ramp(1.32e-3, 1.78e-3, 6e-3), "N = 16": ramp(1.23e-3, 1.96e-3, 3e-4)}
    fig = _render(rest_fraction_vs_omega({"N = 8": scan}, ramps=ramps))
    ax = fig.get_axes()[2]
    leg = ax.get_legend()
    pts = np.concatenate([_points(ln) for ln in _data_lines(ax)])
    assert not _inside(leg.get_window_extent(), pts, pad=1.0).any()


def _spatial_sweep_ds() -> xr.Dataset:
    cells = np.array([2, 4, 8])
    v = {}
    for q, mean in (("duration", [50.0, 200.0, 900.0]), ("size", [30.0, 400.0, 5e3]), ("extent", [1.0, 0.9, 0.7])):
        v[f"{q}_mean"] = (("cells",), np.asarray(mean))
        v[f"{q}_std"] = (("cells",), 3.0 * np.asarray(mean))  # heavy tails: std above the mean
    v["frac_sliding"] = (("cells",), np.array([0.1, 0.2, 0.4]))
    v["frac_local"] = (("cells",), np.array([0.0, 0.1, 0.3]))
    v["regime"] = (("cells",), np.zeros(3, np.int8))
    v["n_avalanches"] = (("cells",), np.full(3, 100.0))
    v["done"] = (("cells",), np.ones(3, np.int8))
    return xr.Dataset(
        v, coords={"cells": cells, "omega": 3e-4, "noise": 1e-8}, attrs={"measurement": "spatial", "seed": 0}
    )


def _errorbar_lower_ends(ax: Axes) -> np.ndarray:
    from matplotlib.collections import LineCollection

    lows = [
        np.asarray(seg)[:, 1].min() for c in ax.collections if isinstance(c, LineCollection) for seg in c.get_segments()
    ]
    return np.asarray(lows)


def test_error_bars_on_log_axes_stay_above_zero():
    from drumflow.plotting.spatial import plot_spatial_sweep

    fig = _render(plot_spatial_sweep(_spatial_sweep_ds()))
    logs = [a for a in fig.get_axes() if a.get_yscale() == "log"]
    assert len(logs) == 2
    for ax in logs:
        lows = _errorbar_lower_ends(ax)
        assert lows.size and (lows > 0).all(), lows
    fig2 = _render(psw.plot_stats(_stats_ds(log=True)))
    ax = fig2.get_axes()[0]
    assert ax.get_yscale() == "log"
    lows = _errorbar_lower_ends(ax)
    assert lows.size and (lows > 0).all(), lows


def test_log_error_bars_keep_the_mean_inside():
    from drumflow.plotting._figure import log_error_bars

    m, sd = np.array([1.0, 10.0, 100.0]), np.array([0.01, 10.0, 1e3])
    lo, hi = log_error_bars(m, sd)
    assert np.all(m - lo > 0) and np.all(hi > 0)
    # the bar is symmetric in log: mean / g to mean * g
    assert np.allclose((m - lo) * (m + hi), m**2)
    # a small relative std gives almost the linear bar
    assert lo[0] == pytest.approx(0.01, rel=0.02) and hi[0] == pytest.approx(0.01, rel=0.02)


def test_loop_bins_without_avalanches(hyst):
    """A ramp table with fewer than two avalanches falls back to fixed windows."""
    r = hyst.fig1
    import dataclasses

    bare = dataclasses.replace(r, avalanches=r.avalanches.iloc[:1])
    lp = ph.loop_bins(bare)
    assert len(lp) > 10 and set(lp["kind"]) == {"window"}
    assert math.isfinite(lp.attrs["window"])
    assert isinstance(lp, pd.DataFrame)
