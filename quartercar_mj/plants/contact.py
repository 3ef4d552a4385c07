"""Contact-tire quarter cars: a wheel of real radius rolling over road geometry.

Two tires, built from ``quartercar_mj/mjcf/quartercar_contact.xml`` by element name through MjSpec:

``contact`` (rigid wheel)
    A rigid ring, a sphere of the wheel radius (its x-z section is the wheel's
    circle), rides a vertical slide ``tire_z`` under the hub. The slide's spring and
    damper are the tire's ``k_u`` and ``c_u``; the ring touches the road through a stiff
    frictionless contact, so its centre follows the envelope of a rigid circle over the
    road and the tire spring sees that envelope. This isolates rigid-wheel *geometric*
    filtering: on flat road it is the idealized model (plus a ring of
    :data:`RING_MASS_FRACTION` of ``m_u`` below the spring).
``contact-envelope`` (radial-spring tire, Davis 1974)
    ``N`` radial springs fan out from the hub, one every
    :attr:`EnvelopeTread.spacing_deg` over +-:data:`TREAD_SECTOR_DEG` around the bottom
    (marked by the sites ``tread_ii``). Before every physics step each spring's length
    to the road is ray-cast against the road geometry from the hub's current position
    (``mujoco.mj_multiRay``, with surface normals); a spring shorter than the wheel
    radius ``R`` is compressed by ``R - rho`` and pushes the hub radially with ``k_r``
    times that. Springs that reach past a curb edge or down its face compress along
    their own radius, so the tire wraps around the edge (enveloping), and it leaves
    the road when no spring is compressed. The vertical force enters as an applied
    force on ``hub_z``, and its derivative with respect to hub height (from the ray
    normals) as that joint's stiffness about the current height, so RK4 integrates
    the tire with its local stiffness inside the step. On flat road the vertical
    tangent stiffness is ``k_r`` times the number of compressed springs; ``k_r`` is set
    so that it equals ``k_u`` at the static load, and the spacing so that the static
    point lies midway between two spring engagements (small vibrations then see a
    constant stiffness). A radial-spring tire stiffens with load, so its static
    deflection exceeds ``W / k_u`` (recorded as
    :attr:`ContactPlant.static_deflection_m`). The horizontal components of the spring
    forces are not applied: the carriage holds the speed anyway.

Road geometry (:func:`add_road_geometry`): the curb as sharp boxes (one per level
stretch, faces flush at the step), every other profile as a heightfield sampled every
:data:`HFIELD_DX_M` (2 cm: the chord error of the 1 m sine is 0.4 mm; the shortest ISO
8608 wavelength is 0.35 m), from behind the start to past the end of the run.

Speed: the carriage coasts on a 1e7 kg armature at the set speed (see the MJCF).
Equilibrium: every body is placed so that the static equilibrium is near ``qpos = 0``;
the exact equilibrium is found once per build by damped relaxation and every reset
starts from it; reported heights are displacements from it and accelerations have
gravity removed, as in the idealized model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ..errors import InputError
from ..params import GRAVITY_MPS2, Vehicle
from ..roads import CurbRoad, Road
from .base import Plant, mujoco_warnings_silenced
from .mjcf import MJCF_DIR, check_required, compile_spec, load_spec

CONTACT_SCENE = MJCF_DIR / "scene_contact.xml"
CONTACT_TIRES: tuple[str, ...] = ("contact", "contact-envelope")

# Ring mass of the rigid wheel, as a fraction of m_u, carried below the tire spring and
# added to the quarter car's masses.
RING_MASS_FRACTION = 0.01
# Enveloping tire: radial springs cover +-TREAD_SECTOR_DEG about the bottom (a 0.10 m
# curb first touches a 0.30 m wheel 55 deg ahead of the bottom; 80 deg leaves room for
# a 0.55 m wheel and for deep compression).
TREAD_SECTOR_DEG = 80.0
# Range of arc lengths between neighbouring spring tips searched by design_tread [m].
TREAD_ARC_M = (0.013, 0.021)
# Geom group of the road geometry: the rays of the enveloping tire see only this group.
ROAD_GROUP = 3
# Heightfield sample spacing [m].
HFIELD_DX_M = 0.02
# Heightfield samples a contact run may build (100 km at HFIELD_DX_M): far past any
# sensible run, well inside memory.
MAX_HFIELD_SAMPLES = 5_000_000
# Road geometry starts this far behind the hub's start and ends this far past its end [m].
ROAD_MARGIN_M = 1.0
# Damped relaxation to the static equilibrium: simulated time [s] and damping ratio.
RELAX_TIME_S = 4.0
RELAX_ZETA = 1.0


@dataclass(frozen=True)
class EnvelopeTread:
    """Layout of the radial-spring tread of the ``contact-envelope`` tire.

    Attributes
    ----------
    angles_rad : ndarray, shape (N,)
        Segment directions from straight down, positive forward (+x) [rad].
    k_r_Npm : float
        Radial spring rate of one segment [N/m].
    n_engaged : int
        Segments touching a flat road at the static load.
    static_deflection_m : float
        Hub drop under the static load on a flat road (geometry, rigid contacts) [m].
    """

    angles_rad: np.ndarray
    k_r_Npm: float
    n_engaged: int
    static_deflection_m: float

    @property
    def spacing_deg(self) -> float:
        return float(np.degrees(self.angles_rad[1] - self.angles_rad[0]))


def flat_load_N(angles_rad: np.ndarray, k_r_Npm: float, radius_m: float, deflection_m: float) -> float:
    """Vertical force of radial springs pressed ``deflection_m`` into a flat road [N].

    A segment at angle ``phi`` touches when ``R cos(phi) > R - delta``; it is then
    compressed by ``R - (R - delta)/cos(phi)`` and pushes up with ``k_r`` times that,
    times ``cos(phi)``. The tangent stiffness is therefore ``k_r`` times the number of
    engaged segments.
    """
    reach = radius_m * np.cos(angles_rad) - (radius_m - deflection_m)
    return float(k_r_Npm * np.sum(np.maximum(reach, 0.0)))


def design_tread(veh: Vehicle, load_N: float) -> EnvelopeTread:
    """Choose the segment spacing and radial rate so that ``dF/d delta = k_u`` at the load.

    For ``n`` engaged segments (an odd number, symmetric about the bottom),
    ``k_r = k_u / n`` and the deflection solving ``F = load`` is
    ``delta = load / k_u + R (1 - mean cos(phi_i))``. Among spacings whose tips lie
    :data:`TREAD_ARC_M` apart along the tread (1.3-2.1 cm), the one whose static point
    lies most centrally between the n-th and the next engagement is taken.
    """
    r = veh.wheel_radius_m
    best: tuple[float, EnvelopeTread] | None = None
    for spacing in np.degrees(np.linspace(*TREAD_ARC_M, 31) / r):
        half = int(math.floor(TREAD_SECTOR_DEG / spacing))
        angles = np.radians(spacing * np.arange(-half, half + 1))
        order = np.sort(np.abs(angles))
        # Springs come in symmetric pairs; the outermost pair must stay free at the static load.
        for n in range(1, angles.size - 1, 2):
            delta = load_N / veh.k_u_Npm + r * (1.0 - np.mean(np.cos(order[:n])))
            lo = r * (1.0 - math.cos(order[n - 1]))
            hi = r * (1.0 - math.cos(order[n + 1]))
            if lo <= delta < hi:
                margin = min(delta - lo, hi - delta) / (hi - lo)
                tread = EnvelopeTread(angles, veh.k_u_Npm / n, n, delta)
                if best is None or margin > best[0]:
                    best = (margin, tread)
                break
    if best is None:
        raise InputError(
            f"vehicle {veh.name!r}: the static load {load_N:.4g} N deflects the enveloping tire "
            f"beyond its {TREAD_SECTOR_DEG:g} deg tread sector"
        )
    return best[1]


def road_extent_m(speed_mps: float, duration_s: float, radius_m: float) -> tuple[float, float]:
    """Stretch of road the wheel can touch during a run [m]."""
    return -(radius_m + ROAD_MARGIN_M), speed_mps * duration_s + radius_m + ROAD_MARGIN_M


def add_road_geometry(spec: mujoco.MjSpec, road: Road, x0_m: float, x1_m: float, dx_m: float = HFIELD_DX_M) -> dict:
    """Add the road under ``[x0_m, x1_m]`` as static geoms of class ``road``.

    A :class:`~quartercar_mj.roads.CurbRoad` becomes one box per level stretch (sharp
    edges); any other profile a heightfield of ``dx_m`` spacing (linear between samples).

    Returns
    -------
    dict
        Description for the run record (kind, extent, resolution).
    """
    if x1_m > road.length_m:
        raise InputError(
            f"road {road.name!r} is {road.length_m:g} m long but the contact run needs road geometry up to {x1_m:g} m"
        )
    default = spec.find_default("road")
    width = 0.5
    if isinstance(road, CurbRoad):
        edges = [x0_m] + [x for x in (road.rise_at_m, road.drop_at_m) if x0_m < x < x1_m] + [x1_m]
        heights = [float(road.height_m(np.array([0.5 * (a + b)]))[0]) for a, b in zip(edges[:-1], edges[1:])]
        bottom = min(heights) - 0.5
        for i, (a, b, h) in enumerate(zip(edges[:-1], edges[1:], heights)):
            spec.worldbody.add_geom(
                default,
                name=f"road_{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.5 * (b - a), width, 0.5 * (h - bottom)],
                pos=[0.5 * (a + b), 0.0, 0.5 * (h + bottom)],
            )
        return {"geometry": "boxes", "edges_m": edges, "heights_m": heights}
    samples = (x1_m - x0_m) / dx_m
    if not samples <= MAX_HFIELD_SAMPLES:
        raise InputError(
            f"the contact run covers {x1_m - x0_m:.3g} m of road: {samples:.3g} heightfield samples of "
            f"{dx_m:g} m, above the limit {MAX_HFIELD_SAMPLES:.0e} (shorten the run or lower the speed)"
        )
    n = int(math.ceil(samples)) + 1
    x = x0_m + dx_m * np.arange(n)
    z = np.asarray(road.height_m(x), float)
    zmin, zmax = float(z.min()), float(z.max())
    span = max(zmax - zmin, 1e-6)
    # The compiler normalizes elevation to [0, 1] and scales it by size[2]; base 0.5 m.
    spec.add_hfield(
        name="road",
        size=[0.5 * (x[-1] - x0_m), width, span, 0.5],
        nrow=2,
        ncol=n,
        userdata=np.tile((z - zmin) / span, 2).tolist(),
    )
    spec.worldbody.add_geom(
        default,
        name="road_0",
        type=mujoco.mjtGeom.mjGEOM_HFIELD,
        hfieldname="road",
        pos=[0.5 * (x0_m + x[-1]), 0.0, zmin],
    )
    return {"geometry": "heightfield", "dx_m": dx_m, "x0_m": x0_m, "x1_m": float(x[-1]), "samples": n}


def apply_contact_vehicle(spec: mujoco.MjSpec, veh: Vehicle, tire: str, physics_dt_s: float) -> EnvelopeTread | None:
    """Write the vehicle into a contact-model spec and build the chosen tire.

    Places the bodies so that ``qpos = 0`` is (nearly) the static equilibrium on a road
    at height 0: the suspension spring's free length carries ``m_s g`` and the tire
    carries ``(m_s + m_u) g``.

    Returns
    -------
    EnvelopeTread or None
        The radial-spring layout of ``contact-envelope``; None for ``contact``.
    """
    g = GRAVITY_MPS2
    r = veh.wheel_radius_m
    spec.option.timestep = physics_dt_s
    spec.option.gravity = [0.0, 0.0, -g]
    spec.body("chassis").mass = veh.sprung_mass_kg
    spec.body("hub").mass = veh.unsprung_mass_kg
    susp = spec.tendon("suspension")
    susp.stiffness = [veh.k_s_Npm, 0.0, 0.0]
    susp.damping = [veh.c_s_Nspm, 0.0, 0.0]
    susp.springlength = [veh.sprung_mass_kg * g / veh.k_s_Npm] * 2
    act = spec.actuator("actuator")
    act.ctrlrange = [-veh.actuator_limit_N, veh.actuator_limit_N]
    act.forcerange = [-veh.actuator_limit_N, veh.actuator_limit_N]
    spec.geom("wheel").size[0] = r
    load = veh.static_tire_load_N
    if tire == "contact":
        spec.body("hub").pos = [0.0, 0.0, r]
        tz = spec.joint("tire_z")
        tz.stiffness = [veh.k_u_Npm, 0.0, 0.0]
        tz.damping = [veh.c_u_Nspm, 0.0, 0.0]
        tz.springref = -load / veh.k_u_Npm  # the spring pushes the ring down with the static load
        spec.body("tire_ring").mass = RING_MASS_FRACTION * veh.unsprung_mass_kg
        spec.geom("tire").size[0] = r
        tread = None
    elif tire == "contact-envelope":
        tread = design_tread(veh, load)
        spec.delete(spec.body("tire_ring"))
        hub = spec.body("hub")
        hub.pos = [0.0, 0.0, r - tread.static_deflection_m]
        for i, phi in enumerate(tread.angles_rad):
            # Marks where each radial spring meets the undeformed tread (for viewers).
            hub.add_site(
                name=f"tread_{i:02d}",
                pos=[r * math.sin(phi), 0.0, -r * math.cos(phi)],
                size=[0.006, 0.0, 0.0],
                rgba=[0.9, 0.5, 0.1, 1.0],
            )
    else:
        raise InputError(f"unknown contact tire {tire!r}; choose from {', '.join(CONTACT_TIRES)}")
    spec.body("chassis").pos = [0.0, 0.0, spec.body("hub").pos[2] + r + 0.45]
    return tread


class ContactPlant(Plant):
    """The rigid-wheel contact quarter car, with the idealized plant's interface.

    The road is geometry here, so the stepping loop does not call :meth:`set_road`
    (``per_step_road`` is false). :meth:`measure` returns the seven
    :data:`~quartercar_mj.plants.ideal.MEASURED` values (heights from the static equilibrium,
    accelerations without gravity) followed by :data:`EXTRA_MEASURED`: the tire load
    from the net contact force, the number of contacts (0: lifted off) and the
    carriage speed.

    Attributes
    ----------
    model, data, spec, vehicle
    tire : {"contact", "contact-envelope"}
    speed_mps : float
        Carriage speed at every reset [m/s].
    road_info : dict
        How the road geometry was built.
    tread : EnvelopeTread or None
    qpos_eq : ndarray, shape (nq,)
        Static equilibrium (carriage at x = 0).
    """

    per_step_road = False
    road_input = False
    EXTRA_MEASURED = ("tire_force_N", "n_contacts", "speed_mps")

    def __init__(
        self,
        model: mujoco.MjModel,
        spec: mujoco.MjSpec,
        vehicle: Vehicle,
        tire: str,
        speed_mps: float,
        road_info: dict,
        tread: EnvelopeTread | None = None,
    ) -> None:
        self.model, self.spec, self.vehicle, self.tire = model, spec, vehicle, tire
        self.data = mujoco.MjData(model)
        self.speed_mps = float(speed_mps)
        self.road_info = road_info
        self.tread = tread
        m = model
        self._act = int(m.actuator("actuator").id)
        self._x_qpos = int(m.joint("carriage_x").qposadr[0])
        self._x_dof = int(m.joint("carriage_x").dofadr[0])
        self._hub_qpos = int(m.joint("hub_z").qposadr[0])
        self._hub_dof = int(m.joint("hub_z").dofadr[0])
        acc, hub_acc = m.sensor("chassis_acc").adr[0], m.sensor("hub_acc").adr[0]
        contact = m.sensor("tire_contact").adr[0]
        idx = [
            m.sensor("z_s").adr[0],
            m.sensor("zd_s").adr[0],
            acc + 2,
            m.sensor("z_u").adr[0],
            m.sensor("zd_u").adr[0],
            hub_acc + 2,
            m.sensor("force").adr[0],
            contact + 3,
            contact,
            m.sensor("speed").adr[0],
        ]
        self._sensor_idx = np.array(idx, dtype=int)
        # Net contact force on the hub subtree reads (found, f_x, f_y, f_z) with the normal
        # pointing from the wheel into the road, so the load on the road is -f_z.
        self._sign = np.ones(len(idx))
        self._sign[7] = -1.0
        self._offset = np.zeros(len(idx))
        self._offset[2] = self._offset[5] = float(np.linalg.norm(m.opt.gravity))  # accelerometers read +g at rest
        self.qpos_eq = self._equilibrium()
        self._offset[0] = self.qpos_eq[m.joint("chassis_z").qposadr[0]]
        self._offset[3] = self.qpos_eq[self._hub_qpos]
        self.reset()

    @property
    def n_record(self) -> int:
        """Length of :meth:`measure`'s output."""
        return len(self._sensor_idx)

    @property
    def static_deflection_m(self) -> float:
        """Hub drop under the static load on a flat road [m].

        From the hub height at which the unloaded tire just touches (rigid wheel: ``R``
        plus the tire spring's free extension; enveloping tire: ``R``) to the hub height at
        the static equilibrium; it includes the contact's own small penetration.
        """
        m = self.model
        unloaded = self.vehicle.wheel_radius_m
        if self.tread is None:
            unloaded -= float(m.qpos_spring[m.joint("tire_z").qposadr[0]])
        return float(unloaded - (m.body("hub").pos[2] + self.qpos_eq[self._hub_qpos]))

    def _equilibrium(self) -> np.ndarray:
        """Static equilibrium by damped relaxation (implicit damping, carriage held).

        The bodies are placed at the analytic equilibrium; what remains is the contact's
        own penetration (about 0.1 mm), found here.
        """
        m, d = self.model, self.data
        saved = (m.opt.integrator, m.dof_damping.copy())
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        mujoco.mj_resetData(m, d)
        for name, k in (("chassis_z", self.vehicle.k_s_Npm), ("hub_z", self.vehicle.k_s_Npm + self.vehicle.k_u_Npm)):
            dof = m.joint(name).dofadr[0]
            m.dof_damping[dof] += 2 * RELAX_ZETA * math.sqrt(k * float(m.body_subtreemass[m.dof_bodyid[dof]]))
        with mujoco_warnings_silenced():  # a failure to settle is the one line below
            for _ in range(int(RELAX_TIME_S / m.opt.timestep)):
                d.qvel[self._x_dof] = 0.0
                mujoco.mj_step(m, d)
        residual = float(np.max(np.abs(d.qvel)))
        m.opt.integrator, m.dof_damping[:] = saved
        if not np.isfinite(d.qpos).all() or residual > 1e-3:
            raise InputError(
                f"contact model ({self.tire}, vehicle {self.vehicle.name!r}) did not settle to a static "
                f"equilibrium (residual velocity {residual:.3g} m/s)"
            )
        qpos = d.qpos.copy()
        qpos[self._x_qpos] = 0.0
        return qpos

    def reset(self) -> None:
        """Back to static equilibrium at x = 0, carriage moving at :attr:`speed_mps`."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self.qpos_eq
        d.qvel[self._x_dof] = self.speed_mps
        mujoco.mj_forward(m, d)

    def set_force(self, force_N: float) -> None:
        self.data.ctrl[self._act] = force_N

    def measure(self) -> np.ndarray:
        """Readings in ``MEASURED + EXTRA_MEASURED`` order, shape (10,)."""
        return self.data.sensordata[self._sensor_idx] * self._sign - self._offset

    def tire_columns(self, rec: np.ndarray, road_m: np.ndarray, road_rate_mps: np.ndarray) -> dict[str, np.ndarray]:
        """Trajectory columns from the contact: tire load [N], lift-off flag, contacts, speed."""
        return {
            "tire_force_N": rec[:, 7],
            "liftoff": (rec[:, 8] == 0).astype(float),
            "n_contacts": rec[:, 8],
            "speed_mps": rec[:, 9],
        }

    def describe(self) -> dict:
        """Tire construction for the run record."""
        out = {
            "tire": self.tire,
            "integrator": "RK4",
            "physics_dt_s": self.physics_dt_s,
            "wheel_radius_m": self.vehicle.wheel_radius_m,
            "road": self.road_info,
            "static_deflection_m": self.static_deflection_m,
        }
        if self.tread is None:
            out["ring_mass_kg"] = RING_MASS_FRACTION * self.vehicle.unsprung_mass_kg
        else:
            out.update(
                springs=int(self.tread.angles_rad.size),
                spacing_deg=self.tread.spacing_deg,
                sector_deg=TREAD_SECTOR_DEG,
                k_r_Npm=self.tread.k_r_Npm,
                n_engaged_static=self.tread.n_engaged,
            )
        return out


class EnvelopePlant(ContactPlant):
    """The radial-spring (enveloping) tire: the springs are updated before every step.

    ``set_road`` ignores its arguments (the road is geometry) and casts the springs'
    rays from the hub's current position; the stepping loop calls it before every
    physics step (``per_step_road`` is true). ``n_contacts`` counts compressed springs.
    """

    per_step_road = True

    def __init__(
        self,
        model: mujoco.MjModel,
        spec: mujoco.MjSpec,
        vehicle: Vehicle,
        tire: str,
        speed_mps: float,
        road_info: dict,
        tread: EnvelopeTread,
    ) -> None:
        phi = tread.angles_rad
        self._n = phi.size
        self._vec = np.column_stack([np.sin(phi), np.zeros_like(phi), -np.cos(phi)]).ravel()
        # Per-spring direction components as Python floats: the update runs every physics
        # step over a few dozen springs, where a plain loop beats numpy's call overhead.
        self._sin = np.sin(phi).tolist()
        self._cos = np.cos(phi).tolist()
        self._dist = np.empty(self._n)
        self._normal = np.empty(3 * self._n)
        self._geomid = np.empty(self._n, dtype=np.int32)
        self._group = np.zeros(6, dtype=np.uint8)
        self._group[ROAD_GROUP] = 1
        self._k_r, self._c_r = tread.k_r_Npm, vehicle.c_u_Nspm / tread.n_engaged
        self._radius = vehicle.wheel_radius_m
        self._hub0 = float(model.body("hub").pos[2])
        self._hub_jnt = int(model.joint("hub_z").id)
        self._pnt = np.zeros(3)
        self._defl_prev = [0.0] * self._n
        self._first = True
        super().__init__(model, spec, vehicle, tire, speed_mps, road_info, tread)

    def _equilibrium(self) -> np.ndarray:
        # The hub is placed at the static deflection of the flat-road design, where the
        # springs carry exactly the static load (checked in the tests).
        return np.zeros(self.model.nq)

    def reset(self) -> None:
        super().reset()
        self._defl_prev = [0.0] * self._n
        self._first = True
        self.set_road(0.0, 0.0)
        mujoco.mj_forward(self.model, self.data)  # sensors under the tire force

    def _springs(self, commit: bool, ahead_s: float = 0.0) -> tuple[float, float, int]:
        """Vertical force [N], stiffness about the current height [N/m], compressed springs,
        with the hub ``ahead_s`` further along the road at the carriage's speed.

        Spring ``i`` (direction ``(sin phi, -cos phi)``) whose ray meets the road at
        ``rho < R`` pushes the hub up with ``k_r (R - rho) cos phi`` plus ``c_r`` times its
        compression rate since the last committed update; its stiffness about the current
        height is ``k_r n_z cos(phi) / -(n . dir)``, ``n`` the road normal at the hit.
        ``commit`` stores the compressions for the next rate.
        """
        m, d = self.model, self.data
        qpos = d.qpos
        pnt = self._pnt
        pnt[0] = qpos[self._x_qpos] + ahead_s * d.qvel[self._x_dof]
        pnt[2] = self._hub0 + qpos[self._hub_qpos]
        r = self._radius
        mujoco.mj_multiRay(
            m, d, pnt, self._vec, self._group, 1, -1, self._geomid, self._dist, self._normal, self._n, 2 * r
        )
        dist = self._dist.tolist()
        normal = self._normal.tolist()
        sin, cos, prev = self._sin, self._cos, self._defl_prev
        spring = damper = slope = 0.0
        engaged = 0
        rate = 0.0 if self._first else 1.0 / m.opt.timestep
        for i, rho in enumerate(dist):
            defl = r - rho
            if rho < 0.0 or defl <= 0.0:
                if commit:
                    prev[i] = 0.0
                continue
            c = cos[i]
            spring += defl * c
            damper += (defl - prev[i]) * rate * c
            if commit:
                prev[i] = defl
            nx, nz = normal[3 * i], normal[3 * i + 2]
            ndotd = nx * sin[i] - nz * c
            if ndotd < -1e-9:
                slope += nz * c / -ndotd
            engaged += 1
        if commit:
            self._first = False
        force = max(self._k_r * spring + self._c_r * damper, 0.0)
        return force, (self._k_r * slope if force > 0.0 else 0.0), engaged

    def set_road(self, z_r_m: float, zd_r_mps: float, zdd_r_mps2: float = 0.0) -> None:
        """Update the radial springs from the road geometry under the hub for the next step.

        The rays are cast from where the hub will be at the middle of the step along the
        road (the carriage's position advanced by half a step), so the force held over the
        step is the road's at mid-step; the force enters as an applied force on ``hub_z``,
        its derivative as that joint's stiffness about the current height, so RK4 follows
        it within the step. The arguments are not used (the road is geometry).
        """
        force, stiffness, _ = self._springs(commit=True, ahead_s=0.5 * self.model.opt.timestep)
        m, d = self.model, self.data
        m.jnt_stiffness[self._hub_jnt] = stiffness
        m.qpos_spring[self._hub_qpos] = d.qpos[self._hub_qpos]
        d.qfrc_applied[self._hub_dof] = force

    def measure(self) -> np.ndarray:
        """Readings in ``MEASURED + EXTRA_MEASURED`` order; the tire load at the current state."""
        out = self.data.sensordata[self._sensor_idx] * self._sign - self._offset
        force, _, engaged = self._springs(commit=False)
        out[7], out[8] = force, engaged
        return out


def build_contact(
    veh: Vehicle,
    road: Road,
    speed_mps: float,
    duration_s: float,
    tire: str = "contact",
    physics_dt_s: float = 1e-3,
    mjcf_path: str | Path | None = None,
) -> ContactPlant:
    """Build a contact-tire quarter car on the road geometry a run needs.

    Parameters
    ----------
    veh : Vehicle
    road : Road
        Profile turned into geometry over the run's stretch (:func:`road_extent_m`).
    speed_mps, duration_s : float
        Forward speed [m/s] and run length [s].
    tire : {"contact", "contact-envelope"}
    physics_dt_s : float
        MuJoCo step [s] (RK4).
    mjcf_path : path, optional
        Alternative to ``quartercar_mj/mjcf/scene_contact.xml``, naming the idealized model's
        elements plus the carriage, ring and contact sensors.

    Returns
    -------
    ContactPlant or EnvelopePlant
        At static equilibrium, moving at ``speed_mps``.
    """
    path = Path(mjcf_path) if mjcf_path is not None else CONTACT_SCENE
    spec = load_spec(path)
    check_required(
        spec,
        str(path),
        (
            ("joint", "carriage_x"),
            ("body", "tire_ring"),
            ("joint", "tire_z"),
            ("geom", "wheel"),
            ("sensor", "tire_contact"),
            ("sensor", "speed"),
            ("sensor", "hub_acc"),
        ),
        purpose="contact tire",
    )
    tread = apply_contact_vehicle(spec, veh, tire, physics_dt_s)
    x0, x1 = road_extent_m(speed_mps, duration_s, veh.wheel_radius_m)
    info = add_road_geometry(spec, road, x0, x1)
    model = compile_spec(spec, path)
    if tread is None:
        return ContactPlant(model, spec, veh, tire, speed_mps, info)
    return EnvelopePlant(model, spec, veh, tire, speed_mps, info, tread)


__all__ = [
    "CONTACT_TIRES",
    "ContactPlant",
    "EnvelopePlant",
    "EnvelopeTread",
    "add_road_geometry",
    "build_contact",
    "design_tread",
    "flat_load_N",
    "road_extent_m",
]
