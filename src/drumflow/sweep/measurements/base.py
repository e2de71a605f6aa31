"""What a sweep measurement is: :class:`Measurement`, and :class:`Variable`, one variable of its results."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...friction import DEFAULT_LAW, LAWS
from ...model import ParameterError

__all__ = ["Measurement", "Variable", "Result"]

#: One chunk's result, or one point's merged values (JSON-ready: it is saved as the point's file).
Result = dict[str, Any]


@dataclass(frozen=True)
class Variable:
    """One data variable of a measurement's results (its grid dimensions come first).

    Parameters
    ----------
    dims : tuple of str
        Its dimensions after the grid's (e.g. ``("phase", "bin")``); each is a dimension of
        the measurement's ``coords``.
    attrs : mapping
        Its netCDF attributes (``long_name``, CF ``flag_values`` ...); the units are added
        from :func:`drumflow.io.units_of`.
    dtype : str
        The stored type: ``"float64"``, or an integer type for codes.
    fill : float or int
        The value at a point not computed yet (``NaN``; ``-1`` for codes).

    Examples
    --------
    >>> Variable(attrs={"long_name": "omega_c"}).dtype
    'float64'
    >>> Variable(dtype="int8", fill=-1).fill
    -1
    """

    dims: tuple[str, ...] = ()
    attrs: Mapping[str, Any] = field(default_factory=dict)
    dtype: str = "float64"
    fill: float = math.nan


def no_check(opts: dict[str, Any], given: frozenset[str]) -> dict[str, Any]:
    """Return the options as they are (a measurement whose options need no check).

    Parameters
    ----------
    opts : dict
        The measurement's options, the defaults filled in.
    given : frozenset of str
        The names of the options the caller set (not used).

    Returns
    -------
    dict
        ``opts`` itself.
    """
    return opts


def no_coords(opts: Mapping[str, Any]) -> dict[str, tuple[str, np.ndarray, dict]]:
    """Return no extra coordinates (a measurement whose variables have no dimension beyond the grid's).

    Parameters
    ----------
    opts : mapping
        The measurement's options (not used).

    Returns
    -------
    dict
        An empty dict.
    """
    return {}


@dataclass(frozen=True)
class Measurement:
    """A measurement the sweep can run at each grid point.

    Parameters
    ----------
    name : str
        Its name on the command line (``drumflow sweep -m NAME``): the last name of the
        module that defines it (:mod:`drumflow.registry`).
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
    defaults : mapping
        Options and their default values.
    run : callable
        ``run(coords, chunk, n_chunks, seed, chunk_size, options) -> Result``: chunk ``chunk``
        of ``n_chunks`` at one point (one Dask task); ``seed`` is the chunk's
        :class:`numpy.random.SeedSequence` (:func:`drumflow.sweep.grid.chunk_seed`).
    merge : callable
        ``merge(chunks, options) -> Result``: the chunk results of one point, *in chunk
        order*, combined into the point's values (one entry per variable).
    variables : callable
        ``variables(options) -> {name: Variable}``: the data variables of the results.
    plot : str
        ``"module:function"`` of its figure, ``function(ds) -> Figure`` (resolved by
        :func:`drumflow.plotting.sweep.plot_sweep` when plotting, so that the workers never
        import matplotlib).
    check : callable
        ``check(options, given) -> options``: validates the options (defaults filled in,
        ``given`` the names the caller set), raising :class:`ParameterError`.
    coords : callable
        ``coords(options) -> {name: (dim, values, attrs)}``: extra coordinates (e.g.
        histogram bins).
    check_point : callable or None
        ``check_point(coords, options, chunk_size)``: refuses a grid point before any point
        runs (:class:`ParameterError`), e.g. through :func:`drumflow.limits.check_point`;
        ``None``: no check.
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
    variables: Callable[[Mapping[str, Any]], dict[str, Variable]]
    plot: str
    check: Callable[[dict[str, Any], frozenset[str]], dict[str, Any]] = no_check
    coords: Callable[[Mapping[str, Any]], dict[str, tuple[str, np.ndarray, dict]]] = no_coords
    check_point: Callable[[Mapping[str, float | None], Mapping[str, Any], int], None] | None = None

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
        The measurement's own options are checked by its ``check``.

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
            For an unknown option, a bad ``law`` or what ``check`` refuses.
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
        return self.check(opts, frozenset(options or {}))
