"""What both log formats draw: the quarter car's geometry and the signal hierarchy.

Everything here is read from a finished run (its compiled model XML, its spec and its
trajectory); nothing feeds back into the simulation.

World frame: x forward (the car drives along +x at ``speed_mps``), z up, y to the
car's left. Heights are from static equilibrium, so the road at ``x = 0`` is ``z = 0``
and the wheel touches it with the hub ``wheel_radius_m`` above it.
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

# Road ribbon half-width and the depth of its front face [m].
ROAD_HALF_WIDTH_M = 0.6
ROAD_BASE_DEPTH_M = 0.25
# Road sampling step for the drawn profile [m]: fine enough that a curb looks sharp.
ROAD_STEP_M = 0.02
# Thinning tolerance of the drawn road profile [m].
ROAD_TOLERANCE_M = 3e-3
# Road drawn before the start and past the end of the run [m].
ROAD_MARGIN_M = 3.0

# Entity group of each core trajectory column (the plots of the default layout).
SIGNAL_GROUPS = {
    "x_m": "position",
    "road_m": "heights",
    "z_s_m": "heights",
    "z_u_m": "heights",
    "zd_s_mps": "velocities",
    "zd_u_mps": "velocities",
    "zdd_s_mps2": "accelerations",
    "zdd_u_mps2": "accelerations",
    "susp_defl_m": "deflections",
    "tire_defl_m": "deflections",
    "force_cmd_N": "forces",
    "force_N": "forces",
    "tire_force_N": "forces",
    "speed_mps": "position",
    "liftoff": "contact",
    "n_contacts": "contact",
    # The test rig: its road shaker and the per-physics-step peaks its validation checks.
    "shaker_z_m": "rig",
    "shaker_zd_mps": "rig",
    "shaker_zdd_mps2": "rig",
    "shaker_force_N": "rig",
    "peak_shaker_zd_mps": "rig",
    "peak_shaker_zdd_mps2": "rig",
    "peak_shaker_force_N": "rig",
    "peak_actuator_rate_mps": "rig",
}
# Columns that index the data rather than being signals.
TIME_COLUMN = "t_s"
CTRL_PREFIX = "ctrl."


@dataclass(frozen=True)
class CarGeometry:
    """Sizes and rest positions of the drawn parts [m].

    Attributes
    ----------
    wheel_radius_m, wheel_half_width_m : float
    chassis_half_size_m : tuple of 3 float
        Half extents of the chassis box (x, y, z).
    chassis_rest_z_m, hub_rest_z_m : float
        Heights of the chassis and hub body origins at static equilibrium.
    """

    wheel_radius_m: float
    wheel_half_width_m: float
    chassis_half_size_m: tuple[float, float, float]
    chassis_rest_z_m: float
    hub_rest_z_m: float


def _floats(text: str | None, n: int, default: tuple[float, ...]) -> tuple[float, ...]:
    if not text:
        return default
    vals = tuple(float(v) for v in text.split())
    return vals[:n] if len(vals) >= n else default


def car_geometry(model_xml: str, wheel_radius_m: float) -> CarGeometry:
    """Read the drawn sizes from a run's compiled MJCF (bodies ``chassis``/``hub``).

    Parameters
    ----------
    model_xml : str
        ``RunResult.model_xml``.
    wheel_radius_m : float
        The vehicle's wheel radius, used if the model has no ``wheel`` geom.
    """
    root = ET.fromstring(model_xml)
    chassis = root.find(".//body[@name='chassis']")
    hub = root.find(".//body[@name='hub']")
    radius, half_width = wheel_radius_m, 0.1
    wheel = root.find(".//geom[@name='wheel']")
    if wheel is not None and wheel.get("type") in ("cylinder", "ellipsoid", "sphere"):
        radius, half_width = _floats(wheel.get("size"), 2, (wheel_radius_m, 0.1))
    box = root.find(".//body[@name='chassis']/geom[@type='box']")
    half = _floats(box.get("size") if box is not None else None, 3, (0.35, 0.25, 0.08))
    hub_z = _floats(hub.get("pos") if hub is not None else None, 3, (0.0, 0.0, radius))[2]
    chassis_z = _floats(chassis.get("pos") if chassis is not None else None, 3, (0.0, 0.0, 2 * radius + 0.35))[2]
    return CarGeometry(
        wheel_radius_m=radius,
        wheel_half_width_m=half_width,
        chassis_half_size_m=(half[0], half[1], half[2]),
        chassis_rest_z_m=chassis_z,
        hub_rest_z_m=hub_z,
    )


def geometry_of(result) -> CarGeometry:
    """:func:`car_geometry` of a ``RunResult``."""
    return car_geometry(result.model_xml, result.spec.vehicle.wheel_radius_m)


def run_record_of(result) -> dict:
    """The run record (``run.json`` content) of a ``RunResult``."""
    from quartercar_mj.record import run_record

    return run_record(result)


def _simplify(x: np.ndarray, z: np.ndarray, tol_m: float) -> np.ndarray:
    """Mask of polyline vertices to keep: repeatedly drop every other interior vertex that
    lies within ``tol_m`` of the chord between its kept neighbours (vectorized passes)."""
    keep = np.ones(len(x), bool)
    while True:
        idx = np.flatnonzero(keep)
        k = (len(idx) - 1) // 2
        if k < 1:
            return keep
        lo, mid, hi = idx[0 : 2 * k : 2], idx[1 : 2 * k : 2], idx[2 : 2 * k + 1 : 2]
        w = (x[mid] - x[lo]) / (x[hi] - x[lo])
        drop = mid[np.abs(z[mid] - (z[lo] + w * (z[hi] - z[lo]))) <= tol_m]
        if not drop.size:
            return keep
        keep[drop] = False


def road_profile(road, x_start_m: float, x_end_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Road heights sampled every :data:`ROAD_STEP_M` for drawing, then thinned.

    Vertices within :data:`ROAD_TOLERANCE_M` of the line through their neighbours are
    dropped (a curb keeps only its corners; a rough road most of its points).

    Parameters
    ----------
    road : quartercar_mj.roads.Road
    x_start_m, x_end_m : float
        Distance range to draw [m] (clipped to the road's length).

    Returns
    -------
    x_m, z_m : ndarray, shape (n,)
        Polyline vertices [m]; a step shows as two vertices one sample apart.
    """
    x_end_m = min(x_end_m, road.length_m)
    x_start_m = max(x_start_m, 0.0) if math.isfinite(road.length_m) else x_start_m
    n = max(2, int(math.ceil((x_end_m - x_start_m) / ROAD_STEP_M)) + 1)
    x = np.linspace(x_start_m, x_end_m, n)
    z = np.asarray(road.height_m(x), float)
    keep = _simplify(x, z, ROAD_TOLERANCE_M)
    return x[keep], z[keep]


