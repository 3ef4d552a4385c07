"""The rig's Markdown reports: ``VALIDATION.md`` of a rig validation
(:func:`validation_markdown`) and ``SIZING.md`` of a sizing (:func:`sizing_markdown`).

They format what :mod:`quartercar_mj.rig.validate` and :mod:`quartercar_mj.rig.sizing`
computed; nothing here runs or checks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..fmt import number
from ..rig_spec import mass_scale
from .checks import DRIVE_CASE, RIG_CASE, Check, vehicle_masses
from .drive import LIMIT_UNITS
from .plan import LEFT_OUT, is_gpc, road_label
from .sizing import RIG_TOML, Sizing
from .validate import RigValidation

VALIDATION_MD = "VALIDATION.md"
CHECKS_CSV = "checks.csv"


def _fmt(value: float) -> str:
    return number(value, digits=4, missing="n/a")


def _cell(c: Check) -> str:
    pct = c.margin_fraction
    if c.margin == 0.0 and c.limit == 0.0:
        margin = "none"
    elif c.margin == 0.0:
        margin = "at limit"
    elif math.isfinite(pct):
        margin = f"{100 * pct:+.0f} %"
    else:
        margin = f"{c.margin:+.4g} {c.unit}" if math.isfinite(c.margin) else "n/a"
    return f"{'PASS' if c.passed else '**FAIL**'} {margin}"


def _bound(c: Check) -> str:
    return ("<=" if c.inclusive else "<") if c.sense == "max" else (">=" if c.inclusive else ">")


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|---" * len(header) + "|"] + ["| " + " | ".join(r) + " |" for r in rows]


def _check_rows(checks: Sequence[Check]) -> list[list[str]]:
    return [
        [c.case, c.name, _fmt(c.measured), f"{_bound(c)} {_fmt(c.limit)}", c.unit, _fmt(c.margin), _cell(c), c.note]
        for c in checks
    ]


def _pct(x: float) -> str:
    return f"{100 * x:.0f} %"


def _amplitudes(v: RigValidation) -> str:
    return ", ".join(f"{d.label} {d.amplitude_fraction:.3g}" for d in v.drives)


def _verdict_head(v: RigValidation, extra: str = "") -> str:
    """``PASS, 226 of 226 checks pass; 11 of 15 cases played (73 %, the plan requires 67 %)``."""
    n_fail, n = len(v.failed()), len(v.checks)
    played, cases = len(v.played()), len(v.cases)
    need = v.plan.min_played_fraction
    head = f"{'PASS' if v.passed else 'FAIL'}, {n - n_fail} of {n} checks pass"
    head += f"; {played} of {cases} cases played ({_pct(v.played_fraction)}, the plan requires {_pct(need)}"
    return head + ("" if v.enough_played else ": too few") + extra + ")"


def _not_played_groups(v: RigValidation) -> dict[str, list[str]]:
    """The cases not played, grouped by the kind of reason."""
    groups: dict[str, list[str]] = {}
    for case, why in v.not_played.items():
        kind = why.split(":")[0]
        groups.setdefault(kind, []).append(case)
    return groups


def summary_line(v: RigValidation) -> str:
    """The verdict in one line (what ``quartercar validate-rig`` prints): the checks, the
    cases played and not played (and why), the amplitude each road was played at and the
    cases whose tire load went negative."""
    parts = [_verdict_head(v)]
    if v.not_played:
        groups = "; ".join(f"{', '.join(cases)} ({kind})" for kind, cases in _not_played_groups(v).items())
        parts.append(f"not played: {groups}")
    if v.drives:
        parts.append(f"roads played at {_amplitudes(v)} of their amplitude")
    if v.rig.tire == "unilateral":
        lifted = v.lifted()
        parts.append(
            f"unilateral tire: left the platform in {len(lifted)} of {len(v.played())} played cases"
            + (f": {', '.join(d.case for d in lifted)}" if lifted else "")
        )
        return "; ".join(parts)
    tension = v.tension()
    parts.append(
        f"bilateral tire: load negative (tension: a real tire would leave the platform) in {len(tension)} of "
        f"{len(v.played())} played cases" + (f": {', '.join(d.case for d in tension)}" if tension else "")
    )
    return "; ".join(parts)


def _airborne(seconds: float, count: int) -> str:
    """``0.42 s (7x)``, or ``not run``."""
    return "not run" if count < 0 else f"{seconds:.3g} s ({count}x)"


def verdict_lines(v: RigValidation) -> list[str]:
    """The first lines of ``VALIDATION.md``: the verdict and what it tested."""
    plan = v.plan
    lines = [
        "**"
        + _verdict_head(
            v,
            f"; `min_played_fraction` {plan.min_played_fraction:.3g}: a case not played tests nothing of the rig "
            "and counts against the verdict",
        ).replace(", ", "**: ", 1)
        + ".",
        "",
    ]
    if v.not_played:
        lines.append(f"- **Not played** ({len(v.not_played)} of {len(v.cases)} cases):")
        lines += [f"  - {case}: {why}" for case, why in v.not_played.items()]
    else:
        lines.append(f"- **Played**: all {len(v.cases)} cases.")
    if v.drives:
        lines.append(
            "- **Amplitude played** (band RMS of the drive over the road's, the band the vehicle responds to; "
            f"the plan's roads, the report's by default): {_amplitudes(v)}."
        )
    played = len(v.played())
    if v.rig.tire == "unilateral":
        return lines + _lifted_lines(v, played) + [""]
    tension = v.tension()
    if tension:
        lines.append(
            f"- **Tire load negative in {len(tension)} of {played} played cases** (bilateral tire spring, "
            '`tire = "bilateral"`, on the rig and in the car model): the tire spring pulls the '
            "wheel down where a real tire would leave the platform (the road, for the car). The rig and the "
            "car model agree there only because both tire springs are bilateral; no lift-off is modelled. "
            "Minimum tire load, rig / car model, against the static load:"
        )
        lines += [
            f"  - {d.case}: {_fmt(d.rig_min_tire_N)} / {_fmt(d.car_min_tire_N)} N of {_fmt(d.static_tire_N)} N"
            for d in tension
        ]
    else:
        lines.append(
            f'- **Tire load** (bilateral tire spring, `tire = "bilateral"`): positive throughout in all '
            f"{played} played cases (the tire stays on)."
        )
    return lines + [""]


def _lifted_lines(v: RigValidation, played: int) -> list[str]:
    """The tire lines of ``VALIDATION.md`` for a unilateral tire: where it left the platform."""
    lifted = v.lifted()
    if not lifted:
        return [
            f'- **Tire** (unilateral tire spring, `tire = "unilateral"`, on the rig and in the car model): '
            f"on the platform throughout in all {played} played cases."
        ]
    return [
        f"- **Tire left the platform in {len(lifted)} of {played} played cases** (unilateral tire spring, "
        '`tire = "unilateral"`, on the rig and in the car model: no load, and no pull, while airborne). '
        "Time airborne (lift-offs), rig / car model:"
    ] + [
        f"  - {d.case}: {_airborne(d.rig_airborne_s, d.rig_liftoffs)} / {_airborne(d.car_airborne_s, d.car_liftoffs)}"
        for d in lifted
    ]


def validation_markdown(v: RigValidation, figure: str | None = None) -> str:
    """The ``VALIDATION.md`` report.

    (a) what the test plan asks of any shaker: the vehicle's own masses, the report's
    literal roads at the plan's speeds against the envelope, the drives built from the
    plan's roads (and ``figure``, the envelope plot's file name, if given); (b) the rig's
    own checks: rig, drives, a run x check matrix, the mechanism effects and the worst
    case per check.
    """
    plan, rig = v.plan, v.rig
    n_fail = len(v.failed())
    lines = [f"# Test-rig validation: {v.vehicle.name} vehicle", ""]
    lines += verdict_lines(v)
    lines += [
        f"{len(v.checks) - n_fail} of {len(v.checks)} checks pass "
        f"({n_fail} fail). Rig: carriages up to {rig.max_carriage_mass_kg:g} kg (ARL-TR-5524 section 8); the "
        f"other limits are this rig specification's (`checks.csv` has every number). Vehicle masses: "
        f"`{plan.masses}`. Runs: {', '.join(plan.controllers)} on the drives of "
        f"{', '.join(road_label(r) for r in plan.roads)} at {', '.join(f'{s:g}' for s in plan.speeds_mps)} m/s, "
        f"{plan.duration_s:g} s each ({v.wall_time_s:.1f} s wall).",
        "",
        "Margin: distance to the limit on the safe side (limit - measured for an upper limit), in % of the "
        "limit; a check passes when it is positive.",
        "",
        "## (a) What the test plan asks of any shaker",
        "",
    ]
    lines += _plan_section(v)
    lines += _roads_section(v, figure)
    lines += _checks_section(v)
    return "\n".join(lines) + "\n"


def _plan_section(v: RigValidation) -> list[str]:
    """Part (a), its first paragraphs: the vehicle's own masses, the controllers left out,
    how the GPCs identify on the rig."""
    plan, rig = v.plan, v.rig
    lines: list[str] = []
    own = vehicle_masses(v.vehicle, rig)
    masses = "; ".join(f"{name} {kg:.4g} kg" for name, kg, _ in own)
    scale = mass_scale(v.vehicle, rig)
    lines.append(
        f"The vehicle's own masses: {masses}, on carriages of up to {rig.max_carriage_mass_kg:g} kg"
        + (
            f": over by {max(kg - lim for _, kg, lim in own):.4g} kg; the scaled "
            f"representation carries it times {scale:.4g} (frequencies, damping ratios and displacements kept)."
            if scale < 1
            else ": within."
        )
    )
    left_out = {c: why for c, why in LEFT_OUT.get(v.vehicle.name, {}).items() if c not in plan.controllers}
    if left_out:
        lines += ["", "The report's controllers this plan leaves out for this vehicle, and why:", ""]
        lines += [f"- **{c}**: {why}." for c, why in left_out.items()]
    gpcs = [c for c in plan.controllers if is_gpc(c)]
    if gpcs and (plan.identification_noise_m is not None or plan.identification_cutoff is not None):
        how = []
        if plan.identification_noise_m is not None:
            how.append(
                f"a white-noise identification road of {_fmt(plan.identification_noise_m)} m RMS at most (what "
                "the shaker plays within its envelope)"
            )
        if plan.identification_cutoff is not None:
            how.append(
                f"the fit at the data's resolution of {_fmt(plan.identification_cutoff)}: directions of the "
                "column-scaled identification data below that fraction of the largest are not fitted (the shaker "
                "servo's platform and the guide friction add such directions, which the vehicle does not have; the "
                "car's data have none between it and rounding, so the car's fit is the report's)"
            )
        lines += [
            "",
            f"The GPCs ({', '.join(gpcs)}) identify on the rig, and the car compared with alike: "
            + "; ".join(how)
            + ".",
        ]
    return lines


def _roads_section(v: RigValidation, figure: str | None) -> list[str]:
    """Part (a), the roads: the literal roads against the envelope, the plan's drives, the
    envelope figure and what each case asks of the vehicle."""
    plan = v.plan
    lines: list[str] = []
    if v.feasibility:
        lines += [
            "",
            "The report's roads as they are (the shaker's limits in brackets; force: static load, platform inertia "
            "and the passive vehicle's tire load):",
            "",
        ]
        rows = []
        for f in v.feasibility:
            cells = [f.road, f"{f.speed_mps:g}"]
            for name, (d, lim) in f.demand.items():
                cells.append(f"{d:.4g} {LIMIT_UNITS[name]} ({d / lim:.3g} x)")
            cells.append("yes" if f.playable else f"**no**: {max(f.ratios().values()):.3g} x the envelope")
            rows.append(cells)
        lines += _table(["road", "speed [m/s]", "stroke", "velocity", "acceleration", "force", "playable"], rows)
    if v.drives:
        lines += [
            "",
            f"The plan's drives ({plan.drive_mode}; distortion: change of the RMS height over the band the "
            f"vehicle responds to, accepted up to {plan.drive_tolerance:g}, a sine's up to "
            f"{plan.sine_drive_tolerance:g}: its amplitude reduced to the envelope at its frequency):",
            "",
        ]
        rows = [
            [
                d.label,
                d.method,
                f"{d.distortion:.3g}",
                f"{d.demand.stroke_m:.4g}",
                f"{d.demand.velocity_mps:.4g}",
                f"{d.demand.acceleration_mps2:.4g}",
                f"{d.demand.force_N:.4g}",
                d.detail,
            ]
            for d in v.drives
        ]
        lines += _table(
            ["drive", "method", "distortion", "stroke [m]", "velocity [m/s]", "acc. [m/s^2]", "force [N]", "how"], rows
        )
    if figure:
        lines += ["", f"![Shaker envelope and the plan's demands]({figure})"]
    if v.demands:
        travel = v.demands[0].travel_m
        beyond = v.beyond_vehicle()
        lines += [
            "",
            f"What each case asks of the vehicle: the idealized car (no end stops) on the same drive, against the "
            f"vehicle's suspension travel of {_fmt(travel)} m the plan assumes. {len(v.demands) - len(beyond)} of "
            f"{len(v.demands)} cases stay within it and are played on the rig"
            + (
                f"; {len(beyond)} ask more of the car model itself, which no rig reproduces: they are the plan's, "
                "not played (no rig check)."
                if beyond
                else "."
            ),
            "",
        ]
        lines += _table(
            ["case", "peak suspension travel [m]", "RMS [m]", "of the vehicle's travel", "played"],
            [
                [
                    d.case,
                    f"{d.peak_m:.4g}",
                    f"{d.rms_m:.4g}",
                    f"{d.peak_m / d.travel_m:.3g} x" if math.isfinite(d.travel_m) else "n/a",
                    "yes" if d.played else "**no**: beyond the vehicle",
                ]
                for d in v.demands
            ],
        )
    return lines


def _checks_section(v: RigValidation) -> list[str]:
    """Part (b): the rig, drive and run checks, the latency effects, the worst case per
    check and the runs not made."""
    rig_rows = [c for c in v.checks if c.case == RIG_CASE]
    drive_rows = [c for c in v.checks if c.case.startswith(f"{DRIVE_CASE}: ")]
    runs = [c for c in v.checks if c.case != RIG_CASE and not c.case.startswith(f"{DRIVE_CASE}: ")]
    lines: list[str] = []
    lines += ["", "## (b) The rig's own checks", "", "### Rig checks", ""]
    lines += _table(["case", "check", "measured", "limit", "unit", "margin", "verdict", "note"], _check_rows(rig_rows))
    if drive_rows:
        lines += ["", "### Drives against the rig's limits", ""]
        lines += _table(
            ["case", "check", "measured", "limit", "unit", "margin", "verdict", "note"], _check_rows(drive_rows)
        )
    made = [c for c in runs if math.isfinite(c.measured)]
    if made:
        # One row per run and check (as the rig's and the drives' tables): a page wide,
        # the margin in the check's unit, the verdict with the margin in % of the limit.
        lines += ["", "### Run checks", ""]
        lines += _table(["case", "check", "measured", "limit", "unit", "margin", "verdict", "note"], _check_rows(made))
    if v.effects:
        lines += [
            "",
            "### One control period of extra latency (reported, not checked)",
            "",
            "A loop that writes its command a control period late (the real-time target's own one-sample "
            "latency is checked above); its effect on each run's objective:",
            "",
        ]
        lines += _table(
            ["run", "objective", "on the rig", "one tick late", "effect"],
            [[e.case, e.objective, f"{e.value:.4g}", f"{e.changed:.4g}", f"{100 * e.effect:.1f} %"] for e in v.effects],
        )

    def rank(c: Check) -> float:
        return c.margin_fraction if math.isfinite(c.margin_fraction) else c.margin

    worst: dict[str, Check] = {}
    for c in runs:
        if math.isfinite(c.margin) and (c.name not in worst or rank(c) < rank(worst[c.name])):
            worst[c.name] = c
    if worst:
        lines += ["", "### Worst case per run check", ""]
        lines += _table(
            ["check", "run", "measured", "limit", "unit", "margin"],
            [[n, c.case, _fmt(c.measured), f"{_bound(c)} {_fmt(c.limit)}", c.unit, _cell(c)] for n, c in worst.items()],
        )
    notes = [c for c in runs if c.note and not math.isfinite(c.measured)]
    if notes:
        lines += ["", "### Runs not made", ""] + [f"- {c.case}: {c.note}" for c in notes]
    return lines


def sizing_markdown(s: Sizing) -> str:
    """The ``SIZING.md`` report: every need with its worst case and the RigSpec field it sets."""
    p = s.plan
    lines = [
        "# Test-rig sizing",
        "",
        f"Plan: {', '.join(p.vehicles)} ({p.masses} masses); controllers "
        f"{', '.join(p.controllers) if p.controllers else 'each vehicle default'}; drives of "
        f"{', '.join(road_label(r) for r in p.roads)} at {', '.join(f'{v:g}' for v in p.speeds_mps)} m/s, least "
        f"demanding within a distortion of {p.drive_tolerance:g} (a sine's {p.sine_drive_tolerance:g}); "
        f"{p.duration_s:g} s runs; design margin "
        f"{p.margin:g} ({s.wall_time_s:.1f} s wall). Every number is the worst case times {1 + p.margin:g}; "
        f"`{RIG_TOML}` is the base rig with these limits, and `quartercar validate-rig --spec {RIG_TOML} "
        "--vehicle NAME` runs the same plan on it.",
        "",
        "| need | required | worst case | unit | where | RigSpec field | note |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {n.name} | {n.required:.4g} | {n.worst:.4g} | {n.unit} | {n.case} | {n.field or ''} | {n.note} |"
        for n in s.needs
    ]
    if s.notes:
        lines += ["", "## What the limits do not fix", ""] + [f"- {n}" for n in s.notes]
    return "\n".join(lines) + "\n"


__all__ = [
    "CHECKS_CSV",
    "VALIDATION_MD",
    "sizing_markdown",
    "summary_line",
    "validation_markdown",
    "verdict_lines",
]
