"""C19-C22: the statements of the report that no earlier claim tested, on synthetic rows.

Each test builds the rows a claim reads with numbers chosen on either side of the claim's
threshold (read from the vague-word table), so the verdict, the margin and ``flips_at``
come from the criterion, not from a stored run.
"""

import dataclasses

import pytest

from quartercar_mj.reproduction import wording
from quartercar_mj.reproduction.claims import NOT, PARTLY, REPRODUCED, evaluate_claims

SPEEDS = (1.0, 5.0, 20.0)


def by_id(rows, modes=None):
    modes = modes or {"light": (1.237, 12.15), "heavy": (1.055, 10.95)}
    return {c.id: c for c in evaluate_claims(rows, modes, check_grid=False)}


def row(study, label, speed, vehicle="light", road="curb", **metrics):
    return {"study": study, "label": label, "vehicle.name": vehicle, "road.kind": road, "speed_mps": speed, **metrics}


def curb_peaks(peaks):
    """6.1 curb rows: ``peaks`` maps (vehicle, label) to the peak chassis acceleration [m/s²]."""
    return [
        row("6.1-algorithms", lab, s, vehicle=veh, peak_zdd_s_mps2=p, norm_response=0.0)
        for (veh, lab), p in peaks.items()
        for s in SPEEDS
    ]


def test_c19_preview_between_passive_and_lqr_is_partly():
    """The issue's measurement: preview 26.6 against 19.5 passive and 37.9 plain LQR: below plain LQR only."""
    peaks = {}
    for veh in ("light", "heavy"):
        peaks |= {(veh, "passive"): 19.5, (veh, "lqr"): 37.9, (veh, "lqr-preview"): 26.6}
    c = by_id(curb_peaks(peaks))["C19"]
    assert c.verdict == PARTLY
    assert "lqr-preview 26.6 vs passive 19.5 and lqr 37.9" in c.evidence
    # The closest comparison: 26.6/37.9 = 0.70 against 1/reducing = 1; it flips at reducing = 37.9/26.6.
    assert c.flips_at == f"reducing = {37.9 / 26.6:.3g}"


def test_c19_below_both_is_reproduced_and_above_both_is_not():
    low, high = {}, {}
    for veh in ("light", "heavy"):
        low |= {(veh, "passive"): 20.0, (veh, "lqr"): 40.0, (veh, "lqr-preview"): 15.0}
        high |= {(veh, "passive"): 20.0, (veh, "lqr"): 40.0, (veh, "lqr-preview"): 45.0}
    assert by_id(curb_peaks(low))["C19"].verdict == REPRODUCED
    assert by_id(curb_peaks(high))["C19"].verdict == NOT


def test_c19_reads_reducing_from_the_word_table(monkeypatch):
    """At reducing = 1.5 a peak 15/20 = 0.75 of the passive car's is no longer 'reducing' (needs <= 0.667)."""
    peaks = {}
    for veh in ("light", "heavy"):
        peaks |= {(veh, "passive"): 20.0, (veh, "lqr"): 40.0, (veh, "lqr-preview"): 15.0}
    monkeypatch.setitem(wording.WORDS, "reducing", dataclasses.replace(wording.WORDS["reducing"], value=1.5))
    c = by_id(curb_peaks(peaks))["C19"]
    assert c.verdict == PARTLY and "1/1.5" in c.criterion


def id_rows(bands, n_speeds=8):
    """Both 6.3 identification studies: ``bands`` maps an ID frequency [Hz] to its valid speeds."""
    grid = [0.25 * 2.0**k for k in range(n_speeds)]  # 0.25 ... 32 m/s
    rows = []
    for study in ("6.3-identification-gpc-implicit", "6.3-identification-gpc-explicit"):
        for f, valid in bands.items():
            for s in grid:
                rows.append(
                    row(
                        study,
                        f"ID sine {f:g} Hz",
                        s,
                        road="sine",
                        norm_response=0.3 if s in valid else -0.5,
                        **{"controller.id_frequency_Hz": f},
                    )
                )
    return rows


def test_c20_narrow_band_about_the_id_frequency_is_reproduced():
    """2.5 Hz valid at 1-4 m/s (centre 2), 10 Hz at 4-16 m/s (centre 8): 3/8 of the grid each, about their frequency."""
    c = by_id(id_rows({2.5: {1.0, 2.0, 4.0}, 10.0: {4.0, 8.0, 16.0}}))["C20"]
    assert c.verdict == REPRODUCED, c.evidence
    assert "centre 2 Hz" in c.evidence and "centre 8 Hz" in c.evidence


