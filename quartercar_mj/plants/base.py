"""The plant contract: what the stepping loop (:mod:`quartercar_mj.loop`) may ask of a model.

A plant is one compiled MuJoCo model with named handles. The loop drives every plant the
same way and never probes for optional parts: a hook a plant does not need is a no-op
here. Per control tick ``k`` (time ``t_k``) the loop calls, in this order:

1. ``mujoco.mj_forward`` on :attr:`Plant.model` / :attr:`Plant.data`, then :meth:`Plant.measure`:
   the sensors at ``t_k``; the controller's observation is built from its first five
   entries (heights, rates, chassis acceleration in :data:`~quartercar_mj.plants.ideal.MEASURED`
   order);
   a plant that integrates its road (:attr:`Plant.integrates_road`) gets the tick's first
   :meth:`Plant.set_road` before this, but on a tick with a road jump;
2. :meth:`Plant.set_force` with the saturated command, held over the tick;
3. for each of the tick's physics steps: :meth:`Plant.set_road` (only where
   :attr:`Plant.per_step_road` is true) and ``mujoco.mj_step``; after the tick's first step
   :meth:`Plant.measure` again, for the applied actuator force. A plant that integrates its
   road (:attr:`Plant.integrates_road`) gets one :meth:`Plant.set_road` for a tick over which
   the road is one line, and the tick's steps run in one ``mujoco.mj_step(m, d, nstep)``;
   a step that contains a jump of the road runs as two MuJoCo steps split at it
   (``model.opt.timestep`` set to each part's length) with :meth:`Plant.road_jump` between;
4. :meth:`Plant.after_tick` (the tick's last physics step has run).

After the run the loop asks :meth:`Plant.tire_columns` for the tire's trajectory columns
and :meth:`Plant.describe` for the run record. :meth:`Plant.reset` starts every run and
every identification experiment from the plant's static equilibrium.
"""

from __future__ import annotations

import abc
import contextlib
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import mujoco
import numpy as np

from ..params import Vehicle


@dataclass(frozen=True)
class CompiledIO:
    """Where the compiled loop (:mod:`quartercar_mj.compiled`) reads and drives a plant.

    A plant offers it when a tick of it is exactly: ``mj_forward``, the sensors read,
    the force written, and per physics step the road slide's ``qpos``, ``qvel`` and
    ``qfrc_applied`` written (:meth:`Plant.road_program`) before ``mj_step``, with nothing
    after the tick (:meth:`Plant.after_tick` a no-op).

    Attributes
    ----------
    sensor_index : ndarray of int64, shape (7,)
        Entries of ``data.sensordata`` that :meth:`Plant.measure` returns, in its order.
    actuator : int
        The actuator whose ``data.ctrl`` entry :meth:`Plant.set_force` writes.
    road_qpos, road_dof : int
        The road slide's ``qpos`` and dof address (the entries the road program writes).
    """

    sensor_index: np.ndarray
    actuator: int
    road_qpos: int
    road_dof: int


@dataclass(frozen=True)
class RoadProgram:
    """A plant's road for a whole run as the entries the loop writes before each step.

    Before physics step ``i`` the loop sets ``target[index] = values[i]`` for each of the
    three (target, index, values): the same numbers :meth:`Plant.set_road` would write,
    computed for every step at once, so the loop does no per-step arithmetic or call.

    Attributes
    ----------
    targets : tuple of (ndarray, int)
        Three arrays of the plant's ``MjData`` (views that live as long as it) and the
        entry of each.
    values : tuple of ndarray
        Three arrays of per-step values, shape (n_steps,), one per target.
    """

    targets: tuple[tuple[np.ndarray, int], tuple[np.ndarray, int], tuple[np.ndarray, int]]
    values: tuple[np.ndarray, np.ndarray, np.ndarray]


