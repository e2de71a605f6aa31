"""Figures of the spatial drum: kymograph of ``v(x, t)``, steady surface profiles, avalanche size distributions."""

from __future__ import annotations

import numpy as np

from ..model import ParameterError
from ._figure import log_error_bars, new_figure, place_legend

__all__ = [
    "kymograph",
    "burst_count",
    "avalanche_ends",
    "profiles",
    "size_distributions",
    "plot_spatial_sweep",
    "omega_c_vs_cells",
    "rest_fraction_vs_omega",
]


def burst_count(ds, threshold: float | None = None) -> int:
    """Bursts in the profiles: rises of the largest velocity ``max_x v`` above ``threshold``.

    A burst is counted when ``max_x v`` crosses ``threshold`` upwards (default: the run's
    ``microslip_threshold``, 0.1); the count re-arms once it has fallen below half of it.
    Bursts joined by creep, with some interface sliding between them, belong to one avalanche
    (``docs/spatial.md``), so a window can show more bursts than avalanches.

    Parameters
    ----------
    ds : xarray.Dataset
        The profiles (``run.profiles``), with ``v`` against ``t``.
    threshold : float, optional
        Velocity a burst must exceed.

    Returns
    -------
    int
        The number of bursts that start within the samples.

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> v = np.array([0, 0.5, 0.02, 0.3, 0.0, 0.0, 0.2])[:, None] * np.ones((1, 3))
    >>> burst_count(xr.Dataset({"v": (("t", "x_if"), v)}), threshold=0.1)
    3
    """
    thr = float(threshold if threshold is not None else ds.attrs.get("microslip_threshold", 0.1))
    vmax = np.nanmax(ds["v"].to_numpy(), axis=1)
    n, armed = 0, True
    for x in vmax:
        if armed and x > thr:
            n, armed = n + 1, False
        elif not armed and x < 0.5 * thr:
            armed = True
    return n


def avalanche_ends(avalanches, t_range: tuple[float, float]) -> np.ndarray:
    """End times ``t_B + duration`` of the avalanches that end within ``t_range`` (inclusive), sorted.

    Parameters
    ----------
    avalanches : pandas.DataFrame
        The avalanche table (:data:`drumflow.spatial.COLUMNS`).
    t_range : tuple of float
        The window ``(t0, t1)``.

    Returns
    -------
    numpy.ndarray
        The end times in the window.

    Examples
    --------
    >>> import pandas as pd
    >>> tab = pd.DataFrame({"t_B": [10.0, 500.0, 900.0], "duration": [300.0, 250.0, 400.0]})
    >>> avalanche_ends(tab, (0.0, 1000.0)).tolist()
    [310.0, 750.0]
    """
    t0, t1 = t_range
    end = np.asarray(avalanches["t_B"], float) + np.asarray(avalanches["duration"], float)
    return np.sort(end[np.isfinite(end) & (end >= t0) & (end <= t1)])