def test_c20_a_band_far_from_its_frequency_or_too_wide_fails():
    """10 Hz valid only at 0.5-1 m/s (centre 0.71, a factor 14 off): fails; valid at 6-7 of 8 speeds: too wide."""
    far = by_id(id_rows({2.5: {1.0, 2.0, 4.0}, 10.0: {0.5, 1.0}}))["C20"]
    assert far.verdict == PARTLY  # half of each form's sine IDs pass: mean 0.5 >= partly-holds
    wide = by_id(id_rows({2.5: {0.25, 0.5, 1.0, 2.0, 4.0, 8.0}, 10.0: {0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0}}))["C20"]
    assert wide.verdict == NOT


def test_c20_moves_with_narrow(monkeypatch):
    rows = id_rows({2.5: {1.0, 2.0, 4.0}, 10.0: {4.0, 8.0, 16.0}})
    monkeypatch.setitem(wording.WORDS, "narrow", dataclasses.replace(wording.WORDS["narrow"], value=0.25))
    assert by_id(rows)["C20"].verdict == NOT  # 3/8 = 0.375 > 0.25 for every band


def gpc_implicit_rows(valid_counts, n=8):
    """6.1 GPC implicit on every (vehicle, road): ``valid_counts`` maps (vehicle, road) to the valid speeds."""
    grid = [0.25 * 2.0**k for k in range(n)]
    return [
        row("6.1-algorithms", "gpc-implicit", s, vehicle=veh, road=road, norm_response=0.2 if i < k else -1.0)
        for (veh, road), k in valid_counts.items()
        for i, s in enumerate(grid)
    ]


def test_c21_very_narrow_speed_range():
    cases = {(v, r): 0 for v in ("light", "heavy") for r in ("sine", "curb", "perryman3")}
    narrow = by_id(gpc_implicit_rows(cases | {("light", "sine"): 2}))["C21"]
    assert narrow.verdict == REPRODUCED and "light sine valid at 2/8" in narrow.evidence  # 2/8 = 0.25
    nowhere = by_id(gpc_implicit_rows(cases))["C21"]
    assert nowhere.verdict == PARTLY and "valid at no speed anywhere" in nowhere.evidence
    broad = by_id(gpc_implicit_rows({k: 6 for k in cases}))["C21"]
    assert broad.verdict == NOT
    assert broad.flips_at == "very-narrow = 0.75"


def modes_rows(c_s=816.46):
    veh = {"vehicle.c_s_Nspm": c_s, "vehicle.k_s_Npm": 19960.0, "vehicle.sprung_mass_kg": 1155.6 / 4}
    return [
        row("6.1-algorithms", "passive", 1.0, vehicle=v, road="sine", norm_response=0.0, **veh)
        for v in ("light", "heavy")
    ]


@pytest.mark.parametrize(
    ("modes", "c_s", "verdict"),
    [
        # The tables' numbers themselves, and the footnote's ratio c_s / (2 sqrt(k_s m_s)) = 0.170.
        ({"light": (1.237, 12.15), "heavy": (1.055, 10.95)}, 816.46, REPRODUCED),
        # A wheel-hop mode 0.5 % above the table's 12.15 Hz (12.21): not as printed, but close.
        ({"light": (1.237, 12.21), "heavy": (1.055, 10.95)}, 816.46, PARTLY),
        # A damping ratio of 0.2 (c_s 960.5): 18 % off.
        ({"light": (1.237, 12.15), "heavy": (1.055, 10.95)}, 960.5, NOT),
    ],
)
def test_c22_modes_against_tables_1_2(modes, c_s, verdict):
    c = by_id(modes_rows(c_s), modes)["C22"]
    assert c.verdict == verdict, c.evidence
    assert "vs table 12.15" in c.evidence and "vs table 0.17" in c.evidence


def sensor_rows(height, deflection):
    """The tire-sensor study on the curb, both vehicles: median responses of the two GPC implicit laws."""
    return [
        row("ext-gpc-tire-sensor", lab, s, vehicle=veh, norm_response=resp)
        for veh in ("light", "heavy")
        for lab, resp in (("passive", 0.0), ("gpc-implicit", height), ("gpc-implicit tire deflection", deflection))
        for s in SPEEDS
    ]


