"""The 2-DOF laboratory suspension test rig (ARL-TR-5524 section 8, figure 22).

The report: "A two-degree-of-freedom suspension test rig has been fabricated ... variable
sprung and unsprung masses of up to 250 kg, representing a 1000 kg vehicle." This module
holds the rig's specification (:class:`RigSpec`), builds its MuJoCo model from
``quartercar_mj/mjcf/rig.xml`` by element name through MjSpec (:func:`build_rig`), a linear model of
the same rig (:func:`rig_state_space`) for modal and bandwidth checks, and the shaker
servo design (:func:`shaker_gains`). ``RunSpec(plant="rig")`` runs any controller and
road on it through the usual stepping loop; :func:`quartercar_mj.rig.validate.validate_rig` runs the
report's controllers and roads on it and checks every limit of the specification.

The rig model
-------------
* A static frame (base plate, two columns, crosshead).
* A road-shaker platform on a vertical slide ``shaker_z``: a position servo with
  velocity, acceleration and load feedforward,
  ``F = kp (z_ref - z_p) + kv (zd_ref - zd_p) + a m_p zdd_ref + g F_tire + F_static``,
  whose feedback gains put the unloaded platform's -3 dB tracking bandwidth (feedforward
  of velocity only) at :attr:`RigSpec.shaker_bandwidth_Hz` with damping ratio
  :attr:`RigSpec.shaker_damping_ratio`; ``a`` is
  :attr:`RigSpec.shaker_acceleration_feedforward` (``zdd_ref`` the reference's second
  difference at the physics step) and ``g`` :attr:`RigSpec.shaker_load_compensation`
  (``F_tire`` the dynamic tire load a load cell under the tire spring measures).
  ``F_static`` (the rig's weight) is what the servo's integrator holds at rest, modelled
  as a constant feedforward. The joint clamps
  the summed servo force at :attr:`RigSpec.shaker_force_limit_N` (``actuatorfrcrange``)
  and its range is the shaker stroke (end stops). Velocity and acceleration limits are
  checked, not modelled.
* Unsprung and sprung carriages (``hub_z``, ``chassis_z``) on the columns' guides with
  Coulomb friction (``frictionloss``) and end stops (joint ranges).
* The tire spring/damper between platform and unsprung carriage (tendon ``tire``),
  bilateral by default; with :attr:`RigSpec.tire` ``"unilateral"`` a spring whose
  two-value ``springlength`` (a dead band from the static deflection up) makes it push
  only, so the wheel leaves the platform where its load would go negative; the
  suspension spring/damper, the active actuator (saturating at the rig's peak force) and
  the suspension stroke's end stops (tendon ``suspension``'s range) between the
  carriages.

Gravity is on; the springs are preloaded so that ``qpos = 0`` is the static
equilibrium, and the rig reads out like the idealized model (heights from equilibrium,
accelerations without gravity, the same sensor names), so every controller drives it
unchanged.

Mass representation
-------------------
The light vehicle's quarter (288.9 kg sprung) is above the 250 kg carriage limit, the
heavy one's (8650 kg) far above. :func:`represent` maps a vehicle onto the rig:
``"scaled"`` (default) scales every mass, spring rate, damping and the actuator limit by
one factor ``s = min(1, limit / m)`` over both carriages, which keeps every natural
frequency, damping ratio and displacement response of the vehicle and scales forces by
``s`` (the light vehicle becomes the report's 1000 kg vehicle, ``s = 0.865``);
``"vehicle"`` keeps the vehicle's masses, and the validation's mass check then fails with
its margin. :func:`~quartercar_mj.spec.represent_controller` scales the controllers' force weight to match
(``R / s^2``), so each law commands ``s`` times the vehicle's force.
"""

from __future__ import annotations

import collections
import math
from pathlib import Path

import control as ct
import mujoco
import numpy as np

from ..choices import MASS_MODES
from ..errors import InputError
from ..params import GRAVITY_MPS2, Vehicle
from ..rig_spec import RigSpec, configuration, mass_scale, represent
from ..spec import PlantOptions, SemiActiveDamper
from .actuation import apply_actuation, damping_command
from .base import Plant
from .ideal import MEASURED, UNILATERAL_DEAD_BAND_M
from .mjcf import MJCF_DIR, check_required, compile_spec, load_spec

RIG_SCENE = MJCF_DIR / "scene_rig.xml"


