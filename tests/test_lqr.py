"""LQR and LQR with preview (report sections 4.1-4.2).

Independent references: scipy's discrete algebraic Riccati solver for the regulator,
``control.dlqr`` on the augmented shift-register system for the preview gains (the
textbook construction, e.g. Tomizuka, ASME JDSMC 98(3) 1976), and the exact
discretization of the loop's hybrid system (``tests/exact_reference.py``: force held per
tick, the road's line per physics step) driven by the same controller object for the
MuJoCo comparison.
"""

import control as ct
import numpy as np
import pytest
import scipy.linalg
from exact_reference import closed_loop
from hypothesis import given, settings
from hypothesis import strategies as st

from quartercar_mj import linear, sim
from quartercar_mj.controllers import LQR, DesignError, Observation
from quartercar_mj.controllers.lqr import design_matrices
from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.registry import make_controller
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

# Refused as bad input by the simulator (InputError) or by the control law itself (DesignError).
BAD_INPUT = (InputError, DesignError)

TABLE_Q = {"light": 1e8, "heavy": 1e12}
DT = 0.01


def table_lqr(veh_name, convention="absolute", preview=0):
    v = vehicle(veh_name)
    return LQR(
        linear.discrete(v, DT),
        TABLE_Q[veh_name] * np.diag([1.0, 0, 1, 1]),
        1.0,
        preview_samples=preview,
        state_convention=convention,
    )


@pytest.mark.parametrize("convention", ["absolute", "relative"])
@pytest.mark.parametrize("veh_name", ["light", "heavy"])
def test_gain_equals_scipy_riccati_and_is_stable(veh_name, convention):
    ctrl = table_lqr(veh_name, convention)
    a, b, _ = design_matrices(linear.discrete(vehicle(veh_name), DT), convention)
    q, r = ctrl.Q, np.array([[1.0]])
    p = scipy.linalg.solve_discrete_are(a, b, q, r)
    k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)[0]
    assert np.max(np.abs(ctrl.K - k)) / np.max(np.abs(k)) < 1e-8
    assert np.max(np.abs(np.linalg.eigvals(a - b @ k[None, :]))) < 1.0


