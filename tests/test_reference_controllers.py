"""The reference laws (skyhook, groundhook, hybrid, LQG) against references written here.

References: the laws' formulas (Karnopp 1974; Valasek et al. 1997; Ahmadian and Pare 2000)
evaluated on the trajectory's own velocities; the quarter car's equations of motion in the
relative state written out by hand, discretized with SciPy's matrix exponential, and
python-control's ``dlqe`` on them; the MuJoCo run's true state for the Kalman estimate.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm

from quartercar_mj import frequency_response as fr
from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.registry import make_controller
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

DT = 0.01
LIGHT = vehicle("light")


def _run(name, params=None, road="curb", speed=10.0, duration=2.0, controller=None):
    spec = RunSpec(LIGHT, RoadSpec(road), speed, ControllerSpec(name, params=params or {}), duration_s=duration)
    return simulate(spec, controller=controller).trajectory


def test_skyhook_force_is_minus_c_sky_times_chassis_velocity_every_tick():
    t = _run("skyhook", {"c_sky_Nspm": 3000.0}, road="sine", speed=2.0)
    want = -3000.0 * t["zd_s_mps"]
    np.testing.assert_allclose(t["force_cmd_N"], want, rtol=1e-12, atol=1e-9)
    assert np.abs(want).max() > 100.0  # the road moved the chassis


def test_groundhook_and_hybrid_follow_their_formulas_every_tick():
    t = _run("groundhook", {"c_gnd_Nspm": 1500.0}, road="sine", speed=2.0)
    # The hub's ground damper: force on the hub -c zd_u; the actuator pushes the hub with -F.
    np.testing.assert_allclose(t["force_cmd_N"], 1500.0 * t["zd_u_mps"], rtol=1e-12, atol=1e-9)
    t = _run("hybrid", {"gain_Nspm": 2500.0, "alpha": 0.3}, road="sine", speed=2.0)
    # Ahmadian: F = G [alpha (-zd_s) + (1 - alpha) zd_u].
    want = 2500.0 * (0.3 * -t["zd_s_mps"] + 0.7 * t["zd_u_mps"])
    np.testing.assert_allclose(t["force_cmd_N"], want, rtol=1e-12, atol=1e-9)


def test_hybrid_ends_are_skyhook_and_groundhook():
    sky = make_controller(ControllerSpec("skyhook", params={"c_sky_Nspm": 2000.0}), LIGHT, DT).linear_law()
    h1 = make_controller(ControllerSpec("hybrid", params={"gain_Nspm": 2000.0, "alpha": 1.0}), LIGHT, DT).linear_law()
    np.testing.assert_array_equal(sky.taps, h1.taps)
    gnd = make_controller(ControllerSpec("groundhook", params={"c_gnd_Nspm": 2000.0}), LIGHT, DT).linear_law()
    h0 = make_controller(ControllerSpec("hybrid", params={"gain_Nspm": 2000.0, "alpha": 0.0}), LIGHT, DT).linear_law()
    np.testing.assert_array_equal(gnd.taps, h0.taps)


def _relative_model_by_hand(veh, dt):
    """Discrete relative-state model ``[z_s - z_u, zd_s, z_u - z_r, zd_u]`` with the road
    rate as input, from the equations of motion (ZOH by the matrix exponential)."""
    ms, mu, ks, cs, ku = veh.sprung_mass_kg, veh.unsprung_mass_kg, veh.k_s_Npm, veh.c_s_Nspm, veh.k_u_Npm
    a = np.array(
        [
            [0.0, 1.0, 0.0, -1.0],
            [-ks / ms, -cs / ms, 0.0, cs / ms],
            [0.0, 0.0, 0.0, 1.0],
            [ks / mu, cs / mu, -ku / mu, -cs / mu],
        ]
    )
    b = np.array([[0.0, 1.0 / ms, 0.0, -1.0 / mu], [0.0, 0.0, -1.0, 0.0]]).T  # force, road rate
    aug = np.zeros((6, 6))
    aug[:4, :4], aug[:4, 4:] = a, b
    phi = expm(aug * dt)
    c = np.array([[-ks / ms, -cs / ms, 0.0, cs / ms], [1.0, 0.0, 0.0, 0.0]])  # zdd_s, travel
    return phi[:4, :4], phi[:4, 4:5], phi[:4, 5:6], c


def test_lqg_kalman_gain_is_dlqe_of_the_hand_written_model():
    noise = {"acc_noise_std_mps2": 0.1, "travel_noise_std_m": 2e-3, "road_rate_std_mps": 0.3}
    ctrl = make_controller(ControllerSpec("lqg", params=noise), LIGHT, DT)
    a, _b, g, c = _relative_model_by_hand(LIGHT, DT)
    rn = np.diag([0.1**2, 2e-3**2])
    l_ref, p_ref, _ = ct.dlqe(a, g, c, [[0.3**2]], rn)
    np.testing.assert_allclose(ctrl.L, l_ref, rtol=1e-6, atol=1e-9)
    # The current estimator's gain M, with L = A M.
    m_ref = p_ref @ c.T @ np.linalg.inv(c @ p_ref @ c.T + rn)
    np.testing.assert_allclose(ctrl.M, m_ref, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(a @ ctrl.M, ctrl.L, rtol=1e-6, atol=1e-9)


class _PythonOnly:
    """The LQG called every tick (no linear_law: the Python loop, its estimate logged)."""

    def __init__(self, inner):
        self.inner, self.name = inner, inner.name

    def __call__(self, obs):
        return self.inner(obs)

    def reset(self):
        self.inner.reset()

    def internals(self):
        return self.inner.internals()


def test_lqg_without_sensor_noise_estimates_the_state_and_acts_as_lqr():
    spec = RunSpec(LIGHT, RoadSpec("curb"), 10.0, ControllerSpec("lqg"), duration_s=5.0)
    ctrl = make_controller(spec.controller, LIGHT, DT)
    t = simulate(spec, controller=_PythonOnly(ctrl)).trajectory
    # The compiled loop evaluates the same law (its LinearLaw) and gives the same run.
    np.testing.assert_allclose(simulate(spec).trajectory["force_cmd_N"], t["force_cmd_N"], rtol=0, atol=1e-6)
    true = np.column_stack([t["susp_defl_m"], t["zd_s_mps"], t["tire_defl_m"], t["zd_u_mps"]])
    est = np.column_stack([t[f"ctrl.est_{n}"] for n in ("susp_defl_m", "zd_s_mps", "tire_defl_m", "zd_u_mps")])
    # The curb rises at 0.09 s and drops at 5.09 s; in between, after the rise's transient,
    # the road is flat and the only error left is the estimate's slowest mode decaying.
    flat = (t["t_s"] >= 2.0) & (t["t_s"] < 5.0)
    err = np.abs(est - true)[flat].max(axis=0)
    assert np.all(err <= 0.02 * np.abs(true).max(axis=0)), err
    # There LQG's force is the LQR force of the true state, -K x, to the same 2 %.
    lqr_force = -(true @ ctrl.K)
    assert np.abs(t["force_cmd_N"] - lqr_force)[flat].max() <= 0.02 * np.abs(t["force_cmd_N"]).max()


def test_lqg_linear_law_is_its_call_and_analyses():
    """The difference equation equals the filter plus -K x^ tick by tick (no saturation),
    and the analytic response takes it."""
    ctrl = make_controller(ControllerSpec("lqg"), LIGHT, DT)
    rng = np.random.default_rng(3)
    from quartercar_mj.controllers import Observation

    for k in range(30):
        obs = Observation(k * DT, *(1e-4 * rng.normal(size=5)), 0.0, 0.0)
        u = ctrl(obs)
        assert u == pytest.approx(-float(ctrl.K @ ctrl.state_estimate), rel=1e-9, abs=1e-9)
    resp = fr.analytic(LIGHT, ctrl.linear_law(), DT, [1.0, 10.0])
    assert np.all(np.isfinite(resp.values["chassis_acc"]))


@pytest.mark.parametrize(
    ("name", "params", "words"),
    [
        ("skyhook", {"c_sky_Nspm": -1.0}, "c_sky_Nspm"),
        ("skyhook", {"c_gnd_Nspm": 1.0}, "takes no parameter"),
        ("hybrid", {"alpha": 1.5}, "alpha"),
        ("lqg", {"acc_noise_std_mps2": 0.0}, "acc_noise_std_mps2"),
        # Its square overflowed: an internal OverflowError, not bad input.
        ("lqg", {"travel_noise_std_m": 1e300}, "travel_noise_std_m=1e.300: its variance inf"),
        # Its square underflowed to 0: a noise-free design, not the one asked for.
        ("lqg", {"road_rate_std_mps": 1e-300}, "road_rate_std_mps=1e-300: its variance 0.0"),
        ("lqr", {"c_sky_Nspm": 1.0}, "takes no params"),
    ],
)
def test_bad_parameters_are_input_errors(name, params, words):
    with pytest.raises(InputError, match=words):
        make_controller(ControllerSpec(name, params=params), LIGHT, DT)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["skyhook", "hybrid", "lqg"])
def test_analytic_equals_measured_for_the_reference_laws(name):
    """The laws' LinearLaw read under the loop's conventions (the accelerometer under the
    previous force, the law's lags) is what MuJoCo's stepped sines measure."""
    base = RunSpec(vehicle=LIGHT, speed_mps=10.0, controller=ControllerSpec(name))
    ctrl = make_controller(base.controller, LIGHT, DT)
    freqs = [1.0, 3.5, 11.75]
    an = fr.analytic(LIGHT, fr.law_of(ctrl), DT, freqs)
    for i, f in enumerate(freqs):
        m = fr.measured(base, f, controller=ctrl, settle_s=8.0)
        assert not m.saturated
        for k in fr.OUTPUTS:
            ratio = m.values[k] / an.values[k][i]
            assert abs(abs(ratio) - 1) < 0.01, (name, f, k, ratio)
            assert abs(np.degrees(np.angle(ratio))) < 2.0, (name, f, k, ratio)


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--damper", "400,100"],
        ["run", "--damper=-1,100"],
        ["run", "--controller", "lqg", "--param", "bogus=1"],
        ["run", "--controller", "lqg", "--param", "travel_noise_std_m=1e300"],
        ["run", "--sensor-noise", "zd_x=0.1"],
        ["run", "--tire", "contact", "--actuator-bandwidth-hz", "10"],
    ],
)
def test_cli_bad_plant_options_and_params_one_line_exit_2(argv, tmp_path, capsys):
    from quartercar_mj.app.cli import main

    assert main([*argv, "--duration", "0.1", "--no-log", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("quartercar: error:"), err
    assert not (tmp_path / "out").exists()


def _tire_load_variance_by_quadrature(c_gnd, veh):
    """H2 of road velocity -> dynamic tire load from the transfer function written by hand,
    integrated over frequency (Parseval: var = (1/pi) int_0^inf |H(j w)|^2 dw for unit
    two-sided intensity)."""
    from scipy import integrate

    ms, mu, ks, cs, ku = veh.sprung_mass_kg, veh.unsprung_mass_kg, veh.k_s_Npm, veh.c_s_Nspm, veh.k_u_Npm

    def h(w):
        s = 1j * w
        # (ms s^2 + cs s + ks) Zs = (cs s + ks + c s) Zu;  mu s^2 Zu = (cs s + ks)(Zs - Zu) - c s Zu + ku (Zr - Zu)
        a = ms * s**2 + cs * s + ks
        b = cs * s + ks + c_gnd * s
        zu_per_zr = ku / (mu * s**2 + cs * s + ks + c_gnd * s + ku - (cs * s + ks) * b / a)
        return ku * (1.0 - zu_per_zr) / s  # per unit road velocity

    f = lambda w: abs(h(w)) ** 2  # noqa: E731
    bands = ((0, 10), (10, 200), (200, 1e4), (1e4, np.inf))
    return sum(integrate.quad(f, lo, hi, limit=400)[0] for lo, hi in bands) / np.pi


def test_groundhook_default_is_the_least_tire_load_gain():
    """The default c_gnd (registry.reference_defaults) is the minimum of the tire load
    variance, checked by a frequency-domain integral, and on the loop's own sampling (the
    bench's discrete covariance) it lowers the tire load below passive."""
    from quartercar_mj import covariance as cv
    from quartercar_mj import frequency_response as fr
    from quartercar_mj.controllers.reference import tire_load_variance
    from quartercar_mj.registry import reference_defaults

    for veh in (LIGHT, vehicle("heavy")):
        c = reference_defaults(veh)["groundhook"]["c_gnd_Nspm"]
        args = (veh.sprung_mass_kg, veh.unsprung_mass_kg, veh.k_s_Npm, veh.c_s_Nspm, veh.k_u_Npm)
        for gain in (0.0, c, 3 * c):
            want = _tire_load_variance_by_quadrature(gain, veh)
            np.testing.assert_allclose(tire_load_variance(gain, *args), want, rtol=1e-6)
        best = _tire_load_variance_by_quadrature(c, veh)
        assert best < _tire_load_variance_by_quadrature(0.97 * c, veh)
        assert best < _tire_load_variance_by_quadrature(1.03 * c, veh)
    road = cv.RoadModel("C", 10.0)
    rms = {}
    for name, params in (("passive", {}), ("groundhook", {})):
        ctrl = make_controller(ControllerSpec(name, params=params), LIGHT, DT)
        rms[name] = cv.rms_by_covariance(LIGHT, fr.law_of(ctrl), DT, road)["tire_load"]
    assert rms["groundhook"] < 0.95 * rms["passive"]
