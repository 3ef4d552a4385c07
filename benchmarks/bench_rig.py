"""Wall time of one 12 s run on the test rig against the idealized car, in one process.

Prints, for the light vehicle (as the rig carries it, scaled to 250 kg) on the curb at
10 m/s, the best-of-``--repeat`` wall time of a 12 s passive run on the idealized model
and on the rig (prebuilt plants), the rig's build time, their ratio, the cost of a bare
``mj_step`` of each model at rest (the rig's two guide-friction constraints), and the wall time
of the default ``validate_rig`` (5 controllers x 3 roads at 10 m/s, each also on the car).
"""

from __future__ import annotations

import argparse
import time
import timeit

import mujoco

from quartercar_mj import sim
from quartercar_mj.params import vehicle
from quartercar_mj.rig.validate import validate_rig
from quartercar_mj.rig_spec import RigSpec, represent
from quartercar_mj.spec import RoadSpec, RunSpec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--road", default="curb")
    args = ap.parse_args()
    veh = represent(vehicle("light"), RigSpec())
    best, build, bare = {}, {}, {}
    for plant_kind in ("car", "rig"):
        spec = RunSpec(vehicle=veh, road=RoadSpec(args.road), speed_mps=10.0, plant=plant_kind)
        t0 = time.perf_counter()
        plant = sim.build_plant(spec)
        build[plant_kind] = time.perf_counter() - t0
        sim.simulate(spec, plant=plant)  # warm-up
        best[plant_kind] = min(timeit.repeat(lambda: sim.simulate(spec, plant=plant), number=1, repeat=args.repeat))
        plant.reset()
        m, d = plant.model, plant.data
        bare[plant_kind] = min(timeit.repeat(lambda: mujoco.mj_step(m, d), number=5000, repeat=args.repeat)) / 5000
    t0 = time.perf_counter()
    validate_rig(vehicle("light"))
    wall = time.perf_counter() - t0
    print(f"light (scaled to the rig), {args.road}, 10 m/s, passive, 12 s runs, RK4 at 1 ms, best of {args.repeat}")
    for kind in ("car", "rig"):
        print(
            f"  {kind:4s} run {best[kind] * 1e3:7.1f} ms  build {build[kind] * 1e3:6.1f} ms  "
            f"ratio to the car {best[kind] / best['car']:.2f}  bare mj_step at rest {bare[kind] * 1e6:.2f} us"
        )
    print(f"  validate_rig (15 rig runs, their 15 car references, the sine-dwell modal test): {wall:.2f} s")


if __name__ == "__main__":
    main()
