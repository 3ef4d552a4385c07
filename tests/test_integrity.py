"""SHA256SUMS manifests and ``quartercar check``.

Reference: GNU coreutils ``sha256sum`` (the manifest format, checked with ``sha256sum -c``
when the tool is on the machine) and ``hashlib.sha256``.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess

import pytest

from quartercar_mj import params, viz
from quartercar_mj.app.cli import main
from quartercar_mj.app.output import write_run
from quartercar_mj.atomic import write_marker
from quartercar_mj.integrity import SUMS_NAME, sha256_of, verify_sums, write_sums
from quartercar_mj.sim import simulate
from quartercar_mj.spec import RoadSpec, RunSpec
from quartercar_mj.viz.validate import check_path, verify_rrd


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    result = simulate(RunSpec(vehicle=params.vehicle("light"), road=RoadSpec("curb"), duration_s=1.0))
    return write_run(result, tmp_path_factory.mktemp("i") / "run")


def _copy(run_dir, tmp_path):
    return shutil.copytree(run_dir, tmp_path / "copy")


def test_manifest_lists_every_file_with_its_digest(run_dir):
    lines = (run_dir / SUMS_NAME).read_text().splitlines()
    listed = {line.split("  ", 1)[1]: line.split("  ", 1)[0] for line in lines}
    files = sorted(p.name for p in run_dir.iterdir() if p.name != SUMS_NAME)
    assert sorted(listed) == files
    for name, digest in listed.items():
        assert digest == hashlib.sha256((run_dir / name).read_bytes()).hexdigest()
    assert all(c.ok for c in verify_sums(run_dir))


def test_manifest_is_sha256sum_format(run_dir):
    """GNU coreutils is part of every Debian base system (the CI machine)."""
    proc = subprocess.run(["sha256sum", "--check", "--strict", SUMS_NAME], cwd=run_dir, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_flip_the_rrd_tools_miss_is_caught(tmp_path):
    """RRD has no checksums: find a payload byte whose flip ``rerun rrd verify`` and a full
    decode accept, and show the manifest catches it. A 12 s run's recording: there about
    half of evenly spread single-byte flips pass rerun's checks (10 of 19 measured)."""
    result = simulate(RunSpec(vehicle=params.vehicle("light"), road=RoadSpec("curb"), duration_s=12.0))
    run_dir = write_run(result, tmp_path / "run")
    data = (run_dir / viz.RUN_RRD).read_bytes()
    for i in range(1, 40):
        bad = bytearray(data)
        bad[int(len(data) * i / 40)] ^= 0xFF
        copy = shutil.copytree(run_dir, tmp_path / f"flip{i}")
        (copy / viz.RUN_RRD).write_bytes(bytes(bad))
        if verify_rrd(copy / viz.RUN_RRD).ok:
            break
    else:
        pytest.fail("every flip was caught by rerun itself: no silent corruption to test against")
    entry = {c.name: c for c in verify_sums(copy)}[viz.RUN_RRD]
    assert not entry.ok and entry.detail.startswith("differs")
    report = {r.path.name: r for r in check_path(copy)}
    assert not report[viz.RUN_RRD].ok and report["run.json"].ok


def test_missing_file_and_malformed_line(run_dir, tmp_path):
    copy = _copy(run_dir, tmp_path)
    (copy / "model.xml").unlink()
    with open(copy / SUMS_NAME, "a") as f:
        f.write("not a manifest line\n")
    checks = verify_sums(copy)
    assert [c.detail for c in checks if not c.ok] == ["missing", "malformed SHA256SUMS line"]


def test_default_listing_skips_hidden_own_manifests_and_excluded(tmp_path):
    (tmp_path / "a.txt").write_text("a")
    (tmp_path / ".a.txt.partial-x").write_text("partial")
    (tmp_path / "store.sqlite").write_text("db")
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "f.png").write_bytes(b"png")
    run = tmp_path / "runs" / "r1"
    run.mkdir(parents=True)
    (run / "run.json").write_text("{}")
    write_sums(run)
    write_sums(tmp_path, exclude=("store.sqlite",))
    assert [c.name for c in verify_sums(tmp_path)] == ["a.txt", "figures/f.png"]
    assert sha256_of(tmp_path / "a.txt") == hashlib.sha256(b"a").hexdigest()
    reports = {r.path.relative_to(tmp_path).as_posix(): r.ok for r in check_path(tmp_path)}
    # a temporary file left inside a finished folder is not covered by its manifest: it fails;
    # and in a folder whose marker names no study or comparison, neither a store nor a
    # nested manifest is exempt from the folder's listing
    assert reports == {
        "a.txt": True,
        "figures/f.png": True,
        "runs/r1/run.json": False,
        "runs/r1/SHA256SUMS": False,
        "store.sqlite": False,
        ".a.txt.partial-x": False,
    }
    write_marker(tmp_path, "sweep")  # a study's folder: its store is exempt (written after the manifest)
    write_sums(tmp_path, exclude=("store.sqlite",))
    reports = {r.path.relative_to(tmp_path).as_posix(): r.ok for r in check_path(tmp_path)}
    assert "store.sqlite" not in reports and reports["quartercar-output.json"]
    assert not reports["runs/r1/SHA256SUMS"]  # a study holds no runs with their own manifests


def test_check_cli(run_dir, tmp_path, capsys):
    assert main(["check", str(run_dir)]) == 0
    out = capsys.readouterr().out
    assert "all files passed" in out and "1 file verified" in out and "CRCs checked" in out
    copy = _copy(run_dir, tmp_path)
    (copy / "trajectory.csv").write_text("t_s\n0\n")
    assert main(["check", str(copy)]) == 1
    assert "FAIL" in capsys.readouterr().out


@pytest.mark.parametrize("make", ["missing", "wrong-kind", "empty"])
def test_check_cli_bad_input(tmp_path, capsys, make):
    path = tmp_path / "x"
    if make == "wrong-kind":
        path = tmp_path / "x.txt"
        path.write_text("x")
    elif make == "empty":
        path.mkdir()
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("quartercar: error: ") and err.count("\n") == 1


@pytest.mark.parametrize("damage", ["deleted", "emptied", "binary"])
def test_a_damaged_manifest_fails_the_check(run_dir, tmp_path, capsys, damage):
    """Tampering that also removes, empties or garbles the manifest is a failure, not a pass."""
    copy = _copy(run_dir, tmp_path)
    with open(copy / "trajectory.csv", "a") as f:
        f.write("1,2,3\n")
    if damage == "deleted":
        (copy / SUMS_NAME).unlink()
    elif damage == "emptied":
        (copy / SUMS_NAME).write_text("")
    else:
        (copy / SUMS_NAME).write_bytes(b"\xff\xfe\x00garbage")
    bad = {r.path.name for r in check_path(copy) if not r.ok}
    # without a usable manifest no file is verified: the tampered one fails as unlisted
    assert bad == {SUMS_NAME} if damage == "deleted" else {SUMS_NAME, "trajectory.csv"} <= bad
    assert main(["check", str(copy)]) == 1
    assert "FAIL" in capsys.readouterr().out
