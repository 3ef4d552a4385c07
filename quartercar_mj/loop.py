"""The one stepping loop: MuJoCo physics, a controller at the control rate, a record per tick.

Every run goes through :func:`drive`: ordinary runs (:func:`quartercar_mj.sim.simulate`),
the identification experiment (:mod:`quartercar_mj.identification`) and the rig's sine
dwell (:func:`quartercar_mj.rig.checks.dwell_gain`). Its timing, per control tick ``k`` at
``t_k = k * control_dt_s``, is documented here once:

1. ``mj_forward`` refreshes the named sensors at ``t_k`` and :meth:`Plant.measure` reads
   them; the controller gets an :class:`~quartercar_mj.controllers.Observation` (the
   chassis acceleration is still under ``u_{k-1}``) and the road preview it asked for. A
   plant that integrates its road (:attr:`Plant.integrates_road`: the idealized car's
   road slide) has the road of the tick's first physics step written before this
   ``mj_forward`` (but on a tick with a road jump), so the sensors read the slide as that
   step starts it: the prescribed input at ``t_k``, not what the previous step's
   integration left (the two differ where the road's line changes between steps; of the
   readings only the hub's acceleration feels it). Nothing moves between this
   ``mj_forward`` and the first step, so the compiled loop takes that step's position and
   velocity stages from it (``mj_step``'s own sequence, with ``mj_forwardSkip``).
2. The command is saturated at the vehicle's actuator limit and held (zero-order hold) for
   the tick's ``substeps`` physics steps.
3. The road over each physics step ``[t_i, t_i + h)`` is given by its exact mean height
   over the step, its mean rate and its curvature (the second difference of the heights
   at the step's start, middle and end) (:class:`RoadInput`; :meth:`Plant.set_road` before the step, where the road is
   an input). The idealized car moves its road slide along that parabola, so RK4
   integrates a road with the right mean, rate and curvature over every step: the error
   against the continuous-time model falls as ``h^3`` to ``h^4`` on smooth roads
   (docs/architecture.md). The rig's shaker holds the mean and the mean rate (a jump
   included) as its reference. On the idealized car a road discontinuity (the curb's rise
   and drop) splits the physics step containing it at its true time ``t* = x / v``: the
   road slide jumps there (:meth:`Plant.road_jump` adds the tire damper's impulse), so
   the jump acts exactly then. Where the road is one straight line
   over a whole tick (the curb's level stretches), a plant that integrates its road
   (:attr:`Plant.integrates_road`) runs the tick's steps inside MuJoCo in one call. On the
   contact tires the road is geometry and the substeps of a tick always run inside
   MuJoCo at once.
4. Row ``k`` of the record holds what the sensors read at ``t_k`` (the controller's
   observation, as a rig's data logger samples it) and, in column :data:`FORCE`, the force
   applied over ``[t_k, t_{k+1})`` (the actuator-force sensor after the tick's first
   physics step). Scoring the report's objective on these causal samples scores what each
   controller sees and optimizes; sampling the acceleration just after the force step
   instead adds the intersample jump ``(u_k - u_{k-1}) / m_s`` to every sample.
5. :meth:`Plant.after_tick` runs after the tick's last physics step.

Instability is detected the same way on both paths (this loop and the compiled one,
:mod:`quartercar_mj.compiled`): MuJoCo's automatic reset on an unstable state is off for the
run (:func:`autoreset_off`), so a blown-up state stays blown up; the sensors read at a tick
that are non-finite, or a height past :data:`DIVERGENCE_LIMIT_M`, stop the run there
(:func:`diverged`: MuJoCo's warning named if it counted one, else the heights), and the
warnings are checked once more after the last tick (:func:`check_stable`).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from .controllers import Controller, LinearLaw, Observation
from .controllers.base import OBSERVED
from .errors import ControllerError, UnstableRunError
from .plants.base import CompiledIO, Plant, RoadProgram
from .plants.ideal import MEASURED
from .road_sampling import RoadInput, Split

# Index of the actuator force in Plant.measure() (plants.ideal.MEASURED order).
FORCE = 6

# Ticks the compiled loop runs per call (about 0.2 s of stepping at 4 physics steps a
# tick): between calls Python handles signals, so Ctrl-C stops a long run within that.
COMPILED_CHUNK_TICKS = 10_000

# A state this far from equilibrium means the run diverged [m].
DIVERGENCE_LIMIT_M = 100.0

# MuJoCo's instability warnings: on a non-finite or huge qpos/qvel/qacc, mj_step resets
# the data to the initial state and counts the warning, so a diverged run would
# otherwise continue from rest and look complete.
UNSTABLE_WARNINGS = tuple(
    int(w)
    for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)
)


def check_stable(data: mujoco.MjData, t_s: float) -> None:
    """Raise :class:`UnstableRunError` if MuJoCo reset ``data`` after an instability.

    Parameters
    ----------
    data : mujoco.MjData
    t_s : float
        Time of the tick [s], for the message.
    """
    for w in UNSTABLE_WARNINGS:
        if data.warning[w].number:
            raise UnstableRunError(f"MuJoCo reported an unstable state ({mujoco.mjtWarning(w).name}) at t={t_s:.3f} s")


def diverged(data: mujoco.MjData, t_s: float, z_s_m: float, z_u_m: float) -> UnstableRunError:
    """The error of a run whose sensors at tick time ``t_s`` [s] read non-finite or past
    :data:`DIVERGENCE_LIMIT_M` (chassis and hub heights ``z_s_m``, ``z_u_m`` [m]).

    Raises
    ------
    UnstableRunError
        Naming MuJoCo's instability warning, when it counted one (:func:`check_stable`).
    """
    check_stable(data, t_s)
    return UnstableRunError(f"run diverged at t={t_s:.3f} s (z_s={z_s_m:.3g} m, z_u={z_u_m:.3g} m)")


@contextlib.contextmanager
def autoreset_off(model: mujoco.MjModel):
    """MuJoCo's automatic reset on an unstable state off for a run: the state stays
    non-finite (or huge) for the next tick's sensors to show, on both loops alike (the
    compiled loop cannot see a reset: it cannot read ``mjData.time``). The warning is
    still counted (:func:`check_stable` names it)."""
    saved = model.opt.disableflags
    model.opt.disableflags = saved | int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    try:
        yield
    finally:
        model.opt.disableflags = saved


def _split_step(m: mujoco.MjModel, d: mujoco.MjData, plant: Plant, split: Split, h: float) -> None:
    """A physics step with a road jump in it: a MuJoCo step for each non-empty part, the
    jump between them (:meth:`Plant.road_jump`)."""
    try:
        if split.before is not None:
            m.opt.timestep = split.fraction * h
            plant.set_road(*split.before, 0.0)
            mujoco.mj_step(m, d)
        plant.road_jump(split.jump_m)
        if split.after is not None:
            m.opt.timestep = (1.0 - split.fraction) * h
            plant.set_road(*split.after, 0.0)
            mujoco.mj_step(m, d)
    finally:
        m.opt.timestep = h


def _split_tick(
    m: mujoco.MjModel, d: mujoco.MjData, plant: Plant, road: RoadInput, i0: int, sub: int, h: float
) -> float:
    """The physics steps ``i0 .. i0 + sub`` of a tick with a road jump in one of them; the
    applied force after its first step (record column :data:`FORCE`)."""
    force = math.nan
    for i in range(i0, i0 + sub):
        split = road.splits.get(i)
        if split is not None:
            _split_step(m, d, plant, split, h)
        else:
            plant.set_road(road.z_step_m[i], road.zd_step_mps[i], road.zdd_step_mps2[i])
            mujoco.mj_step(m, d)
        if i == i0:
            force = float(plant.measure()[FORCE])
    return force


@dataclass(frozen=True)
class TickRecord:
    """What :func:`drive` recorded.

    Attributes
    ----------
    measured : ndarray, shape (n_ticks, n_record)
        :meth:`Plant.measure` at each tick, column :data:`FORCE` the applied force.
    command_N : ndarray, shape (n_ticks,)
        The controller's command before saturation [N].
    internals : dict of str to ndarray
        Controller internals (:meth:`Controller.internals`) per tick, NaN where absent.
    """

    measured: np.ndarray
    command_N: np.ndarray
    internals: dict[str, np.ndarray]


class Halt(RuntimeError):
    """Raised by a controller to end a run before its last tick (``hil serve``'s safe stop).

    :func:`drive` attaches the ticks before the one that raised as :attr:`partial` and
    re-raises; :func:`quartercar_mj.sim.simulate` attaches the run up to there as
    :attr:`result` (``None`` if it stopped at the first tick).
    """

    partial: TickRecord | None = None
    result: Any = None


def drive(
    plant: Plant,
    ctrl: Controller,
    road: RoadInput,
    *,
    n_ticks: int,
    substeps: int,
    control_dt_s: float,
    speed_mps: float,
    force_limit_N: float,
    n_preview: int = 0,
    record_internals: bool = True,
    compiled: bool = True,
    sensors: SensorModel | None = None,
) -> TickRecord:
    """Step ``plant`` under ``ctrl`` for ``n_ticks`` control ticks (timing: module docstring).

    The plant is stepped from its current state (callers reset it). Where the
    controller's law over the run is one :class:`~controllers.base.LinearLaw` and the
    plant offers :meth:`Plant.compiled_io`, the same loop runs in compiled code
    (:mod:`quartercar_mj.compiled`); the controller is then not called.

    Parameters
    ----------
    plant : Plant
    ctrl : Controller
        Called once per tick with an :class:`Observation`; returns the force [N].
    road : RoadInput
        Sampled for at least ``n_ticks`` ticks (and ``n_preview`` more at the ticks).
    n_ticks, substeps : int
        Control ticks, and physics steps per tick.
    control_dt_s : float
        Control period [s].
    speed_mps : float
        Forward speed reported in the observation [m/s].
    force_limit_N : float
        Actuator saturation [N].
    n_preview : int
        Road samples past the current tick in each observation.
    record_internals : bool
        Record :meth:`Controller.internals` every tick.
    compiled : bool
        Allow the compiled loop (``False``: always call the controller from Python).
    sensors : SensorModel, optional
        Noise and bias added to the controller's observation (never to the record); the
        Python loop runs then.

    Raises
    ------
    UnstableRunError
        Non-finite or diverged state, a non-finite command, or a MuJoCo instability.
    ControllerError
        The controller returned something that is not a number (or a user's controller
        failed: :mod:`quartercar_mj.guard`).
    Halt
        The controller ended the run; its ``partial`` holds the ticks before.
    """
    n, sub, dt_c, lim = n_ticks, substeps, control_dt_s, force_limit_N
    if compiled and sensors is None:
        fast = _compiled_parts(plant, ctrl, road, n, sub, n_preview)
        if fast is not None:
            with autoreset_off(plant.model):
                return _drive_compiled(plant, ctrl.name, fast, road, n, sub, dt_c, lim, n_preview, record_internals)
    with autoreset_off(plant.model):
        return _drive_python(plant, ctrl, road, n, sub, dt_c, speed_mps, lim, n_preview, record_internals, sensors)


def _drive_python(
    plant, ctrl, road, n, sub, dt_c, speed_mps, lim, n_preview, record_internals, sensors=None
) -> TickRecord:
    """:func:`drive` calling the controller from Python every tick."""
    m, d = plant.model, plant.data
    rec = np.empty((n, plant.n_record))
    cmd = np.empty(n)
    internals: dict[str, np.ndarray] = {}
    step, forward, measure = mujoco.mj_step, mujoco.mj_forward, plant.measure
    set_road = plant.set_road if plant.per_step_road else None
    after_tick = plant.after_tick
    z_step, zd_step, zdd_step = road.z_step_m, road.zd_step_mps, road.zdd_step_mps2
    z_tick, zd_tick = road.z_tick_m, road.zd_tick_mps
    # Jumps are timed where the plant moves its road; a plant that holds the road over a
    # step sees a jump as the step's rate, and a road of geometry has its edges already.
    splits = road.splits if plant.integrates_road else {}
    split_ticks = {i // sub for i in splits}
    whole = road.one_line if plant.integrates_road else np.zeros(n, bool)
    h = float(m.opt.timestep)

    # The per-step road as ready-made writes (no call or arithmetic per step), where the
    # plant offers them; the straight ticks and the split steps still go through set_road.
    program = plant.road_program(z_step, zd_step, zdd_step) if set_road is not None else None
    if program is not None:
        (q_t, q_i), (v_t, v_i), (f_t, f_i) = program.targets
        q_vals, v_vals, f_vals = (v.tolist() for v in program.values)  # floats: cheaper to index
    # The observation's road as Python floats, read once per tick.
    z_tick_l, zd_tick_l = z_tick[: n + 1].tolist(), zd_tick[:n].tolist()
    internals_of = ctrl.internals if record_internals else None
    isfinite, limit = math.isfinite, DIVERGENCE_LIMIT_M
    # A plant that integrates its road has the tick's first road write before the tick's
    # observation, but on a tick with a jump (module docstring, step 1).
    early = plant.integrates_road and set_road is not None

    for k in range(n):
        i0 = k * sub
        pre = early and k not in split_ticks
        if pre and set_road is not None:  # (set_road is there when early is true)
            if whole[k]:
                set_road(z_step[i0], zd_step[i0], 0.0)
            elif program is not None:
                q_t[q_i] = q_vals[i0]
                v_t[v_i] = v_vals[i0]
                f_t[f_i] = f_vals[i0]
            else:
                set_road(z_step[i0], zd_step[i0], zdd_step[i0])
        forward(m, d)
        y = measure()
        # One sum is finite exactly when every reading is (a cheap test, every tick).
        if not (isfinite(y.sum()) and abs(y[0]) < limit and abs(y[3]) < limit):
            raise diverged(d, k * dt_c, y[0], y[3])
        if sensors is None:
            y0, y1, y2, y3, y4 = y[:5].tolist()
            r0, r1 = z_tick_l[k], zd_tick_l[k]
        else:
            y0, y1, y2, y3, y4, r0, r1 = sensors.view(y[:5], z_tick_l[k], zd_tick_l[k]).tolist()
        obs = Observation(k * dt_c, y0, y1, y2, y3, y4, r0, r1, z_tick[k + 1 : k + 1 + n_preview], speed_mps)
        try:
            u_raw = ctrl(obs)
        except Halt as stop:
            stop.partial = TickRecord(
                rec[:k].copy(), cmd[:k].copy(), {key: col[:k].copy() for key, col in internals.items()}
            )
            raise
        try:
            u_cmd = float(u_raw)
        except (TypeError, ValueError):
            raise ControllerError(
                f"controller {ctrl.name!r} returned {u_raw!r} at t={k * dt_c:.3f} s (tick {k}), not a force [N]"
            ) from None
        if not isfinite(u_cmd):
            raise UnstableRunError(f"controller {ctrl.name!r} returned a non-finite force at t={k * dt_c:.3f} s")
        cmd[k] = u_cmd
        plant.set_force(min(max(u_cmd, -lim), lim))
        rec[k] = y
        if set_road is None or whole[k]:
            # The road is geometry, or one line over the tick that the plant integrates.
            if set_road is not None and not pre:
                set_road(z_step[i0], zd_step[i0], 0.0)
            step(m, d)
            rec[k, FORCE] = measure()[FORCE]
            if sub > 1:
                step(m, d, sub - 1)
        elif k in split_ticks:
            rec[k, FORCE] = _split_tick(m, d, plant, road, i0, sub, h)
        elif program is not None:
            if not pre:
                q_t[q_i] = q_vals[i0]
                v_t[v_i] = v_vals[i0]
                f_t[f_i] = f_vals[i0]
            step(m, d)
            rec[k, FORCE] = measure()[FORCE]
            for i in range(i0 + 1, i0 + sub):
                q_t[q_i] = q_vals[i]
                v_t[v_i] = v_vals[i]
                f_t[f_i] = f_vals[i]
                step(m, d)
        else:
            if not pre:
                set_road(z_step[i0], zd_step[i0], zdd_step[i0])
            step(m, d)
            rec[k, FORCE] = measure()[FORCE]
            for i in range(i0 + 1, i0 + sub):
                set_road(z_step[i], zd_step[i], zdd_step[i])
                step(m, d)
        after_tick()
        if internals_of is not None:
            for key, value in internals_of().items():
                col = internals.get(key)
                if col is None:
                    col = internals[key] = np.full(n, np.nan)
                col[k] = value
    check_stable(d, n * dt_c)
    return TickRecord(rec, cmd, internals)


class SensorModel:
    """What the controller's sensors add to the truth: a bias and seeded white noise per
    observation field (:data:`~quartercar_mj.controllers.base.OBSERVED` order).

    Parameters
    ----------
    std, bias : array_like, shape (7,)
        Noise standard deviation and constant offset per field, in its unit.
    seed : int
        The run's seed; the noise is its own stream of it (:data:`SENSOR_STREAM`), so it
        draws the same numbers run to run and leaves every other random element alone.
    """

    def __init__(self, std, bias, seed: int) -> None:
        self.std = np.asarray(std, float).reshape(len(OBSERVED))
        self.bias = np.asarray(bias, float).reshape(len(OBSERVED))
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), SENSOR_STREAM]))
        self._noisy = bool(self.std.any())

    @classmethod
    def of(cls, options, seed: int) -> SensorModel | None:
        """The model of a :class:`~quartercar_mj.spec.PlantOptions`, ``None`` when the
        controller sees the truth."""
        if options.observes_truth:
            return None
        col = {name: i for i, name in enumerate(OBSERVED)}
        std, bias = np.zeros(len(OBSERVED)), np.zeros(len(OBSERVED))
        for name, value in options.sensor_noise:
            std[col[name]] = value
        for name, value in options.sensor_bias:
            bias[col[name]] = value
        return cls(std, bias, seed)

    def view(self, sensed: np.ndarray, road_m: float, road_rate_mps: float) -> np.ndarray:
        """The seven observed values as the controller reads them this tick, shape (7,)."""
        out = np.empty(len(OBSERVED))
        out[:5] = sensed
        out[5], out[6] = road_m, road_rate_mps
        out += self.bias
        if self._noisy:
            out += self.std * self.rng.standard_normal(len(OBSERVED))
        return out


# Stream of the run's seed that the sensor noise draws from (SeedSequence entropy).
SENSOR_STREAM = 0x5E4501


class CompiledPathError(RuntimeError):
    """A plant or law that offers the compiled loop breaks one of its preconditions: a bug
    in that plant or controller (the compiled loop would silently compute another run), not
    bad input."""


@dataclass(frozen=True)
class CompiledPlan:
    """What the compiled loop runs on, its preconditions checked (:func:`_compiled_parts`).

    Attributes
    ----------
    io : CompiledIO
    law : LinearLaw
    program, line_program : RoadProgram
        The road's per-step writes, and those of straight ticks (no curvature).
    """

    io: CompiledIO
    law: LinearLaw
    program: RoadProgram
    line_program: RoadProgram


def _compiled_parts(plant: Plant, ctrl: Controller, road: RoadInput, n: int, sub: int, n_preview: int):
    """The :class:`CompiledPlan` when the compiled loop runs this plant under this
    controller, ``None`` for the Python loop.

    The compiled loop is taken where the plant offers :meth:`Plant.compiled_io`, the
    controller a :meth:`~Controller.linear_law` and Numba is there; otherwise the Python loop
    runs, as by design. What the compiled loop then relies on is asserted here
    (:func:`compiled_preconditions`).

    Raises
    ------
    CompiledPathError
        A precondition fails.
    """
    io = plant.compiled_io()
    if io is None:
        return None
    law = ctrl.linear_law()
    if law is None:
        return None
    from . import compiled

    if not compiled.available():
        return None
    return compiled_preconditions(plant, io, law, road, n, sub, n_preview)


def compiled_preconditions(
    plant: Plant, io: CompiledIO, law: LinearLaw, road: RoadInput, n: int, sub: int, n_preview: int
) -> CompiledPlan:
    """Check what the compiled loop (:mod:`quartercar_mj.compiled`) assumes of a plant,
    its law and the road, where :func:`drive` decides to take it.

    The compiled tick is: ``mj_forward``, the seven :data:`MEASURED` sensor entries read,
    one ``data.ctrl`` entry written with the force, the road slide's ``qpos``, ``qvel`` and
    ``qfrc_applied`` written before each ``mj_step``, and nothing after the tick. So: the
    plant's :meth:`~Plant.after_tick` is the base no-op; it integrates its road, set every
    step; :meth:`~Plant.measure` is exactly the seven sensor entries of ``io`` (checked on
    distinct probe values) and :attr:`~Plant.n_record` is seven; :meth:`~Plant.set_force`
    writes exactly ``data.ctrl[io.actuator]``; :meth:`~Plant.road_program` writes exactly
    the slide's three entries, none of force on a straight tick; the law's preview is the
    run's; the road covers the run (the compiled loop does not check bounds).

    Raises
    ------
    CompiledPathError
        Naming the first precondition that fails.
    """
    m, d = plant.model, plant.data
    who = type(plant).__name__

    def fail(reason: str) -> CompiledPathError:
        return CompiledPathError(f"plant {who} offers compiled_io() but {reason}")

    if type(plant).after_tick is not Plant.after_tick:
        raise fail("overrides after_tick() (the compiled loop runs nothing after a tick)")
    if not (plant.integrates_road and plant.per_step_road):
        raise fail("does not set and integrate its road every step (per_step_road, integrates_road)")
    idx = np.asarray(io.sensor_index)
    if idx.dtype != np.int64 or idx.shape != (len(MEASURED),):
        raise fail(f"its sensor_index is {idx.dtype} of shape {idx.shape}, not int64 of the seven readings")
    if idx.min() < 0 or idx.max() >= m.nsensordata:
        raise fail(f"its sensor_index {idx.tolist()} leaves data.sensordata (size {m.nsensordata})")
    if plant.n_record != len(MEASURED):
        raise fail(f"records n_record={plant.n_record} readings, not the seven the compiled loop records")
    saved = d.sensordata.copy()
    try:
        d.sensordata[:] = np.arange(1.0, m.nsensordata + 1.0)  # distinct, so a wrong entry shows
        same = np.array_equal(plant.measure()[: len(MEASURED)], d.sensordata[idx])
    finally:
        d.sensordata[:] = saved
    if not same:
        raise fail("measure() is not the sensor entries of its sensor_index")
    act = io.actuator
    if isinstance(act, bool) or not isinstance(act, (int, np.integer)) or not 0 <= act < m.nu:
        raise fail(f"its actuator {act!r} is not an entry of data.ctrl (size {m.nu})")
    saved_ctrl, saved_frc = d.ctrl.copy(), d.qfrc_applied.copy()
    probe = float(saved_ctrl[act]) + 1.0
    try:
        plant.set_force(probe)
        want = saved_ctrl.copy()
        want[act] = probe
        writes_one = np.array_equal(d.ctrl, want) and np.array_equal(d.qfrc_applied, saved_frc)
    finally:
        d.ctrl[:], d.qfrc_applied[:] = saved_ctrl, saved_frc
    if not writes_one:
        raise fail(f"set_force() writes more than, or other than, data.ctrl[{act}]")
    if not (0 <= io.road_qpos < m.nq and 0 <= io.road_dof < m.nv):
        raise fail(f"its road slide (qpos {io.road_qpos}, dof {io.road_dof}) is not in the model")
    if road.z_step_m.size < n * sub or road.z_tick_m.size < n + n_preview + 1:
        raise fail(f"the road covers {road.z_tick_m.size} ticks, less than the run's {n} and {n_preview} of preview")
    program = plant.road_program(road.z_step_m, road.zd_step_mps, road.zdd_step_mps2)
    line = plant.road_program(road.z_step_m, road.zd_step_mps, np.zeros_like(road.z_step_m))
    if program is None or line is None:
        raise fail("offers no road_program()")
    slide = ((d.qpos, io.road_qpos), (d.qvel, io.road_dof), (d.qfrc_applied, io.road_dof))
    for (target, entry), (want_target, want_entry) in zip(program.targets, slide, strict=True):
        if entry != want_entry or target.shape != want_target.shape or not np.shares_memory(target, want_target):
            raise fail("its road_program() writes other entries than the road slide's qpos, qvel and qfrc_applied")
    if np.any(line.values[2]):
        raise fail("its road_program() applies a force on a straight road (the compiled loop writes 0 there)")
    if law.preview.size != n_preview:
        raise CompiledPathError(f"the law's preview has {law.preview.size} gains, the run previews {n_preview} samples")
    return CompiledPlan(io, law, program, line)


def drive_prescribed(
    plant: Plant,
    road: RoadInput,
    forces_N: np.ndarray,
    *,
    n_ticks: int,
    substeps: int,
    control_dt_s: float,
    force_limit_N: float,
) -> TickRecord | None:
    """Step ``plant`` with a force prescribed for each tick, in compiled code.

    The same loop as :func:`drive` with a controller that commands ``forces_N[k]`` at tick
    ``k`` whatever it observes (its ``cmd`` is ``forces_N``; the plant gets them clipped
    to ``+-force_limit_N``), tick for tick and to the bit, without a Python call per tick.

    Parameters
    ----------
    plant, road, n_ticks, substeps, control_dt_s, force_limit_N
        As for :func:`drive` (no preview).
    forces_N : ndarray, shape (n_ticks,)
        The command [N] at each tick.

    Returns
    -------
    TickRecord or None
        The record (no internals), or ``None`` where the compiled loop does not run this
        plant (it offers no :meth:`Plant.compiled_io`, or Numba is missing): the caller then
        drives it from Python.

    Raises
    ------
    UnstableRunError
        As :func:`drive`, or a non-finite prescribed force.
    """
    from . import compiled

    forces = np.ascontiguousarray(forces_N, float)
    if forces.shape != (n_ticks,):
        raise ValueError(f"forces_N has shape {forces.shape}, expected ({n_ticks},)")
    io = plant.compiled_io()
    if io is None or not compiled.available():
        return None
    zero = LinearLaw(np.zeros((1, len(OBSERVED))), np.zeros(0), np.zeros(len(OBSERVED)), np.zeros(0))
    plan = compiled_preconditions(plant, io, zero, road, n_ticks, substeps, 0)
    with autoreset_off(plant.model):
        return _drive_compiled(
            plant, "prescribed force", plan, road, n_ticks, substeps, control_dt_s, force_limit_N, 0, False, forces
        )


def _drive_compiled(plant, name, plan, road, n, sub, dt_c, lim, n_preview, record_internals, forces=None) -> TickRecord:
    """:func:`drive` in compiled code for a :class:`~controllers.base.LinearLaw` (plus,
    with ``forces``, that force at each tick; ``name`` is the controller's, for errors)."""
    from . import compiled

    io, law = plan.io, plan.law
    m, d = plant.model, plant.data
    h = float(m.opt.timestep)
    q_vals, v_vals, f_vals = plan.program.values
    # A straight tick's road as set_road(z, zd, 0.0) writes it (the same expressions).
    line_q = plan.line_program.values[0]
    whole = np.ascontiguousarray(road.one_line[:n], bool)
    stop = np.zeros(n, bool)
    for i in road.splits:
        stop[i // sub] = True
    # The straight ticks read the line's own height; the rate is the step's (qvel = zd).
    q_whole = np.where(np.repeat(whole, sub), line_q[: n * sub], q_vals[: n * sub])
    v_whole = np.where(np.repeat(whole, sub), road.zd_step_mps[: n * sub], v_vals[: n * sub])
    rec = np.empty((n, plant.n_record))
    cmd = np.empty(n)
    ff_rec = np.zeros(n)
    obs_hist = np.zeros(law.taps.shape)
    force_hist = np.zeros(law.force_taps.shape)
    z_tick = np.ascontiguousarray(road.z_tick_m, float)
    zd_tick = np.ascontiguousarray(road.zd_tick_mps, float)
    ticks = compiled.kernel()
    no_forces = np.zeros(0)
    # mj_step's RK4 sequence, but for its forward/inverse comparison where that is enabled.
    rk4 = bool(
        m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
        and not m.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_FWDINV)
    )
    k = 0
    while k < n:
        # In chunks: Python sees a Ctrl-C (and any signal) only between the kernel's calls.
        end = min(n, k + COMPILED_CHUNK_TICKS)
        code, k = ticks(
            m._address, d._address, k, end, sub, d.sensordata, io.sensor_index, d.ctrl, io.actuator,
            d.qpos, d.qvel, d.qfrc_applied, io.road_qpos, io.road_dof, q_whole, v_whole, f_vals,
            whole, stop, z_tick, zd_tick, n_preview, law.taps, law.force_taps, law.feedforward_taps,
            law.preview, law.force_limit_N, lim, obs_hist, force_hist, rec, cmd, ff_rec, DIVERGENCE_LIMIT_M,
            no_forces if forces is None else forces, rk4,
        )  # fmt: skip
        if code == compiled.DONE:
            continue
        if code == compiled.DIVERGED:
            raise diverged(d, k * dt_c, rec[k, 0], rec[k, 3])
        if code == compiled.NONFINITE:
            raise UnstableRunError(f"controller {name!r} returned a non-finite force at t={k * dt_c:.3f} s")
        # A tick with a road jump: its steps in Python, as drive() steps them.
        rec[k, FORCE] = _split_tick(m, d, plant, road, k * sub, sub, h)
        k += 1
    check_stable(d, n * dt_c)
    internals: dict[str, np.ndarray] = {}
    if record_internals:
        if law.feedforward_name is not None:
            internals[law.feedforward_name] = ff_rec
        for name, value in law.constant_internals:
            internals[name] = np.full(n, value)
    return TickRecord(rec, cmd, internals)
