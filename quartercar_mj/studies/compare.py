"""Two results tables compared within a stated tolerance: text exactly, numbers relatively.

The same runs on the same machine and lock give byte-identical tables (floats are written
with ``repr``). Across machines they do not: OpenBLAS picks its kernels by CPU (SkylakeX on
an AVX-512 machine, Haswell or Zen on an AVX2 one) and numpy dispatches its vector math by
CPU too, and the least-squares fits of the GPC identification carry those last-bit
differences into the laws. Measured on commit b62f159 (docs/performance.md, "Across
machines"): an AVX2 machine's ``reproduce --quick`` table differs from an AVX-512 machine's
in 30 380 cells, by at most 4.9e-8 of the value, every text cell and verdict equal. Forcing
``OPENBLAS_CORETYPE=Haswell`` and disabling numpy's AVX-512 dispatch on the AVX-512 machine
gives the AVX2 machine's bytes exactly.

:data:`RTOL` is 20 times that measured difference. A cell is equal when both read as
numbers with ``|a - b| <= RTOL * max(|a|, |b|, RTOL_FLOOR * peak)``, ``peak`` the largest
finite magnitude of the column in the reference (so a value that is rounding noise around
zero is judged against its column's scale), NaN equal to NaN and an infinity to the same
infinity; any other cell must be the same text.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError

RTOL = 1e-6
# A value below 1e-9 of its column's peak is compared at that scale, not its own: a
# quantity that is zero on one machine and 1e-17 on another is the same quantity.
RTOL_FLOOR = 1e-9


@dataclass(frozen=True)
class Difference:
    """One cell out of tolerance.

    Attributes
    ----------
    row : int
        Data row, 1-based (the header is row 0).
    column : str
        Column name.
    reference, candidate : str
        The two cells as written.
    relative : float
        ``|a - b|`` over the cell's scale; ``inf`` for text that differs.
    """

    row: int
    column: str
    reference: str
    candidate: str
    relative: float

    def __str__(self) -> str:
        what = "text differs" if math.isinf(self.relative) else f"relative difference {self.relative:.3g}"
        return f"row {self.row}, column {self.column!r}: {self.reference!r} vs {self.candidate!r} ({what})"


@dataclass(frozen=True)
class Comparison:
    """The outcome of :func:`compare_tables`.

    Attributes
    ----------
    problems : tuple of str
        Structural differences (header, row count); any makes the tables unequal.
    differences : tuple of Difference
        The cells out of tolerance, in table order.
    differing_cells : int
        Cells whose text differs at all (within tolerance or not).
    worst_relative : dict
        Column -> largest relative difference of a numeric cell (columns that differ only).
    rtol : float
        The tolerance used.
    """

    problems: tuple[str, ...]
    differences: tuple[Difference, ...]
    differing_cells: int
    worst_relative: dict[str, float]
    rtol: float

    @property
    def equal(self) -> bool:
        """The tables agree: same structure, every cell within tolerance."""
        return not self.problems and not self.differences

    def summary(self, limit: int = 5) -> str:
        """A few lines for an assertion message or a log."""
        if self.equal:
            worst = max(self.worst_relative.values(), default=0.0)
            return f"equal within {self.rtol:g} ({self.differing_cells} cells differ, at most {worst:.3g} relative)"
        lines = [*self.problems, *(str(d) for d in self.differences[:limit])]
        if len(self.differences) > limit:
            lines.append(f"... {len(self.differences) - limit} more cells out of tolerance")
        return "\n".join(lines)


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _column_peaks(rows: Sequence[Sequence[str]], width: int) -> list[float]:
    peaks = [0.0] * width
    for row in rows:
        for j, cell in enumerate(row[:width]):
            x = _number(cell)
            if x is not None and math.isfinite(x):
                peaks[j] = max(peaks[j], abs(x))
    return peaks


def _relative(a: float, b: float, peak: float) -> float:
    if math.isnan(a) or math.isnan(b):
        return 0.0 if math.isnan(a) and math.isnan(b) else math.inf
    if math.isinf(a) or math.isinf(b):
        return 0.0 if a == b else math.inf
    scale = max(abs(a), abs(b), RTOL_FLOOR * peak)
    return abs(a - b) / scale if scale > 0 else 0.0


def compare_tables(
    reference: Sequence[Sequence[str]], candidate: Sequence[Sequence[str]], rtol: float = RTOL
) -> Comparison:
    """Compare two CSV tables (lists of rows, header first) cell by cell.

    Parameters
    ----------
    reference, candidate : sequence of sequence of str
        The tables as :mod:`csv` reads them, header row first.
    rtol : float
        Relative tolerance of numeric cells (see the module docstring).

    Returns
    -------
    Comparison
    """
    problems = []
    if not reference or not candidate:
        return Comparison(("a table is empty",), (), 0, {}, rtol)
    header = list(reference[0])
    if list(candidate[0]) != header:
        missing = [c for c in header if c not in candidate[0]]
        extra = [c for c in candidate[0] if c not in header]
        problems.append(f"headers differ (missing {missing}, extra {extra}, or another order)")
    if len(reference) != len(candidate):
        problems.append(f"{len(reference) - 1} reference rows vs {len(candidate) - 1} candidate rows")
    if problems:
        return Comparison(tuple(problems), (), 0, {}, rtol)
    peaks = _column_peaks(reference[1:], len(header))
    differences = []
    worst: dict[str, float] = {}
    differing = 0
    for i, (ra, rb) in enumerate(zip(reference[1:], candidate[1:]), start=1):
        if len(ra) != len(header) or len(rb) != len(header):
            differences.append(Difference(i, "(row length)", str(len(ra)), str(len(rb)), math.inf))
            continue
        for j, (a, b) in enumerate(zip(ra, rb)):
            if a == b:
                continue
            differing += 1
            x, y = _number(a), _number(b)
            rel = math.inf if x is None or y is None else _relative(x, y, peaks[j])
            if math.isfinite(rel):
                worst[header[j]] = max(worst.get(header[j], 0.0), rel)
            if not rel <= rtol:
                differences.append(Difference(i, header[j], a, b, rel))
    return Comparison((), tuple(differences), differing, worst, rtol)


def read_table(path: str | Path) -> list[list[str]]:
    """A CSV file as a list of rows, header first.

    Raises
    ------
    InputError
        The file is missing or not readable as UTF-8 CSV.
    """
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            return list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"cannot read results table {str(path)!r}: {exc}") from None


def compare_files(reference: str | Path, candidate: str | Path, rtol: float = RTOL) -> Comparison:
    """:func:`compare_tables` of two CSV files (``results.csv``, ``claims.csv``)."""
    return compare_tables(read_table(reference), read_table(candidate), rtol)