# Heights of the drawn rig [m]: platform top at rest, gap between the wheel's top and the
# sprung carriage, columns reaching this far above the sprung carriage's stack.
PLATFORM_TOP_M = 0.20
# Largest |eigenvalue| of the loaded rig times physics step accepted: RK4 is stable up to
# 2.8 for an undamped oscillator, and accurate (1e-5 per period) well below 1.
MAX_SERVO_WN_DT = 0.5
CARRIAGE_GAP_M = 0.45
COLUMN_HEADROOM_M = 0.5


def bandwidth_factor(zeta: float) -> float:
    """-3 dB frequency over the natural frequency of ``(2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2)``.

    The position servo with velocity feedforward on a free mass; from
    ``|G(j x w)|^2 = 1/2``: ``x^2 = 1 + 2 zeta^2 + sqrt((1 + 2 zeta^2)^2 + 1)``.
    """
    a = 1.0 + 2.0 * zeta * zeta
    return math.sqrt(a + math.sqrt(a * a + 1.0))


# Largest servo position gain [N/m]: the vehicle parameters' upper bound (spec), far past
# any shaker (the default rig's is about 1e8).
MAX_SERVO_GAIN = 1e15


def shaker_gains(rig: RigSpec) -> tuple[float, float]:
    """Servo gains ``(kp [N/m], kv [N s/m])`` giving the unloaded platform the design bandwidth."""
    wn = 2.0 * math.pi * rig.shaker_bandwidth_Hz / bandwidth_factor(rig.shaker_damping_ratio)
    m = rig.shaker_moving_mass_kg
    kp, kv = m * wn * wn, 2.0 * rig.shaker_damping_ratio * m * wn
    if not (math.isfinite(kp) and math.isfinite(kv) and kp <= MAX_SERVO_GAIN):
        # The servo's design (and the rig's modes) cannot be computed from such a gain.
        raise InputError(
            f"shaker_bandwidth_Hz={rig.shaker_bandwidth_Hz:g} with shaker_moving_mass_kg={m:g} gives a servo "
            f"gain kp={kp:.3g} N/m, above {MAX_SERVO_GAIN:.0e} N/m: no physics step could integrate it"
        )
    return kp, kv


def static_shaker_load_N(veh: Vehicle, rig: RigSpec) -> float:
    """Weight the shaker holds at rest: platform, both carriages [N]."""
    return (rig.shaker_moving_mass_kg + veh.sprung_mass_kg + veh.unsprung_mass_kg) * GRAVITY_MPS2


def overload(veh: Vehicle, rig: RigSpec) -> str:
    """Why the shaker cannot hold the rig carrying ``veh`` at rest; empty if it can."""
    load = static_shaker_load_N(veh, rig)
    if load < rig.shaker_force_limit_N:
        return ""
    return (
        f"the rig's weight {load:.4g} N exceeds the shaker force limit {rig.shaker_force_limit_N:g} N: "
        "the shaker cannot hold it"
    )


RIG_STATES = ("z_p", "zd_p", "z_u", "zd_u", "z_s", "zd_s")
RIG_INPUTS = ("F", "z_ref", "zd_ref", "zdd_ref")


def rig_state_space(veh: Vehicle, rig: RigSpec, feedforward: bool = True) -> ct.StateSpace:
    """Linear model of the rig about its static equilibrium (friction, stops and limits off).

    States :data:`RIG_STATES` (platform, unsprung, sprung heights [m] and rates [m/s]);
    inputs :data:`RIG_INPUTS` (actuator force [N], shaker reference height [m], rate
    [m/s] and acceleration [m/s^2]); outputs the states. ``feedforward=False``: the servo's
    feedback alone with velocity feedforward (no acceleration or load feedforward).
    """
    kp, kv = shaker_gains(rig)
    acc_ff = rig.shaker_acceleration_feedforward if feedforward else 0.0
    # The load feedforward cancels a fraction g of the tire's force on the platform.
    rest = 1.0 - (rig.shaker_load_compensation if feedforward else 0.0)
    mp, mu, ms = rig.shaker_moving_mass_kg, veh.unsprung_mass_kg, veh.sprung_mass_kg
    ku, cu, ks, cs = veh.k_u_Npm, veh.c_u_Nspm, veh.k_s_Npm, veh.c_s_Nspm
    a = np.zeros((6, 6))
    a[0, 1] = a[2, 3] = a[4, 5] = 1.0
    a[1] = [-(kp + rest * ku) / mp, -(kv + rest * cu) / mp, rest * ku / mp, rest * cu / mp, 0.0, 0.0]
    a[3] = [ku / mu, cu / mu, -(ku + ks) / mu, -(cu + cs) / mu, ks / mu, cs / mu]
    a[5] = [0.0, 0.0, ks / ms, cs / ms, -ks / ms, -cs / ms]
    b = np.zeros((6, 4))
    b[1, 1], b[1, 2], b[1, 3] = kp / mp, kv / mp, acc_ff
    b[3, 0], b[5, 0] = -1.0 / mu, 1.0 / ms
    return ct.ss(
        a,
        b,
        np.eye(6),
        np.zeros((6, 4)),
        states=list(RIG_STATES),
        inputs=list(RIG_INPUTS),
        outputs=list(RIG_STATES),
        name=f"rig_{veh.name}",
    )


