"""run.rrd and run.mcap: written with every run, read back equal to the trajectory.

The references are the trajectory itself and the formats' own readers
(``rerun.chunk.RrdReader``; the ``mcap`` reader with ``validate_crcs=True`` and
``mcap-protobuf-support`` decoding the runtime-built schema).
"""

from __future__ import annotations

import json

import numpy as np
import pygltflib
import pytest
import rerun.chunk as rc

from quartercar_mj import params, viz
from quartercar_mj.app.cli import main
from quartercar_mj.app.output import write_run
from quartercar_mj.sim import simulate
from quartercar_mj.spec import RoadSpec, RunSpec
from quartercar_mj.viz.mcap_file import _message_class, field_name, signals_descriptor, signals_payloads
from quartercar_mj.viz.readback import (
    mcap_messages,
    mcap_signals,
    rrd_blueprint_views,
    rrd_component,
    rrd_recording_name,
    rrd_signals,
)
from quartercar_mj.viz.scene import car_geometry, road_mesh, road_profile_of, signal_entity


class WithInternals:
    """A passive-like controller with internals, the way issue-3 controllers log them."""

    name = "probe"
    preview_samples = 2

    def reset(self) -> None:
        self._k = 0

    def __call__(self, obs) -> float:
        self._k += 1
        self._ff = -1000.0 * (obs.preview_m[-1] - obs.road_m)
        return self._ff

    def internals(self):
        # The phase is absent on the first ticks: the trajectory keeps NaN there.
        out = {"feedforward_N": self._ff}
        if self._k > 5:
            out["phase"] = float(self._k % 3)
        return out

    def describe(self):
        return {"name": self.name}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    spec = RunSpec(vehicle=params.vehicle("light"), road=RoadSpec("curb"), speed_mps=10.0, duration_s=2.0)
    result = simulate(spec, controller=WithInternals())
    out = write_run(result, tmp_path_factory.mktemp("logs") / "run")
    return out, result


def test_every_run_writes_both_logs(run_dir):
    out, _ = run_dir
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        [
            "quartercar-output.json",
            "run.json",
            "trajectory.csv",
            "model.xml",
            viz.RUN_RRD,
            viz.RUN_MCAP,
            viz.FOXGLOVE_LAYOUT,
            "SHA256SUMS",
        ]
    )
    layout = json.loads((out / viz.FOXGLOVE_LAYOUT).read_text())
    text = json.dumps(layout)
    assert "/signals.ctrl_feedforward_N" in text and "Controller force [N]" in text and "/signals.ctrl_phase" in text


def test_rrd_round_trip_equals_trajectory(run_dir):
    out, result = run_dir
    traj = result.trajectory
    got = rrd_signals(out / viz.RUN_RRD)
    assert set(got) == set(traj.names)
    assert "ctrl.feedforward_N" in got and "ctrl.phase" in got
    np.testing.assert_allclose(got["t_s"], traj["t_s"], rtol=0, atol=1e-9)  # ns timeline
    for name in traj.names:
        if name != "t_s":
            np.testing.assert_array_equal(got[name], traj[name], err_msg=name)


