"""Numbers printed with only the digits their uncertainty supports.

:func:`format_value` rounds a value to the decade of the leading digit of its absolute
uncertainty (two digits of the uncertainty when that digit is 1), :func:`format_pm`
adds the uncertainty. ``report.md`` and the command-line output use them, e.g.

>>> format_value(4.741226596490586e-4, 2.2e-16)
'4.741226596491e-04'
>>> format_pm(4.741226596490586e-4, 2.2e-16)
'4.741226596491e-04 ± 2e-16'
>>> format_pm(0.0398, 0.0020, style="f")
'0.040 ± 0.002'
>>> format_value(0.34923, 0.0015, style="f")
'0.3492'
>>> format_value(float("nan"), 1.0)
'n/a'

Where no uncertainty is at hand, :func:`format_or_na` prints a value to a fixed format,
:func:`format_omega` an angular velocity, :func:`format_plain_pm` a value and its standard
error, and :func:`format_setting` one of the paper's settings in the paper's short style:

>>> format_or_na(None), format_omega(4.741226596490586e-4), format_plain_pm(0.3412, 0.0051)
('n/a', '4.74123e-04', '0.3412 ± 0.0051')
>>> format_setting(4.76e-4), format_setting(1e-8)
('4.76e-4', '1e-8')
"""

from __future__ import annotations

import math

__all__ = [
    "last_digit",
    "format_value",
    "format_pm",
    "format_uncertainty",
    "format_or_na",
    "format_omega",
    "format_plain_pm",
    "format_setting",
]


def _finite(x) -> bool:
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def last_digit(uncertainty: float) -> int:
    """Decimal exponent of the last digit a value with this absolute uncertainty supports.

    The decade of the uncertainty's leading digit, one further when that digit is 1
    (``0.15`` keeps two digits: ``-2``; ``0.3`` one: ``-1``).
    """
    u = abs(float(uncertainty))
    if not (math.isfinite(u) and u > 0):
        raise ValueError(f"uncertainty = {uncertainty!r} must be finite and > 0")
    k = math.floor(math.log10(u))
    if u / 10.0**k < 2.0:  # leading digit 1: keep a second digit
        k -= 1
    return k


def format_value(x, uncertainty, *, style: str = "e") -> str:
    """``x`` with only the digits its absolute ``uncertainty`` supports.

    Parameters
    ----------
    x : float
        The value (``None`` or non-finite: ``"n/a"``).
    uncertainty : float
        Its absolute uncertainty (``None``, zero or non-finite: 6 significant digits).
    style : {"e", "f"}
        Scientific (``4.741e-04``) or fixed-point (``0.3492``) notation.
    """
    if not _finite(x):
        return "n/a"
    x = float(x)
    if not _finite(uncertainty) or uncertainty == 0:
        return f"{x:.6g}" if style == "f" else f"{x:.5e}"
    k = last_digit(uncertainty)
    if style == "f":
        return f"{round(x, -k):.{max(0, -k)}f}"
    e = math.floor(math.log10(abs(x))) if x != 0 else k
    mant = round(x / 10.0**e, e - k)
    if abs(mant) >= 10.0:  # 9.99 rounded up to 10.0
        e += 1
        mant = round(x / 10.0**e, e - k)
    return f"{mant:.{max(0, e - k)}f}e{e:+03d}"


def format_uncertainty(uncertainty) -> str:
    """The uncertainty itself, to one digit (two when its leading digit is 1)."""
    if not _finite(uncertainty) or uncertainty == 0:
        return "n/a"
    u = abs(float(uncertainty))
    k = last_digit(u)
    e = math.floor(math.log10(u))
    digits = e - k  # 0 or 1
    return f"{u:.{digits}e}"


def format_pm(x, uncertainty, *, style: str = "e") -> str:
    """``"x ± u"`` with the digits of :func:`format_value`."""
    if not _finite(uncertainty) or uncertainty == 0:
        return format_value(x, uncertainty, style=style)
    if style == "f":
        k = last_digit(uncertainty)
        return f"{format_value(x, uncertainty, style='f')} ± {round(abs(uncertainty), -k):.{max(0, -k)}f}"
    return f"{format_value(x, uncertainty, style=style)} ± {format_uncertainty(uncertainty)}"


def format_or_na(x, spec: str = ".4g") -> str:
    """``format(x, spec)``, or ``"n/a"`` for a value that is missing (``None``) or not finite."""
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def format_omega(x) -> str:
    """An angular velocity, in the ``4.7412e-04`` style of the paper's values."""
    return format_or_na(x, ".5e")


def format_plain_pm(x, e, spec: str = ".4g") -> str:
    """``"x ± e"``, ``x`` to ``spec`` and its standard error ``e`` to 2 significant digits (``x`` alone if ``e`` is ``None``)."""
    return f"{format_or_na(x, spec)} ± {format_or_na(e, '.2g')}" if e is not None else format_or_na(x, spec)


def format_setting(x: float) -> str:
    """A setting of the paper in its own short style: ``4.76e-4``, ``3e-4``, ``1e-8``."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    x = float(f"{x:.6g}")
    k = math.floor(math.log10(abs(x)))
    return f"{x / 10.0**k:.6g}e{k}"
