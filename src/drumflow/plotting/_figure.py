"""What the figure functions share."""

from __future__ import annotations

from matplotlib.figure import Figure, FigureBase

from ..model import ParameterError


def new_figure(fig: FigureBase | None, size: tuple[float, float]) -> FigureBase:
    """A fresh ``Figure`` of ``size`` inches, or ``fig`` (a Figure or SubFigure) cleared for reuse."""
    if fig is None:
        # a bare Figure (no pyplot): nothing global, safe in any backend
        return Figure(figsize=size, layout="constrained")
    if not isinstance(fig, FigureBase):
        raise ParameterError(f"fig must be a matplotlib Figure, not {type(fig).__name__}")
    fig.clear()
    return fig
