"""Command line: outputs and bad input (one line, exit status 2, nothing left behind)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quartercar_mj.app.cli import main
from quartercar_mj.sim import COLUMNS

REQUIRED_COLUMNS = [
    "t_s",
    "x_m",
    "road_m",
    "z_s_m",
    "zd_s_mps",
    "zdd_s_mps2",
    "z_u_m",
    "zd_u_mps",
    "force_cmd_N",
    "force_N",
    "tire_force_N",
]


def test_run_writes_json_and_csv(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                "--vehicle",
                "light",
                "--road",
                "curb",
                "--speed",
                "10",
                "--controller",
                "passive",
                "--duration",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rec = json.loads((out / "run.json").read_text())
    assert rec["spec"]["speed_mps"] == 10.0 and rec["spec"]["vehicle"]["name"] == "light"
    assert rec["versions"]["mujoco"].startswith("4.")
    # The curb at 10 m/s: 5 ms physics steps, 2 per 10 ms tick (spec.ideal_physics_dt_s).
    assert rec["substeps"] == 2 and rec["n_ticks"] == 200 and rec["spec"]["physics_dt_s"] == 5e-3
    assert "rms_zdd_s_mps2" in rec["metrics"]
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert set(REQUIRED_COLUMNS) <= set(header) and header[: len(COLUMNS)] == list(COLUMNS)
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert data.shape == (200, len(header))
    assert (out / "model.xml").read_text().startswith("<mujoco")
    assert str(out / "run.json") in capsys.readouterr().out


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--vehicle", "medium"], "medium"),
        (["--road", "gravel"], "gravel"),
        (["--controller", "magic"], "magic"),
        (["--speed", "nan"], "nan"),
        (["--speed", "0"], "speed_mps=0.0"),
        (["--speed", "-3"], "speed_mps=-3.0"),
        (["--set", "sprung_mass_kg=0"], "sprung_mass_kg"),
        (["--set", "k_u_Npm=-5"], "k_u_Npm"),
        (["--set", "k_s_Npm=nan"], "nan"),
        (["--road", "csv", "--road-csv", "/no/such.csv"], "/no/such.csv"),
        (["--mjcf", "/no/such.xml"], "/no/such.xml"),
        (["--duration", "0.005"], "duration_s=0.005"),
        (["--physics-dt", "0.003"], "0.003"),
        # Sizes that would step for hours or exhaust memory.
        (["--duration", "1e300"], "above the limit"),
        (["--controller", "gpc-implicit", "--id-samples", "1000000000"], "id_samples=1000000000 exceeds the limit"),
        (["--controller", "lqr-preview", "--preview", "100000000"], "preview_samples=100000000 exceeds the limit"),
        (["--controller", "gpc-implicit", "--horizon", "100000"], "horizon=100000 exceeds the limit"),
        # Weights for which the Riccati equation has no finite solution.
        (["--controller", "lqr", "--q", "1e300"], "LQR design failed"),
        # Options that would be silently ignored or alias.
        (["--controller", "gpc-implicit", "--reidentify-at", "1e9"], "not inside the run"),
        (["--road", "sine", "--road-csv", "/tmp/x.csv"], "only for road kind 'csv'"),
        (["--controller", "gpc-implicit", "--id-frequency", "80"], "Nyquist frequency 50 Hz"),
        (["--set", "name=5"], "unknown vehicle parameter 'name'"),
        # A contact road too long to build as a heightfield.
        (["--tire", "contact", "--road", "sine", "--speed", "1000", "--duration", "1000"], "heightfield samples"),
        (["--speed", "1e300"], "speed_mps=1e+300 exceeds the limit 1000 m/s"),
        (["--screenshot-not-a-flag"], "unrecognized arguments"),
        # Rig options on the quarter car would be ignored.
        (["--rig-masses", "vehicle"], "--rig-masses is an option of --plant rig"),
        (["--rig-masses", "scaled"], "--rig-masses is an option of --plant rig"),
        (["--rig-spec", "/tmp/any.toml"], "--rig-spec is an option of --plant rig"),
    ],
)
def test_bad_input_one_line_exit_2(tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc_info:
        raise SystemExit(main(["run", *args, "--out", str(out)]))
    assert exc_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("quartercar: error:") and needle in err[0]
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no partial directory either


def test_malformed_csv_and_mjcf(tmp_path, capsys):
    csv = tmp_path / "r.csv"
    csv.write_text("0,0\n1,abc\n")
    xml = tmp_path / "m.xml"
    xml.write_text("<mujoco><worldbody>")
    for args in (["--road", "csv", "--road-csv", str(csv)], ["--mjcf", str(xml)]):
        assert main(["run", *args, "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "malformed" in err[0] or "non-numeric" in err[0]
        assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_module_entry_point(tmp_path):
    root = Path(__file__).resolve().parent.parent
    env = {**os.environ, "PYTHONPATH": str(root)}
    proc = subprocess.run(
        [sys.executable, "-m", "quartercar_mj", "run", "--speed", "-1"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_controller_flags_reach_the_run_record(tmp_path):
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                "--controller",
                "lqr-preview",
                "--preview",
                "5",
                "--q",
                "1e7",
                "--r",
                "2",
                "--state-convention",
                "relative",
                "--duration",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rec = json.loads((out / "run.json").read_text())
    ctrl = rec["controller"]
    assert ctrl["name"] == "lqr-preview" and ctrl["preview_samples"] == 5
    assert ctrl["state_convention"] == "relative"
    assert np.allclose(ctrl["objective"]["Q"], 1e7 * np.diag([1.0, 0, 1, 1])) and ctrl["objective"]["R"] == [[2.0]]
    assert rec["spec"]["controller"]["preview_samples"] == 5
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert "ctrl.feedforward_N" in header


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--controller", "lqr", "--q", "-1"], "q=-1.0"),
        (["--controller", "lqr", "--state-convention", "body"], "body"),
        (["--controller", "lqr", "--q-diag", "1,0,1"], "q_diag"),
        (["--controller", "lqr-preview", "--preview", "-3"], "preview_samples=-3"),
    ],
)
def test_bad_controller_flags(tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    assert main(["run", *args, "--duration", "0.5", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not out.exists()


def test_gpc_flags(tmp_path, capsys):
    """The flags reach the controller; the multi-sine needs an order whose lags resolve it
    (docs/decisions.md#identification-quality): at order 4 run.json flags it unsupported."""

    def args(order, out):
        return [
            "run",
            "--controller",
            "gpc-explicit",
            "--road",
            "sine",
            "--speed",
            "2",
            "--duration",
            "1",
            "--arx-order",
            str(order),
            "--horizon",
            "10",
            "--id-samples",
            "300",
            "--id-disturbance",
            "multisine",
            "--id-excitation",
            "500",
            "--out",
            str(out),
        ]

    assert main(args(4, tmp_path / "flagged")) == 0
    ident = json.loads((tmp_path / "flagged" / "run.json").read_text())["controller"]["identifications"][0]
    assert not ident["supported"] and "effective condition number" in ident["unsupported_reason"]
    # never used silently: the command says so on stderr, in one line
    warning = [ln for ln in capsys.readouterr().err.splitlines() if "flagged unsupported" in ln]
    assert len(warning) == 1 and warning[0].startswith("quartercar: warning: gpc-explicit's identification")
    out = tmp_path / "gpc"
    assert main(args(16, out)) == 0
    assert "flagged unsupported" not in capsys.readouterr().err
    ctrl = json.loads((out / "run.json").read_text())["controller"]
    assert ctrl["arx_order"] == 16 and ctrl["horizon"] == 10 and ctrl["excitation_N"] == 500.0
    assert ctrl["identification_request"] == {
        "n_samples": 300,
        "disturbance": "multisine",
        "frequency_Hz": 10.0,
        "amplitude_m": 0.02,
    }
    assert ctrl["identifications"][0]["n_samples"] == 300


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--id-disturbance", "pink"], "pink"),
        (["--id-samples", "20"], "20 samples"),
        (["--arx-order", "0"], "arx_order=0"),
    ],
)
def test_bad_gpc_flags(tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    assert main(["run", "--controller", "gpc-implicit", *args, "--duration", "0.5", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not out.exists()


NUMERIC_FLAGS = [
    "--speed",
    "--duration",
    "--control-dt",
    "--physics-dt",
    "--q",
    "--r",
    "--preview",
    "--seed",
    "--sine-wavelength",
    "--set sprung_mass_kg",
    "--set k_s_Npm",
    "--set c_s_Nspm",
]
ODD_VALUES = ["0", "-1", "1e-300", "1e300", "nan", "inf", "-inf", "", "abc", "1,2", "0x10", "2.5", "1e-9", "7"]


@pytest.mark.parametrize("flag", NUMERIC_FLAGS)
def test_any_numeric_value_runs_or_fails_with_one_line(tmp_path, capsys, flag):
    """Property over odd values of every numeric flag: status 0 with a complete output
    folder, or status 2 with one stderr line and no folder; never a traceback."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    @settings(max_examples=len(ODD_VALUES) + 6, deadline=None, database=None, derandomize=True)
    @given(value=st.one_of(st.sampled_from(ODD_VALUES), st.floats().map(repr)))
    def check(value):
        out = tmp_path / "out"
        name, _, param = flag.partition(" ")
        arg = [name, f"{param}={value}"] if param else [f"{name}={value}"]
        controller = ["--controller", "lqr-preview"] if name in ("--q", "--r", "--preview") else []
        duration = [] if name == "--duration" else ["--duration", "0.3"]
        try:
            status = main(["run", *arg, *controller, *duration, "--road", "sine", "--no-log", "--out", str(out)])
        except SystemExit as exc:  # argparse
            status = exc.code
        err = capsys.readouterr().err.strip().splitlines()
        if status == 0:
            assert (out / "run.json").exists() and (out / "trajectory.csv").exists()
        else:
            assert status == 2 and len(err) == 1 and err[0].startswith("quartercar: error:"), err
            assert not out.exists()
        if out.exists():
            import shutil

            shutil.rmtree(out)

    check()


def test_run_does_not_replace_a_folder_that_is_not_a_run(tmp_path, monkeypatch, capsys):
    """`--out` naming a user's folder (or `.`) is refused, not deleted; a previous run's folder is replaced."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("mine")
    for out in (".", str(tmp_path)):
        assert main(["run", "--duration", "0.05", "--no-log", "--out", out]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert (
            len(err) == 1
            and "holds no quartercar-output.json of an earlier `quartercar run`: not replacing it" in err[0]
        )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
    run_dir = tmp_path / "r"
    for _ in range(2):
        assert main(["run", "--duration", "0.05", "--no-log", "--out", str(run_dir)]) == 0
    assert (run_dir / "run.json").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "r"]
