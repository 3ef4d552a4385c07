"""The suspension actuator as a real car has it: a force actuator with a first-order lag,
or a semi-active damper (:class:`~quartercar_mj.spec.PlantOptions`).

Both are edits of the actuator named ``actuator`` (on the tendon ``suspension``, whose
length is ``z_s - z_u``) through :class:`mujoco.MjSpec`, so MuJoCo integrates them with
the rest of the model:

* the lag: ``dyntype="filter"`` with time constant ``tau = 1 / (2 pi f)``, so the
  force ``a`` obeys ``da/dt = (u - a) / tau`` for the held command ``u``, integrated by the
  model's RK4 with the rest of the state (MuJoCo 4.1's RK4 does not integrate
  ``filterexact`` exactly: a step response 7 % off at 5 Hz and 5 ms steps, measured;
  ``filter`` under RK4 is within 1e-5 of ``1 - exp(-t / tau)``);
* the damper, in place of the car's passive damper (the suspension tendon's damping set
  to 0; the spring stays): its control is the damping coefficient ``c`` [N s/m] (``ctrlrange`` the
  damper's range), its gain ``-v`` (``gaintype="affine"``, ``gainprm = [0, 0, -1]`` on the
  tendon's velocity ``v = zd_s - zd_u``), so its force is ``-c v`` in every evaluation of
  every physics step: never a positive power. A response time is the same filter on
  ``c`` (``c`` stays within the range: a filter of values in it).
"""

from __future__ import annotations

import math

import mujoco

from ..spec import PlantOptions, SemiActiveDamper

ACTUATOR = "actuator"


def apply_actuation(spec: mujoco.MjSpec, options: PlantOptions) -> None:
    """Edit the spec's ``actuator`` for ``options`` (nothing at the defaults)."""
    act = spec.actuator(ACTUATOR)
    damper = options.damper
    if damper is not None:
        # The damper is the car's: it replaces the passive damper c_s on the suspension.
        spec.tendon("suspension").damping = [0.0, 0.0, 0.0]
        act.gaintype = mujoco.mjtGain.mjGAIN_AFFINE
        act.gainprm[:3] = [0.0, 0.0, -1.0]
        act.biastype = mujoco.mjtBias.mjBIAS_NONE
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [damper.c_min_Nspm, damper.c_max_Nspm]
        tau = damper.response_time_s
    elif options.actuator_bandwidth_Hz is not None:
        tau = 1.0 / (2.0 * math.pi * options.actuator_bandwidth_Hz)
    else:
        return
    if tau > 0.0:
        act.dyntype = mujoco.mjtDyn.mjDYN_FILTER
        act.dynprm[0] = tau


def damping_command(damper: SemiActiveDamper, force_N: float, velocity_mps: float) -> float:
    """The clipped-optimal damping [N s/m] for a desired force at a suspension velocity.

    ``c* = -F / v`` clipped to ``[c_min, c_max]``: the damper delivers the desired force
    where it is dissipative and within reach, the nearest force it can deliver otherwise
    (``c_min``: least damping, where the desired force would put power in). ``v = 0``:
    ``c_min`` (no force either way).
    """
    lo, hi = damper.c_min_Nspm, damper.c_max_Nspm
    if velocity_mps == 0.0:
        return lo
    return min(max(-force_N / velocity_mps, lo), hi)
