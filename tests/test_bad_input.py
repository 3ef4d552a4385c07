"""Bad input as a hostile or careless user gives it (issue 14), grouped by kind.

Every case ends in one line ``quartercar: error: ...`` and exit status 2 (bad input) or
1 (environment), never a traceback or a hang, and never costs a file of the user's.
"""

from __future__ import annotations

import json
import multiprocessing
import signal
from pathlib import Path

import pytest

from quartercar_mj.app.cli import main
from quartercar_mj.atomic import OUTPUT_MARKER, write_marker

SWEEP_TOML = """
name = "tiny"
vehicles = ["light"]
roads = ["sine"]
speeds_mps = [5.0]
duration_s = 0.2
reference = false
[[controllers]]
name = "passive"
"""


class Hang(BaseException):
    """A command that did not finish in its time (not caught by the command line)."""


def cli(argv: list[str], capsys, timeout_s: int = 120) -> tuple[int, str]:
    """Run ``quartercar argv`` in this process; (exit status, stderr). A hang fails the test."""

    def alarm(*_):
        # The command's worker processes first, or leaving its pool would wait for them.
        for child in multiprocessing.active_children():
            child.kill()
        raise Hang(f"quartercar {' '.join(argv)} did not finish within {timeout_s} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(timeout_s)
    try:
        try:
            status = main(argv)
        except SystemExit as exc:  # argparse
            status = exc.code
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return status, capsys.readouterr().err


def refused(argv: list[str], capsys, needle: str = "", status: int = 2) -> str:
    """Assert one error line and ``status``; returns the line."""
    got, err = cli(argv, capsys)
    lines = err.strip().splitlines()
    assert got == status and len(lines) == 1 and lines[0].startswith("quartercar: error: "), (got, err)
    assert needle in lines[0], lines[0]
    return lines[0]


def tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def refused_study(tmp_path: Path, capsys, old: str, new: str, needle: str) -> None:
    """The sweep of ``SWEEP_TOML`` with ``old`` replaced by ``new`` is refused, writing nothing."""
    assert old in SWEEP_TOML
    refused(["sweep", sweep_file(tmp_path, SWEEP_TOML.replace(old, new)), "--out", str(tmp_path / "o")], capsys, needle)
    assert not (tmp_path / "o").exists()


def sweep_file(tmp_path: Path, text: str = SWEEP_TOML) -> str:
    path = tmp_path / "study.toml"
    path.write_text(text)
    return str(path)


# --- data loss ----------------------------------------------------------------------


def test_run_never_deletes_a_users_file_beside_a_run_json(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "run.json").write_text("{}")
    (out / "thesis.tex").write_text("years of work")
    before = tree(out)
    refused(["run", "--duration", "0.05", "--no-log", "--out", str(out)], capsys, "holds no quartercar-output.json")
    write_marker(out, "run")  # even with a marker, a file the command does not write refuses it
    refused(["run", "--duration", "0.05", "--no-log", "--out", str(out)], capsys, "holds 'thesis.tex'")
    assert tree(out) == {**before, OUTPUT_MARKER: (out / OUTPUT_MARKER).read_bytes()}


def test_run_replaces_its_own_earlier_output(tmp_path, capsys):
    out = tmp_path / "r"
    for _ in range(2):
        assert cli(["run", "--duration", "0.05", "--out", str(out)], capsys)[0] == 0
    marker = json.loads((out / OUTPUT_MARKER).read_text())
    assert marker == {"command": "run", "format": 1, "key": json.loads((out / "run.json").read_text())["spec_key"]}
    (out / "sub").mkdir()  # a folder the command does not write
    refused(["run", "--duration", "0.05", "--no-log", "--out", str(out)], capsys, "holds 'sub'")
    (out / "sub").rmdir()
    (out / "link").symlink_to(out / "run.json")  # the command never writes a symbolic link
    refused(["run", "--duration", "0.05", "--no-log", "--out", str(out)], capsys, "holds 'link'")


def test_sweep_deletes_nothing_before_its_store_is_validated(tmp_path, capsys):
    out = tmp_path / "s"
    out.mkdir()
    (out / "results.csv").write_text("study\nold\n")
    (out / "store.sqlite").write_text("not a database, and much longer than a header " * 40)
    (out / "notes.txt").write_text("mine")
    before = tree(out)
    refused(["sweep", sweep_file(tmp_path), "--out", str(out), "--no-progress"], capsys, "not replacing it")
    assert tree(out) == before
    (out / "notes.txt").unlink()
    write_marker(out, "sweep")  # no key: --force to reuse it, and still nothing deleted before the store is read
    before = tree(out)
    refused(["sweep", sweep_file(tmp_path), "--out", str(out), "--no-progress"], capsys, "records no key")
    refused(["sweep", sweep_file(tmp_path), "--out", str(out), "--no-progress", "--force"], capsys, "results store")
    assert tree(out) == before  # results.csv is still there


@pytest.mark.parametrize("made_by, command", [("reproduce", "sweep"), ("sweep", "reproduce")])
def test_a_folder_of_one_command_is_never_reused_by_another(tmp_path, capsys, made_by, command):
    out = tmp_path / "o"
    out.mkdir()
    write_marker(out, made_by)
    (out / "results.csv").write_text("study\nold\n")
    before = tree(out)
    argv = [command, *([sweep_file(tmp_path)] if command == "sweep" else ["--quick"]), "--out", str(out)]
    refused(
        [*argv, "--no-progress"], capsys, f"holds the output of `quartercar {made_by}`, not of `quartercar {command}`"
    )
    assert tree(out) == before


def test_a_marker_of_another_format_refuses_the_folder(tmp_path, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / OUTPUT_MARKER).write_text('{"command": "run", "format": 99}')
    refused(["run", "--duration", "0.05", "--no-log", "--out", str(out)], capsys, "output format 99")
    assert [p.name for p in out.iterdir()] == [OUTPUT_MARKER]


# --- `check` cannot be fooled -------------------------------------------------------


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("check") / "run"
    assert main(["run", "--duration", "0.2", "--out", str(out)]) == 0
    return out


def copy_of(run_folder: Path, tmp_path: Path) -> Path:
    import shutil

    return Path(shutil.copytree(run_folder, tmp_path / "copy", symlinks=True))


def check_output(folder: Path, capsys) -> tuple[int, str]:
    status = main(["check", str(folder)])
    return status, capsys.readouterr().out


@pytest.mark.parametrize("name", ["/etc/hostname", "../../../../etc/hostname", "./run.json", "a//b"])
def test_check_refuses_manifest_paths_outside_the_folder(run_folder, tmp_path, capsys, name):
    copy = copy_of(run_folder, tmp_path)
    outside = Path("/etc/hostname")
    digest = __import__("hashlib").sha256(outside.read_bytes() if outside.is_file() else b"").hexdigest()
    with open(copy / "SHA256SUMS", "a") as f:
        f.write(f"{digest}  {name}\n")
    status, out = check_output(copy, capsys)
    assert status == 1 and "not a relative path inside the folder" in out


def test_check_fails_a_file_the_manifest_omits(run_folder, tmp_path, capsys):
    copy = copy_of(run_folder, tmp_path)
    sums = copy / "SHA256SUMS"
    sums.write_text("".join(line + "\n" for line in sums.read_text().splitlines() if "trajectory.csv" not in line))
    with open(copy / "trajectory.csv", "a") as f:
        f.write("1,2,3\n")
    status, out = check_output(copy, capsys)
    assert status == 1
    assert [line for line in out.splitlines() if line.startswith("FAIL")] == [
        f"FAIL  {copy / 'trajectory.csv'}  (sha256: not listed in SHA256SUMS: this file cannot be verified)"
    ]


def test_check_fails_an_unreadable_folder(run_folder, tmp_path, capsys, monkeypatch):
    """A run under an unreadable runs/ is not skipped: the folder fails (root reads any
    folder, so the permission error is injected)."""
    import os

    top = tmp_path / "cmp"
    top.mkdir()
    copy = copy_of(run_folder, tmp_path)
    (top / "runs").mkdir()
    os.replace(copy, top / "runs" / "r")
    with open(top / "runs" / "r" / "trajectory.csv", "a") as f:
        f.write("tampered\n")
    real = os.scandir

    def scandir(path="."):
        if Path(path) == top / "runs":
            raise PermissionError(13, "Permission denied", str(path))
        return real(path)

    monkeypatch.setattr(os, "scandir", scandir)
    status, out = check_output(top, capsys)
    assert status == 1 and f"FAIL  {top / 'runs'}  (read: cannot read this folder: Permission denied)" in out


@pytest.mark.slow
def test_check_fails_an_unreadable_file_in_one_line(run_folder, tmp_path, capsys, monkeypatch):
    import quartercar_mj.integrity as integrity

    copy = copy_of(run_folder, tmp_path)
    real = integrity.sha256_of

    def sha256_of(path):
        if Path(path).name == "model.xml":
            raise PermissionError(13, "Permission denied", str(path))
        return real(path)

    monkeypatch.setattr(integrity, "sha256_of", sha256_of)
    status, out = check_output(copy, capsys)
    assert status == 1 and f"FAIL  {copy / 'model.xml'}  (sha256: cannot read: Permission denied)" in out


def test_check_accepts_gnu_binary_mode_lines(run_folder, tmp_path, capsys):
    import subprocess

    copy = copy_of(run_folder, tmp_path)
    sums = copy / "SHA256SUMS"
    sums.write_text(sums.read_text().replace("  ", " *"))
    proc = subprocess.run(["sha256sum", "--check", "--strict", "SHA256SUMS"], cwd=copy, capture_output=True)
    assert proc.returncode == 0  # the reference accepts them
    status, out = check_output(copy, capsys)
    assert status == 0 and "all files passed" in out


def test_check_fails_a_symlink_standing_in_for_a_file(run_folder, tmp_path, capsys):
    copy = copy_of(run_folder, tmp_path)
    (copy / "model.xml").rename(tmp_path / "elsewhere.xml")
    (copy / "model.xml").symlink_to(tmp_path / "elsewhere.xml")
    status, out = check_output(copy, capsys)
    assert status == 1 and "a symbolic link, not a file of the folder" in out


@pytest.mark.parametrize("make", ["loop", "nul", "long", "fifo"])
def test_check_bad_paths_are_one_line(tmp_path, capsys, make):
    import os

    path = tmp_path / "p"
    if make == "loop":
        path.symlink_to(path)
    elif make == "fifo":
        os.mkfifo(path)
    arg = {"nul": str(tmp_path / "a\0b"), "long": str(tmp_path / ("x" * 300))}.get(make, str(path))
    refused(["check", arg], capsys)


# --- hangs --------------------------------------------------------------------------


@pytest.fixture
def fifo(tmp_path):
    import os

    path = tmp_path / "pipe.csv"
    os.mkfifo(path)
    return path


def test_a_fifo_road_csv_in_a_sweep_is_refused_before_it_is_read(tmp_path, capsys, fifo):
    text = SWEEP_TOML.replace('roads = ["sine"]', f'roads = [{{ kind = "csv", csv_path = "{fifo}" }}]')
    out = tmp_path / "o"
    refused(["sweep", sweep_file(tmp_path, text), "--out", str(out), "--no-progress"], capsys, "is not a regular file")
    assert not out.exists()


@pytest.mark.parametrize("device", ["fifo", "/dev/zero"])
def test_a_fifo_or_device_as_an_input_file_never_hangs(tmp_path, capsys, fifo, device):
    path = str(fifo) if device == "fifo" else device
    for argv in (
        ["sweep", path, "--out", str(tmp_path / "s")],
        ["run", "--plant", "rig", "--rig-spec", path, "--duration", "0.05", "--out", str(tmp_path / "r")],
        ["validate-rig", "--spec", path, "--out", str(tmp_path / "v")],
        ["run", "--road", "csv", "--road-csv", path, "--duration", "0.05", "--out", str(tmp_path / "c")],
        ["run", "--mjcf", path, "--duration", "0.05", "--out", str(tmp_path / "m")],
    ):
        refused(argv, capsys, "is not a regular file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe.csv"]


def _limited_run(tmp_path: Path, limit_bytes: int, *args: str):
    """``quartercar run`` in a child whose files may not grow beyond ``limit_bytes`` (as on
    a full disk: writes fail with EFBIG; SIGXFSZ ignored)."""
    import resource
    import subprocess
    import sys

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    out = tmp_path / "full"
    cmd = [sys.executable, "-m", "quartercar_mj", "run", "--duration", "12", *args, "--out", str(out)]
    proc = subprocess.run(cmd, preexec_fn=limit, capture_output=True, text=True, timeout=300)
    return proc, out


@pytest.mark.slow
@pytest.mark.parametrize("args", [(), ("--no-log",)])
def test_a_write_that_fails_mid_run_is_one_line_and_leaves_no_partial_folder(tmp_path, args):
    proc, out = _limited_run(tmp_path, 150_000, *args)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1 and lines[0].startswith("quartercar: error: "), proc.stderr
    assert "internal error" not in lines[0]
    assert list(tmp_path.iterdir()) == []  # neither the folder nor a .partial-* sibling


def test_a_stuck_log_writer_is_given_a_bounded_time():
    import threading

    from quartercar_mj.viz import bounded

    release = threading.Event()
    try:
        with pytest.raises(OSError, match="did not finish within 0.2 s"):
            bounded.bounded_write(lambda: release.wait(30), Path("/tmp/x.rrd"), timeout_s=0.2)
        assert len(bounded.STUCK) == 1
    finally:
        release.set()
        bounded.STUCK.clear()
    with pytest.raises(OSError, match="cannot write x.rrd: File-writer thread shut down prematurely"):
        bounded.bounded_write(_raise_rerun_error, Path("/tmp/x.rrd"))


def _raise_rerun_error():
    raise RuntimeError("File-writer thread shut down prematurely")


# --- tracebacks ---------------------------------------------------------------------


def mjcf_copy(tmp_path: Path, edit) -> Path:
    from quartercar_mj.plants.mjcf import MJCF_DIR

    folder = tmp_path / "model"
    folder.mkdir()
    (folder / "scene_ideal.xml").write_text((MJCF_DIR / "scene_ideal.xml").read_text())
    model = (MJCF_DIR / "quartercar_ideal.xml").read_text()
    edited = edit(model)
    assert edited != model
    (folder / "quartercar_ideal.xml").write_text(edited)
    return folder / "scene_ideal.xml"


@pytest.mark.parametrize(
    "old, new, needle",
    [
        ('<jointvel name="zd_u"', '<jointvel name="zd_u_renamed"', "lacks the sensor named 'zd_u'"),
        ('name="hub"', 'name="wheel_hub"', "lacks the body named 'hub'"),
        ('name="suspension"', 'name="spring"', "lacks the tendon named 'suspension'"),
        (
            '<jointpos name="z_s" joint="chassis_z"/>',
            '<jointpos name="z_s" joint="chassis_z"/><framepos name="extra" objtype="body" objname="hub"/>',
            "",  # an extra sensor is fine
        ),
    ],
)
def test_an_mjcf_lacking_or_renaming_a_required_element_names_it(tmp_path, capsys, old, new, needle):
    scene = mjcf_copy(tmp_path, lambda text: text.replace(old, new))
    argv = ["run", "--mjcf", str(scene), "--duration", "0.05", "--no-log", "--out", str(tmp_path / "o")]
    if needle:
        refused(argv, capsys, needle)
    else:
        assert cli(argv, capsys)[0] == 0


def test_a_scalar_chassis_acc_elsewhere_in_the_sensor_list_is_refused(tmp_path, capsys):
    """Silent wrong result before: the plant read the accelerometer's z two places further on."""
    scene = mjcf_copy(
        tmp_path,
        lambda text: text.replace('<accelerometer name="chassis_acc" site="chassis_imu"/>', "").replace(
            '<actuatorfrc name="force" actuator="actuator"/>',
            '<actuatorfrc name="force" actuator="actuator"/><jointvel name="chassis_acc" joint="hub_z"/>',
        ),
    )
    argv = ["run", "--mjcf", str(scene), "--duration", "0.05", "--no-log", "--out", str(tmp_path / "o")]
    refused(argv, capsys, "sensor 'chassis_acc' must be a accelerometer sensor of dimension 3, not a jointvel")


def test_compare_tire_refuses_an_mjcf_it_would_ignore(tmp_path, capsys):
    refused(["compare-tire", "--mjcf", "MISSING.xml", "--out", str(tmp_path / "o")], capsys, "--mjcf")
    assert list(tmp_path.iterdir()) == []


def test_extreme_vehicle_values_are_refused_before_any_arithmetic(tmp_path, capsys):
    for value in ("1e300", "1e-300"):
        argv = ["run", "--plant", "rig", "--set", f"sprung_mass_kg={value}", "--out", str(tmp_path / "o")]
        refused(argv, capsys, "is outside 1e-12..1e+15")


def test_a_huge_csv_field_is_one_line(tmp_path, capsys):
    road = tmp_path / "road.csv"
    road.write_text("distance_m,height_m\n0,0\n" + "1," + "9" * 200_000 + "\n")
    argv = ["run", "--road", "csv", "--road-csv", str(road), "--duration", "0.05", "--out", str(tmp_path / "o")]
    line = refused(argv, capsys, "field larger than field limit")
    assert len(line) < 400


def test_a_toml_nested_thousands_deep_is_one_line(tmp_path, capsys):
    deep = "x = " + "[" * 3000 + "]" * 3000 + "\n"
    refused(["sweep", sweep_file(tmp_path, deep + SWEEP_TOML)], capsys, "nested too deeply")


@pytest.mark.parametrize(
    "old, new, needle",
    [
        ('roads = ["sine"]', 'roads = [{ kind = "perryman3", iso_class = [1] }]', "iso_class=[1] must be a string"),
        ('roads = ["sine"]', 'roads = [{ kind = "sine", sine_wavelength_m = { a = 1 } }]', "sine_wavelength_m"),
        ('vehicles = ["light"]', 'vehicles = ["light"]\nvehicle_set = { k_s_Npm = [1] }', "k_s_Npm=[1]"),
        ('roads = ["sine"]', 'roads = [{ kind = "csv", csv_path = "a\\u0000b" }]', "cannot be read"),
        ("speeds_mps = [5.0]", "speeds_mps = [1e17]", "exceeds the limit 1000 m/s"),
        ('name = "passive"', 'name = "passive"\nbeyond_report = "x"', "beyond_report='x' must be true or false"),
    ],
)
def test_wrong_types_and_values_in_a_study_are_one_line(tmp_path, capsys, old, new, needle):
    refused_study(tmp_path, capsys, old, new, needle)


@pytest.mark.parametrize("make", ["long", "loop", "nul"])
def test_bad_paths_are_one_line(tmp_path, capsys, make):
    bad = {"long": str(tmp_path / ("x" * 300)), "loop": str(tmp_path / "loop"), "nul": str(tmp_path / "a\0b")}[make]
    if make == "loop":
        Path(bad).symlink_to(bad)
    refused(["run", "--road", "csv", "--road-csv", bad, "--duration", "0.05", "--out", str(tmp_path / "o")], capsys)
    refused(["run", "--duration", "0.05", "--no-log", "--out", bad], capsys)
    refused(["sweep", bad], capsys)


@pytest.fixture
def finished_sweep(tmp_path, capsys):
    out = tmp_path / "s"
    assert cli(["sweep", sweep_file(tmp_path), "--out", str(out), "--no-progress", "--workers", "1"], capsys)[0] == 0
    return out


@pytest.mark.parametrize(
    "damage, needle",
    [
        ("UPDATE runs SET metrics_json = '{not json'", "is damaged"),
        ("UPDATE runs SET spec_json = '[]'", "is damaged"),
        ("UPDATE runs SET metrics_json = '{\"J\": [1]}'", "is damaged"),
        ("ALTER TABLE runs RENAME COLUMN status TO state", "is damaged"),
        ("garble", "results store"),
    ],
)
@pytest.mark.slow
def test_a_corrupted_store_on_resume_is_one_line(tmp_path, capsys, finished_sweep, damage, needle):
    import sqlite3

    store = finished_sweep / "store.sqlite"
    if damage == "garble":
        data = bytearray(store.read_bytes())
        data[100:4000] = b"\xff" * 3900
        store.write_bytes(bytes(data))
    else:
        with sqlite3.connect(store) as db:
            db.execute(damage)
    refused(["sweep", sweep_file(tmp_path), "--out", str(finished_sweep), "--no-progress"], capsys, needle)
    assert (finished_sweep / "results.csv").exists()  # nothing deleted for a store that cannot be used


def test_view_web_with_a_port_in_use_is_one_line(run_folder, capsys):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        for option in ("--port", "--web-viewer-port"):
            status, err = cli(["view", str(run_folder), "--web", option, str(port)], capsys, timeout_s=30)
            lines = err.strip().splitlines()
            assert status == 2 and lines == [lines[0]] and f"{option} {port}: cannot listen" in lines[0], err
    assert "web viewer:" not in capsys.readouterr().out  # no URL printed as if serving


# --- sizes --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "old, new, needle",
    [
        (
            "speeds_mps = [5.0]\nduration_s = 0.2",
            "speeds = { min_mps = 1, max_mps = 30, n = 1001 }\nduration_s = 50000.0",
            "above the limit 1e+10",
        ),
        ("speeds_mps = [5.0]", "speeds_mps = [" + ", ".join(["5.0"] * 10001) + "]", "above the limit 10000"),
        ("speeds_mps = [5.0]", "speeds = { min_mps = 1, max_mps = 30, n = 1.5 }", "n=1.5 must be an integer"),
        ("speeds_mps = [5.0]", 'speeds = { min_mps = 1, max_mps = 30, n = "2" }', "n='2' must be an integer"),
        ("speeds_mps = [5.0]", "speeds = { min_mps = true, max_mps = 30, n = 2 }", "speed grid True..30"),
    ],
)
def test_sizes_and_types_of_a_study_grid(tmp_path, capsys, old, new, needle):
    refused_study(tmp_path, capsys, old, new, needle)
