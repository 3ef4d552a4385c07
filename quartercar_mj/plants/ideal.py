"""The idealized quarter car (report section 3): a point-follower tire on a road prescribed in time.

The MJCF files in ``quartercar_mj/mjcf/`` stay human-readable; every vehicle parameter is applied by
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
from ..spec import PlantOptions, SemiActiveDamper
from .actuation import apply_actuation, damping_command
from .base import CompiledIO, Plant, RoadProgram
from .mjcf import MJCF_DIR, check_required, compile_spec, has_sensor, load_spec

IDEAL_SCENE = MJCF_DIR / "scene_ideal.xml"
# The idealized tire's elements besides the common ones: the road slide and the tire
# spring/damper between it and the hub.
IDEAL_REQUIRED = (("joint", "road_z"), ("tendon", "tire"))
# The bump stop's constraint reference (time constant [s], damping ratio): a stiff stop,
# as the rig's end stops (its stiffness about ``m (2 pi / 0.004 s)^2``; critically damped).
BUMP_STOP_SOLREF = (0.004, 1.0)
# Upper end of a unilateral tire spring's dead band [m]: a tendon spring with a two-value
# springlength ``[L0, L1]`` pulls nothing between them, so ``[static deflection, this]``
# makes the spring push only (no hub rises 1 km above the road).
UNILATERAL_DEAD_BAND_M = 1e3
# The actuator that holds the static tire load of a unilateral tire in a model without
# gravity (see apply_vehicle).
STATIC_LOAD_ACTUATOR = "tire_static_load"


# Order of :meth:`Plant.measure`.
MEASURED = ("z_s_m", "zd_s_mps", "zdd_s_mps2", "z_u_m", "zd_u_mps", "zdd_u_mps2", "force_N")


def apply_vehicle(
    spec: mujoco.MjSpec, veh: Vehicle, physics_dt_s: float, bump_stop: bool = False, tire_spring: str = "bilateral"
) -> None:
    """Write the vehicle's parameters into the named elements of an idealized-model spec.

    ``bump_stop``: limit the suspension tendon (length ``z_s - z_u``) to
    ``+-veh.suspension_stroke_m`` with a stiff, critically damped constraint
    (:data:`BUMP_STOP_SOLREF`): the car's end stop beyond its stated stroke.

    ``tire_spring="unilateral"``: the tire leaves the road where its load would go
    negative. Without gravity the model's forces are those about the static equilibrium:
    the tire's is ``-k_u (z_u - z_r)`` while on the road and ``-F_static`` (the static load
    it no longer carries) off it, i.e. ``k_u max(d0 - L, 0) - F_static`` with ``L = z_u -
    z_r`` and ``d0 = F_static / k_u``: the tendon's spring gets the dead band
    ``springlength = [d0, UNILATERAL_DEAD_BAND_M]`` (pushes only, the total tire load) and an
    actuator of constant force ``-F_static`` on the tendon (:data:`STATIC_LOAD_ACTUATOR`,
    a bias without gain). A tire damper would act off the road too: refused (``c_u > 0``).
    """
    spec.option.timestep = physics_dt_s
    spec.body("chassis").mass = veh.sprung_mass_kg
    spec.body("hub").mass = veh.unsprung_mass_kg
    susp = spec.tendon("suspension")
    susp.stiffness = [veh.k_s_Npm, 0.0, 0.0]
    susp.damping = [veh.c_s_Nspm, 0.0, 0.0]
    if bump_stop:
        susp.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        susp.range = [-veh.suspension_stroke_m, veh.suspension_stroke_m]
        susp.solref_limit = list(BUMP_STOP_SOLREF)
    # The point-follower tire: a spring and damper between the hub and the road slide.
    tire = spec.tendon("tire")
    tire.stiffness = [veh.k_u_Npm, 0.0, 0.0]
    tire.damping = [veh.c_u_Nspm, 0.0, 0.0]
    if tire_spring == "unilateral":
        if veh.c_u_Nspm > 0:
            raise InputError(f"a unilateral tire needs c_u_Nspm = 0 (the {veh.name} vehicle's: {veh.c_u_Nspm:g})")
        d0 = veh.static_tire_load_N / veh.k_u_Npm
        tire.springlength = [d0, UNILATERAL_DEAD_BAND_M]
        hold = spec.add_actuator()
        hold.name = STATIC_LOAD_ACTUATOR
        hold.trntype = mujoco.mjtTrn.mjTRN_TENDON
        hold.target = "tire"
        hold.gainprm[0] = 0.0
        hold.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        hold.biasprm[0] = -veh.static_tire_load_N
    elif tire_spring != "bilateral":
        raise InputError(f"unknown tire_spring {tire_spring!r}; choose from bilateral, unilateral")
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
    tire_spring : str
        ``"bilateral"`` or ``"unilateral"`` (see :func:`apply_vehicle`).
    damper : SemiActiveDamper, optional
        The semi-active damper in place of the force actuator: :meth:`set_force` then sets
        its clipped-optimal damping (:func:`~quartercar_mj.plants.actuation.damping_command`).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    spec: mujoco.MjSpec
    vehicle: Vehicle
    tire: str = "ideal"
    tire_spring: str = "bilateral"
    damper: SemiActiveDamper | None = None
    # The road is an input (not geometry): a slide the loop moves, so any road prescribed
    # in time can be replayed (identification runs).
    integrates_road = True
    n_record = len(MEASURED)

    def __post_init__(self) -> None:
        m = self.model
        road = m.joint("road_z")
        self._road_qpos = int(road.qposadr[0])
        self._road_dof = int(road.dofadr[0])
        # The slide's entry of the (diagonal) mass matrix: its body's mass plus armature.
        self._road_inertia = float(m.dof_armature[self._road_dof] + m.body_mass[m.jnt_bodyid[road.id]])
        # The tire tendon's damping and its direction in joint space (length z_u - z_r).
        tire = m.tendon("tire").id
        self._tire_damping = float(m.tendon_damping[tire])
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        self._tire_dir = np.zeros(m.nv)
        row = slice(m.ten_J_rowadr[tire], m.ten_J_rowadr[tire] + m.ten_J_rownnz[tire])
        self._tire_dir[m.ten_J_colind[row]] = d.ten_J[row]  # ten_J is stored sparse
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
        # Views into the data, taken once (each attribute access builds a new one; the
        # data object lives as long as the plant and mj_resetData keeps its buffers).
        self._sensordata = self.data.sensordata
        self._ctrl = self.data.ctrl

    def reset(self) -> None:
        """Back to static equilibrium (all displacements zero) on a road at height 0."""
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)

    def set_road(self, z_r_m: float, zd_r_mps: float, zdd_r_mps2: float = 0.0) -> None:
        """Move the road slide along the step's parabola (:meth:`Plant.set_road`).

        Sets the slide's height and rate at the step's start and holds its acceleration
        as an applied force (its inertia times the curvature); the slide's huge armature
        keeps the tire force from changing its motion, so MuJoCo moves the road exactly
        along the parabola (along a line over the whole tick when the loop steps a
        straight tick at once). The tire spring and damper act on ``z_u - z_r`` and
        ``zd_u - zd_r``.
        """
        d, h = self.data, self.model.opt.timestep
        d.qpos[self._road_qpos] = z_r_m - 0.5 * h * zd_r_mps + h * h / 12.0 * zdd_r_mps2
        d.qvel[self._road_dof] = zd_r_mps - 0.5 * h * zdd_r_mps2
        d.qfrc_applied[self._road_dof] = self._road_inertia * zdd_r_mps2

    def road_program(self, z_step_m: np.ndarray, zd_step_mps: np.ndarray, zdd_step_mps2: np.ndarray) -> RoadProgram:
        """:meth:`set_road`'s writes for every step at once (the same expressions, elementwise)."""
        d, h = self.data, float(self.model.opt.timestep)
        z, zd, zdd = (np.asarray(a, float) for a in (z_step_m, zd_step_mps, zdd_step_mps2))
        qpos = z - 0.5 * h * zd + h * h / 12.0 * zdd
        qvel = zd - 0.5 * h * zdd
        qfrc = self._road_inertia * zdd
        return RoadProgram(
            ((d.qpos, self._road_qpos), (d.qvel, self._road_dof), (d.qfrc_applied, self._road_dof)),
            (qpos, qvel, qfrc),
        )

    def compiled_io(self) -> CompiledIO | None:
        """The sensors, actuator and road slide for the compiled loop; ``None`` without a
        hub accelerometer (:meth:`measure` fills that reading with NaN)."""
        if not self._has_hub_acc or self.damper is not None:
            return None
        return CompiledIO(self._sensor_idx.astype(np.int64), self._act, self._road_qpos, self._road_dof)

    def road_jump(self, jump_m: float) -> None:
        """The tire damper's impulse of a road jump: ``c_u dz`` on the tire tendon
        (compressing it for a rise), into the velocities through the mass matrix."""
        if not self._tire_damping:
            return
        m, d = self.model, self.data
        impulse = (self._tire_dir * (self._tire_damping * jump_m)).reshape(1, m.nv)
        dv = np.empty((1, m.nv))
        mujoco.mj_solveM(m, d, dv, impulse)
        d.qvel[:] += dv[0]

    def set_force(self, force_N: float) -> None:
        if self.damper is not None:
            v = float(self.data.actuator_velocity[self._act])
            self._ctrl[self._act] = damping_command(self.damper, force_N, v)
        else:
            self._ctrl[self._act] = force_N

    def measure(self) -> np.ndarray:
        """Sensor readings in :data:`MEASURED` order, shape (7,)."""
        out = self._sensordata[self._sensor_idx]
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

        A bilateral tire can pull: a negative value marks where a real tire would have lost
        contact. A unilateral one's load is never negative (0 off the road).
        """
        v = self.vehicle
        force = (
            v.static_tire_load_N
            + v.k_u_Npm * (np.asarray(z_r_m) - z_u_m)
            + v.c_u_Nspm * (np.asarray(zd_r_mps) - zd_u_mps)
        )
        return np.maximum(force, 0.0) if self.tire_spring == "unilateral" else force

    def tire_columns(self, rec: np.ndarray, road_m: np.ndarray, road_rate_mps: np.ndarray) -> dict[str, np.ndarray]:
        """Trajectory columns of the tire from the recorded measurements ``rec`` (n, 7).

        ``liftoff`` is 1 where the load is at or below 0: where the bilateral spring pulls
        (where a real tire would have left the road), where a unilateral tire is off it.
        """
        force = self.tire_force_N(road_m, road_rate_mps, rec[:, 3], rec[:, 4])
        return {"tire_force_N": force, "liftoff": (force <= 0.0).astype(float)}


def build_ideal(
    veh: Vehicle,
    physics_dt_s: float = 1e-3,
    mjcf_path: str | Path | None = None,
    bump_stop: bool = False,
    tire_spring: str = "bilateral",
    options: PlantOptions | None = None,
) -> IdealPlant:
    """Build the idealized (point-follower tire) quarter car for a vehicle.

    Parameters
    ----------
    veh : Vehicle
    physics_dt_s : float
        MuJoCo time step [s].
    mjcf_path : path, optional
        Scene or model file to use instead of ``quartercar_mj/mjcf/scene_ideal.xml``; it must name the
        elements in :data:`~quartercar_mj.plants.mjcf.REQUIRED` and :data:`IDEAL_REQUIRED`.
    bump_stop : bool
        End stops at ``+-veh.suspension_stroke_m`` on the suspension (see :func:`apply_vehicle`).
    tire_spring : {"bilateral", "unilateral"}
        Whether the tire can leave the road (see :func:`apply_vehicle`).
    options : PlantOptions, optional
        Actuator bandwidth or the semi-active damper (:mod:`~quartercar_mj.plants.actuation`).

    Returns
    -------
    IdealPlant
        Reset to static equilibrium.
    """
    path = Path(mjcf_path) if mjcf_path is not None else IDEAL_SCENE
    spec = load_spec(path)
    check_required(spec, str(path), IDEAL_REQUIRED, purpose="idealized tire")
    apply_vehicle(spec, veh, physics_dt_s, bump_stop, tire_spring)
    options = options if options is not None else PlantOptions()
    apply_actuation(spec, options)
    model = compile_spec(spec, path)
    if model.opt.gravity.any():
        raise InputError(f"MJCF file {str(path)!r}: the idealized model must have gravity off (report section 6)")
    if constraint_free(model):
        # Nothing in the model can make a constraint, yet MuJoCo's constraint stage costs
        # about a fifth of each step; skipping it leaves every number the same (qacc is
        # qacc_smooth either way). Set on the model only: the recorded XML is the user's.
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    plant = IdealPlant(
        model=model, data=mujoco.MjData(model), spec=spec, vehicle=veh, tire_spring=tire_spring, damper=options.damper
    )
    plant.reset()
    return plant


def constraint_free(model: mujoco.MjModel) -> bool:
    """Whether no constraint can arise in ``model``: no equality, joint or tendon limit,
    friction loss, explicit contact pair or colliding geom, and no flex."""
    return (
        model.neq == 0
        and model.npair == 0
        and model.nflex == 0
        and not model.jnt_limited.any()
        and not model.tendon_limited.any()
        and not model.dof_frictionloss.any()
        and not model.tendon_frictionloss.any()
        and not (model.geom_contype.any() or model.geom_conaffinity.any())
    )
