"""Regression tests of the red-team findings about code a file names, errors and bounds
(issue 23 part 7; the report ``redteam-b62f159``: F3, F4, F5, F11-F13, F17, F18, F25).

Each test reproduces the finding's minimal case and checks the fixed behaviour: one line on
stderr with the documented exit status, a user controller's failure named as its own, a
study that stores a failing case and goes on, a file that cannot make the program run code
it was not allowed to.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from quartercar_mj.app.cli import main
from quartercar_mj.errors import ControllerError, InputError
from quartercar_mj.params import vehicle
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

# A user's controller module whose mode selects one misbehaviour (the report's ctl/evil.py).
EVIL = """
import sys

from quartercar_mj.controllers import controller_factory


class Law:
    preview_samples = 0
    name = "evil"

    def __init__(self, mode):
        self.mode, self.k = mode, 0

    def reset(self):
        if self.mode == "reset-raises":
            raise RuntimeError("reset failed on purpose")

    def __call__(self, obs):
        self.k += 1
        if self.k > 5:
            if self.mode == "raise":
                raise ValueError("bug in my law")
            if self.mode == "sysexit":
                sys.exit(3)
            if self.mode == "recursion":
                def f():
                    return f()
                f()
            if self.mode == "kbint":
                raise KeyboardInterrupt
        return 0.0

    def internals(self):
        if self.mode == "int-badname":
            return {"a,b\\nc": 1.0}
        if self.mode == "int-str":
            return {"x": "abc"}
        if self.mode == "int-notdict":
            return 5
        return {}

    def describe(self):
        return "hello" if self.mode == "desc-notdict" else {"name": self.name}


@controller_factory
def make(*, vehicle, control_dt_s, mode="ok"):
    law = Law(mode)
    if mode == "prev-huge":
        law.preview_samples = 10**9
    if mode == "prev-str":
        law.preview_samples = "x"
    return law


@controller_factory
def factory_exit(*, vehicle, control_dt_s):
    sys.exit(0)


def undeclared(*, vehicle, control_dt_s, **params):
    open("CALLED", "w").close()
    return Law("ok")
"""


@pytest.fixture
def evil(tmp_path, monkeypatch):
    (tmp_path / "evil_law.py").write_text(EVIL)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    sys.modules.pop("evil_law", None)
    yield tmp_path
    sys.modules.pop("evil_law", None)


def _spec(mode: str, name: str = "evil_law:make", duration_s: float = 0.2) -> RunSpec:
    params = {"mode": mode} if name == "evil_law:make" else {}
    return RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec("curb"),
        speed_mps=10.0,
        duration_s=duration_s,
        controller=ControllerSpec(name=name, params=params),
    )


@pytest.mark.parametrize(
    ("mode", "needle"),
    [
        ("raise", r"'evil' of 'evil_law:make': __call__ at tick 5, t=0.050 s raised ValueError: bug in my law"),
        ("sysexit", r"__call__ at tick 5, t=0.050 s called sys.exit\(3\)"),
        ("recursion", r"__call__ at tick 5, t=0.050 s recursed without end \(RecursionError\)"),
        ("reset-raises", r"reset\(\) raised RuntimeError: reset failed on purpose"),
        ("int-badname", r"internals\(\) name 'a,b\\nc' must be letters"),
        ("int-str", r"internals\(\) value x='abc' is not a number"),
        ("int-notdict", r"internals\(\) returned int, not a mapping"),
        ("desc-notdict", r"describe\(\) returned str, not a mapping"),
        ("prev-huge", r"preview_samples=1000000000 must be an integer from 0 to 10000"),
        ("prev-str", r"preview_samples='x' must be an integer"),
    ],
)
def test_a_user_controllers_failure_is_its_own_error(evil, mode, needle):
    """F11, F12, F17, F25, F4 (preview_samples): the controller, the member, the tick."""
    with pytest.raises(ControllerError, match=needle):
        simulate(_spec(mode))


def test_a_factory_calling_sys_exit_is_its_error(evil):
    with pytest.raises(ControllerError, match=r"'evil_law:factory_exit': factory called sys.exit\(0\)"):
        simulate(_spec("ok", "evil_law:factory_exit"))


def test_the_command_line_prints_one_line_and_exits_2(evil, capsys):
    argv = ["run", "--controller", "evil_law:make", "--param", "mode=sysexit", "--duration", "0.2", "--no-log"]
    assert main([*argv, "--out", str(evil / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "called sys.exit(3)" in err and "internal error" not in err
    assert not (evil / "r").exists()


def test_ctrl_c_inside_a_run_prints_interrupted(evil, capsys):
    """F13: the line was 'quartercar: ' (str(KeyboardInterrupt()) is empty)."""
    argv = ["run", "--controller", "evil_law:make", "--param", "mode=kbint", "--duration", "0.2", "--no-log"]
    assert main([*argv, "--out", str(evil / "r")]) == 130
    assert capsys.readouterr().err == "quartercar: interrupted\n"


def test_an_undeclared_callable_is_never_called(evil):
    """F3: any installed callable taking **kwargs used to run with the file's params."""
    with pytest.raises(InputError, match="not declared a controller factory"):
        simulate(_spec("ok", "evil_law:undeclared"))
    assert not (evil / "CALLED").exists()
    victim = evil / "victim.txt"
    victim.write_text("precious")
    spec = ControllerSpec(name="logging:basicConfig", params={"filename": str(victim), "filemode": "w"})
    with pytest.raises(InputError, match="not declared a controller factory"):
        simulate(RunSpec(vehicle=vehicle("light"), road=RoadSpec("curb"), speed_mps=10.0, controller=spec))
    assert victim.read_text() == "precious"


