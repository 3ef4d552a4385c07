"""Property-based fuzzing of ``validate-rig``, ``compare-tire``, ``size-rig`` and ``view``
argument and input parsing (issue 23 part 7), with hypothesis.

Cheap by construction: the work each command would start once its input is accepted (the
validation, the comparison, the sizing, the viewer) is replaced by a stand-in that stops
the command there, so every example parses and validates its options and files and no
more. The promise checked: exit status 2 with one ``quartercar: error: ...`` line (never an
internal error, never a traceback), or the input accepted; every size is refused before
the work, not during it (the stand-in is reached only with sizes within the limits).
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument
from test_bad_input import cli

from quartercar_mj.app.cli import INTERNAL_ERROR

SCALE = float(os.environ.get("FUZZ_EXAMPLES", "1"))


class Reached(BaseException):
    """Raised by the stand-ins: the command accepted its input and would start its work.
    A BaseException, so the command line's error policy does not turn it into a line."""


def fuzz(n: int):
    return settings(
        max_examples=max(1, int(n * SCALE)),
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )


@pytest.fixture
def stand_ins(monkeypatch):
    """Each command's work replaced by :class:`Reached` (checked: its sizes are in bounds)."""
    from quartercar_mj.app import compare_tire as ct_out
    from quartercar_mj.rig import sizing, validate
    from quartercar_mj.spec import MAX_GRID_SPEEDS
    from quartercar_mj.viz import viewer

    def validation(veh, rig, plan, **kw):
        assert len(plan.speeds_mps) <= MAX_GRID_SPEEDS
        raise Reached

    def comparison(cmp, out, **kw):
        assert len(cmp.speeds_mps) <= MAX_GRID_SPEEDS
        raise Reached

    def size(plan, base=None, **kw):
        raise Reached

    def show(*args, **kw):
        raise Reached

    monkeypatch.setattr(validate, "validate_rig", validation)
    monkeypatch.setattr(ct_out, "write_comparison", comparison)
    monkeypatch.setattr(sizing, "size_rig", size)
    monkeypatch.setattr(viewer, "view", show)
    monkeypatch.setattr(viewer, "save_screenshot", show)


def _event(what: str) -> None:
    try:
        event(what)
    except InvalidArgument:  # called outside a hypothesis example
        pass


def outcome(argv: list[str], capsys) -> str:
    """``"accepted"`` or ``"refused"``; anything else fails the example."""
    try:
        status, err = cli(argv, capsys, timeout_s=60)
    except Reached:
        capsys.readouterr()
        _event("accepted")
        return "accepted"
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and lines[0].startswith("quartercar: error: "), (argv, status, err)
    assert INTERNAL_ERROR not in lines[0] and "Traceback" not in err, (argv, err)
    _event("refused")
    return "refused"


NUMBER = st.one_of(
    st.sampled_from(["0", "-1", "nan", "inf", "1e300", "1e-300", "99999", "0.001", "x", "", "2.5"]),
    st.floats(allow_nan=False, allow_infinity=False, width=32).map(repr),
    st.integers(-(10**6), 10**12).map(str),
)
ITEMS = st.sampled_from(["5", "10", "1e300", "-3", "nan", "x", "", "10,10", "0.5", "20"])
LISTS = st.lists(ITEMS, min_size=0, max_size=4).map(",".join)
NAMES = st.sampled_from(
    ["passive", "lqr", "lqr-preview", "gpc-explicit", "curb", "sine", "csv", "perryman3", "nope", "", "os:system"]
)
NAME_LISTS = st.lists(NAMES, min_size=0, max_size=3).map(",".join)
WORKERS = st.sampled_from(["1", "2", "0", "-1", "100000", "x"])


def options(table: dict) -> st.SearchStrategy[list[str]]:
    """A few of the command's options, each with a fuzzed value."""
    return st.dictionaries(st.sampled_from(sorted(table)), st.just(None), max_size=4).flatmap(
        lambda chosen: st.tuples(*(st.tuples(st.just(k), table[k]) for k in chosen)).map(
            lambda pairs: [part for k, v in pairs for part in ((k,) if v is None else (k, v))]
        )
    )


