"""GPC with implicit / explicit disturbance and with preview (report sections 4.3-4.4, 6.3, 8).

References: the stacked predictor against direct recursion of the ARX difference
equation; the identification experiment on MuJoCo against the Markov parameters of the
exact ZOH model of the same vehicle (``linear.discrete``) with the simulator's sensing
timing; closed-loop behaviour against the passive run on the same road (report
section 6's objective J, ``metrics.objective_J``).
"""

import numpy as np
import pytest
from exact_reference import augmented_step

from quartercar_mj import linear, metrics, sim
from quartercar_mj.controllers import GPC, DesignError, IdentificationRequest, Observation
from quartercar_mj.controllers.base import OBSERVED
from quartercar_mj.controllers.gpc import predictor
from quartercar_mj.controllers.sysid import ArxModel
from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.registry import make_controller
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

# Refused as bad input by the simulator (InputError) or by the control law itself (DesignError).
BAD_INPUT = (InputError, DesignError)


def test_predictor_equals_arx_recursion():
    rng = np.random.default_rng(0)
    p, q, s = 4, 3, 7
    model = ArxModel(
        alpha=0.2 * rng.standard_normal((p, q, q)),
        beta=rng.standard_normal((p, q, 1)),
        gamma=rng.standard_normal((p + 1, q, 1)),
    )
    n = 30
    y = rng.standard_normal((n + s + 1, q))
    u = rng.standard_normal(n + s + 1)
    d = rng.standard_normal(n + s + 1)
    k = n
    for j in range(1, s + 1):  # y beyond k follows the ARX recursion exactly
        t = k + j
        y[t] = sum(model.alpha[i - 1] @ y[t - i] + model.beta[i - 1, :, 0] * u[t - i] for i in range(1, p + 1))
        y[t] += sum(model.gamma[i, :, 0] * d[t - i] for i in range(0, p + 1))
    p_mat, t_mat, tw_mat = predictor(model, s)
    z_p = np.concatenate([y[k - np.arange(p)].ravel(), u[k - 1 - np.arange(p - 1)], d[k - np.arange(p)]])
    y_f = p_mat @ z_p + t_mat @ u[k : k + s] + tw_mat @ d[k + 1 : k + s + 1]
    assert np.allclose(y_f, y[k + 1 : k + s + 1].ravel(), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("veh_name", ["light", "heavy"])
def test_identification_on_mujoco_recovers_the_plant(veh_name):
    """Flat road: the ARX fitted to MuJoCo data has the exact ZOH model's Markov parameters.

    Sensors at tick k: z_s(k), z_u(k) and zdd_s(k) = A_c[1] x(k) + B_c[1] u(k-1), so
    h_1 = [C B; A_c[1] B + B_c[1]] and h_j = [C; A_c[1]] A^(j-1) B for j >= 2.
    At a 1 ms physics step RK4's own error stays below the tolerance (at the default
    2.5 ms it is 3e-5, which tests/test_continuous_time.py bounds against the
    continuous-time model instead).
    """
    v = vehicle(veh_name)
    spec = RunSpec(
        vehicle=v,
        road=RoadSpec("sine"),
        speed_mps=2.0,
        duration_s=0.05,
        controller=ControllerSpec(name="gpc-implicit", id_disturbance="none"),
        physics_dt_s=1e-3,
    )
    ctrl = make_controller(spec.controller, v, spec.control_dt_s)
    sim.simulate(spec, controller=ctrl)
    sysd, sysc = linear.discrete(v, 0.01), linear.continuous(v)
    a, b = np.asarray(sysd.A), np.asarray(sysd.B)[:, 0]
    c = np.asarray(sysd.C)[[0, 2, 4]]
    true = np.array([c @ np.linalg.matrix_power(a, j - 1) @ b for j in range(1, 21)])
    true[0, 2] += np.asarray(sysc.D)[4, 0]
    h = ctrl.model.markov(20)[1:, :, 0]
    for row in range(3):  # per sensor: they differ by orders of magnitude
        assert np.max(np.abs(h[:, row] - true[:, row])) / np.max(np.abs(true[:, row])) < 1e-5
    rec = ctrl.describe()["identifications"][0]
    assert rec["n_samples"] == 400 and rec["pe_condition"] < 2.0


def objective_gain(spec):
    """1 - J/J_open for the spec's controller against passive on the same road."""
    run = sim.simulate(spec)
    base = sim.simulate(
        RunSpec(vehicle=spec.vehicle, road=spec.road, speed_mps=spec.speed_mps, duration_s=spec.duration_s)
    )
    obj = run.controller_info["objective"]
    return 1.0 - metrics.objective_J(run.trajectory, obj, spec.control_dt_s) / metrics.objective_J(
        base.trajectory, obj, spec.control_dt_s, passive=True
    ), run


@pytest.mark.parametrize("name", ["gpc-implicit", "gpc-explicit"])
@pytest.mark.parametrize("veh_name", ["light", "heavy"])
def test_gpc_beats_passive_at_the_identification_frequency(veh_name, name):
    """Sine road at 2 m/s (2 Hz) after identifying on a 2 Hz sine road."""
    spec = RunSpec(
        vehicle=vehicle(veh_name),
        road=RoadSpec("sine"),
        speed_mps=2.0,
        duration_s=6.0,
        controller=ControllerSpec(name=name, id_disturbance="sine", id_frequency_Hz=2.0),
    )
    gain, run = objective_gain(spec)
    assert gain > 0.1
    # Stable: the response in the last second is no larger than in the first.
    z = run.trajectory["z_s_m"]
    assert np.max(np.abs(z[-100:])) <= 1.05 * np.max(np.abs(z[:100]))
    assert run.controller_info["objective"]["outputs"] == ["z_s_m", "z_u_m", "zdd_s_mps2"]
    assert np.all(run.trajectory["ctrl.phase"] == 1.0)


@pytest.mark.parametrize("name", ["gpc-implicit", "gpc-explicit"])
@pytest.mark.parametrize("veh_name", ["light", "heavy"])
def test_gpc_beats_passive_at_the_table_defaults(veh_name, name):
    """Issue 3's criterion at tables 3-4 as given: identification on the 10 Hz sine
    (implicit) or white noise (explicit), then the 1 m sine road at 10 m/s (10 Hz) for
    the report's 12 s. The criterion is J < J_open; measured 1 - J/J_open is 0.13 / 0.11
    (light) and 0.76 / 0.72 (heavy), so 0.05 leaves room for solver noise only.
    """
    spec = RunSpec(
        vehicle=vehicle(veh_name), road=RoadSpec("sine"), speed_mps=10.0, controller=ControllerSpec(name=name)
    )
    assert spec.duration_s == 12.0 and spec.controller.id_frequency_Hz == 10.0
    gain, run = objective_gain(spec)
    assert (
        run.controller_info["identification_request"]["disturbance"]
        == {"gpc-implicit": "sine", "gpc-explicit": "white"}[name]
    )
    assert gain > 0.05
    # Stable in closed loop: the response in the last 2 s is no larger than in seconds 1-3.
    z = run.trajectory["z_s_m"]
    assert np.max(np.abs(z[-200:])) <= 1.05 * np.max(np.abs(z[100:300]))


@pytest.mark.parametrize("veh_name", ["light", "heavy"])
def test_explicit_with_table_white_noise_identification(veh_name):
    spec = RunSpec(
        vehicle=vehicle(veh_name),
        road=RoadSpec("sine"),
        speed_mps=2.0,
        duration_s=6.0,
        controller=ControllerSpec(name="gpc-explicit"),
    )
    gain, run = objective_gain(spec)
    assert run.controller_info["identification_request"]["disturbance"] == "white"
    assert gain > 0.1
    assert run.controller_info["nominal_spectral_radius"] < 1.0


class WithheldRoad:
    """Passes observations through, with the road measurement zeroed after identification."""

    def __init__(self, inner):
        self.inner = inner
        self.name, self.preview_samples = inner.name, inner.preview_samples
        self.identification_request = inner.identification_request

    def reset(self):
        self.inner.reset()

    def begin_identification(self, seed):
        self.inner.begin_identification(seed)

    def finish_identification(self):
        self.inner.finish_identification()

    def __call__(self, obs):
        if self.inner.model is not None:
            obs = Observation(
                obs.t_s,
                obs.z_s_m,
                obs.zd_s_mps,
                obs.zdd_s_mps2,
                obs.z_u_m,
                obs.zd_u_mps,
                0.0,
                0.0,
                obs.preview_m,
                obs.speed_mps,
            )
        return self.inner(obs)

    def internals(self):
        return self.inner.internals()

    def describe(self):
        return self.inner.describe()


def test_explicit_law_uses_the_measured_disturbance():
    v = vehicle("light")
    spec = RunSpec(
        vehicle=v, road=RoadSpec("curb"), speed_mps=10.0, duration_s=2.0, controller=ControllerSpec(name="gpc-explicit")
    )
    full = sim.simulate(spec).trajectory["force_N"]
    withheld = sim.simulate(spec, controller=WithheldRoad(make_controller(spec.controller, v, 0.01))).trajectory[
        "force_N"
    ]
    assert np.sqrt(np.mean((full - withheld) ** 2)) > 0.2 * np.sqrt(np.mean(full**2))
    # On data with a white-noise road, the implicit form (no d) predicts far worse.
    implicit = make_controller(ControllerSpec(name="gpc-implicit", id_disturbance="white"), v, 0.01)
    explicit = make_controller(ControllerSpec(name="gpc-explicit"), v, 0.01)
    errs = []
    for ctrl in (implicit, explicit):
        sim.simulate(RunSpec(vehicle=v, road=RoadSpec("curb"), speed_mps=10.0, duration_s=0.05), controller=ctrl)
        errs.append(max(ctrl.history[0]["holdout_error"]))
    assert errs[1] < 1e-6 < 0.01 < errs[0]


def test_preview_acts_before_the_curb_and_reduces_to_explicit():
    v = vehicle("light")
    runs = {}
    for name, n in (("gpc-explicit", 20), ("gpc-preview", 20), ("gpc-preview", 0)):
        spec = RunSpec(
            vehicle=v,
            road=RoadSpec("curb"),
            speed_mps=10.0,
            duration_s=2.0,
            controller=ControllerSpec(name=name, preview_samples=n),
        )
        runs[(name, n)] = sim.simulate(spec).trajectory
    t = runs[("gpc-explicit", 20)]["t_s"]
    before = t < 0.095  # the curb reaches the tire at x = 1 m, t = 0.1 s
    assert np.all(runs[("gpc-explicit", 20)]["force_N"][before] == 0.0)
    assert np.max(np.abs(runs[("gpc-preview", 20)]["force_N"][before])) > 10.0
    assert np.allclose(runs[("gpc-preview", 0)]["force_N"], runs[("gpc-explicit", 20)]["force_N"], rtol=0, atol=1e-6)


def test_closed_loop_reidentification_switches_law_and_helps():
    """Report figure 17: identify on a 10 Hz sine, drive at 5 m/s (5 Hz), re-identify at 2 s."""
    v = vehicle("light")
    kw = dict(vehicle=v, road=RoadSpec("sine"), speed_mps=5.0, duration_s=10.0)
    once = sim.simulate(RunSpec(**kw, controller=ControllerSpec(name="gpc-implicit")))
    again = sim.simulate(RunSpec(**kw, controller=ControllerSpec(name="gpc-implicit", reidentify_at_s=(2.0,))))
    hist = again.controller_info["identifications"]
    assert [h["closed_loop"] for h in hist] == [False, True]
    assert hist[1]["t_start_s"] == pytest.approx(2.0) and hist[1]["t_switch_s"] == pytest.approx(6.0)
    tr = again.trajectory
    collecting = (tr["t_s"] >= 2.0 - 1e-9) & (tr["t_s"] < 6.0 - 1e-9)  # 400 ticks
    assert np.all(tr["ctrl.phase"][collecting] == 0.0) and np.all(tr["ctrl.phase"][~collecting] == 1.0)
    assert np.all(tr["ctrl.excitation_N"][collecting] != 0.0) and np.all(tr["ctrl.excitation_N"][~collecting] == 0.0)
    assert np.all(tr["ctrl.laws"][~collecting & (tr["t_s"] > 3.0)] == 2.0)
    assert np.all(tr["ctrl.laws"][tr["t_s"] < 6.0 - 1e-9] == 1.0)
    obj = once.controller_info["objective"]
    late = tr["t_s"] >= 6.0
    j_once = metrics.objective_series(once.trajectory, obj)[late].mean()
    j_again = metrics.objective_series(tr, obj)[late].mean()
    assert j_again < 0.7 * j_once


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        ({"name": "gpc-implicit", "id_samples": 30}, "30 samples"),
        ({"name": "gpc-preview", "preview_samples": 30, "horizon": 20}, "exceeds the GPC horizon 20"),
        ({"name": "gpc-explicit", "reidentify_at_s": (3.0,)}, "reidentify_at_s"),
        ({"name": "gpc-implicit", "q_diag": (1.0, 0.0, 1.0, 1.0)}, "3 entries"),
    ],
)
def test_bad_gpc_options(kwargs, needle):
    spec = RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec("sine"),
        speed_mps=2.0,
        duration_s=5.0,
        controller=ControllerSpec(**kwargs),
    )
    with pytest.raises(BAD_INPUT, match=needle):
        sim.simulate(spec)


