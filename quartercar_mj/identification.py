"""The identification experiment a GPC controller asks for, run on the MuJoCo plant.

Measured, not computed: the controller's excitation drives the same plant as the main
run, over a road disturbance prescribed in time, and the controller fits its model to
what the sensors read (report section 4.3; docs/decisions.md#id-run). The experiment does
not depend on the main run's road or speed, so a process runs each distinct one once and
replays it to the next controller that asks for it (:class:`ExperimentCache`). A controller
whose excitation is open loop (:meth:`~Controller.identification_forces`: GPC's seeded
white force) has its experiment run in the compiled loop with those forces prescribed
(:func:`~quartercar_mj.loop.drive_prescribed`) and fed to it afterwards: the same data
to the bit, without a Python call per tick.
"""

from __future__ import annotations

import copy
import dataclasses
import json
from collections import OrderedDict
from collections.abc import Hashable
from typing import Any, Generic, TypeVar

import numpy as np

from .controllers import Controller, DesignError, IdentificationRequest, Observation
from .errors import InputError
from .integrity import sha256_of
from .loop import drive, drive_prescribed
from .plants.base import Plant
from .road_sampling import RoadInput
from .roads import linear_integral
from .spec import ROAD_TIMING, RunSpec

# The report's composite identification disturbance (section 6.3) [Hz].
MULTISINE_HZ = (1.0, 5.0, 7.0, 11.0, 17.0)


def disturbance_road(
    req: IdentificationRequest, t_s: np.ndarray, control_dt_s: float, seed: int, integral: bool = False
) -> np.ndarray:
    """Road height [m] of the identification experiment at times ``t_s`` (or, with
    ``integral``, its running integral from 0 [m s]).

    White noise is drawn at the control ticks (seeded with ``[seed, 1]``) and linearly
    interpolated in between, so the road rate stays finite.
    """
    a = req.amplitude_m
    if req.disturbance in ("sine", "multisine"):
        freqs = (req.frequency_Hz,) if req.disturbance == "sine" else MULTISINE_HZ
        gain = a / len(freqs)
        w = 2 * np.pi * np.asarray(freqs)[:, None]
        if integral:
            return gain * np.sum((1.0 - np.cos(w * t_s)) / w, axis=0)
        return gain * np.sum(np.sin(w * t_s), axis=0)
    if req.disturbance == "white":
        n = int(np.ceil(t_s[-1] / control_dt_s)) + 2
        ticks = a * np.random.default_rng([seed, 1]).standard_normal(n)
        grid = control_dt_s * np.arange(n)
        return linear_integral(t_s, grid, ticks) if integral else np.interp(t_s, grid, ticks)
    if req.disturbance == "none":
        return np.zeros_like(t_s)
    raise InputError(f"unknown identification disturbance {req.disturbance!r}")


K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


class LruCache(Generic[K, V]):
    """Entries by key, the least recently used dropped beyond :attr:`max_entries`, with the
    counts of hits and misses its user keeps."""

    def __init__(self, max_entries: int = 64) -> None:
        self.max_entries = max_entries
        self._entries: OrderedDict[K, V] = OrderedDict()
        self.hits = self.misses = 0

    def get(self, key: K) -> V | None:
        entry = self._entries.get(key)
        if entry is not None:
            self._entries.move_to_end(key)
        return entry

    def put(self, key: K, entry: V) -> None:
        self._entries[key] = entry
        self._entries.move_to_end(key)
        while len(self._entries) > self.max_entries:
            self._entries.popitem(last=False)

    def clear(self) -> None:
        self._entries.clear()
        self.hits = self.misses = 0


class ExperimentCache(LruCache[str, list[tuple[Observation, float]]]):
    """Identification experiments already run in this process, for replay.

    An experiment's sensor readings depend on the plant, the road disturbance, the seed
    and the controller's excitation, not on the main run's road or speed: every GPC run of
    a study's vehicle repeats the same one. Each entry keeps what the controller observed
    and commanded at every tick; a later controller of the same experiment is fed the
    same observations, and the replay counts only if it commands exactly the same forces
    (then it has exactly the data the experiment would give it). Least recently used
    entries go beyond :attr:`max_entries`.
    """


