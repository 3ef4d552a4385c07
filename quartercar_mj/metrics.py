"""Scalar metrics of a run's trajectory (ride, packaging, road holding, actuator)."""

from __future__ import annotations

import numpy as np


def rms(x: np.ndarray) -> float:
    """Root mean square of a signal."""
    x = np.asarray(x, float)
    return float(np.sqrt(np.mean(x * x)))


def run_metrics(traj, spec) -> dict[str, float]:
    """Basic per-run metrics (SI units in the names).

    Returns
    -------
    dict
        Peak and RMS chassis acceleration, suspension travel, tire load, actuator
        force, lift-off time (tire load <= 0) and actuator saturation time.
    """
    dt = spec.control_dt_s
    acc = traj["zdd_s_mps2"]
    travel = traj["susp_defl_m"]
    tire = traj["tire_force_N"]
    force = traj["force_N"]
    static = spec.vehicle.static_tire_load_N
    lim = spec.vehicle.actuator_limit_N
    return {
        "peak_z_s_m": float(np.max(np.abs(traj["z_s_m"]))),
        "peak_z_u_m": float(np.max(np.abs(traj["z_u_m"]))),
        "rms_zdd_s_mps2": rms(acc),
        "peak_zdd_s_mps2": float(np.max(np.abs(acc))),
        "rms_susp_travel_m": rms(travel),
        "peak_susp_travel_m": float(np.max(np.abs(travel))),
        "peak_tire_force_N": float(np.max(tire)),
        "dynamic_tire_load_ratio": rms(tire - static) / static,
        "liftoff_time_s": float(np.count_nonzero(tire <= 0.0) * dt),
        "rms_force_N": rms(force),
        "peak_force_N": float(np.max(np.abs(force))),
        "saturation_time_s": float(np.count_nonzero(np.abs(traj["force_cmd_N"]) > lim) * dt),
    }