def test_bad_gpc_weights():
    req = IdentificationRequest(400, "sine", 10.0, 0.02)
    with pytest.raises(BAD_INPUT, match="semidefinite"):
        GPC(np.diag([1.0, -1.0, 1.0]), 1.0, "implicit", 6, 20, req, 100.0, 1e4)


def test_reidentification_finishing_on_the_last_tick_is_recorded_unswitched():
    """A closed-loop fit that completes on the run's last tick: the new law never acted."""
    spec = RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec("sine"),
        speed_mps=5.0,
        duration_s=1.0,
        controller=ControllerSpec(name="gpc-implicit", id_samples=50, reidentify_at_s=(0.5,)),
    )
    hist = sim.simulate(spec).controller_info["identifications"]
    assert [h["closed_loop"] for h in hist] == [False, True]
    assert hist[1]["t_start_s"] == pytest.approx(0.5) and np.isnan(hist[1]["t_switch_s"])


def test_stability_check_leaves_out_the_absorbed_disturbance_mode():
    """Identified on the 10 Hz sine, the implicit model absorbs the sine as a mode on the unit circle
    that no force moves: all modes together read 1 within rounding; the modes the force affects are
    inside the circle, and the absorbed pair is reported apart (at the sine's |z| = 1)."""
    spec = RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec("sine"),
        speed_mps=5.0,
        duration_s=1.0,
        controller=ControllerSpec(name="gpc-implicit"),
    )
    info = sim.simulate(spec).controller_info
    assert info["identification_request"]["disturbance"] == "sine"
    assert abs(info["nominal_spectral_radius"] - 1.0) < 1e-9
    assert info["spectral_radius_controllable"] < 0.999
    assert [round(a, 9) for a in info["uncontrollable_modes_abs"][:2]] == [1.0, 1.0]
    assert info["stabilizes_model"]
    # Identified on white noise there is no absorbed mode: both radii agree.
    white = sim.simulate(
        RunSpec(
            vehicle=vehicle("light"),
            road=RoadSpec("sine"),
            speed_mps=5.0,
            duration_s=1.0,
            controller=ControllerSpec(name="gpc-implicit", id_disturbance="white"),
        )
    ).controller_info
    assert white["spectral_radius_controllable"] == pytest.approx(white["nominal_spectral_radius"], rel=1e-9)


