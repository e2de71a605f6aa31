"""The Hopf normal form of a planar (or n-dimensional) vector field at a Hopf point.

:func:`hopf_basis` gives the critical eigenvalue and the eigenvectors ``q``, ``p`` of the
Hopf coordinate ``z = <p, x - x*>``; :func:`first_lyapunov_coefficient` evaluates
Kuznetsov's invariant formula

    l1 = Re[<p, C(q,q,qb)> - 2 <p, B(q, A^-1 B(q,qb))> + <p, B(qb, (2 i w0 - A)^-1 B(q,q))>] / (2 w0),

normalised so that ``dz/dt = i w0 z + c1 z |z|^2`` has ``l1 = Re(c1) / w0`` (``l1 > 0``:
subcritical). See ``docs/theory/hopf.md``.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import ParameterError

__all__ = ["hopf_basis", "first_lyapunov_coefficient"]


def hopf_basis(A: np.ndarray) -> tuple[complex, np.ndarray, np.ndarray]:
    """Critical eigenvalue ``lam`` and the eigenvectors ``q``, ``p`` of the Hopf coordinate.

    ``lam`` is the eigenvalue with ``Im lam > 0`` nearest the imaginary axis;
    ``A q = lam q`` with ``<q, q> = 1/2`` and ``A^T p = conj(lam) p`` with ``<p, q> = 1``
    (``<a, b> = conj(a) . b``), so that ``x - x* = z q + conj(z q)`` with ``z = <p, x - x*>``
    and ``|z|`` is the Euclidean radius of a circular orbit of the textbook normal form.
    See ``docs/theory/hopf.md``.

    Parameters
    ----------
    A : (n, n) array_like of float
        The Jacobian.

    Returns
    -------
    lam : complex
        The critical eigenvalue.
    q : numpy.ndarray
        Its eigenvector, ``<q, q> = 1/2``.
    p : numpy.ndarray
        The adjoint eigenvector, ``<p, q> = 1``.

    Raises
    ------
    ParameterError
        If ``A`` has no complex pair of eigenvalues.

    Examples
    --------
    >>> lam, q, p = hopf_basis([[0.0, -1.0], [1.0, 0.0]])
    >>> lam, round(float(abs(np.vdot(p, q))), 6)
    (1j, 1.0)
    """
    A = np.asarray(A, dtype=float)
    lam, vecs = np.linalg.eig(A)
    pos = np.flatnonzero(lam.imag > 0)
    if pos.size == 0:
        raise ParameterError("the Jacobian has no complex pair of eigenvalues: not a Hopf point or focus")
    i = pos[np.argmin(np.abs(lam[pos].real))]
    q = vecs[:, i] / math.sqrt(2.0) / np.linalg.norm(vecs[:, i])
    lamT, vecsT = np.linalg.eig(A.T)
    p = vecsT[:, np.argmin(np.abs(lamT - np.conj(lam[i])))]
    p = p / np.conj(np.vdot(p, q))
    return complex(lam[i]), q, p


def first_lyapunov_coefficient(A: np.ndarray, H: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    """First Lyapunov coefficient ``l1`` of a Hopf point, and the frequency ``omega0``.

    ``B(x, y)_i = H_ijk x_j y_k``, ``C(x, y, z)_i = T_ijkl x_j y_k z_l`` and ``q``, ``p``
    from :func:`hopf_basis`. With ``<q, q> = 1/2`` the normal form
    ``x' = mu x - w y + a x r^2``, ``y' = w x + mu y + a y r^2`` has ``l1 = a / w``; the
    return map of ``|z|`` is ``r -> r + 2 pi l1 r^3 + O(r^4)``.

    Parameters
    ----------
    A : (n, n) array
        Jacobian at the Hopf point (a pair of eigenvalues on the imaginary axis).
    H, T : arrays
        Second and third derivative tensors (:func:`drumflow.numerics.jets.derivative_tensors`).

    Returns
    -------
    l1 : float
        The first Lyapunov coefficient: ``< 0`` supercritical, ``> 0`` subcritical.
    omega0 : float
        ``Im`` of the critical eigenvalue.

    Raises
    ------
    ParameterError
        If ``A`` has no complex pair of eigenvalues.

    Examples
    --------
    The normal form ``x' = -y - x r^2``, ``y' = x - y r^2`` has ``a = -1``, ``w = 1``:

    >>> from drumflow.numerics import derivative_tensors
    >>> f = lambda x: [-x[1] - x[0] * (x[0] * x[0] + x[1] * x[1]), x[0] - x[1] * (x[0] * x[0] + x[1] * x[1])]
    >>> A, H, T = derivative_tensors(f, [0.0, 0.0])
    >>> [round(x, 6) for x in first_lyapunov_coefficient(A, H, T)]
    [-1.0, 1.0]
    """
    A = np.asarray(A, dtype=float)
    lam, q, p = hopf_basis(A)
    w0 = lam.imag
    n = A.shape[0]

    def B(x, y):
        return np.einsum("ijk,j,k->i", H, x, y)

    def C(x, y, z):
        return np.einsum("ijkl,j,k,l->i", T, x, y, z)

    qb = np.conj(q)
    term1 = np.vdot(p, C(q, q, qb))
    term2 = np.vdot(p, B(q, np.linalg.solve(A, B(q, qb))))
    term3 = np.vdot(p, B(qb, np.linalg.solve(2j * w0 * np.eye(n) - A, B(q, q))))
    return float((term1 - 2.0 * term2 + term3).real / (2.0 * w0)), float(w0)
