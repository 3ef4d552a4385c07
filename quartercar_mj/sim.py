"""The stepping loop: MuJoCo physics, controller at the control rate, trajectory record.

Timing (per control tick ``k`` at ``t_k = k * control_dt``):

1. ``mj_forward`` refreshes the named sensors at ``t_k``; the controller gets an
   :class:`~controllers.base.Observation` (acceleration still under ``u_{k-1}``) and
   the road preview it asked for.
2. The command is saturated at the vehicle's actuator limit and held (zero-order hold)
   for ``substeps`` physics steps.
3. Every physics step ``i`` the road height under the tire ``z_r(v t_i)`` is prescribed
   and held over the step (RK4 holds it over its four stages).
4. Row ``k`` of the trajectory holds what the sensors read at ``t_k`` (the controller's
   observation, so the chassis acceleration is still under ``u_{k-1}``, as a rig's data
   logger samples it) and the force applied over ``[t_k, t_k+1)`` (the actuator-force
   sensor after the first physics step of the tick). Scoring the report's objective on
   these causal samples scores what each controller sees and optimizes; sampling the
   acceleration just after the force step instead adds the intersample jump
   ``(u_k - u_{k-1}) / m_s`` to every sample.

On the contact-tire plants (:mod:`quartercar_mj.contact`) the road is geometry: step 3
is skipped, and the tire load and lift-off come from the contact itself.
"""

from __future__ import annotations

import contextlib
import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from controllers import Controller, Observation

from .contact import CONTACT_TIRES, ContactPlant, build_contact
from .errors import InputError, UnstableRunError
from .model import Plant, build_ideal
from .registry import make_controller
from .spec import RunSpec

# Trajectory columns written by every run (CSV header order).
COLUMNS = (
    "t_s",
    "x_m",
    "road_m",
    "z_s_m",
    "zd_s_mps",
    "zdd_s_mps2",
    "z_u_m",
    "zd_u_mps",
    "zdd_u_mps2",
    "susp_defl_m",
    "tire_defl_m",
    "force_cmd_N",
    "force_N",
    "tire_force_N",
    "liftoff",
)

# Index of the actuator force in Plant.measure() (model.MEASURED order).
FORCE = 6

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


@dataclass
class Trajectory:
    """Named columns sampled at the control rate.

    Attributes
    ----------
    columns : dict of str to ndarray
        Each of shape (n_ticks,); names carry units (:data:`COLUMNS`), plus controller
        internals under ``ctrl.<name>``.
    """

    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def __len__(self) -> int:
        return len(self.columns["t_s"])

    @property
    def names(self) -> list[str]:
        """Column names, in recording order."""
        return list(self.columns)


@dataclass
class RunResult:
    """Everything one run produced."""

    spec: RunSpec
    trajectory: Trajectory
    controller_info: dict[str, Any]
    model_xml: str
    wall_time_s: float
    metrics: dict[str, float] = field(default_factory=dict)
    # How the plant was built, for the run record (the rig's servo gains, a contact
    # tire's construction); empty for the idealized car.
    plant_info: dict[str, Any] = field(default_factory=dict)


def build_plant(spec: RunSpec) -> Plant | ContactPlant:
    """The MuJoCo plant a spec asks for (contact plants carry the spec's road geometry)."""
    if spec.plant == "rig":
        from .rig import build_rig

        return build_rig(spec.vehicle, spec.rig, spec.physics_dt_s, spec.mjcf_path)
    if spec.tire == "ideal":
        return build_ideal(spec.vehicle, spec.physics_dt_s, spec.mjcf_path)
    if spec.tire in CONTACT_TIRES:
        return build_contact(
            spec.vehicle,
            spec.road.build(spec.seed),
            spec.speed_mps,
            spec.duration_s,
            spec.tire,
            spec.physics_dt_s,
            spec.mjcf_path,
        )
    raise InputError(f"unknown tire {spec.tire!r}")