def identification_run(form, disturbance, amplitude_m, order=6, fit="pinv"):
    """Identify on MuJoCo at one identification amplitude, then 0.2 s on the sine road at 5 m/s."""
    controller = ControllerSpec(
        name=form, id_disturbance=disturbance, id_amplitude_m=amplitude_m, arx_order=order, id_fit=fit
    )
    # At 2.5 ms (the default at 5 m/s is 5 ms): RK4's error against the exact ZOH model,
    # which the Markov parameters are held to, is 3.4e-5 there and 5.6e-4 at 5 ms.
    spec = RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec("sine"),
        speed_mps=5.0,
        duration_s=0.2,
        controller=controller,
        physics_dt_s=2.5e-3,
    )
    return sim.simulate(spec)


def identified(form, disturbance, amplitude_m, order=6, fit="pinv"):
    """Markov parameters, law gains and the main run's force of :func:`identification_run`."""
    run = identification_run(form, disturbance, amplitude_m, order, fit)
    info = run.controller_info
    return np.array(info["markov_u_to_y"]), np.array(info["K_past"]), run.trajectory["force_cmd_N"]


def relative_change(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(a)))


def true_markov(veh, n, dt=0.01):
    """Markov parameters from the force to ``[z_s, z_u, zdd_s]`` of the exact ZOH model,
    shape (n, 3): the equations of motion written out in tests/exact_reference.py, one
    scipy ``expm`` over the control tick; ``zdd_s(k)`` reads the force of tick ``k-1``,
    so ``h_1`` also carries its feedthrough ``1/m_s``."""
    step = augmented_step(veh, dt)
    a, b = step[:4, :4], step[:4, 6]
    ms, ks, cs = veh.sprung_mass_kg, veh.k_s_Npm, veh.c_s_Nspm
    c = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [-ks / ms, -cs / ms, ks / ms, cs / ms]])
    h = np.array([c @ np.linalg.matrix_power(a, j - 1) @ b for j in range(1, n + 1)])
    h[0, 2] += 1.0 / ms
    return h


