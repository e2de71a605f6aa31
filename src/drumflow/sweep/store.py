"""Where a sweep keeps its results: one small file per finished point, and the merged netCDF.

Layout for ``--out RESULTS.nc``::

    RESULTS.nc                 the merged xarray.Dataset (written at the end of every run)
    RESULTS.nc.parts/
        config.json            the configuration (its identity guards against mixing sweeps)
        p0003-0001.json        one finished grid point (indices into the grid's axes)

Every file is written by :func:`drumflow.io.atomic_write`: to a temporary file in
the same folder, renamed over its target (``os.replace`` is atomic on POSIX) with
the usual mode (or the replaced file's), so a killed process leaves
either the old file or the new one, never half of one. Point files are JSON:
``float.__repr__`` round-trips float64 exactly, and one file per point costs
nothing next to the point's computing.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_write, to_jsonable, units_of, write_error
from ..model import ParameterError
from .config import SweepConfig
from .grid import DIMS, point_key

__all__ = ["Store", "assemble", "read_dataset", "netcdf_engine"]


def netcdf_engine() -> str:
    """The xarray engine that writes the results: ``h5netcdf`` (netCDF4) when h5py is installed.

    ``h5netcdf`` needs the ``h5py`` library (its ``[h5py]`` extra); without it the
    results are written by scipy as netCDF3 (64-bit offset), which every netCDF
    reader opens as well.
    """
    if importlib.util.find_spec("h5netcdf") is not None and importlib.util.find_spec("h5py") is not None:
        return "h5netcdf"
    return "scipy"


#: One writer for the whole package (:func:`drumflow.io.atomic_write`); the names stay for callers.
_oserror = write_error


def _write_json(path: Path, obj: Any, what: str) -> None:
    text = json.dumps(to_jsonable(obj), allow_nan=False, sort_keys=True)

    atomic_write(path, lambda tmp: Path(tmp).write_text(text + "\n"), what)


def _differences(a: Mapping, b: Mapping) -> list[str]:
    keys = sorted(set(a) | set(b))
    return [k for k in keys if a.get(k) != b.get(k)]


class Store:
    """The results folder of one sweep (see the module docstring).

    Use :meth:`open`; it checks the output path, compares an existing
    configuration with this one and removes stale temporary files.
    """

    def __init__(self, config: SweepConfig, out: Path) -> None:
        self.config = config
        self.out = out
        self.parts = out.with_name(out.name + ".parts")
        self.identity = config.identity
        self.fresh = False
        #: Overridable for tests of a failing disk: ``writer(path, obj, what)``.
        self.writer: Callable[[Path, Any, str], None] = _write_json

    # ---------------------------------------------------------------- opening
    @classmethod
    def open(cls, config: SweepConfig, out: str | os.PathLike, *, overwrite: bool = False) -> Store:
        """Prepare ``out`` (a ``.nc`` path) for ``config``.

        Raises
        ------
        ParameterError
            If the path is unusable, or if results of a different configuration are
            there and ``overwrite`` is false.
        """
        p = Path(out)
        if p.suffix.lower() != ".nc":
            raise ParameterError(f"--out {str(p)!r}: the results file must end in .nc (netCDF)")
        parent = p.parent if str(p.parent) else Path(".")
        if not parent.is_dir():
            raise ParameterError(f"--out {str(p)!r}: folder {str(parent)!r} does not exist")
        if p.is_dir():
            raise ParameterError(f"--out {str(p)!r} is a folder")
        if not os.access(parent, os.W_OK):
            raise ParameterError(f"--out {str(p)!r}: folder {str(parent)!r} is not writable")
        store = cls(config, p)
        old = store._existing_config()
        if old is not None and not p.exists() and not any(store.parts.glob("p*.json")):
            old = None  # an earlier attempt computed nothing (e.g. the scheduler was unreachable)
            store._remove_all()
        if old is not None and old.get("identity") != store.identity:
            if not overwrite:
                diff = _differences(old.get("config", {}), config.to_dict())
                what = ", ".join(diff) if diff else "unreadable configuration"
                raise ParameterError(
                    f"{str(p)!r} holds results of a different sweep configuration (differs in: {what}); "
                    "use --overwrite to replace them, or another --out"
                )
            store._remove_all()
            old = None
        #: Whether this call starts the results from nothing (then a failure before any point
        #: is saved removes what it made, see :meth:`discard_if_empty`).
        store.fresh = not store.parts.exists() and not p.exists()
        try:
            store.parts.mkdir(exist_ok=True)
        except OSError as exc:
            raise _oserror("folder", store.parts, exc) from None
        for f in store.parts.glob(".*.tmp"):  # left by a killed process
            f.unlink(missing_ok=True)
        if not (store.parts / "config.json").is_file():
            store.writer(store.parts / "config.json", {"identity": store.identity, "config": config.to_dict()}, "file")
        if p.exists() and not any(store.parts.glob("p*.json")):
            store._recover_from_dataset()
        return store

    def _existing_config(self) -> dict | None:
        """``{"identity", "config"}`` of results already at this path, or None."""
        cfg = self.parts / "config.json"
        if cfg.is_file():
            try:
                return json.loads(cfg.read_text())
            except (OSError, ValueError):
                return {}
        if self.out.exists():
            try:
                ds = read_dataset(self.out)
            except ParameterError:
                return {}
            text = ds.attrs.get("config")
            ds.close()
            if not text:
                return {}
            d = json.loads(text)
            return {"identity": SweepConfig.from_dict(d).identity, "config": d}
        return None

    def discard_if_empty(self) -> bool:
        """Remove the parts folder made by :meth:`open` if this sweep started from nothing and
        saved no point (an unreachable scheduler, say): nothing is left behind. Returns whether it did."""
        if self.fresh and not self.out.exists() and not any(self.parts.glob("p*.json")):
            shutil.rmtree(self.parts, ignore_errors=True)
            return True
        return False

    def _remove_all(self) -> None:
        if self.parts.is_dir():
            shutil.rmtree(self.parts)
        if self.out.exists():
            self.out.unlink()

    def _recover_from_dataset(self) -> None:
        """Re-create point files from a merged file of the same configuration (its folder was deleted)."""
        ds = read_dataset(self.out)
        if "done" not in ds:
            return
        spec = self.config.spec
        names = list(spec.variables(self.config.options_dict))
        for idx in self.config.grid.indices():
            if not bool(ds["done"].values[idx]):
                continue
            values = {n: _cell(ds[n].values, idx) for n in names}
            self.write_point(idx, values)

    # ---------------------------------------------------------------- points
    def path_of(self, index: tuple[int, ...]) -> Path:
        return self.parts / f"{point_key(index)}.json"

    def write_point(self, index: tuple[int, ...], values: Mapping[str, Any]) -> Path:
        """Save one finished point atomically."""
        coords = self.config.grid.coords(index)
        obj = {"identity": self.identity, "index": list(index), "coords": coords, "values": dict(values)}
        path = self.path_of(index)
        self.writer(path, obj, "results file")
        return path

    def read_point(self, index: tuple[int, ...]) -> dict[str, Any] | None:
        """The values of a saved point, or None if absent or not this sweep's (then it is recomputed)."""
        path = self.path_of(index)
        try:
            obj = json.loads(path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError):
            return None
        if obj.get("identity") != self.identity or tuple(obj.get("index", ())) != tuple(index):
            return None
        return obj["values"]

    def done(self) -> dict[tuple[int, ...], dict[str, Any]]:
        """All saved points of this sweep, by grid index."""
        out = {}
        for idx in self.config.grid.indices():
            v = self.read_point(idx)
            if v is not None:
                out[idx] = v
        return out

    # ---------------------------------------------------------------- merged file
    def write_dataset(self, ds) -> None:
        """Write the merged Dataset to ``out`` atomically."""
        atomic_write(self.out, lambda tmp: ds.to_netcdf(tmp, engine=netcdf_engine()), "results file")


