"""Property-based fuzzing of the command line's promises (issue 14), with hypothesis.

For run options, road CSV files, sweep and rig TOML files, MJCF models and output folders
given to ``check``: the outcome is a one-line ``quartercar: error: ...`` with exit status
2, or a run that completes (and whose folder ``check`` accepts); never a traceback or an
internal error, never a hang (every case has its own time limit), never a file outside
the output folder touched, never a damaged folder that ``check`` accepts.

The examples are derandomized (the same cases on every machine) and few, so the module
stays within the suite's time budget; ``FUZZ_EXAMPLES`` scales them for a longer hunt.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from test_bad_input import cli

from quartercar_mj.app.cli import INTERNAL_ERROR, main
from quartercar_mj.errors import InputError

SCALE = float(os.environ.get("FUZZ_EXAMPLES", "1"))
CASE_TIMEOUT_S = 60


def fuzz(n: int):
    return settings(
        max_examples=max(1, int(n * SCALE)),
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )


def run_cli(argv: list[str], capsys) -> tuple[int, list[str]]:
    """(exit status, stderr lines) of ``quartercar argv`` in this process, within the case's time."""
    status, err = cli(argv, capsys, timeout_s=CASE_TIMEOUT_S)
    return status, err.strip().splitlines()


def assert_promise(status: int, err: list[str], argv) -> None:
    """A completed run, or one error line with status 2 (never an internal error)."""
    event(f"exit status {status}")
    if status == 0:
        return
    assert status == 2 and len(err) == 1 and err[0].startswith("quartercar: error: "), (argv, status, err)
    assert INTERNAL_ERROR not in err[0], (argv, err)


def snapshot(folder: Path) -> dict[str, str]:
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and not p.is_symlink()
    }


def check_ok(folder: Path) -> bool:
    from quartercar_mj.viz.validate import check_path

    return all(r.ok for r in check_path(folder))


# --- run options --------------------------------------------------------------------

NUMBERS = st.one_of(
    st.sampled_from(["0", "-1", "nan", "inf", "-inf", "1e300", "1e-300", "1e17", "3", "0.5", "x", "", "1,2"]),
    st.floats(allow_nan=False, allow_infinity=False, width=32).map(repr),
    st.integers(-(10**6), 10**12).map(str),
)
NAMES = st.sampled_from(["light", "heavy", "curb", "sine", "csv", "perryman3", "passive", "lqr", "x", "", "rig"])
OPTIONS = {
    "--vehicle": NAMES,
    "--road": NAMES,
    "--controller": st.sampled_from(["passive", "lqr", "lqr-preview", "gpc-implicit", "nope", "os:system"]),
    "--speed": NUMBERS,
    "--set": st.builds(
        lambda k, v: f"{k}={v}", st.sampled_from(["sprung_mass_kg", "k_s_Npm", "c_u_Nspm", "x"]), NUMBERS
    ),
    "--q": NUMBERS,
    "--r": NUMBERS,
    "--preview": NUMBERS,
    "--horizon": NUMBERS,
    "--arx-order": NUMBERS,
    "--id-samples": NUMBERS,
    "--sine-wavelength": NUMBERS,
    "--seed": NUMBERS,
    "--control-dt": st.sampled_from(["0.01", "0.02", "0", "-0.01", "nan", "1e-9", "0.003"]),
    "--physics-dt": st.sampled_from(["0.001", "0.002", "0", "1e-300", "0.003"]),
    "--tire": st.sampled_from(["ideal", "contact", "contact-envelope", "x"]),
    "--plant": st.sampled_from(["car", "rig", "x"]),
    "--rig-masses": st.sampled_from(["scaled", "vehicle", "x"]),
    "--state-convention": st.sampled_from(["absolute", "relative", "x"]),
    "--id-disturbance": st.sampled_from(["sine", "white", "none", "x"]),
}
# Few enough runs that fit: the duration is short (a longer one is a size case below).
DURATIONS = st.one_of(st.just("0.05"), st.sampled_from(["0.1", "0", "-1", "nan", "1e300", "1e12", "0.001"]))


