"""What a sweep measures at each grid point, one chunk at a time.

A measurement has three parts, all plain functions so that Dask can ship them:

``run(coords, chunk, n_chunks, seed, chunk_size, options) -> dict``
    Chunk ``chunk`` of ``n_chunks`` at one point (one Dask task). ``seed`` is the chunk's
    :class:`numpy.random.SeedSequence` (see :func:`drumflow.sweep.grid.chunk_seed`).
``merge(chunks, options) -> dict``
    Combines the chunk results of one point, *in chunk order*, into the point's
    values. Sums and counts are merged exactly; means and variances with Chan's
    pairwise formula, so the result does not depend on which worker ran what.
``variables(options) -> {name: (extra dims, attrs)}``
    The data variables of the result (the grid's dimensions come first).

Measurements
------------
``stats``
    ``simulate(model, omega, noise, avalanches=chunk_size, seed=chunk seed)``
    from rest at ``theta_r``; means, standard deviations and histograms (fixed,
    log-spaced bins) of ``tau_A..tau_D``, means of ``theta_A`` and ``v_peak``,
    micro-slips and the number of chunks that ended in continuous flow. Each chunk
    is an independent run; its first avalanche has no ``tau_A`` (``docs/model.md``).
``regime``
    Two runs per chunk: from stick (rest at ``theta_r``) and from the steady
    continuous flow ``(theta*, v*)`` of Eq. 5 (``theta*`` nudged by
    ``perturbation``). Each ends intermittent (it stops ``chunk_size`` times) or
    continuous (a slip longer than ``observe``, the same for both; default
    ``200 / rho``, 2e5 at the paper's ``rho``). A point is
    intermittent, continuous, or *bistable* (from stick it stops, from the steady
    state it flows). Also ``<tau_D>`` of the stick runs and the linear stability of
    the steady state.
``ramp``
    One up-down ramp per chunk (:func:`drumflow.analysis.hysteresis.ramp_hysteresis`),
    chunk ``k`` of ``n`` starting ``k/n`` of an avalanche period (at ``omega_low``) late:
    ``omega_+``, ``omega_-``, their mean and spread over start offsets.
``slowdown``
    ``omega_c``, the end of the intermittent regime, and its bisection bracket
    (:func:`drumflow.analysis.slowdown.omega_c`); one chunk.
``spatial``
    The spatial drum (:func:`drumflow.spatial.simulate_spatial`) of ``cells`` columns from rest
    at ``theta_r``, ``chunk_size`` avalanches per chunk: the number of avalanches, means and
    standard deviations of ``duration``, ``size`` and extent (``n_slipped / (N - 1)``), the
    fraction of avalanches that do not reach both walls, the fraction of time sliding and the
    regime (intermittent, continuous, mixed over chunks, vertical). Options ``layer`` and ``kappa``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import paper
from ..avalanches import PHASES
from ..friction import DEFAULT_LAW, LAWS
from ..model import DrumModel, ParameterError, check_count, check_finite
from ..simulation import DEFAULT_DT, simulate
from .grid import MODEL_DIMS

__all__ = ["Measurement", "MEASUREMENTS", "REGIME_CODES", "SPATIAL_REGIME_CODES", "get_measurement", "model_of"]

#: Quantities whose mean and standard deviation ``stats`` reports.
QUANTITIES: tuple[str, ...] = (*PHASES, "theta_A", "v_peak")
#: Codes of the ``regime`` variable (CF ``flag_values`` / ``flag_meanings``); -1: not computed.
REGIME_CODES: dict[str, int] = {"intermittent": 0, "continuous": 1, "bistable": 2, "inverted": 3}

Result = dict[str, Any]


@dataclass(frozen=True)
class Measurement:
    """A measurement the sweep can run at each grid point.

    Parameters
    ----------
    name : str
        Its name on the command line (``drumflow sweep -m NAME``).
    uses : tuple of str
        Grid dimensions it reads (others may not be gridded).
    needs : tuple of str
        Dimensions that must have a value (gridded or fixed).
    chunk_size : int
        Default work per chunk (its unit is given by ``chunk_unit``).
    chunk_unit : str
        What a chunk counts (e.g. ``"avalanches"``).
    chunks : int
        Default number of chunks per point.
    deterministic_one_chunk : bool
        Whether a noise-free point needs only one chunk (every chunk would be identical).
    defaults : dict
        Options and their default values.
    run, merge, variables, coords : callables
        See the module docstring; ``coords(options)`` gives extra coordinates
        (e.g. histogram bins).
    """

    name: str
    uses: tuple[str, ...]
    needs: tuple[str, ...]
    chunk_size: int
    chunk_unit: str
    chunks: int
    deterministic_one_chunk: bool
    defaults: Mapping[str, Any]
    run: Callable[..., Result]
    merge: Callable[[Sequence[Result], Mapping[str, Any]], Result]
    variables: Callable[[Mapping[str, Any]], dict[str, tuple[tuple[str, ...], dict]]]
    coords: Callable[[Mapping[str, Any]], dict[str, tuple[str, np.ndarray, dict]]] = field(default=lambda opts: {})

    def n_chunks(self, coords: Mapping[str, float | None], chunks: int) -> int:
        """Chunks at a point: ``chunks``, or 1 for a noise-free point when all chunks would be identical.

        Parameters
        ----------
        coords : mapping of str to float or None
            The point's grid values (``noise`` is the one read).
        chunks : int
            Chunks asked for per point.

        Returns
        -------
        int
            The chunks to run at this point.
        """
        if self.deterministic_one_chunk and not coords.get("noise"):
            return 1
        return int(chunks)

    def check_options(self, options: Mapping[str, Any] | None) -> dict[str, Any]:
        """Fill in defaults and validate; unknown options raise :class:`ParameterError`.

        ``law`` (the friction law of every model of the grid) is an option of every
        measurement; it is kept only when it is not the model's default, so that the
        configurations (and identities) of sweeps of the paper's law stay as they were.

        Parameters
        ----------
        options : mapping of str to object or None
            Options given by the user (``None``: none).

        Returns
        -------
        dict
            Every option of the measurement, the defaults filled in.

        Raises
        ------
        ParameterError
            For an unknown option or a bad ``law``.
        """
        opts = dict(self.defaults)
        for k, v in (options or {}).items():
            if k == "law":
                if v not in LAWS:
                    raise ParameterError(f"law = {v!r} must be one of {', '.join(LAWS)}")
                if v != DEFAULT_LAW:
                    opts[k] = v
                continue
            if k not in self.defaults:
                known = ", ".join(self.defaults) or "none"
                raise ParameterError(
                    f"option {k!r} is not used by the {self.name!r} measurement (its options: {known})"
                )
            opts[k] = v
        opts = _CHECKS[self.name](opts)
        if self.name == "stats" and "dt" in (options or {}) and opts["method"] != "heun":
            raise ParameterError(
                f"dt = {opts['dt']:g} is not used by method {opts['method']!r} (its slip steps are "
                "error-controlled); dt is the step of method 'heun'"
            )
        return opts


def model_of(coords: Mapping[str, float | None], opts: Mapping[str, Any] | None = None) -> DrumModel:
    """The :class:`DrumModel` of a grid point (friction law ``opts["law"]``, default the model's)."""
    law = (opts or {}).get("law", DEFAULT_LAW)
    return DrumModel(**{d: float(coords[d]) for d in MODEL_DIMS}, law=law)  # type: ignore[arg-type]


# ======================================================================= merging helpers
def _moments(x: np.ndarray) -> tuple[int, float, float]:
    """``(n, mean, M2)`` of the finite values; ``M2 = sum (x - mean)^2``."""
    x = x[np.isfinite(x)]
    if x.size == 0:
        return 0, 0.0, 0.0
    mean = float(x.mean())
    return int(x.size), mean, float(((x - mean) ** 2).sum())


def _combine(a: tuple[int, float, float], b: tuple[int, float, float]) -> tuple[int, float, float]:
    """Chan et al.'s pairwise update of ``(n, mean, M2)``."""
    na, ma, qa = a
    nb, mb, qb = b
    n = na + nb
    if nb == 0:
        return a
    if na == 0:
        return b
    d = mb - ma
    return n, ma + d * nb / n, qa + qb + d * d * na * nb / n


def _mean_std(m: tuple[int, float, float]) -> tuple[float, float]:
    n, mean, q = m
    return (mean if n else math.nan), (math.sqrt(q / (n - 1)) if n > 1 else math.nan)


# ======================================================================= stats
def _stats_edges(opts: Mapping[str, Any]) -> np.ndarray:
    return np.geomspace(opts["hist_min"], opts["hist_max"], int(opts["hist_bins"]) + 1)


def _check_stats(opts: dict[str, Any]) -> dict[str, Any]:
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
    return opts


def _fixed_step(noise: float, opts) -> dict[str, Any]:
    """Integrator options of :func:`drumflow.simulate`: with noise the fixed-step Heun scheme at
    ``opts["dt"]``; without, the adaptive deterministic solver (which takes no ``dt``)."""
    return {"method": "heun", "dt": opts["dt"]} if noise > 0 else {}


def _run_stats(coords, chunk: int, n_chunks: int, seed: np.random.SeedSequence, chunk_size: int, opts) -> Result:
    model = model_of(coords, opts)
    omega, noise = float(coords["omega"]), float(coords["noise"])
    if noise > 0 and opts["method"] == "fast":
        from ..fast import simulate_fast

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
        run = simulate(
            model,
            omega=omega,
            noise=noise,
            avalanches=int(chunk_size),
            seed=seed,
            microslip_threshold=opts["microslip_threshold"],
            max_slip=opts["max_slip"],
            **_fixed_step(noise, opts),
        )
    tab = run.avalanches
    edges = _stats_edges(opts)
    out: Result = {
        "n_avalanches": len(tab),
        "n_microslips": run.n_microslips,
        "continuous": int(run.regime == "continuous"),
        "t_simulated": run.t_final,
        "moments": {q: _moments(tab[q].to_numpy(dtype=float)) for q in QUANTITIES},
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


def _merge_stats(chunks: Sequence[Result], opts) -> Result:
    mom = {q: (0, 0.0, 0.0) for q in QUANTITIES}
    for c in chunks:
        for q in QUANTITIES:
            mom[q] = _combine(mom[q], tuple(c["moments"][q]))
    out: Result = {}
    for q in QUANTITIES:
        mean, std = _mean_std(mom[q])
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


def _vars_stats(opts) -> dict[str, tuple[tuple[str, ...], dict]]:
    v: dict[str, tuple[tuple[str, ...], dict]] = {}
    for q in QUANTITIES:
        v[f"{q}_mean"] = ((), {"long_name": f"mean of {q}"})
        v[f"{q}_std"] = ((), {"long_name": f"standard deviation of {q} (ddof=1)"})
        v[f"{q}_n"] = ((), {"long_name": f"number of finite {q} values"})
    v["hist"] = (("phase", "bin"), {"long_name": "avalanches per bin of tau (bins: bin_lower..bin_upper)"})
    v["hist_underflow"] = (("phase",), {"long_name": "tau below the lowest bin edge"})
    v["hist_overflow"] = (("phase",), {"long_name": "tau above the highest bin edge"})
    v["n_avalanches"] = ((), {"long_name": "avalanches (all chunks)"})
    v["n_microslips"] = ((), {"long_name": "micro-slips with a peak in [1e-3, microslip_threshold)"})
    v["n_continuous"] = ((), {"long_name": "chunks that ended in continuous flow"})
    v["n_chunks"] = ((), {"long_name": "chunks (independent runs from rest)"})
    v["t_simulated"] = ((), {"long_name": "simulated time, all chunks"})
    return v


def _coords_stats(opts) -> dict[str, tuple[str, np.ndarray, dict]]:
    e = _stats_edges(opts)
    return {
        "phase": ("phase", np.array(PHASES), {}),
        "bin": ("bin", np.sqrt(e[:-1] * e[1:]), {"long_name": "geometric bin centre of tau"}),
        "bin_lower": ("bin", e[:-1], {"long_name": "lower bin edge of tau"}),
        "bin_upper": ("bin", e[1:], {"long_name": "upper bin edge of tau"}),
    }


# ======================================================================= regime
def _check_regime(opts: dict[str, Any]) -> dict[str, Any]:
    opts["dt"] = check_finite("dt", opts["dt"], positive=True)
    if opts["observe"] is not None:  # None: 200 / rho, ten times simulate's continuous-flow limit
        opts["observe"] = check_finite("observe", opts["observe"], positive=True)
    opts["perturbation"] = check_finite("perturbation", opts["perturbation"])
    if abs(opts["perturbation"]) >= 0.1:
        raise ParameterError(f"perturbation = {opts['perturbation']:g} must be smaller than 0.1 in size")
    return opts


def steady_state(model: DrumModel, omega: float) -> tuple[float, float, bool]:
    """``(theta*, v*, linearly stable)`` of the steady continuous flow (Eq. 5).

    ``v* = omega / (rho tan theta*)``, ``sin theta* = F(theta*, v*)``. Where Eq. 5 has
    several roots, the one with the largest ``v*`` (the flowing state). From
    :func:`drumflow.analysis.steady.steady_branch`.
    """
    from ..analysis.steady import steady_branch

    br = steady_branch(model, [omega])
    if len(br) == 0:
        raise ParameterError(f"omega = {omega:g}: Eq. 5 has no steady continuous flow")
    k = int(np.argmax(br.v))
    return float(br.theta[k]), float(br.v[k]), bool(br.stable[k])


def _run_regime(coords, chunk: int, n_chunks: int, seed: np.random.SeedSequence, chunk_size: int, opts) -> Result:
    model = model_of(coords, opts)
    omega, noise = float(coords["omega"]), float(coords["noise"])
    s_stick, s_steady = seed.spawn(2)
    observe = opts["observe"] if opts["observe"] is not None else 200.0 / model.rho
    # the same time limit for both starts: with noise, leaving continuous flow is a rate
    # process, and unequal limits would call the two starts different for that reason alone
    stick = simulate(
        model,
        omega=omega,
        noise=noise,
        avalanches=int(chunk_size),
        seed=s_stick,
        max_slip=observe,
        **_fixed_step(noise, opts),
    )
    th, v, stable = steady_state(model, omega)
    steady = simulate(
        model,
        omega=omega,
        noise=noise,
        avalanches=int(chunk_size),
        seed=s_steady,
        v0=v,
        theta0=th + opts["perturbation"],
        max_slip=observe,
        **_fixed_step(noise, opts),
    )
    tab = stick.avalanches
    return {
        "stick_continuous": int(stick.regime == "continuous"),
        "steady_continuous": int(steady.regime == "continuous"),
        "tau_D": _moments(tab["tau_D"].to_numpy(dtype=float)),
        "tau_A": _moments(tab["tau_A"].to_numpy(dtype=float)),
        "theta_star": th,
        "v_star": v,
        "stable": int(stable),
    }


def classify(frac_stick: float, frac_steady: float) -> int:
    """Regime code from the fractions of runs that ended continuous (majority of each start).

    ``intermittent``: both starts stop; ``continuous``: both flow; ``bistable``:
    from stick it stops, from the steady state it flows; ``inverted``: the reverse.
    """
    a, b = frac_stick > 0.5, frac_steady > 0.5
    key = {(False, False): "intermittent", (True, True): "continuous", (False, True): "bistable"}.get(
        (a, b), "inverted"
    )
    return REGIME_CODES[key]


def _merge_regime(chunks: Sequence[Result], opts) -> Result:
    n = len(chunks)
    fs = sum(c["stick_continuous"] for c in chunks) / n
    fc = sum(c["steady_continuous"] for c in chunks) / n
    out: Result = {"regime": classify(fs, fc), "frac_continuous_stick": fs, "frac_continuous_steady": fc}
    for q in ("tau_D", "tau_A"):
        m = (0, 0.0, 0.0)
        for c in chunks:
            m = _combine(m, tuple(c[q]))
        mean, std = _mean_std(m)
        out[f"{q}_mean"], out[f"{q}_std"], out[f"{q}_n"] = mean, std, float(m[0])
    out["theta_star"] = chunks[0]["theta_star"]
    out["v_star"] = chunks[0]["v_star"]
    out["steady_stable"] = float(chunks[0]["stable"])
    out["n_runs"] = float(n)
    return out


def _vars_regime(opts) -> dict[str, tuple[tuple[str, ...], dict]]:
    return {
        "regime": (
            (),
            {
                "long_name": "flow regime (-1: not computed)",
                "flag_values": np.array(list(REGIME_CODES.values()), dtype=np.int8),
                "flag_meanings": " ".join(REGIME_CODES),
            },
        ),
        "frac_continuous_stick": ((), {"long_name": "fraction of runs from stick (rest at theta_r) that flow on"}),
        "frac_continuous_steady": ((), {"long_name": "fraction of runs from the steady state that flow on"}),
        "tau_D_mean": ((), {"long_name": "mean tau_D of the runs from stick"}),
        "tau_D_std": ((), {"long_name": "standard deviation of tau_D (runs from stick)"}),
        "tau_D_n": ((), {"long_name": "number of tau_D values"}),
        "tau_A_mean": ((), {"long_name": "mean tau_A of the runs from stick"}),
        "tau_A_std": ((), {"long_name": "standard deviation of tau_A (runs from stick)"}),
        "tau_A_n": ((), {"long_name": "number of tau_A values"}),
        "theta_star": ((), {"long_name": "steady angle theta* (Eq. 5)"}),
        "v_star": ((), {"long_name": "steady velocity v* (Eq. 5)"}),
        "steady_stable": ((), {"long_name": "1 if the steady state is linearly stable"}),
        "n_runs": ((), {"long_name": "run pairs (stick, steady)"}),
    }


# ======================================================================= ramp
def _check_ramp(opts: dict[str, Any]) -> dict[str, Any]:
    lo = check_finite("omega_low", opts["omega_low"], nonneg=True)
    if lo == 0:
        raise ParameterError(
            "omega_low = 0 must be > 0: the ramp starts at rest at omega_low, and at omega = 0 no avalanche starts"
        )
    hi = check_finite("omega_high", opts["omega_high"], positive=True)
    if not hi > lo:
        raise ParameterError(f"omega_high = {hi:g} must be > omega_low = {lo:g}")
    opts["omega_low"], opts["omega_high"] = lo, hi
    opts["dt"] = check_finite("dt", opts["dt"], positive=True)
    return opts


def _hysteresis():
    from ..analysis import hysteresis  # imported late: workers load it only for ramp sweeps

    return hysteresis


def _run_ramp(coords, chunk: int, n_chunks: int, seed: np.random.SeedSequence, chunk_size: int, opts) -> Result:
    hy = _hysteresis()
    model = model_of(coords, opts)
    # chunk k of n starts k/n of an avalanche period late: omega_+ depends on where in
    # the avalanche cycle the ramp starts (``docs/paper.md``), so the chunks sample that spread
    period = hy.avalanche_period(model, opts["omega_low"]) if opts["omega_low"] > 0 else math.nan
    offset = chunk * period / n_chunks if math.isfinite(period) else 0.0
    r = hy.ramp_hysteresis(
        model,
        rate=float(coords["rate"]),
        noise=float(coords["noise"]),
        seed=seed,
        omega_low=opts["omega_low"],
        omega_high=opts["omega_high"],
        offset=offset,
        dt=opts["dt"],
    )
    return {"omega_plus": float(r.omega_plus), "omega_minus": float(r.omega_minus), "offset": offset}


def _merge_ramp(chunks: Sequence[Result], opts) -> Result:
    out: Result = {}
    for q in ("omega_plus", "omega_minus"):
        x = np.array([c[q] for c in chunks], dtype=float)
        x = x[np.isfinite(x)]
        m = _moments(x)
        mean, std = _mean_std(m)
        out[f"{q}_mean"], out[f"{q}_std"], out[f"{q}_n"] = mean, std, float(m[0])
        out[f"{q}_min"] = float(x.min()) if x.size else math.nan
        out[f"{q}_max"] = float(x.max()) if x.size else math.nan
    out["n_ramps"] = float(len(chunks))
    return out


def _vars_ramp(opts) -> dict[str, tuple[tuple[str, ...], dict]]:
    v: dict[str, tuple[tuple[str, ...], dict]] = {}
    for q, what in (("omega_plus", "omega at B of the first avalanche that does not stop (up)"),
                    ("omega_minus", "omega at the first stop on the way down")):  # fmt: skip
        v[f"{q}_mean"] = ((), {"long_name": f"{q}: {what}; mean over ramps"})
        v[f"{q}_std"] = ((), {"long_name": f"{q}: standard deviation over ramps"})
        v[f"{q}_min"] = ((), {"long_name": f"{q}: smallest over ramps"})
        v[f"{q}_max"] = ((), {"long_name": f"{q}: largest over ramps"})
        v[f"{q}_n"] = ((), {"long_name": f"ramps with a finite {q}"})
    v["n_ramps"] = ((), {"long_name": "ramps (start offsets x noise seeds)"})
    return v


# ======================================================================= slowdown
def _check_slowdown(opts: dict[str, Any]) -> dict[str, Any]:
    opts["rel_tol"] = check_finite("rel_tol", opts["rel_tol"], positive=True)
    return opts


def _run_slowdown(coords, chunk: int, n_chunks: int, seed: np.random.SeedSequence, chunk_size: int, opts) -> Result:
    from ..analysis.slowdown import omega_c

    w = omega_c(model_of(coords, opts), rel_tol=opts["rel_tol"])
    return {"omega_c": float(w.omega_c), "lo": float(w.lo), "hi": float(w.hi)}


def _merge_slowdown(chunks: Sequence[Result], opts) -> Result:
    c = chunks[0]
    return {"omega_c": c["omega_c"], "omega_c_lo": c["lo"], "omega_c_hi": c["hi"]}


def _vars_slowdown(opts) -> dict[str, tuple[tuple[str, ...], dict]]:
    return {
        "omega_c": ((), {"long_name": "largest fixed omega at which the avalanche from stick stops (D0 = 0)"}),
        "omega_c_lo": ((), {"long_name": "lower end of the bisection bracket of omega_c (stops)"}),
        "omega_c_hi": ((), {"long_name": "upper end of the bisection bracket of omega_c (flows on)"}),
    }


# ======================================================================= spatial
#: Codes of the ``spatial`` measurement's ``regime``: ``mixed`` where some chunks ended in
#: continuous flow and others did not; ``vertical`` where a chunk reached the vertical (outside the model).
SPATIAL_REGIME_CODES: dict[str, int] = {"intermittent": 0, "continuous": 1, "mixed": 4, "vertical": 5}
#: Quantities whose mean and standard deviation ``spatial`` reports.
SPATIAL_QUANTITIES: tuple[str, ...] = ("duration", "size", "extent", "v_peak")


def _check_spatial(opts: dict[str, Any]) -> dict[str, Any]:
    from ..spatial.model import LAYERS

    if opts["layer"] not in LAYERS:
        raise ParameterError(f"layer = {opts['layer']!r} must be one of {', '.join(LAYERS)}")
    opts["kappa"] = check_finite("kappa", opts["kappa"], nonneg=True)
    if opts["dt"] is not None:  # None: simulate_spatial's default step of its default scheme
        opts["dt"] = check_finite("dt", opts["dt"], positive=True)
    opts["microslip_threshold"] = check_finite("microslip_threshold", opts["microslip_threshold"], positive=True)
    if opts["max_slip"] is not None:  # None: simulate_spatial's default, max(2e4, 20 / rho)
        opts["max_slip"] = check_finite("max_slip", opts["max_slip"], positive=True)
    return opts


def spatial_model_of(coords: Mapping[str, float | None], opts: Mapping[str, Any]):
    """The :class:`drumflow.spatial.SpatialModel` of a grid point of a ``spatial`` sweep."""
    from ..spatial import SpatialModel

    return SpatialModel(
        cells=int(coords["cells"]), kappa=float(opts["kappa"]), model=model_of(coords, opts), layer=opts["layer"]
    )


def spatial_chunk_values(run) -> Result:
    """The chunk result of one :class:`drumflow.spatial.SpatialRun` (what ``spatial`` merges)."""
    tab = run.avalanches
    n_if = run.model.interfaces
    cols = {
        "duration": tab["duration"].to_numpy(dtype=float),
        "size": tab["size"].to_numpy(dtype=float),
        "extent": tab["n_slipped"].to_numpy(dtype=float) / n_if,
        "v_peak": tab["v_peak"].to_numpy(dtype=float),
    }
    walls = (tab["j_first"].to_numpy() == 0) & (tab["j_last"].to_numpy() == n_if - 1)
    return {
        "n_avalanches": len(tab),
        "n_local": int(np.sum(~walls)),
        "n_microslips": run.n_microslips,
        "continuous": int(run.regime == "continuous"),
        "vertical": int(run.regime == "vertical"),
        "t_simulated": run.t_final,
        "t_sliding": run.sliding_time,
        "moments": {q: _moments(cols[q]) for q in SPATIAL_QUANTITIES},
    }


def _run_spatial(coords, chunk: int, n_chunks: int, seed: np.random.SeedSequence, chunk_size: int, opts) -> Result:
    from ..spatial import simulate_spatial

    noise = float(coords["noise"])
    run = simulate_spatial(
        spatial_model_of(coords, opts),
        omega=float(coords["omega"]),
        noise=noise,
        avalanches=int(chunk_size),
        seed=seed,
        microslip_threshold=opts["microslip_threshold"],
        max_slip=opts["max_slip"],
        **({"dt": opts["dt"]} if noise > 0 and opts["dt"] is not None else {}),
    )
    return spatial_chunk_values(run)


def _merge_spatial(chunks: Sequence[Result], opts) -> Result:
    mom = {q: (0, 0.0, 0.0) for q in SPATIAL_QUANTITIES}
    for c in chunks:
        for q in SPATIAL_QUANTITIES:
            mom[q] = _combine(mom[q], tuple(c["moments"][q]))
    out: Result = {}
    for q in SPATIAL_QUANTITIES:
        mean, std = _mean_std(mom[q])
        out[f"{q}_mean"], out[f"{q}_std"] = mean, std
    n = sum(c["n_avalanches"] for c in chunks)
    n_local = sum(c["n_local"] for c in chunks)
    n_cont = sum(c["continuous"] for c in chunks)
    n_vert = sum(c["vertical"] for c in chunks)
    t_sim = math.fsum(c["t_simulated"] for c in chunks)
    t_sl = math.fsum(c["t_sliding"] for c in chunks)
    if n_vert:
        key = "vertical"
    elif n_cont == 0:
        key = "intermittent"
    else:
        key = "continuous" if n_cont == len(chunks) else "mixed"
    out.update(
        regime=SPATIAL_REGIME_CODES[key],
        n_avalanches=float(n),
        n_local=float(n_local),
        frac_local=n_local / n if n else math.nan,
        frac_sliding=t_sl / t_sim if t_sim > 0 else math.nan,
        n_microslips=float(sum(c["n_microslips"] for c in chunks)),
        n_continuous=float(n_cont),
        n_chunks=float(len(chunks)),
        t_simulated=t_sim,
    )
    return out


def _vars_spatial(opts) -> dict[str, tuple[tuple[str, ...], dict]]:
    what = {
        "duration": "avalanche duration (first onset to the whole surface at rest)",
        "size": "avalanche size (mass carried across interfaces)",
        "extent": "avalanche extent (fraction of the interfaces that slipped)",
        "v_peak": "largest interface velocity of the avalanche",
    }
    v: dict[str, tuple[tuple[str, ...], dict]] = {}
    for q in SPATIAL_QUANTITIES:
        v[f"{q}_mean"] = ((), {"long_name": f"mean {what[q]}"})
        v[f"{q}_std"] = ((), {"long_name": f"standard deviation of the {what[q]} (ddof=1)"})
    v["regime"] = (
        (),
        {
            "long_name": "flow regime of the chunks (-1: not computed)",
            "flag_values": np.array(list(SPATIAL_REGIME_CODES.values()), dtype=np.int8),
            "flag_meanings": " ".join(SPATIAL_REGIME_CODES),
        },
    )
    v["n_avalanches"] = ((), {"long_name": "avalanches (all chunks)"})
    v["n_local"] = ((), {"long_name": "avalanches that do not reach both walls"})
    v["frac_local"] = ((), {"long_name": "fraction of the avalanches that do not reach both walls"})
    v["frac_sliding"] = ((), {"long_name": "fraction of the simulated time during which an avalanche runs"})
    v["n_microslips"] = ((), {"long_name": "micro-slips with a peak in [1e-3, microslip_threshold)"})
    v["n_continuous"] = ((), {"long_name": "chunks that ended in continuous flow"})
    v["n_chunks"] = ((), {"long_name": "chunks (independent runs from rest)"})
    v["t_simulated"] = ((), {"long_name": "simulated time, all chunks"})
    return v


_CHECKS = {
    "stats": _check_stats,
    "regime": _check_regime,
    "ramp": _check_ramp,
    "slowdown": _check_slowdown,
    "spatial": _check_spatial,
}

MEASUREMENTS: dict[str, Measurement] = {
    "stats": Measurement(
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
        run=_run_stats,
        merge=_merge_stats,
        variables=_vars_stats,
        coords=_coords_stats,
    ),
    "regime": Measurement(
        name="regime",
        uses=(*MODEL_DIMS, "noise", "omega", "replicate"),
        needs=("omega",),
        chunk_size=5,
        chunk_unit="avalanches per run",
        chunks=1,
        deterministic_one_chunk=True,
        defaults={"dt": DEFAULT_DT, "observe": None, "perturbation": 1e-4},
        run=_run_regime,
        merge=_merge_regime,
        variables=_vars_regime,
    ),
    "ramp": Measurement(
        name="ramp",
        uses=(*MODEL_DIMS, "noise", "rate", "replicate"),
        needs=("rate",),
        chunk_size=1,
        chunk_unit="ramp",
        chunks=4,
        deterministic_one_chunk=False,
        defaults={"omega_low": paper.RAMP_LOW, "omega_high": paper.RAMP_HIGH, "dt": DEFAULT_DT},
        run=_run_ramp,
        merge=_merge_ramp,
        variables=_vars_ramp,
    ),
    "slowdown": Measurement(
        name="slowdown",
        uses=MODEL_DIMS,
        needs=(),
        chunk_size=1,
        chunk_unit="(one computation)",
        chunks=1,
        deterministic_one_chunk=True,
        defaults={"rel_tol": 1e-12},
        run=_run_slowdown,
        merge=_merge_slowdown,
        variables=_vars_slowdown,
    ),
    "spatial": Measurement(
        name="spatial",
        uses=(*MODEL_DIMS, "noise", "omega", "replicate", "cells"),
        needs=("omega", "cells"),
        chunk_size=200,
        chunk_unit="avalanches",
        chunks=1,
        deterministic_one_chunk=True,
        defaults={"layer": "drum", "kappa": 0.0, "dt": None, "microslip_threshold": 0.1, "max_slip": None},
        run=_run_spatial,
        merge=_merge_spatial,
        variables=_vars_spatial,
    ),
}


def get_measurement(name: str) -> Measurement:
    """The measurement called ``name``, else :class:`ParameterError` listing the choices.

    Parameters
    ----------
    name : str
        A key of :data:`MEASUREMENTS`.

    Returns
    -------
    Measurement
        Its description.

    Raises
    ------
    ParameterError
        For an unknown name (the message lists the known ones).

    Examples
    --------
    >>> get_measurement("stats").name
    'stats'
    """
    if name not in MEASUREMENTS:
        raise ParameterError(f"measurement {name!r} is unknown; use one of {', '.join(MEASUREMENTS)}")
    return MEASUREMENTS[name]