def kymograph(ds, *, fig=None, t_range=None, title: str | None = None, avalanches=None, clusters=None):
    """``v(x, t)`` as an image (time across, position up), with the angles below (radians).

    ``ds`` is ``run.profiles`` (:func:`drumflow.spatial.simulate_spatial` with ``sample_every``).
    The title counts the bursts in view (:func:`burst_count`) and, given the avalanche
    table, the avalanches that end in view (:func:`avalanche_ends`, whole surface at rest),
    whose ends are marked in the lower panel. Given the clusters (``run.clusters``), each
    avalanche cluster in view (peak at least the micro-slip threshold) is outlined: its time span
    and the interfaces it reached.

    Parameters
    ----------
    ds : xarray.Dataset
        The profiles ``h``, ``v`` against time (``run.profiles``).
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first); a new one if omitted.
    t_range : tuple of float, optional
        Time window shown (default: all samples).
    title : str, optional
        First line of the title (default: the number of columns); the counts follow on a second line.
    avalanches : pandas.DataFrame, optional
        The run's avalanche table (``run.avalanches``): avalanches ending in view are counted and marked.
    clusters : pandas.DataFrame, optional
        The run's space-time clusters (``run.clusters``, :mod:`drumflow.spatial.clusters`): outlined.

    Returns
    -------
    matplotlib.figure.Figure
        The image, its colour bar and the angles.

    Raises
    ------
    ParameterError
        If ``ds`` holds no profiles (a run without ``sample_every``).

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from drumflow.spatial import SpatialModel, simulate_spatial
    >>> run = simulate_spatial(SpatialModel(cells=4), 3e-4, avalanches=5, sample_every=5.0)
    >>> fig = kymograph(run.profiles, avalanches=run.avalanches)
    >>> len(fig.axes)
    3
    >>> plt.close(fig)
    """
    if ds is None or "v" not in ds:
        raise ParameterError("kymograph needs profiles: run with sample_every")
    if t_range is not None:
        ds = ds.sel(t=slice(*t_range))
    fig = new_figure(fig, (8.0, 5.6))
    ax, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1.2])
    t = ds["t"].to_numpy()
    x = ds["x_if"].to_numpy()
    L = float(ds["x"].to_numpy()[-1])
    v = ds["v"].to_numpy().T
    vmax = max(float(np.nanmax(v)), 1e-12)
    im = ax.pcolormesh(t, x / L, v, shading="nearest", cmap="magma", vmin=0.0, vmax=vmax, rasterized=True)
    fig.colorbar(im, ax=ax, label="v (flowing-layer velocity)", pad=0.01)
    ax.set_ylabel("position x / L (interface)")
    thr = float(ds.attrs.get("microslip_threshold", 0.1))
    counts = f"{burst_count(ds, thr)} bursts (max v > {thr:g})"
    h = ds["h"].to_numpy()
    chord = np.arcsin(np.clip((h[:, 0] - h[:, -1]) / L, -1, 1))
    th = ds["theta"].to_numpy()
    ax2.fill_between(t, th.min(axis=1), th.max(axis=1), color="0.8", label="min-max of the local angles")
    ax2.plot(t, chord, color="C0", lw=1.0, label="mean angle (chord)")
    if avalanches is not None:
        ends = avalanche_ends(avalanches, (float(t[0]), float(t[-1])))
        counts = (
            f"{ends.size} avalanche{'' if ends.size == 1 else 's'} ended in view (whole surface at rest), " + counts
        )
        for k, te in enumerate(ends):
            ax2.axvline(te, color="C3", lw=0.9, ls="--", label="end of an avalanche" if k == 0 else None)
    if clusters is not None and len(clusters):
        from matplotlib.patches import Rectangle

        m = ds.sizes["x_if"]
        c = clusters[(clusters["v_peak"] >= thr) & (clusters["t_B"] <= t[-1])
                     & (clusters["t_B"] + clusters["duration"] >= t[0])]  # fmt: skip
        for k, row in enumerate(c.itertuples()):
            y0, y1 = row.j_first / m, (row.j_last + 1) / m
            ax.add_patch(Rectangle((row.t_B, y0), row.duration, y1 - y0, fill=False, ec="cyan", lw=0.8,
                                   label="avalanche cluster" if k == 0 else None))  # fmt: skip
        counts = f"{len(c)} avalanche cluster{'' if len(c) == 1 else 's'} (outlined), " + counts
    ax.set_title((title or f"kymograph of v(x, t): {ds.sizes['x']} columns") + "\n" + counts, fontsize=10)
    ax2.set_ylabel(r"angle $\theta$ (rad)")
    ax2.set_xlabel("t")
    ax2.set_xlim(t[0], t[-1])
    # below the panels: inside, the legend would cover the band of local angles
    h1, l1 = ax2.get_legend_handles_labels()
    h0, l0 = ax.get_legend_handles_labels()  # the clusters' outline, if drawn
    fig.legend(h1 + h0, l1 + l0, loc="outside lower center", ncols=4, fontsize=8, frameon=False)
    return fig


