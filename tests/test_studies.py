"""Study machinery: groups, normalizations, the SQLite store, executors, results CSV, TOML sweeps.

The controllers here are test-local (a skyhook damper and a preview feedforward) so the
machinery is checked independently of the report's algorithms.
"""

import concurrent.futures as cf
import math

import numpy as np
import pytest

from quartercar_mj import registry
from quartercar_mj.app import cli
from quartercar_mj.atomic import write_marker
from quartercar_mj.errors import InputError
from quartercar_mj.integrity import verify_sums
from quartercar_mj.params import vehicle
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec
from quartercar_mj.store import Store
from quartercar_mj.studies.execute import make_executor, pending_groups, run_group, run_studies
from quartercar_mj.studies.grid import Study, Variant, log_speeds
from quartercar_mj.studies.table import study_rows, write_results_csv
from quartercar_mj.studies.toml import study_from_toml

STATES = ["z_s_m", "zd_s_mps", "z_u_m", "zd_u_mps"]


class Skyhook:
    """u = -c zd_s, scored like the report's LQR (states, Q = 1e8 diag(1,0,1,1), R = 1)."""

    name = "skyhook-test"
    preview_samples = 0

    def __init__(self, c_Nspm=2000.0):
        self.c = c_Nspm

    def reset(self):
        pass

    def __call__(self, obs):
        return -self.c * obs.zd_s_mps

    def internals(self):
        return {}

    def describe(self):
        return {
            "name": self.name,
            "objective": {"outputs": STATES, "Q": (1e8 * np.diag([1, 0, 1, 1])).tolist(), "R": [[1.0]]},
        }


class PreviewPush(Skyhook):
    """Pushes in proportion to the road height N ticks ahead: acts N ticks before a step."""

    name = "preview-test"
    preview_samples = 10

    def __call__(self, obs):
        return 1e4 * obs.preview_m[-1]


@pytest.fixture
def test_controllers(monkeypatch):
    monkeypatch.setitem(registry.FACTORIES, "skyhook-test", lambda spec, veh, dt: Skyhook())
    monkeypatch.setitem(registry.FACTORIES, "preview-test", lambda spec, veh, dt: PreviewPush())


def small_study(name="t", speeds=(2.0, 8.0), roads=(RoadSpec("sine"),), keep=()):
    return Study(
        name=name,
        title="test",
        vehicles=(vehicle("light"),),
        roads=roads,
        speeds_mps=speeds,
        variants=(Variant("passive", ControllerSpec("passive")), Variant("skyhook", ControllerSpec("skyhook-test"))),
        reference=ControllerSpec("skyhook-test"),
        duration_s=2.0,
        keep=keep,
    )


def test_log_speeds_spans_the_range():
    s = log_speeds(0.25, 40.0, 30)
    assert len(s) == 30 and s[0] == 0.25 and s[-1] == 40.0
    # 4-significant-digit rounding moves each log-speed by at most 5e-4.
    assert np.allclose(np.diff(np.log(s)), np.log(160) / 29, rtol=0, atol=1e-3)


def test_passive_scores_zero_response_and_reference_scores_unit_actuator(test_controllers):
    recs = {r["spec"]["controller"]["name"]: r for r in run_group(small_study().groups()[0])}
    passive, sky = recs["passive"]["metrics"], recs["skyhook-test"]["metrics"]
    assert passive["norm_response"] == 0.0
    assert passive["norm_actuator"] == 0.0 and math.isnan(passive["norm_effectiveness"])
    assert sky["norm_actuator"] == 1.0 and sky["norm_actuator_power"] == 1.0
    assert passive["J"] == passive["J_open"] == sky["J_open"]
    assert sky["norm_response"] == pytest.approx(1 - sky["J"] / sky["J_open"], rel=1e-12)
    assert sky["norm_effectiveness"] == pytest.approx(sky["norm_response"])


def test_curb_metrics_measure_the_command_lead_of_a_preview_controller(test_controllers):
    """A controller that sees the road 10 ticks ahead acts 10 ticks (0.1 s) before the rise."""
    study = Study(
        name="curb",
        title="t",
        vehicles=(vehicle("light"),),
        roads=(RoadSpec("curb"),),
        speeds_mps=(5.0,),
        variants=(Variant("sky", ControllerSpec("skyhook-test")), Variant("pv", ControllerSpec("preview-test"))),
        reference=ControllerSpec("skyhook-test"),
        duration_s=3.0,
    )
    recs = {r["spec"]["controller"]["name"]: r["metrics"] for r in run_group(study.groups()[0])}
    assert recs["preview-test"]["curb_command_lead_s"] == pytest.approx(0.10, abs=1e-9)
    assert recs["skyhook-test"]["curb_command_lead_s"] == 0.0
    assert 0.0 < recs["skyhook-test"]["curb_settling_s"] < 3.0