@pytest.mark.parametrize(
    "form, disturbance, order",
    [("gpc-implicit", "sine", 6), ("gpc-explicit", "white", 6), ("gpc-explicit", "multisine", 16)],
)
def test_noise_free_identification_does_not_depend_on_the_amplitude(form, disturbance, order):
    """An exact fit of noise-free data cannot depend on the road amplitude of the experiment:
    the Markov parameters, the law's gains and the closed-loop force agree to 1e-6 between
    0.002 m and 0.2 m, and the Markov parameters are the exact ZOH model's (to RK4's error at
    the 2.5 ms physics step, 3.4e-5). The multi-sine needs an order whose lags resolve it
    (at the report's order 6 it is flagged unsupported: the next test)."""
    h_small, k_small, f_small = identified(form, disturbance, 0.002, order)
    h_large, k_large, f_large = identified(form, disturbance, 0.2, order)
    assert relative_change(h_small, h_large) < 1e-6
    assert relative_change(k_small, k_large) < 1e-6
    assert relative_change(f_small, f_large) < 1e-6
    true = true_markov(vehicle("light"), 10)
    for row in range(3):  # per sensor: they differ by orders of magnitude
        assert relative_change(true[:, row], h_large[1:, row]) < 1e-4


@pytest.mark.parametrize("form, disturbance", [("gpc-implicit", "sine"), ("gpc-explicit", "white")])
def test_scaled_fit_has_the_exact_markov_parameters_at_every_amplitude(form, disturbance):
    """The column-scaled ablation fit cuts the scaled matrix's rounding directions: its Markov
    parameters are the exact ZOH model's at every amplitude (with numpy's default cut-off
    they were off by 3e-3 and moved with the amplitude). Its law is not amplitude-invariant,
    by construction (docs/decisions.md#identification-quality)."""
    h_small = identified(form, disturbance, 0.002, fit="scaled")[0]
    h_large = identified(form, disturbance, 0.2, fit="scaled")[0]
    assert relative_change(h_small, h_large) < 1e-6
    true = true_markov(vehicle("light"), 10)
    for row in range(3):
        assert relative_change(true[:, row], h_large[1:, row]) < 1e-4