def profiles(curves, *, fig=None, theta_m: float | None = None, theta_r: float | None = None):
    """Steady surface profiles: heights ``h(x)`` (left) and local angles ``theta(x)`` (right).

    ``curves``: a list of dicts with ``x``, ``h``, ``x_if``, ``theta`` and a ``label``; optional
    ``predicted`` (a dict of the same arrays from :func:`drumflow.spatial.steady_profile`) is drawn dashed.

    Parameters
    ----------
    curves : list of dict
        The profiles, as above.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first); a new one if omitted.
    theta_m, theta_r : float, optional
        Angles drawn as reference lines in the right panel.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels.

    Raises
    ------
    ParameterError
        If ``curves`` is empty.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import numpy as np
    >>> x = np.arange(4.0)
    >>> curve = {"x": x, "h": 1.0 - x, "x_if": x[:-1] + 0.5, "theta": np.full(3, 0.7), "label": "a ramp"}
    >>> fig = profiles([curve], theta_m=0.785, theta_r=0.644)
    >>> len(fig.axes)
    2
    >>> plt.close(fig)
    """
    if not curves:
        raise ParameterError("profiles needs at least one curve")
    fig = new_figure(fig, (9.0, 4.0))
    ax, ax2 = fig.subplots(1, 2)
    for i, c in enumerate(curves):
        col = f"C{i}"
        L = float(c["x"][-1])
        tilt = (c["h"][0] - c["h"][-1]) / L  # the straight chord, removed to show the S
        chord = c["h"][0] - tilt * c["x"] - (c["h"][0] - tilt * c["x"]).mean()
        ax.plot(c["x"] / L, (c["h"] - chord) / L, "o-", ms=2.5, color=col, label=c["label"])
        ax2.plot(c["x_if"] / L, c["theta"], "o-", ms=2.5, color=col, label=c["label"])
        pr = c.get("predicted")
        if pr is not None:
            ax2.plot(pr["x_if"] / L, pr["theta"], "k--", lw=0.8)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("x / L")
    ax.set_ylabel("(h - straight chord) / L")
    ax.set_title("surface minus its chord: the S")
    lo, hi = ax2.get_ylim()
    for val, name in ((theta_m, r"$\theta_m$"), (theta_r, r"$\theta_r$")):
        if val is not None:
            lo, hi = min(lo, val), max(hi, val)
            ax2.axhline(val, color="0.5", lw=0.7, ls=":")
            # beside the axes, at the line's height: inside it would sit on the curves or the frame
            ax2.annotate(
                name,
                (1.0, val),
                xycoords=ax2.get_yaxis_transform(),
                xytext=(3, 0),
                textcoords="offset points",
                fontsize=9,
                color="0.3",
                va="center",
                ha="left",
                annotation_clip=False,
            )
    pad = 0.05 * (hi - lo)
    ax2.set_ylim(lo - pad, hi + pad)
    ax2.set_xlabel("x / L")
    ax2.set_ylabel(r"local angle $\theta$ (rad)")
    ax2.set_title("local angles (dashed: mass-balance prediction)", fontsize=10)
    place_legend(ax2, locs=("lower center", "upper center", "upper right", "upper left"), fontsize=7)
    return fig


