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
import ctypes
import math
import multiprocessing
import os
import signal
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ControllerError, InputError, UnstableRunError
from ..identification import unsupported_identifications
from ..metrics import against_reference, objective_J, settling_time_s
from ..plants.build import build_plant
from ..roads import CurbRoad
from ..sim import simulate
from ..spec import RunSpec
from ..store import Store
from ..tire_input import curb_input_metrics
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
        result = simulate(spec, plant=plant)
    except UnstableRunError as exc:
        return None, f"unstable: {exc}"
    except ControllerError as exc:  # the user's law failed: this case fails, the study goes on
        return None, f"{CONTROLLER_FAILED} {exc}"
    # An identification whose data cannot support the model is flagged by the controller;
    # a study does not score that law (controllers.sysid.IdQuality.unsupported).
    flagged = unsupported_identifications(result.controller_info)
    if flagged:
        return None, f"refused: {flagged[0]}"
    return result, "ok"


def run_group(group: Group) -> list[dict[str, Any]]:
    """Run one group and return a record per distinct run (see :func:`run_groups`)."""
    return run_groups((group,))


def run_groups(groups: Sequence[Group]) -> list[dict[str, Any]]:
    """Run groups of one grid point, each distinct run once; a record per distinct run.

    The groups share their passive run (the same vehicle, road, speed, duration, seed and
    plant: :func:`bundles`); a run that several of them hold (another study's, another
    reading profile's, the reference) is simulated once and recorded once.

    Each record (see :meth:`Store.put`) holds :func:`~quartercar_mj.metrics.run_metrics`,
    the curb metrics, ``J`` (the algorithm's own outputs and weights), ``J_open`` (the
    passive run scored with the same outputs and weights, ``u = 0``), ``J_sensor`` and
    the normalizations by the first group's reference
    (:func:`~quartercar_mj.metrics.against_reference`; the results table computes those per
    group). The passive variant is scored with the reference controller's weights, so its
    normalized response is 0 by construction. A group's reference run is recorded too, with
    ``"reference_only": True`` if no group has it as a variant.
    """
    base = groups[0].spec(PASSIVE)
    # One plant per plant options (a variant's semi-active damper is another model).
    plants = {base.plant_options: build_plant(base)}
    results: dict[str, tuple[Any, str]] = {}
    dt = base.control_dt_s

    def run(spec: RunSpec, key: str):
        if key not in results:
            plant = plants.get(spec.plant_options)
            if plant is None:
                plant = plants[spec.plant_options] = build_plant(spec)
            results[key] = _simulate(spec, plant)
        return results[key]

    records: dict[str, dict[str, Any]] = {}
    for group in groups:
        passive, passive_status = run(group.spec(PASSIVE), group.passive_key())
        if passive is None:
            raise UnstableRunError(f"passive run diverged at {group.speed_mps} m/s: {passive_status}")
        ref_key = group.reference_key()  # None exactly when the group has no reference
        ref = (
            run(group.spec(group.reference), ref_key)[0]
            if group.reference is not None and ref_key is not None
            else None
        )
        ref_objective = ref.controller_info.get("objective") if ref is not None else None
        ref_metrics = None
        if ref is not None:
            ref_metrics = dict(ref.metrics)
            ref_metrics["J_open"] = (
                objective_J(passive.trajectory, ref_objective, dt, passive=True) if ref_objective else float("nan")
            )
        wanted = [(group.variant_spec(v), key, False) for v, key in zip(group.variants, group.keys())]
        if group.reference is not None and ref_key is not None:
            wanted.append((group.spec(group.reference), ref_key, True))
        for spec, key, reference_only in wanted:
            result, status = run(spec, key)
            rec = records.get(key)
            if rec is None:
                rec = records[key] = _record(spec, key, result, status, passive, ref_metrics, dt, group.score_from_s)
                if reference_only:
                    rec["reference_only"] = True
            elif not reference_only:
                rec.pop("reference_only", None)
            if group.keep_trajectory and not reference_only and result is not None and rec["trajectory"] is None:
                rec["trajectory"] = dict(result.trajectory.columns)
    return list(records.values())


