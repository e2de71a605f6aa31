"""Grids of a parameter sweep: axis syntax, grid points and per-chunk seeds.

A sweep's grid is the Cartesian product of a few axes, each one of the
dimensions in :data:`DIMS`. Every grid point is a full set of coordinates: the
gridded values plus the base value of each dimension that is not gridded.

Seeds are derived from values, not positions: the noise of chunk ``k`` at a
point is ``SeedSequence(seed, spawn_key=(words of the point's coordinates..., k))``.
A point therefore gets the same numbers whatever the grid around it, the number
of workers or the order in which chunks finish.
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import MISSING, dataclass, fields
from itertools import product

import numpy as np

from ..model import DrumModel, ParameterError

__all__ = [
    "DIMS",
    "MODEL_DIMS",
    "BASE_DEFAULTS",
    "Grid",
    "parse_axis",
    "point_words",
    "chunk_seed",
]

#: Dimensions a sweep can grid over, in the canonical order of the result's axes.
#: ``cells`` (the spatial drum's columns, ``spatial`` measurement) comes last so that the seed words of
#: the other dimensions keep their indices.
DIMS: tuple[str, ...] = ("alpha", "alpha1", "beta", "rho", "noise", "rate", "omega", "replicate", "cells")
MODEL_DIMS: tuple[str, ...] = ("alpha", "alpha1", "beta", "rho")
#: Value of a dimension that is not gridded (``None``: the measurement needs it gridded or does not use it).
#: The model parameters' values are :class:`drumflow.model.DrumModel`'s defaults (the paper's).
BASE_DEFAULTS: dict[str, float | None] = {
    **{f.name: f.default for f in fields(DrumModel) if f.name in MODEL_DIMS and f.default is not MISSING},
    "noise": 0.0,
    "rate": None,
    "omega": None,
    "replicate": 0.0,
    "cells": None,
}
#: Dimensions left out of a grid's ``base`` when unused, so that configurations made before they
#: existed keep their identity.
_OPTIONAL_DIMS: tuple[str, ...] = ("cells",)
#: Largest number of grid points (a guard against a typo such as ``1e-4:1e-3:100000``).
MAX_POINTS = 1_000_000

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_RANGE = re.compile(rf"^({_NUM}):({_NUM}):(\d+)(?::(lin|log))?$")
_SINGLE = re.compile(rf"^{_NUM}$")


def _check_value(name: str, x: float) -> float:
    """Range check of one coordinate value (model parameters are checked together later)."""
    if not math.isfinite(x):
        raise ParameterError(f"--{name}: {x!r} is not finite")
    if name in ("noise",) and x < 0:
        raise ParameterError(f"--{name}: {x:g} must be >= 0")
    if name in ("omega", "rate") + MODEL_DIMS and not x > 0:
        raise ParameterError(f"--{name}: {x:g} must be > 0")
    if name == "replicate" and (x < 0 or x != int(x)):
        raise ParameterError(f"replicate {x:g} must be a non-negative integer")
    if name == "cells" and (x < 2 or x != int(x)):
        raise ParameterError(f"--cells: {x:g} must be an integer >= 2 (columns of the spatial drum)")
    return x + 0.0  # -0.0 -> 0.0: the seed words use the bits


def parse_axis(name: str, text: str | Sequence[float] | float) -> tuple[float, ...]:
    """Parse one axis of the grid.

    Syntax (items separated by commas, their union sorted):

    - ``3e-4``: one value;
    - ``3e-4:4.8e-4:16``: 16 values evenly spaced from 3e-4 to 4.8e-4 inclusive;
    - ``1e-9:1e-6:4:log``: 4 values evenly spaced in ``log`` (both ends > 0);
    - ``0,1e-9,1e-8``: a list; ``0,1e-9:1e-7:3:log`` mixes both.

    A sequence of numbers is taken as the list of values.

    Parameters
    ----------
    name : str
        The dimension (one of :data:`DIMS`), for messages and range checks.
    text : str or sequence of float or float
        The axis in the syntax above, or its values.

    Returns
    -------
    tuple of float
        Sorted, distinct values.

    Raises
    ------
    ParameterError
        For an empty or malformed axis, a count below 2 in a range, log spacing
        with an end ``<= 0``, duplicate values or a value out of range.

    Examples
    --------
    >>> parse_axis("omega", "3e-4:4e-4:3")
    (0.0003, 0.00035, 0.0004)
    >>> parse_axis("noise", "0,1e-9:1e-7:3:log")
    (0.0, 1e-09, 1e-08, 1e-07)
    """
    if name not in DIMS:
        raise ParameterError(f"unknown grid dimension {name!r}; use one of {', '.join(DIMS)}")
    values: list[float] = []
    if isinstance(text, str):
        items = [s.strip() for s in text.split(",")]
        if not text.strip() or any(not s for s in items):
            raise ParameterError(f"--{name} {text!r}: empty grid item (syntax: v | start:stop:count[:log] | a,b,c)")
        for item in items:
            m = _RANGE.match(item)
            if m:
                a, b, n = float(m.group(1)), float(m.group(2)), int(m.group(3))
                if n < 2:
                    raise ParameterError(f"--{name} {item!r}: a range needs count >= 2 (write one value as is)")
                if n > MAX_POINTS:
                    raise ParameterError(f"--{name} {item!r}: count {n} exceeds {MAX_POINTS}")
                if a == b:
                    raise ParameterError(f"--{name} {item!r}: start and stop of a range must differ")
                if m.group(4) == "log":
                    if not (a > 0 and b > 0):
                        raise ParameterError(f"--{name} {item!r}: log spacing needs start and stop > 0")
                    values += np.geomspace(a, b, n).tolist()
                else:
                    values += np.linspace(a, b, n).tolist()
            elif _SINGLE.match(item):
                values.append(float(item))
            else:
                raise ParameterError(
                    f"--{name} {item!r}: not a number or a range start:stop:count[:log] (e.g. 3e-4:4.8e-4:16)"
                )
    else:
        try:
            values = [float(x) for x in np.atleast_1d(np.asarray(text, dtype=float)).ravel()]
        except (TypeError, ValueError):
            raise ParameterError(f"{name} = {text!r}: values must be numbers") from None
        if not values:
            raise ParameterError(f"{name}: empty axis")
    values = [_check_value(name, x) for x in values]
    out = sorted(values)
    dup = [a for a, b in zip(out, out[1:], strict=False) if a == b]
    if dup:
        raise ParameterError(f"--{name}: value {dup[0]:g} appears twice")
    return tuple(out)


@dataclass(frozen=True)
class Grid:
    """The Cartesian product of the gridded axes, plus the base value of every other dimension.

    Parameters
    ----------
    axes : tuple of (name, values)
        Gridded dimensions in canonical order (:data:`DIMS`), each with sorted values.
    base : tuple of (name, value)
        Every dimension that is not gridded, with its fixed value (``None``: unused).

    Examples
    --------
    >>> g = Grid.make({"omega": "3e-4:4e-4:3", "noise": "0,1e-9"})
    >>> g.dims, g.shape
    (('noise', 'omega'), (2, 3))
    """

    axes: tuple[tuple[str, tuple[float, ...]], ...]
    base: tuple[tuple[str, float | None], ...]

    @classmethod
    def make(cls, axes: Mapping[str, object], base: Mapping[str, float | None] | None = None) -> Grid:
        """Build and validate a grid from ``{dim: axis}`` (axis as in :func:`parse_axis`) and base values.

        Parameters
        ----------
        axes : mapping of str to axis
            ``{dimension: axis}``, each axis as :func:`parse_axis` takes it.
        base : mapping of str to float or None, optional
            Values of the dimensions that are not gridded (default :data:`BASE_DEFAULTS`).

        Returns
        -------
        Grid
            The validated grid.

        Raises
        ------
        ParameterError
            For an unknown dimension or a bad axis.

        Examples
        --------
        >>> Grid.make({"omega": [3e-4, 4e-4]}).shape
        (2,)
        """
        if not axes:
            raise ParameterError("the grid is empty: give at least one axis (e.g. --omega 3e-4:4.8e-4:16)")
        parsed = {}
        for name, spec in axes.items():
            if name not in DIMS:
                raise ParameterError(f"unknown grid dimension {name!r}; use one of {', '.join(DIMS)}")
            parsed[name] = parse_axis(name, spec)
        b = dict(BASE_DEFAULTS)
        for name, val in (base or {}).items():
            if name not in DIMS:
                raise ParameterError(f"unknown dimension {name!r}; use one of {', '.join(DIMS)}")
            if name in parsed:
                raise ParameterError(f"{name} is both gridded and fixed")
            b[name] = None if val is None else _check_value(name, float(val))
        grid = cls(
            axes=tuple((d, parsed[d]) for d in DIMS if d in parsed),
            base=tuple((d, b[d]) for d in DIMS if d not in parsed and not (d in _OPTIONAL_DIMS and b[d] is None)),
        )
        if grid.size > MAX_POINTS:
            raise ParameterError(f"the grid has {grid.size} points, more than {MAX_POINTS}")
        grid._check_models()
        return grid

    def _check_models(self) -> None:
        """Every combination of model parameters must be a valid :class:`DrumModel` (c > 1)."""
        ax = dict(self.axes)
        bs = dict(self.base)
        lists = [ax[d] if d in ax else (bs[d],) for d in MODEL_DIMS]
        for combo in product(*lists):
            DrumModel(**dict(zip(MODEL_DIMS, combo, strict=True)))

    @property
    def dims(self) -> tuple[str, ...]:
        return tuple(d for d, _ in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for _, v in self.axes)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    def coords(self, index: tuple[int, ...]) -> dict[str, float | None]:
        """All coordinates (gridded and base) of the point at ``index``, in canonical order.

        Parameters
        ----------
        index : tuple of int
            The point's index, one entry per gridded axis.

        Returns
        -------
        dict of str to float or None
            Every dimension's value at the point.

        Examples
        --------
        >>> g = Grid.make({"omega": "3e-4:4e-4:3", "noise": "0,1e-9"})
        >>> c = g.coords((1, 2))
        >>> c["noise"], c["omega"], c["alpha"]
        (1e-09, 0.0004, 1.0)
        """
        c = dict(self.base)
        for (d, vals), i in zip(self.axes, index, strict=True):
            c[d] = vals[i]
        return {d: c.get(d) for d in DIMS}

    def indices(self) -> Iterator[tuple[int, ...]]:
        """Grid indices in C order.

        Returns
        -------
        iterator of tuple of int
            Every point's index, the last axis fastest.

        Examples
        --------
        >>> list(Grid.make({"omega": [3e-4, 4e-4], "noise": [0.0, 1e-9]}).indices())
        [(0, 0), (0, 1), (1, 0), (1, 1)]
        """
        return product(*(range(n) for n in self.shape))

    def to_dict(self) -> dict:
        return {"axes": {d: list(v) for d, v in self.axes}, "base": dict(self.base)}

    @classmethod
    def from_dict(cls, d: Mapping) -> Grid:
        return cls(
            axes=tuple((k, tuple(float(x) for x in v)) for k, v in d["axes"].items()),
            base=tuple((k, None if v is None else float(v)) for k, v in d["base"].items()),
        )


def point_key(index: tuple[int, ...]) -> str:
    """File-name key of a grid point, e.g. ``p0003-0001``."""
    return "p" + "-".join(f"{i:04d}" for i in index) if index else "p"


def _bits(x: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def point_words(coords: Mapping[str, float | None]) -> tuple[int, ...]:
    """Integers that identify a point's coordinates exactly: ``(dim index, float64 bits)`` per used dimension."""
    words: list[int] = []
    for i, d in enumerate(DIMS):
        x = coords.get(d)
        if x is not None:
            words += [i, _bits(x)]
    return tuple(words)


def chunk_seed(seed: int, coords: Mapping[str, float | None], chunk: int) -> np.random.SeedSequence:
    """The seed of chunk ``chunk`` at a point: ``SeedSequence(seed, spawn_key=(*point_words, chunk))``.

    It depends only on the sweep's seed, the point's coordinate values and the
    chunk index, so results do not depend on the grid's shape, the number of
    workers or the order of completion.

    Parameters
    ----------
    seed : int
        The sweep's seed.
    coords : mapping of str to float or None
        The point's coordinates (:meth:`Grid.coords`).
    chunk : int
        The chunk's index at the point.

    Returns
    -------
    numpy.random.SeedSequence
        The chunk's seed.

    Examples
    --------
    >>> a = chunk_seed(0, {"omega": 3e-4, "noise": 1e-9}, 1)
    >>> b = chunk_seed(0, {"noise": 1e-9, "omega": 3e-4}, 1)
    >>> a.entropy, a.spawn_key == b.spawn_key, a.spawn_key[-1]
    (0, True, 1)
    """
    return np.random.SeedSequence(int(seed), spawn_key=(*point_words(coords), int(chunk)))
