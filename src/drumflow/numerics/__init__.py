"""General numerics, independent of the drum model.

``jets``
    Truncated Taylor series (:class:`~drumflow.numerics.jets.Jet`) and exact derivative
    tensors of a vector field (:func:`~drumflow.numerics.jets.derivative_tensors`).
``hopf``
    The Hopf normal form: critical eigenvectors and the first Lyapunov coefficient.
``fits``
    Least squares with covariances, AIC, bootstrap errors, log-log power-law fits.
``roots``
    Bisection on a predicate, roots of a function bracketed on a grid.

Nothing here knows the model; :mod:`drumflow.analysis` applies these to it. The
derivations are in ``docs/theory/hopf.md`` and ``docs/theory/fits.md``.
"""

from .fits import aic, bootstrap_std, fit_power_law, least_squares_cov
from .hopf import first_lyapunov_coefficient, hopf_basis
from .jets import Jet, derivative_tensors, sincos
from .roots import RTOL, XTOL, bisect_predicate, roots_on_grid

__all__ = [
    "Jet",
    "derivative_tensors",
    "sincos",
    "hopf_basis",
    "first_lyapunov_coefficient",
    "fit_power_law",
    "least_squares_cov",
    "aic",
    "bootstrap_std",
    "bisect_predicate",
    "roots_on_grid",
    "XTOL",
    "RTOL",
]
