"""The identification experiment's road disturbance (quartercar_mj.identification)."""

import dataclasses

import numpy as np
import pytest

from quartercar_mj import sim
from quartercar_mj.controllers import DesignError, IdentificationRequest
from quartercar_mj.errors import InputError, UnstableRunError
from quartercar_mj.identification import MULTISINE_HZ, disturbance_road
from quartercar_mj.params import vehicle
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

T = 0.001 * np.arange(4001)


def test_sine_and_multisine_spectra():
    """Sine: one line at the requested frequency; multisine: the report's 1, 5, 7, 11, 17 Hz."""
    for kind, freqs in (("sine", (10.0,)), ("multisine", MULTISINE_HZ)):
        z = disturbance_road(IdentificationRequest(400, kind, 10.0, 0.02), T[:-1], 0.01, 0)
        spec = np.abs(np.fft.rfft(z)) / len(z) * 2
        f = np.fft.rfftfreq(len(z), 0.001)
        lines = f[spec > 1e-6]
        assert np.allclose(lines, freqs)
        assert np.isclose(spec[f == freqs[0]][0], 0.02 / len(freqs))


def test_white_is_seeded_and_piecewise_linear_between_ticks():
    req = IdentificationRequest(400, "white", 10.0, 0.02)
    a, b = disturbance_road(req, T, 0.01, 3), disturbance_road(req, T, 0.01, 3)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, disturbance_road(req, T, 0.01, 4))
    ticks = a[::10]
    assert np.std(ticks) == pytest.approx(0.02, rel=0.15)
    # Linear between ticks: constant slope within each tick.
    slope = np.diff(a).reshape(-1, 10)
    assert np.allclose(slope, slope[:, :1], atol=1e-15)


def test_none_and_unknown():
    assert not disturbance_road(IdentificationRequest(400, "none", 10.0, 0.02), T, 0.01, 0).any()
    with pytest.raises(DesignError, match="pink"):  # refused by the request itself
        disturbance_road(IdentificationRequest(400, "pink", 10.0, 0.02), T, 0.01, 0)


def test_contact_tire_cannot_take_a_prescribed_road():
    from quartercar_mj import sim
    from quartercar_mj.identification import run_identification
    from quartercar_mj.params import vehicle
    from quartercar_mj.registry import make_controller
    from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

    spec = RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec("curb"),
        speed_mps=10.0,
        duration_s=0.1,
        tire="contact",
        controller=ControllerSpec(name="gpc-implicit"),
    )
    ctrl = make_controller(spec.controller, spec.vehicle, spec.control_dt_s)
    with pytest.raises(InputError, match="tire 'contact'"):
        run_identification(spec, sim.build_plant(spec), ctrl, ctrl.identification_request)
    # simulate() lets the controller identify on the idealized plant (a rig with a road
    # shaker) and then runs it on the contact car.
    traj = sim.simulate(spec).trajectory
    assert np.isfinite(traj["force_N"]).all() and np.any(traj["force_N"] != 0)


def test_plant_diverging_during_identification_is_an_unstable_run(tmp_path, monkeypatch, capfd):
    """MuJoCo resets a diverged state to rest; the experiment must not fit the reset data.

    MuJoCo's own warning print and its MUJOCO_LOG.TXT in the working directory are kept
    out: the error is the one report.
    """
    monkeypatch.chdir(tmp_path)
    spec = RunSpec(
        vehicle=vehicle("light", sprung_mass_kg=1e-9),
        road=RoadSpec("sine"),
        speed_mps=2.0,
        duration_s=0.05,
        controller=ControllerSpec(name="gpc-implicit"),
    )
    with pytest.raises(UnstableRunError, match="unstable state"):
        sim.simulate(spec)
    assert list(tmp_path.iterdir()) == []
    assert "unstable" not in capfd.readouterr().err


class RoadRecorder:
    """A controller that asks for an identification run and records what it observes."""

    name, preview_samples = "recorder", 0
    identification_request = IdentificationRequest(50, "sine", 5.0, 0.02)

    def __init__(self):
        self.seen = {"id": [], "main": []}
        self.phase = "main"

    def reset(self):
        pass

    def begin_identification(self, seed):
        self.phase = "id"

    def finish_identification(self):
        self.phase = "main"

    def __call__(self, obs):
        self.seen[self.phase].append((obs.road_m, obs.road_rate_mps))
        return 0.0

    def internals(self):
        return {}

    def describe(self):
        return {"name": self.name}


