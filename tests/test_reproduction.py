"""``quartercar reproduce --quick`` end to end: every artifact, normalizations, resume, determinism."""

import csv
import re
from pathlib import Path

import numpy as np
import pytest

from quartercar_mj.app import cli
from quartercar_mj.integrity import verify_sums
from quartercar_mj.reproduction.claims import REPRODUCED, evaluate_claims
from quartercar_mj.reproduction.report import ALGORITHM_FIGURES
from quartercar_mj.reproduction.studies import report_studies


@pytest.fixture(scope="module")
def quick_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "quick"
    assert cli.main(["reproduce", "--quick", "--out", str(out), "--no-progress"]) == 0
    return out


def read_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_quick_reproduce_writes_every_artifact(quick_out):
    studies = report_studies(quick=True)
    rows = read_rows(quick_out / "results.csv")
    assert len(rows) == sum(s.n_runs for s in studies)
    assert {r["study"] for r in rows} == {s.name for s in studies}
    figs = {p.name for p in (quick_out / "figures").iterdir()}
    for (veh, road), fid in ALGORITHM_FIGURES.items():
        assert f"{fid}-algorithms-{veh}-{road}.png" in figs
    assert {
        "fig10-lqr-preview-curb-light.png",
        "fig11-lqr-preview-curb-light-closeup.png",
        "fig14-preview-horizon-summary.png",
        "fig18-weights-lqr.png",
    } <= figs
    assert all((quick_out / "figures" / f).stat().st_size > 10_000 for f in figs)
    assert (quick_out / "sweep.rrd").stat().st_size > 0 and (quick_out / "store.sqlite").exists()
    md = (quick_out / "REPRODUCTION.md").read_text()
    for i in range(1, 19):
        assert re.search(rf"^\| C{i} \| .* \| \*\*(reproduced|partly|not reproduced|not evaluated)\*\* \|$", md, re.M)
    assert "## Reconstruction decisions used" in md and "synthetic stand-in" in md
    # Every figure the report links exists.
    for name in re.findall(r"\(figures/([^)]+)\)", md):
        assert name in figs
    # SHA256SUMS, written last, covers every artifact but the resumable store.
    listed = {c.name for c in verify_sums(quick_out) if c.ok}
    assert listed == {"quartercar-output.json", "results.csv", "sweep.rrd", "REPRODUCTION.md"} | {
        f"figures/{f}" for f in figs
    }


def test_normalizations_on_the_report_grid(quick_out):
    """Passive gives response 0; LQR with R = 1 (the reference) gives actuator 1."""
    rows = read_rows(quick_out / "results.csv")
    passive = [r for r in rows if r["label"] == "passive"]
    lqr = [r for r in rows if r["study"] == "6.1-algorithms" and r["label"] == "lqr"]
    assert passive and all(float(r["norm_response"]) == 0.0 for r in passive)
    assert lqr and all(float(r["norm_actuator"]) == 1.0 for r in lqr)
    assert all(float(r["J_open"]) > 0 for r in lqr)


def test_quick_results_match_the_stored_copy(quick_out):
    """``tests/data/reproduce-quick-results.csv`` was written by ``reproduce --quick`` on main
    before the layout change (tip 02cdccc); a change that moves code must not move a digit.
    A change meant to move numbers replaces the copy and says why in its commit."""
    stored = (Path(__file__).parent / "data" / "reproduce-quick-results.csv").read_bytes()
    assert (quick_out / "results.csv").read_bytes() == stored


def test_reproduce_resumes_and_is_deterministic(quick_out, tmp_path):
    """A second run finds every case in the store and rewrites an identical results table."""
    before = (quick_out / "results.csv").read_bytes()
    assert cli.main(["reproduce", "--quick", "--out", str(quick_out), "--no-progress"]) == 0
    assert (quick_out / "results.csv").read_bytes() == before


def test_claims_follow_the_numbers():
    """The preview-lead claim (C6) turns on the stored lead time, nothing else."""

    def rows(lead):
        return [
            {
                "study": "6.1-time-histories",
                "label": "lqr-preview",
                "vehicle.name": "light",
                "road.kind": "curb",
                "speed_mps": 10.0,
                "curb_command_lead_s": lead,
                "curb_settling_s": 1.0,
                "norm_response": -0.1,
            },
            {
                "study": "6.1-time-histories",
                "label": "passive",
                "vehicle.name": "light",
                "road.kind": "curb",
                "speed_mps": 10.0,
                "curb_command_lead_s": 0.0,
                "curb_settling_s": 3.0,
                "norm_response": 0.0,
            },
        ]

    modes = {"light": (1.24, 12.2), "heavy": (1.06, 10.95)}
    c6 = {c.id: c for c in evaluate_claims(rows(0.2), modes)}["C6"]
    assert c6.verdict == REPRODUCED and "0.2 s before" in c6.evidence
    assert {c.id: c for c in evaluate_claims(rows(0.0), modes)}["C6"].verdict == "not reproduced"