def test_store_resumes_an_interrupted_study(test_controllers, tmp_path):
    study = small_study(speeds=(2.0, 4.0, 8.0))
    with Store(tmp_path / "s.sqlite") as store, cf.ThreadPoolExecutor(1) as pool:
        assert run_studies([study], store, pool, progress=False).groups_run == 3
        assert store.count() == 6
        assert run_studies([study], store, pool, progress=False).groups_run == 0
        # Simulate an interruption that lost one run: only its group runs again.
        store._db.execute("DELETE FROM runs WHERE key = ?", (study.groups()[1].keys()[1],))
        assert [g.speed_mps for g in pending_groups([study], store)] == [4.0]
        assert run_studies([study], store, pool, progress=False).groups_run == 1


def test_kept_trajectories_round_trip(test_controllers, tmp_path):
    study = small_study(speeds=(2.0,), keep=(("light", "sine", 2.0),))
    with Store(tmp_path / "s.sqlite") as store, cf.ThreadPoolExecutor(1) as pool:
        run_studies([study], store, pool, progress=False)
        traj = store.trajectory(study.groups()[0].keys()[1])
    assert len(traj["t_s"]) == 200 and np.all(np.isfinite(traj["force_N"]))


def test_results_csv_is_byte_identical_across_executors(test_controllers, tmp_path):
    """Same spec and seed: a process pool and a thread pool give the same bytes."""
    study = small_study(roads=(RoadSpec("sine"), RoadSpec("perryman3")))
    outs = []
    for i, make in enumerate((lambda: cf.ProcessPoolExecutor(2), lambda: cf.ThreadPoolExecutor(1))):
        with Store(tmp_path / f"{i}.sqlite") as store, make() as pool:
            run_studies([study], store, pool, progress=False)
            write_results_csv(study_rows(study, store), tmp_path / f"{i}.csv")
        outs.append((tmp_path / f"{i}.csv").read_bytes())
    assert outs[0] == outs[1]
    header = outs[0].decode().splitlines()[0].split(",")
    assert {
        "study",
        "label",
        "speed_mps",
        "vehicle.name",
        "road.kind",
        "J",
        "norm_response",
        "wk_rms_zdd_s_mps2",
    } <= set(header)
    assert len(outs[0].decode().splitlines()) == 1 + 8


def test_dask_executor_runs_a_study(test_controllers, tmp_path):
    from dask.distributed import LocalCluster

    study = small_study(speeds=(3.0,))
    with LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster:
        with Store(tmp_path / "s.sqlite") as store, make_executor(cluster.scheduler_address) as ex:
            assert run_studies([study], store, ex, progress=False).groups_run == 1
            assert store.count() == 2


SWEEP_TOML = """
name = "mini"
vehicles = ["light"]
vehicle_set = { k_s_Npm = 20000 }
roads = ["sine", { kind = "perryman3", iso_class = "C" }]
speeds = { min_mps = 1.0, max_mps = 4.0, n = 2 }
duration_s = 1.5
reference = "skyhook-test"
[[controllers]]
name = "passive"
[[controllers]]
label = "sky"
name = "skyhook-test"
"""


RIG_TOML = """
name = "on-the-rig"
vehicles = ["light"]
roads = [{ kind = "perryman3", iso_class = "C" }]
speeds_mps = [2.0, 5.0]
duration_s = 1.0
reference = "skyhook-test"
plant = "rig"
rig = { guide_friction_N = 35.0 }
[[controllers]]
name = "passive"
[[controllers]]
label = "sky"
name = "skyhook-test"
"""


def test_sweep_command_writes_every_artifact(test_controllers, tmp_path, capsys):
    spec = tmp_path / "mini.toml"
    spec.write_text(SWEEP_TOML)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    lines = (out / "results.csv").read_text().splitlines()
    assert len(lines) == 1 + 2 * 2 * 2
    assert "20000" in lines[1]
    assert sorted(p.name for p in (out / "figures").iterdir()) == ["mini-light-perryman3.png", "mini-light-sine.png"]
    assert (out / "sweep.rrd").stat().st_size > 0
    assert "mini" in capsys.readouterr().out
    assert {c.name for c in verify_sums(out) if c.ok} == {
        "quartercar-output.json",
        "results.csv",
        "results.parquet",
        "sweep.rrd",
        "figures/mini-light-perryman3.png",
        "figures/mini-light-sine.png",
    }


