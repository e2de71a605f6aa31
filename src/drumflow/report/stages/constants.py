"""Stage ``constants``: the model's constants (theta_m, theta_r, the fold, the paper's bounds on omega).

``results.json`` → constants is :meth:`drumflow.DrumModel.constants`; the table gives
theta_m and theta_r beside the paper's (the paper's bounds on omega are compared with
omega_c by the slowing-down stage, :mod:`.slowdown`).
"""

from __future__ import annotations

from . import Context, Row, Section

TITLE = "constants"
KEYS = ("constants",)


def run(ctx: Context) -> None:
    """``results["constants"]``: the model's constants (no computation beyond closed forms)."""
    ctx.results["constants"] = ctx.model.constants()


def figures(ctx: Context) -> dict:
    """None: the constants are drawn in the other stages' figures."""
    return {}


def rows(results: dict) -> list[Row]:
    """theta_m and theta_r beside the paper's."""
    return [
        Row(
            "θ_m",
            lambda t: f"| θ_m | ≈ {t(('paper', 'theta_m'), 'g')} | {t(('constants', 'theta_m'), '.6f')} | arctan α |",
        ),
        Row(
            "θ_r",
            lambda t: (
                f"| θ_r | ≈ {t(('paper', 'theta_r'), 'g')} | {t(('constants', 'theta_r'), '.6f')} | "
                "arctan(α(2√c − 1)/c) |"
            ),
        ),
    ]


def section(results: dict) -> Section | None:
    """None: the constants appear in the table and in the other stages' paragraphs."""
    return None
