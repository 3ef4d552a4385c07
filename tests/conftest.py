"""Shared test set-up: the checkout on sys.path, a headless Matplotlib, and the test tiers.

``make test`` runs every test; ``make test-fast`` (``pytest -m "not slow"``) the fast tier,
under a minute on a 2-core machine. A test is in the full tier only when it is marked
``@pytest.mark.slow`` or uses a fixture of :data:`SLOW_FIXTURES` (a whole study run once
per module). ``tests/test_tiers.py`` holds that the fast tier still reaches every module.
"""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

# Module-scoped fixtures that run a whole study: ``reproduce --quick`` (test_reproduction)
# and the default rig validation (test_rig_validation).
SLOW_FIXTURES = frozenset({"quick_out", "validation"})


def pytest_collection_modifyitems(config, items):
    for item in items:
        if SLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
