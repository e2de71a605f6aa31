"""Least-squares fits with covariances, the AIC and bootstrap errors.

:func:`least_squares_cov` returns the estimate with ``cov = s^2 (J^T J)^-1``,
``s^2 = RSS / (n - k)``; :func:`aic` is ``n ln(RSS / n) + 2 k`` (Gaussian residuals, same
points); :func:`fit_power_law` is the log-log line ``log y = log A + p log x``.
See ``docs/theory/fits.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ..model import ParameterError

__all__ = ["least_squares_cov", "aic", "bootstrap_std", "fit_power_law"]


def least_squares_cov(
    fun: Callable[[np.ndarray], np.ndarray], x0: np.ndarray, bounds: Any = (-np.inf, np.inf)
) -> tuple[np.ndarray, np.ndarray, float]:
    """Least squares of the residuals ``fun(x)``; returns ``(x, cov, rss)``.

    ``cov = s^2 (J^T J)^-1`` with ``s^2 = RSS / (n - k)`` (NaN when ``n <= k``), computed
    through the SVD of ``J`` with the singular values floored at round-off, so that a
    direction the data do not constrain gets a huge variance rather than the zero a
    pseudo-inverse would report. Levenberg-Marquardt without bounds, trust-region
    reflective with them. See ``docs/theory/fits.md``.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> residuals`` (1-D array of ``n`` values) for ``k`` parameters ``x``.
    x0 : numpy.ndarray
        Starting parameters (``k`` values).
    bounds : tuple of (float or array), optional
        ``(lower, upper)`` bounds of :func:`scipy.optimize.least_squares`.

    Returns
    -------
    x : numpy.ndarray
        The fitted parameters.
    cov : numpy.ndarray
        Their ``(k, k)`` covariance.
    rss : float
        Residual sum of squares.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(5.0)
    >>> x, cov, rss = least_squares_cov(lambda p: p[0] + p[1] * t - (1 + 2 * t), np.zeros(2))
    >>> np.round(x, 6).tolist(), rss < 1e-20
    ([1.0, 2.0], True)
    """
    finite = np.isfinite(np.asarray(bounds, dtype=float)).any()
    sol = least_squares(fun, x0, bounds=bounds, method="trf" if finite else "lm", x_scale="jac")
    r = sol.fun
    rss = float(r @ r)
    n, k = r.size, x0.size
    _, sv, vt = np.linalg.svd(sol.jac, full_matrices=False)
    sv = np.maximum(sv, np.finfo(float).eps * max(sv.max(), 1e-300) * max(sol.jac.shape))
    s2 = rss / (n - k) if n > k else math.nan
    cov = (vt.T / sv**2) @ vt * s2
    return sol.x, cov, rss


def aic(rss: float, n: int, k: int) -> float:
    """Akaike's criterion ``n ln(RSS / n) + 2 k`` (RSS floored at 1e-300: an exact fit stays finite).

    Parameters
    ----------
    rss : float
        Residual sum of squares.
    n : int
        Number of data points.
    k : int
        Number of fitted parameters.

    Returns
    -------
    float
        The AIC; lower is better.

    Examples
    --------
    >>> round(aic(2.0, 10, 3), 4)
    -10.0944
    """
    return float(n * math.log(max(rss, 1e-300) / n) + 2 * k)


def bootstrap_std(
    fit_once: Callable[[np.ndarray], np.ndarray], n: int, k: int, n_boot: int, rng: np.random.Generator | None
) -> np.ndarray:
    """Standard deviation of the ``k`` estimates ``fit_once(idx)`` over ``n_boot`` resamples of ``n`` points.

    Resamples with ``k`` or fewer distinct points, and fits that fail, are skipped; NaN
    when ``n_boot = 0``, without ``rng``, or with fewer than two successful fits.

    Parameters
    ----------
    fit_once : callable
        ``fit_once(idx) -> k estimates`` for an integer array of resampled indices.
    n : int
        Number of data points.
    k : int
        Number of estimates.
    n_boot : int
        Number of resamples.
    rng : numpy.random.Generator or None
        Random stream of the resampling.

    Returns
    -------
    numpy.ndarray
        The ``k`` standard deviations (``ddof=1``).

    Examples
    --------
    >>> import numpy as np
    >>> y = np.array([1.0, 2.0, 3.0, 4.0])
    >>> err = bootstrap_std(lambda i: np.array([y[i].mean()]), 4, 1, 200, np.random.default_rng(0))
    >>> 0.3 < float(err[0]) < 0.8, bootstrap_std(None, 4, 1, 0, None).tolist()
    (True, [nan])
    """
    if n_boot <= 0 or rng is None:
        return np.full(k, np.nan)
    draws = []
    for _ in range(n_boot):
        idx = rng.integers(0, n, n)
        if np.unique(idx).size <= k:  # degenerate resample: no information on k parameters
            continue
        try:
            draws.append(fit_once(idx))
        except (ValueError, np.linalg.LinAlgError, FloatingPointError):
            continue
    if len(draws) < 2:
        return np.full(k, np.nan)
    return np.std(np.array(draws), axis=0, ddof=1)


def fit_power_law(x: Any, y: Any) -> tuple[float, float, float]:
    """Least-squares fit of ``log y = log A + p log x``.

    Parameters
    ----------
    x, y : array_like of float
        1-D, of the same length ``>= 3``, finite and positive.

    Returns
    -------
    p : float
        The exponent.
    stderr : float
        Its standard error, ``sqrt(s^2 / sum (log x - mean)^2)`` with ``s^2 = RSS / (n - 2)``.
    A : float
        The prefactor.

    Raises
    ------
    ParameterError
        For arrays of different shapes or fewer than 3 points, values not finite and
        positive, or fewer than two distinct ``x``.

    Examples
    --------
    >>> p, err, A = fit_power_law([1, 2, 4, 8], [3, 12, 48, 192])
    >>> round(p, 6), round(A, 6), err < 1e-6
    (2.0, 3.0, True)
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1 or x.size < 3:
        raise ParameterError("fit_power_law needs two 1-D arrays of the same length >= 3")
    if not (np.all(x > 0) and np.all(y > 0) and np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ParameterError("fit_power_law needs finite, positive x and y")
    lx, ly = np.log(x), np.log(y)
    mx = lx.mean()
    sxx = float(np.sum((lx - mx) ** 2))
    if not sxx > 0:
        raise ParameterError("fit_power_law needs at least two distinct x")
    p = float(np.sum((lx - mx) * (ly - ly.mean())) / sxx)
    a = float(ly.mean() - p * mx)
    res = ly - (a + p * lx)
    s2 = float(np.sum(res**2)) / (x.size - 2)
    return p, math.sqrt(s2 / sxx), math.exp(a)