def test_identification_observes_the_road_rate_as_the_main_run_does():
    """Both experiments report the backward difference of the tick heights (0 at the first tick)."""
    ctrl = RoadRecorder()
    sim.simulate(
        RunSpec(vehicle=vehicle("light"), road=RoadSpec("sine"), speed_mps=2.0, duration_s=0.5), controller=ctrl
    )
    for phase in ("id", "main"):
        z, zd = np.array(ctrl.seen[phase]).T
        assert len(z) == 50 and zd[0] == 0.0
        assert np.allclose(zd[1:], np.diff(z) / 0.01, rtol=1e-12, atol=1e-12)


@pytest.fixture(autouse=True)
def _fresh_caches():
    """Every test starts with the process's caches empty: what an earlier test in the
    same worker identified must not be copied or replayed into this one's counts."""
    from quartercar_mj.identification import EXPERIMENTS, IDENTIFIED

    EXPERIMENTS.clear()
    IDENTIFIED.clear()
    yield
    EXPERIMENTS.clear()
    IDENTIFIED.clear()


def _gpc_spec(road="curb", speed=10.0, **fields):
    """A 1 s GPC explicit run of the light car (``fields``: RunSpec's, e.g. the plant)."""
    return RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec(road),
        speed_mps=speed,
        duration_s=1.0,
        controller=ControllerSpec(name="gpc-explicit"),
        **fields,
    )


def _gpc_run(road, speed, **options):
    spec = _gpc_spec(road, speed)
    return sim.simulate(dataclasses.replace(spec, controller=ControllerSpec(name="gpc-explicit", **options)))


def test_integral_of_each_disturbance_is_its_running_integral():
    """The per-step means come from this integral: it must be the heights' integral."""
    from scipy.integrate import cumulative_trapezoid

    t = np.linspace(0.0, 4.0, 400_001)
    for kind in ("sine", "multisine", "white", "none"):
        req = IdentificationRequest(400, kind, 10.0, 0.02)
        want = cumulative_trapezoid(disturbance_road(req, t, 0.01, 5), t, initial=0.0)
        got = disturbance_road(req, t, 0.01, 5, integral=True)
        assert np.max(np.abs(got - want)) < 1e-9, kind


def test_experiment_is_replayed_bit_for_bit():
    """A second run with the same identification settings on another road and speed replays
    the stored experiment; its result equals a run that identifies afresh, to the bit."""
    from quartercar_mj.identification import EXPERIMENTS, IDENTIFIED

    EXPERIMENTS.clear()
    IDENTIFIED.clear()
    _gpc_run("curb", 10.0)
    assert (EXPERIMENTS.misses, EXPERIMENTS.hits) == (1, 0)
    IDENTIFIED.clear()  # else the identified controller is copied and nothing is replayed
    replayed = _gpc_run("sine", 3.0)
    assert (EXPERIMENTS.misses, EXPERIMENTS.hits) == (1, 1)
    EXPERIMENTS.clear()
    IDENTIFIED.clear()
    fresh = _gpc_run("sine", 3.0)
    assert EXPERIMENTS.misses == 1
    for name in fresh.trajectory.names:
        assert np.array_equal(fresh.trajectory[name], replayed.trajectory[name], equal_nan=True), name
    assert fresh.controller_info == replayed.controller_info


def test_identified_controller_is_copied_bit_for_bit():
    """The same built-in controller identified on the same experiment is copied, not fitted
    again (no replay either); the copy runs exactly as a fresh identification would."""
    from quartercar_mj.identification import EXPERIMENTS, IDENTIFIED

    EXPERIMENTS.clear()
    IDENTIFIED.clear()
    _gpc_run("curb", 10.0)
    copied = _gpc_run("sine", 3.0)
    assert (IDENTIFIED.misses, IDENTIFIED.hits) == (1, 1)
    assert (EXPERIMENTS.misses, EXPERIMENTS.hits) == (1, 0)
    EXPERIMENTS.clear()
    IDENTIFIED.clear()
    fresh = _gpc_run("sine", 3.0)
    for name in fresh.trajectory.names:
        assert np.array_equal(fresh.trajectory[name], copied.trajectory[name], equal_nan=True), name
    assert fresh.controller_info == copied.controller_info
    # Another design (its excitation) is not this one: it identifies, replaying nothing.
    _gpc_run("sine", 3.0, id_excitation_N=2000.0)
    assert (IDENTIFIED.misses, IDENTIFIED.hits) == (2, 0)
    EXPERIMENTS.clear()
    IDENTIFIED.clear()


