"""Truncated Taylor series (univariate Taylor-mode automatic differentiation) and derivative tensors.

A :class:`Jet` holds ``c_0 .. c_K`` of ``sum_k c_k t^k``; evaluating a function on
``x0 + t u`` with jets gives ``d^k/dt^k f(x0 + t u) = k! c_k`` to rounding error.
:func:`derivative_tensors` assembles the Jacobian and the second and third derivative
tensors of a vector field from such directional derivatives (polarisation identity).
See ``docs/theory/hopf.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from itertools import product
from typing import Any

import numpy as np

__all__ = ["Jet", "sincos", "derivative_tensors"]


class Jet:
    """A truncated Taylor series ``sum_k c_k t^k`` (``k <= K``) in one variable ``t``.

    Supports ``+ - * /`` with numbers and jets, :meth:`sin`, :meth:`cos` and :meth:`exp`
    (so :func:`numpy.sin`, :func:`numpy.cos` and :func:`numpy.exp` work on a jet).

    Parameters
    ----------
    coef : array_like
        The coefficients ``c_0 .. c_K`` (real or complex).

    Examples
    --------
    >>> t = Jet.variable(0.0, 1.0, 3)
    >>> ((1 + t) * (1 + t)).c.tolist(), np.sin(t).c.round(4).tolist()
    ([1.0, 2.0, 1.0, 0.0], [0.0, 1.0, 0.0, -0.1667])
    """

    __slots__ = ("c",)
    __array_priority__ = 1000  # numpy scalars defer to the jet's reflected operators

    def __init__(self, coef: Any) -> None:
        self.c = np.array(coef, dtype=np.result_type(np.asarray(coef).dtype, np.float64))

    @classmethod
    def variable(cls, x0: complex, u: complex, order: int) -> Jet:
        """The jet of ``x0 + t u`` truncated at ``t^order``.

        Parameters
        ----------
        x0 : complex
            Value at ``t = 0``.
        u : complex
            Direction (the coefficient of ``t``).
        order : int
            Highest power kept, ``K``.

        Returns
        -------
        Jet
            The series ``x0 + u t``.

        Examples
        --------
        >>> Jet.variable(2.0, 1.0, 2).c.tolist()
        [2.0, 1.0, 0.0]
        """
        c = np.zeros(order + 1, dtype=np.result_type(type(x0), type(u), np.float64))
        c[0] = x0
        if order >= 1:
            c[1] = u
        return cls(c)

    def _coerce(self, other: Any) -> Jet:
        if isinstance(other, Jet):
            return other
        c = np.zeros_like(self.c, dtype=np.result_type(self.c.dtype, np.asarray(other).dtype))
        c[0] = other
        return Jet(c)

    def __add__(self, other: Any) -> Jet:
        o = self._coerce(other)
        return Jet(self.c + o.c)

    __radd__ = __add__

    def __neg__(self) -> Jet:
        return Jet(-self.c)

    def __sub__(self, other: Any) -> Jet:
        o = self._coerce(other)
        return Jet(self.c - o.c)

    def __rsub__(self, other: Any) -> Jet:
        return self._coerce(other) - self

    def __mul__(self, other: Any) -> Jet:
        if not isinstance(other, Jet):
            return Jet(self.c * other)
        a, b = self.c, other.c
        n = a.size
        out = np.zeros(n, dtype=np.result_type(a.dtype, b.dtype))
        for k in range(n):  # Cauchy product, truncated
            out[k] = np.dot(a[: k + 1], b[k::-1])
        return Jet(out)

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> Jet:
        if not isinstance(other, Jet):
            return Jet(self.c / other)
        a, b = self.c, other.c
        q = np.zeros(a.size, dtype=np.result_type(a.dtype, b.dtype))
        for k in range(a.size):  # a = b q solved order by order
            q[k] = (a[k] - np.dot(b[1 : k + 1], q[k - 1 :: -1][:k])) / b[0]
        return Jet(q)

    def __rtruediv__(self, other: Any) -> Jet:
        return self._coerce(other) / self

    def sincos(self) -> tuple[Jet, Jet]:
        """``(sin, cos)`` of the series, from ``s' = c u'``, ``c' = -s u'``.

        Returns
        -------
        tuple of Jet
            ``(sin, cos)``.

        Examples
        --------
        >>> [(j.c + 0.0).tolist() for j in Jet.variable(0.0, 1.0, 2).sincos()]
        [[0.0, 1.0, 0.0], [1.0, 0.0, -0.5]]
        """
        u = self.c
        n = u.size
        s = np.zeros(n, dtype=u.dtype)
        c = np.zeros(n, dtype=u.dtype)
        s[0], c[0] = np.sin(u[0]), np.cos(u[0])
        for k in range(1, n):
            j = np.arange(1, k + 1)
            s[k] = np.sum(j * u[j] * c[k - j]) / k
            c[k] = -np.sum(j * u[j] * s[k - j]) / k
        return Jet(s), Jet(c)

    def sin(self) -> Jet:
        """``sin`` of the series.

        Returns
        -------
        Jet
            The series of ``sin``.

        Examples
        --------
        >>> Jet.variable(0.0, 1.0, 1).sin().c.tolist()
        [0.0, 1.0]
        """
        return self.sincos()[0]

    def cos(self) -> Jet:
        """``cos`` of the series.

        Returns
        -------
        Jet
            The series of ``cos``.

        Examples
        --------
        >>> (Jet.variable(0.0, 1.0, 2).cos().c + 0.0).tolist()
        [1.0, 0.0, -0.5]
        """
        return self.sincos()[1]

    def exp(self) -> Jet:
        """``exp`` of the series, from ``e' = e u'``: ``k e_k = sum_{j=1..k} j u_j e_{k-j}``.

        Returns
        -------
        Jet
            The series of ``exp``.

        Examples
        --------
        >>> Jet.variable(0.0, 1.0, 2).exp().c.tolist()
        [1.0, 1.0, 0.5]
        """
        u = self.c
        n = u.size
        e = np.zeros(n, dtype=u.dtype)
        e[0] = np.exp(u[0])
        for k in range(1, n):
            j = np.arange(1, k + 1)
            e[k] = np.sum(j * u[j] * e[k - j]) / k
        return Jet(e)


def sincos(x: Any) -> tuple[Any, Any]:
    """``(sin x, cos x)`` for a number, an array or a :class:`Jet` (one pass for a jet).

    Parameters
    ----------
    x : float, numpy.ndarray or Jet
        The argument.

    Returns
    -------
    tuple
        ``(sin x, cos x)``, of the type of ``x``.

    Examples
    --------
    >>> [float(v) for v in sincos(0.0)]
    [0.0, 1.0]
    """
    if isinstance(x, Jet):
        return x.sincos()
    return np.sin(x), np.cos(x)


def derivative_tensors(
    fun: Callable[[Sequence], Sequence], x0: Sequence[float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First, second and third derivative tensors of ``fun`` at ``x0`` (exact to rounding).

    ``J[i, j] = d f_i / d x_j``, ``H[i, j, k] = d^2 f_i / d x_j d x_k``,
    ``T[i, j, k, l] = d^3 f_i / d x_j d x_k d x_l``, each from directional derivatives
    ``D^m(u) = d^m/dt^m f(x0 + t u)`` (one :class:`Jet` evaluation each) by the
    polarisation identity ``M(e_j1, .., e_jm) = (1/m!) sum_S (-1)^(m - |S|) D^m(sum_{s in S} e_js)``.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> sequence of n values`` for a sequence ``x`` of ``n`` jets.
    x0 : sequence of float
        The point.

    Returns
    -------
    J : numpy.ndarray
        ``(n, n)`` Jacobian.
    H : numpy.ndarray
        ``(n, n, n)`` second derivatives.
    T : numpy.ndarray
        ``(n, n, n, n)`` third derivatives.

    Examples
    --------
    >>> J, H, T = derivative_tensors(lambda x: [x[0] * x[0] * x[1], x[1]], [1.0, 2.0])
    >>> J.tolist(), float(H[0, 0, 1]), float(T[0, 0, 0, 1])
    ([[4.0, 1.0], [0.0, 1.0]], 2.0, 2.0)
    """
    x0 = np.asarray(x0, dtype=float)
    n = x0.size
    cache: dict[tuple[int, ...], np.ndarray] = {}

    def taylor(count: tuple[int, ...]) -> np.ndarray:
        # coefficients c_0..c_3 of f(x0 + t u) with u = sum of unit vectors (counts per axis)
        if count not in cache:
            xs = [Jet.variable(x0[i], float(count[i]), 3) for i in range(n)]
            ys = fun(xs)
            cache[count] = np.array([y.c if isinstance(y, Jet) else [y, 0, 0, 0] for y in ys])
        return cache[count]

    def mixed(idx: tuple[int, ...]) -> np.ndarray:
        m = len(idx)
        acc = np.zeros(n)
        for mask in product((0, 1), repeat=m):
            if not any(mask):
                continue  # D^m(0) = 0
            count = [0] * n
            for keep, j in zip(mask, idx, strict=True):
                count[j] += keep
            acc = acc + (-1.0) ** (m - sum(mask)) * math.factorial(m) * taylor(tuple(count))[:, m].real
        return acc / math.factorial(m)

    J = np.zeros((n, n))
    H = np.zeros((n, n, n))
    T = np.zeros((n, n, n, n))
    for j in range(n):
        J[:, j] = mixed((j,))
        for k in range(j, n):
            h = mixed((j, k))
            H[:, j, k] = H[:, k, j] = h
            for m in range(k, n):
                t = mixed((j, k, m))
                for a, b, c in {(j, k, m), (j, m, k), (k, j, m), (k, m, j), (m, j, k), (m, k, j)}:
                    T[:, a, b, c] = t
    return J, H, T
