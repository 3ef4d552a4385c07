"""Building MuJoCo models from the MJCF templates and a :class:`~quartercar_mj.params.Vehicle`.

The MJCF files in ``mjcf/`` stay human-readable; every vehicle parameter is applied by
element name through :class:`mujoco.MjSpec`, never by per-vehicle copies of the XML.
A :class:`Plant` wraps the compiled model with named handles used by the stepping loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .errors import InputError
from .params import Vehicle

MJCF_DIR = Path(__file__).resolve().parent.parent / "mjcf"
IDEAL_SCENE = MJCF_DIR / "scene_ideal.xml"

# Elements the loop addresses by name; a user-supplied MJCF must provide them.
REQUIRED = {
    "joint": ("chassis_z", "hub_z"),
    "tendon": ("suspension",),
    "actuator": ("actuator",),
    "sensor": ("z_s", "zd_s", "chassis_acc", "z_u", "zd_u", "force"),
}

# Order of :meth:`Plant.measure`.
MEASURED = ("z_s_m", "zd_s_mps", "zdd_s_mps2", "z_u_m", "zd_u_mps", "zdd_u_mps2", "force_N")


def load_spec(path: str | Path) -> mujoco.MjSpec:
    """Parse an MJCF file into an :class:`mujoco.MjSpec`.

    Raises
    ------
    InputError
        Missing file, or MuJoCo's parser rejects it (its first message line is kept).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"MJCF file {str(p)!r} does not exist")
    if p.suffix.lower() != ".xml":
        raise InputError(f"MJCF file {str(p)!r} must be an .xml file")
    try:
        return mujoco.MjSpec.from_file(str(p))
    except Exception as exc:  # MuJoCo raises ValueError with a multi-line parser message
        first = " ".join(line.strip() for line in str(exc).splitlines() if line.strip()) or type(exc).__name__
        raise InputError(f"MJCF file {str(p)!r} is malformed: {first}") from None


def _check_required(spec: mujoco.MjSpec, path: str) -> None:
    finders = {"joint": spec.joint, "tendon": spec.tendon, "actuator": spec.actuator, "sensor": spec.sensor}
    for kind, names in REQUIRED.items():
        for name in names:
            if finders[kind](name) is None:
                raise InputError(f"MJCF file {path!r} lacks the {kind} named {name!r}")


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
class Plant:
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
    # The loop calls set_road before every physics step, and the road is an input (not
    # geometry), so any road prescribed in time can be replayed (identification runs).
    per_step_update = True
    road_input = True
    n_record = len(MEASURED)

    def __post_init__(self) -> None:
        m = self.model
        hub = m.joint("hub_z")
        self._hub_qpos = int(hub.qposadr[0])
        self._hub_dof = int(hub.dofadr[0])
        self._act = int(m.actuator("actuator").id)
        acc = m.sensor("chassis_acc").adr[0]
        hub_acc = m.sensor("hub_acc").adr[0] if _has_sensor(m, "hub_acc") else None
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

    @property
    def physics_dt_s(self) -> float:
        return float(self.model.opt.timestep)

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


def compile_spec(spec: mujoco.MjSpec, path: str | Path) -> mujoco.MjModel:
    """Compile an edited spec; MuJoCo's compiler errors become an :class:`InputError`."""
    try:
        return spec.compile()
    except Exception as exc:
        raise InputError(f"MJCF file {str(path)!r} does not compile: {str(exc).strip().splitlines()[0]}") from None


def _has_sensor(m: mujoco.MjModel, name: str) -> bool:
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name) >= 0


def build_ideal(veh: Vehicle, physics_dt_s: float = 1e-3, mjcf_path: str | Path | None = None) -> Plant:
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
    Plant
        Reset to static equilibrium.
    """
    path = Path(mjcf_path) if mjcf_path is not None else IDEAL_SCENE
    spec = load_spec(path)
    _check_required(spec, str(path))
    apply_vehicle(spec, veh, physics_dt_s)
    model = compile_spec(spec, path)
    if model.opt.gravity.any():
        raise InputError(f"MJCF file {str(path)!r}: the idealized model must have gravity off (report section 6)")
    plant = Plant(model=model, data=mujoco.MjData(model), spec=spec, vehicle=veh)
    plant.reset()
    return plant
