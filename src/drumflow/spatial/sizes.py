"""The tail of the spatial avalanche sizes, analysed as the 0-D ``tau_D`` tail is.

:func:`size_tail` hands the sizes to :func:`drumflow.analysis.statistics.tail_fit` (power law
with ``x_min`` by the smallest KS distance, tested against the truncated lognormal, nested
likelihood ratio, and the exponential) and to :func:`~drumflow.analysis.statistics.tail_scan`
with :func:`~drumflow.analysis.statistics.scan_verdict` (the fit at fixed thresholds, and
the verdict in words). Nothing is re-implemented here.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import ParameterError

__all__ = ["size_tail"]


def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def size_tail(sizes, *, min_tail: int = 50) -> dict:
    """Power law against truncated lognormal and exponential for the tail of ``sizes``, and the ``x_min`` scan.

    ``sizes`` is an array or an avalanche table (its ``size`` column). Returns a JSON-ready
    dict: ``n``, the best fit (``xmin``, ``alpha`` and its standard error, ``n_tail``, the KS
    distance and its critical value, the nested lognormal test ``nested_lr``/``nested_p`` with
    the lognormal's ``mu``/``sigma``, ``R_exponential``/``p_exponential``, ``verdict``) and
    ``scan`` (:func:`~drumflow.analysis.statistics.scan_verdict` of the fits at the sample's
    25/50/75/90/95/98 % quantiles, with its ``verdict``).
    """
    from ..analysis.statistics import scan_verdict, tail_fit, tail_scan

    x = np.asarray(sizes["size"] if hasattr(sizes, "columns") else sizes, dtype=float)
    x = x[np.isfinite(x) & (x > 0)]
    if x.size < 2 * min_tail:
        raise ParameterError(f"{x.size} sizes: the tail analysis needs at least {2 * min_tail}")
    f = tail_fit(x, min_tail=min_tail)
    scan = scan_verdict(tail_scan(x, min_tail=min_tail))
    return {
        "n": int(x.size),
        "median": float(np.median(x)),
        "q99_over_median": float(np.quantile(x, 0.99) / np.median(x)),
        "xmin": f.xmin,
        "alpha": f.alpha,
        "alpha_stderr": f.sigma,
        "n_tail": f.n_tail,
        "ks_D": f.D,
        "ks_D_crit": f.D_crit,
        "ks_rejects": bool(f.ks_rejects),
        "nested_lr": _num(f.nested_lr),
        "nested_p": _num(f.nested_p),
        "lognormal_mu": _num(f.lognormal_mu),
        "lognormal_sigma": _num(f.lognormal_sigma),
        "lognormal_at_boundary": bool(f.lognormal_at_boundary),
        "R_exponential": _num(f.R_exponential),
        "p_exponential": _num(f.p_exponential),
        "exponential_lambda": _num(f.exponential_lambda),
        "verdict": f.verdict,
        "scan": {k: v for k, v in scan.items()},
        "fit": f,
    }
