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
