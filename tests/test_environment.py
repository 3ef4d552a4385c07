"""``quartercar_mj.environment``: the running environment against ``requirements.lock``."""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

from quartercar_mj.environment import DEFAULT_LOCK, lock_status, read_lock
from quartercar_mj.record import software_versions

NUMPY = metadata.version("numpy")


def _lock(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "requirements.lock"
    path.write_text(text)
    return path


def test_the_checkouts_lock_pins_the_libraries_that_set_the_numbers():
    names = {p.name for p in read_lock(DEFAULT_LOCK)}
    assert {"mujoco", "numpy", "scipy", "numba", "control", "rerun-sdk", "pytest"} <= names


def test_a_lock_of_the_installed_versions_matches(tmp_path):
    lock = _lock(tmp_path, f"numpy=={NUMPY} \\\n    --hash=sha256:00\n    # via quartercar-mj\n")
    status = lock_status(lock)
    assert status.matches and status.pins == 1
    assert status.line() == "matches requirements.lock (1 packages)"


def test_another_version_or_a_missing_package_differs(tmp_path):
    lock = _lock(tmp_path, "numpy==0.0.1 \\\n    --hash=sha256:00\nno-such-package-xyz==1.0\n")
    status = lock_status(lock)
    assert not status.matches
    assert status.differing == (("numpy", NUMPY, "0.0.1"), ("no-such-package-xyz", "not installed", "1.0"))
    assert status.line().startswith("differs from requirements.lock in 2 of 2 packages: numpy")


def test_pins_whose_markers_do_not_hold_here_are_skipped(tmp_path):
    text = f"numpy==0.0.1 ; python_full_version < '3.0'\nnumpy=={NUMPY} ; python_full_version >= '3.0'\n"
    assert lock_status(_lock(tmp_path, text)).matches


def test_run_records_name_the_lock_state():
    versions = software_versions()
    assert versions["numba"] == metadata.version("numba")
    assert versions["lock"] == lock_status().line()


def test_quartercar_env_says_whether_the_lock_matches(tmp_path, capsys):
    from quartercar_mj.app import cli

    assert cli.main(["env", "--lock", str(_lock(tmp_path, f"numpy=={NUMPY}\n"))]) == 0
    out = capsys.readouterr().out
    assert f"numpy          {NUMPY}" in out and "matches requirements.lock (1 packages)" in out
    assert cli.main(["env", "--lock", str(_lock(tmp_path, "numpy==0.0.1\n"))]) == 1
    assert f"numpy: installed {NUMPY}, locked 0.0.1" in capsys.readouterr().out


def test_quartercar_env_refuses_a_missing_lock_in_one_line(tmp_path, capsys):
    from quartercar_mj.app import cli

    assert cli.main(["env", "--lock", str(tmp_path / "nope.lock")]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("quartercar: error: cannot read lock file") and captured.err.count("\n") == 1
