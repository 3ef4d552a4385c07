"""The linear quarter car: the equations of report section 3 (docs/decisions.md#the-quarter-car)."""

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm

from quartercar_mj import linear
from quartercar_mj.params import vehicle


def test_static_gain_and_outputs():
    veh = vehicle("light")
    sys = linear.continuous(veh)
    # A constant road rise lifts both masses by the same amount (static gain 1).
    dc = ct.dcgain(sys)
    assert dc[0, 1] == pytest.approx(1.0) and dc[2, 1] == pytest.approx(1.0)
    # A constant actuator force F compresses nothing at the chassis: z_s - z_u = F / k_s, z_u = 0.
    assert dc[5, 0] == pytest.approx(1 / veh.k_s_Npm)
    assert dc[2, 0] == pytest.approx(0.0, abs=1e-12)
    assert sys.output_labels == list(linear.OUTPUTS)


def test_acceleration_output_has_feedthrough():
    veh = vehicle("heavy")
    a, b, c, d = linear.matrices(veh)
    assert d[4, 0] == pytest.approx(1 / veh.sprung_mass_kg)
    x = np.array([0.01, 0.2, -0.02, 0.5])
    u = np.array([1000.0, 0.0, 0.0])
    ms = veh.sprung_mass_kg
    expected = (-veh.k_s_Npm * (x[0] - x[2]) - veh.c_s_Nspm * (x[1] - x[3]) + u[0]) / ms
    assert (c @ x + d @ u)[4] == pytest.approx(expected)


def test_discrete_is_exact_zoh():
    veh = vehicle("light")
    dt = 0.01
    sysd = linear.discrete(veh, dt)
    a, b, _, _ = linear.matrices(veh)
    # Van Loan: expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]].
    n, m = b.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n], blk[:n, n:] = a, b
    e = expm(blk * dt)
    assert np.allclose(sysd.A, e[:n, :n], rtol=1e-10, atol=1e-12)
    assert np.allclose(sysd.B, e[:n, n:], rtol=1e-10, atol=1e-14)
    assert sysd.dt == dt
