"""Study files with grids: seeds (road realizations), vehicle parameters and controller
fields combined as a Cartesian product, its size checked before anything runs."""

from __future__ import annotations

import csv
import math

import pyarrow.parquet as pq
import pytest

from quartercar_mj.app.cli import main
from quartercar_mj.errors import InputError
from quartercar_mj.studies.toml import MAX_STUDY_RUNS, study_from_toml

GRID = """
name = "g"
vehicles = ["light"]
roads = ["perryman3"]
speeds_mps = [2.0, 5.0]
duration_s = 0.5
controllers = [{ label = "passive", name = "passive" }, { label = "lqr", name = "lqr" }]
[grid]
seed = [0, 1, 2]
vehicle = { k_s_Npm = [15000, 25000.0] }
controller = { r = [0.1, 10.0] }
"""


def _load(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return study_from_toml(path)


def test_the_grid_is_a_cartesian_product(tmp_path):
    study = _load(tmp_path, GRID)
    # 2 vehicle cells x 1 road x 2 speeds x 3 seeds x (passive + lqr at 2 weights)
    assert study.n_runs == 2 * 2 * 3 * 3 == len({k for g in study.groups() for k in g.keys()})
    assert [v.label for v in study.variants] == ["passive", "lqr r=0.1", "lqr r=10"]
    assert [v.controller.r for v in study.variants] == [1.0, 0.1, 10.0]
    assert [v.k_s_Npm for v in study.vehicles] == [15000.0, 25000.0]  # ints become floats
    assert list(study.vehicle_labels().values()) == ["light k_s_Npm=15000", "light k_s_Npm=25000"]
    assert sorted({g.seed for g in study.groups()}) == [0, 1, 2]


@pytest.mark.slow
def test_a_grid_sweep_writes_csv_and_parquet_with_the_same_rows(tmp_path):
    (tmp_path / "s.toml").write_text(GRID.replace("seed = [0, 1, 2]", "seed = [0, 1]").replace(", 5.0", ""))
    out = tmp_path / "out"
    assert main(["sweep", str(tmp_path / "s.toml"), "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    table = pq.read_table(out / "results.parquet").to_pylist()
    assert len(rows) == len(table) == 2 * 2 * 3
    for row, rec in zip(rows, table):
        assert row["key"] == rec["key"] and row["vehicle"] == rec["vehicle"]
        a, b = float(row["rms_zdd_s_mps2"]), rec["rms_zdd_s_mps2"]
        assert a == b or (math.isnan(a) and math.isnan(b))
    assert {r["seed"] for r in rows} == {"0", "1"}
    # Two realizations of the random road differ.
    by_seed = {
        r["seed"]: float(r["rms_zdd_s_mps2"]) for r in rows if r["label"] == "passive" and "15000" in r["vehicle"]
    }
    assert by_seed["0"] != by_seed["1"]
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "g-light_k_s_Npm_15000-perryman3.png",
        "g-light_k_s_Npm_25000-perryman3.png",
    ]


def test_a_grid_too_large_is_refused_before_running(tmp_path, capsys):
    n = int(MAX_STUDY_RUNS**0.5) + 1
    big = GRID.replace("seed = [0, 1, 2]", f"seed = {list(range(n))}").replace(
        "r = [0.1, 10.0]", f"r = {[float(i + 1) for i in range(n)]}"
    )
    (tmp_path / "s.toml").write_text(big)
    assert main(["sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("quartercar: error: ") and "runs" in err and "split it" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("grid", "needle"),
    [
        ("[grid]\nseeds = [1]\n", "unknown grid key(s) seeds"),
        ("[grid]\nseed = [1, -1]\n", "grid seed -1 must be an integer from 0 to 2\\*\\*63 - 1"),
        ("[grid]\nseed = [1.5]\n", "grid seed 1.5"),
        ("[grid]\nvehicle = { k_s_Npm = [] }\n", "grid.vehicle.k_s_Npm is empty"),
        ("[grid]\nvehicle = { k_s_Npm = 3 }\n", "must be an array"),
        ("[grid]\ncontroller = { zeta = [1.0] }\n", "unknown controller option(s) zeta"),
        ("[grid]\nvehicle = { mass = [1.0] }\n", "unknown vehicle parameter 'mass'"),
    ],
)
def test_bad_grids_are_input_errors(tmp_path, grid, needle):
    base = GRID.split("[grid]")[0]
    with pytest.raises(InputError, match=needle.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
        _load(tmp_path, base + grid)


def test_tires_are_a_study_dimension(tmp_path):
    """``tires = [...]`` runs every (vehicle, road, speed) on each tire model, each with
    its own passive and reference runs, the rows labelled by tire; bad tires are refused."""
    base = GRID.split("[grid]")[0].replace('roads = ["perryman3"]', 'roads = ["curb"]')
    study = _load(tmp_path, base + 'tires = ["ideal", "contact"]\n')
    assert study.tires == ("ideal", "contact")
    # 2 speeds x 2 tires x (passive + lqr), the lqr also the reference
    assert study.n_runs == 2 * 2 * 2 == len({k for g in study.groups() for k in g.keys()})
    assert {g.tire for g in study.groups()} == {"ideal", "contact"}
    for text, needle in [
        ('tires = ["ideal", "slick"]\n', "unknown tire 'slick'"),
        ('tires = "contact"\n', "must be an array"),
        ("tires = [1]\n", "must be a tire model's name"),
        ('tires = ["contact", "contact"]\n', "listed once each"),
        ('tires = ["contact"]\nplant = "rig"\n', "the test rig carries the idealized tire"),
    ]:
        with pytest.raises(InputError, match=needle.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
            _load(tmp_path, base + text)
