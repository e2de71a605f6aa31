"""The ``regime`` measurement: intermittent, continuous or bistable flow at each ``(omega, D0)``.

Two runs per chunk: from stick (rest at ``theta_r``) and from the steady continuous flow
``(theta*, v*)`` of Eq. 5 (``theta*`` nudged by ``perturbation``). Each ends intermittent (it
stops ``chunk_size`` times) or continuous (a slip longer than ``observe``, the same for both;
default ``200 / rho``, 2e5 at the paper's ``rho``). A point is intermittent, continuous, or
*bistable* (from stick it stops, from the steady state it flows). Also ``<tau_D>`` of the
stick runs and the linear stability of the steady state.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...defaults import DEFAULT_DT
from ...model import DrumModel, ParameterError, check_finite
from ..grid import MODEL_DIMS
from .base import Measurement, Result, Variable
from .common import check_run_point, combine, fixed_step, mean_std, model_of, moments

__all__ = ["MEASUREMENT", "REGIME_CODES", "classify", "steady_state"]

#: Codes of the ``regime`` variable (CF ``flag_values`` / ``flag_meanings``); -1: not computed.
REGIME_CODES: dict[str, int] = {"intermittent": 0, "continuous": 1, "bistable": 2, "inverted": 3}


def _check(opts: dict[str, Any], given: frozenset[str]) -> dict[str, Any]:
    opts["dt"] = check_finite("dt", opts["dt"], positive=True)
    if opts["observe"] is not None:  # None: 200 / rho, ten times simulate's continuous-flow limit
        opts["observe"] = check_finite("observe", opts["observe"], positive=True)
    opts["perturbation"] = check_finite("perturbation", opts["perturbation"])
    if abs(opts["perturbation"]) >= 0.1:
        raise ParameterError(f"perturbation = {opts['perturbation']:g} must be smaller than 0.1 in size")
    return opts


def _check_point(coords, opts: Mapping[str, Any], chunk_size: int) -> None:
    check_run_point(coords, opts, chunk_size, dt=opts["dt"])


def steady_state(model: DrumModel, omega: float) -> tuple[float, float, bool]:
    """``(theta*, v*, linearly stable)`` of the steady continuous flow (Eq. 5).

    ``v* = omega / (rho tan theta*)``, ``sin theta* = F(theta*, v*)``. Where Eq. 5 has
    several roots, the one with the largest ``v*`` (the flowing state). From
    :func:`drumflow.analysis.steady.steady_branch`.
    """
    from ...analysis.steady import steady_branch

    br = steady_branch(model, [omega])
    if len(br) == 0:
        raise ParameterError(f"omega = {omega:g}: Eq. 5 has no steady continuous flow")
    k = int(np.argmax(br.v))
    return float(br.theta[k]), float(br.v[k]), bool(br.stable[k])


def _run(coords, chunk: int, n_chunks: int, seed: np.random.SeedSequence, chunk_size: int, opts) -> Result:
    from ...simulation import simulate  # imported late: the kernels load only where a chunk runs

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
        **fixed_step(noise, opts),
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
        **fixed_step(noise, opts),
    )
    tab = stick.avalanches
    return {
        "stick_continuous": int(stick.regime == "continuous"),
        "steady_continuous": int(steady.regime == "continuous"),
        "tau_D": moments(tab["tau_D"].to_numpy(dtype=float)),
        "tau_A": moments(tab["tau_A"].to_numpy(dtype=float)),
        "theta_star": th,
        "v_star": v,
        "stable": int(stable),
    }


def classify(frac_stick: float, frac_steady: float) -> int:
    """Regime code from the fractions of runs that ended continuous (majority of each start).

    ``intermittent``: both starts stop; ``continuous``: both flow; ``bistable``:
    from stick it stops, from the steady state it flows; ``inverted``: the reverse.

    Examples
    --------
    >>> classify(0.0, 1.0) == REGIME_CODES["bistable"]
    True
    """
    a, b = frac_stick > 0.5, frac_steady > 0.5
    key = {(False, False): "intermittent", (True, True): "continuous", (False, True): "bistable"}.get(
        (a, b), "inverted"
    )
    return REGIME_CODES[key]


def _merge(chunks: Sequence[Result], opts) -> Result:
    n = len(chunks)
    fs = sum(c["stick_continuous"] for c in chunks) / n
    fc = sum(c["steady_continuous"] for c in chunks) / n
    out: Result = {"regime": classify(fs, fc), "frac_continuous_stick": fs, "frac_continuous_steady": fc}
    for q in ("tau_D", "tau_A"):
        m = (0, 0.0, 0.0)
        for c in chunks:
            m = combine(m, tuple(c[q]))
        mean, std = mean_std(m)
        out[f"{q}_mean"], out[f"{q}_std"], out[f"{q}_n"] = mean, std, float(m[0])
    out["theta_star"] = chunks[0]["theta_star"]
    out["v_star"] = chunks[0]["v_star"]
    out["steady_stable"] = float(chunks[0]["stable"])
    out["n_runs"] = float(n)
    return out


def _variables(opts) -> dict[str, Variable]:
    return {
        "regime": Variable(
            attrs={
                "long_name": "flow regime (-1: not computed)",
                "flag_values": np.array(list(REGIME_CODES.values()), dtype=np.int8),
                "flag_meanings": " ".join(REGIME_CODES),
            },
            dtype="int8",
            fill=-1,
        ),
        "frac_continuous_stick": Variable(
            attrs={"long_name": "fraction of runs from stick (rest at theta_r) that flow on"}
        ),
        "frac_continuous_steady": Variable(attrs={"long_name": "fraction of runs from the steady state that flow on"}),
        "tau_D_mean": Variable(attrs={"long_name": "mean tau_D of the runs from stick"}),
        "tau_D_std": Variable(attrs={"long_name": "standard deviation of tau_D (runs from stick)"}),
        "tau_D_n": Variable(attrs={"long_name": "number of tau_D values"}),
        "tau_A_mean": Variable(attrs={"long_name": "mean tau_A of the runs from stick"}),
        "tau_A_std": Variable(attrs={"long_name": "standard deviation of tau_A (runs from stick)"}),
        "tau_A_n": Variable(attrs={"long_name": "number of tau_A values"}),
        "theta_star": Variable(attrs={"long_name": "steady angle theta* (Eq. 5)"}),
        "v_star": Variable(attrs={"long_name": "steady velocity v* (Eq. 5)"}),
        "steady_stable": Variable(attrs={"long_name": "1 if the steady state is linearly stable"}),
        "n_runs": Variable(attrs={"long_name": "run pairs (stick, steady)"}),
    }


MEASUREMENT = Measurement(
    name="regime",
    uses=(*MODEL_DIMS, "noise", "omega", "replicate"),
    needs=("omega",),
    chunk_size=5,
    chunk_unit="avalanches per run",
    chunks=1,
    deterministic_one_chunk=True,
    defaults={"dt": DEFAULT_DT, "observe": None, "perturbation": 1e-4},
    run=_run,
    merge=_merge,
    variables=_variables,
    plot="drumflow.plotting.sweep:plot_phase_diagram",
    check=_check,
    check_point=_check_point,
)
