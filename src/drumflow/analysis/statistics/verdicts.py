"""The tests of a tail fit in words: what counts as significant, p-values as printed, the verdicts.

:data:`LR_SIGNIFICANCE` is the default threshold of the likelihood-ratio tests,
:func:`p_value_text` the form of a p-value in the verdicts and the report. The private
helpers turn the nested test against the lognormal and the Vuong test against the
exponential into the ``verdict`` of a :class:`~drumflow.analysis.statistics.TailFit`.
"""

from __future__ import annotations

import math

#: Likelihood-ratio tests with ``p`` below this count as a significant preference.
LR_SIGNIFICANCE = 0.1


def p_value_text(p) -> str:
    """A p-value as the report prints it: ``P = 0.0068``, ``P < 1e-16`` (never ``P = 0``), ``P n/a``.

    Parameters
    ----------
    p : float or None
        The p-value.

    Returns
    -------
    str
        ``"P = ..."`` with two significant digits, ``"P < 1e-16"`` below ``1e-16``.

    Examples
    --------
    >>> p_value_text(0.0), p_value_text(3.7e-07), p_value_text(None)
    ('P < 1e-16', 'P = 3.7e-07', 'P n/a')
    """
    if p is None or not isinstance(p, (int, float)) or not math.isfinite(p):
        return "P n/a"
    return "P < 1e-16" if p < 1e-16 else f"P = {p:.2g}"


def _lognormal_words(fit: dict, nested_lr: float, nested_p: float, threshold: float) -> tuple[int, str]:
    """Score (-1 lognormal favoured, 0 not distinguished) and words for the lognormal comparison."""
    if not math.isfinite(nested_lr):
        return 0, "no test against the lognormal"
    if fit["at_boundary"]:
        return 0, (
            "the best lognormal is the power law itself (μ → −∞, σ → ∞, the nested limit): "
            "no likelihood-ratio test applies, the two are not distinguished"
        )
    if not fit["converged"]:
        return 0, "the lognormal fit did not converge: no test"
    if nested_p < threshold:
        return -1, f"lognormal favoured over power law (nested LR 2Δln L = {nested_lr:.3g}, {p_value_text(nested_p)})"
    return (
        0,
        f"power law and lognormal not distinguished (nested LR 2Δln L = {nested_lr:.3g}, {p_value_text(nested_p)})",
    )


def _verdict(ln_score: int, ln_text: str, R_ex: float, p_ex: float, threshold: float) -> str:
    """Words for the two comparisons (Clauset et al. 2009, section 5).

    The lognormal nests the power law (its ``mu -> -inf, sigma -> inf`` limit), so it is
    compared by the nested likelihood-ratio test on drumflow's own fit
    (:func:`_lognormal_words`); the exponential does not, so it is compared by the
    normalised (Vuong) ratio ``R`` (``R > 0`` favours the power law).
    """
    if not (math.isfinite(R_ex) and math.isfinite(p_ex)):
        s_ex, t_ex = 0, "no test against the exponential"
    elif p_ex >= threshold:
        s_ex, t_ex = 0, f"power law and exponential not distinguished (R = {R_ex:+.2f}, {p_value_text(p_ex)})"
    elif R_ex > 0:
        s_ex, t_ex = 1, f"power law favoured over exponential (R = {R_ex:+.2f}, {p_value_text(p_ex)})"
    else:
        s_ex, t_ex = -1, f"exponential favoured over power law (R = {R_ex:+.2f}, {p_value_text(p_ex)})"
    if ln_score < 0 or s_ex < 0:
        head = "not a power law"
    else:
        head = "inconclusive"
    return f"{head}: {ln_text}; {t_ex}"


def _lognormal_degenerate(sigma: float, xmin: float, xmax: float, tol: float = 0.25) -> bool:
    """Whether a fitted lognormal is a power law over ``[xmin, xmax]``.

    The lognormal's log-slope ``d ln p / d ln x = -1 - (ln x - mu)/sigma^2`` changes by
    ``ln(xmax/xmin)/sigma^2`` across the range; below ``tol`` it is straight in log-log.
    """
    if not (math.isfinite(sigma) and sigma > 0 and xmax > xmin):
        return False
    return math.log(xmax / xmin) / sigma**2 < tol