def test_relative_model_is_the_absolute_model_in_new_coordinates():
    """Relative design: same closed-loop poles as absolute under the same (transformed) Q."""
    v = vehicle("light")
    sysd = linear.discrete(v, DT)
    a, b, e = design_matrices(sysd, "absolute")
    ar, br, er = design_matrices(sysd, "relative")
    assert np.allclose(np.sort_complex(np.linalg.eigvals(a)), np.sort_complex(np.linalg.eigvals(ar)))
    # One step from a random state and road: x_rel(k+1) = T x(k+1) - e3 z_r(k+1).
    rng = np.random.default_rng(1)
    x, u, zr, zr1 = rng.normal(size=4), 100.0, 0.03, 0.05
    w = np.array([zr, (zr1 - zr) / DT])
    x1 = a @ x + b[:, 0] * u + e @ w
    t = np.array([[1.0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    xr = t @ x - np.array([0, 0, zr, 0])
    assert np.allclose(ar @ xr + br[:, 0] * u + er @ w, t @ x1 - np.array([0, 0, zr1, 0]), atol=1e-12)


def _obs(rng, n):
    return Observation(0.0, *rng.normal(size=7), preview_m=rng.normal(size=n))


def test_preview_zero_equals_lqr():
    lqr, prev0 = table_lqr("light"), table_lqr("light", preview=0)
    prev20 = table_lqr("light", preview=20)
    assert np.array_equal(lqr.K, prev20.K)
    rng = np.random.default_rng(0)
    for _ in range(5):
        o = _obs(rng, 0)
        assert prev0(o) == lqr(o)
    assert prev0.describe()["preview_height_gains"] == [0.0]


@pytest.mark.parametrize("convention", ["absolute", "relative"])
@pytest.mark.parametrize("veh_name", ["light", "heavy"])
def test_preview_gains_equal_augmented_dlqr(veh_name, convention):
    n = 20
    ctrl = table_lqr(veh_name, convention, preview=n)
    a, b, e = design_matrices(linear.discrete(vehicle(veh_name), DT), convention)
    nw = e.shape[1]
    # Augmented state [x; w(k); ...; w(k+n-1)], the previewed road in a shift register.
    big = 4 + n * nw
    a_aug = np.zeros((big, big))
    a_aug[:4, :4] = a
    a_aug[:4, 4 : 4 + nw] = e
    a_aug[4 : big - nw, 4 + nw :] = np.eye((n - 1) * nw)
    b_aug = np.vstack([b, np.zeros((n * nw, 1))])
    q_aug = scipy.linalg.block_diag(ctrl.Q, np.zeros((n * nw, n * nw)))
    k_aug, _, _ = ct.dlqr(a_aug, b_aug, q_aug, ctrl.R)
    k_aug = np.asarray(k_aug)[0]
    ours = np.concatenate([ctrl.K, ctrl.K_w[:, 0, :].ravel()])
    assert np.max(np.abs(ours - k_aug)) / np.max(np.abs(k_aug)) < 1e-8
    assert np.max(np.abs(ctrl.K_w)) > 0  # the feedforward is really there


@pytest.mark.parametrize("veh_name", ["light", "heavy"])
def test_preview_lowers_quadratic_cost_on_known_step(veh_name):
    """Discrete design model driven by a 0.1 m road step at tick 50; cost sum x'Qx + u'Ru."""
    sysd = linear.discrete(vehicle(veh_name), DT)
    a, b, e = design_matrices(sysd, "absolute")
    n_ticks, n = 400, 20
    z = np.where(np.arange(n_ticks + n + 1) >= 50, 0.1, 0.0)
    costs = {}
    for preview in (0, n):
        ctrl = table_lqr(veh_name, preview=preview)
        x, cost = np.zeros(4), 0.0
        for k in range(n_ticks):
            u = ctrl(Observation(k * DT, x[0], x[1], 0.0, x[2], x[3], z[k], 0.0, preview_m=z[k + 1 : k + 1 + preview]))
            cost += x @ ctrl.Q @ x + u * u
            x = a @ x + b[:, 0] * u + e @ np.array([z[k], (z[k + 1] - z[k]) / DT])
        costs[preview] = cost
    assert costs[n] < 0.9 * costs[0]


def linear_closed_loop(spec, ctrl):
    """Exact discretization of the linear quarter car (``tests/exact_reference.py``), closed
    by ``ctrl`` at the ticks with the observation the loop builds."""
    n_prev = ctrl.preview_samples
    ctrl.reset()
    dt = spec.control_dt_s

    def law(k, x, acc, z_tick):
        obs = Observation(
            k * dt, x[0], x[1], acc, x[2], x[3], z_tick[k], 0.0, z_tick[k + 1 : k + 1 + n_prev], spec.speed_mps
        )
        return ctrl(obs)

    xs, us, _ = closed_loop(spec, law, n_prev)
    return xs, us


@pytest.mark.parametrize(
    "name,convention", [("lqr", "absolute"), ("lqr-preview", "absolute"), ("lqr-preview", "relative")]
)
@pytest.mark.parametrize("veh_name", ["light", "heavy"])
def test_mujoco_closed_loop_matches_linear(veh_name, name, convention):
    spec = RunSpec(
        vehicle=vehicle(veh_name),
        road=RoadSpec("curb"),
        speed_mps=10.0,
        duration_s=2.0,
        controller=ControllerSpec(name=name, state_convention=convention),
    )
    ctrl = make_controller(spec.controller, spec.vehicle, spec.control_dt_s)
    traj = sim.simulate(spec, controller=ctrl).trajectory
    xs, us = linear_closed_loop(spec, ctrl)
    for col, ref in (("z_s_m", xs[:, 0]), ("z_u_m", xs[:, 2]), ("force_N", us)):
        assert np.max(np.abs(traj[col] - ref)) / np.max(np.abs(ref)) < 0.01, col
    assert np.max(np.abs(us)) > 0.05 * spec.vehicle.actuator_limit_N  # the loop is active
    if name == "lqr-preview":
        ff = traj["ctrl.feedforward_N"]
        # The actuator acts before the curb reaches the tire (x = 1 m at t = 0.1 s).
        assert np.max(np.abs(ff[traj["t_s"] < 0.09])) > 0


def test_describe_carries_objective():
    info = table_lqr("heavy", "relative", preview=5).describe()
    obj = info["objective"]
    assert obj["outputs"] == ["susp_defl_m", "zd_s_mps", "tire_defl_m", "zd_u_mps"]
    assert np.allclose(obj["Q"], 1e12 * np.diag([1.0, 0, 1, 1])) and obj["R"] == [[1.0]]
    assert len(info["preview_height_gains"]) == 6


@pytest.mark.parametrize(
    "q,r,needle",
    [
        (np.diag([1.0, -1, 1, 1]), 1.0, "semidefinite"),
        (np.array([[1.0, 2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]), 1.0, "symmetric"),
        (np.eye(4), 0.0, "positive definite"),
        (np.eye(3), 1.0, "shape"),
    ],
)
def test_bad_weights(q, r, needle):
    with pytest.raises(BAD_INPUT, match=needle):
        LQR(linear.discrete(vehicle("light"), DT), q, r)


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        ({"q": -1.0}, "q=-1.0"),
        ({"r": 0.0}, "r=0.0"),
        ({"preview_samples": -2}, "preview_samples=-2"),
        ({"state_convention": "body"}, "body"),
        ({"q_diag": (1.0, -1.0, 1.0, 1.0)}, "q_diag"),
    ],
)
def test_bad_spec_options(kwargs, needle):
    with pytest.raises(BAD_INPUT, match=needle):
        ControllerSpec(name="lqr", **kwargs)


def test_unknown_vehicle_needs_explicit_weight():
    v = vehicle("light").replace()
    custom = type(v)(**{**v.__dict__, "name": "custom"})
    with pytest.raises(BAD_INPUT, match="custom"):
        make_controller(ControllerSpec(name="lqr"), custom, DT)
    assert make_controller(ControllerSpec(name="lqr", q=1e8), custom, DT).K.shape == (4,)


def test_preview_longer_than_road(tmp_path):
    p = tmp_path / "short.csv"
    p.write_text("0,0\n10.5,0.01\n")
    spec = RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec("csv", csv_path=str(p)),
        speed_mps=10.0,
        duration_s=1.0,
        controller=ControllerSpec(name="lqr-preview", preview_samples=20),
    )
    with pytest.raises(BAD_INPUT, match="preview of 20 samples"):
        sim.simulate(spec)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=4, max_size=4), st.integers(0, 2**31 - 1))
def test_weight_check_follows_the_spectrum(eigs, seed):
    """Q = V diag(eigs) V' with a random orthogonal V is accepted iff no eigenvalue is negative."""
    from quartercar_mj.controllers.weights import check_weight

    v, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((4, 4)))
    q = v @ np.diag(eigs) @ v.T
    q = 0.5 * (q + q.T)
    scale = max(np.max(np.abs(q)), 1e-300)
    if min(eigs) < -1e-6 * scale:
        with pytest.raises(BAD_INPUT, match="semidefinite"):
            check_weight("Q", q, 4, definite=False)
    elif min(eigs) > 1e-6 * scale:
        assert np.array_equal(check_weight("Q", q, 4, definite=False), q)
        assert np.array_equal(check_weight("R", q, 4, definite=True), q)