def _record(
    spec: RunSpec, key: str, result, status: str, passive, ref_metrics, dt: float, score_from_s: float | None = None
) -> dict[str, Any]:
    """The store record of one run (no trajectory); ``passive`` is the group's passive result.

    With ``score_from_s`` the run is also scored from that time to its end
    (:attr:`~quartercar_mj.studies.grid.Study.score_from_s`)."""
    rec: dict[str, Any] = {"key": key, "spec": spec.to_dict(), "status": status, "trajectory": None}
    if result is None:
        rec.update(controller={}, metrics={})
        return rec
    nan = float("nan")
    objective = result.controller_info.get("objective")
    is_passive = objective is None and spec.controller.name == PASSIVE.name
    metrics = dict(result.metrics)
    metrics.update(curb_metrics(result))
    metrics.update(curb_input_metrics(result))
    if objective is not None:
        metrics["J"] = objective_J(result.trajectory, objective, dt)
        metrics["J_open"] = objective_J(passive.trajectory, objective, dt, passive=True)
        # The sensor objective: the same outputs and Q without the force term (section 6.4).
        metrics["J_sensor"] = objective_J(result.trajectory, objective, dt, passive=True)
        if score_from_s is not None:
            jw = objective_J(result.trajectory, objective, dt, from_s=score_from_s)
            jw_open = objective_J(passive.trajectory, objective, dt, passive=True, from_s=score_from_s)
            metrics.update(
                window_from_s=float(score_from_s),
                J_window=jw,
                J_open_window=jw_open,
                norm_response_window=1.0 - jw / jw_open if jw_open > 0 else nan,
            )
    else:
        metrics.update(J=nan, J_open=nan, J_sensor=nan)
    metrics.update(identification_metrics(result.controller_info))
    rec.update(controller=result.controller_info, metrics=against_reference(metrics, ref_metrics, passive=is_passive))
    return rec


def identification_metrics(info: dict[str, Any]) -> dict[str, float]:
    """What a run's identifications were, as numbers (empty for a controller that identifies nothing).

    Returns
    -------
    dict
        ``id_fit_rank`` and ``id_fit_condition`` of the identification before the run (the
        numerical rank and effective condition number of its column-scaled data matrix at
        the fit's resolution, :func:`~quartercar_mj.controllers.sysid.fit_condition`), and for
        closed-loop re-identifications their count ``reidentifications`` and the time
        ``last_switch_s`` [s] at which the last one's law took over (NaN if none switched).
    """
    ids = info.get("identifications") or []
    if not ids:
        return {}
    closed = [h for h in ids if h.get("closed_loop")]
    switches = [float(h["t_switch_s"]) for h in closed if h.get("t_switch_s") is not None]
    finite = [t for t in switches if math.isfinite(t)]
    return {
        "id_fit_rank": float(ids[0].get("fit_rank", math.nan)),
        "id_fit_condition": float(ids[0].get("fit_condition", math.nan)),
        "reidentifications": float(len(closed)),
        "last_switch_s": max(finite) if finite else math.nan,
    }


# Status prefix of a run whose user controller failed (quartercar_mj.guard); like every
# status starting "failed" it is retried on resume.
CONTROLLER_FAILED = "failed:"
# Reason stored for a case whose worker process died on both of its attempts.
WORKER_DIED = "failed: its worker process died while running it, twice (killed, or out of memory)"
# Linux prctl option: a signal the kernel sends a process when its parent dies.
_PR_SET_PDEATHSIG = 1


def _worker_init(parent_pid: int) -> None:
    """Pool worker set-up: leave Ctrl-C to the coordinator, die with it, run BLAS on one thread.

    The kernel kills the worker (SIGKILL) when the coordinator dies, however it dies
    (SIGKILL, SIGTERM, a crash): a worker never outlives it. Where ``prctl`` is missing
    (not Linux), a daemon thread polls the parent instead. The pool already keeps every
    core busy with one case each; a BLAS thread pool per worker would only contend.
    """
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        armed = False
    if os.getppid() != parent_pid:  # the coordinator died before the signal was armed
        os._exit(1)
    if not armed:

        def watch() -> None:
            while os.getppid() == parent_pid:
                time.sleep(1.0)
            os._exit(1)

        threading.Thread(target=watch, daemon=True).start()


class StudyPool(cf.ProcessPoolExecutor):
    """A local process pool whose workers die with the coordinator (:func:`_worker_init`).

    Parameters
    ----------
    workers : int
        Worker processes.
    """

    def __init__(self, workers: int) -> None:
        super().__init__(max_workers=workers, initializer=_worker_init, initargs=(os.getpid(),))
        self.workers = workers

    def fresh(self, workers: int | None = None) -> StudyPool:
        """A new pool of ``workers`` (default: as many as this one) after this one broke."""
        return StudyPool(workers or self.workers)


