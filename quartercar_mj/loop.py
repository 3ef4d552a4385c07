"""The one stepping loop: MuJoCo physics, a controller at the control rate, a record per tick.

Every run goes through :func:`drive`: ordinary runs (:func:`quartercar_mj.sim.simulate`),
the identification experiment (:mod:`quartercar_mj.identification`) and the rig's sine
dwell (:mod:`quartercar_mj.rig_validation`). Its timing, per control tick ``k`` at
``t_k = k * control_dt_s``, is documented here once:

1. ``mj_forward`` refreshes the named sensors at ``t_k`` and :meth:`Plant.measure` reads
   them; the controller gets an :class:`~quartercar_mj.controllers.Observation` (the
   chassis acceleration is still under ``u_{k-1}``) and the road preview it asked for.
2. The command is saturated at the vehicle's actuator limit and held (zero-order hold) for
   the tick's ``substeps`` physics steps.
3. Before every physics step ``i`` the road height under the tire ``z_r(t_i)`` and the mean
   road rate over the step are prescribed (:meth:`Plant.set_road`, where the road is an
   input) and held over the step (RK4 holds them over its four stages). On the contact
   tires the road is geometry and the substeps of a tick run inside MuJoCo at once.
4. Row ``k`` of the record holds what the sensors read at ``t_k`` (the controller's
   observation, as a rig's data logger samples it) and, in column :data:`FORCE`, the force
   applied over ``[t_k, t_{k+1})`` (the actuator-force sensor after the tick's first
   physics step). Scoring the report's objective on these causal samples scores what each
   controller sees and optimizes; sampling the acceleration just after the force step
   instead adds the intersample jump ``(u_k - u_{k-1}) / m_s`` to every sample.
5. :meth:`Plant.after_tick` runs after the tick's last physics step; then MuJoCo's
   instability warnings are checked (:func:`check_stable`).
"""

from __future__ import annotations

import contextlib
import math
import sys
from dataclasses import dataclass

import mujoco
import numpy as np

from .controllers import Controller, Observation
from .errors import InputError, UnstableRunError
from .plants.base import Plant

# Index of the actuator force in Plant.measure() (plants.ideal.MEASURED order).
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


@dataclass(frozen=True)
class RoadInput:
    """The road of one run, sampled for the loop.

    Attributes
    ----------
    z_phys_m : ndarray, shape (n_ticks * substeps + 1,)
        Road height at each physics step start [m].
    zd_phys_mps : ndarray, shape (n_ticks * substeps,)
        Mean road rate over each physics step [m/s].
    z_tick_m : ndarray, shape (n_ticks + n_preview + 1,)
        Road height at the control ticks, including the preview window past the end [m].
    zd_tick_mps : ndarray, shape like ``z_tick_m``
        Road rate the controller observes at each tick (:func:`tick_rates`) [m/s].
    """

    z_phys_m: np.ndarray
    zd_phys_mps: np.ndarray
    z_tick_m: np.ndarray
    zd_tick_mps: np.ndarray

    @classmethod
    def sampled(cls, z_phys_m: np.ndarray, z_tick_m: np.ndarray, physics_dt_s: float, control_dt_s: float) -> RoadInput:
        """From heights at the physics steps and at the ticks (rates by differences)."""
        return cls(z_phys_m, np.diff(z_phys_m) / physics_dt_s, z_tick_m, tick_rates(z_tick_m, control_dt_s))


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


def _name(ctrl) -> str:
    return str(getattr(ctrl, "name", ctrl))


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
) -> TickRecord:
    """Step ``plant`` under ``ctrl`` for ``n_ticks`` control ticks (timing: module docstring).

    The plant is stepped from its current state (callers reset it).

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

    Raises
    ------
    UnstableRunError
        Non-finite or diverged state, a non-finite command, or a MuJoCo instability.
    InputError
        The controller returned something that is not a number.
    """
    n, sub, dt_c, lim = n_ticks, substeps, control_dt_s, force_limit_N
    m, d = plant.model, plant.data
    rec = np.empty((n, plant.n_record))
    cmd = np.empty(n)
    internals: dict[str, np.ndarray] = {}
    step, forward, measure = mujoco.mj_step, mujoco.mj_forward, plant.measure
    set_road = plant.set_road if plant.per_step_road else None
    after_tick = plant.after_tick
    z_phys, zd_phys, z_tick, zd_tick = road.z_phys_m, road.zd_phys_mps, road.z_tick_m, road.zd_tick_mps

    for k in range(n):
        forward(m, d)
        y = measure()
        if not (np.isfinite(y).all() and abs(y[0]) < DIVERGENCE_LIMIT_M and abs(y[3]) < DIVERGENCE_LIMIT_M):
            raise UnstableRunError(f"run diverged at t={k * dt_c:.3f} s (z_s={y[0]:.3g} m, z_u={y[3]:.3g} m)")
        obs = Observation(
            k * dt_c, y[0], y[1], y[2], y[3], y[4], z_tick[k], zd_tick[k], z_tick[k + 1 : k + 1 + n_preview], speed_mps
        )
        u_raw = ctrl(obs)
        try:
            u_cmd = float(u_raw)
        except (TypeError, ValueError):
            raise InputError(
                f"controller {_name(ctrl)!r} returned {u_raw!r} at t={k * dt_c:.3f} s, not a force [N]"
            ) from None
        if not math.isfinite(u_cmd):
            raise UnstableRunError(f"controller {_name(ctrl)!r} returned a non-finite force at t={k * dt_c:.3f} s")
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
        after_tick()
        if record_internals:
            for key, value in ctrl.internals().items():
                col = internals.get(key)
                if col is None:
                    col = internals[key] = np.full(n, np.nan)
                col[k] = value
        check_stable(d, k * dt_c)
    return TickRecord(rec, cmd, internals)
