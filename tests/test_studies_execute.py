"""The study executor under faults: lost workers, a dead coordinator, Ctrl-C and resume.

The faults are real: controllers in ``tests/data/fault_laws.py`` SIGKILL the worker
process that builds them, and the coordinator is a real ``quartercar sweep`` process
signalled from here.
"""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quartercar_mj.app.cli import main
from quartercar_mj.params import vehicle
from quartercar_mj.spec import ControllerSpec, RoadSpec
from quartercar_mj.store import Store
from quartercar_mj.studies.execute import WORKER_DIED, make_executor, pending_groups, run_studies
from quartercar_mj.studies.grid import Study, Variant
from quartercar_mj.studies.table import study_rows

DATA = Path(__file__).resolve().parent / "data"
PASSIVE = Variant("passive", ControllerSpec("passive"))


@pytest.fixture
def on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(DATA))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(DATA), os.environ.get("PYTHONPATH", "")]))


def _study(name: str, *variants: Variant, speeds=(2.0, 4.0, 6.0)) -> Study:
    return Study(name, name, (vehicle("light"),), (RoadSpec("sine"),), speeds, (PASSIVE, *variants), duration_s=0.5)


def _metrics(study: Study, store: Store) -> list[str]:
    # repr: NaN (J of a law without an objective) compares equal to itself this way.
    return [
        repr((r["label"], r["speed_mps"], r["status"], r["rms_zdd_s_mps2"], r["J"])) for r in study_rows(study, store)
    ]


def test_a_worker_killed_mid_case_costs_that_case_one_retry(on_path, tmp_path):
    flag = tmp_path / "killed-once"
    study = _study("once", Variant("k", ControllerSpec("fault_laws:kill_once", params={"flag": str(flag)})))
    with Store(tmp_path / "a.sqlite") as store, make_executor(workers=2) as ex:
        outcome = run_studies([study], store, ex, progress=False)
        killed = _metrics(study, store)
    assert flag.exists()  # a worker really died
    assert (outcome.runs_done, outcome.runs_failed, outcome.runs_skipped) == (6, 0, 0)
    # The same study where nothing dies (the flag exists now): identical results.
    with Store(tmp_path / "b.sqlite") as store, make_executor(workers=2) as ex:
        run_studies([study], store, ex, progress=False)
        assert _metrics(study, store) == killed
    assert all("'ok'" in row for row in killed)


def test_a_case_that_kills_its_worker_twice_is_stored_as_failed(on_path, tmp_path):
    good = _study("good", speeds=(2.0, 4.0))
    bad = _study("bad", Variant("k", ControllerSpec("fault_laws:kill_always")), speeds=(3.0,))
    with Store(tmp_path / "s.sqlite") as store, make_executor(workers=2) as ex:
        outcome = run_studies([good, bad], store, ex, progress=False)
        assert (outcome.runs_done, outcome.runs_failed) == (2, 2)
        assert outcome.failed == ("light sine 3 m/s (2 runs)",)
        statuses = {r["label"]: r["status"] for r in study_rows(bad, store)}
        assert statuses == {"passive": WORKER_DIED, "k": WORKER_DIED}
        # Resuming retries the failed case (and only it).
        assert [g.speed_mps for g in pending_groups([good, bad], store)] == [3.0]


def test_the_command_line_exits_1_and_lists_failed_cases(on_path, tmp_path, capsys):
    toml = tmp_path / "s.toml"
    toml.write_text(
        'name = "bad"\nvehicles = ["light"]\nroads = ["sine"]\nspeeds_mps = [2.0, 4.0]\nduration_s = 0.5\n'
        'controllers = [{ label = "k", name = "fault_laws:kill_always" }]\n'
    )
    argv = ["sweep", str(toml), "--out", str(tmp_path / "out"), "--workers", "2", "--no-progress"]
    assert main([*argv, "--allow-module", "fault_laws"]) == 1
    out = capsys.readouterr().out
    assert "0 runs done, 2 failed, 0 skipped" in out
    assert out.count("FAILED light sine") == 2


def _children(pid: int) -> list[int]:
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has exited; only its parent's reaping is left