# Most local worker processes per core (--workers); more only contend for the cores.
MAX_WORKERS_PER_CORE = 4


@contextlib.contextmanager
def make_executor(scheduler: str | None = None, workers: int | None = None) -> Iterator[cf.Executor]:
    """The executor a study runs on.

    Parameters
    ----------
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``); its workers must
        be able to import this package. Default: a local :class:`StudyPool`.
    workers : int, optional
        Local processes (default: all cores; at most :data:`MAX_WORKERS_PER_CORE` per core).

    Raises
    ------
    InputError
        ``workers`` out of range, or the scheduler cannot be reached.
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
    cores = os.cpu_count() or 1
    n = workers if workers is not None else cores
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_WORKERS_PER_CORE * cores:
        # A fork pool starts every worker at once: 100 000 of them stall the machine.
        raise InputError(
            f"workers={n!r} must be an integer from 1 to {MAX_WORKERS_PER_CORE * cores} "
            f"({MAX_WORKERS_PER_CORE} x the {cores} cores here)"
        )
    pool = StudyPool(n)
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def pending_groups(studies: Sequence[Study], store: Store) -> list[Group]:
    """Groups with at least one run (or a wanted trajectory) not yet in the store.

    A run stored as failed (:data:`WORKER_DIED`) is pending again: resuming retries it.
    """
    return _pending([g for study in studies for g in study.groups()], store)


def _pending(groups: Sequence[Group], store: Store) -> list[Group]:
    """:func:`pending_groups` of groups already built (their keys hashed once)."""
    out, seen = [], set()
    for group in groups:
        ident = (group.keys(), group.keep_trajectory, group.reference)
        if ident not in seen and not group.done(store):
            seen.add(ident)
            out.append(group)
    return out


@dataclass(frozen=True)
class StudyOutcome:
    """What :func:`run_studies` did.

    Attributes
    ----------
    groups_run : int
        Groups (grid points) computed now.
    runs_done, runs_failed, runs_skipped : int
        Runs computed and stored now (the failed ones among them); stored as failed (their
        worker died twice, or their controller failed); already in the store before this call.
    failed : tuple of str
        One line per failed case.
    run_cpu_s : float
        CPU time [s] the workers spent inside the groups computed now (plant set-up,
        identification, simulation, metrics; not pickling, scheduling or the store).
    """

    groups_run: int
    runs_done: int
    runs_failed: int
    runs_skipped: int
    failed: tuple[str, ...] = ()
    run_cpu_s: float = 0.0

    def summary(self) -> str:
        """``"N runs done, M failed, K skipped (already stored)"``."""
        return f"{self.runs_done} runs done, {self.runs_failed} failed, {self.runs_skipped} skipped (already stored)"


class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C during a study: the runs finished so far are stored; the message says how to resume."""


def _run_timed(bundle: tuple[Group, ...]) -> tuple[list[dict[str, Any]], float]:
    """:func:`run_groups` and the CPU time [s] it took in this process."""
    c0 = time.process_time()
    records = run_groups(bundle)
    return records, time.process_time() - c0


def _run_marked(bundle: tuple[Group, ...], marks: str, ident: int) -> tuple[list[dict[str, Any]], float]:
    # The marker file says "a worker is running this group": after a worker died, the
    # groups whose markers remain were in flight, and only they are suspects.
    mark = Path(marks) / str(ident)
    mark.write_text(str(os.getpid()))
    try:
        return _run_timed(bundle)
    finally:
        mark.unlink(missing_ok=True)


def bundles(groups: Sequence[Group]) -> list[tuple[Group, ...]]:
    """The groups by grid point (one passive run: same vehicle, road, speed, duration, seed
    and plant), in order of first appearance: the unit of work, so that a run several
    groups hold is simulated once (:func:`run_groups`)."""
    out: dict[str, list[Group]] = {}
    for g in groups:
        out.setdefault(g.passive_key(), []).append(g)
    return [tuple(b) for b in out.values()]


def _n_runs(bundle: Sequence[Group]) -> int:
    return len({k for g in bundle for k in g.keys()})