def test_settling_claim_uses_only_settled_times():
    """C5 (b): a settling time that is only the window's length (curb_settled = 0) cannot
    count as faster; a passive car that never settled is a lower bound, shown as ``> T``."""

    def rows(preview_settled, passive_settled):
        # (a) fails: on the speed sweep preview does better than open loop on both vehicles.
        sweep = [
            {
                "study": "6.1-algorithms",
                "label": "lqr-preview",
                "vehicle.name": veh,
                "road.kind": "curb",
                "speed_mps": 10.0,
                "norm_response": 0.2,
            }
            for veh in ("light", "heavy")
        ]
        return sweep + [
            {
                "study": "6.1-time-histories",
                "label": "lqr-preview",
                "vehicle.name": "light",
                "road.kind": "curb",
                "speed_mps": 10.0,
                "curb_command_lead_s": 0.0,
                "curb_settling_s": 1.0,
                "curb_settled": preview_settled,
                "norm_response": 0.1,
            },
            {
                "study": "6.1-time-histories",
                "label": "passive",
                "vehicle.name": "light",
                "road.kind": "curb",
                "speed_mps": 10.0,
                "curb_command_lead_s": 0.0,
                "curb_settling_s": 3.0,
                "curb_settled": passive_settled,
                "norm_response": 0.0,
            },
        ]

    modes = {"light": (1.24, 12.2), "heavy": (1.06, 10.95)}

    def c5(*flags):
        return {c.id: c for c in evaluate_claims(rows(*flags), modes)}["C5"]

    assert c5(1.0, 1.0).verdict == "partly"  # (b) holds, (a) does not (response > 0)
    assert c5(0.0, 1.0).verdict == "not reproduced" and "lqr-preview > 1 s" in c5(0.0, 1.0).evidence
    lower_bound = c5(1.0, 0.0)
    assert lower_bound.verdict == "partly" and "passive > 3 s" in lower_bound.evidence


def preview_rows(response_of_n):
    """Synthetic 6.2 rows: the same normalized response at two speeds for each horizon."""
    return [
        {
            "study": "6.2-preview-horizon",
            "label": f"N={n}",
            "vehicle.name": "light",
            "road.kind": "sine",
            "speed_mps": s,
            "norm_response": response_of_n(n),
        }
        for n in (0, 5, 10, 20, 50, 100)
        for s in (1.0, 5.0)
    ]


def test_preview_claim_needs_early_saturation():
    """C11: a response that saturates by N = 10 reproduces the claim; one still growing to N = 100 does not."""
    modes = {"light": (1.24, 12.2), "heavy": (1.06, 10.95)}
    saturating = {c.id: c for c in evaluate_claims(preview_rows(lambda n: 0.5 * min(n, 10) / 10), modes)}["C11"]
    growing = {c.id: c for c in evaluate_claims(preview_rows(lambda n: 0.5 * n / 100), modes)}["C11"]
    assert saturating.verdict == REPRODUCED
    assert growing.verdict == "not reproduced"


def test_curves_stay_aligned_when_a_run_diverged():
    """A diverged run's row has no metrics: it reads as NaN at its speed, not as a shorter curve."""
    from quartercar_mj.reproduction.claims import curve

    rows = [{"label": "a", "speed_mps": s, "norm_response": 0.1 * s} for s in (1.0, 2.0, 3.0)]
    rows[1] = {"label": "a", "speed_mps": 2.0, "status": "unstable"}
    speeds, values = curve(rows, "a", "norm_response")
    np.testing.assert_array_equal(speeds, [1.0, 2.0, 3.0])
    assert values[0] == pytest.approx(0.1) and np.isnan(values[1]) and values[2] == pytest.approx(0.3)


def test_claims_are_registered_once_in_order():
    """Each claim is one registered criterion; ``evaluate_claims`` returns them in the registry's order."""
    from quartercar_mj.reproduction.claims import REGISTRY, claim

    assert [c.id for c in REGISTRY] == [f"C{i}" for i in range(1, 19)]
    modes = {"light": (1.24, 12.2), "heavy": (1.06, 10.95)}
    assert [c.id for c in evaluate_claims([], modes)] == [c.id for c in REGISTRY]
    with pytest.raises(ValueError, match="C1 registered twice"):
        claim("C1", section="", text="", figures=(), criterion="", study="", needs=())(lambda ctx: ("", ""))