def _cell(arr: np.ndarray, idx: tuple[int, ...]) -> Any:
    x = arr[idx]
    return x.tolist() if isinstance(x, np.ndarray) else x.item()


def assemble(config: SweepConfig, points: Mapping[tuple[int, ...], Mapping[str, Any]]):
    """The sweep's :class:`xarray.Dataset` from its finished points (missing points: NaN, ``done = 0``).

    The grid's dimensions are the coordinates; fixed dimensions are scalar
    coordinates; the configuration (JSON) and the package version are attributes.
    """
    import xarray as xr

    grid = config.grid
    spec = config.spec
    opts = config.options_dict
    extra = spec.coords(opts)
    sizes = {dim: len(vals) for _, (dim, vals, _) in extra.items()}
    data_vars = {}
    for name, var in spec.variables(opts).items():
        shape = grid.shape + tuple(sizes[d] for d in var.dims)
        arr = np.full(shape, var.fill, dtype=var.dtype)  # the fill stays where a point is not computed
        for idx, vals in points.items():
            arr[idx] = np.asarray(vals[name], dtype=arr.dtype)
        data_vars[name] = (grid.dims + tuple(var.dims), arr, _with_units(name, var.attrs))
    done = np.zeros(grid.shape, dtype=np.int8)
    for idx in points:
        done[idx] = 1
    data_vars["done"] = (grid.dims, done, _with_units("done", {"long_name": "1 where the point has been computed"}))
    coords: dict[str, Any] = {
        d: (d, np.asarray(v, dtype=float), _with_units(d, _COORD_ATTRS.get(d, {}))) for d, v in grid.axes
    }
    for d, v in grid.base:
        if v is not None:
            coords[d] = ((), float(v), _with_units(d, _COORD_ATTRS.get(d, {})))
    for name, (dim, vals, attrs) in extra.items():
        if np.asarray(vals).dtype.kind in "OSU":  # labels (the phases): a long name, no units
            coords[name] = (dim, vals, {"long_name": _LABEL_NAMES.get(name, name), **attrs})
        else:
            coords[name] = (dim, vals, _with_units(name, attrs))
    ds = xr.Dataset(data_vars=data_vars, coords=coords)
    ds.attrs = {
        "title": f"drumflow parameter sweep ({config.measurement})",
        "measurement": config.measurement,
        "drumflow_version": config.version,
        "config": config.to_json(),
        "config_identity": config.identity,
        "seed": config.seed,
        "chunk_size": config.chunk_size,
        "chunk_unit": spec.chunk_unit,
        "chunks": config.chunks,
        "n_points": grid.size,
        "n_points_done": len(points),
        "complete": int(len(points) == grid.size),
    }
    for k, v in config.notes:
        ds.attrs[k] = v
    return ds


