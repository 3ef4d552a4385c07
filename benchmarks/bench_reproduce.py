"""Wall time of the full ``quartercar reproduce`` on this machine, and what bounds it.

Prints, measured in this one process:

- for the study with the Perryman 3 road realizations and for the same study without them
  (seed 0 alone, the study before the realizations): its wall time, the workers' summed
  CPU time inside the runs (plant set-up, identification, simulation, metrics), and the
  bare-step floor: ``mj_step`` alone taking the same physics steps on the same models (one
  plant per grid point, stepped in C for the steps of every distinct run there) on the same
  number of workers, and the ratios wall / floor;
- the wall time of the whole study (fresh store), split into the simulation phase
  (all cases on a local process pool over every core) and the artifacts phase
  (results table, figures, REPRODUCTION.md), and its CPU time (this process and the pool
  workers: on a shared machine the CPU time is the comparable figure);
- the number of simulations (variants plus the passive and reference runs each
  (vehicle, road, speed) group needs, each distinct run once across studies and reading
  profiles, as the executor runs them) and simulations per second;
- the serial cost of one 12 s run per controller (best of ``--repeat``), the serial
  CPU time the study would take from those, and the parallel efficiency
  ``serial estimate / (simulation wall x workers)``;
- a whole 12 s LQR run's cost per simulated second (the compiled loop, and the Python
  loop that calls the controller object every tick) against a bare Python loop of
  ``mj_step`` on the same compiled model at the same physics step and against MuJoCo taking
  those steps in one call (best of ``--repeat``), on the 20 m/s sine (2.5 ms, every physics
  step gets its road), the 10 m/s sine (5 ms) and the curb (5 ms, its level ticks inside
  MuJoCo in one call);
- the identification experiments run and replayed from the cache in this process.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from collections import Counter

from quartercar_mj import sim
from quartercar_mj.app.reproduce import reproduce
from quartercar_mj.identification import EXPERIMENTS, IDENTIFIED
from quartercar_mj.params import vehicle
from quartercar_mj.profiles import default_profiles, profile
from quartercar_mj.reproduction.studies import report_studies
from quartercar_mj.spec import RoadSpec, RunSpec
from quartercar_mj.store import Store
from quartercar_mj.studies.execute import pending_groups
from quartercar_mj.studies.grid import PASSIVE


def cpu_s() -> float:
    """CPU time [s] of this process and of its waited-for children (the pool workers)."""
    return sum(
        u.ru_utime + u.ru_stime
        for u in (resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    )


def own_cpu_s() -> float:
    """CPU time [s] of this process alone (the coordinator: scheduling, the store, the tables)."""
    u = resource.getrusage(resource.RUSAGE_SELF)
    return u.ru_utime + u.ru_stime


def simulations(studies) -> Counter:
    """Controller name -> simulations the studies need on a fresh store (each distinct run once)."""
    with Store(":memory:") as empty:
        groups = pending_groups(studies, empty)
    seen, count = set(), Counter()
    for g in groups:
        for ctrl in {PASSIVE, *([g.reference] if g.reference else []), *(v.controller for v in g.variants)}:
            key = g.spec(ctrl).key()
            if key not in seen:
                seen.add(key)
                count[ctrl.name] += 1
    return count


def grid_steps(studies) -> list[tuple[RunSpec, int]]:
    """(the passive spec, physics steps of its distinct runs) per grid point of the studies
    on a fresh store: the steps the study takes, by model."""
    with Store(":memory:") as empty:
        groups = pending_groups(studies, empty)
    seen: set[str] = set()
    steps: dict[str, list] = {}
    for g in groups:
        base = g.spec(PASSIVE)
        entry = steps.setdefault(base.key(), [base, 0])
        for ctrl in {PASSIVE, *([g.reference] if g.reference else []), *(v.controller for v in g.variants)}:
            spec = g.spec(ctrl)
            key = spec.key()
            if key not in seen:
                seen.add(key)
                entry[1] += spec.n_ticks * spec.substeps
    return [(spec, n) for spec, n in steps.values()]


def _bare(job: tuple[RunSpec, int]) -> float:
    """Step ``job``'s model ``n`` times in one ``mj_step`` call; the CPU time [s] of the steps."""
    import mujoco

    spec, n = job
    plant = sim.build_plant(spec)
    c0 = time.process_time()
    mujoco.mj_step(plant.model, plant.data, n)
    return time.process_time() - c0


