"""Run, road and controller specs refuse bad values with an InputError (quartercar_mj.spec).

Property-based: any value of a wrong type or range in any field either builds a valid
spec or raises :class:`InputError`, never another exception (the CLI and the sweep
loader turn InputError into one line and exit status 2).
"""

import dataclasses
import hashlib
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quartercar_mj import linear
from quartercar_mj.controllers import GPC, DesignError, IdentificationRequest
from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.spec import ROAD_TIMING, ControllerSpec, RoadSpec, RunSpec

# Refused as bad input by the simulator (InputError) or by the control law itself (DesignError).
BAD_INPUT = (InputError, DesignError)

ANYTHING = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-10, 10),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.lists(st.floats(-5, 5), max_size=4),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
)


def builds_or_refuses(make) -> None:
    try:
        make()
    except BAD_INPUT:
        pass


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(ControllerSpec)])
@settings(max_examples=40, deadline=None, derandomize=True)
@given(value=ANYTHING)
def test_controller_spec_fields(field, value):
    builds_or_refuses(
        lambda: ControllerSpec(name="lqr", **{field: value}) if field != "name" else ControllerSpec(name=value)
    )


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(RoadSpec)])
@settings(max_examples=40, deadline=None, derandomize=True)
@given(value=ANYTHING)
def test_road_spec_fields(field, value):
    base = {"kind": "csv" if field == "csv_path" else "perryman3" if field == "iso_class" else "sine"}
    builds_or_refuses(lambda: RoadSpec(**{**base, field: value}).build(0))


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(RunSpec)])
@settings(max_examples=40, deadline=None, derandomize=True)
@given(value=ANYTHING)
def test_run_spec_fields(field, value):
    builds_or_refuses(lambda: RunSpec(**{"vehicle": vehicle("light"), field: value}))


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda: ControllerSpec(name="lqr", q_diag=1.0), "q_diag=1.0 must be a sequence"),
        (lambda: RoadSpec("csv", csv_path=3), "csv_path=3 must be a path"),
        (lambda: RunSpec(vehicle="light"), "vehicle='light' must be a Vehicle"),
        (lambda: RunSpec(vehicle=vehicle("light"), road="curb"), "road='curb' must be a RoadSpec"),
        (lambda: RunSpec(vehicle=vehicle("light"), controller="lqr"), "controller='lqr' must be a ControllerSpec"),
        (lambda: linear.discrete(vehicle("light"), 0.0), "dt_s=0.0"),
        (lambda: IdentificationRequest(400, "sin", 10.0, 0.02), "unknown identification disturbance 'sin'"),
        (
            lambda: GPC(
                np.eye(3),
                1.0,
                "implicit",
                6,
                20,
                IdentificationRequest(400, "sine", 10.0, 0.02),
                10.0,
                1e4,
                reidentify_at_s=2.0,
            ),
            "reidentify_at_s=2.0 must be a sequence",
        ),
        (
            lambda: GPC(np.eye(3), 1.0, "implicit", 6, 20, IdentificationRequest(400, "sine", 10.0, 0.02), "a", 1e4),
            "id_excitation_N='a'",
        ),
        (
            lambda: GPC("big", 1.0, "implicit", 6, 20, IdentificationRequest(400, "sine", 10.0, 0.02), 10.0, 1e4),
            "weight Q='big' is not a numeric array",
        ),
    ],
)
def test_wrong_types_name_the_value(make, needle):
    with pytest.raises(BAD_INPUT) as exc:
        make()
    assert needle in str(exc.value)


def test_key_follows_the_road_csv_contents(tmp_path):
    """Editing a road CSV in place makes a new key (a resumed study must rerun its cases)."""
    p = tmp_path / "road.csv"
    p.write_text("0,0\n10,0.05\n20,0\n")
    spec = RunSpec(vehicle=vehicle("light"), road=RoadSpec("csv", csv_path=str(p)), speed_mps=1.0, duration_s=1.0)
    before = spec.key()
    assert spec.key() == before
    p.write_text("0,0\n10,0.30\n20,0\n")
    assert spec.key() != before
    assert spec.input_digests() == {"road.csv_path": hashlib.sha256(p.read_bytes()).hexdigest()}


