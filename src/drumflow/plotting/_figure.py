"""What the figure functions share: a fresh figure, and legends and insets placed clear of the data."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PathCollection
from matplotlib.figure import Figure, FigureBase
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.transforms import Bbox

from ..model import ParameterError

__all__ = [
    "new_figure",
    "data_points",
    "overlap_count",
    "place_legend",
    "free_region",
    "loop_closes_note",
    "notes_below_legend",
    "sci_tex",
    "log_error_bars",
]

# inside positions tried in this order; "outside" is the last resort
_LOCS = (
    "upper right",
    "upper left",
    "lower left",
    "lower right",
    "center right",
    "center left",
    "upper center",
    "lower center",
)


def sci_tex(x: float, digits: int = 7) -> str:
    r"""``x`` in scientific notation for mathtext, ``4.739715 \times 10^{-4}``, with ``digits`` significant digits.

    Parameters
    ----------
    x : float
        The number.
    digits : int
        Significant digits of the mantissa (trailing zeros dropped).

    Returns
    -------
    str
        The TeX of the number, to be put between ``$`` signs; ``"0"``, ``"nan"`` or ``"inf"`` as ``%g`` prints them.

    Examples
    --------
    >>> print(sci_tex(4.7397152e-4))
    4.739715 \times 10^{-4}
    >>> sci_tex(1e-7, 3)
    '10^{-7}'
    """
    x = float(x)
    if x == 0 or not np.isfinite(x):
        return f"{x:g}"
    e = int(np.floor(np.log10(abs(x))))
    m = float(f"{x / 10.0**e:.{digits}g}")
    if abs(m) >= 10.0:  # 9.9999999 rounded up
        e, m = e + 1, m / 10.0
    if m == 1.0:
        return f"10^{{{e}}}"
    if m == -1.0:
        return f"-10^{{{e}}}"
    return f"{m:.{digits}g} \\times 10^{{{e}}}"


def log_error_bars(mean, std) -> np.ndarray:
    """Error bars for a log axis: ``mean / g`` to ``mean * g`` with ``g = exp(s)``, ``s^2 = ln(1 + std^2/mean^2)``.

    ``s`` is the standard deviation of ``ln X`` for a lognormal ``X`` with that mean and
    standard deviation; unlike ``mean - std``, the lower end ``mean / g`` is always above 0.
    Returned as the ``(2, n)`` array of lower and upper lengths ``yerr`` of ``errorbar``; NaN
    where the mean is not positive or the std not finite.

    Parameters
    ----------
    mean, std : array_like of float
        Means and standard deviations.

    Returns
    -------
    numpy.ndarray
        ``[mean - mean/g, mean*g - mean]``.

    Examples
    --------
    >>> e = log_error_bars([10.0], [30.0])
    >>> bool(10.0 - e[0, 0] > 0)
    True
    """
    m = np.asarray(mean, dtype=float)
    sd = np.asarray(std, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.exp(np.sqrt(np.log1p((sd / m) ** 2)))
        ok = (m > 0) & np.isfinite(g)
        lo = np.where(ok, m - m / g, np.nan)
        hi = np.where(ok, m * g - m, np.nan)
    return np.vstack([np.atleast_1d(lo), np.atleast_1d(hi)])


def new_figure(fig: FigureBase | None, size: tuple[float, float]) -> FigureBase:
    """A fresh ``Figure`` of ``size`` inches, or ``fig`` (a Figure or SubFigure) cleared for reuse."""
    if fig is None:
        # a bare Figure (no pyplot): nothing global, safe in any backend
        return Figure(figsize=size, layout="constrained")
    if not isinstance(fig, FigureBase):
        raise ParameterError(f"fig must be a matplotlib Figure, not {type(fig).__name__}")
    fig.clear()
    return fig


def _root(ax: Axes) -> Figure:
    fig = ax.get_figure(root=True)
    assert isinstance(fig, Figure)
    return fig


def _sample_path(xy: np.ndarray, step: float) -> np.ndarray:
    """Points along a polyline (display coordinates) no more than ``step`` pixels apart."""
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if len(xy) < 2:
        return xy
    out = [xy[:1]]
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        n = int(min(200, max(1, np.hypot(*(b - a)) // step)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + t * (b - a))
    return np.concatenate(out)


def data_points(ax: Axes, step: float = 3.0, artists: Iterable | None = None, ignore: Iterable = ()) -> np.ndarray:
    """Display coordinates (pixels) of what is drawn as data in ``ax``: line vertices and markers,
    points along line segments every ``step`` pixels, scatter offsets. Invisible artists, legend
    proxies, the artists of insets and those in ``ignore`` are left out. Shape ``(n, 2)``.
    """
    pts = []
    skip = {id(a) for a in ignore}
    for art in ax.get_children() if artists is None else artists:
        if not art.get_visible() or id(art) in skip:
            continue
        if isinstance(art, Line2D):
            xy = art.get_transform().transform(np.asarray(art.get_xydata(), float))
            if art.get_linestyle() not in ("None", "none", "", " "):
                pts.append(_sample_path(xy, step))
            elif art.get_marker() not in (None, "None", "none", "", " "):
                pts.append(xy[np.all(np.isfinite(xy), axis=1)])
        elif isinstance(art, LineCollection):  # error bars
            tr = art.get_transform()
            pts.extend(_sample_path(tr.transform(np.asarray(seg, float)), step) for seg in art.get_segments())
        elif isinstance(art, PathCollection) and len(art.get_offsets()):  # scatter
            off = np.asarray(art.get_offsets(), float)
            xy = art.get_offset_transform().transform(off)
            pts.append(xy[np.all(np.isfinite(xy), axis=1)])
    return np.concatenate(pts) if pts else np.empty((0, 2))


def overlap_count(bbox: Bbox, points: np.ndarray, pad: float = 0.0) -> int:
    """How many ``points`` (display coordinates) lie inside ``bbox`` grown by ``pad`` pixels."""
    if len(points) == 0:
        return 0
    x0, y0, x1, y1 = bbox.x0 - pad, bbox.y0 - pad, bbox.x1 + pad, bbox.y1 + pad
    inside = (points[:, 0] >= x0) & (points[:, 0] <= x1) & (points[:, 1] >= y0) & (points[:, 1] <= y1)
    return int(inside.sum())


def _axes_fraction_of_tightbbox(ax: Axes) -> Bbox:
    tb = ax.get_tightbbox()
    return tb.transformed(ax.transAxes.inverted()) if tb is not None else Bbox.from_extents(0, 0, 1, 1)


def place_legend(
    ax: Axes,
    locs: Sequence[str | dict] = _LOCS,
    outside: str = "right",
    extra_points: np.ndarray | None = None,
    avoid: Sequence = (),
    **kw,
) -> Legend:
    """``ax.legend(**kw)`` at the first of ``locs`` where it covers no data point, else outside the axes.

    A candidate is a ``loc`` string or a dict of legend keywords (``{"loc": ..., "ncols": ...}``)
    that override ``kw``. The figure is laid out (``draw_without_rendering``) before the
    legend is measured, so call this after everything is drawn. ``outside``: ``"right"``
    (beside the axes, clear of its labels) or ``"below"`` (under the x label).
    ``avoid``: further artists (an inset's Axes, text) the legend must not cover.
    """
    fig = _root(ax)
    fig.draw_without_rendering()
    pts = data_points(ax)
    if extra_points is not None and len(extra_points):
        pts = np.concatenate([pts, extra_points])
    boxes = [a.get_window_extent() for a in avoid]
    for cand in locs:
        opts = {**kw, **(cand if isinstance(cand, dict) else {"loc": cand})}
        leg = ax.legend(**opts)
        bb = leg.get_window_extent()
        if overlap_count(bb, pts, pad=2.0) == 0 and not any(bb.overlaps(b) for b in boxes):
            return leg
        leg.remove()
    tight = _axes_fraction_of_tightbbox(ax)
    if outside == "below":
        kw.setdefault("ncols", 2)
        return ax.legend(loc="upper center", bbox_to_anchor=(0.5, tight.y0 - 0.02), borderaxespad=0.0, **kw)
    return ax.legend(loc="upper left", bbox_to_anchor=(max(1.0, tight.x1) + 0.02, 1.0), borderaxespad=0.0, **kw)


def free_region(
    ax: Axes,
    size: tuple[float, float],
    candidates: Sequence[tuple[float, float]],
    margin: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    avoid: Sequence = (),
    ignore: Iterable = (),
) -> tuple[float, float, float, float] | None:
    """The first ``(x0, y0, w, h)`` (axes fraction) of ``candidates`` (lower-left corners) of
    ``size`` that covers no data point of ``ax``, grown by ``margin`` (left, bottom, right, top,
    axes fraction: room for an inset's tick labels); ``None`` if none is free. ``ignore``:
    artists the region may cover (reference lines); ``avoid``: further artists it may not."""
    fig = _root(ax)
    fig.draw_without_rendering()
    pts = data_points(ax, ignore=ignore)
    boxes = [a.get_window_extent() for a in avoid]
    w, h = size
    ml, mb, mr, mt = margin
    for x0, y0 in candidates:
        bb = Bbox.from_extents(x0 - ml, y0 - mb, x0 + w + mr, y0 + h + mt).transformed(ax.transAxes)
        if overlap_count(bb, pts) == 0 and not any(bb.overlaps(b) for b in boxes):
            return (x0, y0, w, h)
    return None


def notes_below_legend(
    ax: Axes, legend: Legend, notes: Sequence[str], gap: float = 10.0, fontsize: float = 7.5
) -> None:
    """Write ``notes`` (paragraphs) below ``legend``, left-aligned with it, ``gap`` points under it.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes the legend belongs to.
    legend : matplotlib.legend.Legend
        The legend the notes hang from (typically placed outside the axes).
    notes : sequence of str
        The paragraphs, separated by a blank line.
    gap : float
        Vertical offset below the legend, in points.
    fontsize : float
        Font size of the notes, in points.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> ax = Figure().add_subplot()
    >>> _ = ax.plot([0, 1], label="a")
    >>> notes_below_legend(ax, ax.legend(), ["a note"])
    >>> ax.texts[-1].get_text()
    'a note'
    """
    ax.annotate(
        "\n\n".join(notes),
        (0.0, 0.0),
        xycoords=legend,
        xytext=(0, -gap),
        textcoords="offset points",
        ha="left",
        va="top",
        fontsize=fontsize,
        color="0.15",
        annotation_clip=False,
    )


def loop_closes_note(noises: str) -> str:
    """What ``omega_- > omega_+`` means, for the figures of ``omega_+-`` against the ramp rate."""
    return (
        f"Circled: at $D_0$ = {noises} the loop closes. $\\omega_- > \\omega_+$ means that\n"
        "the flow stopped on the way down above the $\\omega$ at which\n"
        "it had become continuous on the way up ($\\omega_+$: $\\omega$ at B of\n"
        "the first avalanche that does not stop on the way up;\n"
        "$\\omega_-$: $\\omega$ at the first stop on the way down). With strong\n"
        "noise the flow can stop on the way down above the $\\omega$\n"
        "where it started on the way up: no hysteresis is left."
    )
