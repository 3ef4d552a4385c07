"""The compiled loop (quartercar_mj.compiled) is the Python loop, evaluated without Python.

Reference: :func:`quartercar_mj.loop.drive` with ``compiled=False``, which calls each
controller object from Python every tick. Both step the same MuJoCo model through the
same library, so a passive run (no arithmetic in the law) is bit-identical and a closed
loop agrees to rounding: the law's dot products are summed in another order.
"""

from __future__ import annotations

import numpy as np
import pytest

from quartercar_mj import compiled, loop, sim
from quartercar_mj.controllers import LinearLaw, conform
from quartercar_mj.controllers.base import OBSERVED
from quartercar_mj.errors import UnstableRunError
from quartercar_mj.params import vehicle
from quartercar_mj.registry import make_controller
from quartercar_mj.rig.cases import OneTickLate
from quartercar_mj.spec import ControllerSpec, PlantOptions, RoadSpec, RunSpec

pytestmark = pytest.mark.skipif(not compiled.available(), reason="Numba is not installed")

# Relative to each column's peak: rounding of a law summed in another order.
ROUNDING = 1e-11


def python_loop(monkeypatch):
    """Make every run in this test take the Python loop."""
    monkeypatch.setattr(loop, "_compiled_parts", lambda *args: None)


def both(spec: RunSpec, monkeypatch):
    fast = sim.simulate(spec)
    with monkeypatch.context() as m:
        python_loop(m)
        slow = sim.simulate(spec)
    return fast.trajectory.columns, slow.trajectory.columns


@pytest.mark.parametrize(
    "ctrl",
    [
        ControllerSpec("lqr"),
        ControllerSpec("lqr", state_convention="relative"),
        ControllerSpec("lqr-preview"),
        ControllerSpec("gpc-implicit"),
        ControllerSpec("gpc-explicit"),
        ControllerSpec("gpc-preview"),
        ControllerSpec("gpc-implicit", gpc_tire_sensor="deflection"),
        ControllerSpec("gpc-explicit", gpc_tire_sensor="deflection"),
    ],
    ids=lambda c: f"{c.name}-{c.state_convention}" + ("-deflection" if c.gpc_tire_sensor == "deflection" else ""),
)
@pytest.mark.parametrize("veh", ["light", "heavy"])
@pytest.mark.parametrize("road", ["sine", "curb"])
def test_closed_loop_matches_python_loop(ctrl, veh, road, monkeypatch):
    """Every column (internals included) within rounding; the curb's jump ticks go back to
    Python mid-run, and its level ticks run as one MuJoCo call."""
    spec = RunSpec(vehicle=vehicle(veh), road=RoadSpec(road), speed_mps=13.0, duration_s=3.0, controller=ctrl)
    fast, slow = both(spec, monkeypatch)
    assert fast.keys() == slow.keys()
    assert np.abs(slow["force_N"]).max() > 0.01 * spec.vehicle.actuator_limit_N  # the loop is closed
    for name, want in slow.items():
        scale = max(float(np.abs(want).max()), 1e-300)
        assert np.abs(fast[name] - want).max() <= ROUNDING * scale, name


@pytest.mark.parametrize("road", ["sine", "curb", "perryman3"])
def test_passive_is_bit_identical(road, monkeypatch):
    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec(road), speed_mps=17.0, duration_s=2.0)
    fast, slow = both(spec, monkeypatch)
    for name, want in slow.items():
        np.testing.assert_array_equal(fast[name], want, err_msg=name)


def test_saturated_gpc_feeds_its_clipped_force_back(monkeypatch):
    """A low actuator limit: the GPC law's force lags hold the clipped force, as its own
    history does."""
    veh = vehicle("light", actuator_limit_N=300.0)
    spec = RunSpec(
        vehicle=veh, road=RoadSpec("sine"), speed_mps=3.0, duration_s=2.0, controller=ControllerSpec("gpc-explicit")
    )
    fast, slow = both(spec, monkeypatch)
    assert np.mean(np.abs(slow["force_cmd_N"]) > 300.0) > 0.2  # really saturated
    for name in ("force_N", "force_cmd_N", "z_s_m", "zdd_s_mps2"):
        scale = float(np.abs(slow[name]).max())
        assert np.abs(fast[name] - slow[name]).max() <= ROUNDING * scale, name


def test_lqr_law_is_its_call():
    """The numbers of LinearLaw give the controller's own force for any observation."""
    from quartercar_mj.controllers import Observation

    rng = np.random.default_rng(5)
    for convention in ("absolute", "relative"):
        ctrl = make_controller(ControllerSpec("lqr-preview", state_convention=convention), vehicle("light"), 0.01)
        law = ctrl.linear_law()
        for _ in range(5):
            o = rng.normal(size=len(OBSERVED))
            preview = rng.normal(size=ctrl.preview_samples)
            obs = Observation(0.0, *o, preview_m=preview, speed_mps=10.0)
            want = ctrl(obs)
            got = law.taps[0] @ o + law.feedforward_taps @ o + law.preview @ preview
            assert got == pytest.approx(want, rel=1e-12, abs=1e-9)
            assert law.feedforward_taps @ o + law.preview @ preview == pytest.approx(
                ctrl.internals()["feedforward_N"], rel=1e-12, abs=1e-9
            )


