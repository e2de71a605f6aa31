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
"""

from ._version import __version__
from .avalanches import COLUMNS, PHASES
from .model import DrumModel, ParameterError
from .protocol import Protocol, constant, piecewise, ramp, up_down
from .simulate import Run, simulate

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
]
