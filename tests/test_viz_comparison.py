"""``comparison.rrd``: a tire comparison's tires side by side in one recording.

Written from synthetic trajectories with known values and read back with the Rerun SDK's
own reader, so each series is checked against the numbers that went in.
"""

from __future__ import annotations

import numpy as np

from quartercar_mj.viz.comparison import SIGNALS, write_comparison_rrd
from quartercar_mj.viz.readback import rrd_blueprint_views, rrd_component, rrd_recording_name
from quartercar_mj.viz.viewer import recordings_in

TIRES = ("ideal", "contact", "contact-envelope")


def _traj(offset: float) -> dict[str, np.ndarray]:
    t = np.arange(0.0, 1.0, 0.01)
    return {"t_s": t, **{column: offset + i + t for i, (_, _, column) in enumerate(SIGNALS)}}


def test_every_case_and_tire_is_a_series_of_its_own(tmp_path):
    trajs = {
        (ctrl, speed, tire): _traj(10 * k)
        for k, (ctrl, speed, tire) in enumerate(
            (c, v, t) for c in ("passive", "lqr") for v in (5.0, 10.0) for t in TIRES
        )
    }
    path = write_comparison_rrd(trajs, tmp_path / "comparison.rrd", "light vehicle, curb road: tires", TIRES)
    assert rrd_recording_name(path) == "light vehicle, curb road: tires"
    for k, (ctrl, speed, tire) in enumerate(trajs):
        for i, (seg, _, _) in enumerate(SIGNALS):
            t, values = rrd_component(path, f"/compare/{ctrl}/{speed:g}mps/{seg}/{tire}", "Scalars:scalars")
            np.testing.assert_allclose(t, trajs[(ctrl, speed, tire)]["t_s"])
            np.testing.assert_allclose(np.ravel(values), 10 * k + i + t)
    views = rrd_blueprint_views(path)
    # One plot per signal per case, each over its case's tires.
    origins = {v["origin"] for v in views.values()}
    assert {
        f"/compare/{c}/{v:g}mps/{seg}" for c in ("passive", "lqr") for v in (5.0, 10.0) for seg, _, _ in SIGNALS
    } <= origins
    assert len([v for v in views.values() if v["class"] == "TimeSeries"]) == 4 * len(SIGNALS)


def test_view_of_a_comparison_folder_opens_the_side_by_side_recording(tmp_path):
    path = write_comparison_rrd({("passive", 5.0, "ideal"): _traj(0.0)}, tmp_path / "comparison.rrd", "x", ("ideal",))
    (tmp_path / "runs" / "passive" / "5mps-ideal").mkdir(parents=True)
    assert recordings_in(tmp_path) == [path]
