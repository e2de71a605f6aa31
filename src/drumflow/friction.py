"""Friction laws: each one written once, with its closed forms.

The friction on the flowing layer is ``F(theta, v) = beta v^2 + D(v, cos theta)``: a
collisional (Bagnold) part ``beta v^2`` and a dry part ``D`` that weakens with ``v``.
A law is its :func:`dry` branch, the branch of :func:`dry_derivatives`, and its closed
forms (:func:`fold_k`, :func:`tan_theta_r`, :func:`v_m_squared`). The compiled kernels
(:mod:`drumflow._equations`) compile these very functions; the analyses run them in
Python. ``docs/model.md`` derives the closed forms.

``paper``
    ``D = alpha cos(theta) / (1 + alpha1 v^2 / cos(theta))`` (Benza, Nori & Pla, Eq. 3).
``exponential``
    ``D = alpha cos(theta) exp(-alpha1 v^2 / cos(theta))``. The same static friction
    ``alpha cos(theta)`` and the same weakening to first order in ``v^2``, but an
    exponential approach to the collisional regime, the form of velocity-weakening
    friction used in stick-slip models of sheared granular layers and lubricated
    contacts (e.g. the exponential velocity weakening of Dieterich's friction
    experiments, J. Geophys. Res. 84, 2161 (1979), and its use in stick-slip models
    reviewed by Baumberger & Caroli, Adv. Phys. 55, 279 (2006)). It weakens faster at
    large ``v``, so it tests how much of the paper's picture depends on the Lorentzian
    form of Eq. 3.

Both need ``c = alpha alpha1 / beta > 1`` for a minimum of ``F(theta, .)`` (stick-slip).

This module imports only numpy, so that the constants of a model cost no compilation.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = [
    "Params",
    "LAWS",
    "PAPER_LAW",
    "EXPONENTIAL_LAW",
    "DEFAULT_LAW",
    "law_code",
    "dry",
    "dry_derivatives",
    "fold_k",
    "tan_theta_r",
    "v_m_squared",
]

PAPER_LAW = 0
EXPONENTIAL_LAW = 1
#: Name -> code of the friction laws (the code is :attr:`Params.law`).
LAWS: dict[str, int] = {"paper": PAPER_LAW, "exponential": EXPONENTIAL_LAW}
#: The law of the paper, the default everywhere.
DEFAULT_LAW = "paper"


class Params(NamedTuple):
    """The model's parameters as the equations receive them (``p.alpha``, never ``P[0]``).

    ``theta_m = arctan(alpha)`` and ``k`` (``v_r(theta)^2 = k cos(theta)``, :func:`fold_k`)
    are derived once, not in every step; ``law`` is a code of :data:`LAWS`.

    Parameters
    ----------
    alpha, alpha1, beta, rho : float
        The model parameters (:class:`drumflow.DrumModel`).
    theta_m : float
        ``arctan(alpha)``.
    k : float
        :func:`fold_k`.
    law : int
        The friction law's code.

    Examples
    --------
    >>> import drumflow as df
    >>> p = df.DrumModel().kernel_params()
    >>> p.law, round(p.k, 4)
    (0, 0.5)
    """

    alpha: float
    alpha1: float
    beta: float
    rho: float
    theta_m: float
    k: float
    law: int


def law_code(name: str) -> int:
    """Return the code of the friction law ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`LAWS`.

    Returns
    -------
    int
        The law's code (:attr:`Params.law`).

    Raises
    ------
    KeyError
        If there is no law of that name.

    Examples
    --------
    >>> law_code("paper"), law_code("exponential")
    (0, 1)
    """
    return LAWS[name]


# ------------------------------------------------------------------ the laws
# Plain arithmetic and np.exp only: numba compiles these functions for the kernels, and
# Python runs them on floats, arrays and Taylor jets.
def dry(v, c, p):
    """Dry part ``D(v, c)`` of the friction, ``c = cos(theta)``.

    Paper's law ``D = alpha c / (1 + alpha1 v^2 / c)``; exponential law
    ``D = alpha c exp(-alpha1 v^2 / c)``.

    Parameters
    ----------
    v : float or array of float
        Avalanche velocity ``v >= 0``.
    c : float or array of float
        ``cos(theta)``, ``> 0``.
    p : Params
        The parameters (:meth:`drumflow.DrumModel.kernel_params`); ``p.law`` picks the law.

    Returns
    -------
    float or numpy.ndarray
        ``D(v, c)``, broadcast over ``v`` and ``c``.

    Examples
    --------
    >>> import drumflow as df
    >>> p = df.DrumModel().kernel_params()
    >>> float(dry(0.0, 1.0, p)), float(dry(1.0, 1.0, p))
    (1.0, 0.3333333333333333)
    """
    if p.law == EXPONENTIAL_LAW:
        return p.alpha * c * np.exp(-p.alpha1 * v * v / c)
    return p.alpha * c / (1.0 + p.alpha1 * v * v / c)


def dry_derivatives(v, c, p):
    """``(dD/dv, dD/dc)`` of :func:`dry`.

    Paper's law, ``q = 1 + alpha1 v^2 / c``: ``dD/dv = -2 alpha alpha1 v / q^2`` and
    ``dD/dc = alpha / q + alpha alpha1 v^2 / (c q^2)``. Exponential law,
    ``x = alpha1 v^2 / c``: ``dD/dv = -2 alpha alpha1 v e^{-x}``, ``dD/dc = alpha (1 + x) e^{-x}``.

    Parameters
    ----------
    v : float or array of float
        Avalanche velocity ``v >= 0``.
    c : float or array of float
        ``cos(theta)``, ``> 0``.
    p : Params
        The parameters (:meth:`drumflow.DrumModel.kernel_params`); ``p.law`` picks the law.

    Returns
    -------
    tuple of (float or numpy.ndarray)
        ``(dD/dv, dD/dc)``.

    Examples
    --------
    >>> import drumflow as df
    >>> p = df.DrumModel().kernel_params()
    >>> [round(float(x), 4) for x in dry_derivatives(1.0, 1.0, p)]
    [-0.4444, 0.5556]
    """
    if p.law == EXPONENTIAL_LAW:
        x = p.alpha1 * v * v / c
        e = p.alpha * np.exp(-x)
        return -2.0 * p.alpha1 * v * e, e * (1.0 + x)
    q = 1.0 + p.alpha1 * v * v / c
    return -2.0 * p.alpha * p.alpha1 * v / (q * q), p.alpha / q + p.alpha * p.alpha1 * v * v / (c * q * q)


# ------------------------------------------------------------------ closed forms
def fold_k(alpha: float, alpha1: float, beta: float, law: int) -> float:
    """``k`` with ``v_r(theta)^2 = k cos(theta)``: the minimiser of ``F(theta, .)``.

    With ``x = alpha1 v^2 / cos(theta)``, ``dF/dv = 0`` away from ``v = 0`` reads
    ``(1 + x)^2 = c`` for the paper's law, so ``k = (sqrt(c) - 1) / alpha1``, and
    ``exp(-x) = 1 / c`` for the exponential law, so ``k = ln(c) / alpha1``.

    Parameters
    ----------
    alpha, alpha1, beta : float
        The friction parameters; ``c = alpha alpha1 / beta > 1``.
    law : int
        A code of :data:`LAWS`.

    Returns
    -------
    float
        ``k``.

    Examples
    --------
    >>> fold_k(1.0, 2.0, 0.5, PAPER_LAW), round(fold_k(1.0, 2.0, 0.5, EXPONENTIAL_LAW), 4)
    (0.5, 0.6931)
    """
    c = alpha * alpha1 / beta
    if law == EXPONENTIAL_LAW:
        return math.log(c) / alpha1
    return (math.sqrt(c) - 1.0) / alpha1


def tan_theta_r(alpha: float, alpha1: float, beta: float, law: int) -> float:
    """``tan(theta_r)``: ``sin(theta_r)`` equals the minimum of ``F(theta_r, .)``.

    ``min_v F(theta, v) = cos(theta) f`` with ``f = alpha (2 sqrt(c) - 1) / c`` (paper's law)
    or ``f = alpha (1 + ln c) / c`` (exponential law), so ``tan(theta_r) = f``.

    Parameters
    ----------
    alpha, alpha1, beta : float
        The friction parameters; ``c = alpha alpha1 / beta > 1``.
    law : int
        A code of :data:`LAWS`.

    Returns
    -------
    float
        ``tan(theta_r)``.

    Examples
    --------
    >>> tan_theta_r(1.0, 2.0, 0.5, PAPER_LAW)
    0.75
    """
    c = alpha * alpha1 / beta
    if law == EXPONENTIAL_LAW:
        return alpha * (1.0 + math.log(c)) / c
    return alpha * (2.0 * math.sqrt(c) - 1.0) / c


def v_m_squared(alpha: float, alpha1: float, beta: float, law: int) -> float:
    """``v_m^2``: the velocity on the rising branch with ``sin(theta_m) = F(theta_m, v_m)``.

    With ``sin(theta_m) = alpha cos(theta_m)`` and ``x = alpha1 v^2 / cos(theta_m)`` the
    condition is ``c x / (1 + x) = x`` for the paper's law, so ``x = c - 1``, and
    ``c (1 - e^{-x}) = x`` for the exponential law, whose root ``x > 0`` is
    ``x = c + W_0(-c e^{-c})`` (Lambert's ``W``). Then ``v_m^2 = x cos(theta_m) / alpha1``.

    Parameters
    ----------
    alpha, alpha1, beta : float
        The friction parameters; ``c = alpha alpha1 / beta > 1``.
    law : int
        A code of :data:`LAWS`.

    Returns
    -------
    float
        ``v_m^2``.

    Examples
    --------
    >>> round(v_m_squared(1.0, 2.0, 0.5, PAPER_LAW), 4)
    1.0607
    """
    c = alpha * alpha1 / beta
    cm = 1.0 / math.sqrt(1.0 + alpha * alpha)  # cos(arctan(alpha))
    if law == EXPONENTIAL_LAW:
        from scipy.special import lambertw  # only here: the paper's law needs no scipy

        x = c + float(lambertw(-c * math.exp(-c), 0).real)
    else:
        x = c - 1.0
    return x * cm / alpha1
