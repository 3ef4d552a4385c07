"""A run's MCAP file (``run.mcap``) for Foxglove: 3D scene, transforms and every signal.

Channels (log times are simulation time in ns, so sim time 0 is the Unix epoch):

* ``/tf`` (``foxglove.FrameTransforms``): ``world -> car`` (x along the road),
  ``car -> chassis`` and ``car -> hub`` (heights), one message per control tick.
* ``/scene`` (``foxglove.SceneUpdate``), once at t = 0, all frame-locked: road mesh
  (frame ``world``, an embedded binary glTF model, see :func:`road_glb`), chassis box
  (``chassis``), wheel (``hub``) and the actuator as a telescoping pair, a tube on the hub
  and a rod hanging from the chassis, so its length follows the transforms
  without per-tick scene messages. A test-rig run draws the rig (frame, platform in
  frame ``shaker``, carriages, :mod:`viz.rig_scene`) instead of the road,
  with a second ``/tf`` message per tick for ``car -> shaker``.
* ``/signals`` (protobuf ``quartercar_mj.Signals``, schema built at run time from the
  trajectory's columns): one message per tick with every column (every field present,
  zeros included, see :func:`signals_payloads`); ``ctrl.<name>``
  becomes the field ``ctrl_<name>``; the channel's ``columns`` metadata lists the
  original names in field order.
* MCAP metadata ``run`` (``run.json`` as a string) and ``metrics``.

:func:`foxglove_layout` builds a matching Foxglove layout (3D panel + plots).
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import foxglove
import foxglove.layouts as fl
import numpy as np
import pygltflib
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    ModelPrimitive,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    Timestamp,
    Vector3,
)
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from quartercar_mj.atomic import atomic_file

from .rig_scene import RigGeometry, rig_geometry_of, rig_scene_entities, rig_transforms
from .rrd import ACTUATOR_RADIUS_M, ACTUATOR_RGB, CHASSIS_RGB, ROAD_RGB, WHEEL_RGB
from .scene import CarGeometry, controller_columns, geometry_of, road_mesh, road_profile_of, run_record_of, scene_poses

if TYPE_CHECKING:
    from quartercar_mj.sim import RunResult

SIGNALS_TOPIC = "/signals"
TF_TOPIC = "/tf"
SCENE_TOPIC = "/scene"
SIGNALS_MESSAGE = "quartercar_mj.Signals"

_IDENTITY = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
# Cylinders are z-aligned in Foxglove; the wheel's axle is y.
_AXLE_Y = Quaternion(x=float(np.sqrt(0.5)), y=0.0, z=0.0, w=float(np.sqrt(0.5)))


def field_name(column: str) -> str:
    """Protobuf field name of a trajectory column (``ctrl.feedforward_N`` -> ``ctrl_feedforward_N``)."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", column)
    return name if re.match(r"[A-Za-z_]", name) else f"_{name}"


def signals_descriptor(columns: list[str]) -> descriptor_pb2.FileDescriptorSet:
    """A FileDescriptorSet with one message of ``double`` fields, one per column, in order."""
    fields = [field_name(c) for c in columns]
    if len(set(fields)) != len(fields):
        raise ValueError(f"trajectory columns {columns} map to clashing protobuf field names")
    fdp = descriptor_pb2.FileDescriptorProto(
        name="quartercar_mj_signals.proto", package="quartercar_mj", syntax="proto3"
    )
    msg = fdp.message_type.add(name="Signals")
    for i, name in enumerate(fields, start=1):
        msg.field.add(
            name=name,
            number=i,
            type=descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE,
            label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL,
        )
    return descriptor_pb2.FileDescriptorSet(file=[fdp])


def _message_class(fds: descriptor_pb2.FileDescriptorSet):
    pool = descriptor_pool.DescriptorPool()
    for fdp in fds.file:
        pool.Add(fdp)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(SIGNALS_MESSAGE))


