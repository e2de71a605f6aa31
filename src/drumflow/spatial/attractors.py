"""Attractors of the noise-free spatial drum: its avalanche cycles, their basins, and the symmetric cycle's stability.

At a constant drive the noise-free surface is a deterministic map from one rest to the next.
Between avalanches every interface turns rigidly at ``omega``, so the profile left by an
avalanche, its angles ``theta_j`` at the end A, fixes the next one: the **rest map**
``P(theta) = theta`` at the end of the next avalanche (:func:`rest_map`). A cycle of the drum
is a periodic orbit of ``P``; which cycle a run ends on depends on where it starts, so one
chain from the flat start is one sample of that dependence, not the drum's behaviour.

``survey_attractors``
    ``P`` iterated from the flat start, from small perturbations of it and from random rest
    profiles; each orbit's period is read after a transient (:func:`detect_period`) and the
    orbits are grouped into attractors, each with its basin (the fraction of the starts that
    end on it, with a Wilson interval).
``symmetric_stability``
    The flat start lies on the mirror-symmetric orbits of ``P`` (the model is symmetric under
    the half turn about the drum's centre, ``theta_j -> theta_{N-2-j}``). The symmetric cycle is
    found within that invariant subspace, and its multiplier against a mirror-antisymmetric
    perturbation is measured by the perturbation's growth per avalanche.

``docs/spatial.md`` (section *Attractors*) states the definitions and the findings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model import ParameterError, check_count, check_finite
from .model import SpatialModel
from .simulate import simulate_spatial
from .transition import TRANSITION_RTOL

__all__ = [
    "NoStop",
    "Attractor",
    "AttractorSurvey",
    "SymmetricStability",
    "rest_map",
    "orbit",
    "detect_period",
    "survey_attractors",
    "symmetric_stability",
    "START_KINDS",
    "SAMPLED_KINDS",
]

#: How the survey's starts are drawn: the flat surface at ``theta_r``, that surface with a small
#: random tilt of each interface (``perturbation`` rad), and rest profiles with every angle
#: uniform in ``[theta_r, theta_m)``.
START_KINDS = ("flat", "perturbed", "random")
#: The starts drawn at random, among which a basin is counted (the flat start is one point).
SAMPLED_KINDS = ("perturbed", "random")
#: Default period tolerance (radians, largest angle difference between ``theta^(k)`` and
#: ``theta^(k+p)``): the rest map is computed to about 1e-10 at ``rtol = 1e-12``.
PERIOD_TOL = 1e-7


class NoStop(ParameterError):
    """The avalanche from a rest profile does not stop: it outlasts ``max_slip`` (continuous flow) or reaches the vertical."""


def _check_model(spatial) -> SpatialModel:
    if not isinstance(spatial, SpatialModel):
        raise ParameterError(f"spatial must be a SpatialModel, not {type(spatial).__name__}")
    if spatial.layer not in ("drum", "cell"):
        raise ParameterError(f"layer = {spatial.layer!r}: the attractors are those of the 'drum' and 'cell' layers")
    return spatial


def _check_angles(spatial: SpatialModel, theta) -> np.ndarray:
    th = np.asarray(theta, dtype=float)
    if th.shape != (spatial.interfaces,) or not np.all(np.isfinite(th)):
        raise ParameterError(f"theta must be {spatial.interfaces} finite angles (one per interface)")
    return th


def mirror(theta: np.ndarray) -> np.ndarray:
    """The half turn about the drum's centre: interface ``j`` becomes ``N - 2 - j``, its angle unchanged."""
    return np.asarray(theta)[..., ::-1]