def shaker_tracking_tf(veh: Vehicle, rig: RigSpec, feedforward: bool = True) -> ct.TransferFunction:
    """Transfer function from the road height to the platform height, rig loaded by the carriages.

    ``feedforward=False``: the feedback loop with velocity feedforward only (see
    :func:`rig_state_space`).
    """
    sys = rig_state_space(veh, rig, feedforward)
    s = ct.tf("s")
    g = ct.ss2tf(sys[0, 1]) + ct.ss2tf(sys[0, 2]) * s + ct.ss2tf(sys[0, 3]) * s * s
    return ct.minreal(g, verbose=False)


def shaker_tracking_response(veh: Vehicle, rig: RigSpec, f_Hz: np.ndarray, feedforward: bool = True) -> np.ndarray:
    """Complex frequency response ``z_p / z_r`` of the loaded shaker at ``f_Hz`` [Hz].

    From the state space of :func:`rig_state_space` (``(j w I - A)^-1 B`` with the road's
    height, rate ``j w z_r`` and acceleration ``-w^2 z_r``), which stays accurate where a
    transfer function's pole-zero cancellation would not (a feather-light load).
    """
    sys = rig_state_space(veh, rig, feedforward)
    a, b = np.asarray(sys.A), np.asarray(sys.B)
    out = np.empty(len(np.atleast_1d(f_Hz)), complex)
    for i, f in enumerate(np.atleast_1d(np.asarray(f_Hz, float))):
        s = 2j * np.pi * f
        x = np.linalg.solve(s * np.eye(6) - a, b @ np.array([0.0, 1.0, s, s * s]))
        out[i] = x[RIG_STATES.index("z_p")]
    return out


def shaker_bandwidth_Hz(veh: Vehicle, rig: RigSpec) -> float:
    """-3 dB bandwidth of the loaded shaker's feedback loop [Hz] (python-control ``bandwidth``).

    Of the servo without its acceleration and load feedforward: the feedforward makes the
    model's tracking gain tend to 1 at every frequency (a real valve's bandwidth caps it),
    so the feedback loop is what corrects whatever the feedforward leaves.
    """
    return float(ct.bandwidth(shaker_tracking_tf(veh, rig, feedforward=False))) / (2.0 * math.pi)


def shaker_gain_deviation(veh: Vehicle, rig: RigSpec, f_max_Hz: float, n: int = 400) -> tuple[float, float]:
    """Largest ``| |z_p / z_r| - 1 |`` of the loaded shaker from 0 to ``f_max_Hz``.

    Returns
    -------
    (deviation, f_Hz)
        The deviation (fraction) and the frequency where it occurs [Hz]
        (:func:`shaker_tracking_response` on a linear grid of ``n`` points).
    """
    f = np.linspace(f_max_Hz / n, f_max_Hz, n)
    mag = np.abs(shaker_tracking_response(veh, rig, f))
    i = int(np.argmax(np.abs(mag - 1.0)))
    return float(abs(mag[i] - 1.0)), float(f[i])


def rig_modes(veh: Vehicle, rig: RigSpec) -> tuple[tuple[float, float], ...]:
    """Damped natural frequencies [Hz] and damping ratios of the body, wheel-hop and
    platform modes of the rig, in that order.

    With the shaker servo closed (references held). Each oscillatory eigenvalue pair is
    assigned to the mass its mode shape moves most (mass-weighted amplitude of the
    sprung carriage, unsprung carriage, platform; a one-to-one assignment), not by sort
    order: with a soft shaker the platform mode can sit below the wheel hop. A mass
    without an oscillatory mode (overdamped) gets ``(nan, nan)``.
    """
    from scipy.optimize import linear_sum_assignment

    eig, vec = np.linalg.eig(rig_state_space(veh, rig).A)
    osc = np.flatnonzero(eig.imag > 0)
    rows = [RIG_STATES.index(n) for n in ("z_s", "z_u", "z_p")]
    masses = np.array([veh.sprung_mass_kg, veh.unsprung_mass_kg, rig.shaker_moving_mass_kg])
    share = np.abs(vec[rows][:, osc]) * np.sqrt(masses)[:, None]
    share = share / share.sum(axis=0, keepdims=True)
    out = [(math.nan, math.nan)] * 3
    for dof, mode in zip(*linear_sum_assignment(-share)):
        e = eig[osc[mode]]
        out[dof] = (float(e.imag / (2 * np.pi)), float(-e.real / abs(e)))
    return tuple(out)


