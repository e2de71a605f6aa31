"""Fig. 4(a): :func:`analyse_slowdown` and its :class:`SlowdownResult`.

``omega_c`` by bisection and from the canard; ``tau_D`` on the paper's window and on log-spaced
distances below ``omega_c``; the laws fitted there and ranked by AIC (at several cut-offs, with
residuals in ``ln tau`` and in ``tau``); the canard law and the local log-coefficient.
:meth:`SlowdownResult.to_dict` is the ``slowdown`` report contract.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ... import paper
from ...io import to_jsonable as _json
from ...model import DrumModel, ParameterError, check_finite
from .._checks import check_model as _check_model
from ._common import SLOWDOWN_RTOL, _check_rtol
from .canard import CanardProfile, canard_omega_c, canard_profile, fit_canard_law
from .critical import PAPER_MODEL_OMEGA_C, CriticalOmega, omega_c
from .cycle import avalanche_from_stick
from .field import _steady_eigenvalues
from .laws import LawFit, compare_laws, select_law

#: Display names of the fits of ``SlowdownResult.to_dict`` (report, figures, command line): the
#: power law with a free end is fitted twice, on the paper's window and near ``omega_c``.
FIT_NAMES = {
    "p_paper_omega_plus": f"paper's power law (omega_+ = {paper.OMEGA_PLUS:.2e} fixed), on the paper's window",
    "window_p_fitted": "window power law (omega_+ fitted), on the paper's window",
    "near_end_p": "near-end power law (end fitted), on the points near omega_c",
    "log_coefficient": "logarithmic law, on the points near omega_c",
}
#: Relative distances ``(omega_c - omega) / omega_c`` of the near-end data.
NEAR_RANGE = (1e-12, 1e-1)
#: The laws are ranked on the near-end points with ``delta / omega_c`` at most this.
SELECT_MAX_DISTANCE = 1e-4
#: Cut-offs at which the ranking is repeated to show it does not hinge on one choice.
CUTOFFS = (1e-1, 1e-2, 1e-4, 1e-6, 1e-8)


@dataclass(frozen=True)
class SlowdownResult:
    """Critical slowing down of ``tau_D`` and the end of the intermittent regime.

    Parameters
    ----------
    model : DrumModel
        The parameters.
    critical : CriticalOmega
        Bisection bracket of ``omega_c`` at ``rtol``.
    omega_c_fine : float
        The same bisection at ``rtol / 10`` (midpoint): its distance from
        ``critical.omega_c`` is the solver's share of the uncertainty.
    omega_c_canard : float
        :func:`canard_omega_c`, independent of the kernel.
    omega_plus_paper : float
        The fixed ``omega_+`` of the paper's law.
    omega, tau_D, tau_C_window : numpy.ndarray
        The paper's window and the phases there.
    distance, tau_D_near, tau_C_near, tau_B_near, theta_A_near : numpy.ndarray
        Near-end data at ``omega = omega_c - distance``.
    window_fits : dict
        ``power_law_paper`` (the paper's fit), ``power_law_fitted`` and
        ``logarithmic`` on the window.
    near_fits : dict
        The three laws on the near-end points with ``distance / omega_c <= select_max_distance``.
    near_fits_linear : dict
        The same with residuals in ``tau`` instead of ``ln tau``.
    best_law, best_law_linear : str
        Smallest AIC in ``near_fits`` / ``near_fits_linear``.
    best_by_cutoff : dict
        ``cutoff -> (best law, {law: AIC})`` for the near-end points below each cut-off.
    select_max_distance : float
        Largest ``distance / omega_c`` of the ranked near-end points.
    canard : CanardProfile
        At ``omega_c_canard``.
    canard_fit : LawFit
        :func:`fit_canard_law` on the selected near-end points.
    local_log_coefficient : numpy.ndarray
        ``-d tau_D / d ln(distance)`` at each near-end point (finite differences).
    canard_log_coefficient : numpy.ndarray
        ``1 / lambda_n`` at the predicted exit of each near-end point.
    steady : tuple
        ``(theta*, v*, Re lambda, |Im lambda|)`` of the steady state at ``omega_c``.
    elapsed_s : float
        Wall time of :func:`analyse_slowdown`.
    quick : bool
        Whether ``analyse_slowdown(quick=True)`` made it.

    Examples
    --------
    >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
    >>> res.best_law  # doctest: +SKIP
    'logarithmic'

    (Skipped: the analysis runs hundreds of bisections and fits, about a minute; the
    pieces run in the examples of :func:`omega_c` and :func:`compare_laws`.)
    """

    model: DrumModel
    critical: CriticalOmega
    omega_c_fine: float
    omega_c_canard: float
    omega_plus_paper: float
    omega: np.ndarray = field(repr=False)
    tau_D: np.ndarray = field(repr=False)
    tau_C_window: np.ndarray = field(repr=False)
    distance: np.ndarray = field(repr=False)
    tau_D_near: np.ndarray = field(repr=False)
    tau_C_near: np.ndarray = field(repr=False)
    tau_B_near: np.ndarray = field(repr=False)
    theta_A_near: np.ndarray = field(repr=False)
    window_fits: dict = field(repr=False)
    near_fits: dict = field(repr=False)
    near_fits_linear: dict = field(repr=False)
    best_law: str = ""
    best_law_linear: str = ""
    best_by_cutoff: dict = field(default_factory=dict, repr=False)
    select_max_distance: float = SELECT_MAX_DISTANCE
    canard: CanardProfile | None = field(default=None, repr=False)
    canard_fit: LawFit | None = field(default=None, repr=False)
    local_log_coefficient: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    canard_log_coefficient: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    steady: tuple = (math.nan,) * 4
    quick: bool = False
    elapsed_s: float = math.nan

    @property
    def omega_c(self) -> float:
        """Midpoint of the bisection bracket.

        Examples
        --------
        >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
        >>> res.omega_c  # doctest: +SKIP

        (Skipped: ``res`` takes about a minute; see :func:`analyse_slowdown`.)
        """
        return self.critical.omega_c

    @property
    def selected(self) -> np.ndarray:
        """Mask of the near-end points the laws are ranked on.

        Examples
        --------
        >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
        >>> res.distance[res.selected].max() <= 1e-4 * res.omega_c  # doctest: +SKIP

        (Skipped: ``res`` takes about a minute; see :func:`analyse_slowdown`.)
        """
        return self.distance <= self.select_max_distance * self.omega_c

    def tau_C_limit(self) -> dict:
        """``tau_C`` near ``omega_c``: its value at the nearest point and its spread over the last decades.

        Returns
        -------
        dict
            ``nearest``, ``min_below_1e-6``, ``max_below_1e-6`` and the values on the window.

        Examples
        --------
        >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
        >>> res.tau_C_limit()["nearest"]  # doctest: +SKIP

        (Skipped: ``res`` takes about a minute; see :func:`analyse_slowdown`.)
        """
        sel = self.distance <= 1e-6 * self.omega_c
        x = self.tau_C_near[sel]
        return {
            "nearest": float(self.tau_C_near[np.argmin(self.distance)]),
            "min_below_1e-6": float(x.min()) if x.size else math.nan,
            "max_below_1e-6": float(x.max()) if x.size else math.nan,
            "window_first": float(self.tau_C_window[0]),
        }

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the ``slowdown`` report contract).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
        >>> res.to_dict()["best_law"]  # doctest: +SKIP

        (Skipped: ``res`` takes about a minute; see :func:`analyse_slowdown`.)
        """
        pp = self.window_fits["power_law_paper"]
        pf = self.near_fits["power_law_fitted"]
        lg = self.near_fits["logarithmic"]
        wf = self.window_fits["power_law_fitted"]
        cr = self.critical
        sel = self.selected
        out = {
            "omega_c": self.omega_c,
            "omega_c_bracket": [cr.lo, cr.hi],
            "omega_c_rel_width": cr.rel_width,
            "omega_c_rtol": cr.rtol,
            "omega_c_fine_rtol": cr.check_rtol,
            "omega_c_uncertainty": cr.uncertainty,
            "omega_c_fine": self.omega_c_fine,
            "omega_c_canard": self.omega_c_canard,
            "omega_c_rel_diff_fine": (self.omega_c_fine - self.omega_c) / self.omega_c,
            "omega_c_rel_diff_canard": (self.omega_c_canard - self.omega_c) / self.omega_c,
            "omega_r": self.model.omega_r,
            "omega_m": self.model.omega_m,
            "omega_r_stops": cr.omega_r_stops,
            "omega_m_stops": cr.omega_m_stops,
            "max_slip": cr.max_slip,
            "confirm_max_slip": cr.confirm_max_slip,
            "longest_stopping_slip": cr.at_lo.slip_duration,
            "tau_D_at_bracket_lo": cr.at_lo.tau_D,
            "omega_plus_paper": self.omega_plus_paper,
            "p_paper": paper.P,
            "p_paper_omega_plus": pp.param("p"),
            "p_paper_omega_plus_stderr": pp.err("p"),
            "p_paper_omega_plus_bootstrap_stderr": pp.bootstrap_stderr[1],
            "A_paper_omega_plus": pp.param("A"),
            # the two fits of the power law with a free end have distinct names:
            # "near_end_*" (near omega_c, ranked by AIC) and "window_*" (on the paper's window)
            "near_end_p": pf.param("p"),
            "near_end_p_stderr": pf.err("p"),
            "near_end_omega_end": pf.param("omega_plus"),
            "near_end_omega_end_stderr": pf.err("omega_plus"),
            "near_end_omega_end_minus_omega_c": pf.param("omega_plus") - self.omega_c,
            "fit_names": dict(FIT_NAMES),
            "aic_n": int(sel.sum()),
            "aic_k": {k: f.k for k, f in self.near_fits.items()},
            "aic_canard_k": self.canard_fit.k if self.canard_fit is not None else None,
            # deprecated aliases of near_end_* (read by `drumflow slowdown` until it uses the new keys)
            "p_fitted": pf.param("p"),
            "p_fitted_stderr": pf.err("p"),
            "omega_plus_fitted": pf.param("omega_plus"),
            "omega_plus_fitted_stderr": pf.err("omega_plus"),
            "omega_plus_fitted_minus_omega_c": pf.param("omega_plus") - self.omega_c,
            "p_fitted_data": "near-end points with distance/omega_c <= select_max_distance",
            "window_p_fitted": wf.param("p"),
            "window_p_fitted_stderr": wf.err("p"),
            "window_omega_plus_fitted": wf.param("omega_plus"),
            "window_omega_plus_fitted_stderr": wf.err("omega_plus"),
            "log_coefficient": lg.param("a"),
            "log_coefficient_stderr": lg.err("a"),
            "log_coefficient_bootstrap_stderr": lg.bootstrap_stderr[0],
            "log_intercept": lg.param("b"),
            "log_intercept_stderr": lg.err("b"),
            "best_law": self.best_law,
            "best_law_linear": self.best_law_linear,
            "select_max_distance": self.select_max_distance,
            "n_selected": int(sel.sum()),
            "aic": {k: f.aic for k, f in self.near_fits.items()},
            "aic_linear": {k: f.aic for k, f in self.near_fits_linear.items()},
            "aic_power_law_paper": self.near_fits["power_law_paper"].aic,
            "aic_power_law_fitted": pf.aic,
            "aic_logarithmic": lg.aic,
            "aic_canard": self.canard_fit.aic if self.canard_fit is not None else None,
            "rss": {k: f.rss for k, f in self.near_fits.items()},
            "rss_canard": self.canard_fit.rss if self.canard_fit is not None else None,
            "best_by_cutoff": {f"{c:g}": {"best": b, "aic": a} for c, (b, a) in self.best_by_cutoff.items()},
            "window_fits": {k: f.to_dict() for k, f in self.window_fits.items()},
            "near_fits": {k: f.to_dict() for k, f in self.near_fits.items()},
            "near_fits_linear": {k: f.to_dict() for k, f in self.near_fits_linear.items()},
            "canard_fit": self.canard_fit.to_dict() if self.canard_fit is not None else None,
            "canard_duration": self.canard.duration if self.canard is not None else None,
            "canard_total_log_growth": float(self.canard.log_growth[-1]) if self.canard is not None else None,
            "canard_max_rate": float(self.canard.rate.max()) if self.canard is not None else None,
            "steady_theta": self.steady[0],
            "steady_v": self.steady[1],
            "steady_eigenvalue_real": self.steady[2],
            "steady_eigenvalue_imag": self.steady[3],
            "tau_C_near_end": self.tau_C_limit(),
            "omega": self.omega,
            "tau_D": self.tau_D,
            "tau_C": self.tau_C_window,
            "distance": self.distance,
            "tau_D_near": self.tau_D_near,
            "tau_C_near": self.tau_C_near,
            "tau_B_near": self.tau_B_near,
            "theta_A_near": self.theta_A_near,
            "local_log_coefficient": self.local_log_coefficient,
            "canard_log_coefficient": self.canard_log_coefficient,
            "model": self.model.params(),
            "quick": self.quick,
            "elapsed_s": self.elapsed_s,
        }
        return _json(out)


def _phases(model: DrumModel, omegas: np.ndarray, rtol: float, max_slip: float) -> np.ndarray:
    """``(tau_B, tau_C, tau_D, theta_A)`` per ``omega``; ``NaN`` where the avalanche does not stop."""
    out = np.full((omegas.size, 4), np.nan)
    for i, w in enumerate(omegas):
        a = avalanche_from_stick(model, float(w), rtol=rtol, max_slip=max_slip)
        if a is not None:
            out[i] = (a.tau_B, a.tau_C, a.tau_D, a.theta_A)
    return out


def analyse_slowdown(
    model: DrumModel | None = None,
    quick: bool = False,
    *,
    rtol: float = SLOWDOWN_RTOL,
    seed: int | np.random.SeedSequence = 0,
    window: Sequence[float] | None = None,
    omega_plus_paper: float | None = None,
    select_max_distance: float = SELECT_MAX_DISTANCE,
) -> SlowdownResult:
    """Fig. 4(a): ``tau_D`` towards the end of the intermittent regime, the laws, the exact end.

    Steps: :func:`omega_c` (at ``rtol`` and ``rtol / 10``) and
    :func:`canard_omega_c`; ``tau_D`` on the paper's window and on log-spaced
    distances ``1e-12 .. 1e-1`` times ``omega_c`` below it (8 per decade, 2 when
    ``quick``); the three laws on the window and on the near-end points
    (``distance <= select_max_distance * omega_c``), ranked by AIC with residuals
    in ``ln tau`` (and, as a check, in ``tau``, and at other cut-offs); the canard
    law and the local log-coefficient ``1 / lambda_n`` as the independent rate.

    Parameters
    ----------
    model : DrumModel or None
        The paper's parameters if ``None``.
    quick : bool
        Fewer near-end points (2 per decade instead of 8) and bootstrap resamples (100 instead of 400).
    rtol : float
        Solver tolerance of every run.
    seed : int or SeedSequence
        Seed of the bootstrap.
    window : (float, float), optional
        Range of the 20 evenly spaced ``omega`` of the paper's fit. Default
        :data:`drumflow.paper.WINDOW` for the paper's parameters; for others the same
        fractions of ``omega_c`` as the paper's window is of its ``omega_+``.
    omega_plus_paper : float, optional
        Fixed ``omega_+`` of the paper's law. Default :data:`drumflow.paper.OMEGA_PLUS` for
        the paper's parameters; for others ``omega_c OMEGA_PLUS / PAPER_MODEL_OMEGA_C``,
        the paper's offset relative to the end of its parameters (the paper gives no value).
    select_max_distance : float
        Near-end points with ``distance / omega_c`` up to this are ranked.

    Returns
    -------
    SlowdownResult
        Everything above; :meth:`SlowdownResult.to_dict` is the JSON contract.

    Raises
    ------
    ParameterError
        For a bad model, ``rtol``, ``seed``, ``window`` (not ``lo < hi`` below ``omega_c``),
        ``omega_plus_paper`` or ``select_max_distance`` outside ``[1e-11, 1e-1]``.

    Examples
    --------
    >>> res = analyse_slowdown(quick=True)  # doctest: +SKIP
    >>> res.critical.omega_c  # doctest: +SKIP
    0.00047412265964905...

    (Skipped: about a minute; see :class:`SlowdownResult`.)
    """
    t_start = time.perf_counter()
    model = _check_model(model)
    rtol = _check_rtol(rtol)
    select_max_distance = check_finite("select_max_distance", select_max_distance, positive=True)
    if not NEAR_RANGE[0] * 10 <= select_max_distance <= NEAR_RANGE[1]:
        raise ParameterError(f"select_max_distance = {select_max_distance:g} must lie in [1e-11, 1e-1]")
    if isinstance(seed, np.random.SeedSequence):
        ss = seed
    elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0:
        ss = np.random.SeedSequence(int(seed))
    else:
        raise ParameterError(f"seed = {seed!r} must be a non-negative integer or a SeedSequence")
    rng = np.random.Generator(np.random.PCG64(ss))
    if window is not None:
        try:
            w_lo, w_hi = (
                check_finite(n, x, positive=True) for n, x in zip(("window[0]", "window[1]"), window, strict=True)
            )
        except (TypeError, ValueError):
            raise ParameterError(f"window = {window!r} must be two numbers (lo, hi)") from None
        if not w_lo < w_hi:
            raise ParameterError(f"window = ({w_lo:g}, {w_hi:g}) needs lo < hi")
    if omega_plus_paper is not None:
        omega_plus_paper = check_finite("omega_plus_paper", omega_plus_paper, positive=True)
    n_boot = 100 if quick else 400
    per_decade = 2 if quick else 8

    crit = omega_c(model, rtol=rtol)
    wc = crit.omega_c
    wc_canard = canard_omega_c(model, (crit.lo * (1.0 - 1e-6), crit.hi * (1.0 + 1e-6)))

    paper_model = model == DrumModel()
    if omega_plus_paper is None:
        # the paper's offset of omega_+ above the end, for its parameters, measured here
        omega_plus_paper = paper.OMEGA_PLUS if paper_model else wc * (paper.OMEGA_PLUS / PAPER_MODEL_OMEGA_C)
    omega_plus_paper = check_finite("omega_plus_paper", omega_plus_paper, positive=True)
    if window is None:
        w_lo, w_hi = paper.WINDOW if paper_model else (wc * x / paper.OMEGA_PLUS for x in paper.WINDOW)
    if not w_hi < min(wc, omega_plus_paper):
        raise ParameterError(
            f"window upper end {w_hi:g} must lie below omega_c = {wc:.6g} and omega_plus_paper = {omega_plus_paper:g}"
        )

    omegas = np.linspace(w_lo, w_hi, paper.WINDOW_POINTS)
    win = _phases(model, omegas, rtol, crit.max_slip)
    n_dec = round(math.log10(NEAR_RANGE[1] / NEAR_RANGE[0]))
    rel = np.logspace(math.log10(NEAR_RANGE[0]), math.log10(NEAR_RANGE[1]), n_dec * per_decade + 1)
    w_near = wc - rel * wc
    dist = wc - w_near  # exact: the distance of the omega actually simulated
    rel = dist / wc
    near = _phases(model, w_near, rtol, crit.max_slip)

    ok_w = np.isfinite(win[:, 2])
    window_fits = compare_laws(omegas[ok_w], win[ok_w, 2], wc, omega_plus_paper, n_bootstrap=n_boot, rng=rng)
    ok = np.isfinite(near[:, 2])
    sel = ok & (rel <= select_max_distance)
    w_sel, t_sel = w_near[sel], near[sel, 2]
    near_fits = compare_laws(w_sel, t_sel, wc, omega_plus_paper, n_bootstrap=n_boot, rng=rng)
    near_lin = compare_laws(w_sel, t_sel, wc, omega_plus_paper, space="linear")
    best = select_law(near_fits)
    best_lin = select_law(near_lin)
    by_cut = {}
    for c in CUTOFFS:
        m = ok & (rel <= c)
        if m.sum() >= 6:
            fits = compare_laws(w_near[m], near[m, 2], wc, omega_plus_paper)
            by_cut[c] = (select_law(fits), {k: f.aic for k, f in fits.items()})

    prof = canard_profile(model, wc_canard)
    cfit = fit_canard_law(prof, rel[sel], t_sel)
    # local coefficient of the log law, measured (finite differences) and from the canard
    local = np.full(rel.size, np.nan)
    if ok.sum() >= 3:
        local[ok] = -np.gradient(near[ok, 2], np.log(rel[ok]))
    s_exit = prof.exit_time(np.log(1.0 / rel) + cfit.param("C"))
    with np.errstate(divide="ignore"):
        canard_a = np.where(prof.rate_at(s_exit) > 0, 1.0 / prof.rate_at(s_exit), np.nan)

    return SlowdownResult(
        model=model,
        critical=crit,
        omega_c_fine=crit.check_omega_c,
        omega_c_canard=wc_canard,
        omega_plus_paper=omega_plus_paper,
        omega=omegas,
        tau_D=win[:, 2],
        tau_C_window=win[:, 1],
        distance=dist,
        tau_D_near=near[:, 2],
        tau_C_near=near[:, 1],
        tau_B_near=near[:, 0],
        theta_A_near=near[:, 3],
        window_fits=window_fits,
        near_fits=near_fits,
        near_fits_linear=near_lin,
        best_law=best,
        best_law_linear=best_lin,
        best_by_cutoff=by_cut,
        select_max_distance=select_max_distance,
        canard=prof,
        canard_fit=cfit,
        local_log_coefficient=local,
        canard_log_coefficient=canard_a,
        steady=_steady_eigenvalues(model, wc),
        quick=quick,
        elapsed_s=time.perf_counter() - t_start,
    )
