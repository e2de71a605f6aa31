"""The parameters of the spatially extended drum: :class:`SpatialModel` (imports numpy only).

``N`` columns of heights ``h_i`` along the drum's diameter (length ``L = 2 / rho`` in the
paper's units), spacing ``l = L / (N - 1)``; ``N - 1`` interfaces with local angles
``h_j - h_{j+1} = l sin(theta_j)`` and velocities ``v_j >= 0``. ``docs/spatial.md`` derives
the equations; :mod:`drumflow.spatial._kernels` integrates them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..defaults import SPATIAL_NOISE_MODE
from ..model import DrumModel, ParameterError, check_count, check_finite
from .surface import LAYERS, Surface, layer_factor

__all__ = ["SpatialModel", "LAYERS", "NOISE_MODES"]

#: The noises of a spatial run (:attr:`SpatialModel.noise_mode`): the drive's (the default), or independent per interface.
NOISE_MODES = ("drive", "local")

#: Largest number of columns (the kernels keep ``O(N)`` work arrays; a sanity bound).
MAX_CELLS = 100_000


@dataclass(frozen=True)
class SpatialModel:
    """The spatial drum: ``cells`` columns, interface coupling ``kappa``, local friction of ``model``.

    Parameters
    ----------
    cells : int
        Number of columns ``N >= 2`` (``N - 1`` interfaces). ``N = 2`` is the paper's model.
    kappa : float
        Momentum coupling between neighbouring *sliding* interfaces,
        ``dv_j/dt += kappa * sum_{k = j +- 1 sliding} (v_k - v_j)`` (``>= 0``, default 0: each
        interface obeys its own Newton law; ``N = 2`` has no neighbours whatever ``kappa``).
    model : DrumModel
        Friction law and parameters (``rho`` fixes the drum size ``L = 2 / rho``).
    layer : {"drum", "cell"}
        Thickness of the flowing layer that carries mass across an interface (see
        :data:`LAYERS`); the flux is ``q_j = lambda v_j sin(theta_j)``. Both give the paper's
        model at ``N = 2``; ``"drum"`` (default) has a continuum limit, ``"cell"`` (the flux
        ``(v_j / l)(h_j - h_{j+1})``) carries ``N - 1`` times less mass at the same velocity
        and cannot carry the rotation's supply at large ``N`` (``docs/spatial.md``).
    theta_m_spread : float
        Quenched disorder of the static threshold (radians, ``>= 0``; default 0: a uniform
        surface). Interface ``j`` has ``theta_m_j = theta_m + theta_m_spread (2 u_j - 1)``,
        ``u_j`` uniform in ``[0, 1)``, and the friction law with ``alpha_j = tan(theta_m_j)``
        (so ``F(theta_m_j, 0) = sin(theta_m_j)``: it starts sliding where its static
        friction gives way, with its own ``theta_r`` and fold). Fixed for the run.
    disorder_seed : int
        Seed of the ``u_j`` (``numpy.random.default_rng``), so a model is one fixed surface.
    noise_mode : {"drive", "local"}
        What the noise ``D0`` of a run is (:data:`NOISE_MODES`). ``"drive"`` (default): the
        paper's ``eta``, a fluctuation of the rotation rate, common to the whole surface: each
        step turns every interface by the same ``sqrt(D0 dt) xi``, a rigid rotation (exactly the
        rotation term with ``omega dt`` replaced by that increment), so it keeps a
        mirror-symmetric surface symmetric. ``"local"``: independent white noise on each
        interface's angle, of intensity ``D0 (N - 1)`` each (:meth:`interface_noise`), so that the
        mean angle receives the same ``D0`` as under the drive's noise at every ``N``: the
        discretisation of a space-time white noise of intensity ``D0 L`` on the slope. At
        ``N = 2`` the two are the same.

    Raises
    ------
    ParameterError
        For ``cells`` not an integer in ``[2, 100000]``, ``kappa`` negative or not finite, a
        model that is not a :class:`~drumflow.model.DrumModel`, an unknown ``layer``, or a
        ``theta_m_spread`` for which some ``alpha_j`` is not a valid model (no stick-slip, or
        ``theta_m_j`` not below vertical).
    """

    cells: int = 2
    kappa: float = 0.0
    model: DrumModel = DrumModel()
    layer: str = "drum"
    theta_m_spread: float = 0.0
    disorder_seed: int = 0
    noise_mode: str = SPATIAL_NOISE_MODE

    def __post_init__(self) -> None:
        n = self.cells
        if isinstance(n, bool) or not isinstance(n, int) and not (hasattr(n, "__index__") and not isinstance(n, float)):
            raise ParameterError(f"cells = {n!r} must be an integer >= 2 (columns; N - 1 interfaces)")
        n = int(n)
        if not 2 <= n <= MAX_CELLS:
            raise ParameterError(f"cells = {n} must lie in [2, {MAX_CELLS}] (columns; N - 1 interfaces)")
        object.__setattr__(self, "cells", n)
        object.__setattr__(self, "kappa", check_finite("kappa", self.kappa, nonneg=True))
        if not isinstance(self.model, DrumModel):
            raise ParameterError(f"model must be a DrumModel, not {type(self.model).__name__}")
        if self.layer not in LAYERS:
            raise ParameterError(f"layer = {self.layer!r} must be one of {', '.join(LAYERS)}")
        if self.noise_mode not in NOISE_MODES:
            raise ParameterError(f"noise_mode = {self.noise_mode!r} must be one of {', '.join(NOISE_MODES)}")
        object.__setattr__(self, "theta_m_spread", check_finite("theta_m_spread", self.theta_m_spread, nonneg=True))
        object.__setattr__(self, "disorder_seed", check_count("disorder_seed", self.disorder_seed, 0))
        lo, hi = self.model.theta_m - self.theta_m_spread, self.model.theta_m + self.theta_m_spread
        if self.theta_m_spread > 0 and not (0.0 < lo and hi < math.pi / 2):
            raise ParameterError(
                f"theta_m_spread = {self.theta_m_spread:g} puts theta_m_j outside (0, pi/2) (theta_m = {self.model.theta_m:.6g})"
            )
        if self.theta_m_spread > 0:
            for th in (lo, hi):  # the model's own check (c = alpha alpha1 / beta > 1) at both ends
                try:
                    self._interface_model(math.tan(th))
                except ParameterError as exc:
                    raise ParameterError(
                        f"theta_m_spread = {self.theta_m_spread:g}: at theta_m_j = {th:.4g}, {exc}"
                    ) from None

    def _interface_model(self, alpha: float) -> DrumModel:
        m = self.model
        return DrumModel(alpha=alpha, alpha1=m.alpha1, beta=m.beta, rho=m.rho, law=m.law)

    # ------------------------------------------------------------------ disorder
    @property
    def disordered(self) -> bool:
        """Whether ``theta_m`` varies from interface to interface."""
        return self.theta_m_spread > 0

    def theta_m_values(self):
        """``theta_m_j`` of the ``N - 1`` interfaces (all ``theta_m`` without disorder).

        Returns
        -------
        numpy.ndarray
            The ``N - 1`` thresholds (radians).
        """
        import numpy as np

        base = np.full(self.interfaces, self.model.theta_m)
        if not self.disordered:
            return base
        u = np.random.default_rng(self.disorder_seed).random(self.interfaces)
        return base + self.theta_m_spread * (2.0 * u - 1.0)

    def disorder_table(self):
        """The kernels' per-interface table: rows ``(alpha_j, theta_m_j, sin theta_m_j, k_j)``; empty (``0 x 4``) without disorder.

        Returns
        -------
        numpy.ndarray
            ``(N - 1, 4)``, or ``(0, 4)`` for a uniform surface.
        """
        import numpy as np

        if not self.disordered:
            return np.zeros((0, 4))
        th = self.theta_m_values()
        out = np.empty((self.interfaces, 4))
        for j, t in enumerate(th):
            p = self._interface_model(math.tan(t)).kernel_params()
            out[j] = (p.alpha, p.theta_m, math.sin(p.theta_m), p.k)
        return out

    # ------------------------------------------------------------------ geometry
    @property
    def interfaces(self) -> int:
        """``N - 1``."""
        return self.cells - 1

    @property
    def length(self) -> float:
        """``L = 2 / rho``, the drum's diameter in the paper's units (``rho = 2 sqrt(dg) / L``)."""
        return 2.0 / self.model.rho

    @property
    def spacing(self) -> float:
        """``l = L / (N - 1)``, the length of surface between two columns."""
        return self.length / self.interfaces

    @property
    def flux_factor(self) -> float:
        """``lambda`` in ``q_j = lambda v_j sin(theta_j)``: ``N - 1`` (``"drum"``) or 1 (``"cell"``), :func:`.layer_factor`."""
        return layer_factor(self.layer, self.interfaces)

    @property
    def coupling(self) -> float:
        """``lambda / l = rho (N - 1) lambda / 2``: ``dtheta_j/dt = coupling * (Q_{j-1} - 2 Q_j + Q_{j+1}) / cos + omega``.

        ``Q_j = v_j sin(theta_j)``; at ``N = 2`` the coupling is ``rho / 2`` and the equation is
        ``-rho v tan(theta) + omega``, the paper's.
        """
        return self.flux_factor / self.spacing

    def surface_params(self) -> Surface:
        """The coupling and geometry as the kernels, the steady profile and the stability bounds receive them.

        Returns
        -------
        drumflow.spatial.surface.Surface
            ``(l, 1 / l, lambda, lambda / l, kappa, L)``: :attr:`spacing`, its inverse,
            :attr:`flux_factor`, :attr:`coupling`, :attr:`kappa`, :attr:`length`.

        Examples
        --------
        >>> s = SpatialModel(cells=3, kappa=0.5, layer="cell").surface_params()
        >>> s.ell, s.lam, s.coupling, s.kappa
        (1000.0, 1.0, 0.001, 0.5)
        """
        return Surface(
            ell=self.spacing, inv_ell=1.0 / self.spacing, lam=self.flux_factor, coupling=self.coupling,
            kappa=self.kappa, length=self.length,
        )  # fmt: skip

    def positions(self):
        """Positions of the columns along the surface, ``x_i = i l`` (``0 .. L``).

        Returns
        -------
        numpy.ndarray
            The ``N`` positions.
        """
        import numpy as np

        return np.arange(self.cells) * self.spacing

    def interface_positions(self):
        """Positions of the interfaces, ``(j + 1/2) l``.

        Returns
        -------
        numpy.ndarray
            The ``N - 1`` positions.
        """
        import numpy as np

        return (np.arange(self.interfaces) + 0.5) * self.spacing

    def heights(self, theta) -> "np.ndarray":  # noqa: F821, UP037
        """Column heights for interface angles ``theta``, mean height 0.

        Parameters
        ----------
        theta : float or array_like
            One angle for every interface, or ``N - 1`` of them (radians, in ``(-pi/2, pi/2)``).

        Returns
        -------
        numpy.ndarray
            The ``N`` heights, ``h_j - h_{j+1} = l sin(theta_j)``.
        """
        import numpy as np

        th = np.broadcast_to(np.asarray(theta, dtype=float), (self.interfaces,))
        if not np.all(np.isfinite(th)) or np.any(np.abs(th) >= math.pi / 2):
            raise ParameterError("theta0 must be finite angles in (-pi/2, pi/2)")
        h = np.concatenate([[0.0], -np.cumsum(self.spacing * np.sin(th))])
        return h - h.mean()

    def interface_noise(self, noise: float) -> float:
        """The intensity of the noise on each interface angle for a run's ``D0 = noise``.

        .. math::

            \\langle \\eta_j(t)\\, \\eta_k(t') \\rangle = D_{jk}\\, \\delta(t - t'), \\qquad
            D_{jk} = D_0 \\ \\text{(drive)}, \\qquad D_{jk} = D_0 (N - 1)\\, \\delta_{jk} \\ \\text{(local)}.

        Under local noise the mean angle ``(1 / (N - 1)) sum_j theta_j`` then diffuses with
        ``D0`` at every ``N``, as under the drive's noise: the ``N - 1`` independent noises of
        intensity ``D0 (N - 1)`` are the cell averages, over cells ``l = L / (N - 1)``, of a
        space-time white noise ``<xi(x, t) xi(x', t')> = D0 L delta(x - x') delta(t - t')`` on
        the slope, which has a continuum limit.

        Parameters
        ----------
        noise : float
            The run's ``D0 >= 0``.

        Returns
        -------
        float
            ``D_j``: the variance per unit time of each interface's angle increment.
        """
        return noise * (self.interfaces if self.noise_mode == "local" else 1)

    def params(self) -> dict:
        """A JSON-friendly description.

        Returns
        -------
        dict
            The columns, coupling, layer, noise mode and the model's parameters (and the disorder where set).
        """
        out = {"cells": self.cells, "kappa": self.kappa, "layer": self.layer, "model": self.model.params()}
        if self.disordered:  # a uniform surface keeps the description of before
            out.update(theta_m_spread=self.theta_m_spread, disorder_seed=self.disorder_seed)
        out["noise_mode"] = self.noise_mode
        return out