# Entries each process keeps. The full reproduce's queue interleaves 362 distinct GPC
# identifications (the road realizations each seed their own), dealt alternately to the
# workers: with 64 entries the two workers identified 3110 times, with 512 724 times
# (counted on the queue). An entry pair (experiment, identified controller) holds about
# 0.2 MB, so at most about 100 MB a process.
KEPT_IDENTIFICATIONS = 512

#: The process's cache (each worker of a study has its own).
EXPERIMENTS = ExperimentCache(KEPT_IDENTIFICATIONS)


class IdentifiedCache(LruCache[tuple[Hashable, str], Controller]):
    """Controllers as their identification left them, for copies.

    A built-in controller's state after :meth:`~Controller.finish_identification` is a
    function of its pristine design (its spec, vehicle and control period:
    :func:`~quartercar_mj.registry.make_controller` hands out copies of one design) and of
    the experiment's data (:func:`experiment_key`): a study's GPC runs on every road and
    speed of a vehicle fit and design the same law from the same experiment. Each entry is a
    controller right after its identification, never run; :func:`identify` hands out deep
    copies of it, so a hit skips the replay, the ARX fit and the law's design, and the copy
    is the controller a fresh identification would give, to the bit. Identifications the
    data cannot support are not kept (they raise each time). Least recently used entries go
    beyond :attr:`max_entries`.
    """


#: The process's identified controllers (each worker of a study has its own).
IDENTIFIED = IdentifiedCache(KEPT_IDENTIFICATIONS)


def experiment_key(spec: RunSpec, plant: Plant, req: IdentificationRequest, n_preview: int) -> str:
    """What an identification experiment's readings depend on, as a string: the plant it
    runs on (vehicle, kind, rig, model file and its contents, steps, actuator lag, a rig's command delay),
    the request, the seed and the preview length of the observations."""
    model = spec.mjcf_path if plant.road_input else None
    parts: dict[str, Any] = {
        "vehicle": dataclasses.asdict(spec.vehicle),
        "plant": type(plant).__name__,
        "rig": spec.rig.to_dict() if spec.rig is not None and plant.road_input else None,
        "mjcf": [str(model), sha256_of(model)] if model is not None else None,  # not the road CSV's
        "dt": [spec.physics_dt_s, spec.control_dt_s],
        "request": dataclasses.asdict(req),
        "seed": spec.seed,
        "preview": n_preview,
        "road_timing": ROAD_TIMING,
    }
    if spec.bump_stop and plant.road_input:  # the idealized car with its end stops
        parts["bump_stop"] = True
    if spec.tire_spring != "bilateral" and plant.road_input:
        parts["tire_spring"] = spec.tire_spring
    delay_s = float(getattr(plant, "command_delay_s", 0.0))  # a rig's late real-time target
    if delay_s and plant.road_input:
        parts["command_delay_s"] = delay_s
    if spec.plant_options.actuator_bandwidth_Hz is not None and plant.road_input:
        # The lag is the plant's (the experiment's plant keeps it; a damper it drops).
        parts["actuator_bandwidth_Hz"] = spec.plant_options.actuator_bandwidth_Hz
    return json.dumps(parts, sort_keys=True, default=str)


class _Recorder(Controller):
    """Passes observations to a controller and keeps them with its commands (it offers no
    :meth:`~Controller.linear_law`: the loop calls it, and so the controller, every tick)."""

    def __init__(self, ctrl: Controller) -> None:
        self.ctrl, self.name = ctrl, ctrl.name
        self.seen: list[tuple[Observation, float]] = []

    def __call__(self, obs: Observation):
        u = self.ctrl(obs)
        self.seen.append((obs, u))
        return u


def _replay(ctrl: Controller, seed: int, entry: list[tuple[Observation, float]]) -> bool:
    """Feed a stored experiment to ``ctrl``; True if it commanded exactly the stored forces."""
    ctrl.begin_identification(seed)
    for obs, u in entry:
        if ctrl(obs) != u:
            return False
    return True