def test_gpc_offers_no_law_before_identification_or_with_a_reidentification():
    veh = vehicle("light")
    assert make_controller(ControllerSpec("gpc-implicit"), veh, 0.01).linear_law() is None
    spec = RunSpec(
        vehicle=veh,
        road=RoadSpec("sine"),
        speed_mps=5.0,
        duration_s=7.0,
        controller=ControllerSpec("gpc-implicit", reidentify_at_s=(2.0,)),
    )
    result = sim.simulate(spec)  # the Python loop: the re-identification switches laws mid-run
    assert len(result.controller_info["identifications"]) == 2
    assert set(result.trajectory["ctrl.laws"]) == {1.0, 2.0}


def test_a_delayed_controller_is_not_compiled():
    """The rig's one-tick-late wrapper changes the law: it offers none of its own."""
    inner = make_controller(ControllerSpec("lqr"), vehicle("light"), 0.01)
    assert inner.linear_law() is not None
    assert OneTickLate(inner).linear_law() is None


class Law:
    """A controller given only by its linear law (and a Python call that must not run)."""

    name, preview_samples = "law", 0

    def __init__(self, law: LinearLaw) -> None:
        self.law = law

    def reset(self) -> None:
        pass

    def __call__(self, obs):
        raise AssertionError("the compiled loop should not call the controller")

    def internals(self):
        return {}

    def describe(self):
        return {"name": self.name}

    def linear_law(self):
        return self.law


def taps_on(name: str, gain: float) -> np.ndarray:
    taps = np.zeros((1, len(OBSERVED)))
    taps[0, OBSERVED.index(name)] = gain
    return taps


def test_a_diverging_run_stops_with_its_time():
    """Positive velocity feedback with no limit pumps energy in until the state passes
    the divergence limit: the same error as the Python loop's, not a reset run."""
    v = vehicle("light", actuator_limit_N=1e12)
    spec = RunSpec(vehicle=v, road=RoadSpec("curb"), speed_mps=10.0, duration_s=12.0)
    ctrl = Law(LinearLaw(taps_on("zd_s_mps", 1e6), np.zeros(0), np.zeros(len(OBSERVED)), np.zeros(0)))
    with pytest.raises(UnstableRunError, match=r"diverged at t=|unstable state"):
        sim.simulate(spec, controller=ctrl)


def test_a_non_finite_force_names_the_controller():
    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec("curb"), speed_mps=10.0, duration_s=1.0)
    ctrl = Law(LinearLaw(taps_on("road_rate_mps", 1e308), np.zeros(0), np.zeros(len(OBSERVED)), np.zeros(0)))
    with pytest.raises(UnstableRunError, match=r"controller 'law' returned a non-finite force at t=0\.\d+ s"):
        sim.simulate(spec, controller=ctrl)


def test_law_shapes_are_checked():
    from quartercar_mj.controllers import DesignError

    n = len(OBSERVED)
    with pytest.raises(DesignError, match="taps has shape"):
        LinearLaw(np.zeros((1, n + 1)), np.zeros(0), np.zeros(n), np.zeros(0))
    with pytest.raises(DesignError, match="not finite"):
        LinearLaw(np.full((1, n), np.nan), np.zeros(0), np.zeros(n), np.zeros(0))
    with pytest.raises(DesignError, match="at least the current tick"):
        LinearLaw(np.zeros((0, n)), np.zeros(0), np.zeros(n), np.zeros(0))


# -- the compiled loop's preconditions, asserted where drive() takes it -------------------

PRE_SPEC = RunSpec(vehicle=vehicle("light"), road=RoadSpec("sine"), speed_mps=3.0, duration_s=0.1)


def pre_drive(plant, ctrl=None, n_preview=0, road=None, compiled=True):
    from quartercar_mj.controllers import Passive
    from quartercar_mj.road_sampling import road_input

    road = road if road is not None else road_input(PRE_SPEC, PRE_SPEC.road.build(0), n_preview)
    return loop.drive(
        plant,
        ctrl if ctrl is not None else Passive(),
        road,
        n_ticks=PRE_SPEC.n_ticks,
        substeps=PRE_SPEC.substeps,
        control_dt_s=PRE_SPEC.control_dt_s,
        speed_mps=PRE_SPEC.speed_mps,
        force_limit_N=PRE_SPEC.vehicle.actuator_limit_N,
        n_preview=n_preview,
        compiled=compiled,
    )


