"""The configuration of a sweep: everything that determines its numbers.

Two runs with the same configuration give identical results; the configuration
is stored with the results (``config.json`` beside the per-point files and the
``config`` attribute of the netCDF file) and an existing output made with a
different configuration is refused unless it is overwritten.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._version import __version__
from ..io import to_jsonable
from ..model import ParameterError, check_count
from .grid import DIMS, Grid
from .measurements import Measurement, get_measurement

__all__ = ["SweepConfig", "make_config", "coexistence_window", "window_omegas", "CONFIG_FORMAT"]

#: Version of the on-disk layout (part files and attributes).
CONFIG_FORMAT = 1
#: Largest number of chunks per point.
MAX_CHUNKS = 1_000_000


@dataclass(frozen=True)
class SweepConfig:
    """A validated sweep configuration.

    Parameters
    ----------
    measurement : str
        A registered measurement's name (:func:`drumflow.registry.measurement_names`; see
        :mod:`drumflow.sweep.measurements`).
    grid : Grid
        The grid points.
    seed : int
        The sweep's seed; chunk ``k`` at a point gets
        ``SeedSequence(seed, spawn_key=(coordinates..., k))``.
    chunk_size : int
        Work per chunk (one Dask task), in the measurement's unit (avalanches for ``stats``).
    chunks : int
        Chunks per point (1 at a noise-free point where every chunk would be identical).
    options : tuple of (name, value)
        The measurement's options, defaults filled in.
    notes : tuple of (name, value)
        Derived facts recorded with the configuration (e.g. the coexistence window
        that placed extra ``omega`` points).
    version : str
        The package version that made the results.

    Examples
    --------
    >>> cfg = make_config("stats", {"omega": "3e-4:4e-4:3", "noise": "0,1e-9"}, chunk_size=100)
    >>> cfg.measurement, cfg.grid.shape, cfg.chunk_size
    ('stats', (2, 3), 100)
    """

    measurement: str
    grid: Grid
    seed: int
    chunk_size: int
    chunks: int
    options: tuple[tuple[str, Any], ...]
    notes: tuple[tuple[str, Any], ...] = ()
    version: str = __version__

    @property
    def spec(self) -> Measurement:
        return get_measurement(self.measurement)

    @property
    def options_dict(self) -> dict[str, Any]:
        return dict(self.options)

    def n_chunks(self, coords: Mapping[str, float | None]) -> int:
        """Chunks (tasks) at a point.

        Parameters
        ----------
        coords : mapping of str to float or None
            The point's coordinates (:meth:`Grid.coords`).

        Returns
        -------
        int
            The number of chunks; 1 where the measurement is deterministic at the point.

        Examples
        --------
        >>> cfg = make_config("stats", {"omega": "3e-4:4e-4:3", "noise": "0,1e-9"}, chunk_size=100)
        >>> cfg.n_chunks(cfg.grid.coords((0, 0)))
        1
        """
        return self.spec.n_chunks(coords, self.chunks)

    def n_tasks(self) -> int:
        """Chunks over the whole grid.

        Returns
        -------
        int
            The sum of :meth:`n_chunks` over the grid.

        Examples
        --------
        >>> cfg = make_config("stats", {"omega": "3e-4:4e-4:3", "noise": "0,1e-9"}, chunk_size=100)
        >>> cfg.n_tasks()
        6
        """
        return sum(self.n_chunks(self.grid.coords(i)) for i in self.grid.indices())

    def to_dict(self) -> dict:
        """JSON-ready dictionary (what is stored with the results).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> cfg = make_config("stats", {"omega": "3e-4:4e-4:3", "noise": "0,1e-9"}, chunk_size=100)
        >>> d = cfg.to_dict()
        >>> d["measurement"], d["seed"]
        ('stats', 0)
        """
        return to_jsonable(
            {
                "format": CONFIG_FORMAT,
                "measurement": self.measurement,
                "grid": self.grid.to_dict(),
                "seed": self.seed,
                "chunk_size": self.chunk_size,
                "chunk_unit": self.spec.chunk_unit,
                "chunks": self.chunks,
                "options": dict(self.options),
                "notes": dict(self.notes),
                "drumflow_version": self.version,
            }
        )

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True, allow_nan=False)

    @property
    def identity(self) -> str:
        """SHA-256 of the canonical JSON: equal identities, equal results.

        Examples
        --------
        >>> cfg = make_config("stats", {"omega": "3e-4:4e-4:3", "noise": "0,1e-9"}, chunk_size=100)
        >>> same = make_config("stats", {"omega": "3e-4:4e-4:3", "noise": "0,1e-9"}, chunk_size=100)
        >>> len(cfg.identity), cfg.identity == same.identity
        (64, True)
        """
        return hashlib.sha256(self.to_json().encode()).hexdigest()

    @classmethod
    def from_dict(cls, d: Mapping) -> SweepConfig:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        d : mapping
            A dictionary from :meth:`to_dict` (or its JSON).

        Returns
        -------
        SweepConfig
            The configuration.

        Examples
        --------
        >>> cfg = make_config("stats", {"omega": "3e-4:4e-4:3", "noise": "0,1e-9"}, chunk_size=100)
        >>> SweepConfig.from_dict(cfg.to_dict()) == cfg
        True
        """
        if d.get("format") != CONFIG_FORMAT:
            raise ParameterError(f"sweep configuration format {d.get('format')!r} is not {CONFIG_FORMAT}")
        return cls(
            measurement=d["measurement"],
            grid=Grid.from_dict(d["grid"]),
            seed=int(d["seed"]),
            chunk_size=int(d["chunk_size"]),
            chunks=int(d["chunks"]),
            options=tuple(sorted(d["options"].items())),
            notes=tuple(sorted(d.get("notes", {}).items())),
            version=d["drumflow_version"],
        )


