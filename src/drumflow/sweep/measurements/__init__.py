"""What a sweep measures at each grid point, one chunk at a time: one module per measurement.

A measurement is a module registered in :data:`drumflow.registry.ANALYSES` (an analysis's
``measurements``) that defines ``MEASUREMENT``, a :class:`Measurement` whose ``name`` is the
module's last name. It holds everything about the measurement, as plain functions so that Dask
can ship them: its options and their check, ``run`` (one chunk at one point), ``merge`` (the
chunks of a point, in chunk order: sums and counts exactly, means and variances with Chan's
pairwise formula, :mod:`.common`, so that the result does not depend on which worker ran what),
its variables (:class:`Variable`: dimensions, attributes, stored type) and extra coordinates,
and its figure (``plot``, a ``"module:function"`` string resolved only when plotting).

The package's measurements: :mod:`.regime`, :mod:`.slowdown`, :mod:`.ramp`, :mod:`.stats`,
:mod:`.spatial`. ``tests/test_sweep_registry.py`` registers one more, as a recipe.

:data:`MEASUREMENTS` holds the measurements registered when this package is imported;
:func:`get_measurement` reads the registry at each call, so that a measurement registered
later in the process is found by :func:`drumflow.sweep.make_config`, the sweep's tasks and
:func:`drumflow.plotting.sweep.plot_sweep` alike. (Workers in other processes import the
registry afresh: a measurement registered at run time reaches them only through
:data:`drumflow.registry.ANALYSES` itself.)
"""

from __future__ import annotations

from ... import registry
from ...model import ParameterError
from .base import Measurement, Result, Variable
from .common import model_of
from .regime import REGIME_CODES, classify, steady_state
from .spatial import SPATIAL_QUANTITIES, SPATIAL_REGIME_CODES, spatial_chunk_values, spatial_model_of
from .stats import QUANTITIES

__all__ = [
    "Measurement",
    "MEASUREMENTS",
    "REGIME_CODES",
    "SPATIAL_REGIME_CODES",
    "Variable",
    "get_measurement",
    "measurement_of",
    "model_of",
    # names of the measurement modules, importable from here as from the former single module
    "QUANTITIES",
    "SPATIAL_QUANTITIES",
    "Result",
    "classify",
    "spatial_chunk_values",
    "spatial_model_of",
    "steady_state",
]


def measurement_of(module: str) -> Measurement:
    """The ``MEASUREMENT`` of a registered measurement module.

    Parameters
    ----------
    module : str
        The module's path (an entry of an analysis's ``measurements``).

    Returns
    -------
    Measurement
        Its measurement.

    Raises
    ------
    TypeError
        If the module defines no :class:`Measurement` ``MEASUREMENT`` named by the module's last name.

    Examples
    --------
    >>> measurement_of("drumflow.sweep.measurements.ramp").chunk_unit
    'ramp'
    """
    m = getattr(registry.resolve(module), "MEASUREMENT", None)
    name = module.rsplit(".", 1)[-1]
    if not isinstance(m, Measurement) or m.name != name:
        raise TypeError(f"{module} must define MEASUREMENT, a Measurement named {name!r}; it has {m!r}")
    return m


def get_measurement(name: str) -> Measurement:
    """The measurement called ``name`` in the registry (:func:`drumflow.registry.measurement_names`).

    Parameters
    ----------
    name : str
        A measurement's name.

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
    >>> get_measurement("nothing")
    Traceback (most recent call last):
    ...
    drumflow.model.ParameterError: measurement 'nothing' is unknown; use one of regime, slowdown, ramp, stats, spatial
    """
    modules = dict(zip(registry.measurement_names(), registry.measurement_modules(), strict=True))
    if name not in modules:
        raise ParameterError(f"measurement {name!r} is unknown; use one of {', '.join(modules)}")
    return measurement_of(modules[name])


#: The registered measurements by name, in registry order (as at import; see :func:`get_measurement`).
MEASUREMENTS: dict[str, Measurement] = {
    name: measurement_of(module)
    for name, module in zip(registry.measurement_names(), registry.measurement_modules(), strict=True)
}
