"""Argument checks shared by the analyses (the model, a list of drives)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model import DrumModel, ParameterError

__all__ = ["check_model", "check_omegas"]


def check_model(model: DrumModel | None) -> DrumModel:
    """``model``, or the paper's parameters for None; :class:`ParameterError` for anything else."""
    if model is None:
        return DrumModel()
    if not isinstance(model, DrumModel):
        raise ParameterError(f"model = {model!r} must be a DrumModel")
    return model


def check_omegas(omegas: Any, name: str = "omegas") -> np.ndarray:
    """A non-empty 1-D array of finite drives ``> 0``."""
    try:
        w = np.atleast_1d(np.asarray(omegas, dtype=float))
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {omegas!r} must be numbers") from None
    if w.ndim != 1 or w.size == 0:
        raise ParameterError(f"{name} must be a non-empty 1-D sequence of drives")
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        bad = w[~(np.isfinite(w) & (w > 0))][0]
        raise ParameterError(f"{name} contains {bad!r}: every omega must be finite and > 0")
    return w