def make_config(
    measurement: str,
    axes: Mapping[str, Any],
    *,
    base: Mapping[str, float | None] | None = None,
    seed: int = 0,
    chunk_size: int | None = None,
    chunks: int | None = None,
    options: Mapping[str, Any] | None = None,
    notes: Mapping[str, Any] | None = None,
) -> SweepConfig:
    """Build and validate a :class:`SweepConfig`.

    Parameters
    ----------
    measurement : str
        A registered measurement's name (:func:`drumflow.registry.measurement_names`).
    axes : mapping
        ``{dimension: axis}``, the axis a string (:func:`drumflow.sweep.grid.parse_axis`
        syntax) or a sequence of numbers; dimensions from :data:`drumflow.sweep.grid.DIMS`
        (``replicate`` takes integers ``0, 1, ...``: independent seeds).
    base : mapping, optional
        Fixed values of dimensions that are not gridded (default: the paper's
        model, ``noise = 0``).
    seed : int
        The sweep's seed (``>= 0``).
    chunk_size, chunks : int, optional
        Work per task and tasks per point (the measurement's defaults).
    options : mapping, optional
        The measurement's options (e.g. ``dt``, ``hist_bins``).
    notes : mapping, optional
        Derived facts to record with the configuration.

    Returns
    -------
    SweepConfig
        The validated configuration.

    Raises
    ------
    ParameterError
        For an unknown measurement or option, a dimension the measurement does
        not use, a missing dimension it needs, a bad grid or bad counts.

    Examples
    --------
    >>> cfg = make_config("stats", {"omega": "3e-4:4e-4:3", "noise": "0,1e-9"}, chunk_size=100)
    >>> cfg.grid.dims, cfg.grid.shape
    (('noise', 'omega'), (2, 3))
    """
    spec = get_measurement(measurement)
    axes = dict(axes)
    for d in axes:
        if d in DIMS and d not in spec.uses:
            raise ParameterError(
                f"--{d} is not used by the {measurement!r} measurement (it grids over {', '.join(spec.uses)})"
            )
    b = dict(base or {})
    for d, v in list(b.items()):
        if d in DIMS and d not in spec.uses and v is not None:
            raise ParameterError(f"{d} is not used by the {measurement!r} measurement")
    for d in DIMS:
        if d not in spec.uses and d not in axes:
            b[d] = None
    grid = Grid.make(axes, b)
    coords0 = grid.coords(tuple(0 for _ in grid.dims))
    for d in spec.needs:
        if coords0[d] is None:
            raise ParameterError(f"the {measurement!r} measurement needs --{d} (a value or a grid)")
    seed = check_count("seed", seed, 0, 2**63 - 1)
    chunk_size = check_count("chunk_size", spec.chunk_size if chunk_size is None else chunk_size, 1, 10**9)
    chunks = check_count("chunks", spec.chunks if chunks is None else chunks, 1, MAX_CHUNKS)
    opts = spec.check_options(options)
    if spec.check_point is not None:  # every point, before any point runs: a bad one is refused at once
        for index in grid.indices():
            spec.check_point(grid.coords(index), opts, chunk_size)
    return SweepConfig(
        measurement=measurement,
        grid=grid,
        seed=seed,
        chunk_size=chunk_size,
        chunks=chunks,
        options=tuple(sorted(opts.items())),
        notes=tuple(sorted((notes or {}).items())),
    )


