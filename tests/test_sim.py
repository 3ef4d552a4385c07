"""The idealized MuJoCo model integrates the linear model faithfully.

Reference: the exact discretization of the hybrid system the stepping loop realizes
(``tests/exact_reference.py``: the equations of motion written out, the road moving along
its per-step line through the step's mean at the mean rate, the force held over each
control tick; one matrix exponential per physics step). Tolerance from the issue: 0.5 %
of the peak; RK4 lands far inside it.
"""

import numpy as np
import pytest
from exact_reference import closed_loop

from quartercar_mj import sim
from quartercar_mj.controllers import Observation
from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.spec import RoadSpec, RunSpec


def reference(spec, gain=None):
    """Exact discretization; ``gain`` (shape (4,)) closes u = -K x at the control ticks."""
    law = None if gain is None else (lambda k, x, acc, z_tick: -gain @ x)
    return closed_loop(spec, law)


def rel_err(got, want):
    return np.max(np.abs(got - want)) / np.max(np.abs(want))


@pytest.mark.parametrize("veh", ["light", "heavy"])
@pytest.mark.parametrize("road,speed", [("curb", 10.0), ("sine", 2.0), ("sine", 12.0)])
def test_passive_matches_exact_zoh(veh, road, speed):
    # Curb: 3 s after the rise at x = 1 m; sine: 3 s.
    duration = 1.0 / speed + 3.0 if road == "curb" else 3.0
    spec = RunSpec(vehicle=vehicle(veh), road=RoadSpec(road), speed_mps=speed, duration_s=duration)
    traj = sim.simulate(spec).trajectory
    xs, _, accs = reference(spec)
    assert rel_err(traj["z_s_m"], xs[:, 0]) < 0.005
    assert rel_err(traj["z_u_m"], xs[:, 2]) < 0.005
    assert rel_err(traj["zdd_s_mps2"], accs) < 0.005
    # Measured, not just passed: RK4 lands far inside the tolerance (hub height against
    # the exact discretization: 2.5e-4 of the peak at the curb's 5 ms, below 1e-4 at 2.5 ms).
    assert rel_err(traj["z_u_m"], xs[:, 2]) < (1e-4 if spec.physics_dt_s <= 2.5e-3 else 5e-4)


class StateFeedback:
    name = "state-feedback"
    preview_samples = 0

    def __init__(self, gain):
        self.gain = np.asarray(gain)

    def reset(self):
        pass

    def __call__(self, obs: Observation) -> float:
        return float(-self.gain @ obs.absolute_state)

    def internals(self):
        return {}

    def describe(self):
        return {"name": self.name, "K": self.gain.tolist()}


@pytest.mark.parametrize("veh,q", [("light", 1e8), ("heavy", 1e12)])
def test_closed_loop_fixed_gain_matches_exact_zoh(veh, q):
    import control as ct

    from quartercar_mj import linear

    v = vehicle(veh)
    sysd = linear.discrete(v, 0.01)
    gain, _, _ = ct.dlqr(sysd.A, sysd.B[:, :1], q * np.diag([1.0, 0, 1, 1]), 1.0)
    spec = RunSpec(vehicle=v, road=RoadSpec("curb"), speed_mps=10.0, duration_s=3.1)
    result = sim.simulate(spec, controller=StateFeedback(gain[0]))
    xs, us, _ = reference(spec, gain[0])
    traj = result.trajectory
    assert np.max(np.abs(us)) > 0.05 * v.actuator_limit_N  # the loop is really active
    assert rel_err(traj["z_s_m"], xs[:, 0]) < 0.005
    assert rel_err(traj["z_u_m"], xs[:, 2]) < 0.005
    assert rel_err(traj["force_N"], us) < 0.005


def test_force_saturates_at_actuator_limit():
    v = vehicle("light")
    spec = RunSpec(vehicle=v, road=RoadSpec("curb"), speed_mps=10.0, duration_s=0.5)
    huge = StateFeedback(np.array([1e9, 0, 0, 0]))
    traj = sim.simulate(spec, controller=huge).trajectory
    assert np.max(np.abs(traj["force_N"])) == pytest.approx(v.actuator_limit_N)
    assert np.max(np.abs(traj["force_cmd_N"])) > v.actuator_limit_N


def test_trajectory_columns_and_timing():
    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec("curb"), speed_mps=5.0, duration_s=1.0)
    traj = sim.simulate(spec).trajectory
    assert set(sim.COLUMNS) <= set(traj.names)
    assert len(traj) == 100
    assert np.allclose(np.diff(traj["t_s"]), 0.01)
    assert np.allclose(traj["x_m"], 5.0 * traj["t_s"])
    # Tire load starts at the static load (m_s + m_u) g.
    assert traj["tire_force_N"][0] == pytest.approx(vehicle("light").static_tire_load_N)


def test_unstable_run_stops_with_error():
    class Destabilizing(StateFeedback):
        pass

    # Positive feedback on chassis velocity with no saturation pumps energy in.
    v = vehicle("light", actuator_limit_N=1e12)
    spec = RunSpec(vehicle=v, road=RoadSpec("curb"), speed_mps=10.0, duration_s=12.0)
    with pytest.raises(sim.UnstableRunError):
        sim.simulate(spec, controller=Destabilizing(np.array([0, -1e6, 0, 0])))


def test_substep_ratio_must_be_integer():
    with pytest.raises(InputError, match="ratio 3.33333"):
        RunSpec(vehicle=vehicle("light"), physics_dt_s=0.003)


def test_road_shorter_than_run(tmp_path):
    p = tmp_path / "short.csv"
    p.write_text("0,0\n10,0.01\n")
    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec("csv", csv_path=str(p)), speed_mps=10.0)
    with pytest.raises(InputError, match="10 m long"):
        sim.simulate(spec)


def test_user_controller_that_breaks_the_contract():
    """An object without the Controller's required members, or a law returning no number, is an InputError."""
    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec("curb"), speed_mps=5.0, duration_s=0.1)
    with pytest.raises(InputError, match=r"missing name; required: name, __call__"):
        sim.simulate(spec, controller=lambda obs: 0.0)

    class ReturnsNone(StateFeedback):
        def __call__(self, obs):
            return None

    with pytest.raises(InputError, match="returned None at t=0.000 s"):
        sim.simulate(spec, controller=ReturnsNone(np.zeros(4)))
