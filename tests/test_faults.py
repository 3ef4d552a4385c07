"""Regression tests of faults found by trying commit b62f159 as an adversarial user would
(issue 23 part 7): code a file names, errors and bounds. The labels F3, F4, ... number the
faults in that issue; each test's docstring says what the fault was, so the test stands alone.

Each test reproduces the finding's minimal case and checks the fixed behaviour: one line on
stderr with the documented exit status, a user controller's failure named as its own, a
study that stores a failing case and goes on, a file that cannot make the program run code
it was not allowed to.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

from quartercar_mj.app.cli import main
from quartercar_mj.errors import ControllerError, InputError
from quartercar_mj.params import vehicle
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

# A user's controller module whose mode selects one misbehaviour.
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


@pytest.mark.parametrize("name", ["", "a b", "evil_law:make", ".evil_law", "evil_law."])
def test_an_allowed_module_must_be_a_module_name(evil, capsys, name):
    """``--allow-module ''`` or ``'a b'`` was kept silently: a name no module has allows
    nothing, so a user who meant to allow a module got a refusal of the file instead."""
    (evil / "s.toml").write_text(STUDY)
    try:
        code = main(["sweep", str(evil / "s.toml"), "--out", str(evil / "o"), "--allow-module", name])
    except SystemExit as exc:  # argparse's refusal of a value its type refuses
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "is not a module name" in err[0], err
    assert "evil_law" not in sys.modules and not (evil / "o").exists()


@pytest.mark.slow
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


# --- bounds (F4, F5, F6, F14, F18, F24): every number checked where it enters ---


def test_validate_rig_size_rig_and_compare_tire_have_the_total_step_limit():
    """F6: 100 speeds at 99 999 s was ~1.5e11 physics steps of work, not refused (and
    compare-tire's 1000 speeds x 3 tires at 9999 s, 3e10)."""
    from quartercar_mj.rig.plan import ValidationPlan
    from quartercar_mj.rig.sizing import SizingPlan
    from quartercar_mj.spec import MAX_TOTAL_PHYSICS_STEPS
    from quartercar_mj.tire_comparison import TireComparison

    speeds = tuple(5.0 + 0.01 * i for i in range(100))
    for build in (
        lambda: ValidationPlan(duration_s=99999.0, speeds_mps=speeds),
        lambda: SizingPlan(vehicles=("light",), controllers=("passive",), duration_s=99999.0, speeds_mps=speeds),
        lambda: TireComparison(
            vehicle("light"), speeds_mps=tuple(1.0 + 0.01 * i for i in range(1000)), duration_s=9999.0
        ),
    ):
        with pytest.raises(InputError, match=re.escape(f"above the limit {MAX_TOTAL_PHYSICS_STEPS:.0e}")):
            build()
    with pytest.raises(InputError, match="20000 speeds, above the limit 10000"):
        ValidationPlan(duration_s=0.1, speeds_mps=tuple(1.0 + 1e-3 * i for i in range(20000)))


def test_a_csv_road_without_its_file_is_refused_before_the_validation_runs():
    """F24: the message came after 12 s of work and advised --road-csv, an option validate-rig lacks."""
    from quartercar_mj.rig.plan import ValidationPlan

    with pytest.raises(InputError, match=r"in the rig file's \[validation\] roads") as info:
        ValidationPlan(roads=(RoadSpec("csv"),))
    assert "--road-csv" not in str(info.value)


def test_workers_are_bounded_by_the_cores():
    """F5: --workers 100000 forked until the machine stalled."""
    from quartercar_mj.studies.execute import MAX_WORKERS_PER_CORE, make_executor

    cap = MAX_WORKERS_PER_CORE * (os.cpu_count() or 1)
    with pytest.raises(InputError, match=f"from 1 to {cap}"), make_executor(workers=100_000):
        pass
    with pytest.raises(InputError, match=f"from 1 to {cap}"), make_executor(workers=cap + 1):
        pass


def _write_study(path, extra: str = "", speeds: str = "[10]") -> None:
    path.write_text(
        f'name = "s"\nvehicles = ["light"]\nroads = ["curb"]\nspeeds_mps = {speeds}\nduration_s = 0.5\n'
        f'reference = false\ncontrollers = [{{ name = "passive" }}]\n{extra}'
    )


def test_a_grid_too_large_is_refused_from_its_axes_before_any_cell_is_built(tmp_path, monkeypatch):
    """F4: a 5 KB study of 3 axes x 300 values built 2.7e7 cells before the size check."""
    from quartercar_mj.studies import toml

    def no_cells(axes):
        raise AssertionError("the grid's cells were built before its size was checked")

    monkeypatch.setattr(toml, "_product", no_cells)
    axis = "[" + ", ".join(str(15000 + i) for i in range(300)) + "]"
    grid = f"[grid]\nvehicle = {{ k_s_Npm = {axis}, c_s_Nspm = {axis}, m_s_kg = {axis} }}\n"
    _write_study(tmp_path / "s.toml", grid)
    with pytest.raises(InputError, match="asks for 27,000,000 runs"):
        toml.study_from_toml(tmp_path / "s.toml")


@pytest.mark.parametrize("where", ["top", "grid"])
def test_a_seed_numpy_cannot_take_is_bad_input(tmp_path, where):
    """F14: seed = 2**64 passed the check (>= 0) and ended in an internal OverflowError."""
    from quartercar_mj.studies.toml import study_from_toml

    extra = "seed = 18446744073709551616\n" if where == "top" else "[grid]\nseed = [18446744073709551616]\n"
    _write_study(tmp_path / "s.toml", extra)
    with pytest.raises(InputError, match=r"from 0 to 2\*\*63 - 1"):
        study_from_toml(tmp_path / "s.toml")


def test_a_speed_listed_twice_is_refused(tmp_path):
    """F18: speeds_mps = [10, 10.0] stored the same run twice in results.csv."""
    from quartercar_mj.studies.toml import study_from_toml

    _write_study(tmp_path / "s.toml", speeds="[10, 10.0]")
    with pytest.raises(InputError, match="lists the same speed twice"):
        study_from_toml(tmp_path / "s.toml")


def test_vehicles_that_format_alike_get_distinct_labels(tmp_path):
    """F18: k_s_Npm = [15000, 15000.000001] were both 'light k_s_Npm=15000' (one figure)."""
    from quartercar_mj.studies.toml import study_from_toml

    _write_study(tmp_path / "s.toml", "[grid]\nvehicle = { k_s_Npm = [15000, 15000.000001, 20000] }\n")
    labels = study_from_toml(tmp_path / "s.toml").vehicle_labels()
    assert sorted(labels.values()) == [
        "light k_s_Npm=15000.0",
        "light k_s_Npm=15000.000001",
        "light k_s_Npm=20000",
    ]


@pytest.mark.slow
def test_numpy_warnings_do_not_lengthen_a_failure(tmp_path):
    """F15: --q-diag 1e308,... printed numpy's RuntimeWarning and its source line first."""
    argv = ["run", "--duration", "0.1", "--no-log", "--controller", "lqr", "--q-diag", "1e308,0,0,0"]
    proc = subprocess.run(
        [sys.executable, "-m", "quartercar_mj", *argv, "--out", str(tmp_path / "r")], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert proc.stderr == "quartercar: error: weight Q has non-finite entries\n"


@pytest.mark.slow
def test_mujocos_warning_does_not_lengthen_a_failure(tmp_path):
    """F15: compare-tire --physics-dt 0.01 printed MuJoCo's QACC warning and a blank line first."""
    argv = ["compare-tire", "--duration", "1", "--speeds", "10", "--no-progress", "--no-log", "--physics-dt", "0.01"]
    argv += ["--tires", "ideal,contact", "--out", str(tmp_path / "c")]
    proc = subprocess.run([sys.executable, "-m", "quartercar_mj", *argv], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("quartercar: error: contact model"), proc.stderr


def test_a_shaker_bandwidth_beyond_computation_is_bad_input(tmp_path):
    """F14: shaker_bandwidth_Hz = 1e300 ended in an internal LinAlgError (the servo design overflowed)."""
    from quartercar_mj.plants.rig import shaker_gains
    from quartercar_mj.rig_spec import RigSpec

    with pytest.raises(InputError, match=r"servo gain kp=inf N/m, above 1e\+15 N/m"):
        shaker_gains(RigSpec(shaker_bandwidth_Hz=1e300))
    assert all(np.isfinite(shaker_gains(RigSpec())))


def test_a_road_csv_out_of_order_is_refused_at_its_first_bad_row(tmp_path):
    """F23: a 64 MiB file of '0,0' rows was parsed whole into tuples (3.3 GB) before the
    order check; the first row out of order is now refused where it is read."""
    from quartercar_mj.roads import load_csv

    (tmp_path / "zeros.csv").write_text("0,0\n" * 100_000)
    with pytest.raises(InputError, match=r"line 2: distance_m must start at >= 0 and increase strictly"):
        load_csv(tmp_path / "zeros.csv")
    (tmp_path / "ok.csv").write_text("distance_m,height_m\n0,0\n0.5,0.01\n1.5,-0.02\n")
    road = load_csv(tmp_path / "ok.csv")
    assert road.distance_m.tolist() == [0.0, 0.5, 1.5] and road.raw_height_m.tolist() == [0.0, 0.01, -0.02]


@pytest.mark.slow
def test_a_study_writes_utf_8_whatever_the_locale(tmp_path):
    """F20: under LC_ALL=C (no UTF-8 coercion) a label 'passiv ü' ended in an internal
    UnicodeEncodeError writing results.csv in the locale's encoding."""
    (tmp_path / "s.toml").write_text(
        'name = "uni"\nvehicles = ["light"]\nroads = ["curb"]\nspeeds_mps = [10]\nduration_s = 0.5\n'
        'reference = false\n[[controllers]]\nlabel = "passiv \\u00fc"\nname = "passive"\n',
        encoding="utf-8",
    )
    env = {**os.environ, "LC_ALL": "C", "PYTHONCOERCECLOCALE": "0", "PYTHONUTF8": "0"}
    argv = ["sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--workers", "1", "--no-progress"]
    proc = subprocess.run([sys.executable, "-m", "quartercar_mj", *argv], env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "passiv \u00fc" in (tmp_path / "o" / "results.csv").read_text(encoding="utf-8")


@pytest.mark.slow
def test_a_full_standard_output_is_not_called_a_full_disk(tmp_path):
    """F20: `run > /dev/full` said 'the disk is full: nothing was left behind that looks
    complete' although the run's folder was complete (only its summary was lost)."""
    from quartercar_mj.viz.validate import check_path

    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    argv = ["run", "--duration", "0.2", "--no-log", "--out", str(tmp_path / "r")]
    with open("/dev/full", "w") as full:
        proc = subprocess.run(
            [sys.executable, "-m", "quartercar_mj", *argv], stdout=full, stderr=subprocess.PIPE, text=True
        )
    assert proc.returncode == 1
    assert proc.stderr == "quartercar: error: cannot write to standard output: No space left on device\n"
    assert all(r.ok for r in check_path(tmp_path / "r"))
