"""Avalanche statistics with noise: the paper's Fig. 3 and Fig. 4(b), and the tail of ``tau_D``.

Phase statistics of a noisy run (:func:`phase_statistics`), with the check of the loading
time: ``theta`` loads as a Brownian motion with drift ``omega`` from the stop angle, so

    <tau_A> = (theta_m - <theta_A>) / omega,   not the paper's (theta_m - theta_r) / omega.

The tail of ``tau_D`` is fitted by maximum likelihood with ``powerlaw`` (Clauset, Shalizi &
Newman 2009) and tested against lognormal and exponential tails (:func:`tail_fit`,
:func:`tail_scan`). See ``docs/theory/tails.md``.
"""

from __future__ import annotations

import contextlib
import io
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from .. import paper
from ..avalanches import PHASES
from ..io import to_jsonable as _jsonable
from ..io import to_jsonable as _none_if_nan
from ..model import DrumModel, ParameterError, check_count, check_finite

__all__ = [
    "DEFAULT_OMEGA",
    "DEFAULT_NOISE",
    "FULL_AVALANCHES",
    "QUICK_AVALANCHES",
    "PhaseStats",
    "TailFit",
    "StatsResult",
    "phase_statistics",
    "tail_fit",
    "tail_scan",
    "scan_verdict",
    "fit_truncated_lognormal",
    "deterministic_phases",
    "analyse_statistics",
]

#: Fig. 3 of the paper (:data:`drumflow.paper.FIG3_OMEGA`, :data:`drumflow.paper.STATS_NOISE`).
DEFAULT_OMEGA = paper.FIG3_OMEGA
DEFAULT_NOISE = paper.STATS_NOISE
#: Avalanches per run for the full and the quick reproduction.
FULL_AVALANCHES = 10_000
QUICK_AVALANCHES = 500
#: Upper end of the exponent range given to ``powerlaw``: its default ``[0, 3]`` would
#: clip steeper tails to 3 (the tail of ``tau_D`` at ``omega = 4.6e-4`` is steeper).
ALPHA_MAX = 1000.0
#: Likelihood-ratio tests with ``p`` below this count as a significant preference.
LR_SIGNIFICANCE = 0.1
#: Tail fractions (of the data above ``xmin``) of :func:`tail_scan`'s default thresholds.
SCAN_QUANTILES = (0.25, 0.5, 0.75, 0.9, 0.95, 0.98)


# --------------------------------------------------------------------------- phases
@dataclass(frozen=True)
class PhaseStats:
    """Summary statistics of one phase duration.

    Parameters
    ----------
    name : str
        ``"tau_A"`` .. ``"tau_D"``.
    n : int
        Number of finite values used.
    mean, std, median, p99 : float
        Sample mean, standard deviation (``ddof=1``), median and 99th percentile
        (``numpy.percentile``, linear interpolation).
    sem : float
        Standard error of the mean, ``std / sqrt(n)``. Successive avalanches of the
        model are nearly uncorrelated (the lag-1 autocorrelation is in ``r1``), so
        this is the error bar of the mean.
    r1 : float
        Lag-1 autocorrelation of the sequence (NaN below 3 values).
    min, max : float
        Range of the values.

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"tau_A": [float("nan"), 2.0, 4.0], "tau_B": [1.0, 2.0, 3.0],
    ...                   "tau_C": [1.0, 1.0, 1.0], "tau_D": [3.0, 2.0, 1.0]})
    >>> s = phase_statistics(t)["tau_B"]
    >>> s.n, s.mean, s.std, s.median
    (3, 2.0, 1.0, 2.0)
    """

    name: str
    n: int
    mean: float
    std: float
    sem: float
    median: float
    p99: float
    r1: float
    min: float
    max: float

    def to_dict(self) -> dict:
        """``{"mean", "std", "median", "p99", "n", "sem", "r1", "min", "max"}``, NaN as ``None``.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> import pandas as pd
        >>> t = pd.DataFrame({"tau_A": [float("nan"), 2.0, 4.0], "tau_B": [1.0, 2.0, 3.0],
        ...                   "tau_C": [1.0, 1.0, 1.0], "tau_D": [3.0, 2.0, 1.0]})

        >>> phase_statistics(t)["tau_D"].to_dict()["mean"]
        2.0
        """
        return {
            "mean": _none_if_nan(self.mean),
            "std": _none_if_nan(self.std),
            "median": _none_if_nan(self.median),
            "p99": _none_if_nan(self.p99),
            "n": int(self.n),
            "sem": _none_if_nan(self.sem),
            "r1": _none_if_nan(self.r1),
            "min": _none_if_nan(self.min),
            "max": _none_if_nan(self.max),
        }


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