def bare_floor(studies, workers: int) -> tuple[float, float, int]:
    """(wall [s], summed CPU of the steps [s], physics steps) of :func:`grid_steps` taken by
    bare ``mj_step`` on ``workers`` processes (plant builds included in the wall time)."""
    import concurrent.futures as cf
    import multiprocessing

    jobs = grid_steps(studies)
    ctx = multiprocessing.get_context("fork")
    t0 = time.perf_counter()
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        cpu = sum(pool.map(_bare, jobs, chunksize=16))
    return time.perf_counter() - t0, cpu, sum(n for _, n in jobs)


def study_cost(quick: bool, workers: int, profs, realize: bool) -> dict[str, float]:
    """Wall [s], CPU [s] of this process and its children, summed per-run CPU [s] of the
    workers, the phases' wall times, and the floor of a fresh-store ``reproduce``."""
    timings: dict[str, float] = {}
    outcomes = []
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0, o0 = time.perf_counter(), cpu_s(), own_cpu_s()
        reproduce(
            tmp,
            quick=quick,
            workers=workers,
            progress=False,
            timings=timings,
            profiles=profs,
            realize=realize,
            on_outcome=outcomes.append,
        )
        wall, cpu, own = time.perf_counter() - t0, cpu_s() - c0, own_cpu_s() - o0
    studies = [s for i, p in enumerate(profs) for s in report_studies(quick, p, realize=realize and i == 0)]
    floor_wall, floor_cpu, nstep = bare_floor(studies, workers)
    return dict(
        wall=wall,
        cpu=cpu,
        own_cpu=own,
        run_cpu=outcomes[0].run_cpu_s,
        runs=outcomes[0].runs_done,
        simulate=timings["simulate"],
        artifacts=timings["artifacts"],
        floor_wall=floor_wall,
        floor_cpu=floor_cpu,
        nstep=nstep,
    )


def serial_cost(name: str, repeat: int) -> float:
    from quartercar_mj.spec import ControllerSpec

    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec("sine"), speed_mps=10.0, controller=ControllerSpec(name))
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        sim.simulate(spec)
        best = min(best, time.perf_counter() - t0)
    return best


