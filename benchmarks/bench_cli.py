"""How fast the command line answers ``--help`` and a bad argument (the parser loads no heavy library).

Prints the best wall time of several fresh ``quartercar`` processes for each, next to a
bare ``python -c pass`` start in the same process (interpreter start-up is the floor).

    python benchmarks/bench_cli.py [--repeat N]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path


def best_s(cmd: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True)
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    exe = shutil.which("quartercar") or str(Path(sys.executable).with_name("quartercar"))
    floor = best_s([sys.executable, "-c", "pass"], args.repeat)
    print(f"python -c pass:                 {floor * 1e3:6.0f} ms")
    for label, argv in (
        ("quartercar --help", ["--help"]),
        ("quartercar run --help", ["run", "--help"]),
        ("quartercar run --speed nope", ["run", "--speed", "nope"]),
    ):
        t = best_s([exe, *argv], args.repeat)
        print(f"{label:31s} {t * 1e3:6.0f} ms  ({t / floor:.1f}x python start-up)")


if __name__ == "__main__":
    main()
