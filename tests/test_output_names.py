"""Results never overwrite each other (issue 20, part 5): default folder names carry every
option that changes the result, a different result is replaced only with ``--force``, and
malformed comma lists are refused."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from test_bad_input import SWEEP_TOML, cli, refused

from quartercar_mj.app.names import safe_name
from quartercar_mj.atomic import OUTPUT_MARKER

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples"


@pytest.mark.parametrize(
    "argv",
    [
        ["compare-tire", "--speeds", "2,,5"],
        ["compare-tire", "--speeds", "2,5,"],
        ["compare-tire", "--speeds", ""],
        ["compare-tire", "--tires", "ideal,,contact"],
        ["compare-tire", "--controller", "passive,,lqr"],
        ["run", "--q-diag", "1,,1,1"],
        ["run", "--reidentify-at", "1,"],
        ["validate-rig", "--speeds", ",10"],
        ["validate-rig", "--controllers", "passive,"],
        ["validate-rig", "--roads", "curb,,sine"],
        ["size-rig", "--vehicles", "light,"],
        ["size-rig", "--speeds", "10,,"],
    ],
)
def test_a_comma_list_with_an_empty_item_is_refused(tmp_path, capsys, argv):
    refused([*argv, "--out", str(tmp_path / "o")], capsys, "empty item")
    assert not (tmp_path / "o").exists()


# --- default names carry every option that changes the result --------------------------

RUN = ["run", "--duration", "0.05", "--no-log"]


def _runs(tmp_path, monkeypatch, capsys, *variants: list[str]) -> list[str]:
    monkeypatch.chdir(tmp_path)
    for argv in variants:
        assert cli([*RUN, *argv], capsys)[0] == 0
    return sorted(p.name for p in (tmp_path / "logs").iterdir())


def test_runs_differing_only_in_the_tire_keep_both_folders(tmp_path, monkeypatch, capsys):
    names = _runs(tmp_path, monkeypatch, capsys, ["--controller", "lqr"], ["--controller", "lqr", "--tire", "contact"])
    assert len(names) == 2, names
    assert re.fullmatch(r"run-light-curb-lqr-10mps-contact-[0-9a-f]{8}", names[0]), names
    assert re.fullmatch(r"run-light-curb-lqr-10mps-[0-9a-f]{8}", names[1]), names


@pytest.mark.parametrize(
    "differ", [["--q", "1e7"], ["--r", "2"], ["--set", "sprung_mass_kg=300"], ["--seed", "1"], ["--q-diag", "1,0,2,1"]]
)
def test_runs_differing_in_a_weight_or_parameter_keep_both_folders(tmp_path, monkeypatch, capsys, differ):
    names = _runs(tmp_path, monkeypatch, capsys, ["--controller", "lqr"], ["--controller", "lqr", *differ])
    assert len(names) == 2 and all(n.startswith("run-light-curb-lqr-10mps-") for n in names), names


def test_the_same_run_again_replaces_its_own_folder(tmp_path, monkeypatch, capsys):
    names = _runs(tmp_path, monkeypatch, capsys, [], [])
    assert len(names) == 1, names
    marker = json.loads((tmp_path / "logs" / names[0] / OUTPUT_MARKER).read_text())
    record = json.loads((tmp_path / "logs" / names[0] / "run.json").read_text())
    assert marker["key"] == record["spec_key"] and names[0].endswith(record["spec_key"][:8])


def test_a_module_callable_controller_gives_a_valid_folder_name(tmp_path, monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    names = _runs(tmp_path, monkeypatch, capsys, ["--controller", "skyhook_law:skyhook", "--param", "c_sky_Nspm=2500"])
    assert len(names) == 1 and re.fullmatch(r"run-light-curb-skyhook_law_skyhook-10mps-[0-9a-f]{8}", names[0])


@pytest.mark.parametrize(
    "text, name",
    [("a:b", "a_b"), ("pkg.mod:make law", "pkg.mod_make_law"), ("../x/y", "_x_y"), ("", "_"), ("ok-1.5_x", "ok-1.5_x")],
)
def test_safe_name_keeps_only_path_safe_characters(text, name):
    assert safe_name(text) == name


# --- a different result is replaced only with --force ---------------------------------


def test_a_different_run_in_an_explicit_out_is_refused_without_force(tmp_path, capsys):
    out = str(tmp_path / "r")
    assert cli([*RUN, "--out", out], capsys)[0] == 0
    before = (tmp_path / "r" / "run.json").read_bytes()
    refused([*RUN, "--controller", "lqr", "--out", out], capsys, "pass --force to replace it")
    assert (tmp_path / "r" / "run.json").read_bytes() == before
    assert cli([*RUN, "--controller", "lqr", "--out", out, "--force"], capsys)[0] == 0
    assert json.loads((tmp_path / "r" / "run.json").read_text())["spec"]["controller"]["name"] == "lqr"


def test_force_never_replaces_a_folder_with_a_users_file(tmp_path, capsys):
    out = tmp_path / "r"
    assert cli([*RUN, "--out", str(out)], capsys)[0] == 0
    (out / "notes.txt").write_text("mine")
    refused([*RUN, "--controller", "lqr", "--out", str(out), "--force"], capsys, "holds 'notes.txt'")
    assert (out / "notes.txt").read_text() == "mine"


def test_a_run_folder_of_an_earlier_version_is_compared_by_its_run_json(tmp_path, capsys):
    out = tmp_path / "r"
    assert cli([*RUN, "--out", str(out)], capsys)[0] == 0
    (out / OUTPUT_MARKER).write_text('{"command": "run", "format": 1}')  # no key: written before keys
    assert cli([*RUN, "--out", str(out)], capsys)[0] == 0  # the same spec: replaced
    (out / OUTPUT_MARKER).write_text('{"command": "run", "format": 1}')
    refused([*RUN, "--seed", "3", "--out", str(out)], capsys, "another result")


COMPARE = ["compare-tire", "--speeds", "2", "--tires", "ideal,contact", "--duration", "0.05", "--no-log"]


@pytest.mark.slow
def test_a_second_compare_tire_keeps_the_first(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli([*COMPARE, "--no-progress"], capsys)[0] == 0
    assert cli([*COMPARE, "--no-progress", "--controller", "passive,lqr"], capsys)[0] == 0
    names = sorted(p.name for p in (tmp_path / "logs").iterdir())
    assert len(names) == 2, names
    assert re.fullmatch(r"compare-tire-light-curb-passive-[0-9a-f]{8}", names[0]), names
    assert re.fullmatch(r"compare-tire-light-curb-passive_lqr-[0-9a-f]{8}", names[1]), names
    out = str(tmp_path / "logs" / names[0])
    refused([*COMPARE, "--no-progress", "--seed", "1", "--out", out], capsys, "pass --force")
    assert cli([*COMPARE, "--no-progress", "--seed", "1", "--out", out, "--force"], capsys)[0] == 0


def test_a_different_study_is_not_resumed_into_a_sweep_folder_without_force(tmp_path, capsys):
    study, out = tmp_path / "s.toml", str(tmp_path / "o")
    study.write_text(SWEEP_TOML)
    assert cli(["sweep", str(study), "--out", out, "--workers", "1", "--no-progress"], capsys)[0] == 0
    assert cli(["sweep", str(study), "--out", out, "--workers", "1", "--no-progress"], capsys)[0] == 0  # resumed
    study.write_text(SWEEP_TOML.replace("[5.0]", "[5.0, 6.0]"))
    refused(["sweep", str(study), "--out", out, "--workers", "1", "--no-progress"], capsys, "pass --force")
    assert cli(["sweep", str(study), "--out", out, "--workers", "1", "--no-progress", "--force"], capsys)[0] == 0
