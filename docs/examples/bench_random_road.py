"""The bench's random roads (docs/bench.md): RMS responses to an ISO 8608 road by covariance
(the discrete Lyapunov equation, milliseconds) beside MuJoCo Monte-Carlo runs over road seeds.

    .venv/bin/python docs/examples/bench_random_road.py

Three short runs keep it quick, so the 95 % interval is wide; ``quartercar random-road
--monte-carlo 8`` is the full comparison.
"""

from __future__ import annotations

from quartercar_mj import covariance as cv
from quartercar_mj import frequency_response as fr
from quartercar_mj.params import vehicle
from quartercar_mj.spec import ControllerSpec, RunSpec


def main(runs: int = 3, duration_s: float = 12.0) -> None:
    veh = vehicle("light")
    road = cv.RoadModel("C", 20.0)
    print(f"ISO 8608 class C at 20 m/s: road height RMS {1e3 * road.height_rms_m:.3g} mm")
    for name in ("passive", "lqr-preview"):
        spec = RunSpec(vehicle=veh, speed_mps=road.speed_mps, controller=ControllerSpec(name=name))
        ctrl = fr.controller_for(spec)
        cov = cv.rms_by_covariance(veh, fr.law_of(ctrl), spec.control_dt_s, road)
        mc = cv.rms_by_monte_carlo(spec, road, runs, controller=ctrl, duration_s=duration_s)
        for q in ("chassis_acc_wk", "susp_travel", "tire_load"):
            print(
                f"{name:12s} {q:15s} covariance {cov[q]:9.4g}   "
                f"MuJoCo {mc.rms[q]:9.4g} [{mc.low[q]:.4g}, {mc.high[q]:.4g}] over {mc.n_runs} seeds"
            )


if __name__ == "__main__":
    main()