def test_rrd_scene_follows_trajectory(run_dir):
    out, result = run_dir
    traj = result.trajectory
    geom = car_geometry(result.model_xml, result.spec.vehicle.wheel_radius_m)
    _, road = rrd_component(out / viz.RUN_RRD, "/world/road", "Transform3D:translation")
    _, chassis = rrd_component(out / viz.RUN_RRD, "/world/car/chassis", "Transform3D:translation")
    _, hub = rrd_component(out / viz.RUN_RRD, "/world/car/hub", "Transform3D:translation")
    # Rerun stores translations as float32.
    np.testing.assert_allclose([-v[0][0] for v in road], traj["x_m"], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose([v[0][2] for v in chassis], geom.chassis_rest_z_m + traj["z_s_m"], atol=1e-6)
    np.testing.assert_allclose([v[0][2] for v in hub], geom.hub_rest_z_m + traj["z_u_m"], atol=1e-6)
    reader = rc.RrdReader(str(out / viz.RUN_RRD))
    assert reader.blueprints(), "the default blueprint is stored in the file"
    entities = {ch.entity_path for ch in reader.store().stream()}
    assert {
        "/world/road",
        "/world/car/chassis/body",
        "/world/car/hub/wheel",
        "/world/car/actuator",
        "/run/limits",
        "/run/spec",
        "/run/metrics",
        signal_entity("ctrl.feedforward_N"),
    } <= entities


def test_the_viewer_states_the_limits_the_run_crossed(run_dir):
    """The Limits document (first tab) lists what run.json's ``limits`` lists: here the
    idealized tire in tension after the curb's rise, a state a real tire cannot reach."""
    from quartercar_mj.viz.rrd import _limits_markdown

    _, result = run_dir
    record = json.loads((run_dir[0] / "run.json").read_text())["limits"]
    text = _limits_markdown(result)
    assert record["crossed"] and not record["within_all"]
    assert f"Beyond {len(record['crossed'])} stated limit(s)" in text
    for c in record["checked"]:
        assert f"| {c['name']} | {'yes' if c['crossed'] else 'no'} |" in text
    assert "tire tension" in text.split("| limit |")[0]  # listed among the crossings, above the table


def test_rrd_names_the_run_and_splits_the_accelerations(run_dir):
    """The stored blueprint, read back: the recording and its scene view carry the run's
    name; chassis and hub acceleration (a few vs hundreds of m/s²) get a plot each."""
    path = run_dir[0] / viz.RUN_RRD
    name = "light vehicle, curb road, probe, 10 m/s"
    assert rrd_recording_name(path) == name
    views = rrd_blueprint_views(path)
    assert views[f"Scene: {name}"]["class"] == "3D" and views[f"Scene: {name}"]["origin"] == "/world"
    for title, column in (("Chassis acceleration [m/s²]", "zdd_s_mps2"), ("Hub acceleration [m/s²]", "zdd_u_mps2")):
        assert views[title]["class"] == "TimeSeries"
        assert views[title]["contents"] == [signal_entity(column)]
    assert not [v for v in views if v.startswith("Accelerations")]
    # The rest of the layout as before.
    assert {"Heights [m]", "Forces [N]", "Metrics", "Run spec", "Controller force [N]", "Deflections [m]"} <= set(views)
    assert views["Heights [m]"]["contents"] == ["$origin/**"]


def test_mcap_round_trip_equals_trajectory(run_dir):
    out, result = run_dir
    traj = result.trajectory
    got = mcap_signals(out / viz.RUN_MCAP)
    assert list(got) == traj.names
    for name in traj.names:
        np.testing.assert_array_equal(got[name], traj[name], err_msg=name)
    log_ns = [t for t, _ in mcap_messages(out / viz.RUN_MCAP, "/signals")]
    np.testing.assert_array_equal(log_ns, np.round(traj["t_s"] * 1e9).astype(np.int64))


def test_mcap_scene_and_transforms(run_dir):
    out, result = run_dir
    traj = result.trajectory
    geom = car_geometry(result.model_xml, result.spec.vehicle.wheel_radius_m)
    tf = mcap_messages(out / viz.RUN_MCAP, "/tf")
    assert len(tf) == len(traj)
    by_child = {
        c: np.array([[f.translation.x, f.translation.z] for _, m in tf for f in m.transforms if f.child_frame_id == c])
        for c in ("car", "chassis", "hub")
    }
    np.testing.assert_array_equal(by_child["car"][:, 0], traj["x_m"])
    np.testing.assert_allclose(by_child["chassis"][:, 1], geom.chassis_rest_z_m + traj["z_s_m"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(by_child["hub"][:, 1], geom.hub_rest_z_m + traj["z_u_m"], rtol=0, atol=1e-12)
    scene = mcap_messages(out / viz.RUN_MCAP, "/scene")
    assert len(scene) == 1 and scene[0][0] == 0
    first = {e.id: e for e in scene[0][1].entities}
    assert set(first) == {"road", "chassis", "wheel", "actuator_tube", "actuator_rod"}
    assert all(e.frame_locked for e in first.values())
    # The road model, decoded by an independent glTF reader and turned back to z-up, is
    # the road mesh the Rerun recording draws (float32 positions).
    model = first["road"].models[0]
    assert model.media_type == "model/gltf-binary" and model.override_color
    gltf = pygltflib.GLTF2.load_from_bytes(model.data)
    blob = gltf.binary_blob()
    pos_acc, idx_acc = gltf.accessors[0], gltf.accessors[1]
    pos = np.frombuffer(blob, np.float32, 3 * pos_acc.count, gltf.bufferViews[pos_acc.bufferView].byteOffset)
    idx = np.frombuffer(blob, np.uint32, idx_acc.count, gltf.bufferViews[idx_acc.bufferView].byteOffset)
    pos = pos.reshape(-1, 3)
    verts, tris = road_mesh(*road_profile_of(result))
    np.testing.assert_allclose(np.column_stack([pos[:, 0], -pos[:, 2], pos[:, 1]]), verts, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(idx.reshape(-1, 3), tris)
    np.testing.assert_allclose(pos_acc.min, pos.min(axis=0))
    np.testing.assert_allclose(pos_acc.max, pos.max(axis=0))
    assert first["wheel"].cylinders[0].size.x == pytest.approx(2 * geom.wheel_radius_m)
    # The telescoping actuator stays joined over the run's whole suspension travel.
    tube, rod = first["actuator_tube"].cylinders[0], first["actuator_rod"].cylinders[0]
    tube_top = by_child["hub"][:, 1] + tube.pose.position.z + 0.5 * tube.size.z
    rod_bottom = by_child["chassis"][:, 1] + rod.pose.position.z - 0.5 * rod.size.z
    assert np.all(rod_bottom < tube_top)


def test_signals_payloads_decode_to_the_rows():
    """Fixed-layout messages decode, with the protobuf library, to exactly the rows:
    zeros (proto3 defaults, written explicitly), -0.0, NaN, infinities, extremes."""
    columns = [f"c{i}" for i in range(20)]  # field numbers past 15 need two-byte tags
    rng = np.random.default_rng(7)
    data = rng.normal(size=(50, len(columns)))
    data[0] = 0.0
    data[1, :4] = [-0.0, np.nan, np.inf, -np.inf]
    data[2, :2] = [np.finfo(float).max, np.finfo(float).tiny]
    message_class = _message_class(signals_descriptor(columns))
    fields = [field_name(c) for c in columns]
    payloads = signals_payloads(message_class, fields, data)
    assert len(payloads) == len(data)
    decoded = np.array([[getattr(message_class.FromString(p), f) for f in fields] for p in payloads])
    np.testing.assert_array_equal(decoded, data)
    assert np.signbit(decoded[1, 0])
    assert payloads[3] == message_class(**dict(zip(fields, data[3].tolist()))).SerializeToString()


def test_no_log_skips_the_logs(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "--duration", "0.5", "--no-log", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "SHA256SUMS",
        "model.xml",
        "quartercar-output.json",
        "run.json",
        "trajectory.csv",
    ]


def test_failed_log_leaves_nothing(tmp_path, monkeypatch):
    """A writer failing half-way leaves neither the run folder nor temporary files."""

    def broken(result, path, record=None):
        path.write_bytes(b"\x89MCAP0\r\n partial")
        raise OSError("disk full")

    monkeypatch.setattr(viz.mcap_file, "write_run_mcap", broken)
    result = simulate(RunSpec(vehicle=params.vehicle("light"), duration_s=0.5))
    with pytest.raises(OSError, match="disk full"):
        write_run(result, tmp_path / "run")
    assert list(tmp_path.iterdir()) == []