VALIDATE = {
    "--vehicle": st.sampled_from(["light", "heavy", "x"]),
    "--controllers": NAME_LISTS,
    "--roads": NAME_LISTS,
    "--speeds": LISTS,
    "--duration": NUMBER,
    "--masses": st.sampled_from(["scaled", "vehicle", "x"]),
    "--workers": WORKERS,
    "--set": st.sampled_from(["sprung_mass_kg=300", "k_s_Npm=-1", "x=1", "k_s_Npm=1e300"]),
}
SIZE = {
    "--vehicles": st.sampled_from(["light", "heavy", "light,heavy", "x", ""]),
    "--controllers": NAME_LISTS,
    "--roads": NAME_LISTS,
    "--speeds": LISTS,
    "--duration": NUMBER,
    "--margin": NUMBER,
    "--tolerance": NUMBER,
    "--workers": WORKERS,
}
COMPARE = {
    "--controller": NAME_LISTS,
    "--road": NAMES,
    "--speeds": LISTS,
    "--tires": st.sampled_from(["ideal", "ideal,contact", "contact", "ideal,ideal", "x", ""]),
    "--duration": NUMBER,
    "--physics-dt": NUMBER,
    "--control-dt": NUMBER,
    "--seed": st.sampled_from(["0", "-1", "18446744073709551616", "x"]),
}


@fuzz(25)
@given(opts=options(VALIDATE))
def test_fuzz_validate_rig_options(tmp_path_factory, capsys, stand_ins, opts):
    out = tmp_path_factory.mktemp("vr") / "o"
    outcome(["validate-rig", *opts, "--no-progress", "--out", str(out)], capsys)


RIG_FILE = st.sampled_from(
    [
        "shaker_bandwidth_Hz = 1e300\n",
        "actuator_peak_force_N = -1\n",
        "[validation]\nspeeds_mps = [5, 10]\nduration_s = 99999\n",
        "[validation]\ncontrollers = ['os:system']\n",
        '[validation]\nroads = [{ kind = "csv" }]\n',
        "[validation]\nspeeds_mps = 5\n",
        "nope = 1\n",
        "[validation\n",
        "",
    ]
)


@fuzz(15)
@given(text=RIG_FILE, opts=options({"--duration": NUMBER, "--speeds": LISTS}))
def test_fuzz_validate_rig_spec_files(tmp_path_factory, capsys, stand_ins, text, opts):
    d = tmp_path_factory.mktemp("vrs")
    (d / "rig.toml").write_text(text)
    outcome(["validate-rig", "--spec", str(d / "rig.toml"), *opts, "--no-progress", "--out", str(d / "o")], capsys)


@fuzz(25)
@given(opts=options(SIZE))
def test_fuzz_size_rig_options(tmp_path_factory, capsys, stand_ins, opts):
    out = tmp_path_factory.mktemp("sr") / "o"
    outcome(["size-rig", *opts, "--no-progress", "--out", str(out)], capsys)


@fuzz(25)
@given(opts=options(COMPARE))
def test_fuzz_compare_tire_options(tmp_path_factory, capsys, stand_ins, opts):
    out = tmp_path_factory.mktemp("ct") / "o"
    outcome(["compare-tire", *opts, "--no-progress", "--no-log", "--out", str(out)], capsys)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A small recording for view to open (a short run's run.rrd)."""
    from quartercar_mj.app.cli import main

    out = tmp_path_factory.mktemp("view") / "r"
    assert main(["run", "--duration", "0.2", "--out", str(out)]) == 0
    return out


@fuzz(20)
@given(
    opts=options(
        {
            "--time": NUMBER,
            "--port": st.sampled_from(["0", "1", "65535", "65536", "-1", "x"]),
            "--web-viewer-port": st.sampled_from(["0", "9090", "70000", "x"]),
            "--web": st.none(),
            "--screenshot": st.sampled_from(["shot.png", ".", "", "nodir/shot.png"]),
        }
    ),
    path=st.sampled_from(["run", "run.rrd", "missing", "trajectory.csv", "."]),
)
def test_fuzz_view_options(tmp_path_factory, capsys, stand_ins, recording, opts, path, monkeypatch):
    monkeypatch.chdir(tmp_path_factory.mktemp("cwd"))
    target = {"run": recording, "run.rrd": recording / "run.rrd", "trajectory.csv": recording / "trajectory.csv"}
    outcome(["view", str(target.get(path, path)), *opts], capsys)


def test_view_time_beyond_the_time_axis_is_bad_input(capsys, stand_ins, recording, tmp_path):
    """F14: --time 1e300 ended in an internal OverflowError."""
    argv = ["view", str(recording), "--screenshot", str(tmp_path / "s.png"), "--time", "1e300"]
    assert outcome(argv, capsys) == "refused"
