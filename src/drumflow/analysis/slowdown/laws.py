"""Model-free laws of ``tau_D(omega)`` near the end, fitted by least squares and ranked by AIC.

The paper's law ``tau_D = A (omega_+ - omega)^-p`` with ``omega_+`` fixed or fitted
(:func:`fit_power_law`) and the logarithm ``tau_D = -a ln(omega_c - omega) + b``
(:func:`fit_log_law`) are fitted to the same points (:func:`compare_laws`) and ranked by AIC
(:func:`select_law`). :class:`LawFit` holds one fit (the canard law's too,
:func:`~drumflow.analysis.slowdown.fit_canard_law`) and evaluates the closed-form laws.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from scipy.optimize import least_squares

from ... import paper
from ...io import to_jsonable as _json
from ...model import ParameterError, check_finite
from ...numerics.fits import aic as _aic
from ...numerics.fits import bootstrap_std as _bootstrap
from ...numerics.fits import least_squares_cov as _lsq

#: The three laws ranked by :func:`select_law`.
FIT_LAWS = ("power_law_paper", "power_law_fitted", "logarithmic")
#: Where the residuals of a fit are taken: of ``ln tau`` or of ``tau``.
Space = Literal["log", "linear"]


@dataclass(frozen=True)
class LawFit:
    """A least-squares fit of one law for ``tau_D(omega)``.

    The residuals are ``ln(tau) - ln(model)`` (``space = "log"``, the paper's
    log-log least squares, used for every law so that their AIC compare) or
    ``tau - model`` (``space = "linear"``).

    Parameters
    ----------
    law : str
        ``"power_law_paper"`` (``tau = A (omega_+ - omega)^-p``, ``omega_+`` fixed),
        ``"power_law_fitted"`` (the same with ``omega_+`` fitted),
        ``"logarithmic"`` (``tau = -a ln(omega_end - omega) + b``, ``omega_end`` fixed), or
        ``"canard"`` (:func:`fit_canard_law`).
    names, values, stderr : tuple
        Parameters, estimates and standard errors from the covariance
        ``s^2 (J^T J)^-1``, ``s^2 = RSS / (n - k)``.
    bootstrap_stderr : tuple
        Standard deviation of the estimates over bootstrap resamples of the points
        (``NaN`` if none were drawn).
    omega_end : float
        ``omega_+`` (fixed or fitted) of a power law, ``omega_c`` of the log law.
    rss, n, k, aic : float, int, int, float
        Residual sum of squares, points, fitted parameters,
        ``AIC = n ln(RSS / n) + 2 k``.
    space : {"log", "linear"}
    residuals : numpy.ndarray
        Residuals at the fitted points.

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> tau = 30 - 5 * np.log(d)
    >>> fit = fit_log_law(d, tau, omega_end=4.74e-4)
    >>> fit.law, round(fit.param("a"), 6), round(fit.param("b"), 6)
    ('logarithmic', 5.0, 30.0)
    """

    law: str
    names: tuple[str, ...]
    values: tuple[float, ...]
    stderr: tuple[float, ...]
    bootstrap_stderr: tuple[float, ...]
    omega_end: float
    rss: float
    n: int
    k: int
    aic: float
    space: str
    residuals: np.ndarray = field(repr=False, compare=False)

    def param(self, name: str) -> float:
        """Estimate of parameter ``name``.

        Parameters
        ----------
        name : str
            One of :attr:`names`.

        Returns
        -------
        float
            The estimate.

        Examples
        --------
        >>> fit = fit_log_law([1e-8, 1e-7, 1e-6], [100.0, 90.0, 80.0])
        >>> fit.names, round(fit.param("b"), 4)
        (('a', 'b'), 20.0)
        """
        return self.values[self.names.index(name)]

    def err(self, name: str) -> float:
        """Standard error of parameter ``name``.

        Parameters
        ----------
        name : str
            One of :attr:`names`.

        Returns
        -------
        float
            Its standard error (from the covariance of the fit).

        Examples
        --------
        >>> fit = fit_log_law([1e-8, 1e-7, 1e-6], [100.0, 90.0, 80.0])
        >>> fit.err("a") < 1e-9
        True
        """
        return self.stderr[self.names.index(name)]

    def predict(self, omega: Any) -> np.ndarray:
        """The fitted law at ``omega`` (``NaN`` where it is undefined).

        Parameters
        ----------
        omega : float or array_like of float
            Drives.

        Returns
        -------
        numpy.ndarray
            The law's ``tau`` at ``omega``.

        Raises
        ------
        ParameterError
            For a law without a closed form in ``omega`` (``canard``).

        Examples
        --------
        >>> fit = fit_log_law([1e-8, 1e-7, 1e-6], [100.0, 90.0, 80.0], omega_end=1e-3)
        >>> round(float(fit.predict(1e-3 - 1e-7)), 4)
        90.0
        """
        w = np.asarray(omega, dtype=float)
        d = self.omega_end - w
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.law == "logarithmic":
                out = self.param("b") - self.param("a") * np.log(d)
            elif self.law in ("power_law_paper", "power_law_fitted"):
                out = self.param("A") * d ** (-self.param("p"))
            else:
                raise ParameterError(f"law {self.law!r} has no closed form in omega")
        return np.where(d > 0, out, np.nan)

    def to_dict(self) -> dict:
        """Plain dictionary.

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> fit_log_law([1e-8, 1e-7, 1e-6], [100.0, 90.0, 80.0]).to_dict()["law"]
        'logarithmic'
        """
        return _json(
            {
                "law": self.law,
                "params": dict(zip(self.names, self.values, strict=True)),
                "stderr": dict(zip(self.names, self.stderr, strict=True)),
                "bootstrap_stderr": dict(zip(self.names, self.bootstrap_stderr, strict=True)),
                "omega_end": self.omega_end,
                "rss": self.rss,
                "n": self.n,
                "k": self.k,
                "aic": self.aic,
                "space": self.space,
            }
        )


def _check_xy(x: Any, y: Any, xname: str, min_points: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        xa = np.asarray(x, dtype=float).ravel()
        ya = np.asarray(y, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError(f"{xname} and tau must be arrays of numbers") from None
    if xa.size != ya.size:
        raise ParameterError(f"{xname} has {xa.size} values but tau has {ya.size}")
    keep = np.isfinite(xa) & np.isfinite(ya)
    xa, ya = xa[keep], ya[keep]
    if xa.size < min_points:
        raise ParameterError(f"need at least {min_points} finite points, got {xa.size}")
    if np.any(ya <= 0):
        raise ParameterError("tau must be > 0")
    return xa, ya


def _check_space(space: str) -> None:
    if space not in ("log", "linear"):
        raise ParameterError(f"space = {space!r} must be 'log' or 'linear'")


def _power_residual(space: Space, w: np.ndarray, y: np.ndarray):
    ly = np.log(y)

    def res(ln_a: float, p: float, wp: float) -> np.ndarray:
        ln_model = ln_a - p * np.log(wp - w)
        return ln_model - ly if space == "log" else np.exp(ln_model) - y

    return res


def fit_power_law(
    omega: Any,
    tau: Any,
    omega_plus: float | None = None,
    *,
    space: Space = "log",
    n_bootstrap: int = 0,
    rng: np.random.Generator | None = None,
) -> LawFit:
    """Fit ``tau = A (omega_+ - omega)^-p``, with ``omega_+`` fixed or fitted.

    With ``omega_plus`` given and ``space = "log"`` this is the paper's fit: linear
    least squares of ``ln tau`` on ``ln(omega_+ - omega)``. With ``omega_plus = None``
    ``omega_+`` is fitted too, as ``omega_+ = max(omega) + exp(u)`` (so the law stays
    defined on the data), from several starts ``exp(u) = max(omega) * 10^-15 .. 10^-1``
    keeping the smallest RSS; its standard error is ``exp(u) se(u)``.

    Parameters
    ----------
    omega, tau : array_like
        Drives (all below ``omega_plus``) and durations ``> 0``.
    omega_plus : float, optional
        Fixed ``omega_+``; ``None`` to fit it.
    space : {"log", "linear"}
        Residuals of ``ln tau`` or of ``tau``.
    n_bootstrap : int
        Bootstrap resamples of the points for ``bootstrap_stderr`` (needs ``rng``).
    rng : numpy.random.Generator, optional
        Random stream of the bootstrap.

    Returns
    -------
    LawFit
        Parameters ``A, p`` (and ``omega_plus``).

    Raises
    ------
    ParameterError
        For a bad ``space``, too few points, an ``omega_plus`` not above every ``omega``, or a fit that fails.

    Examples
    --------
    >>> import numpy as np
    >>> w = 4.74e-4 - np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> fit = fit_power_law(w, 2 * (4.76e-4 - w) ** -0.5, omega_plus=4.76e-4)
    >>> round(fit.param("A"), 6), round(fit.param("p"), 6)
    (2.0, 0.5)
    """
    _check_space(space)
    w, y = _check_xy(omega, tau, "omega", 3 if omega_plus is not None else 4)
    wmax = float(w.max())
    res = _power_residual(space, w, y)
    if omega_plus is not None:
        wp = check_finite("omega_plus", omega_plus, positive=True)
        if not wp > wmax:
            raise ParameterError(f"omega_plus = {wp:g} must exceed every omega (max {wmax:g})")
        X = np.column_stack([np.ones_like(w), -np.log(wp - w)])

        def once(idx: np.ndarray) -> np.ndarray:
            lin = np.linalg.lstsq(X[idx], np.log(y[idx]), rcond=None)[0]
            if space == "log":
                return lin
            r = _power_residual(space, w[idx], y[idx])
            return least_squares(lambda q: r(q[0], q[1], wp), lin, method="lm").x

        x0 = np.linalg.lstsq(X, np.log(y), rcond=None)[0]
        x, cov, rss = _lsq(lambda q: res(q[0], q[1], wp), x0)
        r = res(x[0], x[1], wp)
        se = np.sqrt(np.diag(cov))
        boot = _bootstrap(once, w.size, 2, n_bootstrap, rng)
        a = math.exp(x[0])
        return LawFit(
            law="power_law_paper",
            names=("A", "p"),
            values=(a, float(x[1])),
            stderr=(a * float(se[0]), float(se[1])),
            bootstrap_stderr=(a * float(boot[0]), float(boot[1])),
            omega_end=wp,
            rss=rss,
            n=w.size,
            k=2,
            aic=_aic(rss, w.size, 2),
            space=space,
            residuals=r,
        )

    # omega_+ fitted: u = ln(omega_+ - max(omega)), bounded so that the offset stays
    # between round-off of omega and omega itself. The law is evaluated on
    # omega_+ - omega = exp(u) + (max(omega) - omega): forming omega_+ itself would
    # round offsets below one ulp of omega away and make the fit blind to u.
    gap = wmax - w  # exact (Sterbenz) for omega within a factor 2 of each other
    u_lo, u_hi = math.log(wmax * 1e-16), math.log(wmax * 10.0)
    bounds = ([-np.inf, -np.inf, u_lo], [np.inf, np.inf, u_hi])
    ly = np.log(y)

    def resu(q: np.ndarray, gg: np.ndarray = gap, yy: np.ndarray = y, lyy: np.ndarray = ly) -> np.ndarray:
        ln_model = q[0] - q[1] * np.log(math.exp(q[2]) + gg)
        return ln_model - lyy if space == "log" else np.exp(ln_model) - yy

    best = None
    for e in range(-15, 0):
        u0 = math.log(wmax * 10.0**e)
        Xs = np.column_stack([np.ones_like(w), -np.log(math.exp(u0) + gap)])
        lin = np.linalg.lstsq(Xs, ly, rcond=None)[0]
        try:
            sol = least_squares(resu, np.array([lin[0], lin[1], u0]), bounds=bounds)
        except (ValueError, FloatingPointError):
            continue
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None:
        raise ParameterError("the power law with fitted omega_+ could not be fitted to these points")
    x, cov, rss = _lsq(resu, best.x, bounds=bounds)
    r = resu(x)
    se = np.sqrt(np.abs(np.diag(cov)))
    off = math.exp(x[2])

    def once_f(idx: np.ndarray) -> np.ndarray:
        sol = least_squares(lambda q: resu(q, gap[idx], y[idx], ly[idx]), x, bounds=bounds)
        # the spread of omega_+ is that of its offset from the fixed max(omega)
        return np.array([math.exp(sol.x[0]), sol.x[1], math.exp(sol.x[2])])

    boot = _bootstrap(once_f, w.size, 3, n_bootstrap, rng)
    a = math.exp(x[0])
    return LawFit(
        law="power_law_fitted",
        names=("A", "p", "omega_plus"),
        values=(a, float(x[1]), wmax + off),
        stderr=(a * float(se[0]), float(se[1]), off * float(se[2])),
        bootstrap_stderr=tuple(float(b) for b in boot),
        omega_end=wmax + off,
        rss=rss,
        n=w.size,
        k=3,
        aic=_aic(rss, w.size, 3),
        space=space,
        residuals=r,
    )


def fit_log_law(
    distance: Any,
    tau: Any,
    omega_end: float = 0.0,
    *,
    space: Space = "log",
    n_bootstrap: int = 0,
    rng: np.random.Generator | None = None,
) -> LawFit:
    """Fit ``tau = -a ln(delta) + b`` with ``delta = omega_end - omega > 0`` given.

    Linear least squares in ``tau`` start the fit; with ``space = "log"`` the
    residuals are ``ln tau - ln(b - a ln delta)``.

    Parameters
    ----------
    distance : array_like
        ``delta = omega_c - omega > 0`` (natural log is taken).
    tau : array_like
        Durations ``> 0``.
    omega_end : float
        Stored as the law's end so that :meth:`LawFit.predict` works in ``omega``.
    space : {"log", "linear"}
        Residuals of ``ln tau`` or of ``tau``.
    n_bootstrap : int
        Bootstrap resamples for ``bootstrap_stderr`` (needs ``rng``).
    rng : numpy.random.Generator, optional
        Random stream of the bootstrap.

    Returns
    -------
    LawFit
        Parameters ``a, b``.

    Raises
    ------
    ParameterError
        For a bad ``space``, fewer than 3 points, or a distance or ``tau`` ``<= 0``.

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> tau = 30 - 5 * np.log(d)
    >>> fit = fit_log_law(d, tau)
    >>> round(fit.param("a"), 6), fit.rss < 1e-20
    (5.0, True)
    """
    _check_space(space)
    d, y = _check_xy(distance, tau, "distance", 3)
    if np.any(d <= 0):
        raise ParameterError("distance = omega_c - omega must be > 0")
    omega_end = check_finite("omega_end", omega_end)
    L = np.log(d)

    def res(q: np.ndarray, LL: np.ndarray = L, yy: np.ndarray = y) -> np.ndarray:
        m = q[1] - q[0] * LL
        if space == "linear":
            return m - yy
        # the law is only defined where it is positive: penalise, do not take log of <= 0
        return np.where(m > 0, np.log(np.where(m > 0, m, 1.0)) - np.log(yy), 1e3)

    def start(LL: np.ndarray, yy: np.ndarray) -> np.ndarray:
        X = np.column_stack([-LL, np.ones_like(LL)])
        return np.linalg.lstsq(X, yy, rcond=None)[0]

    def once(idx: np.ndarray) -> np.ndarray:
        return least_squares(lambda q: res(q, L[idx], y[idx]), start(L[idx], y[idx]), method="lm").x

    x, cov, rss = _lsq(res, start(L, y))
    r = res(x)
    se = np.sqrt(np.diag(cov))
    boot = _bootstrap(once, d.size, 2, n_bootstrap, rng)
    return LawFit(
        law="logarithmic",
        names=("a", "b"),
        values=(float(x[0]), float(x[1])),
        stderr=(float(se[0]), float(se[1])),
        bootstrap_stderr=(float(boot[0]), float(boot[1])),
        omega_end=omega_end,
        rss=rss,
        n=d.size,
        k=2,
        aic=_aic(rss, d.size, 2),
        space=space,
        residuals=r,
    )


def compare_laws(
    omega: Any,
    tau: Any,
    omega_end: float,
    omega_plus_paper: float = paper.OMEGA_PLUS,
    *,
    space: Space = "log",
    n_bootstrap: int = 0,
    rng: np.random.Generator | None = None,
) -> dict[str, LawFit]:
    """Fit the three laws of :data:`FIT_LAWS` to the same points.

    Parameters
    ----------
    omega, tau : array_like
        The data, ``omega < omega_end``.
    omega_end : float
        ``omega_c`` of the logarithmic law (distances ``omega_end - omega``).
    omega_plus_paper : float
        The fixed ``omega_+`` of ``"power_law_paper"``.
    space : {"log", "linear"}
        Residuals of ``ln tau`` or of ``tau`` (:func:`fit_power_law`).
    n_bootstrap : int
        Bootstrap resamples (needs ``rng``).
    rng : numpy.random.Generator, optional
        Random stream of the bootstrap.

    Returns
    -------
    dict
        ``law -> LawFit``; rank them with :func:`select_law`.

    Raises
    ------
    ParameterError
        For fewer than 4 points, values not finite and positive, or an ``omega >= omega_end``.

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> tau = 30 - 5 * np.log(d)
    >>> fits = compare_laws(4.74e-4 - d, tau, omega_end=4.74e-4)
    >>> sorted(fits), select_law(fits)
    (['logarithmic', 'power_law_fitted', 'power_law_paper'], 'logarithmic')
    """
    omega_end = check_finite("omega_end", omega_end, positive=True)
    w, y = _check_xy(omega, tau, "omega", 4)
    if not np.all(w < omega_end):
        raise ParameterError(f"every omega must lie below omega_end = {omega_end:g}")
    kw = {"space": space, "n_bootstrap": n_bootstrap, "rng": rng}
    return {
        "power_law_paper": fit_power_law(w, y, omega_plus_paper, **kw),
        "power_law_fitted": fit_power_law(w, y, None, **kw),
        "logarithmic": fit_log_law(omega_end - w, y, omega_end, **kw),
    }


def select_law(fits: Mapping[str, LawFit]) -> str:
    """The law of :data:`FIT_LAWS` with the smallest AIC (all fitted to the same points, same residuals).

    Parameters
    ----------
    fits : mapping of str to LawFit
        Fits of the laws to the same points (:func:`compare_laws`).

    Returns
    -------
    str
        The law's name.

    Raises
    ------
    ParameterError
        If the fits do not share their points and residual space.

    Examples
    --------
    >>> import numpy as np
    >>> d = np.array([1e-8, 1e-7, 1e-6, 1e-5])
    >>> tau = 30 - 5 * np.log(d)
    >>> select_law(compare_laws(4.74e-4 - d, tau, omega_end=4.74e-4))
    'logarithmic'
    """
    cand = {k: f for k, f in fits.items() if k in FIT_LAWS}
    if not cand:
        raise ParameterError(f"no fit of {', '.join(FIT_LAWS)} given")
    if len({(f.n, f.space) for f in cand.values()}) != 1:
        raise ParameterError("AIC compares fits to the same points in the same residual space only")
    return min(cand, key=lambda k: cand[k].aic)