def size_distributions(tables, *, fig=None, column: str = "size", bins: int = 30, tails=None):
    """Complementary cumulative distributions of avalanche ``size`` (and extent) on log axes.

    ``tables``: a mapping label -> avalanche table: the space-time clusters
    (:attr:`drumflow.spatial.SpatialRun.avalanche_clusters`) or the episodes
    (:data:`drumflow.spatial.COLUMNS`); both have ``size`` and ``n_slipped``.
    ``tails``: optional mapping label -> :class:`drumflow.analysis.statistics.TailFit` of that
    table's sizes; its power law is drawn dashed from its ``x_min`` (marked).

    Parameters
    ----------
    tables : mapping of str to pandas.DataFrame
        Avalanche tables by label.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first); a new one if omitted.
    column : str
        The column whose distribution is drawn (``size`` or ``extent``).
    bins : int
        Number of logarithmic bins.
    tails : mapping of str to TailFit, optional
        Power-law fits to draw, by label.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels.

    Raises
    ------
    ParameterError
        If ``tables`` is empty.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from drumflow.spatial import SpatialModel, simulate_spatial
    >>> run = simulate_spatial(SpatialModel(cells=4), 3e-4, avalanches=5, sample_every=5.0)
    >>> fig = size_distributions({"N = 4": run.avalanche_clusters})
    >>> len(fig.axes)
    2
    >>> plt.close(fig)
    """
    if not tables:
        raise ParameterError("size_distributions needs at least one table")
    fig = new_figure(fig, (9.0, 4.0))
    ax, ax2 = fig.subplots(1, 2)
    for i, (label, tab) in enumerate(tables.items()):
        x = np.sort(tab[column].to_numpy(dtype=float))
        x = x[np.isfinite(x) & (x > 0)]
        if x.size == 0:
            continue
        ccdf = 1.0 - np.arange(x.size) / x.size
        ax.loglog(x, ccdf, drawstyle="steps-post", color=f"C{i}", label=f"{label} ({x.size})")
        fit = (tails or {}).get(label)
        if fit is not None and np.isfinite(fit.alpha):
            p0 = float(np.mean(x >= fit.xmin))
            xs = np.geomspace(fit.xmin, x[-1], 50)
            ax.loglog(xs, p0 * (xs / fit.xmin) ** (1.0 - fit.alpha), "--", color=f"C{i}", lw=0.9)
            ax.plot([fit.xmin], [p0], "|", color=f"C{i}", ms=10, mew=1.5)
        ext = tab["n_slipped"].to_numpy(dtype=float)
        n_if = max(1.0, float(tab.attrs.get("interfaces", ext.max())))
        ax2.hist(
            ext / n_if,
            bins=np.linspace(0, 1, bins + 1),
            histtype="step",
            color=f"C{i}",
            weights=np.full(ext.size, 1.0 / max(ext.size, 1)),
            label=label,
        )
    ax.set_xlabel(f"avalanche {column} (mass carried across interfaces)")
    ax.set_ylabel("P(size >= s)")
    ax.set_title("size distributions" + (" (dashed: power law above its x_min)" if tails else ""), fontsize=10)
    n_max = max((int(np.sum(np.isfinite(t[column].to_numpy(dtype=float)))) for t in tables.values()), default=1)
    ax.set_ylim(0.4 / max(n_max, 1), 1.6)  # the fitted lines may fall far below the data
    ax.legend(fontsize=7)
    ax2.set_xlabel("extent: fraction of interfaces that slipped")
    ax2.set_ylabel("fraction of avalanches")
    ax2.set_yscale("log")
    ax2.set_title("extent")
    return fig