def _describe(bundle: Sequence[Group]) -> str:
    g = bundle[0]
    return f"{g.vehicle.name} {g.road.kind} {g.speed_mps:g} m/s ({_n_runs(bundle)} runs)"


def _failed_records(bundle: Sequence[Group], reason: str) -> list[dict[str, Any]]:
    specs = {k: g.variant_spec(v) for g in bundle for k, v in zip(g.keys(), g.variants)}
    return [
        {"key": key, "spec": spec.to_dict(), "status": reason, "controller": {}, "metrics": {}}
        for key, spec in specs.items()
    ]


def _killed_on_dask(exc: BaseException) -> bool:
    # Dask reschedules the tasks of a lost worker itself and gives up on a task that
    # keeps killing workers with KilledWorker.
    return type(exc).__name__ == "KilledWorker"


def run_studies(studies: Sequence[Study], store: Store, executor: cf.Executor, progress: bool = True) -> StudyOutcome:
    """Run every pending group of ``studies`` on ``executor``; store runs as they finish.

    Lost workers: when a :class:`StudyPool` worker dies mid-case (SIGKILL, out of memory),
    the pool breaks; the cases that were running get one retry each, alone on a fresh
    one-worker pool (so a case that kills its worker again is known to be the one), and
    the cases that had not started continue on a fresh pool. A case that kills its worker
    twice is stored as failed (:data:`WORKER_DIED`); the study goes on. On Dask, the
    cluster retries a lost worker's tasks itself; a task it gives up on is stored as failed.

    Raises
    ------
    StudyInterrupted
        On Ctrl-C, after stopping the workers; what finished is stored.
    """
    from tqdm import tqdm

    # The groups are built once, so each run's key is hashed once (Group.keys).
    all_groups = [g for s in studies for g in s.groups()]
    groups = _pending(all_groups, store)
    every = {k for g in all_groups for k in g.keys()}
    skipped = len(every - {k for g in groups for k in g.keys()})
    if not groups:
        return StudyOutcome(0, 0, 0, skipped)
    queue = bundles(groups)
    bar = tqdm(total=sum(_n_runs(b) for b in queue), unit="run", disable=not progress, desc="runs", dynamic_ncols=True)
    failed: list[str] = []
    failed_runs: list[str] = []  # one line per run stored as failed by its controller
    n_failed = n_done = ran = 0
    cpu = 0.0
    pool = executor
    owned: list[cf.Executor] = []
    try:
        with tempfile.TemporaryDirectory(prefix="quartercar-marks-") as marks:
            while queue:
                unfinished, broken, stored, took = _run_round(queue, pool, store, marks, bar, failed_runs)
                cpu += took
                ran += sum(len(b) for b in queue) - sum(len(queue[i]) for i in unfinished)
                n_done += stored
                if not unfinished:
                    break
                if not broken:  # Dask gave up on these: their tasks kept killing workers
                    for b in (queue[i] for i in unfinished):
                        store.put(_failed_records(b, WORKER_DIED))
                        failed.append(_describe(b))
                        n_failed += _n_runs(b)
                    break
                if not isinstance(pool, StudyPool):
                    raise cf.process.BrokenProcessPool("a worker of the study's process pool died")
                pool.shutdown(wait=True, cancel_futures=True)
                running = {int(p.name) for p in Path(marks).iterdir()}
                for p in Path(marks).iterdir():
                    p.unlink()
                # Positions in the queue, not the groups themselves: comparing frozen groups
                # field by field is quadratic in a large grid.
                suspects = [queue[i] for i in unfinished if i in running]
                for b in suspects:  # one retry each, alone
                    iso = pool.fresh(1)
                    owned.append(iso)
                    left, _, stored, took = _run_round([b], iso, store, marks, bar, failed_runs)
                    cpu += took
                    n_done += stored
                    iso.shutdown(wait=True, cancel_futures=True)
                    for p in Path(marks).iterdir():  # a worker that died here left its marker
                        p.unlink()
                    if left:
                        store.put(_failed_records(b, WORKER_DIED))
                        failed.append(_describe(b))
                        n_failed += _n_runs(b)
                    else:
                        ran += len(b)
                queue = [queue[i] for i in unfinished if i not in running]
                if queue:
                    pool = pool.fresh()
                    owned.append(pool)
    except KeyboardInterrupt:
        for ex in [pool, *owned]:
            if isinstance(ex, cf.ProcessPoolExecutor):
                ex.shutdown(wait=False, cancel_futures=True)
        for child in multiprocessing.active_children():
            child.terminate()
        raise StudyInterrupted(
            f"interrupted: {len(every) - sum(len(set(g.keys())) for g in _pending(all_groups, store))} of "
            f"{len(every)} runs are stored in {store.path}; "
            "run the same command again to resume"
        ) from None
    finally:
        bar.close()
        for ex in owned:
            ex.shutdown(wait=False, cancel_futures=True)
    # The runs whose controller failed were stored (as failed): they count as failed, not done.
    return StudyOutcome(
        ran, n_done - len(failed_runs), n_failed + len(failed_runs), skipped, (*failed_runs, *failed), cpu
    )


