"""One run: a spec, its plant and controller through the stepping loop, a trajectory out.

The loop itself, and its timing, is :mod:`quartercar_mj.loop`; the road under the tire
is sampled for it by :mod:`quartercar_mj.road_sampling`. Here: the controller's
identification experiment before the run (:mod:`quartercar_mj.identification`), the
trajectory columns, the run's metrics and the limits it crossed (:mod:`quartercar_mj.limits`).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .controllers import Controller
from .errors import InputError, UnstableRunError
from .identification import identify
from .limits import Crossing, check_limits
from .link import LinkedController
from .loop import FORCE, Halt, SensorModel, drive
from .metrics import run_metrics
from .plants.base import Plant, mujoco_warnings_silenced
from .plants.build import build_plant
from .plants.ideal import build_ideal
from .registry import as_controller, make_controller
from .road_sampling import road_input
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
    # Every limit the plant states, checked on the trajectory (:mod:`quartercar_mj.limits`).
    limits: tuple[Crossing, ...] = ()


def simulate(spec: RunSpec, controller: Controller | None = None, plant: Plant | None = None) -> RunResult:
    """Run one spec and return its trajectory.

    Parameters
    ----------
    spec : RunSpec
    controller : Controller, optional
        Overrides the spec's controller (e.g. a user's own object: a
        :class:`~controllers.Controller` subclass, or any object with its required members,
        given the defaults for the rest by :func:`~quartercar_mj.registry.as_controller`).
    plant : Plant, optional
        A prebuilt plant for ``spec`` (reset here); built from the spec otherwise.

    Raises
    ------
    UnstableRunError
        The state became non-finite or left :data:`DIVERGENCE_LIMIT_M`.
    InputError
        Invalid spec parts (road too short for the run, bad MJCF, ...), or a controller
        without the required members of :class:`~controllers.Controller` (``name``,
        ``__call__``) or that returns no number.
    """
    with mujoco_warnings_silenced():
        return _simulate(spec, controller, plant)


def _simulate(spec: RunSpec, controller: Controller | None, plant: Plant | None) -> RunResult:
    wall0 = time.perf_counter()
    veh = spec.vehicle
    # A built-in controller's state is named by its spec (make_controller copies one design),
    # so its identification can be copied from an identical one; a given object's cannot.
    design_key: tuple | None = None
    if controller is not None:
        ctrl = as_controller(controller, f"controller {controller!r}", spec.control_dt_s)
    else:
        ctrl = make_controller(spec.controller, veh, spec.control_dt_s)
        design_key = (spec.controller, veh, float(spec.control_dt_s))
    if spec.latency_ticks or spec.loss_rate:
        # The link is the run's, whatever the controller (a given one, hil serve's remote one).
        ctrl = LinkedController(ctrl, spec.latency_ticks, spec.loss_rate, spec.seed)
        design_key = None  # it identifies through the link: its state is the link's too
    plant = plant if plant is not None else build_plant(spec)
    plant.reset()
    ctrl.reset()
    id_request = ctrl.identification_request
    if id_request is not None:
        # The controller's identification experiment on this plant, before the main run.
        # A contact plant cannot replay a road prescribed in time (its road is geometry):
        # the controller then identifies on the idealized plant, as on a test rig.
        assert spec.physics_dt_s is not None  # RunSpec.__post_init__ fills it in
        # A semi-active damper is no force actuator: the controller identifies the car with
        # its active actuator, and its force is clipped to the damper's reach (clipped-optimal).
        if spec.plant_options.damper is not None:
            id_spec = dataclasses.replace(spec, plant_options=dataclasses.replace(spec.plant_options, damper=None))
            id_plant = build_plant(id_spec)
        else:
            id_plant = plant if plant.road_input else build_ideal(veh, spec.physics_dt_s)
        ctrl = identify(spec, id_plant, ctrl, id_request, design_key)
    road = spec.road.build(spec.seed)
    n_prev = int(ctrl.preview_samples)
    if n_prev < 0:
        raise InputError(f"preview_samples={n_prev} must be >= 0")
    road_in = road_input(spec, road, n_prev)
    n, sub, dt_c = spec.n_ticks, spec.substeps, spec.control_dt_s
    try:
        out = drive(
            plant,
            ctrl,
            road_in,
            n_ticks=n,
            substeps=sub,
            control_dt_s=dt_c,
            speed_mps=spec.speed_mps,
            force_limit_N=veh.actuator_limit_N,
            n_preview=n_prev,
            sensors=SensorModel.of(spec.plant_options, spec.seed),
        )
    except Halt as stop:
        # The run up to the stop (hil serve writes it); none if it stopped at the first tick.
        if stop.partial is not None and len(stop.partial.command_N):
            stop.result = _result(spec, ctrl, plant, road_in, stop.partial, wall0)
        raise
    return _result(spec, ctrl, plant, road_in, out, wall0)


def _result(spec: RunSpec, ctrl: Controller, plant: Plant, road_in, out, wall0: float) -> RunResult:
    """The :class:`RunResult` of the ticks ``out`` recorded (all of the run's, or those before a :class:`Halt`)."""
    rec = out.measured
    n, sub = len(rec), spec.substeps
    t = spec.control_dt_s * np.arange(n)
    road_m = road_in.z_tick_m[:n]
    cols = {
        "t_s": t,
        "x_m": spec.speed_mps * t,
        "road_m": road_m,
        "z_s_m": rec[:, 0],
        "zd_s_mps": rec[:, 1],
        "zdd_s_mps2": rec[:, 2],
        "z_u_m": rec[:, 3],
        "zd_u_mps": rec[:, 4],
        "zdd_u_mps2": rec[:, 5],
        "susp_defl_m": rec[:, 0] - rec[:, 3],
        "tire_defl_m": rec[:, 3] - road_m,
        "force_cmd_N": out.command_N,
        "force_N": rec[:, FORCE],
        **plant.tire_columns(rec, road_m, road_in.zd_step_mps[::sub][:n]),
    }
    if not np.isfinite(rec).all():
        raise UnstableRunError("run produced non-finite sensor values")
    for key, col in out.internals.items():
        cols[f"ctrl.{key}"] = col
    traj = Trajectory(cols)
    return RunResult(
        spec=spec,
        trajectory=traj,
        controller_info=ctrl.describe(),
        model_xml=plant.model_xml(),
        wall_time_s=time.perf_counter() - wall0,
        metrics=run_metrics(traj, spec),
        plant_info=plant.describe(),
        limits=check_limits(traj, spec),
    )
