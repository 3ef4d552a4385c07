"""The curated public API of ``quartercar_mj`` (``__all__``), loaded lazily."""

import subprocess
import sys

import pytest

import quartercar_mj as qc


@pytest.mark.parametrize("name", qc.__all__)
def test_every_public_name_resolves(name):
    assert getattr(qc, name) is not None


def test_unknown_names_are_attribute_errors():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        qc.nope  # noqa: B018


def test_importing_the_package_loads_no_heavy_library():
    code = "import sys, quartercar_mj; print(sorted(m for m in ('mujoco', 'control', 'scipy') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_a_run_through_the_public_api():
    result = qc.simulate(
        qc.RunSpec(vehicle=qc.vehicle("light"), road=qc.RoadSpec("curb"), speed_mps=5.0, duration_s=1.0)
    )
    assert isinstance(result, qc.RunResult)
    assert len(result.trajectory) == 100 and result.metrics["rms_zdd_s_mps2"] > 0
