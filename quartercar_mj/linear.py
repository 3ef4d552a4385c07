"""The quarter car as a linear state-space model (report section 3).

State ``x = [z_s, zd_s, z_u, zd_u]`` (absolute heights from static equilibrium [m] and
their rates [m/s]); inputs ``[F, z_r, zd_r]`` (actuator force [N] lifting the chassis,
road height [m] and rate [m/s] under the tire); outputs, in this order,
``OUTPUTS = [z_s, zd_s, z_u, zd_u, zdd_s, susp_defl, tire_defl]`` with
``susp_defl = z_s - z_u`` and ``tire_defl = z_u - z_r`` (negative when compressed).

Controllers design from these models; nothing here imports MuJoCo.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import control as ct
import numpy as np

from .errors import InputError

if TYPE_CHECKING:
    from .params import Vehicle

STATES = ("z_s", "zd_s", "z_u", "zd_u")
INPUTS = ("F", "z_r", "zd_r")
OUTPUTS = ("z_s", "zd_s", "z_u", "zd_u", "zdd_s", "susp_defl", "tire_defl")


def matrices(veh: Vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Continuous-time ``(A, B, C, D)`` of the quarter car.

    Returns
    -------
    A : ndarray, shape (4, 4)
    B : ndarray, shape (4, 3)
        Columns: ``F`` [N], ``z_r`` [m], ``zd_r`` [m/s].
    C : ndarray, shape (7, 4)
    D : ndarray, shape (7, 3)
    """
    ms, mu = veh.sprung_mass_kg, veh.unsprung_mass_kg
    ks, cs, ku, cu = veh.k_s_Npm, veh.c_s_Nspm, veh.k_u_Npm, veh.c_u_Nspm
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-ks / ms, -cs / ms, ks / ms, cs / ms],
            [0.0, 0.0, 0.0, 1.0],
            [ks / mu, cs / mu, -(ks + ku) / mu, -(cs + cu) / mu],
        ]
    )
    b = np.array(
        [
            [0.0, 0.0, 0.0],
            [1.0 / ms, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [-1.0 / mu, ku / mu, cu / mu],
        ]
    )
    c = np.vstack([np.eye(4), a[1], [1.0, 0.0, -1.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    d = np.zeros((7, 3))
    d[4] = b[1]
    d[6, 1] = -1.0
    return a, b, c, d


def continuous(veh: Vehicle) -> ct.StateSpace:
    """The continuous-time quarter car as a ``control.StateSpace``.

    Signal names follow :data:`STATES`, :data:`INPUTS` and :data:`OUTPUTS`.
    """
    a, b, c, d = matrices(veh)
    return ct.ss(
        a, b, c, d, states=list(STATES), inputs=list(INPUTS), outputs=list(OUTPUTS), name=f"quartercar_{veh.name}"
    )


def discrete(veh: Vehicle, dt_s: float) -> ct.StateSpace:
    """The quarter car discretized with a zero-order hold on all inputs.

    Parameters
    ----------
    veh : Vehicle
    dt_s : float
        Sample period [s], e.g. the 0.01 s control period.

    Returns
    -------
    control.StateSpace
        Discrete-time model with ``dt == dt_s``.

    Raises
    ------
    InputError
        ``dt_s`` is not a finite number > 0.
    """
    if isinstance(dt_s, bool) or not isinstance(dt_s, (int, float)) or not np.isfinite(dt_s) or dt_s <= 0:
        raise InputError(f"dt_s={dt_s!r} must be a finite number > 0")
    return ct.c2d(continuous(veh), dt_s, method="zoh")
