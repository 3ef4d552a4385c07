"""Logging overhead: time to write run.rrd + run.mcap of a 12 s run against simulating it.

One process; best of ``--repeat`` for every timing (the machine is shared). For each
road (and the test rig on Perryman 3), prints the simulation's wall time (plant prebuilt, as a sweep runs it), the time
to write ``run.rrd`` and ``run.mcap`` (+ the small Foxglove layout), and their ratio to
the simulation time (target <= 25 %). The one-off import of rerun/foxglove and the
first write (cold caches) are printed separately.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from quartercar_mj import sim
from quartercar_mj.params import vehicle
from quartercar_mj.record import run_record
from quartercar_mj.spec import RoadSpec, RunSpec


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--vehicle", default="light")
    args = ap.parse_args()
    t0 = time.perf_counter()
    from quartercar_mj import viz  # noqa: F401  (imports rerun, foxglove, protobuf)
    from quartercar_mj.viz.mcap_file import write_run_mcap
    from quartercar_mj.viz.rrd import write_run_rrd

    import_s = time.perf_counter() - t0
    print(f"import of the log writers (once per process): {import_s * 1e3:.0f} ms")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        cases = [(road, "car") for road in ("curb", "sine", "perryman3")] + [("perryman3", "rig")]
        for road, plant_kind in cases:
            spec = RunSpec(
                vehicle=vehicle(args.vehicle), road=RoadSpec(road), speed_mps=10.0, duration_s=12.0, plant=plant_kind
            )
            plant = sim.build_plant(spec)
            result = sim.simulate(spec, plant=plant)
            record = run_record(result)
            t0 = time.perf_counter()
            write_run_rrd(result, out / "run.rrd", record)
            write_run_mcap(result, out / "run.mcap", record)
            cold = time.perf_counter() - t0
            sim_s = best(lambda: sim.simulate(spec, plant=plant), args.repeat)
            rrd_s = best(lambda: write_run_rrd(result, out / "run.rrd", record), args.repeat)
            mcap_s = best(lambda: write_run_mcap(result, out / "run.mcap", record), args.repeat)
            size = {p: (out / p).stat().st_size / 1e6 for p in ("run.rrd", "run.mcap")}
            print(
                f"{args.vehicle} {road}{' (test rig)' if plant_kind == 'rig' else ''} 10 m/s, 12 s "
                f"({len(result.trajectory)} ticks): simulate {sim_s * 1e3:.1f} ms; "
                f"run.rrd {rrd_s * 1e3:.1f} ms ({size['run.rrd']:.2f} MB), run.mcap {mcap_s * 1e3:.1f} ms "
                f"({size['run.mcap']:.2f} MB); both {(rrd_s + mcap_s) * 1e3:.1f} ms = "
                f"{100 * (rrd_s + mcap_s) / sim_s:.0f} % of the simulation (target <= 25 %); "
                f"first write {cold * 1e3:.0f} ms"
            )


if __name__ == "__main__":
    main()
