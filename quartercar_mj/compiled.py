"""The stepping loop in compiled code, for a linear law on a plant that offers it.

:func:`quartercar_mj.loop.drive` comes here when the controller's law is one
:class:`~controllers.base.LinearLaw` over the run and the plant says how to read and
drive it without Python (:meth:`Plant.compiled_io`, a
:class:`~quartercar_mj.plants.base.CompiledIO`). The loop is the same as
:func:`~quartercar_mj.loop.drive`'s, tick for tick (its module docstring gives the
timing): Numba compiles it, and it calls MuJoCo's own ``mj_forward`` and ``mj_step``
from the library the Python bindings loaded, on the bindings' ``mjModel`` and
``mjData``. Per 10 ms tick the Python loop spent about 20 µs of its own around four
physics steps of about 5 µs; here the tick costs the physics steps.

What the compiled loop does not do, it hands back: a tick with a road jump in one of its
steps (the curb's edges) returns to Python, which steps it (:func:`loop._split_step`),
then the compiled loop goes on. What it assumes of the plant, the law and the road
:func:`loop.compiled_preconditions` asserts before it runs. Instability is detected as in
the Python loop: MuJoCo's automatic reset is off for both (:func:`loop.autoreset_off`), so
an instability shows as non-finite (or runaway) sensors at the next tick, and
:func:`loop.diverged` gives the same error (MuJoCo's warning named where it counted one).
"""

from __future__ import annotations

import functools
import glob
import os

import mujoco
import numpy as np

# Codes the compiled loop returns with the tick it stopped at.
DONE, SPLIT, DIVERGED, NONFINITE = 0, 1, 2, 3


@functools.cache
def _kernel():
    """Compile the loop (once per process; Numba caches the machine code on disk)."""
    import numba
    from llvmlite import binding

    # The symbols of the library the bindings loaded, by name: calls to them compile (and
    # cache) as plain C calls.
    binding.load_library_permanently(_library_path())
    ptrs = (numba.types.intp, numba.types.intp)
    signature = numba.types.void(*ptrs)
    step = numba.types.ExternalFunction("mj_step", signature)
    forward = numba.types.ExternalFunction("mj_forward", signature)
    check_pos = numba.types.ExternalFunction("mj_checkPos", signature)
    check_vel = numba.types.ExternalFunction("mj_checkVel", signature)
    check_acc = numba.types.ExternalFunction("mj_checkAcc", signature)
    forward_skip = numba.types.ExternalFunction(
        "mj_forwardSkip", numba.types.void(*ptrs, numba.types.intc, numba.types.intc)
    )
    runge_kutta = numba.types.ExternalFunction("mj_RungeKutta", numba.types.void(*ptrs, numba.types.intc))
    stage_vel = int(mujoco.mjtStage.mjSTAGE_VEL)

    @numba.njit(cache=True, nogil=True)
    def ticks(
        m,
        d,
        k0,
        n,
        sub,
        sensordata,
        sensor_index,
        ctrl,
        actuator,
        qpos,
        qvel,
        qfrc,
        road_qpos,
        road_dof,
        q_vals,
        v_vals,
        f_vals,
        whole,
        stop,
        z_tick,
        zd_tick,
        n_preview,
        taps,
        force_taps,
        ff_taps,
        preview,
        law_limit,
        force_limit,
        obs_hist,
        force_hist,
        rec,
        cmd,
        ff_rec,
        divergence_limit,
        forces,
        rk4,
    ):
        n_taps, n_force, n_obs = taps.shape[0], force_taps.shape[0], taps.shape[1]
        for k in range(k0, n):
            i0 = k * sub
            if not stop[k]:
                # The tick's first road write comes before its observation (loop module
                # docstring): nothing moves in between, so the observation's mj_forward is
                # the first step's own, but for the force.
                qpos[road_qpos] = q_vals[i0]
                qvel[road_dof] = v_vals[i0]
                qfrc[road_dof] = 0.0 if whole[k] else f_vals[i0]
            forward(m, d)
            total = 0.0
            for j in range(7):
                rec[k, j] = sensordata[sensor_index[j]]
                total += rec[k, j]
            if not (np.isfinite(total) and abs(rec[k, 0]) < divergence_limit and abs(rec[k, 3]) < divergence_limit):
                return DIVERGED, k
            # The observation vector (controllers.base.OBSERVED order), newest lag first.
            for j in range(n_taps - 1, 0, -1):
                for c in range(n_obs):
                    obs_hist[j, c] = obs_hist[j - 1, c]
            obs_hist[0, 0] = rec[k, 0]
            obs_hist[0, 1] = rec[k, 1]
            obs_hist[0, 2] = rec[k, 2]
            obs_hist[0, 3] = rec[k, 3]
            obs_hist[0, 4] = rec[k, 4]
            obs_hist[0, 5] = z_tick[k]
            obs_hist[0, 6] = zd_tick[k]
            u = 0.0
            for j in range(n_taps):
                for c in range(n_obs):
                    u += taps[j, c] * obs_hist[j, c]
            for j in range(n_force):
                u += force_taps[j] * force_hist[j]
            ff = 0.0
            for c in range(n_obs):
                ff += ff_taps[c] * obs_hist[0, c]
            for j in range(n_preview):
                ff += preview[j] * z_tick[k + 1 + j]
            u += ff
            if forces.shape[0]:
                u += forces[k]  # a prescribed force (the law is then zero)
            if not np.isfinite(u):
                return NONFINITE, k
            cmd[k] = u
            ff_rec[k] = ff
            for j in range(n_force - 1, 0, -1):
                force_hist[j] = force_hist[j - 1]
            if n_force:
                force_hist[0] = min(max(u, -law_limit), law_limit)
            ctrl[actuator] = min(max(u, -force_limit), force_limit)
            if stop[k]:
                return SPLIT, k
            if rk4:
                # mj_step's own sequence for RK4, its forward's position and velocity stages
                # taken from the observation's (the same numbers: tests/test_compiled.py).
                check_pos(m, d)
                check_vel(m, d)
                forward_skip(m, d, stage_vel, 0)
                check_acc(m, d)
                runge_kutta(m, d, 4)
            else:
                step(m, d)
            rec[k, 6] = sensordata[sensor_index[6]]
            if whole[k]:
                # One road line over the tick: set once, MuJoCo integrates it.
                for _ in range(sub - 1):
                    step(m, d)
            else:
                for i in range(i0 + 1, i0 + sub):
                    qpos[road_qpos] = q_vals[i]
                    qvel[road_dof] = v_vals[i]
                    qfrc[road_dof] = f_vals[i]
                    step(m, d)
        return DONE, n

    return ticks


def _library_path() -> str:
    """The MuJoCo shared library the Python bindings ship (and have loaded)."""
    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    if not found:
        raise RuntimeError(f"no libmujoco.so next to {mujoco.__file__}")
    return found[-1]


@functools.cache
def available() -> bool:
    """Whether the compiled loop can run here (Numba imports, MuJoCo's library is found)."""
    try:
        import numba  # noqa: F401

        _library_path()
    except (ImportError, RuntimeError):
        return False
    return True


def kernel():
    """The compiled loop (see the module docstring); compiled on first use."""
    return _kernel()
