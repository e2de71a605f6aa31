"""Figures of parameter sweeps (from :func:`drumflow.sweep.run_sweep` results).

``plot_phase_diagram``
    The regime in the ``(omega, D0)`` plane (intermittent, continuous, bistable),
    a zoom on the narrow window where both regimes coexist, and ``<tau_D>``.
``plot_hysteresis``
    ``omega_+`` and ``omega_-`` against the ramp rate (log axis), one colour per noise.
``plot_stats``
    Mean phase durations against ``omega``, one line per noise.
``plot_slowdown``
    ``omega_c`` against the swept parameter.
``plot_sweep``
    The figure the results' measurement names (its ``plot``).

Each takes an :class:`xarray.Dataset` and optional axes and returns the Figure.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from .. import paper
from ..model import ParameterError
from ..registry import resolve
from ._figure import log_error_bars, loop_closes_note, notes_below_legend

__all__ = ["plot_phase_diagram", "plot_hysteresis", "plot_stats", "plot_slowdown", "plot_sweep"]

_SYMBOLS = {"alpha": r"$\alpha$", "alpha1": r"$\alpha_1$", "beta": r"$\beta$", "rho": r"$\rho$"}
_REGIME_COLOURS = {
    -1: ("not computed", "#ffffff"),
    0: ("intermittent", "#4c72b0"),
    1: ("continuous", "#dd8452"),
    2: ("bistable", "#8c2d8c"),
    3: ("inverted", "#999999"),
}


def _measurement(ds, expected: str) -> None:
    m = ds.attrs.get("measurement")
    if m != expected:
        raise ParameterError(f"this figure needs a '{expected}' sweep, the results are of '{m}'")


def _reduce(ds, keep: tuple[str, ...]):
    """Drop grid dimensions of length 1 outside ``keep``; refuse others (say which to select)."""
    extra = [d for d in ds["done"].dims if d not in keep]
    for d in extra:
        if ds.sizes[d] == 1:
            ds = ds.isel({d: 0})
        else:
            raise ParameterError(
                f"the results have {ds.sizes[d]} values of {d!r}: select one first, e.g. ds.isel({d}=0)"
            )
    return ds


def _noise_values(ds) -> np.ndarray:
    return np.atleast_1d(ds["noise"].values) if "noise" in ds.coords else np.array([0.0])


def _by_noise(ds, name: str):
    """``(noise values, 2-D array [noise, ...])`` of a variable, with a length-1 noise axis if noise is fixed."""
    da = ds[name]
    if "noise" in da.dims:
        da = da.transpose("noise", ...)
        return _noise_values(ds), np.asarray(da.values)
    return _noise_values(ds), np.asarray(da.values)[None, ...]


def _noise_label(d0: float) -> str:
    return "$D_0 = 0$" if d0 == 0 else f"$D_0 = {_sci(d0)}$"


def _sci(x: float) -> str:
    if x == 0:
        return "0"
    e = math.floor(math.log10(abs(x)))
    m = x / 10**e
    return f"10^{{{e}}}" if abs(m - 1) < 1e-9 else f"{m:.3g} \\times 10^{{{e}}}"


def _edges(x: np.ndarray) -> np.ndarray:
    """Cell edges halfway between sorted centres (the outer cells as wide as their neighbours)."""
    if x.size == 1:
        w = abs(x[0]) * 0.05 or 1.0
        return np.array([x[0] - w, x[0] + w])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[x[0] - (mid[0] - x[0])], mid, [x[-1] + (x[-1] - mid[-1])]])


def _figure(axes, n: int, size: tuple[float, float], grid: tuple[int, int] | None = None, **kw):
    """A new figure of ``n`` axes (``grid`` rows and columns, default one row), or the given ``axes``."""
    if axes is None:
        fig = Figure(figsize=size, layout="constrained")
        rows, cols = grid or (1, n)
        return fig, list(np.ravel(fig.subplots(rows, cols, **kw))) if n > 1 else [fig.add_subplot()]
    axs = [axes] if isinstance(axes, Axes) else list(np.ravel(axes))
    if len(axs) != n or not all(isinstance(a, Axes) for a in axs):
        raise ParameterError(f"this figure needs {n} matplotlib Axes")
    return axs[0].get_figure(), axs


# ======================================================================= phase diagram
def plot_phase_diagram(ds, axes=None) -> Figure:
    """Phase diagram of a ``regime`` sweep in the ``(omega, D0)`` plane.

    Left: the regime at every point (cells between neighbouring points): intermittent
    (runs from stick and from the steady state both stop), continuous (both flow),
    bistable (from stick it stops, from the steady state it flows). Middle: the
    same points near the coexistence window, ``omega`` measured from the Hopf point
    ``omega_H`` (from the results' attributes when the sweep placed points there).
    Right: ``<tau_D>`` of the runs from stick against ``omega``, one line per ``D0``.

    Parameters
    ----------
    ds : xarray.Dataset
        Results of a ``regime`` sweep with an ``omega`` axis (and optionally ``noise``).
    axes : sequence of 3 Axes, optional
        Drawn into; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.

    Raises
    ------
    ParameterError
        If ``ds`` is not a ``regime`` sweep with an ``omega`` axis.

    Examples
    --------
    >>> from drumflow.sweep import load_sweep
    >>> ds, cfg = load_sweep("sweep.nc")  # doctest: +SKIP
    >>> fig = plot_phase_diagram(ds)  # doctest: +SKIP
    >>> fig.savefig("sweep.png")  # doctest: +SKIP

    (Skipped: the results come from a sweep on a Dask cluster, :func:`drumflow.sweep.run_sweep`.)
    """
    _measurement(ds, "regime")
    if "omega" not in ds["done"].dims:
        raise ParameterError("the phase diagram needs an omega axis in the results")
    ds = _reduce(ds, ("noise", "omega"))
    if axes is None:
        # the map on its own row, the zoom and <tau_D> below: a layout that fits a text column
        fig = Figure(figsize=(9.0, 8.6), layout="constrained")
        m = fig.subplot_mosaic([["a", "a"], ["b", "c"]], height_ratios=[1.0, 1.0])
        ax0, ax1, ax2 = m["a"], m["b"], m["c"]
    else:
        fig, (ax0, ax1, ax2) = _figure(axes, 3, (9.0, 8.6))
    omega = np.asarray(ds["omega"].values, dtype=float)
    noises, reg = _by_noise(ds, "regime")
    reg = reg.astype(int)
    codes = sorted(_REGIME_COLOURS)
    cmap = ListedColormap([_REGIME_COLOURS[c][1] for c in codes])
    norm = BoundaryNorm(np.arange(codes[0] - 0.5, codes[-1] + 1.0), cmap.N)
    rows = np.arange(noises.size)
    scale = 1e4

    # (a) the whole range: cells, the noise as rows (0 has no place on a log axis)
    ax0.pcolormesh(_edges(omega) * scale, _edges(rows.astype(float)), reg, cmap=cmap, norm=norm, shading="flat")
    # the computed points: a cell's edges are only halfway to the next point, not a measured boundary
    done = np.asarray(_by_noise(ds, "done")[1], dtype=bool) if "done" in ds else np.ones(reg.shape, bool)
    gx, gy = np.meshgrid(omega * scale, rows.astype(float))
    ax0.plot(gx[done], gy[done], "o", ms=2.5, color="k", ls="none", label="computed point")
    ax0.set_yticks(rows, [_noise_label(d) for d in noises])
    ax0.set_xlabel(r"$\omega\ [10^{-4}]$")
    ax0.set_ylabel("noise $D_0$")
    ax0.set_title("(a) regime in the $(\\omega, D_0)$ plane\n(each cell: its computed point, the dot)", fontsize=10)
    wh = ds.attrs.get("omega_hopf")
    we = ds.attrs.get("omega_cycle_end")
    for w, ls in ((wh, ":"), (we, "--")):
        if w is not None:
            ax0.axvline(float(w) * scale, color="k", ls=ls, lw=0.8)
    present = sorted(set(np.unique(reg).tolist()))
    handles = [
        Patch(facecolor=_REGIME_COLOURS[c][1], edgecolor="k", lw=0.5, label=_REGIME_COLOURS[c][0]) for c in present
    ]
    handles.append(Line2D([], [], color="k", marker="o", ms=2.5, ls="none", label="computed point"))
    if wh is not None:
        handles.append(Line2D([], [], color="k", ls=":", lw=0.8, label=r"Hopf point $\omega_H$"))
    if we is not None:
        handles.append(Line2D([], [], color="k", ls="--", lw=0.8, label=r"end of stick-slip ($D_0=0$)"))
    if wh is not None and we is not None:
        handles.append(
            Line2D([], [], ls="none", label=rf"($\omega_H$, end: ${_sci(float(we) - float(wh))}$ apart, see (b))")
        )
    # below the map: inside it would hide cells
    ax0.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, fontsize=8, frameon=False)

    # (b) zoom: the coexistence window is ~1e-3 of the range, invisible in (a)
    if wh is not None and we is not None:
        lo, hi = float(wh), float(we)
        ref, ref_name = lo, r"\omega_H"
    else:
        change = np.flatnonzero(np.any(np.diff(reg, axis=1) != 0, axis=0))
        if change.size:
            lo, hi = omega[change.min()], omega[min(change.max() + 1, omega.size - 1)]
        else:
            lo, hi = omega[0], omega[-1]
        ref, ref_name = lo, r"\omega_0"
    pad = 0.6 * (hi - lo) if hi > lo else 0.05 * abs(lo)
    sel = (omega >= lo - pad) & (omega <= hi + pad)
    unit = 10 ** math.floor(math.log10(max(hi - lo, 1e-300) if hi > lo else abs(lo) * 1e-3))
    for j, code in enumerate(codes):
        for i in rows:
            m = sel & (reg[i] == code)
            if m.any():
                ax1.scatter((omega[m] - ref) / unit, np.full(m.sum(), i), s=70, marker="s", color=_REGIME_COLOURS[code][1],
                            edgecolor="k", lw=0.4, zorder=3)  # fmt: skip
        del j
    if wh is not None:
        ax1.axvline(0.0, color="k", ls=":", lw=0.8)
    if we is not None:
        ax1.axvline((float(we) - ref) / unit, color="k", ls="--", lw=0.8)
    ax1.set_xlim((lo - pad - ref) / unit, (hi + pad - ref) / unit)
    ax1.set_ylim(-0.5, noises.size - 0.5)
    ax1.set_yticks(rows, [_noise_label(d) for d in noises])
    ax1.set_xlabel(rf"$(\omega - {ref_name})\ [{_sci(unit)}]$")
    ax1.set_title(f"(b) coexistence window ({int(sel.sum())} $\\omega$ points)")
    ax1.grid(axis="x", alpha=0.3)
    if wh is not None and we is not None:
        ax1.annotate(
            r"$\omega_H$",
            (0.0, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(2, -2),
            textcoords="offset points",
            ha="left",
            va="top",
            fontsize=8,
        )
        ax1.annotate(
            "end of\nstick-slip",
            ((float(we) - ref) / unit, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(2, -2),
            textcoords="offset points",
            ha="left",
            va="top",
            fontsize=8,
        )
    if not sel.any():
        ax1.text(
            0.5,
            0.5,
            "no grid point in this window:\nrerun with --omega-window N",
            transform=ax1.transAxes,
            ha="center",
            va="center",
            fontsize=9,
            color="0.3",
            bbox={"fc": "white", "ec": "0.6", "boxstyle": "round"},
        )

    # (c) <tau_D> from stick
    _, tau = _by_noise(ds, "tau_D_mean")
    for i, d0 in enumerate(noises):
        ok = np.isfinite(tau[i])
        if ok.any():
            ax2.plot(omega[ok] * scale, tau[i][ok], "o-", ms=3, lw=1, label=_noise_label(d0))
    for w, ls in ((wh, ":"), (we, "--")):
        if w is not None:
            ax2.axvline(float(w) * scale, color="k", ls=ls, lw=0.8)
    ax2.set_yscale("log")
    ax2.set_xlabel(r"$\omega\ [10^{-4}]$")
    ax2.set_ylabel(r"$\langle \tau_D \rangle$ (runs from stick)")
    ax2.set_title(r"(c) mean $\tau_D$")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3, which="both")
    fig.suptitle(
        f"drumflow regime sweep: {omega.size} $\\omega$ x {noises.size} $D_0$, "
        f"{int(ds['done'].sum())} points (seed {ds.attrs.get('seed')})",
        fontsize=10,
    )
    return fig


# ======================================================================= hysteresis
def plot_hysteresis(ds, ax: Axes | None = None) -> Figure:
    """``omega_+`` and ``omega_-`` of a ``ramp`` sweep against the ramp rate (log axis), one colour per noise.

    Markers are the means over the ramps of a point (start offsets spread over an
    avalanche period, and noise seeds); bars span their smallest to largest value.
    The paper's values (:data:`drumflow.paper.OMEGA_PLUS`, :data:`~drumflow.paper.OMEGA_MINUS`;
    its rate is not given) and, when recorded, the Hopf point and the end of stick-slip at
    fixed ``omega`` are drawn for reference (their distance is stated: on this scale they
    are one line). Points where ``omega_- > omega_+`` (strong noise) are circled, and a
    note under the legend says what that means.

    Parameters
    ----------
    ds : xarray.Dataset
        Results of a sweep (:func:`drumflow.sweep.run_sweep` or :func:`drumflow.sweep.load_sweep`).
    ax : matplotlib.axes.Axes, optional
        Drawn into; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    ParameterError
        If ``ds`` is not the results of a sweep of that measurement, or lacks the axis drawn.

    Examples
    --------
    >>> from drumflow.sweep import load_sweep
    >>> ds, cfg = load_sweep("sweep.nc")  # doctest: +SKIP
    >>> fig = plot_hysteresis(ds)  # doctest: +SKIP
    >>> fig.savefig("sweep.png")  # doctest: +SKIP

    (Skipped: the results come from a sweep on a Dask cluster, :func:`drumflow.sweep.run_sweep`.)
    """
    _measurement(ds, "ramp")
    if "rate" not in ds["done"].dims:
        raise ParameterError("the hysteresis figure needs a rate axis in the results")
    ds = _reduce(ds, ("noise", "rate"))
    fig, (ax,) = _figure(ax, 1, (10.5, 5.4))
    rate = np.asarray(ds["rate"].values, dtype=float)
    noises, _ = _by_noise(ds, "omega_plus_mean")
    colours = [f"C{i % 10}" for i in range(noises.size)]
    for name, marker, ls in (("omega_plus", "^", "-"), ("omega_minus", "v", "--")):
        _, mean = _by_noise(ds, f"{name}_mean")
        _, lo = _by_noise(ds, f"{name}_min")
        _, hi = _by_noise(ds, f"{name}_max")
        for i in range(noises.size):
            ok = np.isfinite(mean[i])
            if not ok.any():
                continue
            err = np.vstack([mean[i][ok] - lo[i][ok], hi[i][ok] - mean[i][ok]]) * 1e4
            ax.errorbar(rate[ok], mean[i][ok] * 1e4, yerr=err, color=colours[i], marker=marker, ls=ls, ms=5, lw=1,
                        capsize=2)  # fmt: skip
    # omega_- > omega_+ (strong noise): circled and explained
    _, mp = _by_noise(ds, "omega_plus_mean")
    _, mm = _by_noise(ds, "omega_minus_mean")
    with np.errstate(invalid="ignore"):
        closes = np.isfinite(mp) & np.isfinite(mm) & (mm > mp)
    for i in range(noises.size):
        if closes[i].any():
            ax.plot(rate[closes[i]], mm[i][closes[i]] * 1e4, "o", ms=13, mfc="none", mec="C3", mew=1.2, zorder=5)
    ax.axhline(paper.OMEGA_PLUS * 1e4, color="0.4", lw=0.8, ls="-.")
    ax.axhline(paper.OMEGA_MINUS * 1e4, color="0.4", lw=0.8, ls=(0, (1, 3)))
    wh, we = ds.attrs.get("omega_hopf"), ds.attrs.get("omega_cycle_end")
    ref = []
    if wh is not None:
        ax.axhline(float(wh) * 1e4, color="k", lw=0.6, ls=":")
        ref.append(Line2D([], [], color="k", lw=0.6, ls=":", label=r"Hopf point $\omega_H$"))
    if we is not None:
        ax.axhline(float(we) * 1e4, color="k", lw=0.6, ls="--")
        ref.append(Line2D([], [], color="k", lw=0.6, ls="--", label=r"end of stick-slip, fixed $\omega$"))
    ax.set_xscale("log")
    ax.set_xlabel(r"ramp rate $|d\omega/dt|$")
    ax.set_ylabel(r"$\omega\ [10^{-4}]$")
    ax.set_title(r"hysteresis: $\omega_+$ (up, $\blacktriangle$) and $\omega_-$ (down, $\blacktriangledown$)")
    handles = [Line2D([], [], color=colours[i], marker="o", lw=1, label=_noise_label(d)) for i, d in enumerate(noises)]
    handles += [
        Line2D([], [], color="k", marker="^", ls="-", lw=1, label=r"$\omega_+$"),
        Line2D([], [], color="k", marker="v", ls="--", lw=1, label=r"$\omega_-$"),
        Line2D([], [], color="0.4", lw=0.8, ls="-.", label=rf"paper $\omega_+ = {_sci(paper.OMEGA_PLUS)}$"),
        Line2D([], [], color="0.4", lw=0.8, ls=(0, (1, 3)), label=rf"paper $\omega_- = {_sci(paper.OMEGA_MINUS)}$"),
        *ref,
    ]
    if closes.any():
        handles.append(
            Line2D(
                [],
                [],
                marker="o",
                ms=9,
                mfc="none",
                mec="C3",
                mew=1.2,
                ls="none",
                label=r"$\omega_- > \omega_+$: see below",
            )
        )
    leg = ax.legend(handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.grid(alpha=0.3, which="both")
    n = np.asarray(ds["n_ramps"].values, float) if "n_ramps" in ds else np.array([np.nan])
    n_txt = (
        f"{int(np.nanmin(n))}"
        if np.isfinite(n).any() and np.nanmin(n) == np.nanmax(n)
        else (f"{int(np.nanmin(n))}-{int(np.nanmax(n))}" if np.isfinite(n).any() else "the")
    )
    notes = [f"Markers: mean over {n_txt} ramps per point\n(start offsets x noise seeds); bars: min to max."]
    if wh is not None and we is not None:
        notes.append(
            f"Hopf point and end of stick-slip: ${_sci(float(we) - float(wh))}$\napart, one line on this scale."
        )
    never = [d for i, d in enumerate(noises) if not np.isfinite(mp[i]).any()]
    if never:
        notes.append(
            ", ".join(_noise_label(d) for d in never) + ": the flow never\nbecame continuous (no $\\omega_\\pm$)."
        )
    if closes.any():
        notes.append(
            loop_closes_note(
                ", ".join("0" if d == 0 else f"${_sci(d)}$" for i, d in enumerate(noises) if closes[i].any())
            )
        )
    notes_below_legend(ax, leg, notes, gap=6)
    return fig


# ======================================================================= stats, slowdown
def plot_stats(ds, axes=None) -> Figure:
    """Mean ``tau_A..tau_D`` of a ``stats`` sweep against ``omega`` (log scale), one line style per noise.

    Parameters
    ----------
    ds : xarray.Dataset
        Results of a sweep (:func:`drumflow.sweep.run_sweep` or :func:`drumflow.sweep.load_sweep`).
    axes : sequence of 4 Axes, optional
        One per phase; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    ParameterError
        If ``ds`` is not the results of a sweep of that measurement, or lacks the axis drawn.

    Examples
    --------
    >>> from drumflow.sweep import load_sweep
    >>> ds, cfg = load_sweep("sweep.nc")  # doctest: +SKIP
    >>> fig = plot_stats(ds)  # doctest: +SKIP
    >>> fig.savefig("sweep.png")  # doctest: +SKIP

    (Skipped: the results come from a sweep on a Dask cluster, :func:`drumflow.sweep.run_sweep`.)
    """
    _measurement(ds, "stats")
    if "omega" not in ds["done"].dims:
        raise ParameterError("this figure needs an omega axis in the results")
    ds = _reduce(ds, ("noise", "omega"))
    fig, axs = _figure(axes, 4, (9.0, 6.6), grid=(2, 2), sharex=True)
    omega = np.asarray(ds["omega"].values, dtype=float)
    for ax, p in zip(axs, ("tau_A", "tau_B", "tau_C", "tau_D"), strict=True):
        noises, mean = _by_noise(ds, f"{p}_mean")
        _, std = _by_noise(ds, f"{p}_std")
        finite = mean[np.isfinite(mean) & (mean > 0)]
        logy = bool(finite.size and finite.max() > 10 * finite.min())  # log only where tau spans decades
        for i, d0 in enumerate(noises):
            ok = np.isfinite(mean[i])
            if ok.any():
                # one marker and line style per noise, open and larger first: curves that
                # coincide (D0 = 0 and weak noise) stay visible under one another
                ax.errorbar(
                    omega[ok] * 1e4,
                    mean[i][ok],
                    # on a log axis, mean ÷× the lognormal factor: mean - std can be below 0
                    yerr=np.nan_to_num(log_error_bars(mean[i][ok], std[i][ok]) if logy else std[i][ok]),
                    marker="osD^v<>"[i % 7],
                    ms=max(3.0, 8.0 - 1.5 * i),
                    mfc="none",
                    lw=1,
                    ls=("-", "--", "-.", ":")[i % 4],
                    capsize=2,
                    label=_noise_label(d0),
                )
        if logy:
            ax.set_yscale("log")
        spec = ax.get_subplotspec()
        if spec is None or spec.is_last_row():
            ax.set_xlabel(r"$\omega\ [10^{-4}]$")
        if spec is None or spec.is_first_col():
            ax.set_ylabel("time")
        ax.set_title(rf"$\langle \tau_{p[-1]} \rangle \pm$ std")
        ax.grid(alpha=0.3, which="both")
    axs[0].legend(fontsize=8)
    n = ds["n_avalanches"].values
    fig.suptitle(
        f"drumflow stats sweep: phase durations against $\\omega$ ({int(np.nansum(n))} avalanches, "
        f"seed {ds.attrs.get('seed')})",
        fontsize=10,
    )
    return fig


def plot_slowdown(ds, ax: Axes | None = None) -> Figure:
    """``omega_c`` of a ``slowdown`` sweep against its one gridded parameter.

    Parameters
    ----------
    ds : xarray.Dataset
        Results of a sweep (:func:`drumflow.sweep.run_sweep` or :func:`drumflow.sweep.load_sweep`).
    ax : matplotlib.axes.Axes, optional
        Drawn into; a new figure if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    ParameterError
        If ``ds`` is not the results of a sweep of that measurement, or lacks the axis drawn.

    Examples
    --------
    >>> from drumflow.sweep import load_sweep
    >>> ds, cfg = load_sweep("sweep.nc")  # doctest: +SKIP
    >>> fig = plot_slowdown(ds)  # doctest: +SKIP
    >>> fig.savefig("sweep.png")  # doctest: +SKIP

    (Skipped: the results come from a sweep on a Dask cluster, :func:`drumflow.sweep.run_sweep`.)
    """
    _measurement(ds, "slowdown")
    dims = [d for d in ds["done"].dims if ds.sizes[d] > 1] or list(ds["done"].dims)
    if len(dims) != 1:
        raise ParameterError(f"this figure needs one gridded parameter, the results have {dims}")
    d = dims[0]
    ds = _reduce(ds, (d,))
    fig, (ax,) = _figure(ax, 1, (6.0, 4.2))
    ax.plot(ds[d].values, ds["omega_c"].values, "o-")
    ax.set_xlabel(_SYMBOLS.get(d, d))
    ax.set_ylabel(r"$\omega_c$")
    ax.set_title(r"end of the intermittent regime $\omega_c$ ($D_0 = 0$)")
    ax.grid(alpha=0.3)
    return fig


def plot_sweep(ds) -> Figure:
    """The figure of the results' measurement: its ``plot`` (:class:`drumflow.sweep.Measurement`).

    Parameters
    ----------
    ds : xarray.Dataset
        Results of a sweep (:func:`drumflow.sweep.run_sweep` or :func:`drumflow.sweep.load_sweep`).

    Returns
    -------
    matplotlib.figure.Figure
        The measurement's figure, e.g. :func:`plot_phase_diagram` (``regime``),
        :func:`plot_hysteresis` (``ramp``), :func:`plot_stats` (``stats``), :func:`plot_slowdown`
        (``slowdown``), :func:`drumflow.plotting.spatial.plot_spatial_sweep` (``spatial``).

    Raises
    ------
    ParameterError
        If ``ds`` is not the results of a registered measurement's sweep.

    Examples
    --------
    >>> from drumflow.sweep import load_sweep
    >>> ds, cfg = load_sweep("sweep.nc")  # doctest: +SKIP
    >>> fig = plot_sweep(ds)  # doctest: +SKIP
    >>> fig.savefig("sweep.png")  # doctest: +SKIP

    (Skipped: the results come from a sweep on a Dask cluster, :func:`drumflow.sweep.run_sweep`.)
    """
    from ..sweep.measurements import get_measurement  # imported late: plotting needs no sweep engine

    m = ds.attrs.get("measurement")
    try:
        spec = get_measurement(m)
    except ParameterError:
        raise ParameterError(f"not a drumflow sweep result (measurement {m!r})") from None
    return resolve(spec.plot)(ds)