def test_failed_sweep_leaves_no_stale_results_table(test_controllers, tmp_path):
    """A results.csv of an earlier study must not pass for the output of one that failed."""
    spec = tmp_path / "mini.toml"
    spec.write_text(SWEEP_TOML)
    out = tmp_path / "out"
    out.mkdir()
    write_marker(out, "sweep")  # an earlier study's folder
    (out / "results.csv").write_text("study,label\nold,old\n")
    # An earlier version's marker records no study key: --force reuses the folder.
    argv = ["sweep", str(spec), "--out", str(out), "--scheduler", "not an address", "--no-progress", "--force"]
    assert cli.main(argv) == 2
    assert not (out / "results.csv").exists()


@pytest.mark.parametrize(
    "text, message",
    [
        ("name = 'x'", "lacks 'vehicles'"),
        ("bogus = 1\n" + SWEEP_TOML, "unknown study key(s) bogus"),
        (
            SWEEP_TOML.replace('name = "skyhook-test"', 'name = "skyhook-test"\nzeta = 3'),
            "unknown controller option(s) zeta",
        ),
        (SWEEP_TOML.replace('"passive"', '"nope"'), "unknown controller 'nope'"),
        (SWEEP_TOML.replace("n = 2", "n = 0"), "speed grid"),
        (SWEEP_TOML.replace('"sine"', '"moon"'), "unknown road 'moon'"),
        ("name = [", "not valid TOML"),
        (SWEEP_TOML.replace('vehicles = ["light"]', 'vehicles = "light"'), "vehicles = 'light' must be an array"),
        (SWEEP_TOML.replace("n = 2", "n = 2, step = 1"), "unknown speeds key(s) step"),
        ("keep = 'yes'\n" + SWEEP_TOML, "keep = 'yes' must be an array"),
        ("keep = [['light', 'sine']]\n" + SWEEP_TOML, "must be [vehicle, road kind, speed_mps]"),
        ("keep = [['light', 'sine', 10.0]]\n" + SWEEP_TOML, "keep entry ['light', 'sine', 10] is no run of the grid"),
        ("keep = [['heavy', 'sine', 4.0]]\n" + SWEEP_TOML, "is no run of the grid (vehicles light; roads sine"),
        (SWEEP_TOML.replace('label = "sky"', "label = 3"), "controller label 3 must be a string"),
        (SWEEP_TOML.replace('name = "mini"', "name = 3"), "study name 3 must be a non-empty string"),
        (RIG_TOML.replace('plant = "rig"', 'plant = "bench"'), "unknown plant 'bench'"),
        (RIG_TOML.replace('plant = "rig"\n', ""), "options of plant"),
        (RIG_TOML.replace("guide_friction_N = 35.0", "stroke = 1"), "unknown rig parameter 'stroke'"),
        (RIG_TOML.replace('plant = "rig"', 'plant = "rig"\nrig_masses = "half"'), "unknown rig mass representation"),
        (RIG_TOML.replace("rig = { guide_friction_N = 35.0 }", "rig = 3"), "rig must be a table"),
        # Unscaled, the light vehicle's 288.9 kg is above the 250 kg carriages: refused
        # before any case runs (and the heavy vehicle's weight above the shaker's force).
        (
            RIG_TOML.replace('vehicles = ["light"]', 'vehicles = ["light", "heavy"]').replace(
                'plant = "rig"', 'plant = "rig"\nrig_masses = "vehicle"'
            ),
            "exceeds the rig's 250 kg carriages",
        ),
        (
            RIG_TOML.replace('plant = "rig"', 'plant = "rig"\nrig = { max_carriage_mass_kg = 9000.0 }')
            .replace('vehicles = ["light"]', 'vehicles = ["heavy"]')
            .replace("rig = { guide_friction_N = 35.0 }\n", "")
            .replace('plant = "rig"', 'plant = "rig"\nrig_masses = "vehicle"'),
            "exceeds the shaker force limit",
        ),
    ],
)
def test_bad_study_files_give_one_line_and_status_2(test_controllers, tmp_path, capsys, text, message):
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and err.startswith("quartercar: error: ")


