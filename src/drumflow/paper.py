"""What the paper reports, in one place.

Benza, Nori & Pla, *Mean field theory of sandpile avalanches: from the intermittent to
the continuous flow regime*. Every module, figure and command that sets a result beside
the paper's imports its numbers from here; none types them again. Where the paper is
loose (no ramp rate, no fit window) the project's reading of it is fixed here too, and
documented in ``docs/paper.md``.
"""

from __future__ import annotations

__all__ = [
    "THETA_M",
    "THETA_R",
    "OMEGA_PLUS",
    "OMEGA_MINUS",
    "P",
    "FLOW_EXPONENT",
    "WINDOW",
    "WINDOW_POINTS",
    "FIG3_OMEGA",
    "FIG4B_OMEGA",
    "STATS_NOISE",
    "RAMP_LOW",
    "RAMP_HIGH",
    "REPORTED",
]

#: Maximum angle of stability, "about 0.8" (text after Eq. 4).
THETA_M = 0.8
#: Angle of repose, "about 0.65" (text after Eq. 4).
THETA_R = 0.65
#: ``omega_+``: intermittent -> continuous on the way up, ``D0 = 0`` (Fig. 1 caption; ramp rate not given).
OMEGA_PLUS = 4.76e-4
#: ``omega_-``: continuous -> intermittent on the way down, ``D0 = 0`` (Fig. 1 caption).
OMEGA_MINUS = 4.66e-4
#: Exponent of the noise-free slowing down ``tau_D ~ (omega_+ - omega)^-p`` (Fig. 4(a) caption).
P = 0.34
#: Exponent of the continuous-flow branch ``v - v_r ~ (theta - theta_r)^x`` (Eq. 7).
FLOW_EXPONENT = 0.5

#: The paper's fit window of Fig. 4(a) as the project reads it (not given in the paper):
#: 20 evenly spaced ``omega`` in this interval, least squares in log-log.
WINDOW = (3e-4, 4.73e-4)
WINDOW_POINTS = 20
#: Fig. 3: the phase distributions at this drive and noise.
FIG3_OMEGA = 3e-4
STATS_NOISE = 1e-8
#: Fig. 4(b): the ``tau_D`` distribution at this drive (the caption's 4.6e-4; the text's 4.6e-3
#: is above ``omega_+``), noise :data:`STATS_NOISE`.
FIG4B_OMEGA = 4.6e-4
#: The default up-down ramp of Fig. 1: ``omega`` from :data:`RAMP_LOW` to :data:`RAMP_HIGH` and back.
RAMP_LOW = 4.5e-4
RAMP_HIGH = 4.9e-4

#: The values set beside drumflow's in ``report.md`` (keys of ``results.json``).
REPORTED: dict[str, float] = {
    "theta_m": THETA_M,
    "theta_r": THETA_R,
    "omega_plus": OMEGA_PLUS,
    "omega_minus": OMEGA_MINUS,
    "p": P,
    "flow_exponent": FLOW_EXPONENT,
}
