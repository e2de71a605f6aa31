"""Figures of the spatial drum: kymograph of ``v(x, t)``, steady surface profiles, avalanche size distributions."""

from __future__ import annotations

import numpy as np

from ..model import ParameterError
from ._figure import new_figure

__all__ = ["kymograph", "profiles", "size_distributions"]


def kymograph(ds, *, fig=None, t_range=None, title: str | None = None):
    """``v(x, t)`` as an image (time across, position up), with the mean angle below.

    ``ds`` is ``run.profiles`` (:func:`drumflow.spatial.simulate_spatial` with ``sample_every``).
    """
    if ds is None or "v" not in ds:
        raise ParameterError("kymograph needs profiles: run with sample_every")
    if t_range is not None:
        ds = ds.sel(t=slice(*t_range))
    fig = new_figure(fig, (8.0, 5.0))
    ax, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    t = ds["t"].to_numpy()
    x = ds["x_if"].to_numpy()
    L = float(ds["x"].to_numpy()[-1])
    v = ds["v"].to_numpy().T
    vmax = max(float(np.nanmax(v)), 1e-12)
    im = ax.pcolormesh(t, x / L, v, shading="nearest", cmap="magma", vmin=0.0, vmax=vmax, rasterized=True)
    fig.colorbar(im, ax=ax, label="v (flowing-layer velocity)", pad=0.01)
    ax.set_ylabel("position x / L (interface)")
    ax.set_title(title or f"kymograph of v(x, t): {ds.sizes['x']} columns")
    h = ds["h"].to_numpy()
    chord = np.degrees(np.arcsin(np.clip((h[:, 0] - h[:, -1]) / L, -1, 1)))
    th = np.degrees(ds["theta"].to_numpy())
    ax2.fill_between(t, th.min(axis=1), th.max(axis=1), color="0.8", label="min-max of local angles")
    ax2.plot(t, chord, color="C0", lw=1.0, label="mean angle (chord)")
    ax2.set_ylabel("angle (deg)")
    ax2.set_xlabel("t")
    ax2.legend(loc="upper right", fontsize=7, ncols=2)
    ax2.set_xlim(t[0], t[-1])
    return fig


def profiles(curves, *, fig=None, theta_m: float | None = None, theta_r: float | None = None):
    """Steady surface profiles: heights ``h(x)`` (left) and local angles ``theta(x)`` (right).

    ``curves``: a list of dicts with ``x``, ``h``, ``x_if``, ``theta`` and a ``label``; optional
    ``predicted`` (a dict of the same arrays from :func:`drumflow.spatial.steady_profile`) is drawn dashed.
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
        ax2.plot(c["x_if"] / L, np.degrees(c["theta"]), "o-", ms=2.5, color=col, label=c["label"])
        pr = c.get("predicted")
        if pr is not None:
            ax2.plot(pr["x_if"] / L, np.degrees(pr["theta"]), "k--", lw=0.8)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("x / L")
    ax.set_ylabel("(h - straight chord) / L")
    ax.set_title("surface minus its chord: the S")
    for val, name in ((theta_m, "theta_m"), (theta_r, "theta_r")):
        if val is not None:
            ax2.axhline(np.degrees(val), color="0.5", lw=0.7, ls=":")
            ax2.annotate(name, (0.01, np.degrees(val)), fontsize=7, color="0.4", va="bottom")
    ax2.set_xlabel("x / L")
    ax2.set_ylabel("local angle theta (deg)")
    ax2.set_title("local angles (dashed: mass-balance prediction)")
    ax2.legend(fontsize=7)
    return fig


def size_distributions(tables, *, fig=None, column: str = "size", bins: int = 30):
    """Complementary cumulative distributions of avalanche ``size`` (and extent) on log axes.

    ``tables``: a mapping label -> avalanche table (:data:`drumflow.spatial.COLUMNS`).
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
    ax.set_title("size distributions")
    ax.legend(fontsize=7)
    ax2.set_xlabel("extent: fraction of interfaces that slipped")
    ax2.set_ylabel("fraction of avalanches")
    ax2.set_yscale("log")
    ax2.set_title("extent")
    return fig
