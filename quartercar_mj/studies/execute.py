"""Running studies: groups on any ``concurrent.futures.Executor``, runs stored as they finish.

:func:`run_group` runs one :class:`~quartercar_mj.studies.grid.Group` and returns a record
per run with the report's normalized metrics (and the curb metrics) already computed.
The executor is a local process pool or a Dask distributed cluster (:func:`make_executor`).
The coordinating process stores each finished run in a :class:`~quartercar_mj.store.Store`
(:func:`run_studies`), so an interrupted study resumes where it stopped.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import os
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from ..errors import InputError, UnstableRunError
from ..metrics import normalized, objective_J, settling_time_s
from ..plants.build import build_plant
from ..roads import CurbRoad
from ..sim import simulate
from ..spec import ControllerSpec, RunSpec
from ..store import Store
from .grid import (
    COMMAND_ONSET_FRACTION,
    CURB_PREDROP_MARGIN_S,
    CURB_SETTLING_BAND,
    PASSIVE,
    Group,
    Study,
)


def curb_metrics(result) -> dict[str, float]:
    """Time-history metrics on the curb (figures 10-11).

    ``curb_settling_s``: time after the tire reaches the rise until the chassis height
    stays within :data:`CURB_SETTLING_BAND` of the curb height of its final value, in a
    window ending :data:`CURB_PREDROP_MARGIN_S` before the drop (or at the run's end).
    ``curb_settled``: 1 if it settled inside that window, 0 if not; then
    ``curb_settling_s`` is the window's length (to within a tick), a lower bound rather
    than a time: at high speed the window is shorter than the transient (1.5 s at 20 m/s).
    ``curb_command_lead_s``: how long before the rise the actuator command first exceeds
    :data:`COMMAND_ONSET_FRACTION` of its peak (0 if it does not act before the rise).
    """
    spec = result.spec
    road = spec.road.build(spec.seed)
    if not isinstance(road, CurbRoad):
        return {}
    traj = result.trajectory
    t_rise = road.rise_at_m / spec.speed_mps
    t_drop = road.drop_at_m / spec.speed_mps
    t = traj["t_s"]
    # The window ends before the drop comes into a preview controller's view.
    t_end = min(t_drop - CURB_PREDROP_MARGIN_S, t[-1])
    settle = settling_time_s(t, traj["z_s_m"], t_rise, CURB_SETTLING_BAND * abs(road.height_step_m), t_end)
    settled = float(settle < (t_end - t_rise) - 0.5 * spec.control_dt_s) if math.isfinite(settle) else math.nan
    cmd = np.abs(traj["force_cmd_N"])
    peak = float(np.max(cmd))
    acting = np.flatnonzero(cmd > COMMAND_ONSET_FRACTION * peak) if peak > 0 else np.array([], int)
    lead = max(0.0, t_rise - float(t[acting[0]])) if acting.size and t_rise <= t[-1] else 0.0
    return {"curb_settling_s": settle, "curb_settled": settled, "curb_command_lead_s": lead}


def _simulate(spec: RunSpec, plant):

    try:
        return simulate(spec, plant=plant), "ok"
    except UnstableRunError as exc:
        return None, f"unstable: {exc}"


def run_group(group: Group) -> list[dict[str, Any]]:
    """Run one group and return a record per distinct variant run (see :meth:`Store.put`).

    Each record's metrics hold :func:`~quartercar_mj.metrics.run_metrics`, the curb
    metrics, ``J`` (the algorithm's own outputs and weights), ``J_open`` (the passive
    run scored with the same outputs and weights, ``u = 0``) and the normalizations.
    The passive variant is scored with the reference controller's weights, so its
    normalized response is 0 by construction.
    """

    base = group.spec(PASSIVE)
    plant = build_plant(base)
    results: dict[str, tuple[Any, str]] = {}

    def run(controller: ControllerSpec):
        spec = group.spec(controller)
        key = spec.key()
        if key not in results:
            results[key] = _simulate(spec, plant)
        return results[key]

    passive, passive_status = run(PASSIVE)
    if passive is None:
        raise UnstableRunError(f"passive run diverged at {group.speed_mps} m/s: {passive_status}")
    ref = run(group.reference)[0] if group.reference is not None else None
    ref_objective = ref.controller_info.get("objective") if ref is not None else None
    nan = float("nan")
    ref_force = ref.metrics["rms_force_N"] if ref is not None else nan
    ref_power = ref.metrics["mean_abs_power_W"] if ref is not None else nan
    dt = base.control_dt_s

    records, seen = [], set()
    for variant in group.variants:
        spec = group.spec(variant.controller)
        key = spec.key()
        if key in seen:
            continue
        seen.add(key)
        result, status = run(variant.controller)
        rec: dict[str, Any] = {"key": key, "spec": spec.to_dict(), "status": status, "trajectory": None}
        if result is None:
            rec.update(controller={}, metrics={})
            records.append(rec)
            continue
        objective = result.controller_info.get("objective")
        if objective is None and variant.controller.name == PASSIVE.name:
            objective = ref_objective
        metrics = dict(result.metrics)
        metrics.update(curb_metrics(result))
        if objective is not None:
            J = objective_J(result.trajectory, objective, dt)
            J_open = objective_J(passive.trajectory, objective, dt, passive=True)
            # The sensor objective: the same outputs and Q without the force term (section 6.4).
            J_sensor = objective_J(result.trajectory, objective, dt, passive=True)
        else:
            J = J_open = J_sensor = nan
        metrics.update(J=J, J_open=J_open, ref_rms_force_N=ref_force, ref_mean_abs_power_W=ref_power)
        metrics.update(normalized(J, J_open, metrics["rms_force_N"], ref_force, metrics["mean_abs_power_W"], ref_power))
        metrics.update(J_sensor=J_sensor, norm_sensor_response=1.0 - J_sensor / J_open if J_open > 0 else nan)
        rec.update(controller=result.controller_info, metrics=metrics)
        if group.keep_trajectory:
            rec["trajectory"] = dict(result.trajectory.columns)
        records.append(rec)
    return records


@contextlib.contextmanager
def make_executor(scheduler: str | None = None, workers: int | None = None) -> Iterator[cf.Executor]:
    """The executor a study runs on.

    Parameters
    ----------
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``); its workers must
        be able to import this package. Default: a local process pool.
    workers : int, optional
        Local processes (default: all cores).
    """
    if scheduler:
        from dask.distributed import Client

        try:
            client = Client(scheduler, timeout=10)
        except (OSError, ValueError, TypeError) as exc:  # unreachable, timed out, malformed address
            raise InputError(f"cannot reach Dask scheduler {scheduler!r}: {exc}") from None
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise InputError(f"workers={n} must be >= 1")
    with cf.ProcessPoolExecutor(max_workers=n) as pool:
        yield pool


def pending_groups(studies: Sequence[Study], store: Store) -> list[Group]:
    """Groups with at least one run (or a wanted trajectory) not yet in the store."""
    out, seen = [], set()
    for study in studies:
        for group in study.groups():
            ident = (tuple(group.keys()), group.keep_trajectory, group.reference)
            if ident not in seen and not group.done(store):
                seen.add(ident)
                out.append(group)
    return out


def run_studies(studies: Sequence[Study], store: Store, executor: cf.Executor, progress: bool = True) -> int:
    """Run every pending group of ``studies`` on ``executor``; store runs as they finish.

    Returns
    -------
    int
        The number of groups run (0 when everything was already stored).
    """
    from tqdm import tqdm

    groups = pending_groups(studies, store)
    if not groups:
        return 0
    futures = {executor.submit(run_group, g): g for g in groups}
    bar = tqdm(
        total=sum(len(g.variants) for g in groups), unit="run", disable=not progress, desc="runs", dynamic_ncols=True
    )
    try:
        for fut in cf.as_completed(futures):
            store.put(fut.result())
            bar.update(len(futures[fut].variants))
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    finally:
        bar.close()
    return len(groups)


__all__ = ["curb_metrics", "run_group", "make_executor", "pending_groups", "run_studies"]
