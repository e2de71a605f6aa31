"""drumflow: the mean-field stick-slip model of granular avalanches in a rotating drum.

Benza, Nori & Pla, *Mean field theory of sandpile avalanches: from the
intermittent to the continuous flow regime*.

Public API
----------
DrumModel, ParameterError
    Validated model parameters and derived constants.
Protocol, constant, ramp, up_down, piecewise
    Driving protocols ``omega(t)``.
simulate, Run
    Run the model; the result holds the avalanche table.
paper
    The numbers the paper reports.

The names are loaded on first use (PEP 562): ``import drumflow`` imports nothing
heavy, ``drumflow.DrumModel()`` imports numpy only, and the compiled kernels
(numba) load with the first ``drumflow.simulate``. The function lives in the module
:mod:`drumflow.simulation` (named apart from it, as scipy's ``ivp`` module serves
``solve_ivp``), so importing that module never rebinds ``drumflow.simulate``.
"""

from __future__ import annotations

import importlib
import importlib.util

from ._version import __version__

__all__ = [
    "__version__",
    "COLUMNS",
    "PHASES",
    "DrumModel",
    "ParameterError",
    "Protocol",
    "constant",
    "piecewise",
    "ramp",
    "up_down",
    "Run",
    "simulate",
    "paper",
]

#: public name -> the submodule that defines it
_LAZY = {
    "COLUMNS": "avalanches",
    "PHASES": "avalanches",
    "DrumModel": "model",
    "ParameterError": "model",
    "Protocol": "protocol",
    "constant": "protocol",
    "piecewise": "protocol",
    "ramp": "protocol",
    "up_down": "protocol",
    "Run": "run",
    "simulate": "simulation",
}


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    elif not name.startswith("_") and importlib.util.find_spec(f".{name}", __name__) is not None:
        value = importlib.import_module(f".{name}", __name__)  # a submodule: drumflow.paper, drumflow.friction, ...
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
