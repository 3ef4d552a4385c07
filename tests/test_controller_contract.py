"""The Controller contract (quartercar_mj.controllers.base): required members, stated defaults.

Reference: the base class's documented defaults; a duck-typed object with only the required
members runs as a subclass with those defaults would.
"""

from __future__ import annotations

import numpy as np
import pytest

from quartercar_mj import sim
from quartercar_mj.controllers import GPC, LQG, LQR, Controller, Passive, VelocityFeedback, conform
from quartercar_mj.controllers.base import REQUIRED
from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.registry import FACTORIES, as_controller, make_controller
from quartercar_mj.rig.cases import OneTickLate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

SPEC = RunSpec(vehicle=vehicle("light"), road=RoadSpec("sine"), speed_mps=3.0, duration_s=0.3)


class Minimal:
    """Only the required members: a name and a law."""

    name = "minimal"

    def __call__(self, obs) -> float:
        return -100.0 * obs.zd_s_mps


class Sub(Controller):
    name = "sub"

    def __call__(self, obs) -> float:
        return -100.0 * obs.zd_s_mps


def test_required_members_are_name_and_call():
    assert REQUIRED == ("name", "__call__")
    with pytest.raises(TypeError):
        Controller()  # __call__ is abstract


def test_defaults_are_the_documented_ones():
    c = Sub()
    assert c.preview_samples == 0 and c.identification_request is None
    assert c.reset() is None and c.internals() == {} and c.describe() == {"name": "sub"}
    assert c.linear_law() is None
    assert c.begin_identification(3) is None and c.finish_identification() is None


@pytest.mark.parametrize("name", list(FACTORIES))
def test_builtin_controllers_derive_from_the_base(name):
    ctrl = make_controller(ControllerSpec(name), vehicle("light"), 0.01)
    assert isinstance(ctrl, (Passive, LQR, GPC, LQG, VelocityFeedback)) and isinstance(ctrl, Controller)
    assert conform(ctrl) is ctrl


def test_a_duck_typed_controller_gets_the_defaults_and_runs_as_a_subclass():
    wrapped = conform(Minimal())
    assert isinstance(wrapped, Controller) and wrapped.name == "minimal"
    assert wrapped.preview_samples == 0 and wrapped.identification_request is None and wrapped.linear_law() is None
    duck, sub = sim.simulate(SPEC, controller=Minimal()), sim.simulate(SPEC, controller=Sub())
    assert duck.controller_info == {"name": "minimal"}
    for name, col in sub.trajectory.columns.items():
        np.testing.assert_array_equal(duck.trajectory[name], col, err_msg=name)


def test_a_duck_typed_controller_keeps_its_own_members():
    class Full(Minimal):
        preview_samples = 2

        def internals(self):
            return {"x": 1.0}

        def describe(self):
            return {"name": self.name, "gain": 100.0}

    inner = Full()
    wrapped = conform(inner)
    assert wrapped.preview_samples == 2 and wrapped.internals() == {"x": 1.0}
    inner.preview_samples = 3  # attributes are read live
    assert wrapped.preview_samples == 3
    run = sim.simulate(SPEC, controller=Full())
    assert run.controller_info == {"name": "minimal", "gain": 100.0}
    assert (run.trajectory["ctrl.x"] == 1.0).all()


def test_an_object_without_the_required_members_is_refused_by_name():
    with pytest.raises(TypeError, match="lacks name"):
        conform(lambda obs: 0.0)
    with pytest.raises(InputError, match=r"missing name, __call__; required: name, __call__"):
        as_controller(object(), "controller x")


def test_the_one_tick_late_wrapper_forwards_the_contract():
    inner = make_controller(ControllerSpec("gpc-preview"), vehicle("light"), 0.01)
    late = OneTickLate(inner)
    assert late.name == inner.name and late.preview_samples == inner.preview_samples > 0
    assert late.identification_request is inner.identification_request
    assert late.linear_law() is None
    assert late.describe()["extra_latency_ticks"] == 1
