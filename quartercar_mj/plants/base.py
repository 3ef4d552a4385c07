"""The plant contract: what the stepping loop (:mod:`quartercar_mj.loop`) may ask of a model.

A plant is one compiled MuJoCo model with named handles. The loop drives every plant the
same way and never probes for optional parts: a hook a plant does not need is a no-op
here. Per control tick ``k`` (time ``t_k``) the loop calls, in this order:

1. ``mujoco.mj_forward`` on :attr:`Plant.model` / :attr:`Plant.data`, then :meth:`Plant.measure`:
   the sensors at ``t_k``; the controller's observation is built from its first five
   entries (heights, rates, chassis acceleration in :data:`~quartercar_mj.plants.ideal.MEASURED`
   order);
2. :meth:`Plant.set_force` with the saturated command, held over the tick;
3. for each of the tick's physics steps: :meth:`Plant.set_road` (only where
   :attr:`Plant.per_step_road` is true) and ``mujoco.mj_step``; after the tick's first step
   :meth:`Plant.measure` again, for the applied actuator force;
4. :meth:`Plant.after_tick` (the tick's last physics step has run).

After the run the loop asks :meth:`Plant.tire_columns` for the tire's trajectory columns
and :meth:`Plant.describe` for the run record. :meth:`Plant.reset` starts every run and
every identification experiment from the plant's static equilibrium.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

import mujoco
import numpy as np

from ..params import Vehicle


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
    n_record: int

    @property
    def physics_dt_s(self) -> float:
        """MuJoCo time step [s]."""
        return float(self.model.opt.timestep)

    @abc.abstractmethod
    def reset(self) -> None:
        """Back to the static equilibrium (all reported displacements zero), sensors current."""

    def set_road(self, z_r_m: float, zd_r_mps: float) -> None:  # noqa: B027 (optional hook)
        """Prescribe the road height [m] and rate [m/s] under the tire for the next physics step.

        Called before every physics step when :attr:`per_step_road` is true; a no-op for a
        plant whose road is geometry.
        """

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

    def describe(self) -> dict[str, Any]:
        """How the plant was built, for the run record (empty for the idealized car)."""
        return {}
