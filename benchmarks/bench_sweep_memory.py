"""Peak memory of a study's coordinator against the number of cases (the grid streams).

Runs a seed grid of passive cases (a short Perryman 3 stand-in run each) on a local
process pool and prints, for each size, the coordinator's peak resident memory
(``ru_maxrss``) above its level before the study, with the wall time and runs per second.
Memory that does not grow with the grid means the coordinator holds neither all specs'
results nor all futures (a bounded window is in flight, results go to SQLite).

    python benchmarks/bench_sweep_memory.py [--cases 1000 10000] [--workers 2]
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

from quartercar_mj import ControllerSpec, RoadSpec, Store, Study, Variant, make_executor, run_studies, vehicle


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--duration", type=float, default=0.05, help="simulated seconds per run")
    args = ap.parse_args()
    for n in sorted(args.cases):
        study = Study(
            f"mem{n}",
            "memory",
            (vehicle("light"),),
            (RoadSpec("perryman3"),),
            (5.0,),
            (Variant("passive", ControllerSpec("passive")),),
            reference=None,
            duration_s=args.duration,
            seeds=tuple(range(n)),
        )
        with tempfile.TemporaryDirectory() as tmp:
            before = peak_mb()
            t0 = time.perf_counter()
            with Store(Path(tmp) / "s.sqlite") as store, make_executor(workers=args.workers) as ex:
                out = run_studies([study], store, ex, progress=False)
            wall = time.perf_counter() - t0
        print(
            f"{n:6d} cases: {out.runs_done} runs in {wall:.1f} s ({out.runs_done / wall:.0f} runs/s, "
            f"{args.workers} workers); coordinator peak RSS {peak_mb():.0f} MB (+{peak_mb() - before:.0f} MB)"
        )


if __name__ == "__main__":
    main()
