"""Avalanche statistics with noise: the paper's Fig. 3 and Fig. 4(b), and the tail of ``tau_D``.

Phase statistics of a noisy run (:func:`phase_statistics`), with the check of the loading
time: ``theta`` loads as a Brownian motion with drift ``omega`` from the stop angle, so

    <tau_A> = (theta_m - <theta_A>) / omega,   not the paper's (theta_m - theta_r) / omega.

The tail of ``tau_D`` is fitted by maximum likelihood with ``powerlaw`` (Clauset, Shalizi &
Newman 2009) and tested against lognormal and exponential tails (:func:`tail_fit`,
:func:`tail_scan`). See ``docs/theory/tails.md``.

Modules
-------
============= ===========================================================================
``phases``    the four phase durations (:class:`PhaseStats`) and the ``<tau_A>`` check
              (:func:`phase_statistics`)
``lognormal`` the truncated lognormal of the nested test (:func:`fit_truncated_lognormal`)
``verdicts``  the tests in words: :data:`LR_SIGNIFICANCE`, :func:`p_value_text`, the verdicts
``tails``     the power-law fit of a tail and its tests (:class:`TailFit`, :func:`tail_fit`)
``scan``      fits at fixed thresholds (:func:`tail_scan`) and their verdict (:func:`scan_verdict`)
``result``    the noise-free reference (:func:`deterministic_phases`) and everything for
              ``drumflow stats`` (:class:`StatsResult`, :func:`analyse_statistics`)
============= ===========================================================================
"""

# ``X as X``: not in __all__, importable from this path (the constants; the report and the CLI use
# LR_SIGNIFICANCE and p_value_text)
from .lognormal import MU_SPAN as MU_SPAN
from .lognormal import SIGMA_MAX as SIGMA_MAX
from .lognormal import fit_truncated_lognormal
from .phases import PhaseStats, phase_statistics
from .result import (
    DEFAULT_NOISE,
    DEFAULT_OMEGA,
    FULL_AVALANCHES,
    QUICK_AVALANCHES,
    StatsResult,
    analyse_statistics,
    deterministic_phases,
)
from .scan import SCAN_QUANTILES as SCAN_QUANTILES
from .scan import scan_verdict, tail_scan
from .tails import ALPHA_MAX as ALPHA_MAX
from .tails import TailFit, tail_fit
from .verdicts import LR_SIGNIFICANCE as LR_SIGNIFICANCE
from .verdicts import p_value_text as p_value_text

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
