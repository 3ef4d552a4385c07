"""The idealized quarter car (report section 3): a point-follower tire on a road prescribed in time.

The MJCF files in ``mjcf/`` stay human-readable; every vehicle parameter is applied by
element name through :class:`mujoco.MjSpec`, never by per-vehicle copies of the XML.
An :class:`IdealPlant` wraps the compiled model with named handles used by the stepping loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ..errors import InputError
from ..params import Vehicle
from .base import Plant
from .mjcf import MJCF_DIR, check_required, compile_spec, has_sensor, load_spec

IDEAL_SCENE = MJCF_DIR / "scene_ideal.xml"


# Order of :meth:`Plant.measure`.
MEASURED = ("z_s_m", "zd_s_mps", "zdd_s_mps2", "z_u_m", "zd_u_mps", "zdd_u_mps2", "force_N")


def apply_vehicle(spec: mujoco.MjSpec, veh: Vehicle, physics_dt_s: float) -> None:
    """Write the vehicle's parameters into the named elements of an idealized-model spec."""
    spec.option.timestep = physics_dt_s
    spec.body("chassis").mass = veh.sprung_mass_kg
    spec.body("hub").mass = veh.unsprung_mass_kg
    susp = spec.tendon("suspension")
    susp.stiffness = [veh.k_s_Npm, 0.0, 0.0]
    susp.damping = [veh.c_s_Nspm, 0.0, 0.0]
    hub = spec.joint("hub_z")
    # The point-follower tire: a joint spring whose reference (qpos_spring) is the road height.
    hub.stiffness = [veh.k_u_Npm, 0.0, 0.0]
    hub.damping = [veh.c_u_Nspm, 0.0, 0.0]
    act = spec.actuator("actuator")
    act.ctrlrange = [-veh.actuator_limit_N, veh.actuator_limit_N]
    act.forcerange = [-veh.actuator_limit_N, veh.actuator_limit_N]
    wheel = spec.geom("wheel")
    if wheel is not None:
        wheel.size[0] = veh.wheel_radius_m
        spec.body("hub").pos = [0.0, 0.0, veh.wheel_radius_m]
        spec.body("chassis").pos = [0.0, 0.0, 2 * veh.wheel_radius_m + 0.35]


@dataclass
class IdealPlant(Plant):
    """A compiled idealized quarter car with named handles for the stepping loop.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    spec : mujoco.MjSpec
        The edited spec (``spec.to_xml()`` is recorded with each run).
    vehicle : Vehicle
    tire : str
        ``"ideal"``.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    spec: mujoco.MjSpec
    vehicle: Vehicle
    tire: str = "ideal"
    # The road is an input (not geometry), set before every physics step, so any road
    # prescribed in time can be replayed (identification runs).
    n_record = len(MEASURED)

    def __post_init__(self) -> None:
        m = self.model
        hub = m.joint("hub_z")
        self._hub_qpos = int(hub.qposadr[0])
        self._hub_dof = int(hub.dofadr[0])
        self._act = int(m.actuator("actuator").id)
        acc = m.sensor("chassis_acc").adr[0]
        hub_acc = m.sensor("hub_acc").adr[0] if has_sensor(m, "hub_acc") else None
        idx = [
            m.sensor("z_s").adr[0],
            m.sensor("zd_s").adr[0],
            acc + 2,
            m.sensor("z_u").adr[0],
            m.sensor("zd_u").adr[0],
            (hub_acc + 2) if hub_acc is not None else acc + 2,
            m.sensor("force").adr[0],
        ]
        self._sensor_idx = np.array(idx, dtype=int)
        self._has_hub_acc = hub_acc is not None
        self._cu = self.vehicle.c_u_Nspm

    def reset(self) -> None:
        """Back to static equilibrium (all displacements zero) on a road at height 0."""
        mujoco.mj_resetData(self.model, self.data)
        self.model.qpos_spring[self._hub_qpos] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def set_road(self, z_r_m: float, zd_r_mps: float) -> None:
        """Prescribe the road under the tire for the next physics step.

        The tire spring pulls toward ``z_r`` (its spring reference); tire damping acts on
        ``zd_u - zd_r``, whose road part enters as an applied force ``c_u zd_r``.
        """
        self.model.qpos_spring[self._hub_qpos] = z_r_m
        if self._cu:
            self.data.qfrc_applied[self._hub_dof] = self._cu * zd_r_mps

    def set_force(self, force_N: float) -> None:
        self.data.ctrl[self._act] = force_N

    def measure(self) -> np.ndarray:
        """Sensor readings in :data:`MEASURED` order, shape (7,)."""
        out = self.data.sensordata[self._sensor_idx]
        if not self._has_hub_acc:
            out[5] = np.nan
        return out

    def tire_force_N(
        self,
        z_r_m: float | np.ndarray,
        zd_r_mps: float | np.ndarray,
        z_u_m: float | np.ndarray,
        zd_u_mps: float | np.ndarray,
    ) -> np.ndarray:
        """Total tire load [N], compression positive: static load plus the spring/damper force.

        The idealized tire is bilateral (it can pull); a negative value marks where a real
        tire would have lost contact.
        """
        v = self.vehicle
        return (
            v.static_tire_load_N
            + v.k_u_Npm * (np.asarray(z_r_m) - z_u_m)
            + v.c_u_Nspm * (np.asarray(zd_r_mps) - zd_u_mps)
        )

    def tire_columns(self, rec: np.ndarray, road_m: np.ndarray, road_rate_mps: np.ndarray) -> dict[str, np.ndarray]:
        """Trajectory columns of the tire from the recorded measurements ``rec`` (n, 7).

        ``liftoff`` is 1 where the bilateral spring pulls (load <= 0): where a real tire
        would have left the road.
        """
        force = self.tire_force_N(road_m, road_rate_mps, rec[:, 3], rec[:, 4])
        return {"tire_force_N": force, "liftoff": (force <= 0.0).astype(float)}


def build_ideal(veh: Vehicle, physics_dt_s: float = 1e-3, mjcf_path: str | Path | None = None) -> IdealPlant:
    """Build the idealized (point-follower tire) quarter car for a vehicle.

    Parameters
    ----------
    veh : Vehicle
    physics_dt_s : float
        MuJoCo time step [s].
    mjcf_path : path, optional
        Scene or model file to use instead of ``mjcf/scene_ideal.xml``; it must name the
        elements in :data:`REQUIRED`.

    Returns
    -------
    IdealPlant
        Reset to static equilibrium.
    """
    path = Path(mjcf_path) if mjcf_path is not None else IDEAL_SCENE
    spec = load_spec(path)
    check_required(spec, str(path))
    apply_vehicle(spec, veh, physics_dt_s)
    model = compile_spec(spec, path)
    if model.opt.gravity.any():
        raise InputError(f"MJCF file {str(path)!r}: the idealized model must have gravity off (report section 6)")
    plant = IdealPlant(model=model, data=mujoco.MjData(model), spec=spec, vehicle=veh)
    plant.reset()
    return plant
