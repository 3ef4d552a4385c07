"""Shared test set-up: the checkout on sys.path, a headless Matplotlib, and the test tiers.

``make test`` runs every test; ``make test-fast`` (``pytest -m "not slow"``) the fast tier,
under a minute on a 2-core machine. A test is in the full tier only when it is marked
``@pytest.mark.slow`` or uses a fixture of :data:`SLOW_FIXTURES` (a whole study run once
per session or module). ``tests/test_tiers.py`` holds that the fast tier still reaches every
module. docs/performance.md (Command wall times) has what the suite takes and why.
"""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

# Fixtures that run a whole study: ``reproduce --quick`` (:func:`quick_out`, once per session)
# and the default rig validation (test_rig_validation, once per module).
SLOW_FIXTURES = frozenset({"quick_out", "validation"})

# The tests that read :func:`quick_out` are one xdist group (``--dist loadgroup``, the
# Makefile's), so one worker runs the quick study once and the other never waits for it.
QUICK_GROUP = "reproduce-quick"


@pytest.fixture(scope="session")
def quick_out(tmp_path_factory):
    """``quartercar reproduce --quick`` run once into a fresh folder: its outputs, to read only
    (a test that resumes or changes it works on a copy)."""
    from quartercar_mj.app import cli

    out = tmp_path_factory.mktemp("reproduce") / "quick"
    assert cli.main(["reproduce", "--quick", "--out", str(out), "--no-progress"]) == 0
    return out


def pytest_collection_modifyitems(config, items):
    for item in items:
        names = set(getattr(item, "fixturenames", ()))
        if SLOW_FIXTURES & names:
            item.add_marker(pytest.mark.slow)
        if "quick_out" in names:
            item.add_marker(pytest.mark.xdist_group(QUICK_GROUP))
    if hasattr(config, "workerinput"):
        # Under xdist the full tier's tests go first (the order is the same on every worker,
        # as xdist requires): the long ones start while the short ones are left to fill both
        # cores at the end, instead of one long test at the end holding one core alone.
        items.sort(key=lambda item: item.get_closest_marker("slow") is None)
