"""docs/architecture.md's "Where to add things": each recipe, taken from the page, builds and runs.

Reference: the page itself (each recipe is the fenced Python block under its
``<!-- recipe: NAME -->`` marker) and, for each, an independent expectation: the
controller's law as numbers is its call (the compiled and Python loops agree), the road
reaches the loop with its jumps and exact means, the plant is the idealized car up to how
it holds the road over a step.
"""

from __future__ import annotations

import json
import re
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from quartercar_mj import loop, sim
from quartercar_mj.params import vehicle
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

PAGE = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


def recipe(name: str) -> dict:
    """The names the recipe's block defines, executed as a module of its own (registered,
    as dataclasses look their module up)."""
    found = re.search(rf"<!-- recipe: {name} -->\s*```python\n(.*?)```", PAGE.read_text(), re.S)
    assert found, f"no recipe {name!r} in {PAGE}"
    module = types.ModuleType(f"recipe_{name}")
    sys.modules[module.__name__] = module
    exec(compile(found.group(1), f"{PAGE}:recipe:{name}", "exec"), module.__dict__)
    return module.__dict__


def test_the_controller_recipe_runs_compiled_and_as_a_call(monkeypatch):
    ctrl_cls = recipe("controller")["ExtraDamper"]
    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec("curb"), speed_mps=5.0, duration_s=1.5)
    fast = sim.simulate(spec, controller=ctrl_cls())
    with monkeypatch.context() as m:
        m.setattr(loop, "_compiled_parts", lambda *args: None)
        slow = sim.simulate(spec, controller=ctrl_cls())
    assert fast.controller_info == {"name": "extra-damper", "c_Nspm": 500.0}
    assert np.abs(slow.trajectory["force_N"]).max() > 1.0  # it acts
    for name, want in slow.trajectory.columns.items():
        scale = max(float(np.abs(want).max()), 1e-300)
        assert np.abs(fast.trajectory[name] - want).max() <= 1e-11 * scale, name


@pytest.mark.parametrize("tire", ["ideal", "contact"])
def test_the_road_recipe_runs_on_the_car_and_the_contact_tire(tire, monkeypatch):
    road = recipe("road")["PotholeRoad"]()
    monkeypatch.setattr(RoadSpec, "build", lambda self, seed: road)
    spec = RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec("sine"),  # built as the pothole (above)
        speed_mps=5.0,
        duration_s=1.0,
        tire=tire,
        controller=ControllerSpec("lqr"),
    )
    run = sim.simulate(spec)
    traj = run.trajectory
    assert traj["road_m"].min() == -road.depth_m and traj["road_m"][0] == 0.0
    assert np.isfinite(traj["z_s_m"]).all() and np.abs(traj["z_u_m"]).max() > 0.2 * road.depth_m
    json.dumps(road.describe())  # what run.json records
    if tire == "ideal":
        from quartercar_mj.road_sampling import road_input

        sampled = road_input(spec, road, 0)
        assert len(sampled.splits) == 2  # both edges split their physics steps
        assert sampled.z_step_m.min() == pytest.approx(-road.depth_m)


def test_the_plant_recipe_is_the_idealized_car_but_for_the_held_road():
    plant_cls = recipe("plant")["HeldRoadCar"]
    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec("sine"), speed_mps=1.0, duration_s=2.0)
    held = sim.simulate(spec, plant=plant_cls(spec.vehicle, spec.physics_dt_s))
    ideal = sim.simulate(spec)
    assert held.trajectory.names == ideal.trajectory.names
    for name in ("z_s_m", "z_u_m", "tire_force_N"):
        want = ideal.trajectory[name]
        # Holding the road's mean and rate drops only its curvature over a step (h^2 terms).
        assert np.abs(held.trajectory[name] - want).max() <= 1e-2 * np.abs(want).max(), name
