"""The exact discretization of the hybrid system the stepping loop realizes, derived here.

The quarter car's equations of motion (written out below, not taken from the project's
matrices) are linear; over each physics step ``h`` the force is held and the road moves
along a straight line, through the road's mean height over the step at the mean rate
(the road timing of ``quartercar_mj.loop``). With the road height and rate as two more
states (``z_r' = zd_r``, ``zd_r' = 0``) and the force as a held state, one matrix
exponential of the augmented system is the exact step. The road's mean over each step is
taken here by 8-point Gauss-Legendre quadrature of ``road.height_m`` (exact for the
sine to rounding, and for the curb, whose edges these tests put on step boundaries), its
rate from one-sided values at the step's ends (a jump is not a rate).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

GL_NODES, GL_WEIGHTS = np.polynomial.legendre.leggauss(8)


def augmented_step(veh, h: float) -> np.ndarray:
    """``exp(A_aug h)`` for the state ``[z_s, zd_s, z_u, zd_u, z_r, zd_r, u]``."""
    ms, mu = veh.sprung_mass_kg, veh.unsprung_mass_kg
    ks, cs, ku, cu = veh.k_s_Npm, veh.c_s_Nspm, veh.k_u_Npm, veh.c_u_Nspm
    a = np.zeros((7, 7))
    a[0, 1] = 1.0
    a[1, :4] = [-ks / ms, -cs / ms, ks / ms, cs / ms]
    a[1, 6] = 1.0 / ms
    a[2, 3] = 1.0
    a[3, :4] = [ks / mu, cs / mu, -(ks + ku) / mu, -(cs + cu) / mu]
    a[3, 4:] = [ku / mu, cu / mu, -1.0 / mu]
    a[4, 5] = 1.0
    return scipy.linalg.expm(a * h)


def road_lines(spec) -> tuple[np.ndarray, np.ndarray]:
    """Per physics step: the road's mean height [m] and mean rate [m/s] under the tire."""
    road, v, h = spec.road.build(spec.seed), spec.speed_mps, spec.physics_dt_s
    n = spec.n_ticks * spec.substeps
    t0 = h * np.arange(n)
    nodes = t0[:, None] + 0.5 * h * (1.0 + GL_NODES)[None, :]
    mean = 0.5 * road.height_m(v * nodes) @ GL_WEIGHTS
    eps = 1e-9 * h
    rate = (road.height_m(v * (t0 + h - eps)) - road.height_m(v * (t0 + eps))) / (h - 2 * eps)
    return mean, rate


def chassis_accel(veh, x: np.ndarray, u: float) -> float:
    """Chassis acceleration from the equations of motion."""
    return (u - veh.k_s_Npm * (x[0] - x[2]) - veh.c_s_Nspm * (x[1] - x[3])) / veh.sprung_mass_kg


def closed_loop(spec, law=None, preview: int = 0):
    """States at the ticks, the applied forces and the chassis accelerations (under the
    previous force, as the loop's causal sensor reads it).

    ``law(k, x, acc, z_tick)`` returns the force at tick ``k`` (saturated here); ``None``
    is the passive car.
    """
    veh, h, sub = spec.vehicle, spec.physics_dt_s, spec.substeps
    phi = augmented_step(veh, h)
    mean, rate = road_lines(spec)
    road = spec.road.build(spec.seed)
    z_tick = road.height_m(spec.speed_mps * spec.control_dt_s * np.arange(spec.n_ticks + preview + 1))
    lim = veh.actuator_limit_N
    x, u = np.zeros(4), 0.0
    xs, us, accs = [], [], []
    for k in range(spec.n_ticks):
        acc = chassis_accel(veh, x, u)
        if law is not None:
            u = float(np.clip(law(k, x, acc, z_tick), -lim, lim))
        xs.append(x.copy())
        us.append(u)
        accs.append(acc)
        for i in range(k * sub, (k + 1) * sub):
            aug = np.concatenate([x, [mean[i] - 0.5 * h * rate[i], rate[i], u]])
            x = (phi @ aug)[:4]
    return np.array(xs), np.array(us), np.array(accs)
