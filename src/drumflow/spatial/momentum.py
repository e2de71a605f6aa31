"""The terms the spatial drum leaves out, measured on its own profiles: advection of momentum and the pressure gradient.

Each interface obeys the paper's Newton law, ``dv_j/dt = sin(theta_j) - F(theta_j, v_j)``, with no
transport of momentum along the surface. A depth-averaged (Savage & Hutter 1989) momentum balance of
a layer of thickness ``H`` moving at ``v`` down a slope ``theta`` has two more terms, per unit mass and
in units of ``g``,

.. math::

    \\frac{Dv}{Dt} = \\sin\\theta - F(\\theta, v) \\;-\\; \\underbrace{v\\, \\partial_s v}_{\\text{advection}}
    \\;-\\; \\underbrace{K \\cos\\theta\\, \\partial_s H}_{\\text{pressure gradient}},

``s`` along the flow and ``K`` the earth-pressure coefficient (``K = 1`` here, the isotropic value).
:func:`neglected_terms` evaluates both on sampled profiles by central differences over the interior
interfaces that slide, each against the downslope pull ``sin(theta)``, and the Froude number
``Fr = v / sqrt(H cos(theta))``. ``H`` is the model's own layer, ``lambda l sin(theta)``
(:data:`drumflow.spatial.LAYERS`: ``L sin(theta)`` for ``"drum"``), or any other thickness given.
Both terms are odd under the model's mirror symmetry (``x -> L - x``, ``h -> -h`` swaps upstream and
downstream), so their size is also the size of the asymmetry the model cannot have.
``docs/spatial.md`` (*Momentum and asymmetry*) gives the measured values.
"""

from __future__ import annotations

import numpy as np

from ..model import ParameterError
from .model import SpatialModel

__all__ = ["neglected_terms"]

#: The quantiles reported for each ratio.
QUANTILES = (0.5, 0.99, 1.0)


def neglected_terms(spatial: SpatialModel, theta, v, *, thickness=None, v_min: float = 0.05) -> dict:
    """Advection and pressure gradient against the downslope pull, and the Froude number, on profiles.

    Parameters
    ----------
    spatial : SpatialModel
        The drum the profiles belong to (its spacing ``l`` and layer factor ``lambda``).
    theta, v : array_like
        Angles and velocities of the ``N - 1`` interfaces, one row per sample (``samples x (N - 1)``,
        or one profile).
    thickness : float or array_like, optional
        The flowing layer's thickness ``H`` in height units (grain diameters in the model's
        units), broadcast against ``theta``; default the model's own, ``lambda l sin(theta)``.
    v_min : float
        Interfaces count as flowing where ``v > v_min``.

    Returns
    -------
    dict
        ``n`` (flowing interior points), and for ``advection`` (``|v dv/ds| / sin(theta)``),
        ``pressure`` (``cos(theta) |dH/ds| / sin(theta)``) and ``froude`` (``v / sqrt(H cos(theta))``)
        their median, 99th percentile and largest value (keys ``"q50"``, ``"q99"``, ``"max"``).

    Raises
    ------
    ParameterError
        For profiles of the wrong width, fewer than three interfaces, or no flowing interior point.
    """
    th = np.atleast_2d(np.asarray(theta, dtype=float))
    vv = np.atleast_2d(np.asarray(v, dtype=float))
    m = spatial.interfaces
    if th.shape != vv.shape or th.shape[1] != m:
        raise ParameterError(f"theta and v must both be (samples, {m}) arrays (one column per interface)")
    if m < 3:
        raise ParameterError("the gradients need at least three interfaces (cells >= 4)")
    ell = spatial.spacing
    H = spatial.flux_factor * ell * np.sin(th) if thickness is None else np.broadcast_to(thickness, th.shape) * 1.0
    mid = (slice(None), slice(1, -1))
    flowing = vv[mid] > v_min
    if not flowing.any():
        raise ParameterError(f"no interior interface flows faster than v_min = {v_min:g}")
    pull = np.sin(th[mid])[flowing]
    adv = np.abs(vv[mid] * (vv[:, 2:] - vv[:, :-2]) / (2 * ell))[flowing] / pull
    pres = (np.cos(th[mid]) * np.abs(H[:, 2:] - H[:, :-2]) / (2 * ell))[flowing] / pull
    fr = (vv[mid] / np.sqrt(H[mid] * np.cos(th[mid])))[flowing]

    def q(x: np.ndarray) -> dict:
        return {k: float(np.quantile(x, p)) for k, p in zip(("q50", "q99", "max"), QUANTILES, strict=True)}

    return {"n": int(flowing.sum()), "advection": q(adv), "pressure": q(pres), "froude": q(fr)}
