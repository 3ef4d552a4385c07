"""Whole-folder atomic writes (quartercar_mj.app.output.atomic_dir)."""

from __future__ import annotations

import pytest

from quartercar_mj.app.cli import main
from quartercar_mj.atomic import atomic_dir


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


def test_unwritable_output_is_refused_before_the_run(tmp_path, monkeypatch, capsys):
    """A folder that cannot be written (permission denied, read-only mount) is bad input,
    found before simulating rather than as a traceback after it."""
    import quartercar_mj.atomic as output
    import quartercar_mj.sim as sim

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    def must_not_run(*args, **kwargs):
        raise AssertionError("simulated although the output cannot be written")

    monkeypatch.setattr(output.tempfile, "mkdtemp", denied)
    monkeypatch.setattr(sim, "simulate", must_not_run)
    assert main(["run", "--duration", "0.2", "--no-log", "--out", str(tmp_path / "a" / "b")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("quartercar: error: output directory") and err.count("\n") == 1
    assert "cannot write into" in err
    assert "Permission denied" in err and not (tmp_path / "a").exists()