@pytest.mark.parametrize("form", ["gpc-implicit", "gpc-explicit"])
@pytest.mark.parametrize("amplitude_m", [0.002, 0.02, 0.2])
def test_multisine_identification_at_the_report_order_is_flagged_unsupported(form, amplitude_m):
    """At order 6 the multi-sine's data cannot determine the model (effective condition number
    of the scaled data matrix 4e8-1e13): run.json says so with the reason, and a study
    records the run as refused (tests/data/reproduce-quick-results.csv)."""
    info = identification_run(form, "multisine", amplitude_m).controller_info
    ident = info["identifications"][0]
    assert not info["identification_supported"] and not ident["supported"] and ident["fit_condition"] > 1e8
    assert "effective condition number" in ident["unsupported_reason"]


def test_deflection_sensor_sees_only_the_tire_deflection():
    """``gpc_tire_sensor="deflection"``: the law's taps on the wheel height and on the road cancel
    (a common offset of both, the curb's tire-height offset, moves no force), where the height
    sensor's do not; the objective scores the deflection; the default keeps the spec's key."""
    v = vehicle("light")
    taps = {}
    for sensor in ("height", "deflection"):
        cs = ControllerSpec(name="gpc-implicit", gpc_tire_sensor=sensor)
        ctrl = make_controller(cs, v, 0.01)
        # 0.05 s at 10 m/s ends before the curb (x = 1 m): the car at rest, the lags still zero.
        sim.simulate(RunSpec(vehicle=v, road=RoadSpec("curb"), speed_mps=10.0, duration_s=0.05), controller=ctrl)
        law = ctrl.linear_law()
        assert law is not None
        col = {name: i for i, name in enumerate(OBSERVED)}
        taps[sensor] = law.taps[:, col["z_u_m"]] + law.taps[:, col["road_m"]]
        wheel = "tire_defl_m" if sensor == "deflection" else "z_u_m"
        assert ctrl.describe()["objective"]["outputs"] == ["z_s_m", wheel, "zdd_s_mps2"]
    scale = np.abs(taps["height"]).max()
    assert scale > 0
    assert np.abs(taps["deflection"]).max() <= 1e-12 * scale
    spec = RunSpec(vehicle=v, controller=ControllerSpec(name="gpc-implicit"))
    assert "gpc_tire_sensor" not in spec.to_dict()["controller"]
    with pytest.raises(InputError, match="gpc_tire_sensor"):
        ControllerSpec(name="gpc-implicit", gpc_tire_sensor="pressure")  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["gpc-implicit", "gpc-explicit"])
