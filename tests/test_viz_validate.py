"""Validators: the formats' own checkers accept good logs and reject broken ones.

Reference behaviour: ``rerun rrd verify`` / ``rerun mcap check`` (rerun 0.41) and the
``mcap`` reader's CRC checks (docs/logs.md, the checks of `viz.validate`).
"""

from __future__ import annotations

import shutil

import pytest

from quartercar_mj import params, viz
from quartercar_mj.app.output import write_run
from quartercar_mj.sim import simulate
from quartercar_mj.spec import RoadSpec, RunSpec
from quartercar_mj.viz.validate import check_mcap, verify_rrd


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    result = simulate(RunSpec(vehicle=params.vehicle("light"), road=RoadSpec("curb"), duration_s=1.0))
    return write_run(result, tmp_path_factory.mktemp("v") / "run")


def _truncated(src, dst):
    data = src.read_bytes()
    dst.write_bytes(data[: len(data) // 2])
    return dst


def _flipped(src, dst, at: int):
    data = bytearray(src.read_bytes())
    data[at] ^= 0xFF
    dst.write_bytes(bytes(data))
    return dst


def test_good_logs_pass(logs):
    rrd, mcap = verify_rrd(logs / viz.RUN_RRD), check_mcap(logs / viz.RUN_MCAP)
    assert rrd.ok, rrd.detail
    assert mcap.ok, mcap.detail


def test_truncated_logs_fail(logs, tmp_path):
    assert not verify_rrd(_truncated(logs / viz.RUN_RRD, tmp_path / "t.rrd")).ok
    assert not check_mcap(_truncated(logs / viz.RUN_MCAP, tmp_path / "t.mcap")).ok


def test_rrd_garbage_and_empty_fail_although_verify_exits_0(tmp_path):
    """``rerun rrd verify`` exits 0 on an empty file ("0 files verified"): the count decides."""
    empty = tmp_path / "empty.rrd"
    empty.write_bytes(b"")
    garbage = tmp_path / "garbage.rrd"
    garbage.write_bytes(bytes(range(256)) * 20)
    assert not verify_rrd(empty).ok
    assert not verify_rrd(garbage).ok
    assert not verify_rrd(tmp_path / "missing.rrd").ok


def test_corrupted_mcap_fails(logs, tmp_path):
    """A byte flipped inside the compressed chunk data breaks its CRC."""
    size = (logs / viz.RUN_MCAP).stat().st_size
    for frac in (0.3, 0.5, 0.7):
        bad = _flipped(logs / viz.RUN_MCAP, tmp_path / f"f{frac}.mcap", int(size * frac))
        assert not check_mcap(bad).ok, frac


def test_corrupted_rrd_structure_fails(logs, tmp_path):
    """A flipped byte in the first message header (after the 12-byte file header) is caught.

    RRD has no checksums: flips inside a compressed payload can pass (see viz.validate).
    """
    bad = _flipped(logs / viz.RUN_RRD, tmp_path / "h.rrd", 16)
    assert not verify_rrd(bad).ok
    copy = shutil.copy(logs / viz.RUN_RRD, tmp_path / "copy.rrd")
    assert verify_rrd(copy).ok