def test_missing_study_file(tmp_path, capsys):
    assert cli.main(["sweep", str(tmp_path / "none.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_study_rejects_duplicate_labels():
    with pytest.raises(InputError, match="repeats variant label"):
        Study(
            name="d",
            title="d",
            vehicles=(vehicle("light"),),
            roads=(RoadSpec("sine"),),
            speeds_mps=(1.0,),
            variants=(Variant("a", ControllerSpec("passive")), Variant("a", ControllerSpec("passive"))),
            reference=None,
        )


def test_store_refuses_records_of_another_version(tmp_path):
    path = tmp_path / "s.sqlite"
    with Store(path) as store:
        with store._db:
            store._db.execute("UPDATE meta SET value = 'old' WHERE name = 'record_version'")
    with pytest.raises(InputError, match="version old"):
        Store(path)


def test_store_complete_is_stored_not_failed_and_with_the_trajectory_asked():
    def rec(key, status, trajectory=None):
        return {"key": key, "spec": {}, "controller": {}, "metrics": {}, "status": status, "trajectory": trajectory}

    with Store(":memory:") as store:
        store.put([rec("ok", "ok"), rec("kept", "ok", {"t_s": np.zeros(3)}), rec("died", "failed: died")])
        for key in ("ok", "kept", "died", "missing"):
            for traj in (False, True):
                expected = store.has(key, with_trajectory=traj) and not store.failed(key)
                assert store.complete(key, with_trajectory=traj) is expected
        assert store.complete("ok") and not store.complete("ok", with_trajectory=True)
        assert store.complete("kept", with_trajectory=True) and not store.complete("died")


def test_a_group_hashes_its_keys_once(test_controllers, monkeypatch):
    group = small_study().groups()[0]
    first = (group.keys(), group.reference_key(), group.passive_key())
    assert first[0] == tuple(group.spec(v.controller).key() for v in group.variants)
    monkeypatch.setattr(RunSpec, "key", lambda self: pytest.fail("a key was hashed again"))
    assert (group.keys(), group.reference_key(), group.passive_key()) == first


def test_store_rejects_a_file_that_is_not_sqlite(tmp_path):
    bad = tmp_path / "bad.sqlite"
    bad.write_text("not a database " * 100)
    with pytest.raises(InputError, match="cannot open results store"):
        Store(bad)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--scheduler", "not an address"], "cannot reach Dask scheduler 'not an address'"),
    ],
)
def test_bad_executor_options(test_controllers, tmp_path, capsys, argv, message):
    spec = tmp_path / "mini.toml"
    spec.write_text(SWEEP_TOML)
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.parametrize("command", ["sweep", "reproduce"])
def test_bad_worker_count_is_refused_before_any_output(tmp_path, capsys, command):
    spec = tmp_path / "mini.toml"
    spec.write_text(SWEEP_TOML)
    out = tmp_path / "o"
    argv = [command, *([str(spec)] if command == "sweep" else ["--quick"]), "--out", str(out), "--workers", "0"]
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2 and not out.exists()
    err = capsys.readouterr().err
    assert "argument --workers: 0 must be >= 1" in err and err.count("\n") == 1


@pytest.mark.parametrize("command", ["sweep", "reproduce"])
def test_studies_do_not_write_into_a_folder_that_is_not_a_study(test_controllers, tmp_path, capsys, command):
    """A non-empty folder without store.sqlite is refused (its figures/ would be replaced)."""
    spec = tmp_path / "mini.toml"
    spec.write_text(SWEEP_TOML)
    out = tmp_path / "home"
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "holiday.png").write_text("mine")
    argv = [command, *([str(spec)] if command == "sweep" else ["--quick"]), "--out", str(out), "--no-progress"]
    assert cli.main(argv) == 2
    assert f"holds no quartercar-output.json of an earlier `quartercar {command}`" in capsys.readouterr().err
    assert [p.name for p in out.rglob("*")] == ["figures", "holiday.png"]


