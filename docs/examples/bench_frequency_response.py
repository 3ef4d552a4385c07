"""The bench's frequency response (docs/bench.md): a law's transmissibility from road height,
analytic and measured in MuJoCo, and Hrovat's invariant points.

    .venv/bin/python docs/examples/bench_frequency_response.py

Prints the analytic magnitudes of passive and LQR at a few frequencies, checks both
invariant points for each, and compares one stepped-sine MuJoCo run with the analytic value.
"""

from __future__ import annotations

import numpy as np

from quartercar_mj import frequency_response as fr
from quartercar_mj.params import vehicle
from quartercar_mj.spec import ControllerSpec, RunSpec


def main() -> None:
    veh = vehicle("light")
    inv = fr.invariant_points(veh)
    freqs = [1.0, inv["f2_Hz"], 8.0, inv["f1_Hz"], 20.0]
    for name in ("passive", "lqr"):
        spec = RunSpec(vehicle=veh, speed_mps=10.0, controller=ControllerSpec(name=name))
        ctrl = fr.controller_for(spec)  # a GPC would be identified here first
        resp = fr.analytic(veh, fr.law_of(ctrl), spec.control_dt_s, freqs)
        acc, travel = np.abs(resp.values["chassis_acc"]), np.abs(resp.values["susp_travel"])
        print(f"{name}: |chassis acc.| per m of road at {', '.join(f'{f:.3g}' for f in freqs)} Hz:")
        print("   ", ", ".join(f"{a:.4g}" for a in acc), "1/s^2")
        # The invariant points: the same value whatever the suspension force.
        print(f"    at f1 = {inv['f1_Hz']:.4f} Hz: {acc[3]:.6g} (k_t/m_s = {inv['acc_at_f1']:.6g})")
        print(f"    at f2 = {inv['f2_Hz']:.4f} Hz: travel {travel[1]:.6g} ((m_s+m_u)/m_s = {inv['travel_at_f2']:.6g})")
        # One measured point: a stepped sine through the ordinary MuJoCo loop.
        point = fr.measured(spec, 3.5, controller=ctrl, settle_s=4.0)
        dev_mag, dev_deg = fr.agreement(veh, ctrl, spec.control_dt_s, point)
        print(f"    MuJoCo at 3.5 Hz: within {dev_mag:.2e} in magnitude, {dev_deg:.3f} deg of the analytic response")


if __name__ == "__main__":
    main()
