"""The statistics of one noisy run: the noise-free reference, :class:`StatsResult` and :func:`analyse_statistics`.

Everything ``drumflow stats`` reports: the phase statistics (:mod:`.phases`), the tail fit of
``tau_D`` (:mod:`.tails`) and its scan over thresholds (:mod:`.scan`), beside the phase
durations of the noise-free cycle at the same drive (:func:`deterministic_phases`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ... import paper
from ...avalanches import PHASES
from ...io import to_jsonable as _jsonable
from ...model import DrumModel, ParameterError, check_finite
from .phases import _check_table, _table_omega, phase_statistics
from .scan import scan_verdict, tail_scan
from .tails import _TAIL_KEYS, TailFit, tail_fit

#: Fig. 3 of the paper (:data:`drumflow.paper.FIG3_OMEGA`, :data:`drumflow.paper.STATS_NOISE`).
DEFAULT_OMEGA = paper.FIG3_OMEGA
DEFAULT_NOISE = paper.STATS_NOISE
#: Avalanches per run for the full and the quick reproduction.
FULL_AVALANCHES = 10_000
QUICK_AVALANCHES = 500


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
    from ...simulation import simulate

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
    from ...simulation import simulate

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