_COORD_ATTRS = {
    "omega": {"long_name": "drum angular velocity omega"},
    "noise": {"long_name": "noise strength D0: <eta(t) eta(t')> = D0 delta(t - t')"},
    "rate": {"long_name": "ramp rate |d omega / dt|"},
    "replicate": {"long_name": "replicate (independent seeds)"},
    "alpha": {"long_name": "dry-friction coefficient alpha"},
    "alpha1": {"long_name": "velocity scale alpha1 of the dry-friction weakening"},
    "beta": {"long_name": "collisional friction coefficient beta"},
    "rho": {"long_name": "mass-transport rate rho"},
    "cells": {"long_name": "columns N of the spatial drum (N - 1 interfaces)"},
}
assert set(_COORD_ATTRS) == set(DIMS)

#: Long names of the label coordinates (strings, without units).
_LABEL_NAMES = {"phase": "avalanche phase (tau_A: loading, tau_B, tau_C, tau_D: the slip)"}


def _with_units(name: str, attrs: Mapping[str, Any]) -> dict[str, Any]:
    """``attrs`` with the variable's ``units`` (:func:`drumflow.io.units_of`, the model's units;
    ``tests/test_io.py`` checks that every variable has them) and a ``long_name`` (the name itself
    where the measurement gives none)."""
    out = {"long_name": name, **attrs}
    units = units_of(name)
    if units is not None:
        out.setdefault("units", units)
    return out


def read_dataset(path: str | os.PathLike):
    """Open a sweep's netCDF results fully into memory (the file is closed again).

    Parameters
    ----------
    path : str or os.PathLike
        The netCDF file.

    Returns
    -------
    xarray.Dataset
        The file's contents, loaded.

    Raises
    ------
    ParameterError
        If the file is missing or not readable as netCDF.

    Examples
    --------
    >>> ds = read_dataset("stats.nc")  # doctest: +SKIP

    (Skipped: needs the results file of a sweep, which :func:`~drumflow.sweep.run_sweep` writes.)
    """
    import xarray as xr

    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"results file {str(p)!r} does not exist")
    try:
        with xr.open_dataset(p) as ds:  # the engine is detected: netCDF4 or netCDF3
            return ds.load()
    except (OSError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if "match in any of xarray's" in first:
            first = "not a netCDF file"
        raise ParameterError(f"could not read {str(p)!r} as netCDF: {first}") from None