def test_controller_behind_a_link_or_given_as_an_object_is_never_copied():
    """Only a controller named by its spec is copied: a given object's state, or a link's
    (it identifies through the link's delays and losses), is no spec's."""
    from quartercar_mj.identification import IDENTIFIED
    from quartercar_mj.registry import make_controller

    IDENTIFIED.clear()
    spec = _gpc_spec()
    sim.simulate(spec, controller=make_controller(spec.controller, spec.vehicle, spec.control_dt_s))
    sim.simulate(spec, controller=make_controller(spec.controller, spec.vehicle, spec.control_dt_s))
    sim.simulate(dataclasses.replace(spec, latency_ticks=1))
    assert (IDENTIFIED.misses, IDENTIFIED.hits) == (0, 0)
    sim.simulate(spec)
    assert (IDENTIFIED.misses, IDENTIFIED.hits) == (1, 0)
    IDENTIFIED.clear()


def test_experiment_of_a_lagged_actuator_is_its_own():
    """The actuator's lag changes what the experiment measures: a GPC on a lagged actuator
    never takes the data (nor the law) of the unlagged car's experiment."""
    from quartercar_mj.identification import EXPERIMENTS, IDENTIFIED
    from quartercar_mj.spec import PlantOptions

    EXPERIMENTS.clear()
    IDENTIFIED.clear()
    spec = _gpc_spec()
    lagged = dataclasses.replace(spec, plant_options=PlantOptions(actuator_bandwidth_Hz=5.0))
    sim.simulate(spec)
    after = sim.simulate(lagged)
    assert (EXPERIMENTS.misses, IDENTIFIED.misses, IDENTIFIED.hits) == (2, 2, 0)
    EXPERIMENTS.clear()
    IDENTIFIED.clear()
    alone = sim.simulate(lagged)
    assert after.controller_info == alone.controller_info
    EXPERIMENTS.clear()
    IDENTIFIED.clear()


def test_replay_that_commands_other_forces_runs_the_experiment():
    """The key leaves out the controller's excitation; a controller that commands other
    forces than the stored ones does not take the stored data but runs its own."""
    from quartercar_mj.identification import EXPERIMENTS

    EXPERIMENTS.clear()
    _gpc_run("curb", 10.0)
    stronger = _gpc_run("curb", 10.0, id_excitation_N=2000.0)
    assert (EXPERIMENTS.misses, EXPERIMENTS.hits) == (2, 0)
    EXPERIMENTS.clear()
    fresh = _gpc_run("curb", 10.0, id_excitation_N=2000.0)
    assert np.array_equal(fresh.trajectory["force_N"], stronger.trajectory["force_N"])


def test_late_rig_identifies_on_its_own_late_plant():
    """A rig whose real-time target applies the command late (validate-rig's latency run)
    measures other data in its experiment: it never takes the on-time rig's experiment or
    law, so a run's result does not depend on which ran first in the process."""
    from quartercar_mj.identification import EXPERIMENTS, IDENTIFIED
    from quartercar_mj.plants.build import build_plant

    spec = dataclasses.replace(_gpc_spec(plant="rig"), duration_s=0.5)

    def late_run():
        plant = build_plant(spec)
        plant.command_delay_s = 0.0005
        return sim.simulate(spec, plant=plant)

    EXPERIMENTS.clear()
    IDENTIFIED.clear()
    alone = late_run()
    EXPERIMENTS.clear()
    IDENTIFIED.clear()
    sim.simulate(spec)
    after = late_run()
    assert (EXPERIMENTS.hits, IDENTIFIED.hits) == (0, 0)
    assert after.controller_info == alone.controller_info
    EXPERIMENTS.clear()
    IDENTIFIED.clear()


def _experiment(spec, declare=None):
    """(the experiment's entry, the controller's describe()) of one identification of
    ``spec``'s controller; ``declare`` overrides the forces it declares (None: its own)."""
    from quartercar_mj.identification import ExperimentCache, run_identification
    from quartercar_mj.registry import make_controller

    ctrl = make_controller(spec.controller, spec.vehicle, spec.control_dt_s)
    ctrl.reset()
    if declare is not None:
        ctrl.identification_forces = declare
    cache = ExperimentCache()
    run_identification(spec, sim.build_plant(spec), ctrl, ctrl.identification_request, cache)
    ((entry,),) = [list(cache._entries.values())]
    return entry, ctrl.describe()