def test_copied_identified_gpc_commands_what_the_original_does(name):
    """A deep (or pickled) copy of an identified GPC is the same controller tick by tick:
    its lag buffers are views into the law's regressor, and a copy must keep them so (a
    copy whose views were copied apart commanded 0 N from a zero regressor)."""
    import copy
    import pickle

    from quartercar_mj.identification import run_identification

    spec = RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec("sine"),
        speed_mps=10.0,
        duration_s=1.0,
        controller=ControllerSpec(name=name),
    )
    from quartercar_mj.plants.build import build_plant

    ctrl = make_controller(spec.controller, spec.vehicle, spec.control_dt_s)
    ctrl.reset()
    run_identification(spec, build_plant(spec), ctrl, ctrl.identification_request, cache=None)
    copies = [copy.deepcopy(ctrl), pickle.loads(pickle.dumps(ctrl))]
    rng = np.random.default_rng(3)
    for k in range(50):
        z = rng.standard_normal(7) * [0.01, 0.1, 1.0, 0.01, 0.1, 0.01, 0.1]
        obs = Observation(0.01 * k, *z, preview_m=np.zeros(ctrl.preview_samples), speed_mps=10.0)
        u = ctrl(obs)
        assert u != 0.0 or k == 0
        for c in copies:
            assert c(obs) == u, k


def test_described_loop_figures_follow_each_identification():
    """describe() computes the identified law's loop figures once per law: the same object
    reset and identified again (another seed: other data, another law) describes the new
    law, as a controller identified only on that data does."""
    import copy

    from quartercar_mj import sim
    from quartercar_mj.identification import run_identification
    from quartercar_mj.params import vehicle
    from quartercar_mj.registry import make_controller
    from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

    def spec(seed):
        return RunSpec(
            vehicle=vehicle("light"),
            road=RoadSpec("sine"),
            speed_mps=10.0,
            duration_s=1.0,
            seed=seed,
            controller=ControllerSpec(name="gpc-explicit"),
        )

    def identified(ctrl, seed):
        s = spec(seed)
        run_identification(s, sim.build_plant(s), ctrl, ctrl.identification_request, None)
        return ctrl

    s = spec(1)
    ctrl = make_controller(s.controller, s.vehicle, s.control_dt_s)
    ctrl.reset()
    first = identified(ctrl, 1).describe()
    assert copy.deepcopy(ctrl).describe() == first
    ctrl.reset()  # as every run starts (simulate)
    again = identified(ctrl, 2).describe()
    fresh = make_controller(s.controller, s.vehicle, s.control_dt_s)
    fresh.reset()
    assert again == identified(fresh, 2).describe()
    assert again["nominal_spectral_radius"] != first["nominal_spectral_radius"]
