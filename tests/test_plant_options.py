"""Plant options (issue 22 parts 4-5): sensor noise and bias, actuator lag, semi-active damper.

References written here: the first-order lag's analytic step response ``1 - exp(-t / tau)``;
the clipped-optimal rule ``F = -clip(-u / v, c_min, c_max) v`` evaluated on the trajectory;
a noise-free replay of the noisy run's commands (the truth it logged); the chi-square
interval of the noise's sample variance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, PlantOptions, RoadSpec, RunSpec, SemiActiveDamper

LIGHT = vehicle("light")
DAMPER = {"c_min_Nspm": 300.0, "c_max_Nspm": 4000.0}


class Constant:
    """A controller commanding one force [N] every tick."""

    name = "constant"

    def __init__(self, force_N: float) -> None:
        self.force_N = force_N

    def __call__(self, obs) -> float:
        return self.force_N


class Playback:
    """Commands a recorded force sequence, one entry per tick."""

    name = "playback"

    def __init__(self, forces) -> None:
        self.forces, self.k = list(forces), 0

    def reset(self) -> None:
        self.k = 0

    def __call__(self, obs) -> float:
        u = self.forces[self.k]
        self.k += 1
        return u


def _spec(controller="passive", road="sine", speed=2.0, duration=2.0, plant="car", params=None, **options):
    return RunSpec(
        LIGHT,
        RoadSpec(road),
        speed,
        ControllerSpec(controller, params=params or {}),
        duration_s=duration,
        plant=plant,
        plant_options=options,
    )


def test_actuator_lag_is_the_analytic_first_order_step_response():
    f_Hz = 5.0
    tau = 1.0 / (2 * math.pi * f_Hz)
    spec = _spec(duration=0.5, actuator_bandwidth_Hz=f_Hz)
    assert spec.physics_dt_s == 0.005
    t = simulate(spec, controller=Constant(1000.0)).trajectory
    # The force sensor reads the force at each tick's start, the command held since t = 0.
    want = 1000.0 * (1.0 - np.exp(-t["t_s"] / tau))
    # RK4 on da/dt = (u - a) / tau multiplies the error by the Taylor polynomial of
    # exp(-h / tau) each step: 1e-5 of u over the run at h / tau = 0.16 (x^5 / 120 a step).
    h = 0.005
    x = h / tau
    g = 1 - x + x**2 / 2 - x**3 / 6 + x**4 / 24
    steps = np.rint(t["t_s"] / h)
    np.testing.assert_allclose(t["force_N"], 1000.0 * (1.0 - g**steps), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(t["force_N"], want, rtol=0, atol=1e-5 * 1000.0)
    assert t["force_N"][1] < 300.0  # a lag, not the command (1 - exp(-0.01 / tau) = 0.27)


@pytest.mark.parametrize(
    ("controller", "road", "speed", "plant"),
    [
        ("passive", "curb", 10.0, "car"),
        ("skyhook", "sine", 2.0, "car"),
        ("lqr", "perryman3", 10.0, "car"),
        ("hybrid", "curb", 10.0, "car"),
        ("skyhook", "sine", 2.0, "rig"),
    ],
)
def test_damper_never_puts_power_in_and_follows_the_clipped_optimal_rule(controller, road, speed, plant):
    res = simulate(_spec(controller, road, speed, plant=plant, damper=DAMPER))
    t = res.trajectory
    v = t["zd_s_mps"] - t["zd_u_mps"]
    assert np.all(t["force_N"] * v <= 0.0)
    # No response time: the damping each tick is the desired force's, clipped to the range.
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.where(v != 0.0, np.clip(-t["force_cmd_N"] / v, 300.0, 4000.0), 300.0)
    if plant == "car":  # the rig's readings are its sensors' (offsets, its own geometry)
        np.testing.assert_allclose(t["force_N"], -c * v, rtol=1e-9, atol=1e-9)
    assert np.abs(t["force_N"]).max() > 10.0


def test_damper_with_response_time_stays_dissipative_and_lags():
    slow = simulate(_spec("skyhook", damper={**DAMPER, "response_time_s": 0.05})).trajectory
    fast = simulate(_spec("skyhook", damper=DAMPER)).trajectory
    v = slow["zd_s_mps"] - slow["zd_u_mps"]
    assert np.all(slow["force_N"] * v <= 0.0)
    assert not np.allclose(slow["force_N"], fast["force_N"])


@pytest.mark.parametrize(
    "damper",
    [
        {"c_min_Nspm": -1.0, "c_max_Nspm": 100.0},
        {"c_min_Nspm": 500.0, "c_max_Nspm": 100.0},
        {"c_min_Nspm": 0.0, "c_max_Nspm": 100.0, "response_time_s": -0.1},
    ],
)
def test_bad_damper_is_an_input_error(damper):
    with pytest.raises(InputError, match="damper"):
        PlantOptions(damper=SemiActiveDamper(**damper))


def _rk4_lag_factor(x: float) -> float:
    """RK4's step factor of ``da/dt = (u - a) / tau`` at ``x = h / tau`` (its Taylor polynomial of exp(-x))."""
    return 1 - x + x**2 / 2 - x**3 / 6 + x**4 / 24