def road_samples(spec: RunSpec, road, n_preview: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Road under the tire at every physics step, and at the control ticks incl. preview.

    Returns
    -------
    z_phys : ndarray, shape (n_ticks * substeps + 1,)
        Road height [m] at each physics step start.
    zd_phys : ndarray, shape (n_ticks * substeps,)
        Mean road rate over each physics step [m/s].
    z_tick : ndarray, shape (n_ticks + n_preview + 1,)
        Road height [m] at the control ticks, including the preview window past the end.
    """
    n_phys = spec.n_ticks * spec.substeps
    x_phys = spec.speed_mps * spec.physics_dt_s * np.arange(n_phys + 1)
    x_tick = spec.speed_mps * spec.control_dt_s * np.arange(spec.n_ticks + n_preview + 1)
    needed = max(x_phys[-1], x_tick[-1])
    if needed > road.length_m:
        raise InputError(
            f"road {road.name!r} is {road.length_m:g} m long but the run (with a preview of "
            f"{n_preview} samples) needs {needed:g} m"
        )
    z_phys = road.height_m(x_phys)
    return z_phys, np.diff(z_phys) / spec.physics_dt_s, road.height_m(x_tick)


@contextlib.contextmanager
def mujoco_warnings_silenced():
    """Keep MuJoCo's instability warnings off stderr and out of ``MUJOCO_LOG.TXT``.

    They still count in ``data.warning``, and :func:`check_stable` turns them into one
    :class:`UnstableRunError`; MuJoCo's default handler would also print each one and
    write a log file into the working directory. Other warnings go to stderr.
    """
    previous = mujoco.get_mju_user_warning()

    def handler(message: str) -> None:
        if "unstable" in message:
            return
        if previous is not None:
            previous(message)
        else:
            sys.stderr.write(f"MuJoCo warning: {message}\n")

    mujoco.set_mju_user_warning(handler)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


def tick_rates(z_tick: np.ndarray, control_dt_s: float) -> np.ndarray:
    """Road rate [m/s] a controller observes at each tick: the backward difference of the
    tick heights ``z_tick`` (shape (n,)), 0 at the first tick; shape (n,)."""
    zd = np.empty_like(z_tick)
    zd[0] = 0.0
    zd[1:] = np.diff(z_tick) / control_dt_s
    return zd


def simulate(
    spec: RunSpec, controller: Controller | None = None, plant: Plant | ContactPlant | None = None
) -> RunResult:
    """Run one spec and return its trajectory.

    Parameters
    ----------
    spec : RunSpec
    controller : Controller, optional
        Overrides the spec's controller (e.g. a user's own object).
    plant : Plant, optional
        A prebuilt plant for ``spec`` (reset here); built from the spec otherwise.

    Raises
    ------
    UnstableRunError
        The state became non-finite or left :data:`DIVERGENCE_LIMIT_M`.
    InputError
        Invalid spec parts (road too short for the run, bad MJCF, ...), or a controller
        that does not implement :class:`~controllers.Controller` or returns no number.
    """
    with mujoco_warnings_silenced():
        return _simulate(spec, controller, plant)


def _simulate(spec: RunSpec, controller: Controller | None, plant: Plant | ContactPlant | None) -> RunResult:
    wall0 = time.perf_counter()
    veh = spec.vehicle
    if controller is not None and not isinstance(controller, Controller):
        missing = [
            a for a in ("name", "preview_samples", "reset", "internals", "describe") if not hasattr(controller, a)
        ]
        raise InputError(
            f"controller {controller!r} does not implement controllers.Controller "
            f"(missing {', '.join(missing) or '__call__'})"
        )
    ctrl = controller if controller is not None else make_controller(spec.controller, veh, spec.control_dt_s)
    plant = plant if plant is not None else build_plant(spec)
    plant.reset()
    ctrl.reset()
    id_request = getattr(ctrl, "identification_request", None)
    if id_request is not None:
        # The controller's identification experiment on this plant, before the main run.
        # A contact plant cannot replay a road prescribed in time (its road is geometry):
        # the controller then identifies on the idealized plant, as on a test rig.
        from .identification import run_identification

        id_plant = plant if plant.road_input else build_ideal(veh, spec.physics_dt_s)
        run_identification(spec, id_plant, ctrl, id_request)
    road = spec.road.build(spec.seed)
    n_prev = int(getattr(ctrl, "preview_samples", 0))
    if n_prev < 0:
        raise InputError(f"preview_samples={n_prev} must be >= 0")
    z_phys, zd_phys, z_tick = road_samples(spec, road, n_prev)
    zd_tick = tick_rates(z_tick, spec.control_dt_s)

    n, sub, dt_c = spec.n_ticks, spec.substeps, spec.control_dt_s
    lim = veh.actuator_limit_N
    m, d = plant.model, plant.data
    rec = np.empty((n, plant.n_record))
    cmd = np.empty(n)
    internals: dict[str, np.ndarray] = {}
    speed = spec.speed_mps
    step = mujoco.mj_step
    forward = mujoco.mj_forward
    set_road = plant.set_road if plant.per_step_update else None
    fold_peaks = getattr(plant, "fold_peaks", None) if set_road is not None else None
    measure = plant.measure

    for k in range(n):
        forward(m, d)
        y = measure()
        if not (np.isfinite(y).all() and abs(y[0]) < DIVERGENCE_LIMIT_M and abs(y[3]) < DIVERGENCE_LIMIT_M):
            raise UnstableRunError(f"run diverged at t={k * dt_c:.3f} s (z_s={y[0]:.3g} m, z_u={y[3]:.3g} m)")
        obs = Observation(
            k * dt_c, y[0], y[1], y[2], y[3], y[4], z_tick[k], zd_tick[k], z_tick[k + 1 : k + 1 + n_prev], speed
        )
        u_raw = ctrl(obs)
        try:
            u_cmd = float(u_raw)
        except (TypeError, ValueError):
            raise InputError(
                f"controller {getattr(ctrl, 'name', ctrl)!r} returned {u_raw!r} at t={k * dt_c:.3f} s, not a force [N]"
            ) from None
        if not math.isfinite(u_cmd):
            raise UnstableRunError(
                f"controller {getattr(ctrl, 'name', ctrl)!r} returned a non-finite force at t={k * dt_c:.3f} s"
            )
        cmd[k] = u_cmd
        plant.set_force(min(max(u_cmd, -lim), lim))
        rec[k] = y
        if set_road is None:
            step(m, d)
            rec[k, FORCE] = measure()[FORCE]
            if sub > 1:
                step(m, d, sub - 1)
        else:
            i0 = k * sub
            set_road(z_phys[i0], zd_phys[i0])
            step(m, d)
            rec[k, FORCE] = measure()[FORCE]
            for i in range(i0 + 1, i0 + sub):
                set_road(z_phys[i], zd_phys[i])
                step(m, d)
            if fold_peaks is not None:
                fold_peaks()  # the last step's start state (see RigPlant.fold_peaks)
        for key, value in ctrl.internals().items():
            col = internals.get(key)
            if col is None:
                col = internals[key] = np.full(n, np.nan)
            col[k] = value
        check_stable(d, k * dt_c)

    t = dt_c * np.arange(n)
    road_m = z_tick[:n]
    cols = {
        "t_s": t,
        "x_m": speed * t,
        "road_m": road_m,
        "z_s_m": rec[:, 0],
        "zd_s_mps": rec[:, 1],
        "zdd_s_mps2": rec[:, 2],
        "z_u_m": rec[:, 3],
        "zd_u_mps": rec[:, 4],
        "zdd_u_mps2": rec[:, 5],
        "susp_defl_m": rec[:, 0] - rec[:, 3],
        "tire_defl_m": rec[:, 3] - road_m,
        "force_cmd_N": cmd,
        "force_N": rec[:, 6],
        **plant.tire_columns(rec, road_m, zd_phys[::sub][:n]),
    }
    if not np.isfinite(rec).all():
        raise UnstableRunError("run produced non-finite sensor values")
    for key, col in internals.items():
        cols[f"ctrl.{key}"] = col
    from .metrics import run_metrics

    traj = Trajectory(cols)
    return RunResult(
        spec=spec,
        trajectory=traj,
        controller_info=ctrl.describe(),
        model_xml=plant.spec.to_xml(),
        wall_time_s=time.perf_counter() - wall0,
        metrics=run_metrics(traj, spec),
        plant_info=plant.describe() if hasattr(plant, "describe") else {},
    )