@pytest.mark.parametrize(
    ("height", "deflection", "verdict"),
    [
        (-2.0, 0.1, REPRODUCED),  # the offset gone, the law no longer much worse: the cause holds
        (-2.0, -1.0, PARTLY),  # better but still 'much' worse (J = 2 J_open >= 1.5 J_open)
        (-2.0, -3.0, NOT),  # sensing the deflection is worse still: not the cause
    ],
)
def test_c23_the_tire_height_offset_as_the_cause(height, deflection, verdict):
    c = by_id(sensor_rows(height, deflection))["C23"]
    assert c.verdict == verdict, c.evidence
    assert f"sensing deflection {deflection:.3g} vs tire height {height:.3g}" in c.evidence


def tire_curb_rows(contact, envelope=None, speeds=(2.0, 20.0)):
    """The tire-curb study, both vehicles: the idealized step (gain 1, no corner) and each contact
    tire's curb-input filter, ``(G(0), largest gain below the corner, corner [Hz], largest gain an
    octave above it)``; rise peaks at half the idealized tire's."""
    envelope = envelope or contact
    out = []
    for veh in ("light", "heavy"):
        for lab, (g0, below, fc, above) in (
            ("passive ideal", (1.0, 1.0, float("nan"), float("nan"))),
            ("passive contact", contact),
            ("passive contact-envelope", envelope),
        ):
            for s in speeds:
                out.append(
                    row(
                        "ext-tire-curb",
                        lab,
                        s,
                        vehicle=veh,
                        curb_input_gain0=g0,
                        curb_input_max_below_corner=below,
                        curb_input_corner_Hz=fc,
                        curb_input_max_above_octave=above,
                        curb_input_nyquist_Hz=50.0,
                        curb_rise_length_m=0.2236,
                        curb_rise_peak_zdd_s_mps2=10.0 if lab == "passive ideal" else 5.0,
                        curb_rise_peak_tire_force_N=1e4 if lab == "passive ideal" else 4e3,
                    )
                )
    return out


@pytest.mark.parametrize(
    ("contact", "envelope", "verdict"),
    [
        ((1.0, 1.0, 5.0, 0.3), None, REPRODUCED),  # a clean low-pass on every run
        ((1.0, 1.0, 5.0, 0.3), (1.0, 1.3, 14.0, 1.1), PARTLY),  # the enveloping tire amplifies, rings above
        ((1.0, 1.0, float("nan"), float("nan")), None, NOT),  # no corner below the Nyquist frequency: the step
        ((1.0, 1.0, 30.0, float("nan")), None, NOT),  # a corner whose octave lies past the band: roll-off unseen
        ((1.0, 1.0, 5.0, 0.79), None, NOT),  # back above -3 dB by more than 'effectively' (0.778)
        ((0.85, 1.0, 5.0, 0.3), None, NOT),  # the tire does not pass the curb's level
    ],
)
def test_c24_the_tire_low_pass_filters_the_curb(contact, envelope, verdict):
    c = by_id(tire_curb_rows(contact, envelope))["C24"]
    assert c.verdict == verdict, c.evidence
    assert "light passive contact: 2 m/s corner" in c.evidence
    # f_c L / v, the corner against the rigid wheel's rise time (L = 0.2236 m), printed for every run.
    if contact[2] == 5.0:
        assert f"(f_c L/v {5.0 * 0.2236 / 2.0:.3g})" in c.evidence
    # The consequence: the rise peaks against the idealized tire's (5 / 10, 4e3 / 1e4).
    assert "2 m/s 0.5 / 0.4" in c.evidence


def test_c24_flips_where_the_ripple_meets_effectively():
    """The closest comparison is the gain an octave above the corner, 0.75 against 0.707 (1 + 0.1):
    it flips at effectively = 0.75 sqrt(2) - 1."""
    c = by_id(tire_curb_rows((1.0, 1.0, 5.0, 0.75)))["C24"]
    assert c.verdict == REPRODUCED
    assert c.flips_at == f"effectively = {0.75 * 2**0.5 - 1:.3g}"


def test_c24_reads_its_threshold_from_the_wording_table(monkeypatch):
    rows = tire_curb_rows((1.0, 1.0, 5.0, 0.75))
    assert by_id(rows)["C24"].verdict == REPRODUCED
    monkeypatch.setitem(wording.WORDS, "effectively", dataclasses.replace(wording.WORDS["effectively"], value=0.05))
    c = by_id(rows)["C24"]
    assert c.verdict == NOT and "1 + 0.05" in c.criterion
