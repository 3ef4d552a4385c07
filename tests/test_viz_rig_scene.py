"""The test rig in run.rrd and run.mcap (viz.rig_scene).

References: the run's trajectory (``shaker_z_m``), the compiled MJCF's frame geoms, and
the formats' own readers (``rerun.chunk.RrdReader``, the ``mcap`` reader with CRCs).
"""

from __future__ import annotations

import numpy as np
import rerun.chunk as rc

from quartercar_mj import params, viz
from quartercar_mj.app.output import write_run
from quartercar_mj.rig_spec import RigSpec, represent
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec
from quartercar_mj.viz.readback import mcap_messages, rrd_component
from quartercar_mj.viz.rig_scene import rig_geometry

LIGHT = params.vehicle("light")


def test_rig_logs_draw_frame_shaker_and_carriages(tmp_path):
    """run.rrd and run.mcap of a rig run: the frame from the MJCF, the platform moving with
    shaker_z_m, the car at x = 0 (no road)."""
    spec = RunSpec(
        vehicle=represent(LIGHT, RigSpec()),
        road=RoadSpec("curb"),
        duration_s=1.5,
        controller=ControllerSpec("passive"),
        plant="rig",
    )
    result = simulate(spec)
    out = write_run(result, tmp_path / "run")
    traj = result.trajectory
    rig = rig_geometry(result.model_xml)
    assert {b.name for b in rig.frame} == {"frame_base", "frame_column_left", "frame_column_right", "frame_crosshead"}
    _, shaker = rrd_component(out / viz.RUN_RRD, "/world/rig/shaker", "Transform3D:translation")
    np.testing.assert_allclose([v[0][2] for v in shaker], rig.platform_rest_z_m + traj["shaker_z_m"], atol=1e-6)
    entities = {ch.entity_path for ch in rc.RrdReader(str(out / viz.RUN_RRD)).store().stream()}
    assert {
        "/world/rig/frame",
        "/world/rig/shaker/platform",
        "/world/car/hub/carriage",
        "/world/car/chassis/stack",
        "/world/car/hub/wheel",
    } <= entities and "/world/road" not in entities
    tf = mcap_messages(out / viz.RUN_MCAP, "/tf")
    frames = [f for _, m in tf for f in m.transforms]
    car_x = np.array([f.translation.x for f in frames if f.child_frame_id == "car"])
    platform = np.array([f.translation.z for f in frames if f.child_frame_id == "shaker"])
    assert np.all(car_x == 0.0)
    np.testing.assert_allclose(platform, rig.platform_rest_z_m + traj["shaker_z_m"], atol=1e-12)
    scene = {e.id for e in mcap_messages(out / viz.RUN_MCAP, "/scene")[0][1].entities}
    assert {"frame", "platform", "hub_carriage", "chassis_stack", "chassis", "wheel"} <= scene and "road" not in scene


def test_rig_signals_have_their_own_group():
    """Shaker signals and the validation's peaks go under /signals/rig, not /signals/other."""
    from quartercar_mj.viz.mcap_file import foxglove_layout
    from quartercar_mj.viz.scene import signal_entity

    for column in ("shaker_z_m", "shaker_force_N", "peak_shaker_zdd_mps2", "peak_actuator_rate_mps"):
        assert signal_entity(column) == f"/signals/rig/{column}"
    assert "/signals.shaker_z_m" in foxglove_layout(["t_s", "road_m", "shaker_z_m"])
    assert "shaker_z_m" not in foxglove_layout(["t_s", "road_m"])