def signals_payloads(message_class, fields: list[str], data: np.ndarray) -> list[bytes]:
    """Serialized ``Signals`` messages of every row of ``data``, without a message object per row.

    All fields are ``double``, so with every field present a message has a fixed layout:
    per field its tag, then the value's 8 little-endian bytes. The tags come from the
    protobuf library itself (a message with only that field set, minus the value), and the
    rows are laid out in one numpy buffer. Protobuf readers accept explicitly encoded
    zeros, so the messages decode to exactly the rows (NaN and -0.0 included).

    Parameters
    ----------
    message_class : protobuf message class
        The ``Signals`` class of :func:`signals_descriptor` (``double`` fields only).
    fields : list of str
        Its field names, in field-number order.
    data : ndarray, shape (n_rows, len(fields))

    Returns
    -------
    list of bytes, length n_rows
    """
    layout = []
    tags = []
    for i, name in enumerate(fields):
        tag = message_class(**{name: 1.0}).SerializeToString()[:-8]
        tags.append(np.frombuffer(tag, np.uint8))
        layout += [(f"tag{i}", np.uint8, (len(tag),)), (f"value{i}", "<f8")]
    rows = np.empty(len(data), np.dtype(layout))
    for i, tag in enumerate(tags):
        rows[f"tag{i}"] = tag
        rows[f"value{i}"] = data[:, i]
    buf, size = rows.tobytes(), rows.dtype.itemsize
    return [buf[k : k + size] for k in range(0, len(buf), size)]


def road_glb(vertices: np.ndarray, triangles: np.ndarray) -> bytes:
    """The road mesh as a binary glTF (GLB) model for a Foxglove ``ModelPrimitive``.

    One embedded model instead of a ``TriangleListPrimitive`` of one ``Point3`` object per
    vertex (thousands on a sine or rough road; building them dominated the file's write
    time). glTF is y-up, so positions are stored as ``(x, z, -y)``, a rotation that keeps
    the triangles' winding; Foxglove's 3D panel turns glTF scenes back to z-up.

    Parameters
    ----------
    vertices : ndarray, shape (n, 3)
        World positions, z up [m] (:func:`viz.scene.road_mesh`).
    triangles : ndarray, shape (m, 3)
        Vertex indices, counter-clockwise seen from outside.

    Returns
    -------
    bytes
        The GLB file (float32 positions, uint32 indices, no materials: Foxglove colours it).
    """
    pos = np.ascontiguousarray(np.column_stack([vertices[:, 0], vertices[:, 2], -vertices[:, 1]]), np.float32)
    idx = np.ascontiguousarray(triangles, np.uint32).ravel()
    blob = pos.tobytes() + idx.tobytes()
    gltf = pygltflib.GLTF2(
        scene=0,
        scenes=[pygltflib.Scene(nodes=[0])],
        nodes=[pygltflib.Node(mesh=0, name="road")],
        meshes=[
            pygltflib.Mesh(primitives=[pygltflib.Primitive(attributes=pygltflib.Attributes(POSITION=0), indices=1)])
        ],
        accessors=[
            pygltflib.Accessor(
                bufferView=0,
                componentType=pygltflib.FLOAT,
                count=len(pos),
                type=pygltflib.VEC3,
                min=pos.min(axis=0).tolist(),
                max=pos.max(axis=0).tolist(),
            ),
            pygltflib.Accessor(
                bufferView=1, componentType=pygltflib.UNSIGNED_INT, count=len(idx), type=pygltflib.SCALAR
            ),
        ],
        bufferViews=[
            pygltflib.BufferView(buffer=0, byteOffset=0, byteLength=pos.nbytes, target=pygltflib.ARRAY_BUFFER),
            pygltflib.BufferView(
                buffer=0, byteOffset=pos.nbytes, byteLength=idx.nbytes, target=pygltflib.ELEMENT_ARRAY_BUFFER
            ),
        ],
        buffers=[pygltflib.Buffer(byteLength=len(blob))],
    )
    gltf.set_binary_blob(blob)
    return b"".join(gltf.save_to_bytes())


def _color(rgb: tuple[int, int, int], a: float = 1.0) -> Color:
    return Color(r=rgb[0] / 255, g=rgb[1] / 255, b=rgb[2] / 255, a=a)


def _stamp(ns: int) -> Timestamp:
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, q: Quaternion = _IDENTITY) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=q)


