"""The package installs: a wheel built from the checkout carries the models and runs anywhere.

Builds the wheel, installs it (no editable link back to the checkout) into a fresh virtual
environment outside the checkout, and runs a 1 s run there from another directory. The
fresh environment borrows the test environment's third-party libraries through a ``.pth``
line, so nothing is downloaded; ``quartercar_mj`` itself comes only from the wheel.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    # Built from a copy of the tracked and new files: setuptools keeps a build/ folder in
    # the source tree, whose stale files from earlier builds would end up in the wheel.
    src = tmp_path_factory.mktemp("src")
    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split("\0")
    for name in filter(None, files):
        if (ROOT / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, src / name)
    out = tmp_path_factory.mktemp("wheel")
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(src)]
    subprocess.run(cmd, check=True, capture_output=True, cwd=out)
    (path,) = out.glob("quartercar_mj-*.whl")
    return path


def test_the_wheel_holds_the_models_and_no_generic_top_level_names(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"quartercar_mj"}
    models = {Path(n).name for n in names if n.startswith("quartercar_mj/mjcf/") and n.endswith(".xml")}
    assert models == {p.name for p in (ROOT / "quartercar_mj" / "mjcf").glob("*.xml")}
    assert "quartercar_mj/controllers/lqr.py" in names and "quartercar_mj/viz/rrd.py" in names
    entry = next(n for n in names if n.endswith("entry_points.txt"))
    assert "quartercar = quartercar_mj.app.cli:main" in zipfile.ZipFile(wheel).read(entry).decode()


@pytest.mark.slow
def test_the_installed_wheel_runs_outside_the_checkout(wheel, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    cmd = [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--target", str(site), str(wheel)]
    subprocess.run(cmd, check=True, capture_output=True)
    # Third-party libraries from the test environment, after the wheel on sys.path.
    (site / "zz-borrowed-libraries.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = subprocess.run(
        [str(python), "-c", "import quartercar_mj.plants.mjcf as m; print(m.__file__, m.MJCF_DIR)"],
        check=True,
        capture_output=True,
        text=True,
        cwd=work,
    ).stdout.split()
    assert all(Path(p).is_relative_to(site) for p in where), where
    run = [str(python), "-m", "quartercar_mj", "run", "--duration", "1", "--speed", "5", "--out", "run", "--no-log"]
    proc = subprocess.run(run, capture_output=True, text=True, cwd=work)
    assert proc.returncode == 0, proc.stderr
    record = json.loads((work / "run" / "run.json").read_text())
    assert record["n_ticks"] == 100 and record["metrics"]["rms_zdd_s_mps2"] > 0