def _same_entries(a, b):
    fields = [f.name for f in dataclasses.fields(a[0][0])]
    return len(a) == len(b) and all(
        u == v and all(np.array_equal(getattr(oa, f), getattr(ob, f)) for f in fields)
        for (oa, u), (ob, v) in zip(a, b, strict=True)
    )


@pytest.mark.parametrize("name", ["gpc-explicit", "gpc-preview"])
def test_compiled_experiment_is_the_python_experiment_to_the_bit(name):
    """A GPC's excitation is open loop, so its experiment runs with the forces prescribed in
    compiled code and is fed to the controller afterwards: every observation and command,
    and the identified law, equal those of the experiment that calls the controller every
    tick (the Python loop, forced here by declaring no forces)."""
    from quartercar_mj.registry import make_controller

    spec = dataclasses.replace(_gpc_spec(), controller=ControllerSpec(name=name))
    compiled, law = _experiment(spec)
    python, python_law = _experiment(spec, declare=lambda seed, n: None)
    ctrl = make_controller(spec.controller, spec.vehicle, spec.control_dt_s)
    assert len(compiled) == ctrl.identification_request.n_samples
    assert compiled[0][0].preview_m.size == ctrl.preview_samples
    assert _same_entries(compiled, python)
    assert law == python_law


def test_declared_forces_the_controller_does_not_command_are_not_taken():
    """A controller that declares other forces than it commands gets the experiment run
    calling it (the replay of the compiled one fails): the Python experiment's data."""
    spec = _gpc_spec()
    python, python_law = _experiment(spec, declare=lambda seed, n: None)
    wrong, wrong_law = _experiment(spec, declare=lambda seed, n: np.full(n, 100.0))
    assert _same_entries(wrong, python)
    assert wrong_law == python_law


def test_prescribed_forces_drive_the_plant_as_commanded():
    """drive_prescribed: the command is the prescribed force and the actuator gives it
    clipped to the limit (a constant 500 N on the car at rest moves the suspension the
    static deflection F/k_s within the run, and a 1e6 N one is held at the limit)."""
    from quartercar_mj.loop import FORCE, drive_prescribed
    from quartercar_mj.road_sampling import RoadInput

    spec = _gpc_spec()
    plant = sim.build_plant(spec)
    n, sub = 1000, spec.substeps
    zero = lambda t: np.zeros_like(t)  # noqa: E731 (a flat road)
    road = RoadInput.from_function(
        zero, zero, np.zeros(n + 1), n_ticks=n, physics_dt_s=spec.physics_dt_s, control_dt_s=0.01, substeps=sub
    )
    lim = spec.vehicle.actuator_limit_N
    forces = np.r_[np.full(n - 1, 500.0), 1e6]
    plant.reset()
    out = drive_prescribed(plant, road, forces, n_ticks=n, substeps=sub, control_dt_s=0.01, force_limit_N=lim)
    assert np.array_equal(out.command_N, forces)
    assert np.allclose(out.measured[1:-1, FORCE], 500.0) and out.measured[-1, FORCE] == lim
    # At rest under 500 N the suspension spring takes it all (no gravity): 10 s is 14 decay
    # times of the light car's body mode (zeta 0.17 at 1.3 Hz), so the rest is 1e-6 of it.
    defl = out.measured[-2, 0] - out.measured[-2, 3]
    assert defl == pytest.approx(500.0 / spec.vehicle.k_s_Npm, rel=1e-4)
    with pytest.raises(ValueError, match="shape"):
        drive_prescribed(plant, road, forces[:-1], n_ticks=n, substeps=sub, control_dt_s=0.01, force_limit_N=lim)


def test_the_caches_keep_the_most_recently_used_entries():
    """Beyond max_entries the least recently used entry goes (a lookup counts as a use);
    the process's caches keep KEPT_IDENTIFICATIONS entries each."""
    from quartercar_mj.identification import EXPERIMENTS, IDENTIFIED, KEPT_IDENTIFICATIONS, LruCache

    cache = LruCache(2)
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.get("a") == 1  # "b" is now the least recently used
    cache.put("c", 3)
    assert (cache.get("a"), cache.get("b"), cache.get("c")) == (1, None, 3)
    assert EXPERIMENTS.max_entries == IDENTIFIED.max_entries == KEPT_IDENTIFICATIONS