def test_a_lag_the_physics_step_cannot_integrate_is_refused():
    """At the 5 ms step the lag is stable below h / tau = 2.785 (the factor's root of |g| = 1):
    80 Hz (h / tau = 2.51) runs, its force between 0 and the command every tick; 100 Hz (3.14),
    where RK4 multiplies the error by more than 1 a step, and a 0.1 ms damper response time
    (50 steps' worth) are input errors, not MuJoCo's instability warning mid-run."""
    h = 0.005
    assert 0 < _rk4_lag_factor(2 * math.pi * 80.0 * h) < 1 < abs(_rk4_lag_factor(2 * math.pi * 100.0 * h))
    spec = _spec(duration=0.5, actuator_bandwidth_Hz=80.0)
    assert spec.physics_dt_s == h
    force = simulate(spec, controller=Constant(1000.0)).trajectory["force_N"]
    assert np.all((force >= 0.0) & (force <= 1000.0 + 1e-9)) and force[-1] == pytest.approx(1000.0)
    with pytest.raises(InputError, match="actuator_bandwidth_Hz=100 .*at most 88.5 Hz"):
        _spec(actuator_bandwidth_Hz=100.0)
    with pytest.raises(InputError, match="response_time_s=0.0001 .*at least 0.0018 s"):
        _spec(damper={**DAMPER, "response_time_s": 1e-4})
    # A finer step integrates the same lag.
    fine = RunSpec(
        LIGHT,
        RoadSpec("sine"),
        2.0,
        ControllerSpec("passive"),
        duration_s=0.5,
        physics_dt_s=0.001,
        plant_options=PlantOptions(actuator_bandwidth_Hz=100.0),
    )
    assert fine.physics_dt_s == 0.001


def test_the_command_line_refuses_a_lag_too_fast_for_the_step(tmp_path, capsys):
    from quartercar_mj.app.cli import main

    argv = ["run", "--controller", "lqr", "--actuator-bandwidth-hz", "1000", "--duration", "0.1", "--no-log"]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "too short for physics_dt_s" in err[0], err
    assert not (tmp_path / "o").exists()


def test_sensor_noise_changes_only_the_controllers_view():
    c_sky, std = 3000.0, 0.02
    noisy = simulate(_spec("skyhook", params={"c_sky_Nspm": c_sky}, sensor_noise={"zd_s_mps": std}))
    t = noisy.trajectory
    # Replaying its commands on the noise-free plant gives the same trajectory: what the
    # run logged is the truth, the noise was only in what the controller read.
    replay = simulate(_spec(), controller=Playback(t["force_cmd_N"])).trajectory
    for name in ("z_s_m", "zd_s_mps", "zdd_s_mps2", "z_u_m", "zd_u_mps", "force_N"):
        np.testing.assert_array_equal(replay[name], t[name], err_msg=name)
    # The controller saw zd_s + noise: the residual is the noise, of the stated spread.
    noise = -t["force_cmd_N"] / c_sky - t["zd_s_mps"]
    n = noise.size
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], n - 1) / (n - 1)
    assert lo <= np.var(noise, ddof=1) / std**2 <= hi
    assert abs(noise.mean()) < 4 * std / math.sqrt(n)
    again = simulate(_spec("skyhook", params={"c_sky_Nspm": c_sky}, sensor_noise={"zd_s_mps": std}))
    np.testing.assert_array_equal(again.trajectory["force_cmd_N"], t["force_cmd_N"])  # seeded