def loop_cost(road: str, speed_mps: float, controller: str, repeat: int) -> dict[str, float]:
    """Wall time per simulated second [s/s] of a 12 s light run (the compiled loop, and the
    Python loop calling the controller every tick), of a bare Python loop of ``mj_step``
    taking as many physics steps on the same model, and of MuJoCo stepping them in one
    ``mj_step(model, data, nstep)`` call; the physics step [s] and the step count."""
    import mujoco

    from quartercar_mj import loop as loop_module
    from quartercar_mj.spec import ControllerSpec

    spec = RunSpec(
        vehicle=vehicle("light"), road=RoadSpec(road), speed_mps=speed_mps, controller=ControllerSpec(controller)
    )
    plant = sim.build_plant(spec)
    nstep = spec.n_ticks * spec.substeps
    best = dict.fromkeys(("compiled", "python", "bare", "bare_c"), float("inf"))
    m, d, step = plant.model, plant.data, mujoco.mj_step
    compiled_parts = loop_module._compiled_parts
    sim.simulate(spec, plant=plant)  # warm-up (and the compiled loop's load)
    for _ in range(repeat):
        for name in ("compiled", "python"):
            # The benchmark's switch between the two loops (drive(compiled=False) by hand).
            loop_module._compiled_parts = compiled_parts if name == "compiled" else (lambda *a: None)
            try:
                t0 = time.perf_counter()
                sim.simulate(spec, plant=plant)
                best[name] = min(best[name], time.perf_counter() - t0)
            finally:
                loop_module._compiled_parts = compiled_parts
        plant.reset()
        t0 = time.perf_counter()
        for _ in range(nstep):
            step(m, d)
        best["bare"] = min(best["bare"], time.perf_counter() - t0)
        plant.reset()
        t0 = time.perf_counter()
        step(m, d, nstep)
        best["bare_c"] = min(best["bare_c"], time.perf_counter() - t0)
    out = {k: v / spec.duration_s for k, v in best.items()}
    out.update(step_s=spec.physics_dt_s, nstep=nstep)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="benchmark the quick grid instead")
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="append", help="reading profile (repeatable; default: all of reproduce's)")
    ap.add_argument(
        "--realizations",
        choices=("both", "on", "off"),
        default="both",
        help="the study with the road realizations, without them, or both (default)",
    )
    args = ap.parse_args()
    profs = [profile(p) if isinstance(p, str) else p for p in (args.profile or default_profiles())]
    studies = [s for i, p in enumerate(profs) for s in report_studies(args.quick, p, realize=i == 0)]
    need = simulations(studies)
    print(
        f"reproduce{' --quick' if args.quick else ''} --profile {' '.join(p.name for p in profs)} "
        f"on {args.workers} worker(s), {os.cpu_count()} core(s), fresh store each",
        flush=True,
    )
    cost_of = {}
    # Printed as each is measured: the full study takes minutes on a shared machine.
    for realize in (False, True) if args.realizations == "both" else (args.realizations == "on",):
        c = cost_of[realize] = study_cost(args.quick, args.workers, profs, realize)
        print(
            f"  {'with' if realize else 'without'} the road realizations: {c['runs']} runs, {c['nstep'] / 1e6:.2f} M "
            f"physics steps; wall {c['wall']:.1f} s (simulation {c['simulate']:.1f} s, artifacts "
            f"{c['artifacts']:.1f} s), CPU {c['cpu']:.1f} s (coordinator {c['own_cpu']:.1f} s), "
            f"summed per-run CPU {c['run_cpu']:.1f} s; bare-step "
            f"floor {c['floor_wall']:.1f} s wall ({c['floor_cpu']:.1f} CPU-s of mj_step); wall / floor "
            f"{c['wall'] / c['floor_wall']:.2f} (simulation phase {c['simulate'] / c['floor_wall']:.2f}), per-run "
            f"CPU / floor CPU {c['run_cpu'] / c['floor_cpu']:.2f}; load average {os.getloadavg()[0]:.1f}",
            flush=True,
        )
    if len(cost_of) == 2:
        print(f"  with / without the realizations: wall {cost_of[True]['wall'] / cost_of[False]['wall']:.2f}x")
    last = cost_of[max(cost_of)]
    wall, cpu = last["wall"], last["cpu"]
    timings = {"simulate": last["simulate"], "artifacts": last["artifacts"]}
    if not max(cost_of):
        need = simulations([s for p in profs for s in report_studies(args.quick, p)])
    # Measured after the study: forked pool workers would inherit this process's caches.
    cost = {name: serial_cost(name, args.repeat) for name in need}
    serial = sum(need[n] * cost[n] for n in need)
    n = sum(need.values())
    print(
        f"  wall time            {wall:8.1f} s   (simulation {timings['simulate']:.1f} s, "
        f"artifacts {timings['artifacts']:.1f} s)"
    )
    print(f"  CPU time             {cpu:8.1f} s   (coordinator and pool workers)")
    print(f"  simulations          {n:8d}     ({', '.join(f'{k} {v}' for k, v in sorted(need.items()))})")
    print(f"  simulations / s      {n / timings['simulate']:8.2f}")
    print("  serial 12 s run [s]  " + ", ".join(f"{k} {v:.3f}" for k, v in sorted(cost.items())))
    print(
        f"  serial CPU estimate  {serial:8.1f} s;  parallel efficiency "
        f"{serial / (timings['simulate'] * args.workers):.2f}"
    )
    print(f"  share of wall in simulation {timings['simulate'] / wall:.2f}")
    for road, speed, controller in (("sine", 20.0, "lqr"), ("sine", 10.0, "lqr"), ("curb", 10.0, "lqr")):
        c = loop_cost(road, speed, controller, args.repeat)
        print(
            f"  per simulated s ({road} {speed:g} m/s, {controller}, {c['nstep']} steps of {c['step_s'] * 1e3:g} ms "
            f"per 12 s): run {c['compiled'] * 1e3:.2f} ms (Python loop {c['python'] * 1e3:.2f} ms), bare mj_step "
            f"loop {c['bare'] * 1e3:.2f} ms, ratio {c['compiled'] / c['bare']:.2f} (Python loop "
            f"{c['python'] / c['bare']:.2f}); mj_step(nstep) in C {c['bare_c'] * 1e3:.2f} ms"
        )
    print(
        f"  identification experiments in this process: {EXPERIMENTS.misses} run, {EXPERIMENTS.hits} replayed; "
        f"identified controllers {IDENTIFIED.misses} designed, {IDENTIFIED.hits} copied "
        "(each pool worker keeps its own caches)"
    )
    print(
        f"  load average (1, 5, 15 min) at the end: {', '.join(f'{x:.1f}' for x in os.getloadavg())} "
        "(the machine is shared; > cores means the study did not have them to itself)"
    )


if __name__ == "__main__":
    main()
