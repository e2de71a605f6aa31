"""Quenched disorder of the static threshold: the friction parameters of one interface.

Under disorder every interface ``j`` has its own ``theta_m_j`` (and so ``alpha_j`` and the fold
constant ``k_j``); a uniform surface runs the model's own parameters.
"""

from __future__ import annotations

from ...friction import Params
from .layout import _jit


# ``dis`` (``m x 4``: alpha_j, theta_m_j, sin(theta_m_j), k_j per interface) or an empty array
# for a uniform surface, which then runs the very operations of the model's own ``p``.
@_jit
def iface_params(p, dis, j):
    """The friction parameters of interface ``j``: ``p`` with ``alpha_j = tan(theta_m_j)`` under disorder."""
    if dis.shape[0] == 0:
        return p
    return Params(dis[j, 0], p.alpha1, p.beta, p.rho, dis[j, 1], dis[j, 3], p.law)


@_jit
def iface_sm(sm, dis, j):
    """``sin(theta_m)`` of interface ``j``."""
    return sm if dis.shape[0] == 0 else dis[j, 2]


@_jit
def iface_k(k, dis, j):
    """The fold constant ``k_j`` (``v_r^2 = k_j cos theta``) of interface ``j``."""
    return k if dis.shape[0] == 0 else dis[j, 3]
