"""Cost of the stepping loop against bare ``mj_step`` on the same model, in one process.

Prints: wall time of one 12 s passive run (light, curb, 10 m/s), simulated seconds per
wall second, and the ratio of the loop's cost per physics step to a bare Python loop
of ``mj_step`` on the same compiled model. Best of ``--repeat`` runs each (the machine
is shared; the minimum is the least disturbed estimate).
"""

from __future__ import annotations

import argparse
import time

import mujoco

from quartercar_mj import sim
from quartercar_mj.params import vehicle
from quartercar_mj.spec import RoadSpec, RunSpec


def bare_steps(plant, nstep: int) -> float:
    plant.reset()
    m, d = plant.model, plant.data
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(nstep):
        step(m, d)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--vehicle", default="light")
    args = ap.parse_args()
    spec = RunSpec(vehicle=vehicle(args.vehicle), road=RoadSpec("curb"), speed_mps=10.0, duration_s=12.0)
    plant = sim.build_plant(spec)
    nstep = spec.n_ticks * spec.substeps
    sim.simulate(spec, plant=plant)  # warm-up
    loop_t, bare_t = [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        sim.simulate(spec, plant=plant)
        loop_t.append(time.perf_counter() - t0)
        bare_t.append(bare_steps(plant, nstep))
    t0 = time.perf_counter()
    sim.simulate(spec)  # including the model build
    cold = time.perf_counter() - t0
    lt, bt = min(loop_t), min(bare_t)
    print(
        f"model: {args.vehicle} idealized, integrator RK4, physics dt {spec.physics_dt_s * 1e3:g} ms, "
        f"{spec.substeps} substeps per {spec.control_dt_s * 1e3:g} ms tick, {nstep} physics steps per run"
    )
    print(f"one 12 s passive run: {lt * 1e3:.1f} ms (with model build: {cold * 1e3:.1f} ms)")
    print(f"simulated seconds per wall second: {spec.duration_s / lt:.0f}")
    print(
        f"per physics step: loop {lt / nstep * 1e6:.2f} us, bare mj_step {bt / nstep * 1e6:.2f} us, "
        f"ratio {lt / bt:.2f} (target <= 1.5)"
    )


if __name__ == "__main__":
    main()