def unsupported_identifications(controller_info: dict) -> list[str]:
    """Why each identification of a run could not support its model (empty: all sound).

    Parameters
    ----------
    controller_info : dict
        A controller's ``describe()`` (``SimResult.controller_info``); its
        ``identifications`` carry ``supported`` and ``unsupported_reason``
        (``controllers.sysid.IdQuality``).

    Returns
    -------
    list of str
        One reason per flagged identification, in order.
    """
    return [
        str(ident.get("unsupported_reason", "the data cannot support the model"))
        for ident in controller_info.get("identifications", [])
        if not ident.get("supported", True)
    ]


def resolved_request(spec: RunSpec, req: IdentificationRequest) -> IdentificationRequest:
    """``req`` with an operating-point disturbance made the road's own sine at the run's speed."""
    if req.disturbance == "operating":
        # The road's own excitation at this speed (RunSpec checked the road is the sine).
        return dataclasses.replace(req, disturbance="sine", frequency_Hz=spec.speed_mps / spec.road.sine_wavelength_m)
    return req


def identify(
    spec: RunSpec,
    plant: Plant,
    ctrl: Controller,
    req: IdentificationRequest,
    design_key: Hashable | None,
    cache: ExperimentCache | None = EXPERIMENTS,
    identified: IdentifiedCache | None = IDENTIFIED,
) -> Controller:
    """The controller ``ctrl`` becomes once identified on ``plant``: ``ctrl`` itself after
    :func:`run_identification`, or a copy of the one an identical identification left.

    Parameters
    ----------
    spec, plant, ctrl, req
        As for :func:`run_identification`.
    design_key : hashable or None
        What ``ctrl``'s pristine state is a function of (for a built-in controller from
        :func:`~quartercar_mj.registry.make_controller`: its spec, vehicle and control
        period), or ``None`` for a controller whose state nothing names (a user's object,
        one behind a link): it always identifies itself.
    cache : ExperimentCache or None
        The experiments (see :func:`run_identification`).
    identified : IdentifiedCache or None
        The identified controllers; ``None`` always identifies.

    Returns
    -------
    Controller
        The identified controller (``ctrl``, or a deep copy of a cached one).
    """
    key = None
    if design_key is not None and identified is not None:
        key = (design_key, experiment_key(spec, plant, resolved_request(spec, req), int(ctrl.preview_samples)))
        hit = identified.get(key)
        if hit is not None:
            identified.hits += 1
            return copy.deepcopy(hit)
    run_identification(spec, plant, ctrl, req, cache)
    if key is not None:
        assert identified is not None  # a key is made only with the cache
        identified.misses += 1
        identified.put(key, copy.deepcopy(ctrl))
    return ctrl