def test_roads_of_one_kind_get_their_own_labels():
    """Two ISO classes (or two sines) in one study are two roads: separate rows, figures, plots."""

    def study(*roads):
        return Study(
            name="r",
            title="r",
            vehicles=(vehicle("light"),),
            roads=roads,
            speeds_mps=(1.0,),
            variants=(Variant("p", ControllerSpec("passive")),),
            reference=None,
        )

    labels = study(RoadSpec("perryman3", iso_class="B"), RoadSpec("perryman3", iso_class="E"), RoadSpec("curb"))
    assert list(labels.road_labels().values()) == ["perryman3-B", "perryman3-E", "curb"]
    sines = study(RoadSpec("sine"), RoadSpec("sine", sine_wavelength_m=2.0))
    assert list(sines.road_labels().values()) == ["sine-1m-0.2m", "sine-2m-0.2m"]
    with pytest.raises(InputError, match="same road twice"):
        study(RoadSpec("curb"), RoadSpec("curb"))


@pytest.mark.parametrize("name", ["../x", ".hidden", "a/b", "", "-x"])
def test_study_names_are_safe_folder_names(name):
    with pytest.raises(InputError, match="study name"):
        Study(
            name=name,
            title="t",
            vehicles=(vehicle("light"),),
            roads=(RoadSpec("curb"),),
            speeds_mps=(1.0,),
            variants=(Variant("p", ControllerSpec("passive")),),
            reference=None,
        )


@pytest.mark.parametrize(
    "lo, hi, n, message",
    [
        (1.0, 2.0, 10**12, "must be an integer from 1 to"),
        (1.0, float("inf"), 3, "need finite"),
        (0.0, 2.0, 3, "need finite"),
        (1.0, 2.0, 2.5, "must be an integer"),
        (1.0, 2.0, True, "must be an integer"),
    ],
)
def test_speed_grid_limits(lo, hi, n, message):
    with pytest.raises(InputError, match=message):
        log_speeds(lo, hi, n)


def test_a_sweep_on_the_test_rig(test_controllers, tmp_path):
    """plant = "rig": every run is the rig carrying the represented vehicle; each row's
    metrics are those of the same RunSpec simulated directly (reference: sim.simulate)."""
    from quartercar_mj.rig_spec import RigSpec, represent
    from quartercar_mj.sim import simulate
    from quartercar_mj.spec import represent_controller

    spec = tmp_path / "rig.toml"
    spec.write_text(RIG_TOML)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    study = study_from_toml(spec)
    with Store(out / "store.sqlite") as store:
        rows = study_rows(study, store)
    assert len(rows) == 4 and {r["plant"] for r in rows} == {"rig"}
    rig = RigSpec(guide_friction_N=35.0)
    assert {r["rig.guide_friction_N"] for r in rows} == {35.0}
    assert {r["vehicle.sprung_mass_kg"] for r in rows} == {250.0}
    passive_5 = next(r for r in rows if r["label"] == "passive" and r["speed_mps"] == 5.0)
    direct = simulate(
        RunSpec(
            vehicle=represent(vehicle("light"), rig),
            road=RoadSpec("perryman3", iso_class="C"),
            speed_mps=5.0,
            duration_s=1.0,
            controller=represent_controller(ControllerSpec("passive"), vehicle("light"), rig),
            plant="rig",
            rig=rig,
        )
    )
    assert passive_5["rms_zdd_s_mps2"] == direct.metrics["rms_zdd_s_mps2"]
    assert passive_5["key"] == direct.spec.key()


def test_toml_profile_supplies_choices_that_the_file_can_override(tmp_path):
    """``profile = "corrected"``: the relative LQR state, except where the file sets the option itself;
    ``literal+perryman3_highpass_m``: the detrended Perryman 3 stand-in but where the file sets it; no
    profile: the controllers' own defaults (GPC horizon 20 ticks), a profile: the ARX order."""
    path = tmp_path / "p.toml"
    body = (
        'name = "p"\nvehicles = ["light"]\nspeeds_mps = [5.0]\nPROFILE'
        'roads = ["perryman3", "sine", { kind = "perryman3", highpass_m = 10.0, iso_class = "C" }]\n'
        '[[controllers]]\nname = "lqr"\n'
        '[[controllers]]\nlabel = "lqr abs"\nname = "lqr"\nstate_convention = "absolute"\n'
        '[[controllers]]\nname = "gpc-explicit"\n'
        '[[controllers]]\nlabel = "gpc h=9"\nname = "gpc-explicit"\nhorizon = 9\n'
    )
    path.write_text(body.replace("PROFILE", 'profile = "corrected"\n'))
    study = study_from_toml(path)
    assert [v.controller.state_convention for v in study.variants[:2]] == ["relative", "absolute"]
    assert [v.controller.horizon for v in study.variants[2:]] == [6, 9]
    assert [r.highpass_m for r in study.roads] == [None, None, 10.0]
    assert study.reference.state_convention == "relative"
    path.write_text(body.replace("PROFILE", 'profile = "literal+perryman3_highpass_m"\n'))
    study = study_from_toml(path)
    assert [r.highpass_m for r in study.roads] == [pytest.approx(18.288), None, 10.0]
    assert [v.controller.state_convention for v in study.variants[:2]] == ["absolute", "absolute"]
    path.write_text(body.replace("PROFILE", ""))
    assert [v.controller.horizon for v in study_from_toml(path).variants[2:]] == [20, 9]
    path.write_text(body.replace("PROFILE", 'profile = "nope"\n'))
    with pytest.raises(InputError, match="unknown profile"):
        study_from_toml(path)


