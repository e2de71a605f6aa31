"""The rate -> 0 limit of ``omega_plus`` or ``omega_minus``: the fit ``omega(rate) = omega0 + k rate^q``.

:func:`fit_rate_limit` fits it (``q`` fixed or free) to any table of values against the
rate; :class:`LimitFit` is the fit. No ramps are run here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import curve_fit

from ...io import to_jsonable as _json
from ...model import ParameterError, check_finite


@dataclass(frozen=True)
class LimitFit:
    """Fit ``omega(rate) = omega0 + k rate^q`` (least squares).

    Parameters
    ----------
    omega0, k, q : float
        The rate -> 0 limit, the amplitude and the exponent (``q`` fixed or fitted).
    q_fixed : bool
        Whether ``q`` was given rather than fitted.
    rates : tuple of float
        The rates used.
    rms : float
        Root-mean-square residual.
    omega0_err : float
        Standard error of ``omega0`` from the fit's covariance (``NaN`` if undetermined).

    Examples
    --------
    >>> fit = fit_rate_limit([1e-9, 1e-8, 1e-7], [1.01, 1.1, 2.0], q=1)
    >>> round(fit.omega0, 4), round(float(fit(0.0)), 4), fit.q_fixed
    (1.0, 1.0, True)
    """

    omega0: float
    k: float
    q: float
    q_fixed: bool
    rates: tuple[float, ...]
    rms: float
    omega0_err: float

    def __call__(self, rate):
        """The fitted ``omega(rate)``.

        Parameters
        ----------
        rate : float or array of float
            Ramp rate(s).

        Returns
        -------
        float or numpy.ndarray
            ``omega0 + k rate^q``.

        Examples
        --------
        >>> fit = fit_rate_limit([1e-9, 1e-8, 1e-7], [1.01, 1.1, 2.0], q=1)
        >>> round(float(fit(1e-7)), 4)
        2.0
        """
        return self.omega0 + self.k * np.asarray(rate, float) ** self.q

    def to_dict(self) -> dict:
        """JSON-safe dictionary.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> fit_rate_limit([1e-9, 1e-8, 1e-7], [1.01, 1.1, 2.0], q=1).to_dict()["q"]
        1.0
        """
        return _json(dict(self.__dict__))


def fit_rate_limit(rates: Any, values: Any, q: float | None = None, max_rate: float | None = None) -> LimitFit:
    """Fit ``omega(rate) = omega0 + k rate^q`` and return the rate -> 0 limit ``omega0``.

    Parameters
    ----------
    rates, values : array_like
        Ramp rates and ``omega_plus`` or ``omega_minus`` (several values per rate are
        fine; non-finite values are dropped).
    q : float, optional
        Fixed exponent (``1``: linear in the rate; ``1/2``: the slow passage through
        the Hopf point). Fitted when omitted (needs at least four distinct rates).
    max_rate : float, optional
        Use only rates up to this.

    Returns
    -------
    LimitFit
        ``omega0`` (the limit), ``k``, ``q`` and the fit's quality.

    Raises
    ------
    ParameterError
        If ``rates`` and ``values`` differ in length, there are too few distinct rates (4 to fit ``q``, 2 with
        it fixed), or ``q`` or ``max_rate`` is not positive.

    Examples
    --------
    >>> fit = fit_rate_limit([1e-9, 1e-8, 1e-7], [1.01, 1.1, 2.0], q=1)
    >>> round(fit.omega0, 4), round(fit.k / 1e7, 4)
    (1.0, 1.0)
    """
    r = np.asarray(rates, dtype=float).ravel()
    y = np.asarray(values, dtype=float).ravel()
    if r.shape != y.shape:
        raise ParameterError("rates and values must have the same length")
    ok = np.isfinite(r) & np.isfinite(y) & (r > 0)
    if max_rate is not None:
        ok &= r <= check_finite("max_rate", max_rate, positive=True)
    r, y = r[ok], y[ok]
    n_rates = np.unique(r).size
    if q is not None:
        q = check_finite("q", q, positive=True)
        if n_rates < 2:
            raise ParameterError(f"need at least 2 distinct rates for a fit with fixed q, got {n_rates}")
        A = np.column_stack([np.ones_like(r), r**q])
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        res = y - A @ coef
        dof = max(1, y.size - 2)
        cov = (res @ res / dof) * np.linalg.pinv(A.T @ A)
        return LimitFit(
            float(coef[0]),
            float(coef[1]),
            q,
            True,
            tuple(np.unique(r).tolist()),
            float(np.sqrt(np.mean(res**2))),
            float(np.sqrt(cov[0, 0])),
        )
    if n_rates < 4:
        raise ParameterError(f"need at least 4 distinct rates to fit the exponent q, got {n_rates}")
    # scale to O(1) numbers so that the optimiser sees a well-conditioned problem
    ys, rs = 1e-4, float(np.max(r))

    def f(x, a, b, qq):
        return a + b * (x / rs) ** qq

    first = fit_rate_limit(r, y, q=0.5)
    p0 = (first.omega0 / ys, first.k * rs**0.5 / ys, 0.5)
    try:
        p, cov = curve_fit(f, r, y / ys, p0=p0, bounds=([-np.inf, -np.inf, 0.05], [np.inf, np.inf, 3.0]), maxfev=20000)
    except RuntimeError:
        return first
    res = y - ys * f(r, *p)
    err = float(ys * np.sqrt(cov[0, 0])) if np.all(np.isfinite(cov)) else math.nan
    return LimitFit(
        float(ys * p[0]),
        float(ys * p[1] / rs ** p[2]),
        float(p[2]),
        False,
        tuple(np.unique(r).tolist()),
        float(np.sqrt(np.mean(res**2))),
        err,
    )
