"""Scene geometry read from a run: sizes from the compiled MJCF, the drawn road profile."""

from __future__ import annotations

import numpy as np
import pytest

from quartercar_mj import params
from quartercar_mj.sim import simulate
from quartercar_mj.spec import RoadSpec, RunSpec
from quartercar_mj.viz.scene import car_geometry, controller_columns, road_mesh, road_profile, signal_entity


def test_geometry_read_from_model():
    """Heavy vehicle: wheel radius 0.55 m (params), applied to the MJCF by name."""
    spec = RunSpec(vehicle=params.vehicle("heavy"), road=RoadSpec("curb"), duration_s=0.1)
    result = simulate(spec)
    geom = car_geometry(result.model_xml, 0.0)
    assert geom.wheel_radius_m == pytest.approx(0.55)
    assert geom.hub_rest_z_m == pytest.approx(0.55)
    assert geom.chassis_rest_z_m > geom.hub_rest_z_m + geom.wheel_radius_m


def test_curb_profile_keeps_the_step():
    """The drawn curb rises by its height within one drawing step at rise_at_m (roads.CurbRoad)."""
    road = RoadSpec("curb").build(0)
    x, z = road_profile(road, -2.0, 60.0)
    assert len(x) < 20  # flat stretches are reduced to their corners
    up = np.flatnonzero(np.diff(z) > 0)[0]
    assert x[up] <= road.rise_at_m <= x[up + 1] and x[up + 1] - x[up] < 0.05
    assert z[up + 1] - z[up] == pytest.approx(road.height_step_m)
    down = np.flatnonzero(np.diff(z) < 0)[0]
    assert x[down] <= road.drop_at_m <= x[down + 1]


def test_road_mesh_covers_the_profile():
    x = np.array([0.0, 1.0, 1.02, 3.0])
    z = np.array([0.0, 0.0, 0.1, 0.1])
    verts, tris = road_mesh(x, z)
    assert verts.shape == (12, 3) and tris.shape == (12, 3) and tris.max() == 11
    top = verts[::3]
    np.testing.assert_array_equal(top[:, 0], x)
    np.testing.assert_array_equal(top[:, 2], z)


@pytest.mark.parametrize(
    "column,entity",
    [
        ("z_s_m", "/signals/heights/z_s_m"),
        ("force_cmd_N", "/signals/forces/force_cmd_N"),
        ("ctrl.feedforward_N", "/signals/ctrl/feedforward_N"),
        ("contact_patch_m", "/signals/other/contact_patch_m"),
    ],
)
def test_signal_entities(column, entity):
    assert signal_entity(column) == entity


def test_controller_columns_split_forces_from_other_internals():
    names = ["t_s", "force_cmd_N", "force_N", "tire_force_N", "ctrl.feedforward_N", "ctrl.phase", "ctrl.laws"]
    forces, others = controller_columns(names)
    assert forces == ["force_cmd_N", "force_N", "ctrl.feedforward_N"]
    assert others == ["ctrl.phase", "ctrl.laws"]
    assert controller_columns(["t_s", "force_cmd_N", "force_N"]) == ([], [])
