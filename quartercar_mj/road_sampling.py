"""The road under the tire, sampled for the stepping loop: built here, for every run.

:class:`RoadInput` is what :func:`quartercar_mj.loop.drive` reads: the road's exact mean
height, mean rate and curvature over each physics step, its jumps (:class:`Split`) and its
heights at the control ticks (the loop's timing is :mod:`quartercar_mj.loop`'s docstring).
It is built in one of two ways, both here: :func:`road_input` from a road profile given in
distance (:class:`~quartercar_mj.roads.Road`: ordinary runs, :func:`quartercar_mj.sim.simulate`)
and :meth:`RoadInput.from_function` from a road given in time (the identification
experiment, the rig's sine dwell).
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .errors import InputError
from .roads import CurbRoad, IsoRandomRoad, SineRoad

if TYPE_CHECKING:
    from .roads import Road
    from .spec import RunSpec


def tick_rates(z_tick: np.ndarray, control_dt_s: float) -> np.ndarray:
    """Road rate [m/s] a controller observes at each tick: the backward difference of the
    tick heights ``z_tick`` (shape (n,)), 0 at the first tick; shape (n,)."""
    zd = np.empty_like(z_tick)
    zd[0] = 0.0
    zd[1:] = np.diff(z_tick) / control_dt_s
    return zd


# Two steps' road lines closer than this [m] count as one line (whole-tick stepping).
LINE_TOLERANCE_M = 1e-10
# A discontinuity this close to a step boundary (fraction of the step) is placed on it.
SPLIT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Split:
    """A physics step with a road discontinuity (a jump of the road's height) in it.

    Attributes
    ----------
    fraction : float
        Where the jump falls, as a fraction of the step (0 to 1; at 0 or 1 it is on the
        step's start or end and one part is empty).
    before, after : tuple of (float, float) or None
        The road's mean height [m] and mean rate [m/s] over each part (each part a line);
        ``None`` for an empty part.
    jump_m : float
        The height change [m].
    """

    fraction: float
    before: tuple[float, float] | None
    after: tuple[float, float] | None
    jump_m: float


@dataclass(frozen=True)
class RoadInput:
    """The road of one run, sampled for the loop.

    Attributes
    ----------
    z_step_m : ndarray, shape (n_ticks * substeps,)
        Mean road height over each physics step [m].
    zd_step_mps : ndarray, shape (n_ticks * substeps,)
        Mean road rate over each physics step [m/s]: the road's change over the step
        divided by the step, a jump included (what a plant that holds the road over the
        step needs to see the jump's rate).
    zdd_step_mps2 : ndarray, shape (n_ticks * substeps,)
        Road curvature over each physics step [m/s^2]: ``4 (z_0 - 2 z_mid + z_1) / h^2`` of
        the heights at the step's start, middle and end (0 where the road runs straight
        over the step, and on a step with a jump).
    z_tick_m : ndarray, shape (n_ticks + n_preview + 1,)
        Road height at the control ticks, including the preview window past the end [m].
    zd_tick_mps : ndarray, shape like ``z_tick_m``
        Road rate the controller observes at each tick (:func:`tick_rates`) [m/s].
    splits : dict of int to Split
        Physics steps (by index) that contain a jump of the road.
    one_line : ndarray of bool, shape (n_ticks,)
        True where the road is one straight line over the whole tick (and no step of it
        has a jump): the tick can run inside MuJoCo in one call.
    """

    z_step_m: np.ndarray
    zd_step_mps: np.ndarray
    zdd_step_mps2: np.ndarray
    z_tick_m: np.ndarray
    zd_tick_mps: np.ndarray
    splits: dict[int, Split]
    one_line: np.ndarray

    @classmethod
    def from_means(
        cls,
        z_step_m: np.ndarray,
        zd_step_mps: np.ndarray,
        zdd_step_mps2: np.ndarray,
        z_tick_m: np.ndarray,
        *,
        physics_dt_s: float,
        control_dt_s: float,
        substeps: int,
        splits: dict[int, Split] | None = None,
    ) -> RoadInput:
        """From the per-step means, rates (jumps included, each named in ``splits``) and
        curvatures; finds the ticks over which the road is one line."""
        splits = dict(splits or {})
        h = physics_dt_s
        z_step = np.ascontiguousarray(z_step_m, float)
        zd_step = np.ascontiguousarray(zd_step_mps, float)
        zdd_step = np.array(zdd_step_mps2, float)  # a copy: the split steps are zeroed below
        smooth = zd_step.copy()  # the continuous part's rates
        for i, split in splits.items():
            smooth[i] -= split.jump_m / h
            zdd_step[i] = 0.0
        z, zd, zdd = (a.reshape(-1, substeps) for a in (z_step, smooth, zdd_step))
        line = z[:, :1] + zd[:, :1] * (h * np.arange(substeps))
        one_line = (
            (np.abs(z - line) <= LINE_TOLERANCE_M).all(axis=1)
            & (np.abs(zd - zd[:, :1]) * h <= LINE_TOLERANCE_M).all(axis=1)
            & (np.abs(zdd) * h * h <= LINE_TOLERANCE_M).all(axis=1)
        )
        for i in splits:
            one_line[i // substeps] = False
        return cls(z_step, zd_step, zdd_step, z_tick_m, tick_rates(z_tick_m, control_dt_s), splits, one_line)

    @classmethod
    def from_function(
        cls,
        height,
        integral,
        z_tick_m: np.ndarray,
        *,
        n_ticks: int,
        physics_dt_s: float,
        control_dt_s: float,
        substeps: int,
    ) -> RoadInput:
        """From a continuous road given in time: ``height(t_s)`` [m] and its running integral
        ``integral(t_s)`` [m s], both vectorized."""
        h = physics_dt_s
        t = h * np.arange(n_ticks * substeps + 1)
        z = height(t)
        return cls.from_means(
            np.diff(integral(t)) / h,
            np.diff(z) / h,
            curvatures(z, height(t[:-1] + 0.5 * h), h),
            z_tick_m,
            physics_dt_s=h,
            control_dt_s=control_dt_s,
            substeps=substeps,
        )


def curvatures(z_edges_m: np.ndarray, z_mid_m: np.ndarray, h_s: float) -> np.ndarray:
    """Road curvature over each step [m/s^2] from the heights at the steps' edges (n + 1)
    and middles (n): ``4 (z_0 - 2 z_mid + z_1) / h^2``."""
    return 4.0 * (z_edges_m[:-1] - 2.0 * z_mid_m + z_edges_m[1:]) / (h_s * h_s)


# The package's roads, frozen dataclasses whose fields (their hash) name the whole profile:
# road_input keeps what it sampled on them. A CSV profile (its arrays are no key) and a
# user's road object (it may change between runs) are sampled every time.
KEYED_ROADS = (SineRoad, CurbRoad, IsoRandomRoad)
# Sampled roads a process keeps: a grid point's runs (the passive car, every controller of
# the same preview) sample one road at the same steps; a bundle has two or three of them.
ROAD_INPUTS_KEPT = 8
_SAMPLED: OrderedDict[tuple, RoadInput] = OrderedDict()


def road_input(spec: RunSpec, road: Road, n_preview: int) -> RoadInput:
    """The road under the tire for the loop: exact means over the physics steps, the ticks.

    The tire travels ``x = v t``. Over each physics step the loop gets the road's exact
    mean height (from :meth:`Road.integral_m2`) and its mean rate; each of the road's jumps
    (:attr:`Road.jumps`) is timed in the physics step it falls in, at its true time ``x / v``
    (:class:`Split`). The ticks carry the road height at ``t_k``, past
    the run's end by the controller's preview.

    On the package's own roads (:data:`KEYED_ROADS`) a process samples each road, timing
    and preview once and gives each run a copy of its arrays (:data:`ROAD_INPUTS_KEPT`).

    Raises
    ------
    InputError
        The road is shorter than the run (with its preview) needs.
    """
    if type(road) not in KEYED_ROADS:
        return _sampled(spec, road, n_preview)
    # Everything _sampled reads: the road, the run's steps and ticks, its speed, the preview.
    key = (road, spec.n_ticks, spec.substeps, spec.physics_dt_s, spec.control_dt_s, spec.speed_mps, int(n_preview))
    kept = _SAMPLED.get(key)
    if kept is None:
        kept = _SAMPLED[key] = _sampled(spec, road, n_preview)
        while len(_SAMPLED) > ROAD_INPUTS_KEPT:
            _SAMPLED.popitem(last=False)
    else:
        _SAMPLED.move_to_end(key)
    return _copy(kept)


def _copy(road: RoadInput) -> RoadInput:
    # The kept one is never handed out: a run's arrays are its own (a trajectory's road_m
    # column is a view of z_tick_m) and may be written without touching the next run's.
    arrays = {f.name: getattr(road, f.name).copy() for f in dataclasses.fields(road) if f.name != "splits"}
    return RoadInput(**arrays, splits=dict(road.splits))


def _sampled(spec: RunSpec, road: Road, n_preview: int) -> RoadInput:
    """:func:`road_input`, computed."""
    n_phys = spec.n_ticks * spec.substeps
    h, v = spec.physics_dt_s, spec.speed_mps
    assert h is not None  # RunSpec.__post_init__ fills it in
    x = v * h * np.arange(n_phys + 1)
    x_tick = v * spec.control_dt_s * np.arange(spec.n_ticks + n_preview + 1)
    needed = max(x[-1], x_tick[-1])
    if needed > road.length_m:
        raise InputError(
            f"road {road.name!r} is {road.length_m:g} m long but the run (with a preview of "
            f"{n_preview} samples) needs {needed:g} m"
        )
    z = road.height_m(x)
    integral = road.integral_m2(x)
    z_step = np.diff(integral) / np.diff(x)
    zd_step = np.diff(z) / h  # a jump included
    jumps: dict[int, list[tuple[float, float]]] = {}
    for x_jump, size in road.jumps:
        i = int(np.searchsorted(x, x_jump, side="left")) - 1  # x[i] < x_jump <= x[i + 1]
        if 0 <= i < n_phys:
            jumps.setdefault(i, []).append((x_jump, size))
    splits = {}
    for i, here in jumps.items():
        if len(here) > 1:
            continue  # two jumps inside one step: the step's exact mean and rate stand for both
        x_jump, size = here[0]
        fraction = (x_jump - x[i]) / (x[i + 1] - x[i])
        z_jump, i_jump = float(road.height_m(np.array(x_jump))), float(road.integral_m2(np.array(x_jump)))
        before = after = None
        if fraction > SPLIT_TOLERANCE:
            before = ((i_jump - integral[i]) / (x_jump - x[i]), (z_jump - size - z[i]) / (fraction * h))
        else:
            fraction = 0.0
        if fraction < 1.0 - SPLIT_TOLERANCE:
            after = ((integral[i + 1] - i_jump) / (x[i + 1] - x_jump), (z[i + 1] - z_jump) / ((1.0 - fraction) * h))
        else:
            fraction = 1.0
        splits[i] = Split(fraction, before, after, size)
    return RoadInput.from_means(
        z_step,
        zd_step,
        curvatures(z, road.height_m(0.5 * (x[:-1] + x[1:])), h),
        road.height_m(x_tick),
        physics_dt_s=h,
        control_dt_s=spec.control_dt_s,
        substeps=spec.substeps,
        splits=splits,
    )
