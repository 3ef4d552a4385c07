"""The bench's analyses against their targets (issue 22), in one process.

Prints, for the light vehicle at the 0.01 s control period (best of ``--repeat``: the
machine is shared, the minimum is the least disturbed estimate):

- the analytic frequency response of each law at 200 log-spaced frequencies, 0.1-50 Hz
  (``quartercar frequency-response``'s default grid; target < 1 s);
- the measured one: stepped-sine MuJoCo runs at 40 log-spaced frequencies, 0.5-25 Hz,
  8 s settling each (the command's default; LQR; target < 30 s; timed once);
- the covariance RMS on ISO 8608 class C at 20 m/s, per law (target < 10 ms).

Each line gives the time and its ratio to the target.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from quartercar_mj import covariance as cv
from quartercar_mj import frequency_response as fr
from quartercar_mj.params import vehicle
from quartercar_mj.spec import ControllerSpec, RunSpec

LAWS = ("passive", "lqr", "lqr-preview", "gpc-explicit", "gpc-implicit", "skyhook", "groundhook", "hybrid", "lqg")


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
    ap.add_argument("--measured", type=int, default=40, help="stepped-sine frequencies (40)")
    args = ap.parse_args()
    veh = vehicle("light")
    road = cv.RoadModel("C", 20.0)
    freqs = np.geomspace(0.1, 50.0, 200)
    laws = {}
    for name in LAWS:
        spec = RunSpec(vehicle=veh, speed_mps=20.0, controller=ControllerSpec(name=name))
        ctrl = fr.controller_for(spec)
        laws[name] = (spec, ctrl, fr.law_of(ctrl))
    fr.analytic(veh, laws["passive"][2], 0.01, freqs)  # warm-up (imports, first calls)
    cv.rms_by_covariance(veh, laws["passive"][2], 0.01, road)
    print("light vehicle, control period 0.01 s; best of", args.repeat)
    for name, (_, _, law) in laws.items():
        t = best(lambda law=law: fr.analytic(veh, law, 0.01, freqs), args.repeat)
        print(f"analytic frequency response, {name}, 200 frequencies: {t * 1e3:.1f} ms ({t / 1.0:.3f} of 1 s)")
    for name, (_, _, law) in laws.items():
        t = best(lambda law=law: cv.rms_by_covariance(veh, law, 0.01, road), args.repeat)
        print(f"covariance RMS, {name}, class C 20 m/s: {t * 1e3:.2f} ms ({t / 0.01:.2f} of 10 ms)")
    spec, ctrl, _ = laws["lqr"]
    fm = np.geomspace(0.5, 25.0, args.measured)
    fr.measured(spec, 1.0, controller=ctrl, settle_s=1.0)  # warm-up: the compiled loop
    t0 = time.perf_counter()
    for f in fm:
        fr.measured(spec, float(f), controller=ctrl, settle_s=8.0)
    t = time.perf_counter() - t0
    print(f"measured frequency response, lqr, {args.measured} stepped sines: {t:.1f} s ({t / 30.0:.2f} of 30 s)")


if __name__ == "__main__":
    main()
