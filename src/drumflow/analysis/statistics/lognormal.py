"""The truncated lognormal: drumflow's own maximum-likelihood fit, and the log-densities of the nested test.

The power law is the ``mu -> -inf, sigma -> inf`` limit of a lognormal truncated at
``xmin``; :func:`fit_truncated_lognormal` fits the family in a box (:data:`MU_SPAN`,
:data:`SIGMA_MAX`) whose edge is that limit, independently of ``powerlaw``.
"""

from __future__ import annotations

import math

import numpy as np

#: Box of drumflow's truncated-lognormal fit: ``mu`` from ``ln xmin - MU_SPAN`` up, ``sigma`` up to ``SIGMA_MAX``.
#: A fit on the edge is the power-law limit (``mu -> -inf``, ``sigma -> inf``).
MU_SPAN = 30.0
SIGMA_MAX = 30.0


def _lognormal_loglik(lx: np.ndarray, lxmin: float, mu: float, sigma: float) -> np.ndarray:
    """Pointwise log-density of a lognormal truncated to ``x >= xmin`` (``lx = ln x``)."""
    from scipy.stats import norm

    z = (lx - mu) / sigma
    return -lx - math.log(sigma) - 0.5 * math.log(2 * math.pi) - 0.5 * z**2 - float(norm.logsf((lxmin - mu) / sigma))


def _power_law_loglik(lx: np.ndarray, lxmin: float, alpha: float) -> np.ndarray:
    """Pointwise log-density of ``p(x) = (alpha - 1)/xmin (x/xmin)^-alpha``."""
    return math.log(alpha - 1.0) - lxmin - alpha * (lx - lxmin)


def fit_truncated_lognormal(x, xmin: float) -> dict:
    """Maximum-likelihood lognormal truncated to ``x >= xmin``, independent of ``powerlaw``.

    Maximises ``sum ln p(x_i)`` with ``p(x) = phi((ln x - mu)/sigma) / (x sigma S)``,
    ``S = 1 - Phi((ln xmin - mu)/sigma)``, over ``mu >= ln xmin - MU_SPAN``,
    ``0.01 <= sigma <= SIGMA_MAX`` (L-BFGS-B from several starts). A result on the
    lower ``mu`` or upper ``sigma`` edge is the power-law limit of the family: it is
    flagged ``at_boundary`` (the fit failed to find an interior lognormal).

    Parameters
    ----------
    x : array_like of float
        The sample; values below ``xmin`` are dropped.
    xmin : float
        The truncation, ``> 0``.

    Returns
    -------
    dict
        ``mu, sigma, loglik, at_boundary, converged, n``.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.random.default_rng(0).lognormal(3.0, 1.0, 2000)
    >>> fit = fit_truncated_lognormal(x, 10.0)
    >>> round(fit["mu"], 1), round(fit["sigma"], 1), fit["at_boundary"]
    (3.0, 1.0, False)
    """
    from scipy.optimize import minimize

    x = np.asarray(x, float)
    x = x[np.isfinite(x) & (x >= xmin)]
    lx = np.log(x)
    lxmin = math.log(xmin)
    n = x.size
    if n < 2:
        return {"mu": math.nan, "sigma": math.nan, "loglik": math.nan, "at_boundary": False, "converged": False, "n": n}
    lo_mu, hi_mu = lxmin - MU_SPAN, float(lx.max()) + 10.0
    bounds = [(lo_mu, hi_mu), (math.log(0.01), math.log(SIGMA_MAX))]

    def nll(q: np.ndarray) -> float:
        with np.errstate(all="ignore"):
            v = -float(np.sum(_lognormal_loglik(lx, lxmin, float(q[0]), math.exp(float(q[1])))))
        return v if math.isfinite(v) else 1e300

    m, sd = float(lx.mean()), float(max(lx.std(), 1e-3))
    starts = [(m, math.log(sd)), (lxmin, math.log(2 * sd)), (lxmin - 5.0, math.log(3.0)), (lxmin - 20.0, math.log(8.0))]
    best = None
    for q0 in starts:
        q0 = (min(max(q0[0], lo_mu), hi_mu), min(max(q0[1], bounds[1][0]), bounds[1][1]))
        r = minimize(nll, np.array(q0), method="L-BFGS-B", bounds=bounds)
        if best is None or r.fun < best.fun:
            best = r
    mu, sig = float(best.x[0]), math.exp(float(best.x[1]))
    at_b = bool(mu <= lo_mu + 1e-3 or sig >= SIGMA_MAX * (1 - 1e-3))
    return {
        "mu": mu,
        "sigma": sig,
        "loglik": -float(best.fun),
        "at_boundary": at_b,
        "converged": bool(best.success),
        "n": n,
    }
