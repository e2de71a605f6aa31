"""Root finding: bisection on a yes/no question, and every root of a function on a grid.

:func:`bisect_predicate` halves ``[lo, hi]`` with ``pred(lo)`` true and ``pred(hi)`` false
until ``hi - lo <= max(atol, rtol hi)`` or the two are adjacent floats;
:func:`roots_on_grid` brackets sign changes on a grid and polishes each by Brent's method.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq

__all__ = ["XTOL", "RTOL", "bisect_predicate", "roots_on_grid"]

#: Absolute and relative tolerances of Brent's method where a root is wanted to rounding.
XTOL = 1e-15
RTOL = 4.0 * np.finfo(float).eps


def bisect_predicate(
    pred: Callable[[float], bool], lo: float, hi: float, *, atol: float = 0.0, rtol: float = 0.0
) -> tuple[float, float]:
    """Shrink ``[lo, hi]`` (``pred(lo)`` true, ``pred(hi)`` false) by halving; returns the last bracket.

    Stops when ``hi - lo <= max(atol, rtol * hi)`` or when the midpoint is no longer
    strictly inside (adjacent floats). The end points are not evaluated: the caller
    has checked them.

    Parameters
    ----------
    pred : callable
        ``pred(x) -> bool``, true below the threshold and false above it.
    lo, hi : float
        The bracket, ``lo < hi``.
    atol, rtol : float
        Stop when ``hi - lo <= max(atol, rtol * hi)``.

    Returns
    -------
    tuple of float
        The last bracket ``(lo, hi)``.

    Examples
    --------
    >>> lo, hi = bisect_predicate(lambda x: x * x < 2.0, 1.0, 2.0, atol=1e-9)
    >>> round(lo, 6), hi - lo <= 1e-9
    (1.414214, True)
    """
    while hi - lo > max(atol, rtol * hi):
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:  # adjacent floats: the bracket cannot shrink further
            break
        if pred(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


def roots_on_grid(
    h: Callable[[float], float],
    grid: np.ndarray,
    values: np.ndarray | None = None,
    *,
    xtol: float = XTOL,
    rtol: float = RTOL,
    maxiter: int = 200,
) -> list[float]:
    """Every root of ``h`` that the sorted ``grid`` brackets, in increasing order.

    Grid points where ``h`` is exactly zero are roots; each sign change between
    neighbours is polished by :func:`scipy.optimize.brentq`.

    Parameters
    ----------
    h : callable
        ``h(x) -> float``.
    grid : numpy.ndarray
        Sorted points.
    values : numpy.ndarray, optional
        ``h`` on the grid (e.g. computed vectorised), to save the scalar evaluations.
    xtol, rtol : float
        Tolerances of :func:`scipy.optimize.brentq`.
    maxiter : int
        Iteration limit of :func:`scipy.optimize.brentq`.

    Returns
    -------
    list of float
        The roots, increasing.

    Examples
    --------
    >>> [round(r, 6) for r in roots_on_grid(np.sin, np.linspace(-1.0, 7.0, 9))]
    [0.0, 3.141593, 6.283185]
    """
    grid = np.asarray(grid, dtype=float)
    hv = np.array([h(float(t)) for t in grid]) if values is None else np.asarray(values, dtype=float)
    roots = [float(t) for t in grid[hv == 0.0]]
    sg = np.sign(hv)
    for k in np.flatnonzero(sg[:-1] * sg[1:] < 0):
        roots.append(brentq(h, grid[k], grid[k + 1], xtol=xtol, rtol=rtol, maxiter=maxiter))
    return sorted(roots)