def _static_scene(result: RunResult, geom: CarGeometry, rig: RigGeometry | None = None) -> SceneUpdate:
    hx, hy, hz = geom.chassis_half_size_m
    chassis = CubePrimitive(pose=_pose(), size=Vector3(x=2 * hx, y=2 * hy, z=2 * hz), color=_color(CHASSIS_RGB))
    d = 2 * geom.wheel_radius_m
    wheel = CylinderPrimitive(
        pose=_pose(q=_AXLE_Y),
        size=Vector3(x=d, y=d, z=2 * geom.wheel_half_width_m),
        bottom_scale=1.0,
        top_scale=1.0,
        color=_color(WHEEL_RGB),
    )
    # Telescoping actuator: both parts are longer than half the rest gap, so they overlap
    # over the suspension's travel.
    gap = geom.chassis_rest_z_m - hz - geom.hub_rest_z_m
    tube_len, rod_len = 0.6 * gap, 0.8 * gap
    tube = CylinderPrimitive(
        pose=_pose(z=0.5 * tube_len),
        bottom_scale=1.0,
        top_scale=1.0,
        size=Vector3(x=2 * ACTUATOR_RADIUS_M, y=2 * ACTUATOR_RADIUS_M, z=tube_len),
        color=_color(ACTUATOR_RGB),
    )
    rod = CylinderPrimitive(
        pose=_pose(z=-hz - 0.5 * rod_len),
        bottom_scale=1.0,
        top_scale=1.0,
        size=Vector3(x=ACTUATOR_RADIUS_M, y=ACTUATOR_RADIUS_M, z=rod_len),
        color=_color(ACTUATOR_RGB),
    )
    t0 = _stamp(0)
    if rig is None:
        rx, rz = road_profile_of(result)
        verts, tris = road_mesh(rx, rz)
        road = ModelPrimitive(
            pose=_pose(),
            scale=Vector3(x=1.0, y=1.0, z=1.0),
            color=_color(ROAD_RGB),
            override_color=True,
            media_type="model/gltf-binary",
            data=road_glb(verts, tris),
        )
        ground = [SceneEntity(timestamp=t0, frame_id="world", id="road", frame_locked=True, models=[road])]
    else:  # a test-rig run: the rig's frame, platform and carriages instead of the road
        ground = rig_scene_entities(rig, t0)
    return SceneUpdate(
        entities=ground
        + [
            SceneEntity(timestamp=t0, frame_id="chassis", id="chassis", frame_locked=True, cubes=[chassis]),
            SceneEntity(timestamp=t0, frame_id="hub", id="wheel", frame_locked=True, cylinders=[wheel]),
            SceneEntity(timestamp=t0, frame_id="hub", id="actuator_tube", frame_locked=True, cylinders=[tube]),
            SceneEntity(timestamp=t0, frame_id="chassis", id="actuator_rod", frame_locked=True, cylinders=[rod]),
        ]
    )


