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
from quartercar_mj.controllers import LinearLaw
from quartercar_mj.controllers.base import OBSERVED
from quartercar_mj.errors import UnstableRunError
from quartercar_mj.params import vehicle
from quartercar_mj.registry import make_controller
from quartercar_mj.rig.cases import OneTickLate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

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
    ],
    ids=lambda c: f"{c.name}-{c.state_convention}",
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
