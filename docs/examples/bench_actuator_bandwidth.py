"""Actuator bandwidth (docs/controllers.md, plant options): skyhook through a force actuator
that follows its command as a first-order lag, at several corner frequencies.

    .venv/bin/python docs/examples/bench_actuator_bandwidth.py

The plant option ``actuator_bandwidth_Hz`` makes the delivered force obey
``da/dt = (u - a) / tau``, ``tau = 1 / (2 pi f)``. The command is held over each tick, so
tick to tick the exact solution is ``a(k+1) = u(k) + (a(k) - u(k)) exp(-dt / tau)``; the run
prints how far the logged force is from that recursion (MuJoCo integrates the lag
by RK4, whose error per physics step ``h`` is ``exp(-x) - (1 - x + x^2/2 - x^3/6 + x^4/24)``
of ``u - a``, ``x = h / tau``), and what the lag costs skyhook on
an ISO 8608 class C road at 10 m/s.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from quartercar_mj import covariance as cv
from quartercar_mj.params import vehicle
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, PlantOptions, RoadSpec, RunSpec


def lagged_N(command_N: np.ndarray, dt_s: float, bandwidth_Hz: float) -> np.ndarray:
    """The first-order lag's force at each tick's start [N], shape like ``command_N``, from rest."""
    decay = math.exp(-dt_s * 2.0 * math.pi * bandwidth_Hz)
    a = np.zeros_like(command_N)
    for k in range(1, command_N.size):
        a[k] = command_N[k - 1] + (a[k - 1] - command_N[k - 1]) * decay
    return a


def main(duration_s: float = 5.0, settle_s: float = 1.0, seed: int = 0) -> None:
    veh = vehicle("light")
    road = cv.RoadModel("C", 10.0)
    with tempfile.TemporaryDirectory() as tmp:
        csv = cv.write_road_csv(road, seed, road.speed_mps * (duration_s + 1.0), Path(tmp) / "road.csv")
        print(f"skyhook (default gain), class C at 10 m/s, {duration_s:g} s")
        for bandwidth_Hz in (None, 20.0, 5.0, 2.0):
            spec = RunSpec(
                veh,
                RoadSpec("csv", csv_path=str(csv)),
                road.speed_mps,
                ControllerSpec("skyhook"),
                duration_s=duration_s,
                seed=seed,
                plant_options=PlantOptions(actuator_bandwidth_Hz=bandwidth_Hz),
            )
            t = simulate(spec).trajectory
            ms = cv.mean_squares(t, spec.control_dt_s, veh.static_tire_load_N, settle_s)
            label = "ideal" if bandwidth_Hz is None else f"{bandwidth_Hz:g} Hz"
            line = (
                f"{label:>7s}: chassis acc RMS {ms['chassis_acc'] ** 0.5:.3f} m/s^2, tire load RMS"
                f" {ms['tire_load'] ** 0.5:.1f} N"
            )
            if bandwidth_Hz is not None:
                gap = np.abs(t["force_N"] - lagged_N(t["force_cmd_N"], spec.control_dt_s, bandwidth_Hz)).max()
                scale = np.abs(t["force_N"]).max() + np.abs(t["force_cmd_N"]).max()
                line += (
                    f"; force - first-order lag of the command: max {gap / scale:.2e} of the peaks' sum"
                    f" (physics step {spec.physics_dt_s:g} s)"
                )
            print(line)


if __name__ == "__main__":
    main()
