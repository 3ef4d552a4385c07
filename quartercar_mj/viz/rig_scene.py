"""The test rig in the logs' 3D scene: frame, road-shaker platform and carriages.

A rig run (``RunSpec(plant="rig")``) draws the car's parts as usual (chassis, wheel,
hub, actuator, see :mod:`viz.scene`), standing still at ``x = 0``, plus what this module
reads from the run's compiled MJCF (``quartercar_mj/mjcf/rig.xml`` after the MjSpec edits): the static
frame (base, columns, crosshead: the geoms of body ``frame``), the shaker platform
moving with ``shaker_z_m``, the unsprung carriage's crossbar and mass stack, and the
sprung carriage's stack. There is no road ribbon: the shaker plays the road.

Everything is read from the finished run; nothing feeds back into the simulation.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

# Colour of geoms without an rgba of their own (the frame's class default) [RGB 0-255].
FRAME_RGB = (140, 145, 153)
# Geoms drawn per moving body, besides the car's own parts.
PLATFORM_GEOM = "shaker_platform"
HUB_GEOMS = ("hub_carriage", "hub_stack")
CHASSIS_GEOMS = ("chassis_stack",)


@dataclass(frozen=True)
class Box:
    """A box geom: centre [m] (in its body's frame), half extents [m], colour (RGB)."""

    name: str
    center_m: tuple[float, float, float]
    half_m: tuple[float, float, float]
    rgb: tuple[int, int, int]


@dataclass(frozen=True)
class RigGeometry:
    """Drawn parts of the rig.

    Attributes
    ----------
    frame : tuple of Box
        World-fixed.
    platform : Box
        Relative to the shaker body, whose rest height is ``platform_rest_z_m`` [m].
    hub_parts, chassis_parts : tuple of Box
        Relative to the hub and chassis bodies.
    """

    frame: tuple[Box, ...]
    platform: Box
    platform_rest_z_m: float
    hub_parts: tuple[Box, ...]
    chassis_parts: tuple[Box, ...]


def _vec(text: str | None, default: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split()) if text else default


def _box(geom: ET.Element) -> Box:
    rgba = geom.get("rgba")
    rgb = tuple(int(round(255 * float(c))) for c in rgba.split()[:3]) if rgba else FRAME_RGB
    return Box(
        name=geom.get("name", ""),
        center_m=_vec(geom.get("pos"), (0.0, 0.0, 0.0)),  # type: ignore[arg-type]
        half_m=_vec(geom.get("size"), (0.1, 0.1, 0.1)),
        rgb=rgb,
    )  # type: ignore[arg-type]


def rig_geometry(model_xml: str) -> RigGeometry | None:
    """Read the rig's drawn parts from a compiled MJCF; None if it has no ``shaker`` body."""
    root = ET.fromstring(model_xml)
    shaker = root.find(".//body[@name='shaker']")
    if shaker is None:
        return None

    def named(body: str, names: tuple[str, ...]) -> tuple[Box, ...]:
        return tuple(_box(g) for g in root.findall(f".//body[@name='{body}']/geom") if g.get("name") in names)

    frame = tuple(_box(g) for g in root.findall(".//body[@name='frame']/geom"))
    platform = shaker.find(f"geom[@name='{PLATFORM_GEOM}']")
    if platform is None:
        raise ValueError(f"the rig model has no geom named {PLATFORM_GEOM!r}")
    return RigGeometry(
        frame=frame,
        platform=_box(platform),
        platform_rest_z_m=_vec(shaker.get("pos"), (0.0, 0.0, 0.0))[2],
        hub_parts=named("hub", HUB_GEOMS),
        chassis_parts=named("chassis", CHASSIS_GEOMS),
    )


def rig_geometry_of(result) -> RigGeometry | None:
    """:func:`rig_geometry` of a ``RunResult`` (None for a quarter-car run)."""
    if getattr(result.spec, "plant", "car") != "rig":
        return None
    return rig_geometry(result.model_xml)


def platform_z_m(traj, rig: RigGeometry) -> np.ndarray:
    """Absolute height of the shaker body origin per tick [m], shape (n_ticks,)."""
    return rig.platform_rest_z_m + np.asarray(traj["shaker_z_m"], float)


def log_rig_rrd(rec, traj, rig: RigGeometry, time) -> None:
    """Log the rig's parts into a Rerun recording (``/world/rig/...`` and the carriages).

    Parameters
    ----------
    rec : rerun.RecordingStream
    traj : Trajectory
    rig : RigGeometry
    time : rerun.TimeColumn
        The run's ``sim_time`` column.
    """
    import rerun as rr

    def boxes(parts: tuple[Box, ...]) -> rr.Boxes3D:
        return rr.Boxes3D(
            centers=[b.center_m for b in parts],
            half_sizes=[b.half_m for b in parts],
            colors=[b.rgb for b in parts],
            fill_mode="solid",
        )

    rec.log("/world/rig/frame", boxes(rig.frame), static=True)
    rec.log("/world/rig/shaker/platform", boxes((rig.platform,)), static=True)
    z = platform_z_m(traj, rig)
    zeros = np.zeros_like(z)
    rec.send_columns(
        "/world/rig/shaker",
        indexes=[time],
        columns=rr.Transform3D.columns(translation=np.column_stack([zeros, zeros, z])),
    )
    if rig.hub_parts:
        rec.log("/world/car/hub/carriage", boxes(rig.hub_parts), static=True)
    if rig.chassis_parts:
        rec.log("/world/car/chassis/stack", boxes(rig.chassis_parts), static=True)


def rig_scene_entities(rig: RigGeometry, timestamp) -> list:
    """Foxglove scene entities of the rig, frame-locked: ``frame`` (world), ``platform``
    (frame ``shaker``), ``hub_carriage`` (``hub``), ``chassis_stack`` (``chassis``)."""
    from foxglove.messages import Color, CubePrimitive, Pose, Quaternion, SceneEntity, Vector3

    def cubes(parts: tuple[Box, ...]) -> list:
        return [
            CubePrimitive(
                pose=Pose(
                    position=Vector3(x=b.center_m[0], y=b.center_m[1], z=b.center_m[2]),
                    orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                ),
                size=Vector3(x=2 * b.half_m[0], y=2 * b.half_m[1], z=2 * b.half_m[2]),
                color=Color(r=b.rgb[0] / 255, g=b.rgb[1] / 255, b=b.rgb[2] / 255, a=1.0),
            )
            for b in parts
        ]

    parts = (
        ("world", "frame", rig.frame),
        ("shaker", "platform", (rig.platform,)),
        ("hub", "hub_carriage", rig.hub_parts),
        ("chassis", "chassis_stack", rig.chassis_parts),
    )
    return [
        SceneEntity(timestamp=timestamp, frame_id=frame, id=name, frame_locked=True, cubes=cubes(boxes))
        for frame, name, boxes in parts
        if boxes
    ]


def rig_transforms(traj, rig: RigGeometry, log_ns: np.ndarray) -> list:
    """Per-tick ``foxglove.FrameTransforms`` of the shaker frame (parent ``car``)."""
    from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3

    identity = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    return [
        FrameTransforms(
            transforms=[
                FrameTransform(
                    timestamp=Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000),
                    parent_frame_id="car",
                    child_frame_id="shaker",
                    translation=Vector3(x=0.0, y=0.0, z=z),
                    rotation=identity,
                )
            ]
        )
        for ns, z in zip(log_ns.tolist(), platform_z_m(traj, rig).tolist())
    ]