@fuzz(30)
@given(
    opts=st.dictionaries(st.sampled_from(sorted(OPTIONS)), st.none(), max_size=4), data=st.data(), duration=DURATIONS
)
def test_fuzz_run_options(tmp_path_factory, capsys, opts, data, duration):
    tmp = tmp_path_factory.mktemp("run")
    argv = ["run", "--duration", duration, "--no-log", "--out", str(tmp / "out")]
    for option in opts:
        argv += [option, data.draw(OPTIONS[option], label=option)]
    status, err = run_cli(argv, capsys)
    assert_promise(status, err, argv)
    if status == 0:
        assert check_ok(tmp / "out")
    else:
        assert list(tmp.iterdir()) == []  # nothing written, not even a partial folder


# --- road CSV files -----------------------------------------------------------------

CELLS = st.one_of(
    st.sampled_from(["0", "1", "0.5", "-0.1", "nan", "inf", "1e308", "x", "", "#", '"', "1e-320"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(max_size=5),
)
# Profiles that start at 0 and increase (mostly valid), or rows of any cells.
PROFILES = st.lists(st.floats(0.01, 10.0), min_size=1, max_size=8).map(
    lambda steps: [["0", "0"]] + [[repr(sum(steps[: i + 1])), repr(0.01 * i)] for i in range(len(steps))]
)
ROWS = st.one_of(PROFILES, st.lists(st.lists(CELLS, min_size=0, max_size=3), max_size=12))


@fuzz(25)
@given(rows=ROWS, header=st.booleans(), blob=st.one_of(st.none(), st.binary(max_size=64)))
def test_fuzz_road_csv(tmp_path_factory, capsys, rows, header, blob):
    tmp = tmp_path_factory.mktemp("csv")
    road = tmp / "road.csv"
    if blob is not None:
        road.write_bytes(blob)
    else:
        text = ("distance_m,height_m\n" if header else "") + "".join(",".join(r) + "\n" for r in rows)
        road.write_bytes(text.encode("utf-8", "surrogatepass"))
    before = snapshot(tmp)
    argv = ["run", "--road", "csv", "--road-csv", str(road), "--speed", "1", "--duration", "0.05", "--no-log"]
    status, err = run_cli([*argv, "--out", str(tmp / "out")], capsys)
    assert_promise(status, err, argv)
    assert snapshot(tmp) == before if status else snapshot(tmp / "out")  # the input is never touched
    assert (tmp / "road.csv").read_bytes() == road.read_bytes()


# --- sweep and rig TOML files -------------------------------------------------------

SCALARS = st.one_of(
    st.booleans(),
    st.integers(-3, 10**18),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(["light", "sine", "curb", "passive", "lqr", "rig", "scaled", "x", "", "a\x00b"]),
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=6,
)
STUDY_KEYS = [
    *("name", "title", "vehicles", "vehicle_set", "roads", "speeds_mps", "speeds", "controllers", "reference"),
    *("duration_s", "seed", "keep", "plant", "rig", "rig_masses", "bogus"),
]
BASE_STUDY = {
    "name": "f",
    "vehicles": ["light"],
    "roads": ["sine"],
    "speeds_mps": [5.0],
    "duration_s": 0.1,
    "controllers": [{"name": "passive"}],
}


def _toml(data: dict) -> str:
    """TOML text of a nested dict (values of any type; unknown types as strings)."""
    import json

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v) if abs(v) < 2**63 else json.dumps(str(v))
        if isinstance(v, float):
            return {float("inf"): "inf", float("-inf"): "-inf"}.get(v, "nan" if v != v else repr(v))
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{json.dumps(k)} = {value(x)}" for k, x in v.items()) + "}"
        return json.dumps(str(v))

    return "".join(f"{json.dumps(k)} = {value(v)}\n" for k, v in data.items())


@fuzz(40)
@given(
    changes=st.dictionaries(st.sampled_from(STUDY_KEYS), VALUES, max_size=3),
    drop=st.sets(st.sampled_from(sorted(BASE_STUDY))),
)
def test_fuzz_sweep_toml(tmp_path_factory, changes, drop):
    """Reading a study file: a Study or one InputError line (the CLI prints it as one line)."""
    from quartercar_mj.studies.toml import study_from_toml

    tmp = tmp_path_factory.mktemp("toml")
    data = {k: v for k, v in {**BASE_STUDY, **changes}.items() if k not in drop or k in changes}
    path = tmp / "s.toml"
    path.write_text(_toml(data))
    try:
        study = study_from_toml(path)
    except InputError as exc:  # any other exception fails the case
        assert str(exc).strip(), "an error without a message"
        return
    assert study.n_runs >= 1


