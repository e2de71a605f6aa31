"""``drumflow reproduce``, kept at its old address: the code lives in :mod:`drumflow.report`."""

from .report import ReproduceResult, make_report, reproduce

__all__ = ["reproduce", "ReproduceResult", "make_report"]