def _phase_stats(name: str, x: np.ndarray) -> PhaseStats:
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        nan = float("nan")
        return PhaseStats(name, 0, nan, nan, nan, nan, nan, nan, nan, nan)
    std = float(np.std(x, ddof=1)) if n > 1 else float("nan")
    r1 = float("nan")
    if n > 2:
        d = x - x.mean()
        den = float(np.dot(d, d))
        # a constant sequence (noise-free run) has no defined autocorrelation
        r1 = float(np.dot(d[:-1], d[1:]) / den) if den > 0 else float("nan")
    return PhaseStats(
        name=name,
        n=n,
        mean=float(np.mean(x)),
        std=std,
        sem=std / math.sqrt(n) if n > 1 else float("nan"),
        median=float(np.median(x)),
        p99=float(np.percentile(x, 99)),
        r1=r1,
        min=float(np.min(x)),
        max=float(np.max(x)),
    )


def _check_table(table, columns: Sequence[str] = PHASES) -> pd.DataFrame:
    if not isinstance(table, pd.DataFrame):
        raise ParameterError(f"table must be a pandas DataFrame (the avalanche table), not {type(table).__name__}")
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise ParameterError(
            f"table lacks the column(s) {', '.join(missing)}; an avalanche table has {', '.join(PHASES)}"
        )
    if len(table) == 0:
        raise ParameterError("table is empty: there are no avalanches to analyse")
    return table


def _table_omega(table: pd.DataFrame) -> float | None:
    """The constant drive of a table (its ``omega_B`` column), ``None`` if absent or not constant."""
    if "omega_B" not in table.columns:
        return None
    w = table["omega_B"].to_numpy(dtype=float)
    w = w[np.isfinite(w)]
    if w.size == 0:
        return None
    lo, hi = float(w.min()), float(w.max())
    if hi - lo > 1e-9 * max(abs(hi), 1e-300):
        return None
    return float(w[0])  # constant column: the first value is exact (a mean would round)


