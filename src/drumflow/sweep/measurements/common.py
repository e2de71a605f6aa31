"""What several measurements share: the model of a grid point, exact merging of moments, point checks.

Merging: a chunk reports ``(n, mean, M2)`` of a quantity, ``M2 = sum (x - mean)^2``; chunks are
combined with Chan et al.'s pairwise update

.. math::

    n = n_a + n_b, \\quad \\bar x = \\bar x_a + \\delta\\, n_b / n, \\quad
    M_2 = M_{2,a} + M_{2,b} + \\delta^2 n_a n_b / n, \\qquad \\delta = \\bar x_b - \\bar x_a,

in chunk order, so that the result does not depend on which worker ran what.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ...friction import DEFAULT_LAW
from ...model import DrumModel, ParameterError
from ..grid import MODEL_DIMS

__all__ = ["model_of", "moments", "combine", "mean_std", "fixed_step", "check_run_point"]

#: ``(n, mean, M2)`` of a quantity.
Moments = tuple[int, float, float]


def model_of(coords: Mapping[str, float | None], opts: Mapping[str, Any] | None = None) -> DrumModel:
    """The :class:`DrumModel` of a grid point (friction law ``opts["law"]``, default the model's).

    Examples
    --------
    >>> model_of({"alpha": 1.0, "alpha1": 2.0, "beta": 0.5, "rho": 1e-3}).rho
    0.001
    """
    law = (opts or {}).get("law", DEFAULT_LAW)
    return DrumModel(**{d: float(coords[d]) for d in MODEL_DIMS}, law=law)  # type: ignore[arg-type]


def moments(x: np.ndarray) -> Moments:
    """``(n, mean, M2)`` of the finite values; ``M2 = sum (x - mean)^2``.

    Examples
    --------
    >>> moments(np.array([1.0, 3.0, np.nan]))
    (2, 2.0, 2.0)
    """
    x = x[np.isfinite(x)]
    if x.size == 0:
        return 0, 0.0, 0.0
    mean = float(x.mean())
    return int(x.size), mean, float(((x - mean) ** 2).sum())


def combine(a: Moments, b: Moments) -> Moments:
    """Chan et al.'s pairwise update of ``(n, mean, M2)`` (the module docstring).

    Examples
    --------
    >>> combine(moments(np.array([1.0])), moments(np.array([3.0]))) == moments(np.array([1.0, 3.0]))
    True
    """
    na, ma, qa = a
    nb, mb, qb = b
    n = na + nb
    if nb == 0:
        return a
    if na == 0:
        return b
    d = mb - ma
    return n, ma + d * nb / n, qa + qb + d * d * na * nb / n


def mean_std(m: Moments) -> tuple[float, float]:
    """Mean and standard deviation (``ddof = 1``, ``sqrt(M2 / (n - 1))``) of ``(n, mean, M2)``; NaN where undefined.

    Examples
    --------
    >>> mean_std((2, 2.0, 2.0))
    (2.0, 1.4142135623730951)
    """
    n, mean, q = m
    return (mean if n else math.nan), (math.sqrt(q / (n - 1)) if n > 1 else math.nan)


def fixed_step(noise: float, opts: Mapping[str, Any]) -> dict[str, Any]:
    """Integrator options of :func:`drumflow.simulate`: with noise the fixed-step Heun scheme at
    ``opts["dt"]``; without, the adaptive deterministic solver (which takes no ``dt``)."""
    return {"method": "heun", "dt": opts["dt"]} if noise > 0 else {}


def check_run_point(
    coords: Mapping[str, float | None],
    opts: Mapping[str, Any],
    chunk_size: int,
    *,
    dt: float | None,
    angle_range: bool = True,
) -> None:
    """The point check of a measurement whose chunks are runs of ``chunk_size`` avalanches at the point's omega.

    :func:`drumflow.limits.check_point` on the point's 0-D model (for the spatial drum: its
    friction law and rates), its message prefixed with the point.

    Parameters
    ----------
    coords : mapping
        The point's coordinates.
    opts : mapping
        The measurement's options (``law``).
    chunk_size : int
        Avalanches per chunk.
    dt : float or None
        The fixed step of the point's noisy runs, ``None`` where the steps are error-controlled.
    angle_range : bool
        Check the noise against the angle's range (see :func:`drumflow.limits.check_point`).

    Raises
    ------
    ParameterError
        ``"at the grid point ...: "`` and what :func:`drumflow.limits.check_point` refuses.
    """
    from ...limits import check_point

    omega, noise = coords.get("omega"), coords.get("noise") or 0.0
    if omega is None:
        return
    model = model_of(coords, opts)
    try:
        check_point(model, float(omega), float(noise), chunk_size, dt=dt, angle_range=angle_range)
    except ParameterError as exc:
        where = ", ".join(f"{k} = {v:g}" for k, v in coords.items() if v is not None)
        raise ParameterError(f"at the grid point {where}: {exc}") from None