def apply_rig(spec: mujoco.MjSpec, veh: Vehicle, rig: RigSpec, physics_dt_s: float) -> None:
    """Write a vehicle (as the rig carries it) and a rig specification into a rig spec.

    Places the bodies at the static equilibrium (``qpos = 0``): the tire spring's free
    length carries ``(m_s + m_u) g``, the suspension spring's ``m_s g``; the frame's
    columns reach above the sprung carriage.
    """
    g = GRAVITY_MPS2
    r = veh.wheel_radius_m
    spec.option.timestep = physics_dt_s
    spec.option.gravity = [0.0, 0.0, -g]
    spec.body("chassis").mass = veh.sprung_mass_kg
    spec.body("hub").mass = veh.unsprung_mass_kg
    spec.body("shaker").mass = rig.shaker_moving_mass_kg
    tire = spec.tendon("tire")
    tire.stiffness = [veh.k_u_Npm, 0.0, 0.0]
    tire.damping = [veh.c_u_Nspm, 0.0, 0.0]
    d0 = veh.static_tire_load_N / veh.k_u_Npm
    if rig.tire == "unilateral":
        # Gravity is on: a dead band above the static deflection is the one-sided spring
        # (it pushes the static load at rest and nothing once the wheel leaves the platform).
        if veh.c_u_Nspm > 0:
            raise InputError(f"a unilateral tire needs c_u_Nspm = 0 (the {veh.name} vehicle's: {veh.c_u_Nspm:g})")
        tire.springlength = [d0, UNILATERAL_DEAD_BAND_M]
    else:
        tire.springlength = [d0, d0]
    susp = spec.tendon("suspension")
    susp.stiffness = [veh.k_s_Npm, 0.0, 0.0]
    susp.damping = [veh.c_s_Nspm, 0.0, 0.0]
    susp.springlength = [veh.sprung_mass_kg * g / veh.k_s_Npm] * 2
    susp.range = [-rig.suspension_stroke_m, rig.suspension_stroke_m]
    act = spec.actuator("actuator")
    act.ctrlrange = [-veh.actuator_limit_N, veh.actuator_limit_N]
    act.forcerange = [-rig.actuator_peak_force_N, rig.actuator_peak_force_N]
    kp, kv = shaker_gains(rig)
    pos, vel = spec.actuator("shaker_pos"), spec.actuator("shaker_vel")
    pos.gainprm[0], pos.biasprm[1] = kp, -kp
    vel.gainprm[0], vel.biasprm[2] = kv, -kv
    shaker = spec.joint("shaker_z")
    shaker.range = [-rig.shaker_stroke_m, rig.shaker_stroke_m]
    shaker.actfrcrange = [-rig.shaker_force_limit_N, rig.shaker_force_limit_N]
    for name, travel in (("chassis_z", rig.sprung_travel_m), ("hub_z", rig.unsprung_travel_m)):
        joint = spec.joint(name)
        joint.range = [-travel, travel]
        joint.frictionloss = rig.guide_friction_N
    # Geometry at rest: wheel on the platform (compressed by the static load), sprung
    # carriage above the wheel, frame around both.
    spec.body("shaker").pos = [0.0, 0.0, PLATFORM_TOP_M]
    spec.geom("wheel").size[0] = r
    hub_z = PLATFORM_TOP_M + r - veh.static_tire_load_N / veh.k_u_Npm
    spec.body("hub").pos = [0.0, 0.0, hub_z]
    chassis_z = hub_z + r + CARRIAGE_GAP_M
    spec.body("chassis").pos = [0.0, 0.0, chassis_z]
    stack = spec.geom("chassis_stack")
    top = chassis_z + stack.pos[2] + stack.size[2] + rig.sprung_travel_m + COLUMN_HEADROOM_M
    for name in ("frame_column_left", "frame_column_right"):
        col = spec.geom(name)
        col.size[2] = 0.5 * top
        col.pos[2] = 0.5 * top
    head = spec.geom("frame_crosshead")
    head.pos[2] = top + head.size[2]


