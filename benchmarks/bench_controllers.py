"""Per-tick compute time of each controller against real-time budgets, in one process.

For every controller, one 12 s run (curb, 10 m/s, MuJoCo idealized plant) is simulated
with a wrapper timing each call of the control law (``perf_counter_ns``) over the main
run's ticks (the identification experiment excluded). Prints the median and the 99th
percentile in microseconds and their share of the 10 ms control period and of a 1 ms
hardware-in-the-loop period, plus the one-off design time (construction, and the
identification fit for GPC). The machine is shared: ``--repeat`` runs, the run with the
lowest value of each quantity is kept.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from quartercar_mj import sim
from quartercar_mj.params import vehicle
from quartercar_mj.registry import make_controller
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

CONTROLLERS = ("passive", "lqr", "lqr-preview", "gpc-implicit", "gpc-explicit", "gpc-preview")
PERIODS_S = {"control 10 ms": 0.01, "HIL 1 ms": 0.001}


class Timed:
    """Delegates to a controller and records the wall time of each ``__call__`` [ns]."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.ns: list[int] = []
        self.fit_s = 0.0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def __call__(self, obs) -> float:
        t0 = time.perf_counter_ns()
        u = self.inner(obs)
        self.ns.append(time.perf_counter_ns() - t0)
        return u

    def finish_identification(self) -> None:
        t0 = time.perf_counter()
        self.inner.finish_identification()
        self.fit_s = time.perf_counter() - t0


def measure(name: str, veh_name: str, repeat: int) -> dict[str, float]:
    v = vehicle(veh_name)
    spec = RunSpec(
        vehicle=v, road=RoadSpec("curb"), speed_mps=10.0, duration_s=12.0, controller=ControllerSpec(name=name)
    )
    plant = sim.build_plant(spec)
    best: dict[str, float] | None = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        ctrl = Timed(make_controller(spec.controller, v, spec.control_dt_s))
        build_s = time.perf_counter() - t0
        sim.simulate(spec, controller=ctrl, plant=plant)
        us = np.asarray(ctrl.ns[-spec.n_ticks :]) / 1e3
        row = {
            "median_us": float(np.median(us)),
            "p99_us": float(np.percentile(us, 99)),
            "design_ms": 1e3 * (build_s + ctrl.fit_s),
        }
        best = row if best is None else {key: min(best[key], value) for key, value in row.items()}
    assert best is not None
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--vehicle", default="light")
    args = ap.parse_args()
    print(f"vehicle {args.vehicle}, curb at 10 m/s, 1200 ticks per run, best of {args.repeat}")
    head = (
        f"{'controller':<14}{'median us':>10}{'p99 us':>10}"
        + "".join(f"{'p99/' + label:>18}" for label in PERIODS_S)
        + f"{'design ms':>11}"
    )
    print(head)
    for name in CONTROLLERS:
        r = measure(name, args.vehicle, args.repeat)
        shares = "".join(f"{r['p99_us'] * 1e-6 / period:>18.2%}" for period in PERIODS_S.values())
        print(f"{name:<14}{r['median_us']:>10.1f}{r['p99_us']:>10.1f}{shares}{r['design_ms']:>11.1f}")


if __name__ == "__main__":
    main()
