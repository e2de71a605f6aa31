"""``drumflow spatial figures``: the spatial drum's figures and their numbers, in one directory.

``kymograph.png``
    ``v(x, t)`` of a noisy run (``N = 16``, ``omega = 3e-4``, ``D0 = 1e-8``).
``profiles.png``
    Steady surfaces at several ``omega`` (``N = 8``, ``D0 = 0``) with the mass-balance prediction.
``sizes_omega_*.png``
    Size distributions at several ``N`` (noisy), with the power law fitted above ``x_min``.
``omega_c.png``
    ``omega_c`` against ``N`` (runs that stop 5 and 50 times) and the up-down ramp's ``omega_+-``.
``rest_fraction.png``
    The whole surface's time at rest and rate of full stops against ``omega`` after a transient
    (``N = 8, 16, 32``, :func:`drumflow.spatial.transition.rest_omega_c`), and along slow up-down
    ramps (``N = 8, 16``, :func:`drumflow.spatial.transition.rest_fraction_along_ramp`).
``attractors.png``
    The noise-free cycles of the rest map at ``N = 3`` and ``4`` (``omega = 3e-4``) from the flat,
    perturbed and random starts, with their basins, and the mirror-symmetric cycle's growth per
    avalanche against ``omega`` (:mod:`drumflow.spatial.attractors`).
``results.json``
    The numbers: the tail analysis (:func:`drumflow.spatial.sizes.size_tail`), ``omega_c`` and
    the ramps (:mod:`drumflow.spatial.transition`), the profiles' angles, the attractors.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..model import DrumModel
from .clusters import wall_to_wall
from .model import SpatialModel
from .simulate import simulate_spatial
from .sizes import size_tail
from .steady import steady_profile
from .transition import rest_fraction_along_ramp, rest_omega_c, spatial_omega_c, spatial_ramp

__all__ = ["make_figures", "rest_scans", "OMEGA_C_0D", "REST_SCANS", "REST_RAMPS"]

#: Independent chains of the size runs (their avalanches shared among them).
SIZE_CHAINS = 20
#: Episodes each size chain runs before it records: from the flat start the drive's noise keeps the
#: surface mirror-symmetric until round-off breaks the symmetry, within about 10 episodes at N = 64
#: (``docs/spatial.md``, Avalanches as space-time clusters).
SIZE_BURN_IN = 20

#: ``drumflow.analysis.slowdown.omega_c()`` at the paper's parameters.
OMEGA_C_0D = 4.7412266e-4


#: The time-at-rest scans of ``docs/spatial.md``: ``N -> (drives, starts)``, window ``[5e4, 1.5e5]``.
REST_SCANS = {
    8: ((8e-4, 1e-3, 1.2e-3, 1.3e-3, 1.4e-3, 1.5e-3, 1.6e-3, 1.7e-3, 1.8e-3, 2e-3), 3),
    16: (
        (4e-4, 5e-4, 6e-4, 7e-4, 8e-4, 9e-4, 1e-3, 1.1e-3, 1.2e-3, 1.3e-3, 1.4e-3, 1.5e-3, 1.6e-3, 1.7e-3, 1.8e-3),
        2,
    ),
    32: ((3e-4, 4e-4, 5e-4, 6e-4, 7e-4, 8e-4, 9e-4, 1e-3, 1.2e-3, 1.4e-3, 1.6e-3, 1.8e-3), 1),
}
#: The drives at which the mirror-symmetric cycle's stability is measured (``attractors.png``).
ATTRACTOR_OMEGAS = (5e-5, 1e-4, 2e-4, 3e-4, 4e-4, 4.5e-4)
#: The slow up-down ramps: ``N -> (rate, omega_low, omega_high, offset, window)``.
REST_RAMPS = {8: (2.5e-10, 1.3e-3, 1.8e-3, 5e4, 5e4), 16: (4e-10, 1.2e-3, 2.0e-3, 5e4, 5e4)}


def rest_scans(cells=(8, 16, 32), ramps=(8, 16), log: Callable[[str], None] | None = None) -> tuple[dict, dict]:
    """The scans and ramps of :data:`REST_SCANS` and :data:`REST_RAMPS`: ``({N: RestOmegaC}, {N: RampRest})``."""
    say = log or (lambda s: None)
    t0 = time.perf_counter()
    scans, rps = {}, {}
    for n in cells:
        ws, k = REST_SCANS[n]
        scans[n] = rest_omega_c(SpatialModel(cells=n), ws, t_transient=5e4, t_window=1e5, starts=k)
        say(f"rest N = {n}: stops up to {scans[n].lo:.4g} ({time.perf_counter() - t0:.0f} s)")
    for n in ramps:
        rate, lo, hi, off, win = REST_RAMPS[n]
        rps[n] = rest_fraction_along_ramp(SpatialModel(cells=n), rate, lo, hi, window=win, offset=off)
        say(f"ramp N = {n}: last stop up {rps[n].omega_plus:.5g}, first down {rps[n].omega_minus:.5g}")
    return scans, rps


def rest_figure(scans: dict, ramps: dict):
    """``rest_fraction.png`` from the output of :func:`rest_scans`."""
    from ..plotting.spatial import rest_fraction_vs_omega

    return rest_fraction_vs_omega(
        {f"N = {n}": r.table for n, r in scans.items()},
        ramps={f"N = {n}": r.table for n, r in ramps.items()},
        omega_c_0d=OMEGA_C_0D,
    )


def _rest_numbers(scans: dict, ramps: dict) -> dict:
    out = {}
    for n, r in scans.items():
        out[f"N={n}"] = {"lo": r.lo, "hi": r.hi, "lo_all": r.lo_all, "monotone": r.monotone,
                         "table": r.table.to_dict(orient="list")}  # fmt: skip
    for n, r in ramps.items():
        out[f"ramp N={n}"] = {"rate": r.rate, "omega_plus": r.omega_plus, "omega_minus": r.omega_minus,
                              "dplus": r.dplus, "dminus": r.dminus, "width": r.width}  # fmt: skip
    return out


def _save(fig, path: Path, written: list) -> None:
    from ..io import save_figure

    save_figure(fig, path, dpi=130)
    written.append(str(path))


def make_figures(
    out_dir,
    *,
    avalanches: int = 1000,
    seed: int = 1,
    quick: bool = False,
    log: Callable[[str], None] | None = None,
) -> dict:
    """Compute and write the figures and ``results.json`` into ``out_dir``; returns the numbers."""
    from ..io import to_jsonable
    from ..plotting.spatial import (
        avalanche_ends,
        burst_count,
        kymograph,
        omega_c_vs_cells,
        profiles,
        size_distributions,
    )

    say = log or (lambda s: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = DrumModel()
    written: list[str] = []
    res: dict = {"seed": seed, "avalanches": avalanches, "quick": quick}
    t0 = time.perf_counter()

    # ---------------------------------------------------------------- kymograph
    run = simulate_spatial(SpatialModel(cells=16), omega=3e-4, noise=1e-8, t_end=2500.0, seed=seed, sample_every=1.0)
    # the title counts the bursts in view and the avalanches that end in view (the table's rows whose
    # t_B + duration falls within the samples): bursts joined by creep are one avalanche
    _save(
        kymograph(
            run.profiles,
            title=r"v(x, t): N = 16, $\omega$ = 3e-4, $D_0$ = 1e-8 (bursts joined by creep are one avalanche)",
            avalanches=run.avalanches,
            clusters=run.clusters,
        ),
        out / "kymograph.png",
        written,
    )
    res["kymograph"] = {
        "bursts": burst_count(run.profiles),
        "avalanches_ended": int(avalanche_ends(run.avalanches, (0.0, float(run.profiles["t"][-1]))).size),
    }
    say(f"kymograph ({time.perf_counter() - t0:.0f} s)")

    # ---------------------------------------------------------------- steady profiles
    sp8 = SpatialModel(cells=8)
    curves, prof = [], {}
    for w in (4e-3, 5e-3, 6e-3):
        r = simulate_spatial(sp8, omega=w, t_end=1.2e4, stop_on_continuous=False)
        pred = steady_profile(sp8, w)
        th = r.theta_final
        flowing = bool(r.sliding_final.all())
        lab = rf"$\omega$ = {w:.2g}" + ("" if flowing else " (snapshot: walls stick-slip)")
        curves.append({"x": sp8.positions(), "h": r.h_final, "x_if": sp8.interface_positions(), "theta": th,
                       "label": lab, "predicted": pred if flowing else None})  # fmt: skip
        prof[f"{w:g}"] = {
            "all_flowing": flowing,
            "theta_deg": np.degrees(th).tolist(),
            "centre_minus_wall_deg": float(np.degrees(th[len(th) // 2] - th[0])),
            "max_dev_from_prediction_deg": float(np.nanmax(np.abs(np.degrees(th - pred["theta"]))))
            if flowing
            else None,
        }
    res["profiles"] = prof
    _save(profiles(curves, theta_m=model.theta_m, theta_r=model.theta_r), out / "profiles.png", written)
    say(f"profiles ({time.perf_counter() - t0:.0f} s)")

    # ---------------------------------------------------------------- sizes and their tail
    n_av = 300 if quick else avalanches
    cells = (4, 8) if quick else (4, 8, 16)
    # independent chains: one trajectory stays for hundreds of avalanches in one mode of the sizes
    # (N = 4, 1000 avalanches: median 271 with seed 1, 234 with seed 41, for either noisy scheme)
    n_chains = min(SIZE_CHAINS, n_av)
    res["sizes"] = {}
    res["size_chains"] = n_chains
    for w in (3e-4, 4.6e-4):
        tables, tails = {}, {}
        for n in cells:
            # chain 0 is the flat start's own trajectory, which the drive's noise keeps mirror-symmetric until
            # round-off breaks the symmetry: it is left out, and the other chains first run SIZE_BURN_IN episodes
            r = simulate_spatial(
                SpatialModel(cells=n), omega=w, noise=1e-8, avalanches=n_av + n_av // n_chains, seed=seed,
                chains=n_chains + 1, burn_in=SIZE_BURN_IN,
            )  # fmt: skip
            tab = r.avalanche_clusters  # the avalanches: space-time clusters, not rest-to-rest episodes
            tab = tab[tab["chain"].to_numpy() > 0].reset_index(drop=True)
            tab.attrs["interfaces"] = n - 1
            label = f"N = {n}"
            tables[label] = tab
            t = size_tail(tab)
            tails[label] = t.pop("fit")
            t["frac_local"] = float(1.0 - wall_to_wall(tab, n - 1).mean())
            t["regime"] = r.regime
            t["episodes"] = int((r.avalanches["chain"].to_numpy() > 0).sum())
            res["sizes"][f"N={n}, omega={w:g}"] = t
            say(f"sizes N = {n}, omega = {w:g}: {t['scan']['verdict'][:60]}... ({time.perf_counter() - t0:.0f} s)")
        fig = size_distributions(tables, tails=tails)
        fig.suptitle(
            f"avalanches (space-time clusters), omega = {w:g}, D0 = 1e-8 (drive's noise): {n_av} episodes per N "
            f"on {n_chains} chains after {SIZE_BURN_IN} each",
            fontsize=10,
        )
        _save(fig, out / f"sizes_omega_{w:g}.png", written)

    # ---------------------------------------------------------------- omega_c and the ramp against N
    cells = (2, 3, 4, 6) if quick else (2, 3, 4, 6, 8)
    rows = []
    for n in cells:
        sp = SpatialModel(cells=n)
        row: dict = {"cells": n}
        for k in (5, 50):
            w = spatial_omega_c(sp, rel_tol=1e-6, avalanches=k, scan=(2e-4, 4e-3, 14))
            row[f"omega_c_{k}"] = w.omega_c
            row[f"monotone_{k}"] = w.monotone
        wc = row["omega_c_50"]
        rp = spatial_ramp(sp, 1e-8, 0.5 * wc, 1.2 * wc)
        row.update(
            omega_plus=rp.omega_plus,
            omega_minus=rp.omega_minus,
            ramp_straddling=rp.transitions.straddling,
            ramp_longest_before=rp.transitions.longest_before,
        )
        rows.append(row)
        say(f"omega_c N = {n}: {row['omega_c_5']:.6g} / {row['omega_c_50']:.6g} ({time.perf_counter() - t0:.0f} s)")
    import pandas as pd

    table = pd.DataFrame(rows)
    res["omega_c"] = rows
    _save(
        omega_c_vs_cells(
            table[["cells", "omega_c_5", "omega_c_50", "omega_plus", "omega_minus"]], omega_c_0d=OMEGA_C_0D
        ),
        out / "omega_c.png",
        written,
    )

    # ---------------------------------------------------------------- attractors of the noise-free rest map
    from .attractors import survey_attractors, symmetric_stability

    surveys, stab = [], {}
    for n in (3, 4):
        sp = SpatialModel(cells=n)
        surveys.append(survey_attractors(sp, 3e-4, perturbed=2 if quick else 8, random=8 if quick else 32, seed=seed))
        stab[n] = [symmetric_stability(sp, w) for w in ((1e-4, 3e-4) if quick else ATTRACTOR_OMEGAS)]
        say(f"attractors N = {n}: {len(surveys[-1].attractors)} cycles ({time.perf_counter() - t0:.0f} s)")
    res["attractors"] = {
        "surveys": [s_.to_dict() for s_ in surveys],
        "symmetric_cycle": {str(n): [r.to_dict() for r in rows] for n, rows in stab.items()},
    }
    from ..plotting.attractors import attractors_figure

    _save(attractors_figure(surveys, stability=stab, theta_m=model.theta_m, theta_r=model.theta_r),
          out / "attractors.png", written)  # fmt: skip

    # ---------------------------------------------------------------- time at rest against omega
    scans, rps = rest_scans(cells=(8,) if quick else (8, 16, 32), ramps=() if quick else (8, 16), log=say)
    res["rest"] = _rest_numbers(scans, rps)
    _save(rest_figure(scans, rps), out / "rest_fraction.png", written)
    res["figures"] = written
    res["wall_s"] = time.perf_counter() - t0
    (out / "results.json").write_text(json.dumps(to_jsonable(res), indent=1, allow_nan=False))
    return res
