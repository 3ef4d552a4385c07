"""The reference laws by name (docs/controllers.md): passive, skyhook, groundhook, hybrid and
LQG on one ISO 8608 class C road at 10 m/s, each a short MuJoCo run beside its covariance RMS.

    .venv/bin/python docs/examples/bench_reference_laws.py

Each law is called by its name with its default parameters; the run checks the velocity
laws' force against their formulas tick by tick (skyhook ``-c_sky zd_s``, groundhook
``c_gnd zd_u``, hybrid ``G [alpha (-zd_s) + (1 - alpha) zd_u]``).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from quartercar_mj import covariance as cv
from quartercar_mj import frequency_response as fr
from quartercar_mj.params import vehicle
from quartercar_mj.registry import reference_defaults
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

LAWS = ("passive", "skyhook", "groundhook", "hybrid", "lqg")


def formula_N(name: str, params: dict[str, float], t) -> np.ndarray | None:
    """The velocity law's force from the logged velocities [N], or None (no such formula)."""
    if name == "skyhook":
        return -params["c_sky_Nspm"] * t["zd_s_mps"]
    if name == "groundhook":
        return params["c_gnd_Nspm"] * t["zd_u_mps"]
    if name == "hybrid":
        a = params["alpha"]
        return params["gain_Nspm"] * (a * -t["zd_s_mps"] + (1 - a) * t["zd_u_mps"])
    return None


def main(duration_s: float = 6.0, settle_s: float = 2.0, seed: int = 0) -> None:
    veh = vehicle("light")
    road = cv.RoadModel("C", 10.0)
    defaults = reference_defaults(veh)
    with tempfile.TemporaryDirectory() as tmp:
        csv = cv.write_road_csv(road, seed, road.speed_mps * (duration_s + 1.0), Path(tmp) / "road.csv")
        print(f"ISO 8608 class C at 10 m/s, seed {seed}, {duration_s:g} s (RMS after {settle_s:g} s)")
        print(f"{'law':10s} {'acc RMS':>16s} {'travel RMS mm':>16s} {'tire load RMS N':>18s}   (MuJoCo / covariance)")
        for name in LAWS:
            spec = RunSpec(
                veh,
                RoadSpec("csv", csv_path=str(csv)),
                road.speed_mps,
                ControllerSpec(name),
                duration_s=duration_s,
                seed=seed,
            )
            t = simulate(spec).trajectory
            ms = cv.mean_squares(t, spec.control_dt_s, veh.static_tire_load_N, settle_s)
            cov = cv.rms_by_covariance(veh, fr.law_of(fr.controller_for(spec)), spec.control_dt_s, road)
            print(
                f"{name:10s} {ms['chassis_acc'] ** 0.5:7.3f} / {cov['chassis_acc']:6.3f}"
                f" {1e3 * ms['susp_travel'] ** 0.5:7.2f} / {1e3 * cov['susp_travel']:6.2f}"
                f" {ms['tire_load'] ** 0.5:8.1f} / {cov['tire_load']:7.1f}"
            )
            want = formula_N(name, defaults.get(name, {}), t)
            if want is not None:
                gap_N = np.abs(t["force_cmd_N"] - want).max()
                print(f"  {name} force - its formula: max |difference| {gap_N:.3g} N over {t['t_s'].size} ticks")


if __name__ == "__main__":
    main()
