"""Faults with files, folders, stores and child processes, found by trying commit b62f159 as
an adversarial user would (issue 23 part 7; labels F1, F2, F7-F10, F16, F19, F21, F22, F26
and the MJCF include number them there, and each section says what the fault was).

Each test builds the finding's reproduction and asserts the fixed behaviour: a bad target
or folder is one line ``quartercar: error: ...`` with exit status 2 and costs no file of
the user's; ``check`` fails what it cannot vouch for and passes what GNU ``sha256sum -c``
accepts.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import sqlite3
import stat
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

from quartercar_mj.app.cli import main
from quartercar_mj.atomic import (
    OUTPUT_MARKER,
    atomic_file,
    check_output_dir,
    locked_study_dir,
    open_study_dir,
    write_marker,
)
from quartercar_mj.errors import InputError
from quartercar_mj.integrity import SUMS_NAME, write_sums
from quartercar_mj.store import Store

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


def cli(argv: list[str], capsys) -> tuple[int, str, str]:
    """``quartercar argv`` in this process: (exit status, stdout, stderr)."""
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse
        status = exc.code
    got = capsys.readouterr()
    return status, got.out, got.err


def refused(argv: list[str], capsys, needle: str) -> str:
    """Assert one error line containing ``needle`` and exit status 2; return the line."""
    status, _out, err = cli(argv, capsys)
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and lines[0].startswith("quartercar: error: "), (status, err)
    assert needle in lines[0], lines[0]
    return lines[0]


def tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def copy_of(folder: Path, tmp_path: Path, name: str = "copy") -> Path:
    return Path(shutil.copytree(folder, tmp_path / name, symlinks=True))


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("faults") / "run"
    assert main(["run", "--duration", "0.2", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def study_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("study") / "tiny.toml"
    path.write_text(SWEEP_TOML)
    return path


@pytest.fixture(scope="module")
def sweep_folder(tmp_path_factory, study_file) -> Path:
    out = tmp_path_factory.mktemp("faults") / "sweep"
    assert main(["sweep", str(study_file), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    return out


def sweep(study_file: Path, out: Path) -> list[str]:
    return ["sweep", str(study_file), "--out", str(out), "--workers", "1", "--no-progress"]


def check(folder: Path, capsys) -> tuple[int, list[str]]:
    status, out, _err = cli(["check", str(folder)], capsys)
    return status, [line for line in out.splitlines() if line.startswith("FAIL")]


# --- F1: a screenshot never replaces a device node, FIFO, socket or link -----------------


def _specials(tmp_path: Path) -> dict[str, Path]:
    made = {"fifo": tmp_path / "shot_fifo.png", "link": tmp_path / "link.png", "socket": tmp_path / "s.png"}
    os.mkfifo(made["fifo"])
    (tmp_path / "target.png").write_bytes(b"mine")
    made["link"].symlink_to(tmp_path / "target.png")
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(made["socket"]))
    sock.close()
    if os.geteuid() == 0:  # a null device of our own (c 1 3), never the system's
        made["device"] = tmp_path / "mynull"
        os.mknod(made["device"], 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    return made


def test_screenshot_refuses_a_target_that_is_not_a_regular_file(tmp_path, capsys):
    rrd = tmp_path / "any.rrd"
    rrd.write_bytes(b"junk")
    for kind, target in _specials(tmp_path).items():
        before = os.lstat(target)
        refused(["view", str(rrd), "--screenshot", str(target)], capsys, "not a regular file")
        after = os.lstat(target)
        assert (after.st_mode, after.st_ino) == (before.st_mode, before.st_ino), kind
    assert (tmp_path / "target.png").read_bytes() == b"mine"


def test_atomic_file_never_renames_onto_a_special_file(tmp_path):
    for kind, target in _specials(tmp_path).items():
        mode = os.lstat(target).st_mode
        with pytest.raises(InputError, match="not replacing it"), atomic_file(target) as tmp:
            tmp.write_bytes(b"png")
        assert os.lstat(target).st_mode == mode, kind
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []  # no temporary left


def test_atomic_file_refuses_a_fifo_that_appears_during_the_write(tmp_path):
    target = tmp_path / "out.png"
    with pytest.raises(InputError, match="not a regular file"), atomic_file(target) as tmp:
        tmp.write_bytes(b"png")
        os.mkfifo(target)
    assert stat.S_ISFIFO(os.lstat(target).st_mode)


# --- F16: a recording the viewer cannot read is refused before the viewer starts --------


def test_screenshot_of_a_corrupt_or_truncated_recording_is_refused(run_folder, tmp_path, capsys):
    corrupt = tmp_path / "corrupt.rrd"
    corrupt.write_bytes(b"junk\n")
    truncated = tmp_path / "trunc.rrd"
    truncated.write_bytes((run_folder / "run.rrd").read_bytes()[:3000])
    for rrd in (corrupt, truncated):
        png = tmp_path / f"{rrd.stem}.png"
        refused(["view", str(rrd), "--screenshot", str(png)], capsys, "is not a readable recording")
        assert not png.exists()


# --- F2: replacing a folder never deletes a file of the user's ----------------------------


@pytest.mark.parametrize("make", ["hidden-partial", "hidden-old-folder"])
def test_run_refuses_a_folder_holding_a_users_dot_file(tmp_path, capsys, make):
    out = tmp_path / "r"
    assert cli(["run", "--duration", "0.05", "--no-log", "--out", str(out)], capsys)[0] == 0
    if make == "hidden-partial":
        (out / ".my-notes.partial-keep").write_text("mine")
    else:
        (out / ".thesis.old-v2").mkdir()
        (out / ".thesis.old-v2" / "chapter1.tex").write_text("ch1")
    before = tree(out)
    refused(["run", "--duration", "0.05", "--no-log", "--out", str(out)], capsys, "does not write")
    assert tree(out) == before


def test_run_replaces_a_folder_holding_its_own_interrupted_temporary(tmp_path, capsys):
    out = tmp_path / "r"
    assert cli(["run", "--duration", "0.05", "--no-log", "--out", str(out)], capsys)[0] == 0
    # What a run killed inside atomic_file leaves: mkstemp's name for run.json.
    fd, name = tempfile.mkstemp(prefix=".run.json.partial-", suffix=".json", dir=out)
    os.close(fd)
    assert cli(["run", "--duration", "0.05", "--no-log", "--out", str(out)], capsys)[0] == 0
    assert not Path(name).exists()


@pytest.mark.parametrize(
    "command, user_file",
    [
        ("sweep", "figures/my-own-plot.png"),
        ("validate-rig", "drives/my-measured-road.csv"),
        ("validate-rig", "runs/mine/run.json"),
        ("compare-tire", "metrics-my-notes.png"),
        ("compare-tire", "runs/mine/x/run.json"),
    ],
)
def test_a_wildcard_output_name_is_the_commands_only_if_its_folder_listed_it(tmp_path, command, user_file):
    out = tmp_path / "o"
    out.mkdir()
    write_marker(out, command)
    write_sums(out, [OUTPUT_MARKER])  # a finished earlier output: its manifest lists what it wrote
    (out / user_file).parent.mkdir(parents=True, exist_ok=True)
    (out / user_file).write_text("mine")
    with pytest.raises(InputError, match="does not write"):
        check_output_dir(out, command)
    # Listed by the folder's own manifest (the previous run wrote it): the command's.
    listing = out / Path(user_file).parent if user_file.startswith("runs/") else out
    write_sums(listing, [Path(user_file).name] if listing != out else [user_file])
    check_output_dir(out, command)


def test_sweep_keeps_a_users_figure_in_its_figures_folder(sweep_folder, study_file, tmp_path, capsys):
    out = copy_of(sweep_folder, tmp_path)
    (out / "figures" / "my-own-plot.png").write_bytes(b"mine")
    before = tree(out)
    refused(sweep(study_file, out), capsys, "'figures/my-own-plot.png'")
    assert tree(out) == before


# --- F7: a directory where a file belongs -----------------------------------------------


@pytest.mark.parametrize("name", [SUMS_NAME, "sweep.rrd", "store.sqlite"])
def test_a_directory_named_like_an_output_file_refuses_the_folder_before_deleting(
    sweep_folder, study_file, tmp_path, capsys, name
):
    out = copy_of(sweep_folder, tmp_path)
    (out / name).unlink()
    (out / name).mkdir()
    before = tree(out)
    refused(sweep(study_file, out), capsys, f"holds {name!r}")
    assert tree(out) == before  # results.csv, results.parquet, sweep.rrd all kept


# --- F8: one command at a time per study folder -----------------------------------------


def test_one_process_may_reopen_the_folder_it_holds(tmp_path):
    out = tmp_path / "s"
    with locked_study_dir(out, "sweep") as held:
        assert open_study_dir(out, "sweep") == held  # its own lock: not another command's


def test_an_interrupted_folder_recording_no_files_falls_back_to_the_patterns(tmp_path):
    out = tmp_path / "o"
    (out / "drives").mkdir(parents=True)
    write_marker(out, "validate-rig")  # a writer that records no files, interrupted before its manifest
    (out / "drives" / "d.csv").write_text("x")
    check_output_dir(out, "validate-rig")
    write_sums(out, ["quartercar-output.json"])  # a manifest that does not list it: not the command's
    with pytest.raises(InputError, match="drives/d.csv"):
        check_output_dir(out, "validate-rig")


def test_the_lock_is_held_by_another_process_and_ends_with_it_not_its_children(tmp_path, capsys, study_file):
    out = tmp_path / "s"
    # A holder that forks a child (as a study forks its pool workers) and outlives nothing.
    code = (
        "import os, sys, time\n"
        "from quartercar_mj.atomic import locked_study_dir\n"
        "with locked_study_dir(sys.argv[1], 'sweep'):\n"
        "    child = os.fork()\n"
        "    if child == 0:\n"
        "        time.sleep(60)\n"
        "        os._exit(0)\n"
        "    print(child, flush=True)\n"
        "    time.sleep(60)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE, text=True)
    child = 0
    try:
        assert proc.stdout is not None
        child = int(proc.stdout.readline())
        refused(sweep(study_file, out), capsys, "in use by another quartercar command")
        proc.kill()  # SIGKILL: the kernel drops the lock with the process
        proc.wait(10)
        assert Path(f"/proc/{child}").exists() or sys.platform != "linux"  # its child lives on
        with locked_study_dir(out, "sweep"):
            pass
    finally:
        proc.kill()
        proc.wait(10)
        if child:
            with contextlib.suppress(ProcessLookupError):
                os.kill(child, 9)


def test_a_journal_that_vanishes_during_the_folder_check_is_not_an_error(tmp_path, monkeypatch):
    out = tmp_path / "s"
    out.mkdir()
    write_marker(out, "sweep")
    (out / "store.sqlite-journal").write_bytes(b"")
    real = os.lstat

    def vanished(path, *args, **kwargs):  # listed by os.walk, gone by the lstat (another writer's)
        if str(path).endswith("-journal"):
            raise FileNotFoundError(2, "No such file or directory", str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(os, "lstat", vanished)
    check_output_dir(out, "sweep")


# --- F9: a resumed study removes the temporaries of the run that was killed -------------


def test_a_resume_removes_the_killed_runs_temporaries_and_the_folder_checks(sweep_folder, study_file, tmp_path, capsys):
    out = copy_of(sweep_folder, tmp_path)
    # What a coordinator killed while drawing leaves: atomic_dir's and atomic_file's names.
    partial = Path(tempfile.mkdtemp(prefix=".figures.partial-", dir=out))
    (partial / "tiny-light-sine.png").write_bytes(b"half a figure")
    fd, name = tempfile.mkstemp(prefix=".results.csv.partial-", suffix=".csv", dir=out)
    os.close(fd)
    assert check(out, capsys)[0] == 1  # as the kill left it
    status, stdout, _ = cli(sweep(study_file, out), capsys)
    assert status == 0, stdout
    assert not partial.exists() and not Path(name).exists()
    assert check(out, capsys) == (0, [])


# --- F10: check vouches only for what the folder's command leaves unlisted ----------------


@pytest.mark.parametrize("name", ["store.sqlite", "store.sqlite-wal"])
def test_check_fails_a_store_added_to_a_run_folder(run_folder, tmp_path, capsys, name):
    out = copy_of(run_folder, tmp_path)
    (out / name).write_bytes(os.urandom(4096))
    status, fails = check(out, capsys)
    assert status == 1 and len(fails) == 1 and f"{name}  " in fails[0], fails


def test_check_fails_a_subfolder_with_its_own_manifest_in_a_run_folder(run_folder, tmp_path, capsys):
    out = copy_of(run_folder, tmp_path)
    (out / "extra").mkdir()
    (out / "extra" / "p.bin").write_text("payload")
    with open(out / "extra" / SUMS_NAME, "w") as sums:
        subprocess.run(["sha256sum", "p.bin"], cwd=out / "extra", stdout=sums, check=True)
    status, fails = check(out, capsys)
    assert status == 1 and {f.split()[1] for f in fails} == {str(out / "extra" / n) for n in ("p.bin", SUMS_NAME)}


def test_check_still_passes_a_studys_store_unlisted(sweep_folder, capsys):
    assert (sweep_folder / "store.sqlite").is_file()
    assert check(sweep_folder, capsys) == (0, [])


# --- F26: manifests as GNU sha256sum writes them ------------------------------------------


@pytest.mark.parametrize("odd", ["\u2028", "\x85", "\x0c", "\x1c", "\u2029"])
def test_check_accepts_a_gnu_manifest_of_names_that_splitlines_would_split(run_folder, tmp_path, capsys, odd):
    out = copy_of(run_folder, tmp_path)
    name = f"note{odd}x.txt"
    (out / name).write_text("hi")
    with open(out / SUMS_NAME, "ab") as sums:  # GNU coreutils writes the line (the reference)
        subprocess.run(["sha256sum", name], cwd=out, stdout=sums, check=True)
    subprocess.run(["sha256sum", "-c", "--quiet", SUMS_NAME], cwd=out, check=True)
    assert check(out, capsys) == (0, [])


def test_a_manifest_of_a_name_with_a_newline_is_written_as_gnu_reads_it(tmp_path, capsys):
    folder = tmp_path / "f"
    folder.mkdir()
    for name in ("a\nb.txt", "back\\slash.txt", "plain.txt"):
        (folder / name).write_text(name)
    write_sums(folder)
    subprocess.run(["sha256sum", "-c", "--quiet", SUMS_NAME], cwd=folder, check=True)
    expected = subprocess.run(
        ["sha256sum", "a\nb.txt", "back\\slash.txt", "plain.txt"], cwd=folder, capture_output=True, check=True
    ).stdout
    assert (folder / SUMS_NAME).read_bytes() == expected
    assert check(folder, capsys) == (0, [])


# --- F19: names too long are refused before the simulation --------------------------------


def test_a_run_folder_name_too_long_is_refused_before_simulating(tmp_path, capsys, monkeypatch):
    import quartercar_mj.sim

    def never(*args, **kwargs):
        raise AssertionError("simulated before refusing the output name")

    monkeypatch.setattr(quartercar_mj.sim, "simulate", never)
    name = "c" * 250  # a legal name, but its temporary '.NAME.partial-XXXXXXXX' is not
    assert len(name) <= os.pathconf(tmp_path, "PC_NAME_MAX")
    refused(["run", "--duration", "1", "--no-log", "--out", str(tmp_path / name)], capsys, "too long")


def test_a_study_whose_figure_names_are_too_long_is_refused_before_any_run(tmp_path, capsys):
    study = tmp_path / "long.toml"
    study.write_text(SWEEP_TOML.replace('name = "tiny"', f'name = "{"a" * 240}"'))
    refused(sweep(study, tmp_path / "s"), capsys, "too long")
    assert not (tmp_path / "s").exists()


# --- F21: a database that is not a results store is never adopted -------------------------


def _foreign_db(path: Path) -> None:
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE users(name)")
        db.execute("INSERT INTO users VALUES ('ada')")
    db.close()


def test_the_store_refuses_an_unrelated_sqlite_database(tmp_path):
    path = tmp_path / "store.sqlite"
    _foreign_db(path)
    before = path.read_bytes()
    with pytest.raises(InputError, match="not a quartercar results store"):
        Store(path)
    assert path.read_bytes() == before


def test_a_sweep_refuses_an_unrelated_database_in_its_folder(sweep_folder, study_file, tmp_path, capsys):
    out = copy_of(sweep_folder, tmp_path)
    (out / "store.sqlite").unlink()
    _foreign_db(out / "store.sqlite")
    before = tree(out)
    refused(sweep(study_file, out), capsys, "not a quartercar results store")
    assert tree(out) == before


# --- the MJCF include: every file MuJoCo opens is checked first ---------------------------


@contextlib.contextmanager
def _unblocking(fifos: list[Path], within_s: float = 30.0):
    """Open each FIFO's writing end as soon as something reads it, and close it at once: a
    reader that should never have opened it (a regression) gets an end of file instead of
    blocking the suite for ever."""
    stop = threading.Event()

    def watch() -> None:
        deadline = time.monotonic() + within_s
        while not stop.is_set() and time.monotonic() < deadline:
            for fifo in fifos:
                try:
                    os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
                except OSError:  # ENXIO: no reader (the fixed behaviour), or gone
                    pass
            time.sleep(0.05)

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


@pytest.mark.parametrize("kind", ["include-fifo", "include-huge", "nested-fifo", "mesh-fifo"])
def test_a_file_the_mjcf_names_is_checked_like_the_top_file(tmp_path, capsys, kind):
    from quartercar_mj.plants.ideal import IDEAL_SCENE

    scene = Path(IDEAL_SCENE)
    models = Path(shutil.copytree(scene.parent, tmp_path / "models"))
    top = (models / scene.name).read_text()
    bad = models / ("bad.stl" if kind == "mesh-fifo" else "bad.xml")
    if kind == "include-huge":
        with open(bad, "wb") as f:
            f.truncate((16 << 20) + 1)  # sparse: one byte over the limit, no disk used
    else:
        os.mkfifo(bad)
    extra = {
        "include-fifo": '<include file="bad.xml"/>',
        "include-huge": '<include file="bad.xml"/>',
        "nested-fifo": '<include file="inner.xml"/>',
        "mesh-fifo": '<asset><mesh name="m" file="bad.stl"/></asset>',
    }[kind]
    (models / "inner.xml").write_text('<mujoco><include file="bad.xml"/></mujoco>')
    model = models / "m.xml"
    assert top.count("</mujoco>") == 1
    model.write_text(top.replace("</mujoco>", f"{extra}</mujoco>"))
    with _unblocking([bad] if kind != "include-huge" else []):
        line = refused(
            ["run", "--duration", "0.05", "--no-log", "--mjcf", str(model), "--out", str(tmp_path / "o")], capsys, ""
        )
    assert repr(str(bad)) in line and ("not a regular file" in line or "above the limit" in line), line


# --- F22: the viewer dies with the command, however it dies ------------------------------


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(c) for c in text.split()]


def _listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG and /proc are Linux's")
def test_sigkill_of_view_web_takes_its_viewer_down(run_folder):
    from quartercar_mj.viz.viewer import free_ports

    port, web_port = free_ports(2)
    proc = subprocess.Popen(
        [sys.executable, "-m", "quartercar_mj", "view", str(run_folder), "--web"]
        + ["--port", str(port), "--web-viewer-port", str(web_port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    viewers: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while not (_listening(port) and (viewers := _children(proc.pid))):
            assert proc.poll() is None and time.monotonic() < deadline, "the viewer did not start"
            time.sleep(0.2)
        proc.kill()
        proc.wait(10)
        deadline = time.monotonic() + 5
        while any(Path(f"/proc/{v}").exists() and "Z" not in _state(v) for v in viewers) or _listening(port):
            assert time.monotonic() < deadline, f"viewer {viewers} outlived the killed command"
            time.sleep(0.1)
    finally:
        proc.kill()
        for v in viewers:  # only if the test failed: the orphan we started
            if Path(f"/proc/{v}").exists():
                os.kill(v, 9)


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "Z"


def test_marker_records_the_figures_a_study_writes(sweep_folder):
    marker = json.loads((sweep_folder / OUTPUT_MARKER).read_text())
    assert marker["files"] == sorted(f"figures/{p.name}" for p in (sweep_folder / "figures").iterdir())
