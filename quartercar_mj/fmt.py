"""The one number formatter of the reports' tables (REPRODUCTION.md, VALIDATION.md, SUMMARY.md).

CSV files never go through it: they keep every digit (``repr``).
"""

from __future__ import annotations

import math


def number(value: float, *, digits: int = 4, missing: str = "–", sci_from: float = math.inf) -> str:
    """``value`` to ``digits`` significant digits for a table cell.

    Parameters
    ----------
    value : float
    digits : int
        Significant digits (``g`` format).
    missing : str
        Text for NaN or an infinite value.
    sci_from : float
        From this magnitude on, scientific notation with ``digits - 1`` decimals.
    """
    value = float(value)
    if not math.isfinite(value):
        return missing
    if abs(value) >= sci_from:
        return f"{value:.{digits - 1}e}"
    return f"{value:.{digits}g}"