def ideal_as(cls):
    """The spec's idealized plant, as an instance of the subclass ``cls``."""
    from quartercar_mj.plants.build import build_plant

    p = build_plant(PRE_SPEC)
    plant = cls(model=p.model, data=p.data, spec=p.spec, vehicle=p.vehicle)
    plant.reset()
    return plant


def broken_plants():
    from quartercar_mj.plants.ideal import IdealPlant

    class AfterTick(IdealPlant):
        def after_tick(self):
            pass

    class HeldRoad(IdealPlant):
        integrates_road = False

    class EightReadings(IdealPlant):
        n_record = 8

        def measure(self):
            return np.append(super().measure(), 0.0)

    class SwappedSensors(IdealPlant):
        def compiled_io(self):
            io = super().compiled_io()
            import dataclasses

            return dataclasses.replace(io, sensor_index=io.sensor_index[[1, 0, 2, 3, 4, 5, 6]])

    class SixSensors(IdealPlant):
        def compiled_io(self):
            io = super().compiled_io()
            import dataclasses

            return dataclasses.replace(io, sensor_index=io.sensor_index[:6])

    class FarSensor(IdealPlant):
        def compiled_io(self):
            io = super().compiled_io()
            import dataclasses

            return dataclasses.replace(io, sensor_index=io.sensor_index + self.model.nsensordata)

    class NoActuator(IdealPlant):
        def compiled_io(self):
            import dataclasses

            return dataclasses.replace(super().compiled_io(), actuator=self.model.nu)

    class ForceAlsoApplied(IdealPlant):
        def set_force(self, force_N):
            super().set_force(force_N)
            self.data.qfrc_applied[0] += force_N

    class ScaledForce(IdealPlant):
        def set_force(self, force_N):
            super().set_force(0.5 * force_N)

    class NoSlide(IdealPlant):
        def compiled_io(self):
            import dataclasses

            return dataclasses.replace(super().compiled_io(), road_qpos=self.model.nq)

    class NoProgram(IdealPlant):
        def road_program(self, *args):
            return None

    class OtherEntry(IdealPlant):
        def road_program(self, *args):
            from quartercar_mj.plants.base import RoadProgram

            prog = super().road_program(*args)
            (q, _), v, f = prog.targets
            return RoadProgram(((q, (self._road_qpos + 1) % self.model.nq), v, f), prog.values)

    class ForceOnALine(IdealPlant):
        def road_program(self, *args):
            from quartercar_mj.plants.base import RoadProgram

            prog = super().road_program(*args)
            q, v, f = prog.values
            return RoadProgram(prog.targets, (q, v, f + 1.0))

    return [
        (AfterTick, "overrides after_tick"),
        (HeldRoad, "integrate its road"),
        (EightReadings, "n_record=8"),
        (SwappedSensors, "measure\\(\\) is not the sensor entries"),
        (SixSensors, "shape \\(6,\\)"),
        (FarSensor, "leaves data.sensordata"),
        (NoActuator, "actuator .* is not an entry of data.ctrl"),
        (ForceAlsoApplied, "set_force\\(\\) writes more than"),
        (ScaledForce, "set_force\\(\\) writes more than"),
        (NoSlide, "road slide .* is not in the model"),
        (NoProgram, "offers no road_program"),
        (OtherEntry, "writes other entries than the road slide"),
        (ForceOnALine, "applies a force on a straight road"),
    ]


@pytest.mark.parametrize(("cls", "needle"), broken_plants(), ids=lambda v: getattr(v, "__name__", ""))
def test_each_broken_precondition_is_a_clear_internal_error(cls, needle):
    plant = ideal_as(cls)
    with pytest.raises(loop.CompiledPathError, match=f"plant {cls.__name__} offers compiled_io\\(\\) but .*{needle}"):
        pre_drive(plant)


def test_the_preconditions_leave_the_plant_as_it_was():
    """The probes of measure() and set_force() restore the data: the run is the Python loop's."""
    from quartercar_mj.plants.ideal import IdealPlant

    fast = pre_drive(ideal_as(IdealPlant))
    slow = pre_drive(ideal_as(IdealPlant), compiled=False)
    np.testing.assert_array_equal(fast.measured, slow.measured)


def test_a_law_previewing_another_length_than_the_run_is_an_internal_error():
    from quartercar_mj.plants.ideal import IdealPlant

    n = len(OBSERVED)
    ctrl = Law(LinearLaw(np.zeros((1, n)), np.zeros(0), np.zeros(n), np.zeros(3)))
    with pytest.raises(loop.CompiledPathError, match="preview has 3 gains, the run previews 0"):
        pre_drive(ideal_as(IdealPlant), ctrl)