def plot_spatial_sweep(ds, *, fig=None):
    """A ``spatial`` sweep against ``N``: durations, sizes, extent and local fraction, time sliding.

    One line per ``omega`` (colour) and noise (line style); points whose chunks ended in
    continuous flow are drawn hollow. Other gridded dimensions must have one value.

    Parameters
    ----------
    ds : xarray.Dataset
        Results of a ``spatial`` sweep gridded over ``cells`` (:func:`drumflow.sweep.load_sweep`).
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first); a new one if omitted.

    Returns
    -------
    matplotlib.figure.Figure
        Four panels against ``N``.

    Raises
    ------
    ParameterError
        If ``ds`` is not a ``spatial`` sweep over ``cells``, or another gridded dimension has several values.

    Examples
    --------
    >>> from drumflow.sweep import load_sweep
    >>> ds, cfg = load_sweep("spatial.nc")  # doctest: +SKIP
    >>> fig = plot_spatial_sweep(ds)  # doctest: +SKIP
    >>> len(fig.axes)  # doctest: +SKIP
    4

    (Skipped: the results come from a sweep on a Dask cluster, :func:`drumflow.sweep.run_sweep`.)
    """
    if ds.attrs.get("measurement") != "spatial":
        raise ParameterError(f"this figure needs a 'spatial' sweep, the results are of {ds.attrs.get('measurement')!r}")
    if "cells" not in ds["done"].dims:
        raise ParameterError("this figure needs a grid over cells (--cells 2,4,8,16)")
    for d in ds["done"].dims:
        if d not in ("cells", "omega", "noise"):
            if ds.sizes[d] != 1:
                raise ParameterError(f"the results have {ds.sizes[d]} values of {d!r}: select one first")
            ds = ds.isel({d: 0})
    omegas = ds["omega"].values if "omega" in ds["done"].dims else [float(ds["omega"])]
    noises = ds["noise"].values if "noise" in ds["done"].dims else [float(ds["noise"])]
    fig = new_figure(fig, (10.0, 6.4))
    axs = fig.subplots(2, 2, sharex=True).ravel()
    panels = (
        ("duration", "mean duration (time units)", True),
        ("size", "mean size (mass carried)", True),
        ("extent", "extent (fraction of interfaces)", False),
        ("frac_sliding", "fraction of time sliding", False),
    )
    styles = ("-", "--", "-.", ":")
    n = ds["cells"].values
    for i, w in enumerate(omegas):
        for k, d0 in enumerate(noises):
            sel = {}
            if "omega" in ds["done"].dims:
                sel["omega"] = w
            if "noise" in ds["done"].dims:
                sel["noise"] = d0
            p = ds.sel(sel)
            cont = p["regime"].values != 0
            lab = rf"$\omega$ = {w:.3g}" + (rf", $D_0$ = {d0:.0e}" if len(noises) > 1 else "")
            for ax, (q, ylab, logy) in zip(axs, panels, strict=True):
                if q in ("frac_sliding",):
                    y, e = p[q].values, None
                else:
                    y, e = p[f"{q}_mean"].values, p[f"{q}_std"].values
                    if logy:  # mean ÷× the lognormal's factor: the bar stays above 0 on the log axis
                        e = log_error_bars(y, e)
                col = f"C{i}"
                ax.errorbar(n, y, yerr=e, color=col, ls=styles[k % 4], lw=1.0, capsize=2, label=lab)
                ax.plot(n[~cont], y[~cont], "o", color=col, ms=4)
                ax.plot(n[cont], y[cont], "o", mfc="white", mec=col, ms=5)
                if q == "extent":
                    ax.plot(n, p["frac_local"].values, "s", color=col, ls=styles[k % 4], lw=0.7, ms=3, alpha=0.7)
                ax.set_ylabel(ylab)
                if logy:
                    ax.set_yscale("log")
    axs[2].set_ylim(-0.03, 1.05)
    axs[2].annotate(
        "squares: fraction of avalanches not reaching both walls",
        (0.02, 0.5),
        xycoords="axes fraction",
        fontsize=7,
        color="0.3",
    )
    axs[3].set_ylim(0, 1.05)
    for ax in axs:
        ax.set_xscale("log", base=2)
        ax.set_xticks(n, [str(int(c)) for c in n])
        ax.grid(alpha=0.3, which="both")
    for ax in axs[2:]:
        ax.set_xlabel("columns N")
    axs[0].legend(fontsize=7)
    axs[1].plot([], [], "o", mfc="white", mec="0.3", label="ended in continuous flow")
    axs[1].legend(fontsize=7)
    nav = int(np.nansum(ds["n_avalanches"].values))
    fig.suptitle(
        f"spatial drum sweep: {nav} avalanches, seed {ds.attrs.get('seed')} (error bars: std; on the log axes "
        r"mean $\div\times\, e^{s}$, $s^2 = \ln(1 + \mathrm{std}^2/\mathrm{mean}^2)$)",
        fontsize=10,
    )
    return fig