def run_identification(
    spec: RunSpec,
    plant: Plant,
    ctrl: Controller,
    req: IdentificationRequest,
    cache: ExperimentCache | None = EXPERIMENTS,
) -> None:
    """Run the experiment on ``plant`` and let ``ctrl`` identify; leaves the plant reset.

    With a ``cache``, an experiment already run in this process is replayed instead
    (:class:`ExperimentCache`); ``None`` always runs it.

    Raises
    ------
    InputError
        The controller refuses the data (see :func:`controllers.sysid.identify`), or the
        plant's road is geometry (contact tires) rather than prescribed.
    UnstableRunError
        The plant diverged during the experiment.
    """
    if not plant.road_input or plant.tire != "ideal":
        raise InputError(
            f"the identification experiment prescribes the road in time, which needs tire='ideal'; "
            f"tire {plant.tire!r} rolls over road geometry"
        )
    req = resolved_request(spec, req)
    n, sub, dt_c, dt_p = req.n_samples, spec.substeps, spec.control_dt_s, spec.physics_dt_s
    assert dt_p is not None  # RunSpec.__post_init__ fills it in
    n_prev = int(ctrl.preview_samples)
    key = experiment_key(spec, plant, req, n_prev) if cache is not None else None
    entry = cache.get(key) if cache is not None and key is not None else None
    if entry is not None and _replay(ctrl, spec.seed, entry):
        assert cache is not None  # the entry came from it
        cache.hits += 1
    else:
        if entry is not None:
            ctrl.reset()  # a partial replay: start the controller afresh
        road = RoadInput.from_function(
            lambda t: disturbance_road(req, t, dt_c, spec.seed),
            lambda t: disturbance_road(req, t, dt_c, spec.seed, integral=True),
            disturbance_road(req, dt_c * np.arange(n + n_prev + 1), dt_c, spec.seed),  # observed as in the main run
            n_ticks=n,
            physics_dt_s=dt_p,
            control_dt_s=dt_c,
            substeps=sub,
        )
        plant.reset()
        ran = _compiled_experiment(plant, ctrl, road, spec.seed, n, sub, dt_c, n_prev, spec.vehicle.actuator_limit_N)
        if ran is None:
            plant.reset()
            ran = _python_experiment(plant, ctrl, road, spec.seed, n, sub, dt_c, n_prev, spec.vehicle.actuator_limit_N)
        plant.reset()
        if cache is not None:
            assert key is not None  # computed whenever there is a cache
            cache.misses += 1
            cache.put(key, ran)
    try:
        ctrl.finish_identification()
    except DesignError as exc:  # the data cannot support the controller's model
        raise InputError(str(exc)) from None


def _python_experiment(
    plant: Plant,
    ctrl: Controller,
    road: RoadInput,
    seed: int,
    n: int,
    sub: int,
    dt_c: float,
    n_prev: int,
    limit_N: float,
) -> list[tuple[Observation, float]]:
    """The experiment calling the controller every tick: what it observed and commanded."""
    ctrl.begin_identification(seed)
    recorder = _Recorder(ctrl)
    # The experiment stands still: the disturbance is prescribed in time (speed 0).
    drive(
        plant,
        recorder,
        road,
        n_ticks=n,
        substeps=sub,
        control_dt_s=dt_c,
        speed_mps=0.0,
        force_limit_N=limit_N,
        n_preview=n_prev,
        record_internals=False,
    )
    return recorder.seen


def _compiled_experiment(
    plant: Plant,
    ctrl: Controller,
    road: RoadInput,
    seed: int,
    n: int,
    sub: int,
    dt_c: float,
    n_prev: int,
    limit_N: float,
) -> list[tuple[Observation, float]] | None:
    """The experiment with the controller's open-loop excitation prescribed, in compiled
    code, then fed to the controller (:func:`_replay`): what it observed and commanded at
    each tick, the controller left as the Python experiment leaves it. ``None`` (the
    controller reset, the plant as it was) where the controller declares no open-loop
    excitation (:meth:`~Controller.identification_forces`), the compiled loop does not
    run this plant, or the controller commands other forces than it declared."""
    forces = ctrl.identification_forces(seed, n)
    if forces is None:
        return None
    out = drive_prescribed(plant, road, forces, n_ticks=n, substeps=sub, control_dt_s=dt_c, force_limit_N=limit_N)
    if out is None:
        return None
    # The observations as the Python loop builds them (loop._drive_python), to the bit.
    rows = out.measured[:, :5].tolist()
    z_tick = road.z_tick_m
    z_l, zd_l = z_tick[: n + 1].tolist(), road.zd_tick_mps[:n].tolist()
    entry = []
    for k, u in enumerate(out.command_N.tolist()):
        z_s, zd_s, zdd_s, z_u, zd_u = rows[k]
        obs = Observation(k * dt_c, z_s, zd_s, zdd_s, z_u, zd_u, z_l[k], zd_l[k], z_tick[k + 1 : k + 1 + n_prev], 0.0)
        entry.append((obs, u))
    if _replay(ctrl, seed, entry):
        return entry
    ctrl.reset()  # it did not command what it declared: the experiment runs in Python
    return None
