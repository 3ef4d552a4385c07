"""A run's Rerun recording (``run.rrd``): the moving 3D scene, every signal, spec and metrics.

Entity tree (timeline ``sim_time``, a duration axis in seconds):

* ``/world``: ``/world/road`` (the road mesh, shifted by ``-x_m`` so it moves under the
  car) and ``/world/car`` (at x = 0) with ``chassis/body``, ``hub/wheel`` and
  ``actuator`` moving up and down. A test-rig run has ``/world/rig`` (``frame``,
  ``shaker/platform``) and the carriages' ``hub/carriage``, ``chassis/stack`` instead of
  the road (:mod:`viz.rig_scene`).
* ``/signals/<group>/<column>``: one entity per trajectory column, named as in the CSV
  (units in the names), grouped as in :data:`viz.scene.SIGNAL_GROUPS`; controller
  internals ``ctrl.<name>`` under ``/signals/ctrl/<name>``.
* ``/run/limits``, ``/run/spec`` and ``/run/metrics``: text documents (Markdown); the
  limits (every limit the run was checked against, those it crossed first) open first.

The recording is named after the run (:func:`run_name`: vehicle, road, controller,
speed), and so is the scene view.

All time series go in with one ``send_columns`` call per entity after the run; the file
carries a default blueprint (scene, heights, accelerations, forces, more in tabs).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .bounded import layout, write_recording
from .rig_scene import log_rig_rrd, rig_geometry_of
from .scene import (
    CarGeometry,
    ScenePoses,
    controller_columns,
    geometry_of,
    road_mesh,
    road_profile_of,
    run_record_of,
    scene_poses,
    signal_columns,
    signal_entity,
)

if TYPE_CHECKING:
    from quartercar_mj.sim import RunResult

APP_ID = "quartercar_mj"
TIMELINE = "sim_time"

# Plot colours per column (RGB); others cycle through PALETTE.
COLORS = {
    "road_m": (120, 120, 120),
    "z_s_m": (31, 119, 180),
    "z_u_m": (214, 39, 40),
    "zd_s_mps": (31, 119, 180),
    "zd_u_mps": (214, 39, 40),
    "zdd_s_mps2": (31, 119, 180),
    "zdd_u_mps2": (214, 39, 40),
    "susp_defl_m": (44, 160, 44),
    "tire_defl_m": (148, 103, 189),
    "force_cmd_N": (255, 127, 14),
    "force_N": (44, 160, 44),
    "tire_force_N": (148, 103, 189),
    "x_m": (23, 190, 207),
}
PALETTE = (
    (255, 127, 14),
    (44, 160, 44),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
    (31, 119, 180),
)

ROAD_RGB = (150, 140, 120)
ROAD_BASE_RGB = (60, 55, 45)
CHASSIS_RGB = (64, 115, 191)
WHEEL_RGB = (40, 40, 40)
ACTUATOR_RGB = (230, 160, 20)
ACTUATOR_RADIUS_M = 0.03


def _metrics_markdown(metrics: dict[str, float]) -> str:
    rows = "\n".join(f"| `{k}` | {v:.6g} |" for k, v in metrics.items())
    return f"# Metrics\n\n| metric | value |\n|---|---|\n{rows}\n"


def _limits_markdown(result: RunResult) -> str:
    """Every limit the run was checked against (:mod:`quartercar_mj.limits`), crossed first."""
    crossings = sorted(result.limits, key=lambda c: not c.crossed)
    beyond = [c for c in crossings if c.crossed]
    head = "Within all stated limits." if not beyond else f"**Beyond {len(beyond)} stated limit(s):**"
    lines = [f"- {c.describe()}" for c in beyond]
    rows = "\n".join(
        f"| {c.name} | {'yes' if c.crossed else 'no'} | {c.peak:.4g} | {'>=' if c.lower else '<='} {c.limit:.4g} "
        f"| {c.unit} | {c.duration_s:.3g} | {c.events} |"
        for c in crossings
    )
    table = "| limit | crossed | peak | stated | unit | time beyond [s] | events |\n|---|---|---|---|---|---|---|\n"
    return "# Limits\n\n" + head + "\n" + "\n".join(lines) + "\n\n" + table + rows + "\n"


def _spec_markdown(record: dict[str, Any]) -> str:
    return f"# Run record (run.json)\n\n```json\n{json.dumps(record, indent=2)}\n```\n"


def run_name(result: RunResult) -> str:
    """The run's name in the viewer: vehicle, road, controller and speed.

    E.g. ``"light vehicle, curb road, passive, 10 m/s"``.
    """
    spec = result.spec
    controller = result.controller_info.get("name") or spec.controller.name
    return f"{spec.vehicle.name} vehicle, {spec.road.kind} road, {controller}, {spec.speed_mps:g} m/s"


def blueprint(signal_names: list[str], geom: CarGeometry, name: str | None = None) -> rrb.Blueprint:
    """Default layout: scene and documents left, the main plots right.

    Parameters
    ----------
    signal_names : list of str
        Trajectory columns logged as signals (decides which tabs exist: controller
        force and internals first when the controller logs ``ctrl.*`` columns).
    geom : CarGeometry
        Places the camera relative to the car.
    name : str, optional
        The run's name (:func:`run_name`), shown in the scene view's title.
    """
    groups = {signal_entity(n).rsplit("/", 1)[0] for n in signal_names}
    top = geom.chassis_rest_z_m + geom.chassis_half_size_m[2]
    scene = rrb.Spatial3DView(
        origin="/world",
        name=f"Scene: {name}" if name else "Scene",
        eye_controls=rrb.EyeControls3D(position=(1.2 * top, -2.6 * top, 1.1 * top), look_target=(0.0, 0.0, 0.45 * top)),
    )
    docs = rrb.Tabs(
        rrb.TextDocumentView(origin="/run/limits", name="Limits"),
        rrb.TextDocumentView(origin="/run/metrics", name="Metrics"),
        rrb.TextDocumentView(origin="/run/spec", name="Run spec"),
    )
    main = [
        rrb.TimeSeriesView(origin="/signals/heights", name="Heights [m]"),
        # Chassis (a few m/s²) and hub (hundreds) on separate axes, each readable.
        rrb.TimeSeriesView(
            origin="/signals/accelerations",
            contents=[signal_entity("zdd_s_mps2")],
            name="Chassis acceleration [m/s²]",
        ),
        rrb.TimeSeriesView(
            origin="/signals/accelerations",
            contents=[signal_entity("zdd_u_mps2")],
            name="Hub acceleration [m/s²]",
        ),
        rrb.TimeSeriesView(origin="/signals/forces", name="Forces [N]"),
    ]
    ctrl_forces, ctrl_others = controller_columns(signal_names)
    tabs = []
    for name, cols in (("Controller force [N]", ctrl_forces), ("Controller internals", ctrl_others)):
        if cols:
            tabs.append(rrb.TimeSeriesView(origin="/signals", contents=[signal_entity(c) for c in cols], name=name))
    tabs += [
        rrb.TimeSeriesView(origin=g, name=name)
        for g, name in (
            ("/signals/deflections", "Deflections [m]"),
            ("/signals/velocities", "Velocities [m/s]"),
            ("/signals/contact", "Tire contact"),
            ("/signals/rig", "Rig"),
            ("/signals/position", "Position [m]"),
            ("/signals/other", "Other"),
        )
        if g in groups
    ]
    right = main + ([rrb.Tabs(*tabs)] if tabs else [])
    return layout(
        rrb.Horizontal(rrb.Vertical(scene, docs, row_shares=[3, 1]), rrb.Vertical(*right), column_shares=[2, 3]),
        TIMELINE,
    )


def _log_road(rec: rr.RecordingStream, result: RunResult, poses: ScenePoses, time: rr.TimeColumn) -> None:
    rx, rz = road_profile_of(result)
    verts, tris = road_mesh(rx, rz)
    # The base vertices darker: the front face then shades down, which reads as depth.
    colors = np.tile(np.array([ROAD_RGB, ROAD_RGB, ROAD_BASE_RGB], np.uint8), (len(rx), 1))
    rec.log("/world/road", rr.Mesh3D(vertex_positions=verts, triangle_indices=tris, vertex_colors=colors), static=True)
    zeros = np.zeros(len(poses.car_x_m))
    # The road moves under the car (not the car along the road), so a fixed camera keeps
    # the car in view at any time; the Rerun 0.41 tracking camera does not follow time jumps.
    rec.send_columns(
        "/world/road",
        indexes=[time],
        columns=rr.Transform3D.columns(translation=np.column_stack([-poses.car_x_m, zeros, zeros])),
    )


def _log_scene(rec: rr.RecordingStream, result: RunResult, geom: CarGeometry, time: rr.TimeColumn) -> None:
    traj = result.trajectory
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    poses = scene_poses(traj, geom)
    rig = rig_geometry_of(result)
    if rig is None:
        _log_road(rec, result, poses, time)
    else:  # a test-rig run: frame, shaker and carriages stand in for the road
        log_rig_rrd(rec, traj, rig, time)
    hx, hy, hz = geom.chassis_half_size_m
    rec.log(
        "/world/car/chassis/body",
        rr.Boxes3D(half_sizes=[[hx, hy, hz]], colors=[CHASSIS_RGB], fill_mode="solid"),
        static=True,
    )
    rec.log(
        "/world/car/hub/wheel",
        rr.Cylinders3D(
            lengths=[2 * geom.wheel_half_width_m],
            radii=[geom.wheel_radius_m],
            colors=[WHEEL_RGB],
            rotation_axis_angles=[rr.RotationAxisAngle(axis=[1, 0, 0], degrees=90)],
            fill_mode="solid",
        ),
        static=True,
    )
    zeros = np.zeros(len(poses.car_x_m))
    rec.send_columns(
        "/world/car/chassis",
        indexes=[time],
        columns=rr.Transform3D.columns(translation=np.column_stack([zeros, zeros, poses.chassis_z_m])),
    )
    rec.send_columns(
        "/world/car/hub",
        indexes=[time],
        columns=rr.Transform3D.columns(translation=np.column_stack([zeros, zeros, poses.hub_z_m])),
    )
    rec.log(
        "/world/car/actuator",
        rr.Cylinders3D.from_fields(radii=[ACTUATOR_RADIUS_M], colors=[ACTUATOR_RGB], fill_mode="solid"),
        static=True,
    )
    length = poses.actuator_top_z_m - poses.actuator_bottom_z_m
    centers = np.column_stack([zeros, zeros, 0.5 * (poses.actuator_top_z_m + poses.actuator_bottom_z_m)])
    rec.send_columns(
        "/world/car/actuator", indexes=[time], columns=rr.Cylinders3D.columns(lengths=length, centers=centers)
    )


def _log_signals(rec: rr.RecordingStream, result: RunResult, time: rr.TimeColumn) -> list[str]:
    traj = result.trajectory
    names = signal_columns(traj.names)
    for i, name in enumerate(names):
        path = signal_entity(name)
        color = COLORS.get(name, PALETTE[i % len(PALETTE)])
        rec.log(path, rr.SeriesLines(colors=[color], names=[name]), static=True)
        rec.send_columns(path, indexes=[time], columns=rr.Scalars.columns(scalars=np.asarray(traj[name], float)))
    return names


def write_run_rrd(result: RunResult, path: str | Path, record: dict[str, Any] | None = None) -> Path:
    """Write a run's Rerun recording atomically.

    Parameters
    ----------
    result : RunResult
        A finished run (only read).
    path : path
        Destination ``.rrd``; written under a temporary name and renamed when complete.
    record : dict, optional
        The run record (``run.json`` content) for the spec document; built with
        :func:`quartercar_mj.app.output.run_record` if omitted.

    Returns
    -------
    Path
        ``path``, complete.
    """
    record = record if record is not None else run_record_of(result)
    geom = geometry_of(result)
    traj = result.trajectory
    time = rr.TimeColumn(TIMELINE, duration=np.asarray(traj["t_s"], float))
    names = signal_columns(traj.names)
    name = run_name(result)

    def fill(rec: rr.RecordingStream) -> None:
        rec.log("/run/spec", rr.TextDocument(_spec_markdown(record), media_type=rr.MediaType.MARKDOWN), static=True)
        rec.log(
            "/run/limits",
            rr.TextDocument(_limits_markdown(result), media_type=rr.MediaType.MARKDOWN),
            static=True,
        )
        rec.log(
            "/run/metrics",
            rr.TextDocument(_metrics_markdown(result.metrics), media_type=rr.MediaType.MARKDOWN),
            static=True,
        )
        _log_scene(rec, result, geom, time)
        _log_signals(rec, result, time)

    return write_recording(path, APP_ID, blueprint(names, geom, name), name, fill)
