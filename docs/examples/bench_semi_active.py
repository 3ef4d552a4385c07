"""The semi-active damper with a clipped-optimal law (docs/bench.md, semi-active damper): a
short run, not the study of ``semi_active.toml``.

    .venv/bin/python docs/examples/bench_semi_active.py

Skyhook's force ``-c_sky zd_s`` asked of a continuously variable 200-4000 N s/m damper (plant
option ``damper``) becomes clipped skyhook: each tick ``c = clip(-u / v, c_min, c_max)`` at
the suspension velocity ``v = zd_s - zd_u``, force ``-c v``. Printed: the damper's largest
power ``F v`` over the run (never positive: it only dissipates), how often the request
was deliverable, and passive, clipped and fully active skyhook side by side.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from quartercar_mj import covariance as cv
from quartercar_mj.params import vehicle
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, PlantOptions, RoadSpec, RunSpec, SemiActiveDamper

DAMPER = SemiActiveDamper(c_min_Nspm=200.0, c_max_Nspm=4000.0)


def main(duration_s: float = 5.0, settle_s: float = 1.0, seed: int = 0) -> None:
    veh = vehicle("light")
    road = cv.RoadModel("C", 10.0)
    with tempfile.TemporaryDirectory() as tmp:
        csv = cv.write_road_csv(road, seed, road.speed_mps * (duration_s + 1.0), Path(tmp) / "road.csv")
        print(
            f"light car, class C at 10 m/s, {duration_s:g} s; damper {DAMPER.c_min_Nspm:g}-{DAMPER.c_max_Nspm:g} N s/m"
        )
        for label, name, options in (
            ("passive", "passive", PlantOptions()),
            ("clipped skyhook", "skyhook", PlantOptions(damper=DAMPER)),
            ("active skyhook", "skyhook", PlantOptions()),
        ):
            spec = RunSpec(
                veh,
                RoadSpec("csv", csv_path=str(csv)),
                road.speed_mps,
                ControllerSpec(name),
                duration_s=duration_s,
                seed=seed,
                plant_options=options,
            )
            t = simulate(spec).trajectory
            ms = cv.mean_squares(t, spec.control_dt_s, veh.static_tire_load_N, settle_s)
            print(
                f"{label:16s} chassis acc RMS {ms['chassis_acc'] ** 0.5:.3f} m/s^2, travel RMS"
                f" {1e3 * ms['susp_travel'] ** 0.5:.2f} mm, tire load RMS {ms['tire_load'] ** 0.5:.1f} N"
            )
            if options.damper is not None:
                v = t["zd_s_mps"] - t["zd_u_mps"]
                power_W = t["force_N"] * v
                met = np.isclose(t["force_N"], t["force_cmd_N"], rtol=1e-9, atol=1e-9)
                print(
                    f"  damper power F v: max {power_W.max():.3g} W, min {power_W.min():.4g} W over {v.size} ticks;"
                    f" request delivered in {100 * met.mean():.0f} % of ticks"
                )


if __name__ == "__main__":
    main()