# Cases in flight per worker: the coordinator holds this many futures, never the whole grid.
IN_FLIGHT_PER_WORKER = 4
# Longest time [s] finished runs wait in the coordinator before they are committed.
COMMIT_EVERY_S = 1.0


def _run_round(
    queue: Sequence[tuple[Group, ...]], pool: cf.Executor, store: Store, marks: str, bar, failed: list[str]
) -> tuple[list[int], bool, int, float]:
    """Stream ``queue`` (:func:`bundles`) through ``pool`` (a bounded window in flight) and
    store what finishes; a line per run stored as failed is appended to ``failed``.

    Returns (the positions in ``queue`` of the unfinished bundles, ascending; whether the
    pool broke; runs stored; the workers' CPU time [s] inside the finished bundles).
    """
    workers = pool.workers if isinstance(pool, StudyPool) else 16
    window = IN_FLIGHT_PER_WORKER * workers
    todo = iter(enumerate(queue))
    in_flight: dict[cf.Future, int] = {}
    unfinished: list[int] = []
    broken, stored, cpu = False, 0, 0.0

    def submit() -> bool:
        nxt = next(todo, None)
        if nxt is None:
            return False
        i, g = nxt
        fut = pool.submit(_run_marked, g, marks, i) if isinstance(pool, StudyPool) else pool.submit(_run_timed, g)
        in_flight[fut] = i
        return True

    # Finished runs are committed in batches: a commit waits for the disk (about 25 ms on
    # the development VM, as long as a run), and a study of 10^3 groups would spend most of a
    # minute in them. At most COMMIT_EVERY_S of work is lost if the coordinator is killed
    # (it is run again on resume); every other way out stores the batch first.
    batch: list[dict[str, Any]] = []
    last_commit = time.monotonic()

    def commit() -> None:
        nonlocal last_commit
        if batch:
            store.put(batch)
            batch.clear()
        last_commit = time.monotonic()

    try:
        while len(in_flight) < window and submit():
            pass
        while in_flight:
            done, _ = cf.wait(in_flight, timeout=COMMIT_EVERY_S, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                i = in_flight.pop(fut)
                exc = fut.exception()
                if exc is None:
                    records, took = fut.result()
                    cpu += took
                    batch.extend(records)
                    stored += sum(not r.get("reference_only") for r in records)
                    g = queue[i][0]
                    where = f"{g.vehicle.name} {g.road.kind} {g.speed_mps:g} m/s"
                    failed.extend(
                        f"{where}: {r['status'].removeprefix(CONTROLLER_FAILED).strip()}"
                        for r in records
                        if str(r["status"]).startswith(CONTROLLER_FAILED) and not r.get("reference_only")
                    )
                    bar.update(_n_runs(queue[i]))
                elif isinstance(exc, cf.process.BrokenProcessPool):
                    broken = True
                    unfinished.append(i)
                elif _killed_on_dask(exc):
                    unfinished.append(i)
                else:
                    raise exc
            while not broken and len(in_flight) < window and submit():
                pass
            if time.monotonic() - last_commit >= COMMIT_EVERY_S:
                commit()
    except BaseException:
        for fut in in_flight:
            fut.cancel()
        raise
    finally:
        commit()
    unfinished.extend(i for i, _ in todo)  # never submitted: the pool broke first
    return sorted(unfinished), broken, stored, cpu


__all__ = [
    "curb_metrics",
    "run_group",
    "run_groups",
    "bundles",
    "make_executor",
    "pending_groups",
    "run_studies",
    "StudyOutcome",
    "StudyInterrupted",
    "StudyPool",
    "WORKER_DIED",
]
