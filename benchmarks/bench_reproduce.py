"""Wall time of the full ``quartercar reproduce`` on this machine, and what bounds it.

Prints, measured in this one process:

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
from quartercar_mj.identification import EXPERIMENTS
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
    args = ap.parse_args()
    profs = [profile(p) if isinstance(p, str) else p for p in (args.profile or default_profiles())]
    studies = [s for p in profs for s in report_studies(args.quick, p)]
    need = simulations(studies)
    timings: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), cpu_s()
        reproduce(tmp, quick=args.quick, workers=args.workers, progress=False, timings=timings, profiles=profs)
        wall, cpu = time.perf_counter() - t0, cpu_s() - c0
    # Measured after the study: forked pool workers would inherit this process's caches.
    cost = {name: serial_cost(name, args.repeat) for name in need}
    serial = sum(need[n] * cost[n] for n in need)
    n = sum(need.values())
    print(
        f"reproduce{' --quick' if args.quick else ''} --profile {' '.join(p.name for p in profs)} "
        f"on {args.workers} worker(s), {os.cpu_count()} core(s)"
    )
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
        f"  identification experiments in this process: {EXPERIMENTS.misses} run, {EXPERIMENTS.hits} replayed "
        "(each pool worker keeps its own cache)"
    )
    print(
        f"  load average (1, 5, 15 min) at the end: {', '.join(f'{x:.1f}' for x in os.getloadavg())} "
        "(the machine is shared; > cores means the study did not have them to itself)"
    )


if __name__ == "__main__":
    main()