def test_a_run_shared_by_groups_of_other_references_runs_once_and_is_normalized_by_each(test_controllers, monkeypatch):
    """Two studies share the passive and skyhook runs but normalize by different references
    (as two reading profiles do): each distinct run is simulated once, and each study's rows
    carry its own reference's normalization whichever group stored the shared run."""
    from quartercar_mj.studies import execute

    monkeypatch.setitem(registry.FACTORIES, "stiff-test", lambda spec, veh, dt: Skyhook(8000.0))
    variants = (Variant("passive", ControllerSpec("passive")), Variant("sky", ControllerSpec("skyhook-test")))

    def study(name, reference):
        return Study(name, "t", (vehicle("light"),), (RoadSpec("sine"),), (2.0, 8.0), variants, reference, 1.0)

    own, other = study("own", ControllerSpec("skyhook-test")), study("other", ControllerSpec("stiff-test"))
    calls = []

    def counted(spec, plant):
        calls.append(spec.key())
        return simulate(spec, plant)

    simulate = execute._simulate
    monkeypatch.setattr(execute, "_simulate", counted)
    with Store(":memory:") as store, cf.ThreadPoolExecutor(1) as pool:
        outcome = run_studies([own, other], store, pool, progress=False)
        rows = {
            name: {(r["label"], r["speed_mps"]): r for r in study_rows(s, store)}
            for name, s in (("own", own), ("other", other))
        }
    assert sorted(calls) == sorted(set(calls)) and len(calls) == 2 * 3  # passive, skyhook, stiff per speed
    assert outcome.runs_done == 2 * 2  # the variants' runs; the stiff reference is stored, not counted
    for speed in (2.0, 8.0):
        sky_own, sky_other = rows["own"][("sky", speed)], rows["other"][("sky", speed)]
        assert sky_own["key"] == sky_other["key"]
        assert sky_own["norm_actuator"] == 1.0
        assert 0.0 < sky_other["norm_actuator"] < 1.0  # the stiffer reference pushes harder
        assert sky_other["ref_rms_force_N"] > sky_own["ref_rms_force_N"]
        # The passive car is scored with each study's reference weights (the same here).
        assert rows["own"][("passive", speed)]["J"] == sky_own["J_open"]
        assert rows["other"][("passive", speed)]["norm_response"] == 0.0


def test_a_study_without_files_keeps_its_groups_and_a_csv_study_makes_new_ones(tmp_path):
    """A study that reads no file hands out the same groups (their keys computed once for
    the store check, the run and the tables); one over a road CSV makes new groups at every
    call, so an edited profile gives new keys."""
    variants = (Variant("passive", ControllerSpec("passive")),)
    plain = Study("s", "t", (vehicle("light"),), (RoadSpec("curb"),), (5.0, 10.0), variants, duration_s=0.5)
    first, again = plain.groups(), plain.groups()
    assert first is not again and all(a is b for a, b in zip(first, again, strict=True))
    assert [g.keys() for g in first] == [g.keys() for g in plain._make_groups()]
    csv = tmp_path / "road.csv"
    csv.write_text("x_m,z_m\n0,0\n100,0\n")
    tabled = Study(
        "c", "t", (vehicle("light"),), (RoadSpec("csv", csv_path=str(csv)),), (5.0,), variants, duration_s=0.5
    )
    before = tabled.groups()[0]
    assert tabled.groups()[0] is not before
    old_keys = before.keys()
    csv.write_text("x_m,z_m\n0,0\n100,0.01\n")
    assert tabled.groups()[0].keys() != old_keys
