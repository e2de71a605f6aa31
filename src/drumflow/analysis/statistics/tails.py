"""The power-law fit of a tail (:class:`TailFit`, :func:`tail_fit`), tested against lognormal and exponential tails.

The tail is fitted by maximum likelihood with ``powerlaw`` (Clauset, Shalizi & Newman
2009), ``xmin`` chosen by the smallest Kolmogorov-Smirnov distance, and compared with the
truncated lognormal (:mod:`.lognormal`, a nested test) and the exponential (a Vuong test).
See ``docs/theory/tails.md``.
"""

from __future__ import annotations

import contextlib
import io
import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from ... import paper
from ...io import to_jsonable as _none_if_nan
from ...model import ParameterError, check_count, check_finite
from .lognormal import _lognormal_loglik, _power_law_loglik, fit_truncated_lognormal
from .verdicts import LR_SIGNIFICANCE, _lognormal_degenerate, _lognormal_words, _verdict

#: Upper end of the exponent range given to ``powerlaw``: its default ``[0, 3]`` would
#: clip steeper tails to 3 (the tail of ``tau_D`` at ``omega = 4.6e-4`` is steeper).
ALPHA_MAX = 1000.0


@dataclass(frozen=True)
class TailFit:
    """A power-law fit of the tail of a sample, with likelihood-ratio tests.

    The density above ``xmin`` is modelled as ``p(x) = (alpha - 1)/xmin (x/xmin)^-alpha``
    (continuous, maximum likelihood, Clauset et al. 2009), with ``xmin`` chosen by
    the smallest Kolmogorov-Smirnov distance ``D`` among candidate thresholds.

    Parameters
    ----------
    alpha, sigma : float
        Exponent of the density and its standard error ``(alpha - 1)/sqrt(n_tail)``.
    xmin : float
        Start of the fitted tail.
    n, n_tail : int
        Values used (finite, positive) and values at or above ``xmin``.
    D : float
        KS distance between the tail and the fitted power law.
    D_crit : float
        ``1.358 / sqrt(n_tail)``, the 5% critical KS distance for a fully specified
        law. With fitted parameters the true critical value is smaller, so
        ``D > D_crit`` rejects the power law conservatively (``ks_rejects``).
    R_lognormal, p_lognormal, R_exponential, p_exponential : float
        Normalized log-likelihood ratios (power law vs the alternative, fitted on the
        same tail) and their p-values. ``R > 0`` favours the power law; the sign
        means something only where ``p`` is small.
    lognormal_mu, lognormal_sigma, exponential_lambda : float
        The alternatives' fitted parameters on the tail (for plotting).
    paper_p : float
        The paper's exponent ``p``: it claims ``N(tau_D) ~ tau_D^-p``.
    one_plus_one_over_p : float
        ``1 + 1/p``, the exponent the paper's own argument gives.
    verdict : str
        What the tests support, in words.
    lognormal_degenerate : bool
        The fitted lognormal is straight in log-log over the tail (``sigma`` large):
        it has run to its power-law limit and the test against it says nothing.
    fixed_xmin : bool
        Whether ``xmin`` was given rather than searched.
    xmin_candidates, xmin_distances : tuple of float
        The searched thresholds and their KS distances (empty if ``xmin`` was fixed).
    loglik_power_law, loglik_lognormal : float
        Log-likelihoods of the tail under the fitted power law and under drumflow's own
        maximum-likelihood lognormal truncated at ``xmin`` (:func:`fit_truncated_lognormal`,
        ``lognormal_mu``, ``lognormal_sigma``).
    loglik_lognormal_powerlaw_pkg, powerlaw_pkg_mu, powerlaw_pkg_sigma : float
        The same for the lognormal fitted by the ``powerlaw`` package.
    powerlaw_pkg_R_lognormal, powerlaw_pkg_p_lognormal : float
        The package's (non-nested, Vuong) normalised ratio against its own lognormal.
    lognormal_powerlaw_pkg_failed : bool
        The package's lognormal did not converge: its log-likelihood is below drumflow's
        fit by more than 0.5, or its parameters ran far past the data (``mu`` more than
        20 below ``ln xmin``: the power-law limit ``mu -> -inf``, ``sigma -> inf``). Its ratio
        is then an artefact and is not used.
    lognormal_at_boundary, lognormal_converged : bool
        Whether drumflow's fit ran to the edge of its box (``mu`` at its lower bound or ``sigma``
        at its upper one: the power-law limit), or the optimiser did not converge.
    nested_lr, nested_p : float
        The power law is the ``mu -> -inf, sigma -> inf`` limit of the truncated
        lognormal, so the two are nested and the non-nested (Vuong) test does not apply:
        ``nested_lr = 2 (loglik_lognormal - loglik_power_law)`` is compared with a
        ``chi^2`` of one degree of freedom (``nested_p``). ``R_lognormal`` and
        ``p_lognormal`` are the Vuong ratio on drumflow's fit, for reference only.
    lognormal_verdict : str
        The lognormal comparison in words.

    Examples
    --------
    >>> import numpy as np
    >>> x = (1 - np.random.default_rng(1).random(500)) ** (-1 / 1.5)  # density ~ x^-2.5 above 1
    >>> f = tail_fit(x, xmin=1.0)
    >>> f.n_tail, round(f.alpha, 2), f.ks_rejects
    (500, 2.55, False)
    """

    alpha: float
    sigma: float
    xmin: float
    n: int
    n_tail: int
    D: float
    D_crit: float
    R_lognormal: float
    p_lognormal: float
    R_exponential: float
    p_exponential: float
    lognormal_mu: float
    lognormal_sigma: float
    exponential_lambda: float
    paper_p: float
    one_plus_one_over_p: float
    verdict: str
    lognormal_degenerate: bool = False
    fixed_xmin: bool = False
    xmin_candidates: tuple[float, ...] = field(default=(), repr=False)
    xmin_distances: tuple[float, ...] = field(default=(), repr=False)
    loglik_power_law: float = math.nan
    loglik_lognormal: float = math.nan
    loglik_lognormal_powerlaw_pkg: float = math.nan
    lognormal_at_boundary: bool = False
    lognormal_converged: bool = True
    lognormal_powerlaw_pkg_failed: bool = False
    powerlaw_pkg_mu: float = math.nan
    powerlaw_pkg_sigma: float = math.nan
    powerlaw_pkg_R_lognormal: float = math.nan
    powerlaw_pkg_p_lognormal: float = math.nan
    nested_lr: float = math.nan
    nested_p: float = math.nan
    lognormal_verdict: str = ""

    @property
    def ks_rejects(self) -> bool:
        """``D > D_crit``: the KS distance alone rejects the power law at 5%.

        Examples
        --------
        >>> import numpy as np
        >>> x = (1 - np.random.default_rng(1).random(500)) ** (-1 / 1.5)
        >>> tail_fit(x, xmin=1.0).ks_rejects
        False
        """
        return bool(self.D > self.D_crit)

    def pdf(self, x, n_total: int | None = None) -> np.ndarray:
        """Fitted density at ``x >= xmin``, scaled by ``n_tail / n_total`` (the tail's share).

        ``p(x) = (n_tail/n_total) (alpha - 1)/xmin (x/xmin)^-alpha``; NaN below ``xmin``.

        Parameters
        ----------
        x : float or array_like of float
            Points.
        n_total : int, optional
            Size of the whole sample (default :attr:`n`).

        Returns
        -------
        numpy.ndarray
            The density at ``x``.

        Examples
        --------
        >>> import numpy as np
        >>> x = (1 - np.random.default_rng(1).random(500)) ** (-1 / 1.5)  # density ~ x^-2.5 above 1

            >>> f = tail_fit(x, xmin=1.0)
            >>> np.round(f.pdf([0.5, 1.0]), 4).tolist()
            [nan, 1.5465]
        """
        x = np.asarray(x, dtype=float)
        share = self.n_tail / (n_total if n_total else self.n)
        with np.errstate(invalid="ignore", divide="ignore"):
            y = share * (self.alpha - 1.0) / self.xmin * (x / self.xmin) ** (-self.alpha)
        return np.where(x >= self.xmin, y, np.nan)

    def to_dict(self) -> dict:
        """JSON-safe dictionary: ``alpha, xmin, R_lognormal, p_lognormal, R_exponential, p_exponential``
        and the extras ``sigma, n, n_tail, D, D_crit, ks_rejects, lognormal_mu, lognormal_sigma,
        exponential_lambda, paper_p, one_plus_one_over_p, z_paper_p, z_one_plus_one_over_p,
        lognormal_degenerate, verdict, fixed_xmin`` (``z = (alpha - exponent)/sigma``).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> import numpy as np
        >>> x = (1 - np.random.default_rng(1).random(500)) ** (-1 / 1.5)
        >>> tail_fit(x, xmin=1.0).to_dict()["n_tail"]
        500
        """
        keys = (
            "alpha",
            "xmin",
            "R_lognormal",
            "p_lognormal",
            "R_exponential",
            "p_exponential",
            "sigma",
            "n",
            "n_tail",
            "D",
            "D_crit",
            "lognormal_mu",
            "lognormal_sigma",
            "exponential_lambda",
            "paper_p",
            "one_plus_one_over_p",
        )
        out = {k: _none_if_nan(getattr(self, k)) for k in keys}
        out["ks_rejects"] = self.ks_rejects
        out["z_paper_p"] = _none_if_nan((self.alpha - self.paper_p) / self.sigma if self.sigma > 0 else float("nan"))
        out["z_one_plus_one_over_p"] = _none_if_nan(
            (self.alpha - self.one_plus_one_over_p) / self.sigma if self.sigma > 0 else float("nan")
        )
        out["lognormal_degenerate"] = self.lognormal_degenerate
        out["verdict"] = self.verdict
        out["fixed_xmin"] = self.fixed_xmin
        for k in (
            "loglik_power_law",
            "loglik_lognormal",
            "loglik_lognormal_powerlaw_pkg",
            "powerlaw_pkg_mu",
            "powerlaw_pkg_sigma",
            "powerlaw_pkg_R_lognormal",
            "powerlaw_pkg_p_lognormal",
            "nested_lr",
            "nested_p",
        ):
            out[k] = _none_if_nan(getattr(self, k))
        out["lognormal_at_boundary"] = self.lognormal_at_boundary
        out["lognormal_converged"] = self.lognormal_converged
        out["lognormal_powerlaw_pkg_failed"] = self.lognormal_powerlaw_pkg_failed
        out["lognormal_verdict"] = self.lognormal_verdict
        return out


