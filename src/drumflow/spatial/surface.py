"""The coupling of the surface, written once: the layer factor, the flux law and the parameters the kernels read.

The interfaces of the spatial drum exchange mass through their flowing layers only,

.. math::

    q_j = \\lambda\\, v_j \\sin\\theta_j, \\qquad
    \\lambda = \\begin{cases} N - 1 & \\text{layer "drum"}\\\\ 1 & \\text{layer "cell"}\\end{cases},
    \\qquad \\gamma = \\frac{\\lambda}{l},

(``l = L / (N - 1)`` the spacing of the columns, ``gamma`` the coupling of the angles,
``d theta_j/dt = gamma (Q_{j-1} - 2 Q_j + Q_{j+1}) / cos(theta_j) + omega`` with ``Q_j = v_j sin(theta_j)``),
and neighbouring sliding layers exchange momentum at the rate ``kappa``. ``docs/spatial.md`` derives it.

Who reads what:

* :func:`layer_factor` is ``lambda``: :attr:`SpatialModel.flux_factor
  <drumflow.spatial.model.SpatialModel.flux_factor>` returns it.
* :class:`Surface` holds ``l, 1/l, lambda, gamma, kappa, L`` as the compiled kernels receive
  them; :meth:`SpatialModel.surface_params <drumflow.spatial.model.SpatialModel.surface_params>`
  builds it, the one place these numbers are derived from the model. The kernels' drift
  (:func:`drumflow.spatial._kernels.equations.drift`), the steady profile
  (:mod:`drumflow.spatial.steady`) and the stability bound
  (:func:`drumflow.spatial.simulate.step_limit`) read it.
* :func:`flux` is the flux law. :mod:`drumflow.spatial._kernels.equations` registers it with
  :func:`numba.extending.register_jitable` (as :mod:`drumflow._equations` registers the friction
  laws of :mod:`drumflow.friction`), so the drift compiles this very text; :func:`flux_velocity`,
  its inverse, is the velocity the steady profile gives a flux.

This module imports nothing heavy (no numba): :mod:`drumflow.spatial` imports it at start.
"""

from __future__ import annotations

from typing import NamedTuple

from ..model import ParameterError

__all__ = ["LAYERS", "Surface", "layer_factor", "flux", "flux_velocity"]

#: Flowing-layer thickness laws: the factor ``lambda`` in ``q_j = lambda v_j sin(theta_j)``
#: (:func:`layer_factor`). ``"drum"``: ``lambda = N - 1`` (the paper's layer ``L sin theta``,
#: resolution-independent); ``"cell"``: ``lambda = 1`` (a layer ``l sin theta`` of one cell).
LAYERS = ("drum", "cell")


def layer_factor(layer: str, interfaces: int) -> float:
    """``lambda`` of the flux law :func:`flux` for a layer of :data:`LAYERS` and ``N - 1`` interfaces.

    Parameters
    ----------
    layer : {"drum", "cell"}
        The flowing layer's thickness: ``L sin theta`` (``lambda = N - 1``) or ``l sin theta`` (``lambda = 1``).
    interfaces : int
        ``N - 1``.

    Returns
    -------
    float
        ``N - 1`` for ``"drum"``, ``1`` for ``"cell"``.

    Raises
    ------
    ParameterError
        For a layer not in :data:`LAYERS`.

    Examples
    --------
    >>> layer_factor("drum", 15), layer_factor("cell", 15)
    (15.0, 1.0)
    """
    if layer not in LAYERS:
        raise ParameterError(f"layer = {layer!r} must be one of {', '.join(LAYERS)}")
    return float(interfaces) if layer == "drum" else 1.0


class Surface(NamedTuple):
    """The coupling and geometry of the surface as the kernels receive them (``surf.lam``, never an index).

    Built by :meth:`drumflow.spatial.model.SpatialModel.surface_params`; numba passes it to the
    kernels as a tuple of floats, as it does :class:`drumflow.friction.Params`.

    Parameters
    ----------
    ell : float
        ``l = L / (N - 1)``, the spacing of the columns.
    inv_ell : float
        ``1 / l``, derived once: every kernel takes ``sin(theta_j) = (h_j - h_{j+1}) (1 / l)``.
    lam : float
        ``lambda`` of the flux law (:func:`layer_factor`).
    coupling : float
        ``gamma = lambda / l``, the angles' coupling (the stability bounds read it).
    kappa : float
        The momentum coupling of neighbouring sliding interfaces.
    length : float
        ``L = 2 / rho``, the drum's diameter (the chord of the surface).

    Examples
    --------
    >>> from drumflow.spatial import SpatialModel
    >>> s = SpatialModel(cells=5).surface_params()
    >>> s.lam, s.coupling == s.lam / s.ell
    (4.0, True)
    """

    ell: float
    inv_ell: float
    lam: float
    coupling: float
    kappa: float
    length: float


def flux(v, s, lam):
    """``q_j = lambda v_j sin(theta_j)``: the mass per unit time that interface ``j``'s flowing layer carries downhill.

    Parameters
    ----------
    v, s : float or numpy.ndarray
        The layer's velocity ``v_j`` and ``sin(theta_j)``.
    lam : float
        :func:`layer_factor`.

    Returns
    -------
    float or numpy.ndarray
        ``lam v s``, in this order (the kernels' arithmetic, bit for bit).

    Examples
    --------
    >>> flux(0.5, 0.4, 3.0) == 3.0 * 0.5 * 0.4
    True
    """
    return lam * v * s


def flux_velocity(q, s, lam):
    """The inverse of :func:`flux`: ``v_j = q_j / (lambda sin(theta_j))``, the velocity that carries the flux ``q_j``.

    Parameters
    ----------
    q, s : float or numpy.ndarray
        The flux and ``sin(theta_j)``.
    lam : float
        :func:`layer_factor`.

    Returns
    -------
    float or numpy.ndarray
        ``q / (lam s)``.

    Examples
    --------
    >>> flux_velocity(flux(0.5, 0.25, 4.0), 0.25, 4.0)
    0.5
    """
    return q / (lam * s)