def _tau_a_check(table: pd.DataFrame, omega: float, model: DrumModel, tau_a: PhaseStats) -> dict:
    """``<tau_A>`` against ``(theta_m - theta_r)/omega`` and ``(theta_m - <theta_A>)/omega``.

    ``tau_A`` of row ``i`` is the loading that starts at the stop of row ``i - 1``,
    so the stop-angle prediction averages ``theta_A`` over the rows followed by a
    measured ``tau_A``. Its error combines the two standard errors as if independent
    (the correlation of ``tau_A[i]`` with ``theta_A[i-1]`` only makes it smaller);
    the paired difference ``tau_A[i] - (theta_m - theta_A[i-1])/omega`` gives the
    sharper test and is reported too.
    """
    paper = (model.theta_m - model.theta_r) / omega
    out: dict = {
        "omega": omega,
        "measured_mean": tau_a.mean,
        "measured_sem": tau_a.sem,
        "n": tau_a.n,
        "paper": paper,
        "paper_formula": "(theta_m - theta_r) / omega",
        "paper_z": (tau_a.mean - paper) / tau_a.sem if tau_a.sem > 0 else float("nan"),
        "paper_rel_dev": (tau_a.mean - paper) / paper,
    }
    nan = float("nan")
    out.update(stop_angle=nan, stop_angle_err=nan, stop_angle_z=nan, paired_diff=nan, paired_diff_sem=nan, paired_z=nan)
    out["stop_angle_formula"] = "(theta_m - <theta_A>) / omega"
    if "theta_A" not in table.columns or len(table) < 2:
        return out
    ta = table["tau_A"].to_numpy(dtype=float)[1:]
    th_prev = table["theta_A"].to_numpy(dtype=float)[:-1]
    ok = np.isfinite(ta) & np.isfinite(th_prev)
    if ok.sum() < 2:
        return out
    ta, th_prev = ta[ok], th_prev[ok]
    n = ta.size
    pred_i = (model.theta_m - th_prev) / omega
    stop = float(np.mean(pred_i))
    stop_err = float(np.std(pred_i, ddof=1) / math.sqrt(n))
    mean_a = float(np.mean(ta))
    sem_a = float(np.std(ta, ddof=1) / math.sqrt(n))
    err = math.hypot(sem_a, stop_err)
    diff = ta - pred_i
    d_sem = float(np.std(diff, ddof=1) / math.sqrt(n))
    out.update(
        stop_angle=stop,
        stop_angle_err=stop_err,
        stop_angle_z=(mean_a - stop) / err if err > 0 else nan,
        paired_diff=float(np.mean(diff)),
        paired_diff_sem=d_sem,
        paired_z=float(np.mean(diff)) / d_sem if d_sem > 0 else nan,
        theta_A_mean=float(np.mean(th_prev)),
    )
    return out


def phase_statistics(table: pd.DataFrame, *, omega: float | None = None, model: DrumModel | None = None) -> dict:
    """Summary statistics of the four phase durations and the ``<tau_A>`` check.

    Parameters
    ----------
    table : pandas.DataFrame
        An avalanche table (columns ``tau_A .. tau_D``; ``theta_A`` and ``omega_B``
        are used when present). NaN values (the first row's ``tau_A``) are ignored.
    omega : float, optional
        The constant drive. Default: the table's ``omega_B`` when it is constant;
        without either, the ``<tau_A>`` check is left out.
    model : DrumModel, optional
        For ``theta_m`` and ``theta_r`` (default parameters if omitted).

    Returns
    -------
    dict
        ``{"tau_A": PhaseStats, ..., "tau_D": PhaseStats, "tau_A_check": dict | None}``.
        ``tau_A_check`` holds the measured ``<tau_A>`` and its standard error beside
        the paper's ``(theta_m - theta_r)/omega`` and the stop-angle prediction
        ``(theta_m - <theta_A>)/omega`` (keys ``paper``, ``paper_z``, ``stop_angle``,
        ``stop_angle_err``, ``stop_angle_z``, ``paired_diff``, ``paired_diff_sem``,
        ``paired_z``): ``z`` is (measured - predicted) / combined error.

    Raises
    ------
    ParameterError
        If ``table`` is not a non-empty DataFrame with the phase columns.

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"tau_A": [float("nan"), 2.0, 4.0], "tau_B": [1.0, 2.0, 3.0],
    ...                   "tau_C": [1.0, 1.0, 1.0], "tau_D": [3.0, 2.0, 1.0]})
    >>> phase_statistics(t)["tau_A"].mean
    3.0
    """
    table = _check_table(table)
    model = DrumModel() if model is None else model
    if not isinstance(model, DrumModel):
        raise ParameterError("model must be a DrumModel")
    out: dict = {name: _phase_stats(name, table[name].to_numpy(dtype=float)) for name in PHASES}
    if omega is None:
        omega = _table_omega(table)
    else:
        omega = check_finite("omega", omega, positive=True)
    out["tau_A_check"] = None
    if omega is not None and omega > 0 and out["tau_A"].n > 1:
        out["tau_A_check"] = _tau_a_check(table, omega, model, out["tau_A"])
    return out