def coexistence_window(model=None, *, tol: float = 1e-11) -> tuple[float, float]:
    """``(omega_H, omega_end)``: where the steady flow becomes stable and where stick-slip ends, ``D0 = 0``.

    ``omega_H`` is the (subcritical) Hopf point of the steady branch
    (:func:`drumflow.analysis.steady.hopf_point`): above it the steady flow is
    linearly stable. ``omega_end`` is the largest fixed ``omega`` at which a run
    from rest keeps stopping (:func:`drumflow.analysis.steady.find_cycle_end`,
    bisection to ``tol``). In between, both regimes coexist: the run's history
    decides. At the paper's parameters the window is about 1.5e-7 wide.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    tol : float
        Tolerance of :func:`drumflow.analysis.steady.find_cycle_end`.

    Returns
    -------
    tuple of float
        ``(omega_H, omega_end)``.

    Examples
    --------
    >>> lo, hi = coexistence_window()
    >>> round(lo, 10), round(hi - lo, 10)
    (0.0004739715, 1.511e-07)
    """
    from ..analysis.steady import find_cycle_end, hopf_point
    from ..model import DrumModel

    model = DrumModel() if model is None else model
    wh = hopf_point(model).omega_hopf
    we = find_cycle_end(model, tol=tol)
    return float(wh), float(we)


def window_omegas(n: int, model=None) -> tuple[tuple[float, ...], dict[str, float]]:
    """``n`` drives evenly spaced across the coexistence window, a quarter of its width beyond each end.

    Returns the drives and ``{"omega_hopf", "omega_cycle_end"}`` (for the configuration's notes).
    An even grid over the intermittent range misses the window: it is about
    ``1e-3`` of that range wide.

    Parameters
    ----------
    n : int
        Number of drives, ``>= 1``.
    model : DrumModel or None
        Parameters (the paper's defaults if None).

    Returns
    -------
    omegas : tuple of float
        The drives, increasing.
    notes : dict of str to float
        ``omega_hopf`` and ``omega_cycle_end``.

    Raises
    ------
    ParameterError
        If there is no coexistence window (``omega_H >= omega_end``).

    Examples
    --------
    >>> omegas, notes = window_omegas(5)
    >>> len(omegas), omegas[0] < notes["omega_hopf"] < notes["omega_cycle_end"] < omegas[-1]
    (5, True)
    """
    n = check_count("omega window points", n, 2, 10_000)
    wh, we = coexistence_window(model)
    d = we - wh
    if not d > 0:  # pragma: no cover - not seen at any tested parameters
        raise ParameterError(f"no coexistence window: omega_H = {wh:.10g} >= omega_end = {we:.10g}")
    w = np.linspace(wh - 0.25 * d, we + 0.25 * d, n)
    return tuple(float(x) for x in w), {"omega_hopf": wh, "omega_cycle_end": we}