@functools.lru_cache(maxsize=8)
def _road_of(road_spec, seed: int, x_start_m: float, x_end_m: float) -> tuple[np.ndarray, np.ndarray]:
    return road_profile(road_spec.build(seed), x_start_m, x_end_m)


def road_profile_of(result) -> tuple[np.ndarray, np.ndarray]:
    """:func:`road_profile` of a run's road over its distance plus :data:`ROAD_MARGIN_M`.

    Cached, so the two log writers build a (random) road only once per run.
    """
    x = np.asarray(result.trajectory["x_m"], float)
    spec = result.spec
    return _road_of(spec.road, spec.seed, float(x.min()) - ROAD_MARGIN_M, float(x.max()) + ROAD_MARGIN_M)


def road_mesh(x_m: np.ndarray, z_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A road ribbon with a front face down to a base, as a triangle mesh.

    Returns
    -------
    vertices : ndarray, shape (3 n, 3)
        For each profile point: left top, right top, right base [m].
    triangles : ndarray, shape (4 (n - 1), 3)
        Vertex indices of the top surface and the front (-y) face.
    """
    n = len(x_m)
    base = float(np.min(z_m)) - ROAD_BASE_DEPTH_M
    verts = np.empty((n, 3, 3))
    verts[:, :, 0] = x_m[:, None]
    verts[:, 0, 1], verts[:, 1, 1], verts[:, 2, 1] = ROAD_HALF_WIDTH_M, -ROAD_HALF_WIDTH_M, -ROAD_HALF_WIDTH_M
    verts[:, 0, 2], verts[:, 1, 2], verts[:, 2, 2] = z_m, z_m, base
    i = 3 * np.arange(n - 1)[:, None]
    left, right, low = i, i + 1, i + 2
    tris = np.concatenate(
        [
            np.hstack([left, right, left + 3]),
            np.hstack([right, right + 3, left + 3]),
            np.hstack([right, low, right + 3]),
            np.hstack([low, low + 3, right + 3]),
        ]
    )
    return verts.reshape(-1, 3), tris.astype(np.uint32)


def signal_entity(name: str) -> str:
    """Entity path of a trajectory column, e.g. ``/signals/heights/z_s_m``.

    ``ctrl.<name>`` columns go under ``/signals/ctrl/<name>``; columns this module does
    not know (e.g. from another tire model) under ``/signals/other/<name>``.
    """
    if name.startswith(CTRL_PREFIX):
        return f"/signals/ctrl/{name[len(CTRL_PREFIX) :]}"
    return f"/signals/{SIGNAL_GROUPS.get(name, 'other')}/{name}"


def controller_columns(names: list[str]) -> tuple[list[str], list[str]]:
    """The controller's plots: forces [N] and other internals.

    Returns
    -------
    forces : list of str
        Commanded and applied force plus every ``ctrl.*_N`` column (e.g. the preview
        feedforward); empty when the controller logs no internals.
    others : list of str
        The remaining ``ctrl.*`` columns (e.g. GPC's identification phase).
    """
    ctrl = [n for n in names if n.startswith(CTRL_PREFIX)]
    if not ctrl:
        return [], []
    forces = [n for n in ("force_cmd_N", "force_N") if n in names] + [n for n in ctrl if n.endswith("_N")]
    return forces, [n for n in ctrl if not n.endswith("_N")]


def signal_columns(names: list[str]) -> list[str]:
    """Trajectory columns that are logged as signals (all but the time column)."""
    return [n for n in names if n != TIME_COLUMN]


@dataclass(frozen=True)
class ScenePoses:
    """Per-tick poses of the moving parts, shape (n_ticks,) each [m].

    ``car_x_m`` moves the whole car along the road; ``chassis_z_m`` and ``hub_z_m`` are
    absolute heights of the body origins; the actuator runs from the hub centre up to
    the chassis' underside.
    """

    car_x_m: np.ndarray
    chassis_z_m: np.ndarray
    hub_z_m: np.ndarray
    actuator_bottom_z_m: np.ndarray
    actuator_top_z_m: np.ndarray


def scene_poses(traj, geom: CarGeometry) -> ScenePoses:
    """Poses of chassis, hub and actuator from a trajectory's ``x_m, z_s_m, z_u_m``."""
    chassis = geom.chassis_rest_z_m + np.asarray(traj["z_s_m"], float)
    hub = geom.hub_rest_z_m + np.asarray(traj["z_u_m"], float)
    return ScenePoses(
        car_x_m=np.asarray(traj["x_m"], float),
        chassis_z_m=chassis,
        hub_z_m=hub,
        actuator_bottom_z_m=hub,
        actuator_top_z_m=chassis - geom.chassis_half_size_m[2],
    )