_TAIL_KEYS = ("alpha", "xmin", "R_lognormal", "p_lognormal", "R_exponential", "p_exponential")


@contextlib.contextmanager
def _quiet():
    """Silence ``powerlaw``: it prints progress and warns about fits near parameter bounds.

    Floating-point errors are ignored inside too: ``powerlaw`` evaluates logs and
    ratios that overflow for hopeless candidate parameters and handles the
    resulting NaN/inf itself (they would raise under ``np.seterr(all="raise")``).
    """
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        yield


def _clean(data, name: str) -> np.ndarray:
    try:
        x = np.asarray(data, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be an array of numbers") from None
    x = x[np.isfinite(x) & (x > 0)]
    return np.sort(x)


def _fit_fixed(x: np.ndarray, xmin: float, p: float, threshold: float, *, compare: bool = True) -> TailFit:
    import powerlaw
    from scipy.special import erfc
    from scipy.stats import chi2

    with _quiet():
        fit = powerlaw.Fit(x, xmin=xmin, verbose=0, parameter_ranges={"alpha": [1.0, ALPHA_MAX]})
        pl = fit.power_law
        # ``standard_err`` is (alpha - 1)/sqrt(n_tail); ``sigma`` is its deprecated name
        alpha, sigma, D = float(pl.alpha), float(getattr(pl, "standard_err", pl.sigma)), float(pl.D)
        nan = float("nan")
        R_ex = p_ex = lam = nan
        pk_R = pk_p = pk_mu = pk_s = nan
        if compare:
            pk_R, pk_p = (float(v) for v in fit.distribution_compare("power_law", "lognormal", normalized_ratio=True))
            R_ex, p_ex = (float(v) for v in fit.distribution_compare("power_law", "exponential", normalized_ratio=True))
            pk_mu, pk_s = float(fit.lognormal.mu), float(fit.lognormal.sigma)
            lam = float(fit.exponential.Lambda)
    xm = float(fit.xmin)
    n_tail = int(fit.n_tail)
    extra: dict = {}
    R_ln = p_ln = mu = s_ln = nan
    verdict = "not tested"
    if compare:
        tail = x[x >= xm]
        lx, lxm = np.log(tail), math.log(xm)
        ln = fit_truncated_lognormal(tail, xm)
        mu, s_ln = ln["mu"], ln["sigma"]
        with np.errstate(all="ignore"):
            l_pl = _power_law_loglik(lx, lxm, alpha)
            l_ln = _lognormal_loglik(lx, lxm, mu, s_ln)
            l_pk = _lognormal_loglik(lx, lxm, pk_mu, pk_s) if pk_s > 0 else np.full(lx.shape, np.nan)
        ll_pl, ll_ln, ll_pk = float(l_pl.sum()), float(l_ln.sum()), float(np.sum(l_pk))
        # the family contains the power law as a limit: its maximum cannot lie below it
        if ll_ln < ll_pl:
            ln = {**ln, "at_boundary": True}
        d = l_pl - l_ln
        sd = float(np.std(d))
        if sd > 0 and not ln["at_boundary"]:
            R_ln = float(d.sum() / (math.sqrt(d.size) * sd))
            p_ln = float(erfc(abs(d.sum()) / math.sqrt(2 * d.size * sd**2)))
        nested_lr = max(0.0, 2.0 * (ll_ln - ll_pl))
        nested_p = float(chi2.sf(nested_lr, 1))
        pk_failed = bool(not math.isfinite(ll_pk) or ll_pk < ll_ln - 0.5 or pk_mu < lxm - 20.0)
        score, words = _lognormal_words(ln, nested_lr, nested_p, threshold)
        verdict = _verdict(score, words, R_ex, p_ex, threshold)
        extra = {
            "loglik_power_law": ll_pl,
            "loglik_lognormal": ll_ln,
            "loglik_lognormal_powerlaw_pkg": ll_pk,
            "lognormal_at_boundary": bool(ln["at_boundary"]),
            "lognormal_converged": bool(ln["converged"]),
            "lognormal_powerlaw_pkg_failed": pk_failed,
            "powerlaw_pkg_mu": pk_mu,
            "powerlaw_pkg_sigma": pk_s,
            "powerlaw_pkg_R_lognormal": pk_R,
            "powerlaw_pkg_p_lognormal": pk_p,
            "nested_lr": nested_lr,
            "nested_p": nested_p,
            "lognormal_verdict": words,
        }
    ln_deg = _lognormal_degenerate(s_ln, xm, float(x[-1])) if compare else False
    return TailFit(
        alpha=alpha,
        sigma=sigma,
        xmin=xm,
        n=int(x.size),
        n_tail=n_tail,
        D=D,
        D_crit=1.358 / math.sqrt(n_tail) if n_tail > 0 else nan,
        R_lognormal=R_ln,
        p_lognormal=p_ln,
        R_exponential=R_ex,
        p_exponential=p_ex,
        lognormal_mu=mu,
        lognormal_sigma=s_ln,
        exponential_lambda=lam,
        paper_p=p,
        one_plus_one_over_p=1.0 + 1.0 / p,
        verdict=verdict,
        lognormal_degenerate=ln_deg or bool(extra.get("lognormal_at_boundary", False)),
        fixed_xmin=True,
        **extra,
    )


def tail_fit(
    tau_D,
    *,
    p: float = paper.P,
    xmin: float | None = None,
    xmin_range: tuple[float, float] | None = None,
    n_candidates: int = 100,
    min_tail: int = 50,
    significance: float = LR_SIGNIFICANCE,
) -> TailFit:
    """Fit a power law to the tail of ``tau_D`` and test it against lognormal and exponential tails.

    ``xmin`` is chosen as in Clauset et al. (2009) and ``powerlaw.Fit``: the threshold
    whose fitted power law ``p(x) ~ x^-alpha`` (``x >= xmin``) has the smallest KS
    distance to the data. ``powerlaw`` tries every distinct value, which costs
    ``O(n^2)``; here only ``n_candidates`` thresholds, evenly spaced in rank within
    ``xmin_range``, are tried (each fitted by ``powerlaw.Fit(data, xmin=c)``), so
    the cost is ``n_candidates`` fits, not ``n``. Fits with ``alpha`` at the bound of its range are
    skipped, as ``powerlaw`` does.

    Parameters
    ----------
    tau_D : array_like
        The sample (NaN, inf and values ``<= 0`` are dropped).
    p : float
        The paper's exponent; reported beside ``alpha`` with ``1 + 1/p``.
    xmin : float, optional
        Fix the threshold instead of searching.
    xmin_range : (float, float), optional
        Bounds of the search, in data units. Default: from the smallest value to the
        one that leaves ``min_tail`` values above it.
    n_candidates : int
        Number of thresholds tried.
    min_tail : int
        Fewest values a tail may have.
    significance : float
        Likelihood-ratio p-values below it count as a preference in ``verdict``.

    Returns
    -------
    TailFit
        The fit, the tests and the verdict.

    Raises
    ------
    ParameterError
        Fewer than ``min_tail`` usable values, or bad arguments.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> x = 2.0 * (1.0 + rng.pareto(1.5, 5000))  # density ~ x^-2.5 above 2
    >>> f = tail_fit(x)
    >>> abs(f.alpha - 2.5) < 0.15
    True
    """
    p = check_finite("p", p, positive=True)
    significance = check_finite("significance", significance, positive=True)
    min_tail = check_count("min_tail", min_tail, 10)
    n_candidates = check_count("n_candidates", n_candidates, 2)
    x = _clean(tau_D, "tau_D")
    if x.size < min_tail:
        raise ParameterError(
            f"tau_D has {x.size} finite positive values; a tail fit needs at least min_tail = {min_tail}"
        )
    if xmin is not None:
        xmin = check_finite("xmin", xmin, positive=True)
        if int(np.sum(x >= xmin)) < min_tail:
            raise ParameterError(f"xmin = {xmin:g} leaves fewer than min_tail = {min_tail} values in the tail")
        return _fit_fixed(x, xmin, p, significance)

    # candidate thresholds: distinct data values, evenly spaced in rank, each leaving >= min_tail values above
    hi_default = x[x.size - min_tail]
    if xmin_range is None:
        lo, hi = x[0], hi_default
    else:
        try:
            lo, hi = (check_finite("xmin_range", v) for v in xmin_range)
        except TypeError:
            raise ParameterError(f"xmin_range = {xmin_range!r} must be a pair (lo, hi)") from None
        if not lo < hi:
            raise ParameterError(f"xmin_range = {xmin_range!r} must have lo < hi")
        hi = min(hi, hi_default)
    pool = np.unique(x[(x >= lo) & (x <= hi)])
    if pool.size == 0:
        raise ParameterError(
            f"xmin_range = {xmin_range!r} contains no value that leaves min_tail = {min_tail} in the tail"
        )
    idx = np.unique(np.round(np.linspace(0, pool.size - 1, min(n_candidates, pool.size))).astype(int))
    candidates = pool[idx]

    best: TailFit | None = None
    distances = []
    for c in candidates:
        # powerlaw crops to x >= xmin itself; handing it only the tail saves its O(n) Python loops
        f = _fit_fixed(x[np.searchsorted(x, c, side="left") :], float(c), p, significance, compare=False)
        # powerlaw marks a fit invalid when alpha sits on its range bound; skip those as find_xmin does
        valid = 1.0 < f.alpha < ALPHA_MAX - 1e-6 and math.isfinite(f.D)
        distances.append(f.D if valid else float("nan"))
        if valid and (best is None or f.D < best.D):
            best = f
    if best is None:
        raise ParameterError("no candidate xmin gives a valid power-law fit (alpha in (1, 1000))")
    full = _fit_fixed(x, best.xmin, p, significance)
    return replace(
        full,
        fixed_xmin=False,
        xmin_candidates=tuple(float(c) for c in candidates),
        xmin_distances=tuple(distances),
    )