def rest_map(spatial: SpatialModel, omega: float, theta, *, rtol: float = TRANSITION_RTOL) -> tuple[np.ndarray, dict]:
    """``P(theta)``: the interface angles at the end of the next avalanche from the rest profile ``theta``.

    The surface at rest turns rigidly at ``omega`` until an interface reaches ``theta_m``; the
    avalanche that follows is integrated by the noise-free solver (``rtol``, ``atol = rtol / 100``)
    until every interface is at rest again (micro-slips on the way belong to the loading).

    Parameters
    ----------
    spatial : SpatialModel
        The drum (a prescribed layer, ``"drum"`` or ``"cell"``).
    omega : float
        The constant drive.
    theta : array_like
        The ``N - 1`` angles of a surface at rest.
    rtol : float
        The solver's tolerance.

    Returns
    -------
    numpy.ndarray
        The angles at the end of the avalanche.
    dict
        Its row of the avalanche table (:data:`drumflow.spatial.COLUMNS`).

    Raises
    ------
    NoStop
        When that avalanche does not stop (it outlasts ``max(2e4, 20 / rho)``: continuous flow).
    """
    spatial = _check_model(spatial)
    th = _check_angles(spatial, theta)
    run = simulate_spatial(spatial, omega=omega, avalanches=1, theta0=th, rtol=rtol, atol=rtol * 1e-2)
    if run.n_avalanches != 1 or run.regime != "intermittent":
        raise NoStop(
            f"omega = {omega:g}: the avalanche from this profile does not stop (regime {run.regime!r}): no rest map"
        )
    return run.theta_final, run.avalanches.iloc[0].to_dict()


@dataclass(frozen=True, eq=False)
class Orbit:
    """``theta^(0) .. theta^(K)`` of the rest map and the ``K`` avalanches between them (:func:`orbit`)."""

    states: np.ndarray
    rows: list = field(repr=False)


def orbit(
    spatial: SpatialModel,
    omega: float,
    theta0,
    avalanches: int,
    *,
    rtol: float = TRANSITION_RTOL,
    symmetric: bool = False,
) -> Orbit:
    """Iterate :func:`rest_map` ``avalanches`` times from ``theta0``.

    ``symmetric=True`` projects every state on the mirror-symmetric subspace,
    ``(theta + mirror(theta)) / 2``: the symmetric orbits of a symmetric model stay there exactly,
    where round-off alone would leave them if they are unstable.
    """
    th = _check_angles(_check_model(spatial), theta0)
    states = [th]
    rows = []
    for _ in range(check_count("avalanches", avalanches, 1)):
        th, row = rest_map(spatial, omega, th, rtol=rtol)
        if symmetric:
            th = 0.5 * (th + mirror(th))
        states.append(th)
        rows.append(row)
    return Orbit(np.array(states), rows)


def detect_period(states, *, tol: float = PERIOD_TOL, max_period: int = 12, window: int | None = None) -> int:
    """The smallest period ``p <= max_period`` of the end of a sequence of states, or 0 if none.

    ``p`` is a period when ``max |theta^(k+p) - theta^(k)| <= tol`` for every ``k`` of the last
    ``window`` states (default ``3 max_period``).

    Parameters
    ----------
    states : array_like
        ``(K, m)``: the rest map's iterates.
    tol : float
        Largest angle difference (radians).
    max_period, window : int
        The longest period looked for and the states it must hold over (``window > max_period``).

    Returns
    -------
    int
        The period, 0 if no ``p <= max_period`` holds (an orbit still converging, aperiodic, or longer).

    Examples
    --------
    >>> seq = np.array([[0.1], [0.2], [0.3]] * 20)
    >>> detect_period(seq), detect_period(seq, max_period=2)
    (3, 0)
    """
    x = np.asarray(states, dtype=float)
    tol = check_finite("tol", tol, positive=True)
    max_period = check_count("max_period", max_period, 1)
    window = 3 * max_period if window is None else check_count("window", window, 2)
    if window <= max_period:
        raise ParameterError(f"window = {window} must exceed max_period = {max_period}")
    if x.ndim != 2 or len(x) < window:
        raise ParameterError(f"states must be (K, m) with K >= window = {window}")
    tail = x[-window:]
    for p in range(1, max_period + 1):
        if np.max(np.abs(tail[p:] - tail[:-p])) <= tol:
            return p
    return 0


