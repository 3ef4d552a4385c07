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
from quartercar_mj.tire_comparison import (
    TABLE,
    TireComparison,
    curb_events,
    flag_codes,
    history_windows,
    run_comparison,
    summary_markdown,
    suspension_stroke_m,
    write_table,
)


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


def test_history_windows_include_the_drop():
    """The history figures show the curb's rise and, when it is inside the run, its drop
    (where the LQR's hops begin), computed from the road geometry and the speed."""
    road = CurbRoad()
    t_drop = road.drop_at_m / 10.0
    windows = history_windows(road, 10.0, 12.0)
    assert len(windows) == 2
    assert windows[0][0] <= road.rise_at_m / 10.0 <= windows[0][1]
    assert windows[1][0] < t_drop < windows[1][1] and t_drop == pytest.approx(5.1)
    assert curb_events(road, 10.0, 12.0) == [("rise", pytest.approx(0.1)), ("drop", pytest.approx(5.1))]
    # The drop after the run's end: the rise alone; a short curb: one span through both.
    assert history_windows(road, 2.0, 12.0) == [(pytest.approx(0.35), pytest.approx(2.0))]
    short = CurbRoad(level_length_m=5.0)
    (span,) = history_windows(short, 10.0, 12.0)
    assert span[0] < 0.1 and span[1] > 0.6
    assert history_windows(RoadSpec("sine").build(0), 5.0, 3.0) == [(0.0, 3.0)]


def test_lqr_curb_is_flagged(tmp_path):
    """The report's LQR on the curb asks for about 1 m of suspension travel (the light
    vehicle has ±0.15 m), lifts the contact wheel far off the road, and pulls on the road
    through the idealized tire: the table and SUMMARY.md flag all three."""
    v = vehicle("light")
    cmp = TireComparison(
        vehicle=v,
        road=RoadSpec("curb"),
        speeds_mps=(10.0,),
        duration_s=1.0,
        controllers=(ControllerSpec("passive"), ControllerSpec("lqr")),
        tires=("ideal", "contact"),
    )
    rows, _ = run_comparison(cmp, progress=False)
    by = {(r["controller"], r["tire"]): r for r in rows}
    assert suspension_stroke_m(v) == 0.15 and suspension_stroke_m(vehicle("heavy")) == 0.25
    assert by[("lqr", "ideal")]["peak_susp_travel_m"] > 0.5
    assert flag_codes(by[("lqr", "ideal")], v) == "travel;tension"
    assert flag_codes(by[("lqr", "contact")], v) == "travel;hub"
    assert by[("lqr", "contact")]["liftoff_count"] >= 1
    assert "travel" not in flag_codes(by[("passive", "contact")], v)
    write_table(rows, tmp_path / "c.csv", v)
    table = list(csv.DictReader((tmp_path / "c.csv").open()))
    assert {"peak_susp_travel_m", "liftoff_time_s", "liftoff_count", "peak_hub_off_road_m", "flags"} <= set(table[0])
    assert {"curb_settling_kind"} <= set(table[0])
    lqr_contact = next(r for r in table if r["controller"] == "lqr" and r["tire"] == "contact")
    assert lqr_contact["flags"] == "travel;hub"
    summary = summary_markdown(cmp, rows, {})
    assert "peak susp. travel [m]" in summary and "⚠ travel, hub" in summary and "⚠ travel, tension" in summary
    assert "## Impossible or out-of-bounds states" in summary and "> stroke 0.15 m" in summary


def _capture(monkeypatch):
    import quartercar_mj.viz.tire as tire_viz

    figs = []
    monkeypatch.setattr(tire_viz, "_save", lambda fig, path: figs.append(fig) or path)
    return tire_viz, figs


def test_settling_bounds_are_not_joined(monkeypatch):
    """Settled times and lower bounds are different artists; no line runs through a bound."""
    tire_viz, figs = _capture(monkeypatch)
    rows = [
        {"tire": "ideal", "speed_mps": s, "curb_settling_s": y, "curb_settled": ok}
        for s, y, ok in ((2.0, 3.3, 1.0), (5.0, 3.3, 1.0), (10.0, 4.0, 0.0), (20.0, 1.5, 0.0))
    ]
    tire_viz.metrics_figure(rows, (("curb_settling_s", "settling time [s]"),), ("ideal",), "m.png", "t")
    ax = figs[0].axes[0]
    lines = {ln.get_gid(): ln for ln in ax.get_lines()}
    settled, bound = lines["settled-ideal"], lines["bound-ideal"]
    ys = np.asarray(settled.get_ydata(), float)
    assert np.isfinite(ys[:2]).all() and np.isnan(ys[2:]).all()
    assert list(bound.get_xdata()) == [10.0, 20.0] and bound.get_linestyle() == "None"
    assert bound.get_marker() != settled.get_marker()


def test_history_figure_marks_rise_and_drop(monkeypatch):
    tire_viz, figs = _capture(monkeypatch)
    t = np.arange(0.0, 12.0, 0.01)
    cols = ("road_m", "z_s_m", "zdd_s_mps2", "susp_defl_m", "z_u_m", "tire_force_N", "force_N", "liftoff")
    traj = {"t_s": t, **{c: np.zeros_like(t) for c in cols}}
    road = CurbRoad()
    tire_viz.history_figure(
        {"ideal": traj, "contact": traj},
        "h.png",
        "t",
        history_windows(road, 10.0, 12.0),
        3000.0,
        events=curb_events(road, 10.0, 12.0),
        stroke_m=0.15,
    )
    axes = figs[0].axes
    panels = len(tire_viz.HISTORY_PANELS)
    assert len(axes) == 2 * panels and "susp. travel" in axes[2 * tire_viz.TRAVEL_PANEL].get_ylabel()
    rise_col, drop_col = axes[0::2], axes[1::2]
    assert {ln.get_gid() for ln in rise_col[0].get_lines()} >= {"event-rise"}
    assert {ln.get_gid() for ln in drop_col[0].get_lines()} >= {"event-drop"}
    lo, hi = drop_col[0].get_xlim()
    assert lo < 5.1 < hi