def test_key_of_a_spec_without_input_files_is_the_hash_of_spec_and_road_timing():
    """The key hashes the spec and the loop's road timing: a store made under another
    timing (the road held at each step's start) has no key in common with this one."""
    spec = RunSpec(vehicle=vehicle("light"))
    assert spec.input_digests() == {}
    payload = {"spec": spec.to_dict(), "road_timing": ROAD_TIMING}
    assert spec.key() == hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()
    before = hashlib.sha256(json.dumps(spec.to_dict(), sort_keys=True, default=str).encode()).hexdigest()
    assert spec.key() != before


def test_default_physics_step_per_plant():
    """The spec holds the number: on the idealized car 5 ms or 2.5 ms (the next test), 1 ms
    on the contact tires and the rig."""
    light = vehicle("light")
    assert RunSpec(vehicle=light).physics_dt_s == 5e-3 and RunSpec(vehicle=light).substeps == 2
    assert RunSpec(vehicle=light, road=RoadSpec("sine"), speed_mps=20.0).substeps == 4
    assert RunSpec(vehicle=light, tire="contact").physics_dt_s == 1e-3
    assert RunSpec(vehicle=light, plant="rig").physics_dt_s == 1e-3
    assert RunSpec(vehicle=light, physics_dt_s=1e-3).to_dict()["physics_dt_s"] == 1e-3


@pytest.mark.parametrize(
    "road,speed,overrides,control_dt,want",
    [
        ("curb", 40.0, {}, 0.01, 5e-3),  # level between jumps placed at their true times
        ("perryman3", 40.0, {}, 0.01, 5e-3),
        ("perryman3", 41.0, {}, 0.01, 2.5e-3),  # beyond the speeds measured
        ("sine", 10.0, {}, 0.01, 5e-3),  # 10 Hz
        ("sine", 10.5, {}, 0.01, 2.5e-3),
        ("csv", 1.0, {}, 0.01, 2.5e-3),  # the user's profile: content unknown
        ("curb", 10.0, {"k_u_Npm": 4e5}, 0.01, 2.5e-3),  # wheel hop 0.61 rad per 5 ms step
        ("curb", 10.0, {}, 0.0025, 2.5e-3),  # 5 ms does not divide the control period
        ("curb", 10.0, {}, 0.015, 5e-3),
    ],
)
def test_idealized_car_step_follows_the_measured_bound(road, speed, overrides, control_dt, want, tmp_path):
    """:func:`ideal_physics_dt_s`: 5 ms only inside what tests/test_continuous_time.py measured."""
    csv = tmp_path / "road.csv"
    csv.write_text("0,0\n1000,0\n")
    spec = RunSpec(
        vehicle=vehicle("light", **overrides),
        road=RoadSpec(road, csv_path=str(csv)) if road == "csv" else RoadSpec(road),
        speed_mps=speed,
        control_dt_s=control_dt,
    )
    assert spec.physics_dt_s == want
    if overrides:
        assert (
            vehicle("light", **overrides).fastest_mode_radps() * 5e-3
            > 0.4
            >= vehicle("light").fastest_mode_radps() * 5e-3
        )


def test_to_dict_is_dataclasses_asdict():
    """The spec's dict (and so its key) is :func:`dataclasses.asdict`'s, built without its
    generic machinery: nested dataclasses, tuples of pairs, a rig spec."""
    import dataclasses

    from quartercar_mj.rig_spec import RigSpec
    from quartercar_mj.spec import _plain

    specs = [
        RunSpec(
            vehicle=vehicle("heavy"),
            road=RoadSpec("perryman3", highpass_m=18.288),
            speed_mps=3.0,
            controller=ControllerSpec("gpc-implicit", reidentify_at_s=(2.0,), q_diag=(1, 0, 1), params=(("a", 1.0),)),
        ),
        RunSpec(vehicle=vehicle("light"), plant="rig", rig=RigSpec()),
        RunSpec(vehicle=vehicle("light")),
    ]
    for spec in specs:
        assert _plain(spec) == dataclasses.asdict(spec)
        assert json.dumps(_plain(spec), sort_keys=True, default=str) == json.dumps(
            dataclasses.asdict(spec), sort_keys=True, default=str
        )
