"""Parameter sweeps of the drum model on Dask: grids, measurements, resumable reproducible results.

>>> from drumflow.sweep import make_config, run_sweep
>>> cfg = make_config("regime", {"omega": "4.6e-4:4.8e-4:5", "noise": "0,1e-9"})  # doctest: +SKIP
>>> res = run_sweep(cfg, "regime.nc", workers=2)                                  # doctest: +SKIP
>>> res.dataset.regime                                                             # doctest: +SKIP

Modules
-------
grid
    Axis syntax (``start:stop:count[:log]``, lists), grid points, chunk seeds.
measurements
    One module per measurement (``stats``, ``regime``, ``ramp``, ``slowdown``, ``spatial``, as
    registered in :mod:`drumflow.registry`): one chunk's work, the merge, the variables, the figure.
config
    :class:`SweepConfig` (everything that fixes the numbers) and :func:`make_config`.
store
    One atomic file per finished point, the merged netCDF file.
engine
    :func:`run_sweep`: the Dask client or embedded ``LocalCluster``, the task loop.
"""

from .config import SweepConfig, coexistence_window, make_config, window_omegas
from .engine import SweepResult, default_workers, run_sweep
from .grid import BASE_DEFAULTS, DIMS, Grid, chunk_seed, parse_axis
from .measurements import MEASUREMENTS, REGIME_CODES, Measurement, get_measurement
from .store import read_dataset

__all__ = [
    "BASE_DEFAULTS",
    "DIMS",
    "MEASUREMENTS",
    "REGIME_CODES",
    "Grid",
    "Measurement",
    "SweepConfig",
    "SweepResult",
    "chunk_seed",
    "coexistence_window",
    "default_workers",
    "get_measurement",
    "load_sweep",
    "make_config",
    "parse_axis",
    "read_dataset",
    "run_sweep",
    "window_omegas",
]


def load_sweep(path):
    """The results Dataset of a sweep and its :class:`SweepConfig`.

    Parameters
    ----------
    path : str or os.PathLike
        The merged netCDF file of :func:`run_sweep`.

    Returns
    -------
    dataset : xarray.Dataset
        The results, in memory.
    config : SweepConfig
        The configuration that made them.

    Raises
    ------
    drumflow.ParameterError
        If the file is missing, unreadable or not a sweep's results.

    Examples
    --------
    >>> ds, cfg = load_sweep("stats.nc")  # doctest: +SKIP
    >>> cfg.measurement  # doctest: +SKIP
    'stats'

    (Skipped: needs the results file of a sweep, which :func:`run_sweep` writes.) A
    missing file:

    >>> load_sweep("no-such-file.nc")
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: results file 'no-such-file.nc' does not exist
    """
    import json

    from ..model import ParameterError

    ds = read_dataset(path)
    text = ds.attrs.get("config")
    if not text:
        raise ParameterError(f"{str(path)!r} is not the result of a drumflow sweep (no 'config' attribute)")
    return ds, SweepConfig.from_dict(json.loads(text))
