"""The table-cell number formatter."""

import math

from quartercar_mj.fmt import number


def test_significant_digits_and_missing_values():
    assert number(3.14159265) == "3.142"
    assert number(3.14159265, digits=3) == "3.14"
    assert number(math.nan) == "–"
    assert number(math.inf, missing="n/a") == "n/a"


def test_scientific_from_a_magnitude():
    assert number(123456.0, sci_from=1e5) == "1.235e+05"
    assert number(99999.0, sci_from=1e5) == "1e+05"  # 4 significant digits of 99999 round up
    assert number(-2.5e6, digits=3, sci_from=1e5) == "-2.50e+06"
