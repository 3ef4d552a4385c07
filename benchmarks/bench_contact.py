"""Wall time of one 12 s contact-tire run against the idealized run, in one process.

Prints, for the light vehicle on the curb at 10 m/s (passive), the best-of-``--repeat``
wall time of a 12 s run with each tire model (prebuilt plant), the model build time,
and the ratio of each contact tire's run time to the idealized one's.
"""

from __future__ import annotations

import argparse
import time

from quartercar_mj import sim
from quartercar_mj.params import vehicle
from quartercar_mj.spec import RoadSpec, RunSpec

TIRES = ("ideal", "contact", "contact-envelope")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--vehicle", default="light")
    ap.add_argument("--road", default="curb")
    ap.add_argument("--speed", type=float, default=10.0)
    args = ap.parse_args()
    best: dict[str, float] = {}
    build: dict[str, float] = {}
    for tire in TIRES:
        spec = RunSpec(
            vehicle=vehicle(args.vehicle), road=RoadSpec(args.road), speed_mps=args.speed, duration_s=12.0, tire=tire
        )
        t0 = time.perf_counter()
        plant = sim.build_plant(spec)
        build[tire] = time.perf_counter() - t0
        sim.simulate(spec, plant=plant)  # warm-up
        runs = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            sim.simulate(spec, plant=plant)
            runs.append(time.perf_counter() - t0)
        best[tire] = min(runs)
    print(f"{args.vehicle}, {args.road}, {args.speed:g} m/s, passive, 12 s runs, RK4 at 1 ms, best of {args.repeat}")
    for tire in TIRES:
        print(
            f"  {tire:17s} run {best[tire] * 1e3:7.1f} ms  build {build[tire] * 1e3:6.1f} ms  "
            f"ratio to ideal {best[tire] / best['ideal']:.2f}"
        )


if __name__ == "__main__":
    main()
