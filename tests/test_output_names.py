"""Results never overwrite each other (issue 20, part 5): default folder names carry every
option that changes the result, a different result is replaced only with ``--force``, and
malformed comma lists are refused."""

from __future__ import annotations

import pytest
from test_bad_input import refused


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
