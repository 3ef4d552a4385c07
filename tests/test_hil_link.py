"""The injected link (quartercar_mj.link, docs/hil.md "Latency and loss as a study
dimension"): latency in ticks and seeded command loss, in the ordinary loop, a sweep file,
``hil serve`` and ``hil map``.

References: the one-tick-late run of ``validate-rig`` (quartercar_mj.rig.cases.run_case,
its OneTickLate wrapper); a command sequence shifted by hand; a binomial bound on the
number of lost ticks.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from test_hil import PythonLoop, plant_side

from quartercar_mj.controllers import Controller
from quartercar_mj.errors import InputError
from quartercar_mj.hil.client import run_controller
from quartercar_mj.link import LinkedController
from quartercar_mj.params import vehicle
from quartercar_mj.registry import make_controller
from quartercar_mj.rig.cases import CaseTask, objective_of, run_case
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec


def _spec(controller: str = "passive", duration_s: float = 1.0, **more) -> RunSpec:
    return RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec(kind="curb"),
        speed_mps=10.0,
        controller=ControllerSpec(name=controller),
        duration_s=duration_s,
        **more,
    )


class Script(Controller):
    """Commands ``10 * (k + 1)`` N at tick ``k`` and remembers them."""

    name = "script"

    def reset(self) -> None:
        self.sent: list[float] = []

    def __call__(self, obs) -> float:
        self.sent.append(10.0 * (len(self.sent) + 1))
        return self.sent[-1]


@pytest.mark.slow
def test_one_tick_of_injected_latency_is_validate_rigs_one_tick_late_run():
    # validate-rig's reported effect "one tick of extra latency" on a rig case (its
    # OneTickLate wrapper around the case's controller) against the same spec run with
    # latency_ticks=1: within 1 % (the same run, so in fact equal).
    spec = RunSpec(
        vehicle=vehicle("light"),
        road=RoadSpec(kind="curb"),
        speed_mps=10.0,
        controller=ControllerSpec(name="lqr-preview"),
        duration_s=1.5,
        plant="rig",
    )
    _, effects, _, _ = run_case(CaseTask("curb", spec, mechanism=True, latency=True))
    (late,) = [e for e in effects if e.name.startswith("one tick of extra latency")]
    linked = objective_of(simulate(dataclasses.replace(spec, latency_ticks=1)))[0]
    assert late.changed != late.value  # the latency matters for this law
    assert abs(linked - late.changed) <= 0.01 * abs(late.changed)


@pytest.mark.parametrize("latency", [0, 1, 3])
def test_latency_applies_each_command_that_many_ticks_late(latency):
    spec = _spec(duration_s=0.2, latency_ticks=latency)
    script = Script()
    applied = simulate(spec, controller=script).trajectory["force_N"]
    # By hand: nothing for the first ticks (zero held), then the commands shifted.
    want = np.array([0.0] * latency + script.sent[: len(script.sent) - latency])
    np.testing.assert_array_equal(applied, want)


def test_loss_holds_the_last_force_is_seeded_and_near_its_rate():
    rate, n = 0.3, 200
    spec = _spec(duration_s=n * 0.01, loss_rate=rate, seed=4)
    script = Script()
    applied = simulate(spec, controller=script).trajectory["force_N"]
    sent = np.asarray(script.sent)
    arrived = applied == sent
    held = ~arrived
    # A lost tick holds the force before (zero at the start); none other differs.
    prev = np.concatenate([[0.0], applied[:-1]])
    np.testing.assert_array_equal(applied[held], prev[held])
    lost = int(held.sum())
    assert simulate(spec, controller=Script()).controller_info["link"]["lost_commands"] == lost
    sd = math.sqrt(n * rate * (1 - rate))
    assert abs(lost - n * rate) < 5 * sd  # binomial, 5 sigma
    # The same seed loses the same ticks; another seed others.
    again = simulate(spec, controller=Script()).trajectory["force_N"]
    np.testing.assert_array_equal(again, applied)
    other = simulate(dataclasses.replace(spec, seed=5), controller=Script()).trajectory["force_N"]
    assert not np.array_equal(other, applied)


def test_the_link_is_left_out_of_the_key_at_its_defaults_and_recorded_otherwise():
    plain = _spec("lqr")
    assert "latency_ticks" not in plain.to_dict() and "loss_rate" not in plain.to_dict()
    linked = dataclasses.replace(plain, latency_ticks=2, loss_rate=0.1)
    assert linked.to_dict()["latency_ticks"] == 2 and linked.key() != plain.key()
    result = simulate(dataclasses.replace(linked, duration_s=0.1))
    link = dict(result.controller_info["link"])
    lost = link.pop("lost_commands")  # counted against the trajectory in the loss test
    assert link == {"latency_ticks": 2, "loss_rate": 0.1} and 0 <= lost <= result.spec.n_ticks


@pytest.mark.parametrize(
    "field,value", [("latency_ticks", -1), ("latency_ticks", 1.5), ("loss_rate", 1.0), ("loss_rate", math.nan)]
)
def test_a_bad_link_is_refused(field, value):
    with pytest.raises(InputError):
        _spec(**{field: value})
    with pytest.raises(InputError):
        LinkedController(Script(), **{"latency_ticks": 0, "loss_rate": 0.0, field: value}, seed=0)


def test_the_command_line_refuses_a_bad_link_in_one_line(tmp_path, capsys):
    from quartercar_mj.app import cli

    for option in (["--loss-rate", "1"], ["--latency-ticks", "-2"], ["--loss-rate", "nan"]):
        try:
            code = cli.main(["run", "--duration", "0.1", "--out", str(tmp_path / "o"), *option])
        except SystemExit as exc:  # argparse's refusal of a value its type refuses
            code = exc.code
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1, err
        assert not (tmp_path / "o").exists()
    for argv in (["--max-latency-ticks", "101"], ["--loss-rates", "0.1,1.5"], ["--controllers", "nope"]):
        code = cli.main(["hil", "map", "--duration", "0.1", "--out", str(tmp_path / "m"), *argv])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1, (argv, err)
        assert not (tmp_path / "m").exists()


def test_a_sweep_file_gives_every_run_the_link(tmp_path):
    from quartercar_mj.studies.toml import study_from_toml

    path = tmp_path / "s.toml"
    path.write_text(
        'name = "link"\nvehicles = ["light"]\nroads = ["curb"]\nspeeds_mps = [10]\n'
        'latency_ticks = 2\nloss_rate = 0.25\n[[controllers]]\nname = "lqr"\n'
    )
    study = study_from_toml(path)
    group = study.groups()[0]
    spec = group.spec(study.variants[0].controller)
    assert (spec.latency_ticks, spec.loss_rate) == (2, 0.25)
    assert group.spec(ControllerSpec(name="passive")).latency_ticks == 2
    path.write_text(path.read_text().replace("loss_rate = 0.25", "loss_rate = 2"))
    with pytest.raises(InputError, match="loss_rate"):
        study_from_toml(path)


def test_hil_lockstep_with_the_link_is_the_loops_run():
    spec = _spec("lqr", duration_s=0.5, latency_ticks=2, loss_rate=0.2)
    want = simulate(spec, controller=PythonLoop(make_controller(spec.controller, spec.vehicle, 0.01))).trajectory
    got, proxy = plant_side(
        spec, lambda port: run_controller(ControllerSpec(name="lqr"), "127.0.0.1", port, wait_s=10), lockstep=True
    )
    assert proxy.counts["ok"] == spec.n_ticks  # the loss is the link's, after the reply
    np.testing.assert_array_equal(got.trajectory["force_N"], want["force_N"])
    np.testing.assert_array_equal(got.trajectory["z_s_m"], want["z_s_m"])


def test_hil_map_writes_a_checkable_table_and_figure(tmp_path):
    from quartercar_mj.app import cli

    out = tmp_path / "map"
    argv = ["hil", "map", "--plant", "car", "--duration", "0.5", "--controllers", "passive,lqr-preview"]
    code = cli.main([*argv, "--max-latency-ticks", "1", "--loss-rates", "0.5", "--out", str(out)])
    assert code == 0
    rows = np.genfromtxt(out / "link-map.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert [(r["controller"], r["latency_ticks"], r["loss_rate"]) for r in rows] == [
        ("passive", 0, 0.0),
        ("passive", 1, 0.0),
        ("passive", 0, 0.5),
        ("lqr-preview", 0, 0.0),
        ("lqr-preview", 1, 0.0),
        ("lqr-preview", 0, 0.5),
    ]
    assert (rows["J_over_J_open"][:3] == 1.0).all()  # a link changes nothing of a zero command
    # The latency-1 row is the validate-rig one-tick-late run scored J / J_open.
    spec = _spec("lqr-preview", duration_s=0.5)
    late = simulate(dataclasses.replace(spec, latency_ticks=1))
    passive = simulate(dataclasses.replace(spec, controller=ControllerSpec(name="passive")))
    from quartercar_mj.metrics import objective_J

    obj = late.controller_info["objective"]
    ratio = objective_J(late.trajectory, obj, 0.01) / objective_J(passive.trajectory, obj, 0.01, passive=True)
    assert rows["J_over_J_open"][4] == pytest.approx(ratio, rel=1e-9)
    assert cli.main(["check", str(out)]) == 0


def test_hil_map_refuses_its_whole_work_before_any_run(tmp_path, capsys):
    """Each run within the one-run limit, the map of them not: 5 controllers x (101 latencies +
    5 loss rates + the passive run) x 9e7 physics steps (90 000 s at the rig's 1 ms) is 4.8e10
    steps, above the 1e10 a study may make; it was hours of stepping, not a refusal."""
    from quartercar_mj.app import cli
    from quartercar_mj.spec import MAX_TOTAL_PHYSICS_STEPS

    out = tmp_path / "m"
    code = cli.main(["hil", "map", "--duration", "90000", "--max-latency-ticks", "100", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "the link map" in err[0] and f"{MAX_TOTAL_PHYSICS_STEPS:.0e}" in err[0], err
    assert not out.exists()


def _free_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_hil_serve_records_the_commands_its_injected_loss_dropped(tmp_path):
    import json
    import threading

    from test_hil import doc_client

    from quartercar_mj.app import cli

    port = _free_port()
    thread = threading.Thread(target=doc_client, args=(port, lambda y: -800.0 * y[1]), daemon=True)
    thread.start()
    out = tmp_path / "hil"
    argv = ["hil", "serve", "--lockstep", "--port", str(port), "--duration", "1", "--no-log", "--out", str(out)]
    assert cli.main([*argv, "--loss-rate", "0.3", "--latency-ms", "20", "--seed", "3"]) == 0
    thread.join(10)
    hil = json.loads((out / "run.json").read_text())["hil"]
    link = hil["link"]
    assert (link["latency_ticks"], link["loss_rate"], link["latency_ms_given"]) == (2, 0.3, 20.0)
    # By hand from the two files: the reply to tick j (timing.csv) reaches the actuator at
    # tick j + 2 (trajectory.csv) unless lost, when the force before is held. A lost reply
    # equal to the force held (the zeros before the curb) is unseen, and so are the last
    # two, still in flight when the run ends.
    reply = np.genfromtxt(out / "timing.csv", delimiter=",", names=True)["force_N"]
    applied = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)["force_N"]
    assert reply.size == applied.size == 100 and len(set(reply.tolist())) > 80
    seen_lost = int((applied[2:] != reply[:-2]).sum())
    unseen = int((reply[:-2] == applied[1:-1]).sum()) + 2
    assert seen_lost <= link["lost_commands"] <= seen_lost + unseen and unseen < 25
    assert abs(link["lost_commands"] - 30) < 5 * math.sqrt(100 * 0.3 * 0.7)


@pytest.mark.parametrize(
    "options, match",
    [
        (["--latency-ms", "15"], r"--latency-ms 15 is 1.5 control periods of 10 ms"),
        (["--latency-ms", "2", "--control-dt", "0.001", "--physics-dt", "0.0005", "--latency-ticks", "1"], "not both"),
        (["--latency-ms", "-10"], "must be >= 0"),
    ],
)
def test_a_latency_in_ms_that_is_no_whole_number_of_ticks_is_refused(tmp_path, capsys, options, match):
    from quartercar_mj.app import cli

    assert cli.main(["run", *options, "--duration", "0.1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(match, err[0]), err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("ms, dt, ticks", [("20", "0.01", 2), ("30", "0.01", 3), ("3", "0.001", 3), ("0", "0.01", 0)])
def test_a_latency_in_ms_is_that_many_control_periods(ms, dt, ticks):
    from quartercar_mj.app.args import spec_from_args
    from quartercar_mj.app.cli import build_parser

    args = build_parser().parse_args(["run", "--latency-ms", ms, "--control-dt", dt, "--physics-dt", "0.0005"])
    assert spec_from_args(args, 10.0).latency_ticks == ticks
