"""The cross-machine comparison of results tables (``quartercar_mj/studies/compare.py``).

``tests/data/cross-machine/`` holds ``reproduce --quick``'s table of commit b62f159 from two
machines (an Intel Xeon with AVX-512 and an AMD EPYC with AVX2 and FMA, no AVX-512; both
Python 3.11.7, mujoco 4.1.0, numpy 2.4.6, scipy 1.17.1, numba 0.68.1): a real
cross-machine sample, frozen (the live stored copy may be regenerated), in which every cell
that differs is a number, by at most 4.9e-8 relative.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from quartercar_mj.studies.compare import RTOL, compare_files, compare_tables, read_table

DATA = Path(__file__).parent / "data"
STORED = DATA / "cross-machine" / "b62f159-avx512.csv"
OTHER_MACHINE = DATA / "cross-machine" / "b62f159-avx2.csv"


def test_the_other_machines_table_is_accepted():
    comparison = compare_files(STORED, OTHER_MACHINE)
    assert comparison.equal, comparison.summary()
    # It is a different sample, not a copy: tens of thousands of cells differ, every one
    # a number, the largest well inside the tolerance.
    assert comparison.differing_cells > 10_000
    assert 1e-9 < max(comparison.worst_relative.values()) < RTOL / 10


def _first_finite_row(table: list[list[str]], column: str) -> int:
    j = table[0].index(column)
    return next(i for i, r in enumerate(table[1:], 1) if math.isfinite(float(r[j] or "nan")) and float(r[j]) != 0)


def _moved(table: list[list[str]], column: str, factor: float) -> list[list[str]]:
    j = table[0].index(column)
    row = _first_finite_row(table, column)
    out = [list(r) for r in table]
    out[row][j] = repr(float(out[row][j]) * factor)
    return out


@pytest.mark.parametrize("column", ["J", "norm_effectiveness", "peak_zdd_s_mps2"])
def test_one_number_moved_by_100_times_the_tolerance_is_rejected(column):
    table = read_table(OTHER_MACHINE)
    row = _first_finite_row(table, column)
    comparison = compare_tables(read_table(STORED), _moved(table, column, 1 + 100 * RTOL))
    assert not comparison.equal
    ((d,),) = [comparison.differences]
    assert (d.row, d.column) == (row, column)
    assert d.relative == pytest.approx(100 * RTOL, rel=0.01)
    assert f"row {row}, column {column!r}" in comparison.summary()


def test_a_number_moved_within_the_tolerance_is_accepted():
    table = read_table(STORED)
    assert compare_tables(table, _moved(table, "J", 1 + RTOL / 2)).equal


def test_text_cells_compare_exactly():
    table = read_table(STORED)
    j = table[0].index("status")
    changed = [list(r) for r in table]
    changed[3][j] = "failed"
    comparison = compare_tables(table, changed)
    assert [(d.row, d.column, math.isinf(d.relative)) for d in comparison.differences] == [(3, "status", True)]


def test_rounding_noise_around_zero_is_judged_at_the_columns_scale():
    ref = [["x"], ["0.0"], ["100.0"]]
    # Within RTOL of 1e-9 of the column's peak (1e-13 here); a relative test would reject any.
    assert compare_tables(ref, [["x"], ["1e-14"], ["100.0"]]).equal
    assert not compare_tables(ref, [["x"], ["1e-12"], ["100.0"]]).equal


def test_nan_and_infinities_compare_as_values():
    ref = [["x", "y"], ["nan", "inf"]]
    assert compare_tables(ref, [["x", "y"], ["nan", "inf"]]).equal
    assert not compare_tables(ref, [["x", "y"], ["0.0", "inf"]]).equal
    assert not compare_tables(ref, [["x", "y"], ["nan", "-inf"]]).equal


def test_structure_must_match():
    table = read_table(STORED)
    assert "reference rows" in compare_tables(table, table[:-1]).summary()
    renamed = [["J2" if c == "J" else c for c in table[0]], *table[1:]]
    assert "headers differ" in compare_tables(table, renamed).summary()
