"""One noise-free avalanche from stick at ``theta_m`` at fixed ``omega``.

At fixed ``omega`` and ``D0 = 0`` every avalanche starts from stick at ``theta_m``, so one
avalanche from there (:func:`avalanche_from_stick`) is the whole periodic sequence: its phases
``tau_B, tau_C, tau_D`` (:class:`StickAvalanche`) are the data of the slowing down, and whether
it stops at all decides the end of the intermittent regime
(:func:`~drumflow.analysis.slowdown.omega_c`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ...io import to_jsonable as _json
from ...limits import default_max_slip
from ...model import DrumModel, ParameterError, check_finite
from ...simulation import simulate
from .._checks import check_model as _check_model
from ._common import SLOWDOWN_RTOL, _check_rtol


@dataclass(frozen=True)
class StickAvalanche:
    """One noise-free avalanche started from stick at ``theta_m`` at fixed ``omega``.

    Parameters
    ----------
    omega : float
        The drive.
    tau_B, tau_C, tau_D : float
        Phase durations (``docs/model.md``): B -> C (peak), C -> D (fold crossing),
        D -> A (stop). ``NaN`` for ``tau_C, tau_D`` if the slip stopped without
        crossing the fold.
    theta_A : float
        Angle at the stop.
    v_peak : float
        Largest velocity.

    Examples
    --------
    >>> a = avalanche_from_stick(DrumModel(), 4.7e-4)
    >>> round(a.tau_D, 2), round(a.v_peak, 4)
    (66.84, 1.0343)
    """

    omega: float
    tau_B: float
    tau_C: float
    tau_D: float
    theta_A: float
    v_peak: float

    @property
    def slip_duration(self) -> float:
        """``tau_B + tau_C + tau_D``: B to A.

        Examples
        --------
        >>> a = avalanche_from_stick(DrumModel(), 4.7e-4)
        >>> a.slip_duration == a.tau_B + a.tau_C + a.tau_D
        True
        """
        return self.tau_B + self.tau_C + self.tau_D

    def to_dict(self) -> dict:
        """Plain dictionary (``None`` for missing values).

        Returns
        -------
        dict
            The fields as plain, JSON-ready values.

        Examples
        --------
        >>> round(avalanche_from_stick(DrumModel(), 4.7e-4).to_dict()["tau_D"], 2)
        66.84
        """
        return _json({k: getattr(self, k) for k in ("omega", "tau_B", "tau_C", "tau_D", "theta_A", "v_peak")})


def avalanche_from_stick(
    model: DrumModel | None,
    omega: float,
    *,
    rtol: float = SLOWDOWN_RTOL,
    max_slip: float | None = None,
) -> StickAvalanche | None:
    """The avalanche started from ``v = 0``, ``theta = theta_m``, or ``None`` if it never stops.

    The kernel treats a stuck state with ``theta >= theta_m`` as the onset B, so
    starting at exactly ``theta_m`` makes ``t = 0`` the time of B; this is the state
    every avalanche of the periodic noise-free sequence starts from.

    Parameters
    ----------
    model : DrumModel or None
        Parameters (the paper's if ``None``).
    omega : float
        Fixed drive ``> 0``.
    rtol : float
        Relative tolerance of the adaptive Dormand-Prince kernel (``atol = rtol / 100``).
    max_slip : float, optional
        A slip longer than this is continuous flow. Default
        :func:`drumflow.limits.default_max_slip`, ``max(2e4, 20 / rho)`` (``2e4`` at the
        paper's ``rho``): stopping avalanches last at most ``~1e3`` even at the last
        floating-point ``omega`` below ``omega_c`` (``tau_D`` grows only like ``ln(1/delta)``).

    Returns
    -------
    StickAvalanche or None
        ``None`` when the regime is continuous.

    Raises
    ------
    ParameterError
        On bad input, or if the slip from ``theta_m`` never reaches the avalanche
        threshold (a micro-slip): then there is no avalanche to time.

    Examples
    --------
    >>> round(avalanche_from_stick(DrumModel(), 4.7e-4).tau_C, 1)
    681.1
    >>> avalanche_from_stick(DrumModel(), 5e-4) is None
    True
    """
    model = _check_model(model)
    omega = check_finite("omega", omega, positive=True)
    rtol = _check_rtol(rtol)
    max_slip = default_max_slip(model) if max_slip is None else check_finite("max_slip", max_slip, positive=True)
    # the slip begins at t = 0; a limit past max_slip lets the kernel call it continuous,
    # and the loading term bounds the run should the first episode be a micro-slip
    t_max = 2.0 * max_slip + 4.0 * model.theta_m / omega
    run = simulate(
        model,
        omega=omega,
        theta0=model.theta_m,
        avalanches=1,
        rtol=rtol,
        atol=rtol * 1e-2,
        max_slip=max_slip,
        t_max=t_max,
    )
    if run.regime == "continuous":
        return None
    if len(run.avalanches) == 0:
        raise ParameterError(
            f"omega = {omega:g}: the slip from theta_m never reaches the avalanche threshold, there is no avalanche"
        )
    r = run.avalanches.iloc[0]
    return StickAvalanche(
        omega=omega,
        tau_B=float(r["tau_B"]),
        tau_C=float(r["tau_C"]),
        tau_D=float(r["tau_D"]),
        theta_A=float(r["theta_A"]),
        v_peak=float(r["v_peak"]),
    )
