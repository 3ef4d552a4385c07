"""``quartercar compare-tire``: outputs, and the report's section 5.2 claim on the curb.

Section 5.2 says a physical tire rolling over the curb "would effectively low-pass filter
the curb input" compared with its point follower: the contact tires must show a lower
tire-force spike and chassis-acceleration peak on the curb at moderate speed.
"""

import csv
import json

import numpy as np
import pytest

from quartercar_mj.app import cli
from quartercar_mj.app.compare_tire import write_comparison
from quartercar_mj.errors import InputError
from quartercar_mj.integrity import verify_sums
from quartercar_mj.params import vehicle
from quartercar_mj.roads import CurbRoad
from quartercar_mj.spec import TIRE_KINDS, ControllerSpec, RoadSpec
from quartercar_mj.tire_comparison import TABLE, TireComparison, run_comparison


def test_contact_tires_low_pass_the_curb():
    cmp = TireComparison(vehicle=vehicle("light"), road=RoadSpec("curb"), speeds_mps=(2.0, 5.0), duration_s=1.5)
    rows, trajs = run_comparison(cmp, progress=False)
    assert len(rows) == 2 * len(TIRE_KINDS)
    by = {(r["speed_mps"], r["tire"]): r for r in rows}
    for speed in (2.0, 5.0):
        ideal = by[(speed, "ideal")]
        for tire in ("contact", "contact-envelope"):
            assert by[(speed, tire)]["peak_tire_force_N"] < 0.8 * ideal["peak_tire_force_N"]
            assert by[(speed, tire)]["peak_zdd_s_mps2"] < 0.9 * ideal["peak_zdd_s_mps2"]
        # The bilateral point follower pulls on the road after the step; at 2 m/s the wheels stay on it.
        assert by[(2.0, "contact")]["liftoff_time_s"] == 0.0
    for _key, traj in trajs.items():
        assert {"liftoff", "tire_force_N"} <= set(traj)


@pytest.mark.slow
def test_write_comparison_files(tmp_path):
    cmp = TireComparison(
        vehicle=vehicle("light"),
        road=RoadSpec("curb"),
        speeds_mps=(5.0,),
        duration_s=1.0,
        controllers=(ControllerSpec("passive"), ControllerSpec("lqr")),
    )
    out = write_comparison(cmp, tmp_path / "cmp", log=False, progress=False)
    names = {p.name for p in out.iterdir()}
    assert {
        "comparison.csv",
        "SUMMARY.md",
        "metrics-passive.png",
        "metrics-lqr.png",
        "history-passive-5mps.png",
        "history-lqr-5mps.png",
        "runs",
    } <= names
    rows = list(csv.DictReader((out / "comparison.csv").open()))
    assert len(rows) == 2 * len(TIRE_KINDS)
    assert all(np.isfinite(float(r[k])) for r in rows for k, _ in TABLE)
    run = json.loads((out / "runs" / "lqr" / "5mps-contact-envelope" / "run.json").read_text())
    # The top manifest lists the comparison's own files; each run has its own.
    top = {c.name for c in verify_sums(out) if c.ok}
    assert "comparison.csv" in top and "SUMMARY.md" in top and not any(n.startswith("runs/") for n in top)
    assert all(c.ok for c in verify_sums(out / "runs" / "lqr" / "5mps-contact-envelope"))
    assert run["spec"]["tire"] == "contact-envelope"
    summary = (out / "SUMMARY.md").read_text()
    assert "Ranking by Wk RMS" in summary and "## lqr" in summary


@pytest.mark.slow
def test_unsettled_curb_is_a_bound(tmp_path):
    """At 20 m/s the window before the drop (1.5 s) is shorter than the chassis transient:
    the settling time is reported as a bound ``> 1.5``, not as a time, and not ratioed."""
    cmp = TireComparison(
        vehicle=vehicle("light"),
        road=RoadSpec("curb"),
        speeds_mps=(2.0, 20.0),
        duration_s=6.0,
        tires=("ideal", "contact"),
    )
    out = write_comparison(cmp, tmp_path / "cmp", log=False, progress=False)
    rows = {(float(r["speed_mps"]), r["tire"]): r for r in csv.DictReader((out / "comparison.csv").open())}
    window = CurbRoad().drop_at_m / 20.0 - 1.0 - CurbRoad().rise_at_m / 20.0
    for tire in ("ideal", "contact"):
        assert float(rows[(2.0, tire)]["curb_settled"]) == 1.0
        assert float(rows[(2.0, tire)]["curb_settling_s"]) < 6.0 - 0.5
        assert float(rows[(20.0, tire)]["curb_settled"]) == 0.0
        assert float(rows[(20.0, tire)]["curb_settling_s"]) == pytest.approx(window, abs=0.011)
    summary = (out / "SUMMARY.md").read_text()
    assert "| 20 | ideal | " in summary and "| > 1.5 |" in summary and "| 2 | contact | " in summary


def test_bad_comparisons():
    v = vehicle("light")
    with pytest.raises(InputError, match="include 'ideal'"):
        TireComparison(vehicle=v, tires=("contact",))
    with pytest.raises(InputError, match="unknown tire"):
        TireComparison(vehicle=v, tires=("ideal", "slick"))
    with pytest.raises(InputError, match="speed_mps"):
        TireComparison(vehicle=v, speeds_mps=(5.0, -1.0))
    with pytest.raises(InputError, match="names a speed twice"):
        TireComparison(vehicle=v, speeds_mps=(5.0, 2.0, 5.0))
    with pytest.raises(InputError, match="names a tire twice"):
        TireComparison(vehicle=v, tires=("ideal", "contact", "contact"))


def test_cli_compare_tire(tmp_path, capsys):
    out = tmp_path / "c"
    status = cli.main(
        [
            "compare-tire",
            "--vehicle",
            "light",
            "--road",
            "curb",
            "--speeds",
            "5",
            "--duration",
            "0.5",
            "--controller",
            "passive",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert status == 0
    assert (out / "runs" / "passive" / "5mps-contact" / "run.rrd").is_file()
    assert "peak tire force" in capsys.readouterr().out
    status = cli.main(
        ["compare-tire", "--speeds", "5", "--controller", "passive,nonesuch", "--out", str(tmp_path / "x")]
    )
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "nonesuch" in err
    assert not (tmp_path / "x").exists()