def _canonical(cycle: np.ndarray) -> np.ndarray:
    """A periodic orbit's states in a fixed order: the cycle rotated to start at its lexicographically least state."""
    keys = [tuple(np.round(s, 6)) for s in cycle]
    k = min(range(len(cycle)), key=lambda i: keys[i])
    return np.roll(cycle, -k, axis=0)


def _same_cycle(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Whether two periodic orbits are one: same period, every state of one within ``tol`` of a state of the other."""
    if len(a) != len(b):
        return False
    d = np.max(np.abs(a[:, None, :] - b[None, :, :]), axis=2)
    return bool(np.all(d.min(axis=1) <= tol) and np.all(d.min(axis=0) <= tol))


@dataclass(frozen=True, eq=False)  # (arrays inside: compared by identity)
class Attractor:
    """One periodic attractor of the rest map (:func:`survey_attractors`).

    Parameters
    ----------
    period : int
        Avalanches per cycle.
    states : numpy.ndarray
        ``(period, N - 1)``: the angles at the end of each of its avalanches (radians).
    onsets, first, last : tuple of int
        Per avalanche of the cycle: the onset interface and the first and last interface that slid.
    sizes, durations : tuple of float
        Per avalanche: the mass carried and the duration.
    symmetric : bool
        Every state of the cycle is mirror-symmetric: the cycle lies in the invariant subspace
        (the exact flat start stays there; :func:`symmetric_stability` measures whether it attracts).
    self_mirror : bool
        The cycle as a set is its own mirror image (symmetric, or a cycle whose mirror image is
        itself shifted in phase).
    mirror_of : int or None
        The index of the attractor that is this one's mirror image (None for a self-mirror cycle).
    basin : int
        How many starts ended on it.
    by_symmetry : bool
        No start ended on it: it is the mirror image of one that a start reached, added because the
        model is mirror-symmetric, and checked to be a cycle of the rest map.
    continuous : bool
        Not a cycle: the starts whose orbit ran into an avalanche that does not stop (continuous
        flow, :class:`NoStop`). Its ``period`` is 0 and it has no states.
    """

    period: int
    states: np.ndarray
    onsets: tuple
    first: tuple
    last: tuple
    sizes: tuple
    durations: tuple
    symmetric: bool
    self_mirror: bool
    mirror_of: int | None
    basin: int
    by_symmetry: bool = False
    continuous: bool = False

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["states"] = self.states.tolist()
        return d


@dataclass(frozen=True)
class AttractorSurvey:
    """Where the rest map goes from many starts (:func:`survey_attractors`).

    ``attractors`` are the periodic orbits reached, and last, if some start ran into an avalanche
    that does not stop, continuous flow (``continuous=True``); ``assignment[i]`` is the attractor
    of start ``i`` (``-1``: no period up to ``max_period`` after ``transient`` avalanches),
    ``kinds[i]`` its kind (:data:`START_KINDS`). :meth:`basins` gives each attractor's fraction of the starts.
    """

    cells: int
    omega: float
    attractors: tuple
    assignment: tuple
    kinds: tuple
    transient: int
    max_period: int
    tol: float
    rtol: float
    seed: int | None

    @property
    def unresolved(self) -> int:
        """Starts whose orbit had no period up to ``max_period`` after the transient."""
        return sum(1 for a in self.assignment if a < 0)

    def basins(self, kind: str | tuple | None = None, confidence: float = 0.95) -> list[dict]:
        """Each attractor's share of the starts (of one ``kind``, of several such as :data:`SAMPLED_KINDS`, or all), with a Wilson interval."""
        from scipy.stats import binomtest

        kinds = (kind,) if isinstance(kind, str) else kind
        idx = [i for i, k in enumerate(self.kinds) if kinds is None or k in kinds]
        n = len(idx)
        out = []
        for a in range(len(self.attractors)):
            k = sum(1 for i in idx if self.assignment[i] == a)
            lo, hi = binomtest(k, n).proportion_ci(confidence, method="wilson") if n else (math.nan, math.nan)
            out.append({"attractor": a, "starts": k, "of": n, "fraction": k / n if n else math.nan, "ci": [lo, hi]})
        return out

    def to_dict(self) -> dict:
        return {
            "cells": self.cells,
            "omega": self.omega,
            "attractors": [a.to_dict() for a in self.attractors],
            "assignment": list(self.assignment),
            "kinds": list(self.kinds),
            "unresolved": self.unresolved,
            "basins": {kind: self.basins(kind) for kind in START_KINDS if kind in self.kinds} | {"all": self.basins()},
            "transient": self.transient,
            "max_period": self.max_period,
            "tol": self.tol,
            "rtol": self.rtol,
            "seed": self.seed,
        }


def _starts(spatial: SpatialModel, flat: bool, perturbed: int, random: int, perturbation: float, rng) -> list:
    m = spatial.model
    base = np.full(spatial.interfaces, m.theta_r)
    out = [("flat", base.copy())] if flat else []
    out += [("perturbed", base + perturbation * rng.standard_normal(spatial.interfaces)) for _ in range(perturbed)]
    out += [("random", rng.uniform(m.theta_r, m.theta_m, spatial.interfaces)) for _ in range(random)]
    return out


def survey_attractors(
    spatial: SpatialModel,
    omega: float,
    *,
    perturbed: int = 8,
    random: int = 32,
    flat: bool = True,
    perturbation: float = 1e-6,
    transient: int = 200,
    max_period: int = 12,
    tol: float = PERIOD_TOL,
    rtol: float = TRANSITION_RTOL,
    seed: int | None = 0,
    progress=None,
) -> AttractorSurvey:
    """The attractors of the rest map at ``omega`` and their basins, from many starts.

    Every start runs ``transient + 3 max_period`` avalanches; its period is read on the last
    ``3 max_period`` (:func:`detect_period`) and its cycle compared with those found before
    (same period, states within ``100 tol``).

    Parameters
    ----------
    spatial : SpatialModel
        The drum (a prescribed layer).
    omega : float
        The constant drive.
    perturbed, random : int
        How many perturbed flat starts and random rest profiles (:data:`START_KINDS`).
    flat : bool
        Include the flat start itself.
    perturbation : float
        The standard deviation of the perturbed starts' tilts (radians).
    transient, max_period : int
        Avalanches discarded before the period is read, and the longest period looked for.
    tol : float
        The period tolerance (radians).
    rtol : float
        The solver's tolerance.
    seed : int or None
        Seed of the starts (``numpy.random.default_rng``).
    progress : callable, optional
        Called with the number of starts done after each.

    Returns
    -------
    AttractorSurvey
        The cycles reached (and continuous flow, if some start ran into it), each start's cycle, the settings.
    """
    spatial = _check_model(spatial)
    omega = check_finite("omega", omega, positive=True)
    perturbed = check_count("perturbed", perturbed, 0)
    random = check_count("random", random, 0)
    perturbation = check_finite("perturbation", perturbation, positive=True)
    transient = check_count("transient", transient, 0)
    max_period = check_count("max_period", max_period, 1)
    tol = check_finite("tol", tol, positive=True)
    if not (flat or perturbed or random):
        raise ParameterError("no starts: give flat, perturbed > 0 or random > 0")
    rng = np.random.default_rng(seed)
    starts = _starts(spatial, flat, perturbed, random, perturbation, rng)
    window = 3 * max_period
    cycles: list[np.ndarray] = []
    info: list[dict] = []
    assignment = []
    flowing = 0  # starts that ran into continuous flow
    for i, (_, th0) in enumerate(starts):
        try:
            orb = orbit(spatial, omega, th0, transient + window, rtol=rtol)
        except NoStop:
            assignment.append(-2)
            flowing += 1
            if progress is not None:
                progress(i + 1)
            continue
        p = detect_period(orb.states, tol=tol, max_period=max_period, window=window)
        if p == 0:
            assignment.append(-1)
        else:
            cyc = _canonical(orb.states[-p:])
            match = next((a for a, c in enumerate(cycles) if _same_cycle(c, cyc, 100 * tol)), None)
            if match is None:
                # the avalanches that end on the cycle's states, in the canonical order
                rows = orb.rows[-p:]
                first_state = orb.states[-p:]
                k0 = int(np.argmin(np.max(np.abs(first_state - cyc[0]), axis=1)))
                rows = rows[k0:] + rows[:k0]
                cycles.append(cyc)
                info.append({"rows": rows})
                match = len(cycles) - 1
            assignment.append(match)
        if progress is not None:
            progress(i + 1)
    symmetric_model = not spatial.disordered
    by_symmetry = [False] * len(cycles)
    if symmetric_model:
        # the mirror image of a cycle is a cycle of a mirror-symmetric model: add those no start reached
        for a in range(len(cycles)):
            twin = _canonical(mirror(cycles[a]))
            if any(_same_cycle(c, twin, 100 * tol) for c in cycles):
                continue
            orb = orbit(spatial, omega, twin[0], len(twin), rtol=rtol)
            if np.max(np.abs(orb.states[-1] - twin[0])) > 100 * tol:
                raise RuntimeError(
                    f"the mirror image of cycle {a} is not a cycle: the solver broke the mirror symmetry"
                )
            cycles.append(twin)
            info.append({"rows": orb.rows})
            by_symmetry.append(True)
    attractors = []
    for a, cyc in enumerate(cycles):
        rows = info[a]["rows"]
        self_mirror = symmetric_model and _same_cycle(cyc, mirror(cyc), 100 * tol)
        pointwise = symmetric_model and bool(np.max(np.abs(cyc - mirror(cyc))) <= 100 * tol)
        twin = None
        if symmetric_model and not self_mirror:
            twin = next((b for b, c in enumerate(cycles) if b != a and _same_cycle(c, mirror(cyc), 100 * tol)), None)
        attractors.append(
            Attractor(
                period=len(cyc), states=cyc,
                onsets=tuple(int(r["j_B"]) for r in rows), first=tuple(int(r["j_first"]) for r in rows),
                last=tuple(int(r["j_last"]) for r in rows), sizes=tuple(float(r["size"]) for r in rows),
                durations=tuple(float(r["duration"]) for r in rows), symmetric=pointwise,
                self_mirror=bool(self_mirror), mirror_of=twin, basin=sum(1 for x in assignment if x == a),
                by_symmetry=by_symmetry[a],
            )
        )  # fmt: skip
    if flowing:
        # continuous flow is an attractor too (one without rests): the last entry
        k = len(attractors)
        assignment = [k if x == -2 else x for x in assignment]
        attractors.append(
            Attractor(
                period=0, states=np.empty((0, spatial.interfaces)), onsets=(), first=(), last=(), sizes=(),
                durations=(), symmetric=False, self_mirror=False, mirror_of=None, basin=flowing, continuous=True,
            )
        )  # fmt: skip
    return AttractorSurvey(
        cells=spatial.cells, omega=omega, attractors=tuple(attractors), assignment=tuple(assignment),
        kinds=tuple(k for k, _ in starts), transient=transient, max_period=max_period, tol=tol, rtol=rtol, seed=seed,
    )  # fmt: skip


@dataclass(frozen=True)
class SymmetricStability:
    """The mirror-symmetric cycle at one ``omega`` and its multiplier (:func:`symmetric_stability`).

    ``period`` is the symmetric cycle's period within the symmetric subspace (0: none found up
    to ``max_period``; the multiplier is then that of the symmetric orbit after the transient).
    ``multiplier`` is the growth of a mirror-antisymmetric perturbation per avalanche, the
    geometric mean over whole cycles while it lies in ``[eps, growth_cap]`` (the linear range);
    above 1 the symmetric cycle is unstable. ``asymmetry`` is the perturbation's size after
    each avalanche, ``||theta - mirror(theta)||_inf / 2``.
    """

    cells: int
    omega: float
    period: int
    multiplier: float
    per_cycle: float
    cycles_measured: int
    eps: float
    asymmetry: tuple

    @property
    def stable(self) -> bool:
        return self.multiplier < 1.0

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["stable"] = self.stable
        return d


def symmetric_stability(
    spatial: SpatialModel,
    omega: float,
    *,
    eps: float = 1e-10,
    growth_cap: float = 1e-5,
    transient: int = 200,
    max_period: int = 12,
    measure: int = 60,
    tol: float = PERIOD_TOL,
    rtol: float = TRANSITION_RTOL,
) -> SymmetricStability:
    """The symmetric cycle of the flat start and its multiplier against an antisymmetric perturbation.

    The flat start is iterated within the symmetric subspace (:func:`orbit` with
    ``symmetric=True``) for ``transient`` avalanches and its period read; the state is then
    tilted by ``eps`` along ``a_j = (j - (N - 2)/2)``, scaled so that the asymmetry
    ``||theta - mirror(theta)||_inf / 2`` is ``eps``, and iterated freely for up to ``measure``
    avalanches. The multiplier is ``(A_end / A_start)^(1 / avalanches)`` over the whole cycles
    during which the asymmetry ``A`` stays below ``growth_cap``, or above ``eps^2`` when it decays.

    Raises
    ------
    ParameterError
        At ``N = 2`` (one interface: no antisymmetric direction), for a disordered surface (no
        mirror symmetry), or bad numbers.
    """
    spatial = _check_model(spatial)
    if spatial.interfaces < 2:
        raise ParameterError("cells = 2 has one interface: no antisymmetric perturbation (give cells >= 3)")
    if spatial.disordered:
        raise ParameterError("theta_m_spread > 0 breaks the mirror symmetry: no symmetric cycle to test")
    omega = check_finite("omega", omega, positive=True)
    eps = check_finite("eps", eps, positive=True)
    growth_cap = check_finite("growth_cap", growth_cap, positive=True)
    if not eps < growth_cap:
        raise ParameterError(f"eps = {eps:g} must be below growth_cap = {growth_cap:g}")
    window = 3 * max_period
    base = np.full(spatial.interfaces, spatial.model.theta_r)
    sym = orbit(spatial, omega, base, check_count("transient", transient, 0) + window, rtol=rtol, symmetric=True)
    p = detect_period(sym.states, tol=tol, max_period=max_period, window=window)
    m = spatial.interfaces
    a = np.arange(m) - 0.5 * (m - 1)
    a = a / np.max(np.abs(a))  # so that ||theta - mirror(theta)||_inf / 2 = eps
    th = sym.states[-1] + eps * a
    cyc = max(p, 1)
    asym = [float(np.max(np.abs(th - mirror(th))) / 2)]
    for _ in range(check_count("measure", measure, 1)):
        th, _row = rest_map(spatial, omega, th, rtol=rtol)
        asym.append(float(np.max(np.abs(th - mirror(th))) / 2))
        if asym[-1] > growth_cap or asym[-1] < eps * eps:
            break
    A = np.array(asym)
    # whole cycles inside the linear range
    inside = np.nonzero((A <= growth_cap) & (A >= eps * eps))[0]
    last = int(inside[-1]) if inside.size else 0
    ncyc = last // cyc
    if ncyc < 1:
        raise ParameterError(
            f"omega = {omega:g}: the perturbation left the linear range within one cycle; lower eps = {eps:g}"
        )
    k = ncyc * cyc
    per_aval = (A[k] / A[0]) ** (1.0 / k)
    return SymmetricStability(
        cells=spatial.cells, omega=omega, period=p, multiplier=float(per_aval), per_cycle=float(per_aval**cyc),
        cycles_measured=ncyc, eps=eps, asymmetry=tuple(asym),
    )  # fmt: skip
