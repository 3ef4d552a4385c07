"""Regression tests of the last faults found by trying commit b62f159 as an adversarial user
would (issue 23 part 7: F6, F20, F23; the trade-off folder's road files), each run as the user
ran it; each test's docstring says what the fault was, so the test stands alone."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from quartercar_mj.app.cli import main
from quartercar_mj.errors import InputError

QC = [sys.executable, "-m", "quartercar_mj"]
MJCF = Path(__file__).resolve().parents[1] / "quartercar_mj" / "mjcf"


def test_the_validation_plan_counts_the_mechanism_runs_in_its_step_limit():
    """F6: the total-step limit counted 2 runs a case (car, rig); the mechanism checks
    run 3 more (friction off, the real-time target's latency, one tick late)."""
    from quartercar_mj.rig.plan import MECHANISM_RUNS, ValidationPlan
    from quartercar_mj.spec import MAX_TOTAL_PHYSICS_STEPS

    # 30 cases of 1e8 steps (1e5 s at the 1 ms step): 60 car and rig runs are 6e9 steps,
    # within the limit; with the mechanism runs 150 runs are 1.5e10, above it.
    speeds = tuple(5.0 + 0.5 * i for i in range(30))
    common = dict(controllers=("passive",), roads=(ValidationPlan().roads[0],), speeds_mps=speeds)
    per_run = 1e5 / 1e-3
    assert 2 * 30 * per_run <= MAX_TOTAL_PHYSICS_STEPS < (2 + MECHANISM_RUNS) * 30 * per_run
    ValidationPlan(duration_s=1e5, physics_dt_s=1e-3, mechanism_checks=False, **common)
    with pytest.raises(InputError, match=r"150 runs of 1e\+08 physics steps"):
        ValidationPlan(duration_s=1e5, physics_dt_s=1e-3, **common)


def _c_locale() -> dict[str, str]:
    return {**os.environ, "LC_ALL": "C", "LANG": "C", "PYTHONCOERCECLOCALE": "0", "PYTHONUTF8": "0"}


@pytest.mark.slow
def test_a_run_folder_is_written_as_utf_8_whatever_the_locale(tmp_path):
    """F20: under LC_ALL=C (no UTF-8 coercion) a model naming a geom 'gelände' ended in an
    internal UnicodeEncodeError writing model.xml in the locale's encoding."""
    (tmp_path / "quartercar_ideal.xml").write_bytes((MJCF / "quartercar_ideal.xml").read_bytes())
    scene = (MJCF / "scene_ideal.xml").read_text(encoding="utf-8").replace('name="ground"', 'name="gel\u00e4nde"')
    (tmp_path / "scene.xml").write_text(scene, encoding="utf-8")
    argv = ["run", "--mjcf", str(tmp_path / "scene.xml"), "--duration", "0.2", "--out", str(tmp_path / "r")]
    proc = subprocess.run([*QC, *argv], env=_c_locale(), capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert 'name="gel\u00e4nde"' in (tmp_path / "r" / "model.xml").read_text(encoding="utf-8")
    check = subprocess.run([*QC, "check", str(tmp_path / "r")], env=_c_locale(), capture_output=True, text=True)
    assert check.returncode == 0, check.stdout + check.stderr


@pytest.mark.parametrize("tmpdir", ["file", "missing"])
def test_a_tmpdir_the_viewer_cannot_use_is_one_line_exit_1(tmp_path, capsys, monkeypatch, tmpdir):
    """F20: TMPDIR naming a file made the viewer panic (status 102), reported as an
    internal error with a wrong hint (no Vulkan driver)."""
    assert main(["run", "--duration", "0.2", "--out", str(tmp_path / "r")]) == 0
    (tmp_path / "h.py").write_text("x = 1\n")
    bad = tmp_path / ("h.py" if tmpdir == "file" else "nowhere")
    monkeypatch.setenv("TMPDIR", str(bad))
    capsys.readouterr()
    code = main(["view", str(tmp_path / "r"), "--screenshot", str(tmp_path / "s.png")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1, err
    assert f"TMPDIR={str(bad)!r}" in err[0] and "internal error" not in err[0] and "Vulkan" not in err[0]
    assert ("is not a directory" if tmpdir == "file" else "does not exist") in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["h.py", "r"]  # no screenshot, no temporary


# --- F23: the road CSV streamed, NumPy's parser with the csv reader's verdicts ------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from quartercar_mj import roads  # noqa: E402

_CELL = st.one_of(
    st.sampled_from(["0", "1", "0.5", "-0.1", " 2 ", "1_0", "nan", "inf", "1e308", "1e999", "x", "", "#", '"1"']),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(alphabet='0123456789.,e-+ #"\t\r\x00\x0c\u2028', max_size=6),
)
_ROW = st.lists(_CELL, min_size=0, max_size=3).map(",".join)
_END = st.sampled_from(["\n", "\r\n", "\r"])
_TEXT = st.one_of(
    # mostly valid profiles: increasing distances, maybe a header and comments
    st.builds(
        lambda head, steps, end: head + "".join(f"{sum(steps[:i])!r},{0.01 * i!r}{end}" for i in range(len(steps))),
        st.sampled_from(["", "distance_m,height_m\n", "# road\n\ndistance_m,height_m\n"]),
        st.lists(st.floats(0.001, 10.0), min_size=1, max_size=8),
        _END,
    ),
    st.lists(st.tuples(_ROW, _END), max_size=10).map(lambda rows: "".join(r + e for r, e in rows)),
)


def _reference(text: str):
    import io

    try:
        return roads._checked_rows(Path("r.csv"), io.StringIO(text, newline=""))
    except InputError as exc:
        return str(exc)


@settings(max_examples=300, deadline=None)
@given(text=_TEXT)
def test_the_fast_reader_takes_only_what_the_csv_reader_takes_with_the_same_numbers(text):
    import io

    import numpy as np

    fast = roads._fast_rows(io.StringIO(text, newline=""))
    if fast is None:
        return  # the csv reader decides (and names the line)
    want = _reference(text)
    assert not isinstance(want, str), (text, want)
    np.testing.assert_array_equal(fast, want.reshape(-1, 2))
    assert fast.dtype == want.dtype


def test_a_plain_profile_never_needs_the_row_by_row_reader(tmp_path, monkeypatch):
    def slow(*args):
        raise AssertionError("the csv reader was used")

    monkeypatch.setattr(roads, "_checked_rows", slow)
    n = 3 * roads.CSV_CHUNK_CHARS // 20  # several chunks
    body = "".join(f"{0.01 * i!r},{0.001 * (i % 7)!r}\r\n" for i in range(n))
    (tmp_path / "r.csv").write_text("# measured\n\ndistance_m,height_m\r\n" + body, encoding="utf-8", newline="")
    road = roads.load_csv(tmp_path / "r.csv")
    assert road.distance_m.size == n and road.distance_m[-1] == 0.01 * (n - 1)
    assert road.raw_height_m[:8].tolist() == [0.001 * (i % 7) for i in range(8)]


def test_a_bad_row_past_the_first_chunk_is_named_by_its_line(tmp_path):
    n = 2 * roads.CSV_CHUNK_CHARS // 10
    rows = [f"{i},0\n" for i in range(n)]
    rows[n - 3] = "5,0\n"  # out of order, far into the file
    (tmp_path / "r.csv").write_text("distance_m,height_m\n" + "".join(rows))
    with pytest.raises(InputError, match=rf"line {n - 1}: distance_m must start at >= 0 and increase strictly"):
        roads.load_csv(tmp_path / "r.csv")
    (tmp_path / "r.csv").write_bytes(b"0,0\n1,0\n2,\xff\n")
    with pytest.raises(InputError, match="is not a text file"):
        roads.load_csv(tmp_path / "r.csv")


# --- trade-off: its road files recorded in the marker before they appear -----------------


def _small_trade():
    from quartercar_mj.params import vehicle
    from quartercar_mj.tradeoff import TradeOff, default_sweep

    light = vehicle("light")
    return TradeOff(
        light, "C", 20.0, (default_sweep("passive", light),), points=2, seeds=(0, 1), duration_s=2.0, settle_s=0.5
    )


def test_a_killed_carpet_lists_its_road_files_and_a_users_file_there_is_never_taken(tmp_path, monkeypatch):
    """trade-off wrote roads/*.csv without recording them: a folder killed before its
    manifest fell back to the pattern roads/*.csv, and a user's own roads/mine.csv was then
    taken for the command's (and listed in the next manifest)."""
    import json

    from quartercar_mj.app import tradeoff as app_tradeoff

    trade = _small_trade()

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(app_tradeoff, "run_studies", killed)
    out = tmp_path / "c"
    with pytest.raises(KeyboardInterrupt):
        app_tradeoff.write_trade_off(trade, out, workers=1, progress=False)
    marker = json.loads((out / "quartercar-output.json").read_text(encoding="utf-8"))
    own = [f"roads/{n}" for n in trade.road_names()]
    assert marker["files"] == sorted(own) and all((out / f).is_file() for f in own)
    assert not (out / "SHA256SUMS").exists()
    (out / "roads" / "mine.csv").write_text("0,0\n1,0\n")
    with pytest.raises(InputError, match="roads/mine.csv"):
        app_tradeoff.write_trade_off(trade, out, workers=1, progress=False)
    assert (out / "roads" / "mine.csv").read_text() == "0,0\n1,0\n"
    # Without the user's file the killed carpet resumes in its folder.
    (out / "roads" / "mine.csv").unlink()
    calls = []
    monkeypatch.setattr(app_tradeoff, "run_studies", lambda *a, **k: calls.append(a) or killed())
    with pytest.raises(KeyboardInterrupt):
        app_tradeoff.write_trade_off(trade, out, workers=1, progress=False)
    assert calls


@pytest.mark.slow
def test_a_finished_carpet_lists_only_its_own_files(tmp_path):
    from quartercar_mj.app.tradeoff import write_trade_off

    trade = _small_trade()
    out, _ = write_trade_off(trade, tmp_path / "c", workers=1, progress=False)
    listed = sorted(line.split("  ", 1)[1] for line in (out / "SHA256SUMS").read_text().splitlines())
    want = ["SUMMARY.md", "quartercar-output.json", "trade-off.csv", "trade-off.png"]
    assert listed == sorted([*want, *(f"roads/{n}" for n in trade.road_names())])
    check = subprocess.run([*QC, "check", str(out)], capture_output=True, text=True)
    assert check.returncode == 0, check.stdout + check.stderr
