"""The road a run samples (road_sampling.road_input), kept per process and copied to each run."""

import dataclasses

import numpy as np
import pytest

from quartercar_mj import road_sampling
from quartercar_mj.params import vehicle
from quartercar_mj.road_sampling import road_input
from quartercar_mj.roads import SineRoad, make_road
from quartercar_mj.spec import RoadSpec, RunSpec

SPEC = RunSpec(vehicle=vehicle("light"), road=RoadSpec("curb"), speed_mps=5.0, duration_s=0.5)
ARRAYS = ("z_step_m", "zd_step_mps", "zdd_step_mps2", "z_tick_m", "zd_tick_mps", "one_line")


def same(a, b) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ARRAYS) and a.splits == b.splits


@pytest.fixture(autouse=True)
def nothing_kept():
    road_sampling._SAMPLED.clear()
    yield
    road_sampling._SAMPLED.clear()


@pytest.mark.parametrize("road", [make_road("curb"), make_road("sine"), make_road("perryman3", seed=4)])
def test_a_kept_road_is_the_sampled_one_and_each_run_gets_its_own_arrays(road):
    """The second run of a road, timing and preview gets what sampling it gives, to the bit,
    in arrays of its own: writing one run's (its trajectory's road_m is a view) leaves the next's."""
    first = road_input(SPEC, road, 3)
    second = road_input(SPEC, road, 3)
    assert len(road_sampling._SAMPLED) == 1
    assert same(second, road_sampling._sampled(SPEC, road, 3))
    for f in ARRAYS:
        assert not np.shares_memory(getattr(first, f), getattr(second, f))
    first.z_tick_m[:] = 1.0
    first.splits.clear()
    assert same(road_input(SPEC, road, 3), second)


def test_a_kept_road_is_keyed_by_everything_it_samples():
    """Another preview, speed, control period, road parameter or seed samples again."""
    curb, sine = make_road("curb"), make_road("sine")
    base = road_input(SPEC, curb, 0)
    others = [
        (SPEC, curb, 5),
        (dataclasses.replace(SPEC, speed_mps=6.0), curb, 0),
        (dataclasses.replace(SPEC, control_dt_s=0.005, physics_dt_s=None), curb, 0),
        (dataclasses.replace(SPEC, duration_s=0.6), curb, 0),
        (SPEC, dataclasses.replace(curb, rise_at_m=1.5), 0),
        (SPEC, sine, 0),
        (SPEC, SineRoad(amplitude_m=0.1), 0),
        (SPEC, make_road("perryman3", seed=1), 0),
        (SPEC, make_road("perryman3", seed=2), 0),
    ]
    for spec, road, n_prev in others:
        got = road_input(spec, road, n_prev)
        assert same(got, road_sampling._sampled(spec, road, n_prev))
        assert not same(got, base)
    assert len(road_sampling._SAMPLED) == min(1 + len(others), road_sampling.ROAD_INPUTS_KEPT)


def test_a_users_road_and_a_csv_profile_are_sampled_every_time(tmp_path):
    """A road object of the user's may change between runs, and a CSV profile's arrays are no
    key: neither is kept, and the changed road is what the next run samples."""

    class Ramp:
        name, jumps, length_m = "ramp", (), float("inf")

        def __init__(self):
            self.slope = 0.01

        def height_m(self, x):
            return self.slope * np.asarray(x, float)

        def integral_m2(self, x):
            return 0.5 * self.slope * np.asarray(x, float) ** 2

    ramp = Ramp()
    before = road_input(SPEC, ramp, 0)
    ramp.slope = 0.02
    after = road_input(SPEC, ramp, 0)
    np.testing.assert_allclose(after.z_tick_m, 2 * before.z_tick_m, rtol=1e-12)
    p = tmp_path / "road.csv"
    p.write_text("0,0\n100,1\n")
    road_input(SPEC, make_road("csv", csv_path=p), 0)
    assert not road_sampling._SAMPLED
