"""The digits a value's uncertainty supports (drumflow.report.numbers)."""

import math

import pytest

from drumflow.report.numbers import format_pm, format_uncertainty, format_value, last_digit


@pytest.mark.parametrize(
    "u, k", [(0.3, -1), (0.15, -2), (2.2e-16, -16), (1.1e-7, -8), (300.0, 2), (9.6e-3, -3), (1.0, -1)]
)
def test_last_digit(u, k):
    assert last_digit(u) == k


@pytest.mark.parametrize(
    "x, u, style, out",
    [
        (4.741226596490586e-4, 2.2e-16, "e", "4.741226596491e-04"),
        (4.7412232e-4, 7e-9, "e", "4.74122e-04"),
        (0.34923, 0.0015, "f", "0.3492"),
        (9.996, 0.01, "e", "9.996e+00"),
        (9.999, 0.3, "e", "1.00e+01"),
        (-3.0e-6, 4e-7, "e", "-3.0e-06"),
    ],
)
def test_format_value(x, u, style, out):
    assert format_value(x, u, style=style) == out
    # the printed value is the value to within half a unit of its last digit
    assert abs(float(out) - x) <= 0.5 * 10.0 ** last_digit(u) * 1.0001


def test_missing_values_and_pm():
    assert format_value(None, 1.0) == format_value(math.nan, 1.0) == "n/a"
    assert format_pm(4.741226596490586e-4, 2.2e-16) == "4.741226596491e-04 ± 2e-16"
    assert format_uncertainty(1.1e-7) == "1.1e-07"
    with pytest.raises(ValueError):
        last_digit(0.0)