# --------------------------------------------------------------------------- tail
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


# --------------------------------------------------------------------------- runs
def deterministic_phases(model: DrumModel | None = None, omega: float = DEFAULT_OMEGA) -> dict | None:
    """Phase durations of the noise-free limit cycle at fixed ``omega`` (``None`` in continuous flow).

    Runs three noise-free avalanches (adaptive Dormand-Prince) and returns the last
    one's ``tau_A .. tau_D`` and ``theta_A``: from the second avalanche on the cycle
    repeats exactly.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's defaults if None).
    omega : float
        The fixed drive, ``> 0``.

    Returns
    -------
    dict or None
        ``tau_A``, ``tau_B``, ``tau_C``, ``tau_D`` and ``theta_A``; None in continuous flow.

    Examples
    --------
    >>> ph = deterministic_phases(DrumModel(), 3e-4)
    >>> round(ph["tau_A"], 2), round(ph["tau_D"], 2)
    (489.36, 20.9)
    """
    from ..simulation import simulate

    run = simulate(DrumModel() if model is None else model, omega=omega, avalanches=3)
    if run.regime != "intermittent" or len(run.avalanches) < 3:
        return None
    row = run.avalanches.iloc[-1]
    return {k: float(row[k]) for k in (*PHASES, "theta_A")}


@dataclass(frozen=True, eq=False)
class StatsResult:
    """Avalanche statistics of one noisy run (or a given table).

    Parameters
    ----------
    omega : float
        The constant drive.
    noise : float or None
        ``D0`` (``None`` if a table was given without it).
    n_avalanches : int
        Rows of the table.
    phases : dict of str to PhaseStats
        ``tau_A .. tau_D``.
    tau_A_check : dict or None
        See :func:`phase_statistics`.
    tail : TailFit or None
        Power-law fit of the tail of ``tau_D`` (``None`` with too few values).
    tail_scan : tuple of TailFit
        Fits at fixed thresholds (see :func:`tail_scan`).
    deterministic : dict or None
        The noise-free ``tau_*`` and ``theta_A`` at the same ``omega``.
    regime : str or None
        The run's regime (``None`` for a given table).
    n_microslips : int or None
        Micro-slips of the run.
    seed : object
        The seed used (``None`` for a given table).
    model : DrumModel
        The parameters.
    table : pandas.DataFrame
        The avalanche table (not in :meth:`to_dict`).

    Examples
    --------
    >>> r = analyse_statistics(omega=3e-4, noise=1e-8, avalanches=200, seed=1, scan=False)
    >>> r.n_avalanches, r.regime, round(r.phases["tau_A"].mean, -1)
    (200, 'intermittent', 490.0)
    """

    omega: float
    noise: float | None
    n_avalanches: int
    phases: dict
    tau_A_check: dict | None
    tail: TailFit | None
    tail_scan: tuple
    deterministic: dict | None
    regime: str | None
    n_microslips: int | None
    seed: object
    model: DrumModel
    table: pd.DataFrame = field(repr=False)

    def frac_above_deterministic(self) -> dict | None:
        """Fraction of each ``tau_*`` above its noise-free value.

        If noise only shifted an effective ``omega`` symmetrically about its mean and
        ``tau(omega)`` were monotonic, this would be 1/2.

        Returns
        -------
        dict or None
            ``{phase: fraction}``; None without the noise-free values.

        Examples
        --------
        >>> r = analyse_statistics(omega=3e-4, noise=1e-8, avalanches=200, seed=1, scan=False)
        >>> sorted(r.frac_above_deterministic())
        ['tau_A', 'tau_B', 'tau_C', 'tau_D']
        """
        if self.deterministic is None:
            return None
        out = {}
        for name in PHASES:
            x = self.table[name].to_numpy(dtype=float)
            x = x[np.isfinite(x)]
            out[name] = float(np.mean(x > self.deterministic[name])) if x.size else None
        return out

    def to_dict(self) -> dict:
        """JSON-safe dictionary (NaN as ``None``).

        Keys: ``omega, noise, n_avalanches, tau_A, tau_B, tau_C, tau_D`` (each
        ``{"mean", "std", "median", "p99", "n", "sem", "r1", "min", "max"}``), ``tail``
        (``{"alpha", "xmin", "R_lognormal", "p_lognormal", "R_exponential",
        "p_exponential", ...}``, values ``None`` without a fit), ``tail_scan`` (a list
        of such), ``tau_A_check``, ``deterministic``, ``frac_above_deterministic``, ``regime``, ``n_microslips``,
        ``seed``, ``model``.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> r = analyse_statistics(omega=3e-4, noise=1e-8, avalanches=200, seed=1, scan=False, deterministic=False)
        >>> d = r.to_dict()
        >>> d["n_avalanches"], "table" in d
        (200, False)
        """
        out: dict = {"omega": self.omega, "noise": self.noise, "n_avalanches": self.n_avalanches}
        for name in PHASES:
            out[name] = self.phases[name].to_dict()
        out["tail"] = self.tail.to_dict() if self.tail is not None else dict.fromkeys(_TAIL_KEYS)
        out["tail_scan"] = [f.to_dict() for f in self.tail_scan]
        out["xmin_scan"] = scan_verdict(self.tail_scan) if self.tail_scan else None
        out["tau_A_check"] = self.tau_A_check
        out["deterministic"] = self.deterministic
        out["frac_above_deterministic"] = self.frac_above_deterministic()
        out["regime"] = self.regime
        out["n_microslips"] = self.n_microslips
        out["seed"] = self.seed
        out["model"] = self.model.params()
        return _jsonable(out)


