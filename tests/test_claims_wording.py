"""The vague-word table is the single source of the claims' thresholds; the claims test what the sentences name."""

import dataclasses

import pytest

from quartercar_mj.reproduction import wording
from quartercar_mj.reproduction.claims import PARTLY, REPRODUCED, evaluate_claims

MODES = {"light": (1.24, 12.2), "heavy": (1.06, 10.95)}


def by_id(rows):
    return {c.id: c for c in evaluate_claims(rows, MODES, check_grid=False)}


def row(study, label, speed, vehicle="light", road="curb", **metrics):
    return {"study": study, "label": label, "vehicle.name": vehicle, "road.kind": road, "speed_mps": speed, **metrics}


def curb_rows(response, preview_settling_s, passive_settling_s=3.0):
    """C4's GPC implicit and C5's LQR with preview on the curb (both vehicles), and C5's time histories."""
    sweep = [
        row("6.1-algorithms", alg, s, vehicle=veh, norm_response=response)
        for veh in ("light", "heavy")
        for alg in ("gpc-implicit", "lqr-preview")
        for s in (1.0, 5.0, 20.0)
    ]
    th = [
        row(
            "6.1-time-histories",
            "lqr-preview",
            10.0,
            curb_settling_s=preview_settling_s,
            curb_settled=1.0,
            curb_command_lead_s=0.1,
        ),
        row(
            "6.1-time-histories",
            "passive",
            10.0,
            curb_settling_s=passive_settling_s,
            curb_settled=1.0,
            curb_command_lead_s=0.0,
        ),
    ]
    return sweep + th


def test_changing_one_word_moves_every_claim_that_uses_it(monkeypatch):
    """'much' is read once: J >= much x J_open (C4, 'much worse') and settling <= passive / much (C5, 'much
    lower'). At 1.5, J = 1.4 J_open and a settling ratio of 0.7 are not 'much'; at 1.3 both are. The other
    claims' thresholds do not move."""
    rows = curb_rows(response=-0.4, preview_settling_s=2.1)
    before = by_id(rows)
    assert wording.value("much") == 1.5
    assert before["C4"].verdict == PARTLY and before["C5"].verdict == PARTLY
    assert "1 - 1.5" in before["C4"].criterion and "/ 1.5" in before["C5"].criterion
    assert before["C4"].flips_at == "much = 1.4" and before["C5"].flips_at == "much = 1.43"
    monkeypatch.setitem(wording.WORDS, "much", dataclasses.replace(wording.WORDS["much"], value=1.3))
    after = by_id(rows)
    assert after["C4"].verdict == REPRODUCED and after["C5"].verdict == REPRODUCED
    assert "1 - 1.3" in after["C4"].criterion and "/ 1.3" in after["C5"].criterion
    moved = {cid for cid in before if before[cid].criterion != after[cid].criterion}
    assert moved == {"C4", "C5", "C23"}  # C23 reads "much" too (no longer much worse)


def test_every_word_has_a_reading_and_a_rationale_and_a_claim():
    criteria = " ".join(c.criterion for c in evaluate_claims([], MODES, check_grid=False))
    for key, w in wording.WORDS.items():
        assert w.key == key and w.words and w.reading and w.rationale and w.value > 0
        # Every word's reading appears in a criterion through the table (no claim keeps its own copy).
        assert f"{w.value:g}" in criteria or key in ("holds", "partly-holds", "clearly"), key


def conv_rows(j_open_abs, j_open_rel, vehicles=("light",)):
    """The state-convention study: the same passive runs scored on the absolute and on the relative state."""
    return [
        row(
            "ext-state-convention",
            f"{alg} {conv}",
            s,
            vehicle=veh,
            J_open=j_open_abs if conv == "absolute" else j_open_rel,
            wk_rms_zdd_s_mps2=1.0,
        )
        for veh in vehicles
        for alg in ("lqr", "lqr-preview")
        for conv in ("absolute", "relative")
        for s in (1.0, 5.0, 20.0)
    ]


@pytest.mark.parametrize(
    ("j_abs", "j_rel", "verdict", "share"),
    [(1000.0, 100.0, REPRODUCED, "0.9"), (1000.0, 800.0, "not reproduced", "0.2")],
)
def test_c18_tests_the_skew_itself(j_abs, j_rel, verdict, share):
    """The share of the open-loop objective that the tire-height offset makes: the absolute state's J_open
    less the relative state's (no offset after the curb), over the absolute state's, against 'skews'."""
    c18 = by_id(conv_rows(j_abs, j_rel))["C18"]
    assert c18.verdict == verdict and f"makes {share} of J_open" in c18.evidence
    assert c18.flips_at == f"skews = {share}"


def test_c12_needs_the_twenty_hertz_width(monkeypatch):
    """Sine IDs whose valid bands shift but span 4 Hz, not about 20 Hz, leave (a) unmet: partly."""
    grid = (1.0, 5.0, 10.0, 20.0, 40.0, 80.0)
    sets = {2.0: {1.0, 5.0}, 5.0: {5.0, 10.0}, 10.0: {10.0, 20.0}, 20.0: {20.0, 40.0}}  # spans 4, 5, 10, 20 Hz
    rows = []
    for hz, valid in sets.items():
        rows += [
            row(
                "6.3-identification-gpc-implicit",
                f"ID sine {hz:g} Hz",
                s,
                road="sine",
                norm_response=0.2 if s in valid else -0.2,
            )
            for s in grid
        ]
    rows += [
        row("6.3-identification-gpc-implicit", "ID white noise", s, road="sine", norm_response=0.1 if s < 20 else -3.0)
        for s in grid
    ]
    c12 = by_id(rows)["C12"]
    assert c12.verdict == PARTLY and "not all within x/÷ 2 of 20 Hz" in c12.evidence
    # The 4 Hz span is 5 x narrower than 20 Hz: read 'about' as a factor 5 and every span is about 20 Hz.
    monkeypatch.setitem(wording.WORDS, "about", dataclasses.replace(wording.WORDS["about"], value=5.0))
    assert by_id(rows)["C12"].verdict == REPRODUCED