def _sweep(tmp_path: Path, seconds: float, speeds: str) -> subprocess.Popen:
    toml = tmp_path / "slow.toml"
    toml.write_text(
        f'name = "slow"\nvehicles = ["light"]\nroads = ["sine"]\nspeeds_mps = [{speeds}]\nduration_s = 0.5\n'
        f'controllers = [{{ label = "slow", name = "fault_laws:slow", params = {{ seconds = {seconds} }} }}]\n'
    )
    cmd = [sys.executable, "-m", "quartercar_mj", "sweep", str(toml), "--out", str(tmp_path / "out"), "--workers", "2"]
    cmd += ["--allow-module", "fault_laws"]
    # SIGINT at its default in the child, whatever this runner was started with (a job
    # started with "&" by a shell without job control ignores SIGINT, and children inherit it).
    return subprocess.Popen(
        [*cmd, "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _wait(pred, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.05)
    return pred()


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_exit_within_5_s_of_the_coordinators_death(on_path, tmp_path, sig):
    proc = _sweep(tmp_path, 60.0, "2.0, 4.0, 6.0")
    try:
        assert _wait(lambda: len(_children(proc.pid)) >= 2, 30.0), proc.stderr.read() if proc.poll() else ""
        workers = _children(proc.pid)
        os.kill(proc.pid, sig)
        proc.wait(10)
        assert _wait(lambda: not any(_alive(w) for w in workers), 5.0), [w for w in workers if _alive(w)]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def _stored(db: Path, controller: str = "fault_laws:slow") -> int:
    """Stored runs of ``controller`` (the store also holds each speed's reference LQR run)."""
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1) as con:
            rows = con.execute("SELECT spec_json FROM runs").fetchall()
    except sqlite3.Error:
        return 0
    return sum(json.loads(r[0])["controller"]["name"] == controller for r in rows)


@pytest.mark.slow
def test_ctrl_c_stops_in_one_line_and_the_study_resumes(on_path, tmp_path, capsys):
    proc = _sweep(tmp_path, 1.0, "1.0, 2.0, 3.0, 4.0, 5.0, 6.0")
    db = tmp_path / "out" / "store.sqlite"
    try:
        assert _wait(lambda: _stored(db) >= 2, 60.0)
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130
    assert err.count("\n") == 1 and err.startswith("quartercar: interrupted: ") and "resume" in err, err
    before = _stored(db)
    assert 2 <= before < 6  # six runs: one variant at six speeds
    toml = tmp_path / "slow.toml"
    argv = ["sweep", str(toml), "--out", str(tmp_path / "out"), "--workers", "2", "--no-progress"]
    assert main([*argv, "--allow-module", "fault_laws"]) == 0
    out = capsys.readouterr().out
    assert f"{6 - before} runs done, 0 failed, {before} skipped (already stored)" in out
    assert _stored(db) == 6 and _stored(db, "lqr") == 6  # every case exactly once, and its reference


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_a_real_dask_cluster_survives_a_lost_worker(on_path, tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1; one worker is
    SIGKILLed mid-study; the cluster reschedules its tasks and the study's results equal
    a local run's."""
    import threading

    dask = str(Path(sys.executable).with_name("dask"))
    address = f"tcp://127.0.0.1:{_free_port()}"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(DATA), os.environ.get("PYTHONPATH", "")])}
    common = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env, "cwd": tmp_path}
    port = address.rsplit(":", 1)[1]
    sched = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"], **common)
    workers = [
        subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard"], **common)
        for _ in range(2)
    ]
    study = _study(
        "dask", Variant("slow", ControllerSpec("fault_laws:slow", params={"seconds": 2.0})), speeds=(1.0, 2.0, 3.0, 4.0)
    )
    try:
        from dask.distributed import Client

        client = Client(address, timeout=60)
        client.wait_for_workers(2, timeout=60)
        outcome: list = []

        def go() -> None:  # the study, in its own thread (SQLite objects stay in theirs)
            with Store(tmp_path / "dask.sqlite") as store, make_executor(address) as ex:
                outcome.append(run_studies([study], store, ex, progress=False))
                outcome.append(_metrics(study, store))

        runner = threading.Thread(target=go)
        runner.start()
        # Kill a worker while it is inside a case (each takes >= 2 s).
        assert _wait(lambda: all(client.processing().values()) and len(client.processing()) == 2, 60.0)
        time.sleep(0.5)
        workers[0].kill()
        runner.join(120)
        assert not runner.is_alive() and len(outcome) == 2
        assert (outcome[0].runs_done, outcome[0].runs_failed) == (8, 0)
        on_dask = outcome[1]
        assert workers[0].wait(5) == -signal.SIGKILL
        client.close()
    finally:
        for p in [*workers, sched]:
            p.kill()
            p.wait(10)
    with Store(tmp_path / "local.sqlite") as store, make_executor(workers=2) as ex:
        run_studies([study], store, ex, progress=False)
        assert _metrics(study, store) == on_dask
