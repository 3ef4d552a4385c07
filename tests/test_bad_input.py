"""Bad input as a hostile or careless user gives it (issue 14), grouped by kind.

Every case ends in one line ``quartercar: error: ...`` and exit status 2 (bad input) or
1 (environment), never a traceback or a hang, and never costs a file of the user's.
"""

from __future__ import annotations

import json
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
    assert marker == {"command": "run", "format": 1}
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
    write_marker(out, "sweep")
    before = tree(out)
    refused(["sweep", sweep_file(tmp_path), "--out", str(out), "--no-progress"], capsys, "results store")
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