def test_sensor_bias_offsets_the_view_only():
    t = simulate(_spec("skyhook", params={"c_sky_Nspm": 1000.0}, sensor_bias={"zd_s_mps": 0.1})).trajectory
    np.testing.assert_allclose(t["force_cmd_N"], -1000.0 * (t["zd_s_mps"] + 0.1), rtol=1e-12, atol=1e-9)


def test_plant_options_are_recorded_and_keyed():
    plain, lagged = _spec(), _spec(actuator_bandwidth_Hz=20.0)
    assert "plant_options" not in plain.to_dict()  # earlier keys unchanged
    assert lagged.to_dict()["plant_options"]["actuator_bandwidth_Hz"] == 20.0
    assert plain.key() != lagged.key()
    with pytest.raises(InputError, match="observation field"):
        _spec(sensor_noise={"zd_x": 0.1})


def test_a_study_variant_runs_on_its_own_plant_options():
    from quartercar_mj.studies.execute import run_groups
    from quartercar_mj.studies.grid import Study, Variant

    sky = ControllerSpec("skyhook")
    study = Study(
        name="semi",
        title="semi",
        vehicles=(LIGHT,),
        roads=(RoadSpec("sine"),),
        speeds_mps=(2.0,),
        variants=(Variant("active", sky), Variant("semi", sky, plant_options=PlantOptions(damper=DAMPER))),
        reference=None,
        duration_s=1.0,
    )
    (group,) = study.groups()
    records = {r["key"]: r for r in run_groups([group])}
    active, semi = (records[k] for k in group.keys())
    assert "plant_options" not in active["spec"] and semi["spec"]["plant_options"]["damper"]["c_max_Nspm"] == 4000.0
    direct = simulate(_spec("skyhook", duration=1.0, damper=DAMPER))
    assert semi["metrics"]["rms_zdd_s_mps2"] == direct.metrics["rms_zdd_s_mps2"]
    assert active["metrics"]["rms_zdd_s_mps2"] != semi["metrics"]["rms_zdd_s_mps2"]


def test_study_toml_plant_options(tmp_path):
    from quartercar_mj.studies.toml import study_from_toml

    study = study_from_toml("docs/examples/semi_active.toml")
    damped = {v.label for v in study.variants if v.plant_options is not None}
    assert damped == {"skyhook semi-active", "lqr semi-active", "gpc-explicit semi-active"}
    assert all(v.plant_options.damper.c_min_Nspm == 200.0 for v in study.variants if v.plant_options)
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "x"\nvehicles = ["light"]\nroads = ["curb"]\nspeeds_mps = [10.0]\n'
        'plant_options = { damper = { c_min_Nspm = 10.0 } }\n[[controllers]]\nname = "passive"\n'
    )
    with pytest.raises(InputError, match="damper"):
        study_from_toml(bad)


@pytest.mark.parametrize(("c_min", "c_max"), [(4000.0, 200.0), (-1.0, 200.0)])
def test_sweep_with_a_bad_damper_range_is_one_line_exit_2(c_min, c_max, tmp_path, capsys):
    from quartercar_mj.app.cli import main

    study = tmp_path / "bad.toml"
    study.write_text(
        'name = "x"\nvehicles = ["light"]\nroads = ["curb"]\nspeeds_mps = [10.0]\n[[controllers]]\nname = "skyhook"\n'
        f"plant_options = {{ damper = {{ c_min_Nspm = {c_min}, c_max_Nspm = {c_max} }} }}\n"
    )
    assert main(["sweep", str(study), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("quartercar: error:") and "damper" in err[0], err
    assert not (tmp_path / "out").exists()