STUDY = """
name = "faults"
vehicles = ["light"]
roads = ["curb"]
speeds_mps = [10]
duration_s = 0.5
reference = false
[[controllers]]
name = "passive"
[[controllers]]
label = "bad"
name = "evil_law:make"
params = { mode = "raise" }
"""


def test_a_study_file_may_not_name_a_module_unless_allowed(evil, capsys):
    """F3: the file is refused before the module is imported (its import would run code)."""
    (evil / "s.toml").write_text(STUDY.replace("evil_law:make", "evil_law:undeclared"))
    assert main(["sweep", str(evil / "s.toml"), "--out", str(evil / "o"), "--workers", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--allow-module evil_law" in err
    assert "evil_law" not in sys.modules and not (evil / "o").exists()


def test_a_rig_file_may_not_name_a_module_unless_allowed(evil):
    from quartercar_mj.rig.toml import load_rig_toml, load_sizing_toml

    (evil / "rig.toml").write_text('[validation]\ncontrollers = ["passive", "evil_law:make"]\n')
    with pytest.raises(InputError, match="--allow-module evil_law"):
        load_rig_toml(evil / "rig.toml")
    (evil / "plan.toml").write_text('controllers = ["evil_law:make"]\n')
    with pytest.raises(InputError, match="--allow-module evil_law"):
        load_sizing_toml(evil / "plan.toml")
    assert "evil_law" not in sys.modules
    assert load_rig_toml(evil / "rig.toml", allow_modules=("evil_law",))[1]["controllers"][1] == "evil_law:make"


def test_python_m_does_not_import_from_the_current_folder(tmp_path):
    """F3: ``python -m quartercar_mj`` put the cwd on sys.path; a helper beside a study ran."""
    (tmp_path / "helper_law.py").write_text("open('CODE_RAN', 'w').close()\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONSAFEPATH")}
    argv = ["run", "--controller", "helper_law:f", "--duration", "0.1", "--no-log"]
    proc = subprocess.run(
        [sys.executable, "-m", "quartercar_mj", *argv], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert proc.returncode == 2, proc.stderr
    assert "cannot import module 'helper_law'" in proc.stderr
    assert not (tmp_path / "CODE_RAN").exists()


@pytest.mark.slow
def test_a_failing_case_is_stored_as_failed_and_the_study_goes_on(evil, capsys):
    """F11/F12: one bad case aborted the whole study as an internal error."""
    import csv

    (evil / "s.toml").write_text(STUDY)
    argv = ["sweep", str(evil / "s.toml"), "--out", str(evil / "o"), "--workers", "1", "--no-progress"]
    assert main([*argv, "--allow-module", "evil_law"]) == 1
    out = capsys.readouterr().out
    assert "1 runs done, 1 failed" in out and "FAILED light curb 10 m/s: controller 'evil' of 'evil_law:make'" in out
    with open(evil / "o" / "results.csv") as f:
        rows = {r["label"]: r["status"] for r in csv.DictReader(f)}
    assert rows["passive"] == "ok"
    assert rows["bad"].startswith("failed: controller 'evil' of 'evil_law:make': __call__ at tick 5")


def test_the_compiled_loop_runs_in_chunks_with_the_same_result(monkeypatch):
    """F13: the compiled loop held the interpreter for a whole run (Ctrl-C ignored ~36 s);
    it now returns to Python every COMPILED_CHUNK_TICKS ticks, with the same run bit for bit."""
    from quartercar_mj import compiled, loop

    if not compiled.available():
        pytest.skip("the compiled loop is not available here")
    spec = RunSpec(
        vehicle=vehicle("light"), road=RoadSpec("sine"), speed_mps=10.0, duration_s=1.0,
        controller=ControllerSpec("lqr"),
    )  # fmt: skip
    whole = simulate(spec).trajectory
    calls = []
    kernel = compiled.kernel()

    def counting(*args):
        calls.append((args[2], args[3]))
        return kernel(*args)

    monkeypatch.setattr(loop, "COMPILED_CHUNK_TICKS", 30)
    monkeypatch.setattr(compiled, "kernel", lambda: counting)
    chunked = simulate(spec).trajectory
    assert len(calls) == -(-spec.n_ticks // 30) and all(end - start <= 30 for start, end in calls)
    for name in whole.names:
        assert np.array_equal(whole[name], chunked[name], equal_nan=True), name