def test_a_road_shorter_than_the_run_is_an_internal_error():
    import dataclasses

    from quartercar_mj.plants.ideal import IdealPlant
    from quartercar_mj.road_sampling import road_input

    road = road_input(PRE_SPEC, PRE_SPEC.road.build(0), 0)
    short = dataclasses.replace(road, z_tick_m=road.z_tick_m[:5])
    with pytest.raises(loop.CompiledPathError, match="road covers 5 ticks"):
        pre_drive(ideal_as(IdealPlant), road=short)


# -- instability: one condition, one message, on both loops ------------------------------


class Pumping(Law):
    """Positive chassis-velocity feedback, as a law and as a call (both loops run it)."""

    GAIN = 1e6

    def __init__(self) -> None:
        super().__init__(LinearLaw(taps_on("zd_s_mps", self.GAIN), np.zeros(0), np.zeros(len(OBSERVED)), np.zeros(0)))

    def __call__(self, obs):
        return self.GAIN * obs.zd_s_mps


@pytest.mark.parametrize(
    ("spec", "ctrl", "needle"),
    [
        # Positive velocity feedback with no limit: the heights run past the divergence limit.
        (
            RunSpec(
                vehicle=vehicle("light", actuator_limit_N=1e12), road=RoadSpec("curb"), speed_mps=10.0, duration_s=12.0
            ),
            lambda: Pumping(),
            r"^(run diverged at t=\d+\.\d{3} s \(z_s=.* m, z_u=.* m\)|MuJoCo reported an unstable state)",
        ),
        # A 1e-9 kg chassis: MuJoCo's own instability warning, named at the tick it shows.
        (
            RunSpec(
                vehicle=vehicle("light", sprung_mass_kg=1e-9), road=RoadSpec("sine"), speed_mps=2.0, duration_s=0.5
            ),
            lambda: None,
            r"^MuJoCo reported an unstable state \(mjWARN_BAD\w+\) at t=\d+\.\d{3} s$",
        ),
    ],
    ids=["diverged", "mujoco-warning"],
)
def test_both_loops_detect_an_instability_alike(spec, ctrl, needle, monkeypatch):
    """The same condition stops both loops at the same tick with the same message."""
    with pytest.raises(UnstableRunError) as fast:
        sim.simulate(spec, controller=ctrl())
    with monkeypatch.context() as m:
        python_loop(m)
        with pytest.raises(UnstableRunError) as slow:
            sim.simulate(spec, controller=ctrl())
    assert str(fast.value) == str(slow.value)
    assert __import__("re").match(needle, str(fast.value)), str(fast.value)


class _Commands:
    """Commands given forces, one a tick, whatever it observes."""

    name, preview_samples = "commands", 0

    def __init__(self, forces):
        self.forces, self.k = forces, 0

    def __call__(self, obs):
        self.k += 1
        return float(self.forces[self.k - 1])


@pytest.mark.parametrize(
    "fields",
    [{}, {"bump_stop": True}, {"plant_options": PlantOptions(actuator_bandwidth_Hz=5.0)}],
    ids=["plain", "bump-stop", "actuator-lag"],
)
@pytest.mark.parametrize("road", ["perryman3", "curb"])
def test_first_step_from_the_observation_is_mj_step(fields, road):
    """The compiled tick takes its first physics step as mj_step's own sequence with the
    observation's position and velocity stages (mj_forwardSkip, mj_RungeKutta): with the
    same prescribed forces (no law arithmetic to round), it is the Python loop's mj_step to
    the bit, with the bump stop's constraint and the actuator's activation state too."""
    from quartercar_mj.road_sampling import road_input

    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec(road), speed_mps=11.0, duration_s=2.0, **fields)
    plant = sim.build_plant(spec)
    n, sub = spec.n_ticks, spec.substeps
    road_in = road_input(spec, spec.road.build(spec.seed), 0)
    forces = 3000.0 * np.random.default_rng(7).standard_normal(n)
    kw = dict(n_ticks=n, substeps=sub, control_dt_s=spec.control_dt_s, force_limit_N=spec.vehicle.actuator_limit_N)
    plant.reset()
    fast = loop.drive_prescribed(plant, road_in, forces, **kw)
    state_fast = np.r_[plant.data.qpos, plant.data.qvel, plant.data.act, plant.data.time]
    plant.reset()
    slow = loop.drive(plant, conform(_Commands(forces)), road_in, speed_mps=spec.speed_mps, compiled=False, **kw)
    state_slow = np.r_[plant.data.qpos, plant.data.qvel, plant.data.act, plant.data.time]
    assert np.abs(slow.measured[:, loop.FORCE]).max() > 1000.0
    np.testing.assert_array_equal(fast.measured, slow.measured)
    np.testing.assert_array_equal(fast.command_N, slow.command_N)
    np.testing.assert_array_equal(state_fast, state_slow)