def write_run_mcap(result: RunResult, path: str | Path, record: dict[str, Any] | None = None) -> Path:
    """Write a run's MCAP file atomically (zstd-compressed chunks with CRCs).

    Same parameters and return value as :func:`viz.rrd.write_run_rrd`, with ``path`` the
    destination ``.mcap`` and ``record`` stored as the ``run`` metadata.
    """
    record = record if record is not None else run_record_of(result)
    traj = result.trajectory
    geom = geometry_of(result)
    columns = traj.names
    fds = signals_descriptor(columns)
    Signals = _message_class(fds)
    fields = [field_name(c) for c in columns]
    payloads = signals_payloads(Signals, fields, np.column_stack([np.asarray(traj[c], float) for c in columns]))
    log_ns = np.round(np.asarray(traj["t_s"], float) * 1e9).astype(np.int64)
    poses = scene_poses(traj, geom)
    out = Path(path)
    with atomic_file(out) as tmp:
        # A private context, so concurrent writers (threads of a sweep) never share channels.
        ctx = foxglove.Context()
        writer = foxglove.open_mcap(
            str(tmp),
            allow_overwrite=True,
            context=ctx,
            writer_options=MCAPWriteOptions(compression=MCAPCompression.Lz4),
        )
        try:
            sig = foxglove.Channel(
                SIGNALS_TOPIC,
                schema=foxglove.Schema(name=SIGNALS_MESSAGE, encoding="protobuf", data=fds.SerializeToString()),
                message_encoding="protobuf",
                context=ctx,
                metadata={"columns": json.dumps(columns)},
            )
            tf = FrameTransformsChannel(TF_TOPIC, context=ctx)
            scene = SceneUpdateChannel(SCENE_TOPIC, context=ctx)
            writer.write_metadata("run", {"run_json": json.dumps(record)})
            writer.write_metadata("metrics", {k: repr(float(v)) for k, v in result.metrics.items()})
            rig = rig_geometry_of(result)
            rig_tf = None
            if rig is not None:  # a test-rig run: the car stays at x = 0, the platform moves
                rig_tf = rig_transforms(traj, rig, log_ns)
                poses = dataclasses.replace(poses, car_x_m=np.zeros_like(poses.car_x_m))
            scene.log(_static_scene(result, geom, rig), log_time=0)
            car_x, chassis_z, hub_z = (poses.car_x_m.tolist(), poses.chassis_z_m.tolist(), poses.hub_z_m.tolist())
            for k, (ns, payload) in enumerate(zip(log_ns.tolist(), payloads)):
                stamp = _stamp(ns)
                sig.log(payload, log_time=ns)
                tf.log(
                    FrameTransforms(
                        transforms=[
                            FrameTransform(
                                timestamp=stamp,
                                parent_frame_id="world",
                                child_frame_id="car",
                                translation=Vector3(x=car_x[k], y=0.0, z=0.0),
                                rotation=_IDENTITY,
                            ),
                            FrameTransform(
                                timestamp=stamp,
                                parent_frame_id="car",
                                child_frame_id="chassis",
                                translation=Vector3(x=0.0, y=0.0, z=chassis_z[k]),
                                rotation=_IDENTITY,
                            ),
                            FrameTransform(
                                timestamp=stamp,
                                parent_frame_id="car",
                                child_frame_id="hub",
                                translation=Vector3(x=0.0, y=0.0, z=hub_z[k]),
                                rotation=_IDENTITY,
                            ),
                        ]
                    ),
                    log_time=ns,
                )
                if rig_tf is not None:
                    tf.log(rig_tf[k], log_time=ns)
        finally:
            writer.close()
    return out


def foxglove_layout(columns: list[str]) -> str:
    """Foxglove layout JSON: 3D panel following the car, plots of heights, acceleration, forces.

    Parameters
    ----------
    columns : list of str
        The trajectory's columns (``ctrl.*`` ones get controller plots, see
        :func:`viz.scene.controller_columns`).
    """

    def plot(title: str, names: list[str]) -> fl.PlotPanel:
        series = [fl.PlotSeries(value=f"{SIGNALS_TOPIC}.{field_name(n)}", label=n) for n in names if n in columns]
        return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=series, show_legend=True))

    plots = [
        plot("Heights [m]", ["road_m", "z_s_m", "z_u_m"]),
        plot("Accelerations [m/s^2]", ["zdd_s_mps2", "zdd_u_mps2"]),
        plot("Forces [N]", ["force_cmd_N", "force_N", "tire_force_N"]),
    ]
    if "shaker_z_m" in columns:  # the test rig: does the shaker follow the road?
        plots.append(plot("Rig shaker [m]", ["road_m", "shaker_z_m"]))
    ctrl_forces, ctrl_others = controller_columns(columns)
    if ctrl_forces:
        plots.append(plot("Controller force [N]", ctrl_forces))
    if ctrl_others:
        plots.append(plot("Controller internals", ctrl_others))
    three = fl.ThreeDeePanel(title="Scene", config=fl.ThreeDeeConfig(follow_tf="car", follow_mode="follow-position"))
    content = fl.SplitContainer(
        direction="row",
        items=[
            fl.SplitItem(proportion=2, content=three),
            fl.SplitItem(
                proportion=3,
                content=fl.SplitContainer(direction="column", items=[fl.SplitItem(content=p) for p in plots]),
            ),
        ],
    )
    return fl.Layout(content=content).to_json()
