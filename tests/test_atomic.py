"""Single-file atomic writes (viz.atomic)."""

from __future__ import annotations

import pytest

from quartercar_mj.atomic import atomic_file


def test_atomic_file_keeps_old_file_on_failure(tmp_path):
    target = tmp_path / "x.rrd"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_file(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("cut")
    assert target.read_text() == "old" and list(tmp_path.iterdir()) == [target]
    with atomic_file(target) as tmp:
        tmp.write_text("new")
    assert target.read_text() == "new" and list(tmp_path.iterdir()) == [target]
    ref = tmp_path / "ref"
    ref.write_text("")
    assert target.stat().st_mode == ref.stat().st_mode  # the usual mode, not mkstemp's 0600
