"""LQG on noisy sensors against LQR on the true state (docs/controllers.md, reference laws).

    .venv/bin/python docs/examples/bench_lqg_noise.py

The car's two sensors, the chassis accelerometer and the suspension travel sensor, get
white noise of the levels LQG's filter is designed for (0.05 m/s^2, 1 mm; plant option
``sensor_noise``, seeded); LQG estimates the relative state from them. LQR (relative
convention, the same weights) reads the true state. Printed: each state's estimate error
beside the filter's own prediction of it (the posterior standard deviation
``sqrt(diag((I - M C) P))``), and what each law does to the car.
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import numpy as np

from quartercar_mj import covariance as cv
from quartercar_mj.params import vehicle
from quartercar_mj.registry import LQG_NOISE, make_controller
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, PlantOptions, RoadSpec, RunSpec

STATES = ("susp_defl_m", "zd_s_mps", "tire_defl_m", "zd_u_mps")


def main(duration_s: float = 6.0, settle_s: float = 1.0, seed: int = 0) -> None:
    veh = vehicle("light")
    road = cv.RoadModel("C", 10.0)
    noise = PlantOptions(
        sensor_noise={"zdd_s_mps2": LQG_NOISE["acc_noise_std_mps2"], "z_s_m": LQG_NOISE["travel_noise_std_m"]}
    )
    with tempfile.TemporaryDirectory() as tmp:
        csv = cv.write_road_csv(road, seed, road.speed_mps * (duration_s + 1.0), Path(tmp) / "road.csv")
        base = RunSpec(
            veh,
            RoadSpec("csv", csv_path=str(csv)),
            road.speed_mps,
            ControllerSpec("lqg"),
            duration_s=duration_s,
            seed=seed,
        )
        lqg_spec = dataclasses.replace(base, plant_options=noise)
        lqr_spec = dataclasses.replace(base, controller=ControllerSpec("lqr", state_convention="relative"))
        ctrl = make_controller(lqg_spec.controller, veh, lqg_spec.control_dt_s)
        t = simulate(lqg_spec, controller=ctrl).trajectory
        t_lqr = simulate(lqr_spec).trajectory
    keep = t["t_s"] >= settle_s
    posterior = np.sqrt(np.diag((np.eye(4) - ctrl.M @ ctrl.C) @ ctrl.P))
    acc_std, travel_std = LQG_NOISE["acc_noise_std_mps2"], LQG_NOISE["travel_noise_std_m"]
    print(f"LQG, sensor noise {acc_std} m/s^2 and {travel_std} m, class C at 10 m/s, {duration_s:g} s")
    print(f"{'state':12s} {'state RMS':>10s} {'error RMS':>10s} {'filter std':>10s} {'error max':>10s}")
    for i, name in enumerate(STATES):
        err = (t[f"ctrl.est_{name}"] - t[name])[keep]
        print(
            f"{name:12s} {np.sqrt(np.mean(t[name][keep] ** 2)):10.4g} {np.sqrt(np.mean(err**2)):10.4g}"
            f" {posterior[i]:10.4g} {np.abs(err).max():10.4g}"
        )
    for label, tr in (("lqg (noisy sensors)", t), ("lqr (true state)", t_lqr)):
        ms = cv.mean_squares(tr, lqg_spec.control_dt_s, veh.static_tire_load_N, settle_s)
        print(
            f"{label:20s} chassis acc RMS {ms['chassis_acc'] ** 0.5:.3f} m/s^2, travel RMS"
            f" {1e3 * ms['susp_travel'] ** 0.5:.2f} mm, tire load RMS {ms['tire_load'] ** 0.5:.1f} N"
        )


if __name__ == "__main__":
    main()