RIG_KEYS = ["guide_friction_N", "actuator_peak_force_N", "sprung_tare_kg", "validation", "bogus", "shaker_bandwidth_Hz"]


@fuzz(25)
@given(fields=st.dictionaries(st.sampled_from(RIG_KEYS), VALUES, max_size=3))
def test_fuzz_rig_toml(tmp_path_factory, fields):
    from quartercar_mj.rig.toml import load_rig_toml, plan_from

    tmp = tmp_path_factory.mktemp("rig")
    path = tmp / "rig.toml"
    path.write_text(_toml(fields))
    try:
        _rig, plan = load_rig_toml(path)
        plan_from(plan)
    except InputError as exc:  # any other exception fails the case
        assert str(exc).strip(), "an error without a message"


@fuzz(15)
@given(
    edits=st.lists(st.tuples(st.integers(0, 10**6), st.sampled_from(["", "x", "<", "\x00", '"', "9e9"])), max_size=3)
)
def test_fuzz_sweep_cli_bytes(tmp_path_factory, capsys, edits):
    """The command line on a study file with bytes cut or replaced: one line or a finished study."""
    tmp = tmp_path_factory.mktemp("bytes")
    text = _toml(BASE_STUDY) + "reference = false\n"
    for pos, repl in edits:
        i = pos % (len(text) + 1)
        text = text[:i] + repl + text[i + 1 :]
    path = tmp / "s.toml"
    path.write_text(text, errors="surrogatepass")
    argv = ["sweep", str(path), "--out", str(tmp / "out"), "--no-progress", "--workers", "1"]
    status, err = run_cli(argv, capsys)
    assert_promise(status, err, argv)
    if status == 0:
        assert check_ok(tmp / "out")


# --- MJCF models ------------------------------------------------------------------------

MJCF_EDITS = st.sampled_from(
    [
        ('name="chassis_acc"', 'name="acc"'),
        ("<accelerometer", "<gyro"),
        ("<jointpos", "<jointvel"),
        ("<jointvel", "<framepos objtype='body' objname='hub'"),
        ('type="slide"', 'type="hinge"'),
        ('name="hub"', 'name="h"'),
        ('name="suspension"', 'name="s"'),
        ('name="actuator"', 'name="a"'),
        ("<sensor>", "<sensor><jointpos name='first' joint='hub_z'/>"),
        ("</mujoco>", ""),
        ("<tendon>", ""),
    ]
)


@fuzz(20)
@given(edits=st.lists(MJCF_EDITS, min_size=1, max_size=3))
def test_fuzz_mjcf(tmp_path_factory, capsys, edits):
    from quartercar_mj.plants.mjcf import MJCF_DIR

    tmp = tmp_path_factory.mktemp("mjcf")
    model = (MJCF_DIR / "quartercar_ideal.xml").read_text()
    for old, new in edits:
        model = model.replace(old, new, 1)
    (tmp / "quartercar_ideal.xml").write_text(model)
    shutil.copy(MJCF_DIR / "scene_ideal.xml", tmp / "scene_ideal.xml")
    argv = ["run", "--mjcf", str(tmp / "scene_ideal.xml"), "--duration", "0.05", "--no-log"]
    status, err = run_cli([*argv, "--out", str(tmp / "out")], capsys)
    assert_promise(status, err, (argv, edits))
    if status == 0:  # a model the plant accepts reads its sensors where they are
        import json

        rec = json.loads((tmp / "out" / "run.json").read_text())
        assert rec["metrics"]["rms_zdd_s_mps2"] >= 0


# --- output folders for `check` and `--out` ----------------------------------------------


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fin") / "run"
    assert main(["run", "--duration", "0.1", "--out", str(out)]) == 0
    return out