# Extra readings of RigPlant.measure after model.MEASURED.
RIG_MEASURED = (
    "shaker_z_m",
    "shaker_zd_mps",
    "shaker_zdd_mps2",
    "shaker_force_N",
    "tire_defl_m",
    "tire_defl_rate_mps",
    "peak_shaker_zd_mps",
    "peak_shaker_zdd_mps2",
    "peak_shaker_force_N",
    "peak_actuator_rate_mps",
    "peak_floor_load_N",
    "peak_frame_load_N",
    "peak_stop_force_N",
    "stop_impacts",
)


class RigPlant(Plant):
    """The compiled test rig with the idealized plant's interface for the stepping loop.

    :meth:`set_road` commands the shaker servo (reference height and rate) before every
    physics step; the platform follows with the servo's dynamics. :meth:`measure`
    returns the seven :data:`~quartercar_mj.plants.ideal.MEASURED` values (heights from the
    static equilibrium, accelerations without gravity) followed by :data:`RIG_MEASURED`:
    the platform's height, rate, acceleration and servo force, the tire deflection and
    its rate, and the peaks of ``|zd_p|``, ``|zdd_p|``, ``|F_shaker|``, the actuator
    rate ``|zd_s - zd_u|``, the floor load (weight and inertia forces of the moving
    masses, ``sum m (zdd + g)``), the frame load (the carriages' guide friction and end
    stops on the columns) and the end stops' force (every joint and tendon limit) over
    the physics steps since the previous reading (a 1 kHz data logger's view at the
    default step; cleared by each reading), and how many end-stop impacts (a stop coming
    into contact) began in them.

    Attributes
    ----------
    model, data, spec
    vehicle : Vehicle
        As the rig carries it (see :func:`represent`).
    rig : RigSpec
    tire : str
        ``"ideal"``: a tire spring on a shaker, the road prescribed in time.
    command_delay_s : float
        Time between :meth:`set_force` and the force acting (default 0) [s]: a hardware
        loop's sensor-to-actuator latency (the validation's latency check). A delay of
        ``(m + f)`` physics steps (``0 <= f < 1``) holds the previous force for ``m``
        steps, applies ``f`` of it and ``1 - f`` of the new one over the next (the same
        impulse as the switch within that step), then the new one.
    damper : SemiActiveDamper or None
        The semi-active damper in place of the force actuator (:func:`build_rig`).
    """

    tire = "ideal"
    EXTRA_MEASURED = RIG_MEASURED
    n_record = len(MEASURED) + len(RIG_MEASURED)  # length of measure()'s output

    def __init__(self, model: mujoco.MjModel, spec: mujoco.MjSpec, vehicle: Vehicle, rig: RigSpec) -> None:
        self.model, self.spec, self.vehicle, self.rig = model, spec, vehicle, rig
        self.data = mujoco.MjData(model)
        m = model
        self._act = int(m.actuator("actuator").id)
        self._pos = int(m.actuator("shaker_pos").id)
        self._vel = int(m.actuator("shaker_vel").id)
        kp, _ = shaker_gains(rig)
        # The servo's integrator holds the static load: a constant position offset.
        self._hold_m = static_shaker_load_N(vehicle, rig) / kp
        sens = {
            name: int(m.sensor(name).adr[0])
            for name in (
                "z_s",
                "zd_s",
                "chassis_acc",
                "z_u",
                "zd_u",
                "hub_acc",
                "force",
                "z_p",
                "zd_p",
                "shaker_acc",
                "shaker_force",
                "tire_defl",
                "tire_defl_rate",
            )
        }
        idx = [
            sens["z_s"],
            sens["zd_s"],
            sens["chassis_acc"] + 2,
            sens["z_u"],
            sens["zd_u"],
            sens["hub_acc"] + 2,
            sens["force"],
            sens["z_p"],
            sens["zd_p"],
            sens["shaker_acc"] + 2,
            sens["shaker_force"],
            sens["tire_defl"],
            sens["tire_defl_rate"],
        ]
        self._sensor_idx = np.array(idx, dtype=int)
        self._offset = np.zeros(len(idx))
        self._offset[[2, 5, 9]] = float(np.linalg.norm(m.opt.gravity))  # accelerometers read +g at rest
        self._peak_idx = np.array(
            [
                sens["zd_p"],
                sens["shaker_acc"] + 2,
                sens["shaker_force"],
                sens["zd_s"],
                sens["zd_u"],
                sens["hub_acc"] + 2,
                sens["chassis_acc"] + 2,
            ],
            dtype=int,
        )
        self._g = float(self._offset[2])
        self._ff = int(m.actuator("shaker_ff").id)
        self._dt = float(m.opt.timestep)
        self._qpos = [int(m.joint(n).qposadr[0]) for n in ("shaker_z", "hub_z")]
        self._dof = [int(m.joint(n).dofadr[0]) for n in ("shaker_z", "hub_z", "chassis_z")]
        self._masses = (rig.shaker_moving_mass_kg, vehicle.unsprung_mass_kg, vehicle.sprung_mass_kg)
        self._acc_ff_kg = rig.shaker_acceleration_feedforward * rig.shaker_moving_mass_kg
        self._load_gain = rig.shaker_load_compensation
        self._unilateral = rig.tire == "unilateral"
        self._static_tire_N = vehicle.static_tire_load_N
        self.command_delay_s = 0.0
        self.damper: SemiActiveDamper | None = None
        self.reset()

    @property
    def static_shaker_force_N(self) -> float:
        """Servo force holding the rig at rest [N]."""
        return static_shaker_load_N(self.vehicle, self.rig)

    def reset(self) -> None:
        """Back to static equilibrium (all heights zero), servo holding the static load."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.ctrl[self._pos] = self._hold_m
        d.ctrl[self._vel] = 0.0
        d.ctrl[self._ff] = 0.0
        mujoco.mj_forward(m, d)
        self._clear_peaks()
        self._zd_ref_prev = 0.0
        self._at_stop = False
        self._steps = 0
        self._applied = 0.0
        self._queued: collections.deque[tuple[int, float, float]] = collections.deque()

    def _clear_peaks(self) -> None:
        # |zd_p|, |zdd_p|, |F_shaker|, |zd_s - zd_u|, floor load, frame load, stop force, impacts
        self._peaks = [0.0] * 8

    def set_road(self, z_r_m: float, zd_r_mps: float, zdd_r_mps2: float = 0.0) -> None:
        """Command the shaker to the road's mean height and rate over the next physics step
        (the servo holds them; the curvature is not used).

        The feedforward force: the reference's acceleration (the change of the rate over
        the step, the second difference of the heights) times the platform mass times
        :attr:`RigSpec.shaker_acceleration_feedforward`, plus the dynamic tire load on the
        platform (a load cell's reading of the current state) times
        :attr:`RigSpec.shaker_load_compensation`. Also folds the readings of the step just
        taken into the running peaks.
        """
        self._fold_peaks()
        d, v = self.data, self.vehicle
        ctrl = d.ctrl
        queued = self._queued
        while queued and queued[0][0] <= self._steps:
            step, force, old = queued[0]
            if step == self._steps and old > 0.0:  # the switch falls inside this step
                ctrl[self._act] = old * self._applied + (1.0 - old) * force
                break
            queued.popleft()
            ctrl[self._act] = self._applied = force
        self._steps += 1
        ctrl[self._pos] = z_r_m + self._hold_m
        ctrl[self._vel] = zd_r_mps
        zdd_ref = (zd_r_mps - self._zd_ref_prev) / self._dt
        self._zd_ref_prev = zd_r_mps
        z_p, z_u = d.qpos[self._qpos[0]], d.qpos[self._qpos[1]]
        zd_p, zd_u = d.qvel[self._dof[0]], d.qvel[self._dof[1]]
        tire_load = v.k_u_Npm * (z_p - z_u) + v.c_u_Nspm * (zd_p - zd_u)  # on the platform, downward
        if self._unilateral and tire_load < -self._static_tire_N:  # the wheel off the platform
            tire_load = -self._static_tire_N
        ctrl[self._ff] = self._acc_ff_kg * zdd_ref + self._load_gain * tire_load

    def after_tick(self) -> None:
        """Fold the tick's last physics step into the peaks (see :meth:`_fold_peaks`)."""
        self._fold_peaks()

    def _fold_peaks(self) -> None:
        """Fold the current sensor readings into the running peaks.

        After ``mj_step`` the sensors hold the state the step started from, so the
        stepping loop calls this once more after a tick's last physics step: otherwise
        that step's start state would never be seen (the next tick's ``mj_forward``
        overwrites the sensors).
        """
        # Runs every physics step: one fancy index and plain float comparisons (half the
        # cost of per-element numpy indexing with abs/max).
        d = self.data
        zd_p, acc_p, f_p, zd_s, zd_u, acc_u, acc_s = d.sensordata[self._peak_idx].tolist()
        mp, mu, ms = self._masses
        floor = mp * acc_p + mu * acc_u + ms * acc_s  # accelerometers read zdd + g
        acc_p -= self._g
        rate = zd_s - zd_u
        # Frame load: the constraint forces on the carriages (guide friction, their end
        # stops); the suspension stop acts on both with opposite signs and cancels.
        frame = d.qfrc_constraint[self._dof[1]] + d.qfrc_constraint[self._dof[2]]
        p = self._peaks
        for i, x in enumerate((zd_p, acc_p, f_p, rate, floor, frame)):
            if x < 0.0:
                x = -x
            if x > p[i]:
                p[i] = x
        if d.nl:  # a joint or tendon limit is active: an end stop carries load
            start = d.ne + d.nf
            stop = float(np.abs(d.efc_force[start : start + d.nl]).sum())
            if stop > p[6]:
                p[6] = stop
            if not self._at_stop:
                p[7] += 1.0
            self._at_stop = True
        else:
            self._at_stop = False

    def set_force(self, force_N: float) -> None:
        """Command the active actuator; with :attr:`command_delay_s` above 0 (a hardware
        loop's sensor-to-actuator latency) the force takes effect that much later
        (the previous command acts until then; before the first, none). With the
        semi-active :attr:`damper` the command becomes its clipped-optimal damping at the
        suspension velocity now."""
        if self.damper is not None:
            v = float(self.data.actuator_velocity[self._act])
            force_N = damping_command(self.damper, force_N, v)
        if self.command_delay_s > 0.0:
            steps = self.command_delay_s / self._dt
            whole = math.floor(steps + 1e-9)
            old = max(steps - whole, 0.0) if steps - whole > 1e-9 else 0.0
            self._queued.append((self._steps + whole, force_N, old))
        else:
            self.data.ctrl[self._act] = force_N

    def measure(self) -> np.ndarray:
        """Readings in ``MEASURED + RIG_MEASURED`` order, shape (21,); clears the peaks.

        The peaks cover the physics steps since the previous reading and the current
        state's rates, accelerations and forces.
        """
        out = np.empty(self.n_record)
        base = self.data.sensordata[self._sensor_idx] - self._offset
        out[: len(base)] = base
        cur = (abs(base[8]), abs(base[9]), abs(base[10]), abs(base[1] - base[4]))
        out[len(base) :] = [max(a, b) for a, b in zip(self._peaks, cur)] + self._peaks[4:]
        self._clear_peaks()
        return out

    def tire_force_N(self, tire_defl_m: np.ndarray, tire_defl_rate_mps: np.ndarray) -> np.ndarray:
        """Tire load [N], compression positive: static load plus the spring/damper force.

        A bilateral tire spring (:attr:`RigSpec.tire`) can pull: a negative value marks
        where a real tire would have left the platform. A unilateral one's load is never
        negative (0 off the platform).
        """
        v = self.vehicle
        force = v.static_tire_load_N - v.k_u_Npm * np.asarray(tire_defl_m) - v.c_u_Nspm * np.asarray(tire_defl_rate_mps)
        return np.maximum(force, 0.0) if self._unilateral else force

    def tire_columns(self, rec: np.ndarray, road_m: np.ndarray, road_rate_mps: np.ndarray) -> dict[str, np.ndarray]:
        """Trajectory columns of the rig from the recorded measurements ``rec`` (n, 21).

        ``tire_defl_m`` is measured against the platform (not the commanded road);
        the shaker's columns and the per-tick peaks follow.
        """
        n = len(MEASURED)
        cols = {name: rec[:, n + i] for i, name in enumerate(RIG_MEASURED)}
        force = self.tire_force_N(cols["tire_defl_m"], cols.pop("tire_defl_rate_mps"))
        return {"tire_force_N": force, "liftoff": (force <= 0.0).astype(float), **cols}

    def describe(self) -> dict:
        """Rig construction for the run record."""
        kp, kv = shaker_gains(self.rig)
        return {
            "plant": "rig",
            "rig": self.rig.to_dict(),
            "shaker_kp_Npm": kp,
            "shaker_kv_Nspm": kv,
            "static_shaker_force_N": self.static_shaker_force_N,
            "shaker_bandwidth_loaded_Hz": shaker_bandwidth_Hz(self.vehicle, self.rig),
        }


def check_buildable(veh: Vehicle, rig: RigSpec, physics_dt_s: float) -> None:
    """Refuse a rig that cannot carry ``veh`` or cannot be stepped at ``physics_dt_s``.

    Cheap (linear model only), so studies check every vehicle before running any case.

    Raises
    ------
    InputError
        A non-positive step, a loaded-rig mode too fast for RK4 at this step, or a rig
        weight above the shaker's force limit.
    """
    if not (isinstance(physics_dt_s, (int, float)) and math.isfinite(physics_dt_s) and physics_dt_s > 0):
        raise InputError(f"physics_dt_s={physics_dt_s!r} must be a finite number > 0")
    # The fastest mode of the loaded rig, not the servo alone: the tire spring stiffens
    # the platform (sqrt((kp + k_u) / m_p)), which matters for a light platform.
    wn_dt = float(np.max(np.abs(np.linalg.eigvals(rig_state_space(veh, rig).A)))) * physics_dt_s
    if wn_dt > MAX_SERVO_WN_DT:
        raise InputError(
            f"the rig's fastest mode (shaker_bandwidth_Hz={rig.shaker_bandwidth_Hz:g}, "
            f"shaker_moving_mass_kg={rig.shaker_moving_mass_kg:g}) needs a physics step below "
            f"{MAX_SERVO_WN_DT * physics_dt_s / wn_dt:.3g} s (physics_dt_s={physics_dt_s:g} gives "
            f"|lambda| dt = {wn_dt:.3g} > {MAX_SERVO_WN_DT:g})"
        )
    too_heavy = overload(veh, rig)
    if too_heavy:
        raise InputError(too_heavy)


def build_rig(
    veh: Vehicle,
    rig: RigSpec | None = None,
    physics_dt_s: float = 1e-3,
    mjcf_path: str | Path | None = None,
    options: PlantOptions | None = None,
) -> RigPlant:
    """Build the test rig carrying a vehicle.

    Parameters
    ----------
    veh : Vehicle
        The vehicle as the rig carries it (see :func:`represent`).
    rig : RigSpec, optional
        Default: the vehicle's default configuration
        (:func:`quartercar_mj.rig_spec.configuration` of its name).
    physics_dt_s : float
        MuJoCo step [s] (RK4).
    mjcf_path : path, optional
        Alternative to ``quartercar_mj/mjcf/scene_rig.xml``, naming the same elements.
    options : PlantOptions, optional
        Actuator bandwidth or the semi-active damper on the rig's suspension actuator
        (:mod:`~quartercar_mj.plants.actuation`; the damping range in the rig's own N s/m).

    Returns
    -------
    RigPlant
        At static equilibrium.
    """
    rig = rig if rig is not None else configuration(veh.name)
    path = Path(mjcf_path) if mjcf_path is not None else RIG_SCENE
    spec = load_spec(path)
    check_required(
        spec,
        str(path),
        (
            ("joint", "shaker_z"),
            ("body", "shaker"),
            ("tendon", "tire"),
            ("actuator", "shaker_pos"),
            ("actuator", "shaker_vel"),
            ("actuator", "shaker_ff"),
            ("geom", "wheel"),
            ("geom", "chassis_stack"),
            ("geom", "frame_column_left"),
            ("geom", "frame_column_right"),
            ("geom", "frame_crosshead"),
            ("sensor", "hub_acc"),
            ("sensor", "z_p"),
            ("sensor", "zd_p"),
            ("sensor", "shaker_acc"),
            ("sensor", "shaker_force"),
            ("sensor", "tire_defl"),
            ("sensor", "tire_defl_rate"),
        ),
        purpose="test rig",
    )
    check_buildable(veh, rig, physics_dt_s)
    apply_rig(spec, veh, rig, physics_dt_s)
    options = options if options is not None else PlantOptions()
    apply_actuation(spec, options)
    model = compile_spec(spec, path)
    plant = RigPlant(model, spec, veh, rig)
    plant.damper = options.damper
    return plant


__all__ = [
    "MASS_MODES",
    "RIG_MEASURED",
    "RIG_SCENE",
    "RigPlant",
    "RigSpec",
    "apply_rig",
    "bandwidth_factor",
    "build_rig",
    "check_buildable",
    "mass_scale",
    "overload",
    "represent",
    "rig_modes",
    "rig_state_space",
    "shaker_bandwidth_Hz",
    "shaker_gain_deviation",
    "shaker_gains",
    "shaker_tracking_response",
    "shaker_tracking_tf",
    "static_shaker_load_N",
]