class Plant(abc.ABC):
    """A MuJoCo quarter-car model the stepping loop can drive.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    spec : mujoco.MjSpec
        The edited spec (``spec.to_xml()`` is recorded with each run).
    vehicle : Vehicle
        The vehicle the plant carries (on the rig: its scaled representation).
    tire : str
        ``"ideal"`` (the road is an input, prescribed in time), or a contact tire.
    road_input : bool
        True if the road is an input prescribed in time (any road, e.g. an identification
        disturbance, can then be replayed); false if it is geometry built into the model.
    per_step_road : bool
        True if the loop must call :meth:`set_road` before every physics step.
    integrates_road : bool
        True if the road is a state of the model that MuJoCo moves at the set rate: the
        loop then sets it only where the road's line changes.
    n_record : int
        Length of :meth:`measure`'s output.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    spec: mujoco.MjSpec
    vehicle: Vehicle
    tire: str = "ideal"
    road_input: ClassVar[bool] = True
    per_step_road: ClassVar[bool] = True
    integrates_road: ClassVar[bool] = False

    if TYPE_CHECKING:
        # Read-only to the loop: a class attribute on the ideal and rig plants, a property on
        # the contact plant (declared for the checker only, so a plant without it still fails).

        @property
        def n_record(self) -> int: ...

    @property
    def physics_dt_s(self) -> float:
        """MuJoCo time step [s]."""
        return float(self.model.opt.timestep)

    @abc.abstractmethod
    def reset(self) -> None:
        """Back to the static equilibrium (all reported displacements zero), sensors current."""

    def set_road(self, z_r_m: float, zd_r_mps: float, zdd_r_mps2: float = 0.0) -> None:  # noqa: B027 (optional hook)
        """Prescribe the road under the tire for the next physics step (length ``model.opt.timestep``).

        ``z_r_m`` is the road's mean height over the step [m], ``zd_r_mps`` its mean rate
        [m/s] and ``zdd_r_mps2`` its curvature [m/s^2]: over the step the road is the parabola
        ``z_r + zd_r s + zdd_r (s^2 - h^2 / 12) / 2`` of ``s = t - t_mid``, whose mean is
        ``z_r`` and mean rate ``zd_r``. A plant may move its road along it (the idealized
        car) or hold the mean and rate (the rig's shaker reference); both converge at
        second order or better to the continuous road.
        Called before every physics step when :attr:`per_step_road` is true; a no-op for a
        plant whose road is geometry.
        """

    def road_program(
        self, z_step_m: np.ndarray, zd_step_mps: np.ndarray, zdd_step_mps2: np.ndarray
    ) -> RoadProgram | None:
        """The writes :meth:`set_road` would make for every physics step, computed at once.

        Parameters
        ----------
        z_step_m, zd_step_mps, zdd_step_mps2 : ndarray, shape (n_steps,)
            The arguments of :meth:`set_road` for each step (at the model's time step).

        Returns
        -------
        RoadProgram or None
            ``None`` (the default): the loop calls :meth:`set_road` before each step.
        """
        return None

    def compiled_io(self) -> CompiledIO | None:
        """How the compiled loop steps this plant, or ``None`` (the default): the Python loop."""
        return None

    def road_jump(self, jump_m: float) -> None:  # noqa: B027 (optional hook)
        """The road under the tire jumps by ``jump_m`` [m] now (a plant that integrates its
        road): apply what the jump does at once, e.g. the tire damper's impulse. The next
        :meth:`set_road` moves the road itself."""

    @abc.abstractmethod
    def set_force(self, force_N: float) -> None:
        """Command the suspension actuator [N] (already saturated by the loop)."""

    @abc.abstractmethod
    def measure(self) -> np.ndarray:
        """Sensor readings, shape (:attr:`n_record`,); the first seven in ``MEASURED`` order."""

    def after_tick(self) -> None:  # noqa: B027 (optional hook)
        """Called once after each tick's last physics step (e.g. to fold running peaks)."""

    @abc.abstractmethod
    def tire_columns(self, rec: np.ndarray, road_m: np.ndarray, road_rate_mps: np.ndarray) -> dict[str, np.ndarray]:
        """Tire (and plant-specific) trajectory columns.

        Parameters
        ----------
        rec : ndarray, shape (n_ticks, n_record)
            :meth:`measure` at every tick (column 6: the applied force).
        road_m, road_rate_mps : ndarray, shape (n_ticks,)
            Road height [m] and rate [m/s] at the ticks.

        Returns
        -------
        dict of str to ndarray
            At least ``tire_force_N`` (compression positive) and ``liftoff`` (0 or 1).
        """

    def model_xml(self) -> str:
        """``spec.to_xml()``, written once per plant (about 1 ms; a plant serves many runs
        and its spec is not edited after the build)."""
        xml = self.__dict__.get("_model_xml")
        if xml is None:
            xml = self.__dict__["_model_xml"] = self.spec.to_xml()
        return xml

    def describe(self) -> dict[str, Any]:
        """How the plant was built, for the run record (empty for the idealized car)."""
        return {}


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