def omega_c_vs_cells(table, *, fig=None, omega_c_0d: float | None = None):
    """``omega_c`` against ``N`` (:func:`drumflow.spatial.transition.transition_vs_cells`-like table).

    ``table`` has ``cells``, ``omega_c`` columns (several ``omega_c_K`` columns are drawn as
    separate lines), and optionally ``omega_plus`` and ``omega_minus`` of an up-down ramp.

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``cells`` and ``omega_c`` (or ``omega_c_K``), optionally ``omega_plus``, ``omega_minus``.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first); a new one if omitted.
    omega_c_0d : float, optional
        The mean-field ``omega_c``, drawn as a reference line.

    Returns
    -------
    matplotlib.figure.Figure
        One panel.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import pandas as pd
    >>> table = pd.DataFrame({"cells": [2, 4, 8], "omega_c": [4.74e-4, 4.6e-4, 4.5e-4]})
    >>> fig = omega_c_vs_cells(table, omega_c_0d=4.741e-4)
    >>> len(fig.axes)
    1
    >>> plt.close(fig)
    """
    fig = new_figure(fig, (6.8, 4.4))
    ax = fig.subplots()
    n = np.asarray(table["cells"], dtype=float)
    cols = [c for c in table.columns if c.startswith("omega_c") and not c.endswith(("_lo", "_hi"))]
    for i, c in enumerate(cols):
        lab = c.replace("omega_c_", "")
        lab = rf"$\omega_c$ (stops {lab} times)" if lab.isdigit() else r"$\omega_c$"
        ax.plot(n, table[c], "o-", color=f"C{i}", label=lab)
    if "omega_plus" in table:
        ax.plot(n, table["omega_plus"], "^--", color="C3", ms=5, lw=0.8, label=r"ramp $\omega_+$ (up)")
        ax.plot(n, table["omega_minus"], "v--", color="C2", ms=5, lw=0.8, label=r"ramp $\omega_-$ (down)")
    if omega_c_0d is not None:
        ax.plot(n, (n - 1) * omega_c_0d, ":", color="0.5", label=r"$(N - 1)\,\omega_c^{0D}$")
        ax.axhline(omega_c_0d, color="0.7", lw=0.7)
    ax.set_xscale("log", base=2)
    ax.set_xticks(n, [str(int(c)) for c in n])
    top = np.nanmax(np.asarray(table[cols[0]], dtype=float))
    ax.set_ylim(0, 1.35 * top)
    ax.set_xlabel("columns N")
    ax.set_ylabel(r"$\omega$")
    ax.set_title(r"end of the intermittent regime against N ($D_0 = 0$)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="lower right")
    return fig


def rest_fraction_vs_omega(scans, *, ramps=None, fig=None, omega_c_0d: float | None = None, merge: int = 4):
    """Time at rest of the whole surface and rate of full stops against ``omega``, one line per scan.

    ``scans`` maps a label (``"N = 8"``) to a :class:`drumflow.spatial.transition.RestOmegaC` table
    (columns ``omega``, ``rest_mean``, ``rest_min``, ``rest_max``, ``stop_rate``). Drives with no stop in
    the window are drawn as open markers on the bottom axis. ``ramps`` maps a label to a
    :class:`drumflow.spatial.transition.RampRest` table (``omega``, ``leg``, ``rest_fraction``): a third
    panel with the up and down legs, ``merge`` consecutive windows of a leg averaged into one point.

    Parameters
    ----------
    scans : dict of str to pandas.DataFrame
        Per-drive tables.
    ramps : dict of str to pandas.DataFrame, optional
        Windows along up-down ramps.
    fig : matplotlib.figure.Figure, optional
        Figure to draw on (cleared first); a new one if omitted.
    omega_c_0d : float, optional
        The mean-field ``omega_c``, drawn as a vertical line.
    merge : int
        Ramp windows averaged into one point (``>= 1``).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels (three with ``ramps``).

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import pandas as pd
    >>> t = pd.DataFrame({"omega": [1e-3, 2e-3], "rest_mean": [0.1, 0.0], "rest_min": [0.1, 0.0],
    ...                   "rest_max": [0.1, 0.0], "stop_rate": [1e-3, 0.0]})
    >>> fig = rest_fraction_vs_omega({"N = 8": t})
    >>> len(fig.axes)
    2
    >>> plt.close(fig)
    """
    k = 3 if ramps else 2
    fig = new_figure(fig, (4.6 * k, 4.2))
    axes = fig.subplots(1, k)
    floors = {}
    for ax, col, name in (
        (axes[0], "rest_mean", "fraction of time at rest"),
        (axes[1], "stop_rate", "full stops per unit time"),
    ):
        pos = np.concatenate([np.asarray(t[col], float) for t in scans.values()])
        pos = pos[pos > 0]
        floor = 0.3 * pos.min() if pos.size else 1e-6
        floors[col] = floor
        for i, (lab, t) in enumerate(scans.items()):
            w = np.asarray(t["omega"], float)
            y = np.asarray(t[col], float)
            ok = y > 0
            # lines break at the drives without a stop
            ax.plot(w, np.where(ok, y, np.nan), "o-", color=f"C{i}", ms=4, label=lab)
            if col == "rest_mean":
                lo, hi = np.asarray(t["rest_min"], float), np.asarray(t["rest_max"], float)
                ax.vlines(w[ok], np.maximum(lo[ok], floor), hi[ok], color=f"C{i}", lw=1.2)
            ax.plot(w[~ok], np.full((~ok).sum(), floor * 1.35**i), "o", mfc="none", color=f"C{i}", ms=5)
        ax.set_yscale("log")
        ax.set_ylim(0.6 * floor, None)
        ax.axhline(floor, color="0.8", lw=0.6)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
        ax.set_xlabel(r"$\omega$")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3, which="both")
        if omega_c_0d is not None:
            ax.axvline(omega_c_0d, color="0.6", ls=":", lw=0.8, label=r"$\omega_c^{0D}$")
    axes[0].set_title("whole surface at rest (open: none in the window)", fontsize=9)
    axes[1].set_title("rate of full stops", fontsize=9)
    axes[0].legend(fontsize=7, loc="upper right")
    if ramps:
        ax = axes[2]
        for i, (lab, t) in enumerate(ramps.items()):
            for leg, ls, mk in (("up", "-", "^"), ("down", "--", "v")):
                s = t[t["leg"] == leg]
                k = max(1, int(merge))
                m = len(s) // k * k
                w = np.asarray(s["omega"], float)[:m].reshape(-1, k).mean(axis=1)
                y = np.asarray(s["rest_fraction"], float)[:m].reshape(-1, k).mean(axis=1)
                ax.plot(w, np.maximum(y, 1e-6), ls, marker=mk, ms=2.5, lw=0.8, color=f"C{i}", label=f"{lab}, {leg}")
        ax.set_yscale("log")
        ax.set_ylim(5e-7, None)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
        ax.set_xlabel(r"$\omega$")
        ax.set_ylabel("fraction at rest in the window (floor 1e-6)")
        ax.set_title("along slow up-down ramps", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        # where it covers no curve (the legs of the larger N start at the left edge)
        place_legend(
            ax,
            locs=("lower right", "upper right", "center right", "lower left", "upper left"),
            outside="below",
            fontsize=7,
        )
    fig.suptitle(r"end of intermittency: time at rest after a transient ($D_0 = 0$, drum layer)", fontsize=10)
    return fig
