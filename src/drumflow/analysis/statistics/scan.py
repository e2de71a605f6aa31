"""The tail fitted at several fixed thresholds (:func:`tail_scan`) and what the scan says (:func:`scan_verdict`).

A power-law tail gives one exponent at every threshold above its start; an exponent
that drifts with ``xmin`` says the tail is something else.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ... import paper
from ...model import ParameterError, check_finite
from .tails import TailFit, _clean, _fit_fixed
from .verdicts import LR_SIGNIFICANCE

#: Tail fractions (of the data above ``xmin``) of :func:`tail_scan`'s default thresholds.
SCAN_QUANTILES = (0.25, 0.5, 0.75, 0.9, 0.95, 0.98)


def scan_verdict(fits: Sequence[TailFit], threshold: float = LR_SIGNIFICANCE) -> dict:
    """What a scan over ``x_min`` (:func:`tail_scan`) says about the tail, in numbers and words.

    A power-law tail keeps one exponent at every threshold above its start (``alpha``
    within a few standard errors), passes the KS test, and no alternative beats it.
    Returns ``xmin, alpha, alpha_stderr, n_tail, ks_rejects, lognormal_favoured,
    lognormal_at_limit`` (lists over the thresholds), ``alpha_drift_z`` (the largest
    ``|alpha_i - alpha_j|`` over the combined standard error), and ``verdict``.

    Parameters
    ----------
    fits : sequence of TailFit
        Fits at increasing thresholds (:func:`tail_scan`).
    threshold : float
        Likelihood-ratio p-values below it count as a preference.

    Returns
    -------
    dict
        The lists above, ``alpha_drift_z`` and ``verdict`` (a sentence).

    Examples
    --------
    >>> import numpy as np
    >>> from drumflow.analysis.statistics import tail_fit
    >>> x = (1 - np.random.default_rng(1).random(500)) ** (-1 / 1.5)  # density ~ x^-2.5 above 1
    >>> v = scan_verdict([tail_fit(x, xmin=1.0)])
    >>> v["n_tail"], isinstance(v["verdict"], str)
    ([500], True)
    """
    fits = [f for f in fits if math.isfinite(f.alpha)]
    if not fits:
        return {"verdict": "no x_min scan", "xmin": [], "alpha": []}
    a = np.array([f.alpha for f in fits])
    e = np.array([f.sigma for f in fits])
    z = 0.0
    for i in range(len(fits)):
        for j in range(i + 1, len(fits)):
            z = max(z, abs(a[i] - a[j]) / math.hypot(e[i], e[j]))
    ks = [bool(f.ks_rejects) for f in fits]
    ln_fav = [bool(math.isfinite(f.nested_p) and f.nested_p < threshold and not f.lognormal_at_boundary) for f in fits]
    ln_lim = [bool(f.lognormal_at_boundary) for f in fits]
    m = len(fits)
    parts = [
        f"α runs from {a.min():.3g} to {a.max():.3g} over x_min = {fits[0].xmin:.3g} … {fits[-1].xmin:.3g}"
        + (f" ({z:.0f} standard errors apart)" if z >= 3 else " (within 3 standard errors)"),
        f"the KS test rejects the power law at {sum(ks)} of {m} thresholds",
        f"the lognormal is favoured (nested LR, p < {threshold:g}) at {sum(ln_fav)} of {m}",
    ]
    if any(ln_lim):
        parts.append(f"at {sum(ln_lim)} of {m} the best lognormal is the power-law limit (no test)")
    if z >= 3 or sum(ks) > m / 2 or sum(ln_fav) > m / 2:
        head = "not a power law with one exponent"
    elif not any(ks) and not any(ln_fav):
        head = "consistent with a power law"
    else:
        head = "inconclusive"
    return {
        "xmin": [f.xmin for f in fits],
        "alpha": a.tolist(),
        "alpha_stderr": e.tolist(),
        "n_tail": [f.n_tail for f in fits],
        "ks_rejects": ks,
        "lognormal_favoured": ln_fav,
        "lognormal_at_limit": ln_lim,
        "alpha_drift_z": z,
        "verdict": f"{head}: " + "; ".join(parts),
    }


def tail_scan(
    tau_D,
    *,
    p: float = paper.P,
    xmins: Sequence[float] | None = None,
    min_tail: int = 50,
    significance: float = LR_SIGNIFICANCE,
) -> list[TailFit]:
    """Power-law fits and likelihood-ratio tests at several fixed thresholds.

    A power-law tail gives the same ``alpha`` and a non-negative ``R`` at every
    threshold above its start; an exponent that drifts with ``xmin`` or ratios that
    turn negative further out say the tail is something else.

    Parameters
    ----------
    tau_D : array_like
        The sample.
    xmins : sequence of float, optional
        Thresholds. Default: the quantiles ``0.25, 0.5, 0.75, 0.9, 0.95, 0.98`` of the
        sample, keeping those that leave at least ``min_tail`` values.
    p : float
        The paper's exponent (as in :func:`tail_fit`).
    min_tail : int
        Fewest values a tail may have.
    significance : float
        Likelihood-ratio p-values below it count as a preference.

    Returns
    -------
    list of TailFit
        One per threshold, in increasing ``xmin``.

    Raises
    ------
    ParameterError
        For fewer than ``min_tail`` usable values, or a ``p`` or threshold that is not positive.

    Examples
    --------
    >>> import numpy as np
    >>> x = (1 - np.random.default_rng(1).random(500)) ** (-1 / 1.5)  # density ~ x^-2.5 above 1
    >>> fits = tail_scan(x, xmins=[1.0, 2.0])
    >>> [f.xmin for f in fits], [f.n_tail > 50 for f in fits]
    ([1.0, 2.0], [True, True])
    """
    p = check_finite("p", p, positive=True)
    x = _clean(tau_D, "tau_D")
    if x.size < min_tail:
        raise ParameterError(
            f"tau_D has {x.size} finite positive values; a tail scan needs at least min_tail = {min_tail}"
        )
    if xmins is None:
        xmins = [float(np.quantile(x, q)) for q in SCAN_QUANTILES]
    out = []
    for xm in sorted(check_finite("xmin", v, positive=True) for v in xmins):
        if int(np.sum(x >= xm)) >= min_tail:
            out.append(_fit_fixed(x, xm, p, significance))
    return out
