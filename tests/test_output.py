"""Whole-folder atomic writes (quartercar_mj.output.atomic_dir)."""

from __future__ import annotations

import pytest

from quartercar_mj.output import atomic_dir


def test_atomic_dir_replaces_only_on_success(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    (target / "old.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_dir(target) as tmp:
            (tmp / "half.txt").write_text("half")
            raise RuntimeError("cut")
    assert [p.name for p in tmp_path.iterdir()] == ["run"] and [p.name for p in target.iterdir()] == ["old.txt"]
    with atomic_dir(target) as tmp:
        (tmp / "new.txt").write_text("new")
    assert [p.name for p in tmp_path.iterdir()] == ["run"] and [p.name for p in target.iterdir()] == ["new.txt"]
    ref = tmp_path / "ref"
    ref.mkdir()
    assert target.stat().st_mode == ref.stat().st_mode  # the usual mode, not mkdtemp's 0700