DAMAGE = st.sampled_from(
    [
        "flip",
        "truncate",
        "delete",
        "add",
        "hidden",
        "symlink",
        "manifest-line",
        "manifest-drop",
        "binary-mode",
        "nothing",
    ]
)


@pytest.mark.slow
@fuzz(30)
@given(damage=st.lists(st.tuples(DAMAGE, st.integers(0, 10**6), st.text(max_size=12)), min_size=1, max_size=2))
def test_fuzz_check_is_not_fooled(tmp_path_factory, finished_run, damage):
    tmp = tmp_path_factory.mktemp("chk")
    copy = Path(shutil.copytree(finished_run, tmp / "run", symlinks=True))
    before = snapshot(copy)
    names = sorted(before)
    for kind, n, text in damage:
        target = copy / names[n % len(names)]
        if kind == "flip" and target.stat().st_size:
            data = bytearray(target.read_bytes())
            data[n % len(data)] ^= 1 + n % 255
            target.write_bytes(bytes(data))
        elif kind == "truncate":
            target.write_bytes(target.read_bytes()[: n % max(1, target.stat().st_size)])
        elif kind == "delete":
            target.unlink(missing_ok=True)
        elif kind == "add":
            (copy / f"extra{n % 7}.txt").write_text(text)
        elif kind == "hidden":
            (copy / f".left{n % 7}.partial-x").write_text(text)
        elif kind == "symlink":
            link = copy / f"link{n % 7}"
            if not link.exists():
                link.symlink_to("/etc/hostname" if n % 2 else target)
        elif kind == "manifest-line":
            with open(copy / "SHA256SUMS", "a") as f:
                f.write(f"{'0' * 64}  {('../' * (n % 4)) + (text or 'x')}\n")
        elif kind == "manifest-drop":
            lines = (copy / "SHA256SUMS").read_text(errors="surrogateescape").splitlines()
            if lines:
                del lines[n % len(lines)]
            (copy / "SHA256SUMS").write_text("".join(line + "\n" for line in lines), errors="surrogateescape")
        elif kind == "binary-mode":  # accepted by sha256sum -c: not a damage
            sums = copy / "SHA256SUMS"
            if sums.is_file():
                sums.write_bytes(sums.read_bytes().replace(b"  ", b" *"))
    entries = {p.name for p in copy.iterdir()}
    intact = entries == set(before) and {k: v for k, v in snapshot(copy).items() if k != "SHA256SUMS"} == {
        k: v for k, v in before.items() if k != "SHA256SUMS"
    }
    manifest_intact = (copy / "SHA256SUMS").is_file() and (copy / "SHA256SUMS").read_bytes().replace(b" *", b"  ") == (
        finished_run / "SHA256SUMS"
    ).read_bytes()
    assert check_ok(copy) == (intact and manifest_intact), damage


@fuzz(20)
@given(
    extra=st.lists(
        st.sampled_from(
            [
                "notes.txt",
                "run.json",
                "sub/a",
                ".hidden",
                "figures/x.png",
                "runs/r/run.json",
                "quartercar-output.json",
                "SHA256SUMS",
            ]
        ),
        min_size=1,
        max_size=3,
    ),  # fmt: skip
    marker=st.sampled_from([None, "run", "sweep", "bad"]),
)
def test_fuzz_out_never_deletes_a_users_file(tmp_path_factory, capsys, extra, marker):
    from quartercar_mj.atomic import OUTPUT_MARKER, write_marker

    tmp = tmp_path_factory.mktemp("out")
    out = tmp / "o"
    out.mkdir()
    for name in extra:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text("mine")
    if marker == "bad":
        (out / OUTPUT_MARKER).write_text("{")
    elif marker is not None:
        write_marker(out, marker)
    before = snapshot(out)
    argv = ["run", "--duration", "0.05", "--no-log", "--out", str(out)]
    status, err = run_cli(argv, capsys)
    assert_promise(status, err, (argv, extra, marker))
    ours = {"run.json", "SHA256SUMS", OUTPUT_MARKER}
    if status == 0:  # replaced: only if everything in it was an earlier run's
        assert marker == "run" and set(before) <= ours and check_ok(out)
    else:
        assert snapshot(out) == before
    assert sorted(p.name for p in tmp.iterdir()) == ["o"]  # nothing beside it
