"""The ``stats`` measurement: summaries and histograms of the avalanche table at each ``(omega, D0)``.

Each chunk is ``simulate(model, omega, noise, avalanches=chunk_size, seed=chunk seed)`` from
rest at ``theta_r``, an independent run (its first avalanche has no ``tau_A``,
``docs/model.md``). A point reports means, standard deviations and histograms (fixed,
log-spaced bins) of ``tau_A..tau_D``, the means of ``theta_A`` and ``v_peak``, the
micro-slips and the number of chunks that ended in continuous flow. Noisy chunks run on the
fast path (``method = "fast"``) or the fixed-step Heun scheme (``"heun"``, at ``dt``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...avalanches import PHASES
from ...defaults import DEFAULT_DT
from ...model import ParameterError, check_count, check_finite
from ..grid import MODEL_DIMS
from .base import Measurement, Result, Variable
from .common import check_run_point, combine, fixed_step, mean_std, model_of, moments

__all__ = ["MEASUREMENT", "QUANTITIES"]

#: Quantities whose mean and standard deviation ``stats`` reports.
QUANTITIES: tuple[str, ...] = (*PHASES, "theta_A", "v_peak")


def _edges(opts: Mapping[str, Any]) -> np.ndarray:
    return np.geomspace(opts["hist_min"], opts["hist_max"], int(opts["hist_bins"]) + 1)


def _check(opts: dict[str, Any], given: frozenset[str]) -> dict[str, Any]:
    opts["dt"] = check_finite("dt", opts["dt"], positive=True)
    if opts["method"] not in ("fast", "heun"):
        raise ParameterError(f"method = {opts['method']!r} must be 'fast' or 'heun'")
    opts["microslip_threshold"] = check_finite("microslip_threshold", opts["microslip_threshold"], positive=True)
    if opts["max_slip"] is not None:  # None: simulate's default, max(2e4, 20 / rho)
        opts["max_slip"] = check_finite("max_slip", opts["max_slip"], positive=True)
    opts["hist_bins"] = check_count("hist_bins", opts["hist_bins"], 1, 10_000)
    lo = check_finite("hist_min", opts["hist_min"], positive=True)
    hi = check_finite("hist_max", opts["hist_max"], positive=True)
    if not hi > lo:
        raise ParameterError(f"histogram range [{lo:g}, {hi:g}]: the upper end must exceed the lower")
    opts["hist_min"], opts["hist_max"] = lo, hi
    # a dt given with the fast path would be silently unused: refused (the default dt is not "given")
    if "dt" in given and opts["method"] != "heun":
        raise ParameterError(
            f"dt = {opts['dt']:g} is not used by method {opts['method']!r} (its slip steps are "
            "error-controlled); dt is the step of method 'heun'"
        )
    return opts


def _check_point(coords, opts: Mapping[str, Any], chunk_size: int) -> None:
    # the fast path's slip steps are error-controlled: only the heun scheme runs at the fixed step dt
    check_run_point(coords, opts, chunk_size, dt=opts["dt"] if opts["method"] != "fast" else None)


def _run(coords, chunk: int, n_chunks: int, seed: np.random.SeedSequence, chunk_size: int, opts) -> Result:
    model = model_of(coords, opts)
    omega, noise = float(coords["omega"]), float(coords["noise"])
    if noise > 0 and opts["method"] == "fast":
        from ...fast import simulate_fast

        # one thread: a Dask worker is one core; the chains of a chunk run one after another
        run = simulate_fast(
            model,
            omega=omega,
            noise=noise,
            avalanches=int(chunk_size),
            seed=seed,
            threads=1,
            microslip_threshold=opts["microslip_threshold"],
            max_slip=opts["max_slip"],
        )
    else:
        from ...simulation import simulate  # imported late: the kernels load only where a chunk runs

        run = simulate(
            model,
            omega=omega,
            noise=noise,
            avalanches=int(chunk_size),
            seed=seed,
            microslip_threshold=opts["microslip_threshold"],
            max_slip=opts["max_slip"],
            **fixed_step(noise, opts),
        )
    tab = run.avalanches
    edges = _edges(opts)
    out: Result = {
        "n_avalanches": len(tab),
        "n_microslips": run.n_microslips,
        "continuous": int(run.regime == "continuous"),
        "t_simulated": run.t_final,
        "moments": {q: moments(tab[q].to_numpy(dtype=float)) for q in QUANTITIES},
    }
    hist, under, over = [], [], []
    for p in PHASES:
        x = tab[p].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        hist.append(np.histogram(x, bins=edges)[0].tolist())
        under.append(int((x < edges[0]).sum()))
        over.append(int((x > edges[-1]).sum()))
    out.update(hist=hist, under=under, over=over)
    return out


def _merge(chunks: Sequence[Result], opts) -> Result:
    mom = {q: (0, 0.0, 0.0) for q in QUANTITIES}
    for c in chunks:
        for q in QUANTITIES:
            mom[q] = combine(mom[q], tuple(c["moments"][q]))
    out: Result = {}
    for q in QUANTITIES:
        mean, std = mean_std(mom[q])
        out[f"{q}_mean"], out[f"{q}_std"], out[f"{q}_n"] = mean, std, float(mom[q][0])
    out["hist"] = np.sum([np.asarray(c["hist"], dtype=np.int64) for c in chunks], axis=0).astype(float)
    out["hist_underflow"] = np.sum([c["under"] for c in chunks], axis=0).astype(float)
    out["hist_overflow"] = np.sum([c["over"] for c in chunks], axis=0).astype(float)
    out["n_avalanches"] = float(sum(c["n_avalanches"] for c in chunks))
    out["n_microslips"] = float(sum(c["n_microslips"] for c in chunks))
    out["n_continuous"] = float(sum(c["continuous"] for c in chunks))
    out["n_chunks"] = float(len(chunks))
    out["t_simulated"] = math.fsum(c["t_simulated"] for c in chunks)
    return out


def _variables(opts) -> dict[str, Variable]:
    v: dict[str, Variable] = {}
    for q in QUANTITIES:
        v[f"{q}_mean"] = Variable(attrs={"long_name": f"mean of {q}"})
        v[f"{q}_std"] = Variable(attrs={"long_name": f"standard deviation of {q} (ddof=1)"})
        v[f"{q}_n"] = Variable(attrs={"long_name": f"number of finite {q} values"})
    v["hist"] = Variable(("phase", "bin"), {"long_name": "avalanches per bin of tau (bins: bin_lower..bin_upper)"})
    v["hist_underflow"] = Variable(("phase",), {"long_name": "tau below the lowest bin edge"})
    v["hist_overflow"] = Variable(("phase",), {"long_name": "tau above the highest bin edge"})
    v["n_avalanches"] = Variable(attrs={"long_name": "avalanches (all chunks)"})
    v["n_microslips"] = Variable(attrs={"long_name": "micro-slips with a peak in [1e-3, microslip_threshold)"})
    v["n_continuous"] = Variable(attrs={"long_name": "chunks that ended in continuous flow"})
    v["n_chunks"] = Variable(attrs={"long_name": "chunks (independent runs from rest)"})
    v["t_simulated"] = Variable(attrs={"long_name": "simulated time, all chunks"})
    return v


def _coords(opts) -> dict[str, tuple[str, np.ndarray, dict]]:
    e = _edges(opts)
    return {
        "phase": ("phase", np.array(PHASES), {}),
        "bin": ("bin", np.sqrt(e[:-1] * e[1:]), {"long_name": "geometric bin centre of tau"}),
        "bin_lower": ("bin", e[:-1], {"long_name": "lower bin edge of tau"}),
        "bin_upper": ("bin", e[1:], {"long_name": "upper bin edge of tau"}),
    }


MEASUREMENT = Measurement(
    name="stats",
    uses=(*MODEL_DIMS, "noise", "omega", "replicate"),
    needs=("omega",),
    chunk_size=10_000,  # ~0.2 s of the fast path on one core: scheduling (~1 ms) stays < 1 %
    chunk_unit="avalanches",
    chunks=1,
    deterministic_one_chunk=True,
    defaults={
        "method": "fast",
        "dt": DEFAULT_DT,
        "microslip_threshold": 0.1,
        "max_slip": None,
        "hist_bins": 64,
        "hist_min": 1e-1,
        "hist_max": 1e5,
    },
    run=_run,
    merge=_merge,
    variables=_variables,
    plot="drumflow.plotting.sweep:plot_stats",
    check=_check,
    coords=_coords,
    check_point=_check_point,
)