def analyse_statistics(
    model: DrumModel | None = None,
    omega: float | None = None,
    noise: float | None = None,
    avalanches: int | None = None,
    seed: int | np.random.SeedSequence | None = 0,
    table: pd.DataFrame | None = None,
    p: float = paper.P,
    quick: bool = False,
    *,
    metadata: dict | None = None,
    dt: float | None = None,
    scan: bool = True,
    deterministic: bool = True,
    progress: bool = False,
    method: str = "fast",
) -> StatsResult:
    """Phase statistics and the tail of ``tau_D`` of a noisy run at constant ``omega``.

    Fig. 3 of the paper is ``omega = paper.FIG3_OMEGA``, Fig. 4(b) ``omega = paper.FIG4B_OMEGA``,
    both at ``D0 = paper.STATS_NOISE`` (:mod:`drumflow.paper`).

    Parameters
    ----------
    model : DrumModel, optional
        Parameters (the paper's defaults if omitted).
    omega : float, optional
        Constant drive. Default :data:`DEFAULT_OMEGA` (Fig. 3) when simulating; with a ``table``, taken from
        its ``omega_B`` column (an ``omega`` that disagrees with it is an error).
    noise : float, optional
        ``D0 >= 0``. Default :data:`DEFAULT_NOISE` when simulating; with a ``table``, from
        ``metadata["noise"]`` if given, else reported as unknown.
    avalanches : int, optional
        Avalanches to simulate: default 10000, or 500 with ``quick``.
    seed : int or SeedSequence, optional
        Seed of the noise.
    table : pandas.DataFrame, optional
        Analyse this avalanche table instead of simulating (e.g. from
        ``drumflow.io.read_table``).
    p : float
        The paper's exponent ``p`` (:data:`drumflow.paper.P`) for the comparison of the tail.
    quick : bool
        500 avalanches instead of 10000.
    metadata : dict, optional
        Metadata of a given table (for ``noise`` and ``seed``).
    dt : float, optional
        Step of the stochastic integrator (``simulate``'s default if omitted).
    scan : bool
        Also fit the tail at fixed thresholds (:func:`tail_scan`).
    deterministic : bool
        Also compute the noise-free phase durations at the same ``omega``.
    progress : bool
        Progress bar of the simulation (on a terminal).
    method : {"fast", "heun"}
        Integrator of the noisy run: ``"fast"`` (exact inverse-Gaussian loading,
        adaptive slip steps, parallel chains: the same distributions, see
        ``benchmarks/README.md``) or the fixed-step ``"heun"`` (step ``dt``).
        With ``noise = 0`` the exact deterministic solver is used either way.

    Returns
    -------
    StatsResult
        The phases, the tail fits and the noise-free reference.

    Raises
    ------
    ParameterError
        Bad parameters or an unusable table.

    Examples
    --------
    >>> r = analyse_statistics(omega=3e-4, noise=1e-8, avalanches=100, seed=1, scan=False)
    >>> r.n_avalanches, round(r.phases["tau_B"].mean)
    (100, 32)
    """
    from ..simulation import simulate

    model = DrumModel() if model is None else model
    if not isinstance(model, DrumModel):
        raise ParameterError("model must be a DrumModel")
    p = check_finite("p", p, positive=True)
    if noise is not None:
        noise = check_finite("noise", noise, nonneg=True)
    if omega is not None:
        omega = check_finite("omega", omega, positive=True)

    regime = n_micro = None
    if table is None:
        omega = DEFAULT_OMEGA if omega is None else omega
        noise = DEFAULT_NOISE if noise is None else noise
        if avalanches is None:
            avalanches = QUICK_AVALANCHES if quick else FULL_AVALANCHES
        if method not in ("fast", "heun"):
            raise ParameterError(f"method = {method!r} must be 'fast' or 'heun'")
        how = "auto" if noise == 0 else method
        run = simulate(
            model, omega=omega, noise=noise, avalanches=avalanches, seed=seed, dt=dt, method=how, progress=progress
        )
        table, regime, n_micro = run.avalanches, run.regime, run.n_microslips
        seed_out = run.metadata.get("seed")
        if len(table) == 0:
            raise ParameterError(
                f"omega = {omega:g}, noise = {noise:g}: the flow is continuous, no avalanche to analyse"
            )
    else:
        table = _check_table(table)
        w_tab = _table_omega(table)
        if omega is None:
            if w_tab is None:
                raise ParameterError("the table has no constant omega_B column: give omega")
            omega = w_tab
        elif w_tab is not None and abs(w_tab - omega) > 1e-9 * omega:
            raise ParameterError(f"omega = {omega:g} disagrees with the table's omega_B = {w_tab:g}")
        meta = metadata or {}
        if noise is None and meta.get("noise") is not None:
            noise = check_finite("noise", meta["noise"], nonneg=True)
        seed_out = meta.get("seed")
        regime = meta.get("regime")

    stats = phase_statistics(table, omega=omega, model=model)
    tau_d = table["tau_D"].to_numpy(dtype=float)
    try:
        tail = tail_fit(tau_d, p=p)
    except ParameterError:
        # too few avalanches (or a degenerate sample) for a tail: the rest still stands
        tail = None
    scans: tuple = ()
    if scan and tail is not None:
        scans = tuple(tail_scan(tau_d, p=p))
    det = deterministic_phases(model, omega) if deterministic else None
    return StatsResult(
        omega=float(omega),
        noise=noise,
        n_avalanches=int(len(table)),
        phases={k: stats[k] for k in PHASES},
        tau_A_check=stats["tau_A_check"],
        tail=tail,
        tail_scan=scans,
        deterministic=det,
        regime=regime,
        n_microslips=n_micro,
        seed=seed_out,
        model=model,
        table=table,
    )
