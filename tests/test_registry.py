"""Controllers by name: the built-in ones and a user's own, defined outside the package.

The user's controller is the documented example ``docs/examples/skyhook_law.py``
(``F = -c_sky zd_s``), run by ``module:callable`` name, by an entry point and by
:func:`quartercar_mj.registry.register`.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quartercar_mj import registry
from quartercar_mj.app.cli import main
from quartercar_mj.errors import InputError
from quartercar_mj.params import vehicle
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples"
NAME = "skyhook_law:skyhook"


@pytest.fixture
def on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(EXAMPLES), os.environ.get("PYTHONPATH", "")]))


def _spec(**ctrl) -> RunSpec:
    return RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec("sine"),
        speed_mps=2.0,
        duration_s=1.0,
        controller=ControllerSpec(**ctrl),
    )


def test_a_module_callable_controller_runs_with_its_parameters(on_path):
    result = simulate(_spec(name=NAME, params={"c_sky_Nspm": 3000.0}))
    traj = result.trajectory
    # The law itself, tick by tick: the command is -c_sky times the measured chassis rate.
    assert np.allclose(traj["force_cmd_N"], -3000.0 * traj["zd_s_mps"], rtol=0, atol=1e-9)
    assert np.abs(traj["force_cmd_N"]).max() > 1.0
    assert result.controller_info == {"name": "skyhook", "c_sky_Nspm": 3000.0}
    assert "ctrl.skyhook_N" in traj


@pytest.mark.slow
def test_the_command_line_takes_the_name_and_params(on_path, tmp_path):
    out = tmp_path / "run"
    argv = ["run", "--controller", NAME, "--param", "c_sky_Nspm=2500", "--road", "sine", "--speed", "2"]
    proc = subprocess.run(
        [sys.executable, "-m", "quartercar_mj", *argv, "--duration", "0.5", "--no-log", "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    record = json.loads((out / "run.json").read_text())
    assert record["spec"]["controller"]["params"] == [["c_sky_Nspm", 2500.0]]
    with open(out / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    assert all(abs(float(r["force_cmd_N"]) + 2500.0 * float(r["zd_s_mps"])) < 1e-3 for r in rows)


def test_a_sweep_runs_a_user_controller_from_the_toml(on_path, tmp_path):
    toml = tmp_path / "user.toml"
    toml.write_text(
        'name = "user"\nvehicles = ["light"]\nroads = ["sine"]\nspeeds_mps = [2.0]\nduration_s = 1.0\n'
        'controllers = [{ label = "skyhook", name = "skyhook_law:skyhook", params = { c_sky_Nspm = 1500 } }]\n'
    )
    out = tmp_path / "sweep"
    argv = ["sweep", str(toml), "--out", str(out), "--workers", "1", "--no-progress"]
    assert main([*argv, "--allow-module", "skyhook_law"]) == 0
    with open(out / "results.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["label"] == "skyhook"]
    assert len(rows) == 1 and rows[0]["controller.name"] == NAME
    assert float(rows[0]["norm_response"]) != 0.0


def test_compare_tire_runs_a_user_controller(on_path, tmp_path):
    out = tmp_path / "cmp"
    argv = ["compare-tire", "--controller", NAME, "--param", "c_sky_Nspm=1000", "--speeds", "5"]
    argv += ["--tires", "ideal,contact", "--duration", "1", "--no-log", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    assert (out / "runs" / NAME / "5mps-contact" / "run.json").exists()


def test_the_rig_validation_plan_takes_a_user_controller(on_path):
    from quartercar_mj.rig.plan import ValidationPlan

    assert ValidationPlan(controllers=("passive", NAME)).controllers == ("passive", NAME)


def test_an_entry_point_names_a_controller(on_path, tmp_path, monkeypatch):
    dist = tmp_path / "site" / "mylaws-1.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: mylaws\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(f"[{registry.ENTRY_POINT_GROUP}]\nsky = {NAME}\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    assert "sky" in registry.controller_names()
    result = simulate(_spec(name="sky", params={"c_sky_Nspm": 100.0}))
    assert result.controller_info["c_sky_Nspm"] == 100.0


def test_register_from_python(on_path, monkeypatch):
    import skyhook_law

    monkeypatch.setitem(registry.USER, "mine", skyhook_law.skyhook)
    assert simulate(_spec(name="mine")).controller_info["c_sky_Nspm"] == 2000.0
    with pytest.raises(InputError, match="new non-empty name"):
        registry.register("lqr", skyhook_law.skyhook)


@pytest.mark.parametrize(
    ("ctrl", "needle"),
    [
        ({"name": "no_such_module_xyz:f"}, "cannot import module 'no_such_module_xyz'"),
        ({"name": "skyhook_law:nope"}, "has no 'nope'"),
        ({"name": "skyhook_law:Skyhook", "params": {"c_sky_Nspm": 1.0}}, "not declared a controller factory"),
        ({"name": NAME, "params": {"zeta": 1.0}}, "rejects its parameters"),
        ({"name": "json:dumps"}, "not declared a controller factory"),
        ({"name": "logging:basicConfig", "params": {"filename": "x"}}, "not declared a controller factory"),
        ({"name": "lqr", "params": {"c": 1.0}}, "takes no params"),
        ({"name": "nope"}, "unknown controller 'nope'"),
    ],
)
def test_bad_user_controllers_are_input_errors(on_path, ctrl, needle):
    with pytest.raises(InputError, match=needle):
        registry.make_controller(ControllerSpec(**ctrl), vehicle("light"), 0.01)


def test_a_factory_returning_no_controller_is_refused(on_path, monkeypatch):
    monkeypatch.setitem(registry.USER, "bad", lambda **kw: 42.0)
    with pytest.raises(InputError, match="returned float, which does not implement"):
        registry.make_controller(ControllerSpec(name="bad"), vehicle("light"), 0.01)


def test_bad_names_on_the_command_line_are_one_line(on_path, capsys):
    assert main(["run", "--controller", "no_such_module_xyz:f", "--duration", "0.1", "--no-log"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("quartercar: error: controller 'no_such_module_xyz:f'") and err.count("\n") == 1


def test_builtin_designs_are_computed_once_and_handed_out_as_copies():
    """A study designs the same controller for every road and speed: the design is kept,
    each call gets its own copy, and a run of one copy leaves the next untouched."""
    import numpy as np

    from quartercar_mj import registry, sim
    from quartercar_mj.params import vehicle
    from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

    v = vehicle("light")
    spec = RunSpec(
        vehicle=v, road=RoadSpec("curb"), speed_mps=10.0, duration_s=0.5, controller=ControllerSpec("gpc-explicit")
    )
    first = registry.make_controller(spec.controller, v, 0.01)
    key = (spec.controller, v, 0.01)
    assert key in registry._DESIGNED
    second = registry.make_controller(spec.controller, v, 0.01)
    assert first is not second and first is not registry._DESIGNED[key]
    a = sim.simulate(spec, controller=first).trajectory["force_N"]
    b = sim.simulate(spec, controller=second).trajectory["force_N"]
    assert np.array_equal(a, b)
    lqr = [registry.make_controller(ControllerSpec("lqr"), v, 0.01) for _ in range(2)]
    assert np.array_equal(lqr[0].K, lqr[1].K) and lqr[0].K is not lqr[1].K
