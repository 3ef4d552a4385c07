"""The report's studies (sections 6.1-6.4 and two extensions) as named declarative specs.

:func:`report_studies` lists them; ``quartercar reproduce`` runs them through
:mod:`quartercar_mj.studies.execute` and :mod:`quartercar_mj.reproduction.claims` turns the store into
figures, ``results.csv`` and ``REPRODUCTION.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace

from ..params import vehicle
from ..profiles import LITERAL, Profile, apply_controller, apply_road
from ..spec import ControllerSpec, RoadSpec, RunSpec
from ..studies.grid import PASSIVE, Study, Variant, log_speeds

ALGORITHMS = ("lqr", "lqr-preview", "gpc-implicit", "gpc-explicit")
ROADS = (RoadSpec("sine"), RoadSpec("curb"), RoadSpec("perryman3"))
# Speed of the time histories (figures 9-11) [m/s]; the report does not give it.
TIME_HISTORY_SPEED_MPS = 10.0
# Preview horizons of section 6.2 [control ticks] ("from 0 (basic LQR) to 100 points").
PREVIEW_HORIZONS = (0, 1, 2, 5, 10, 20, 50, 100)
# Section 6.3: sine identification roads [Hz] besides the table's 10 Hz, white noise and
# the 1-5-7-11-17 Hz multi-sine.
ID_SINE_HZ = (2.0, 5.0, 10.0, 20.0)
# Figure 17 ("multiple system identifications ... of closed loop system in real-time"):
# GPC implicit re-identifies in closed loop twice, each identification starting at these
# times [s] and switching laws when its id_samples ticks end (1-5 s, 6-10 s; the second
# identifies under the first's law).
REIDENTIFY_AT_S = (1.0, 6.0)
# The re-identification study's runs are this long [s], so that the scoring window after
# the last switch holds several periods at every speed.
REIDENTIFY_DURATION_S = 20.0
# The window figure 17 makes its point on starts this long after the last switch [s]: the
# 1 Hz first-order filter of J has then forgotten the previous law and the excitation
# (time constant 0.16 s; e^-6 after 1 s).
REIDENTIFY_SETTLE_S = 1.0
REIDENTIFY_SCORE_FROM_S = REIDENTIFY_AT_S[-1] + ControllerSpec().id_samples * RunSpec.control_dt_s + REIDENTIFY_SETTLE_S
# Figure 17's time history is drawn at the grid speed nearest this one [m/s].
REIDENTIFY_HISTORY_SPEED_MPS = 5.0
# Section 6.3 multi-sine identification: the exact fit (refused: the data do not determine
# it) and variants that can be tested: the data matrix's directions below id_cutoff x the
# largest singular value dropped (truncated SVD, a stated data resolution), and a higher
# ARX order whose lags resolve the five-tone road (docs/decisions.md#identification-quality).
MULTISINE_LABEL = "ID multi-sine 1-5-7-11-17 Hz"
MULTISINE_CUTOFFS = (1e-4, 1e-3)
MULTISINE_HIGH_ORDER = 16
# Section 6.4: force weights R around the tables' R = 1 (state weights at table values).
WEIGHTS_R = (0.1, 1.0, 10.0, 100.0)
# Diagnostics: an actuator limit no run reaches [N] (the LQR forms without saturation).
UNSATURATED_LIMIT_N = 1e9
UNSATURATED = "diag-unsaturated"
# Road realizations of the Perryman 3 stand-in (the runs' seeds 0 .. N-1) that the claims
# reading it are evaluated over (:func:`quartercar_mj.reproduction.claims.evaluate_claims`).
REALIZATIONS_FULL = 20
REALIZATIONS_QUICK = 3
# The studies whose Perryman 3 runs are repeated over the realizations (the claims C8-C11,
# C15 and C16 read them); seed 0 stays in the study itself, seeds 1 .. N-1 run in a
# companion study of this suffix, so the seed-0 rows keep their place in results.csv.
REALIZED_STUDIES = ("6.1-algorithms", "6.2-preview-horizon", "6.4-control-weights")
REALIZATIONS_SUFFIX = ".realizations"
# Section 6.1's cause of GPC implicit's curb result (the tire-height offset), tested by
# sensing the tire deflection instead.
TIRE_SENSOR = "ext-gpc-tire-sensor"
# Section 5.2: the curb as each tire passes it on (claim C24): the passive car on the three
# tires, at speeds from where the rigid wheel's rise (0.22 m light, 0.32 m heavy) takes a
# quarter of a second to where it takes about a control tick; 4 s runs hold the rise
# window (tire_input.RISE_WINDOW_AFTER_S after the edge) at 1 m/s.
TIRE_CURB = "ext-tire-curb"
TIRE_CURB_TIRES = ("ideal", "contact", "contact-envelope")
TIRE_CURB_SPEEDS_MPS = (1.0, 2.0, 5.0, 10.0, 20.0)
TIRE_CURB_SPEEDS_QUICK_MPS = (2.0, 20.0)
TIRE_CURB_DURATION_S = 4.0
# Its time histories are kept at these speeds (the figure's left panels).
TIRE_CURB_HISTORY_MPS = (2.0, 20.0)


@dataclass(frozen=True)
class Grid:
    """Speed grids of the full and the quick study."""

    algorithms: tuple[float, ...]
    others: tuple[float, ...]


FULL = Grid(algorithms=log_speeds(0.25, 40.0, 30), others=log_speeds(0.25, 40.0, 16))
QUICK = Grid(algorithms=(1.0, 5.0, 20.0), others=(1.0, 5.0, 20.0))


def _v(label: str, name: str, beyond: bool = False, **options) -> Variant:
    return Variant(label, ControllerSpec(name=name, **options), beyond)


def _under(study: Study, prof: Profile, keep: tuple[str, ...] = ()) -> Study:
    """``study`` with its controllers and roads as ``prof`` reads them (``keep``: options the study fixes)."""
    variants = tuple(
        dataclasses.replace(v, controller=apply_controller(v.controller, prof, keep)) for v in study.variants
    )
    roads = tuple(apply_road(r, prof) for r in study.roads)
    # The normalized actuator's reference is the profile's LQR too.
    reference = None if study.reference is None else apply_controller(study.reference, prof)
    return dataclasses.replace(study, variants=variants, roads=roads, reference=reference)


def _study(name: str, title: str, vehicles, roads, speeds, variants, **kw) -> Study:
    return Study(name, title, tuple(vehicles), tuple(roads), tuple(speeds), tuple(variants), **kw)


def realizations(quick: bool = False) -> int:
    """Road realizations N of the Perryman 3 stand-in (full or quick grid)."""
    return REALIZATIONS_QUICK if quick else REALIZATIONS_FULL


def realized_name(study: str) -> str:
    """The study name of ``study``'s seeds 1 .. N-1 (``"6.1-algorithms.realizations"``)."""
    return study + REALIZATIONS_SUFFIX


def base_name(study: str) -> str:
    """The study a realization study repeats (``study`` itself if it is none)."""
    return study.removesuffix(REALIZATIONS_SUFFIX)


def _realized(study: Study, n: int) -> Study | None:
    """``study``'s Perryman 3 grid points at seeds 1 .. ``n - 1`` (variants beyond the report
    left out: no claim reads them), or None if it has no Perryman 3 road or ``n < 2``."""
    roads = tuple(r for r in study.roads if r.kind == "perryman3")
    if n < 2 or not roads:
        return None
    variants = tuple(v for v in study.variants if not v.beyond_report)
    return dataclasses.replace(
        study, name=realized_name(study.name), roads=roads, variants=variants, seeds=tuple(range(1, n)), keep=()
    )


def report_studies(quick: bool = False, profile: Profile = LITERAL, realize: bool = False) -> list[Study]:
    """The studies of the report's sections 6.1-6.4, plus the extensions.

    Parameters
    ----------
    quick : bool
        A reduced grid (3 speeds, fewer variants) that runs in well under a minute.
    profile : Profile
        The reading of the report (:mod:`quartercar_mj.profiles`); the state-convention
        extension keeps its two conventions under every profile.
    realize : bool
        Add the Perryman 3 road realizations (:func:`realizations`) of the studies in
        :data:`REALIZED_STUDIES`, as companion studies (:func:`realized_name`).
    """
    grid = QUICK if quick else FULL
    light, heavy = vehicle("light"), vehicle("heavy")
    passive = Variant("passive", PASSIVE)
    algorithms = tuple(_v(a, a) for a in ALGORITHMS)
    horizons = (0, 5, 20, 100) if quick else PREVIEW_HORIZONS
    id_sines = (5.0, 10.0) if quick else ID_SINE_HZ
    weights = (1.0, 10.0) if quick else WEIGHTS_R
    studies = [
        _study(
            "6.1-algorithms",
            "6.1 algorithms",
            (light, heavy),
            ROADS,
            grid.algorithms,
            (passive, *algorithms, _v("gpc-preview (beyond report)", "gpc-preview", beyond=True)),
        ),
        _study(
            "6.1-time-histories",
            "6.1 time histories (figures 9-11)",
            (light,),
            (RoadSpec("curb"),),
            (TIME_HISTORY_SPEED_MPS,),
            (passive, _v("gpc-implicit", "gpc-implicit"), _v("lqr-preview", "lqr-preview")),
            keep=(("light", "curb", TIME_HISTORY_SPEED_MPS),),
        ),
        _study(
            "6.2-preview-horizon",
            "6.2 preview horizon (LQR with preview)",
            (light,),
            (RoadSpec("sine"), RoadSpec("perryman3")),
            grid.others,
            (passive, *(_v(f"N={n}", "lqr-preview", preview_samples=n) for n in horizons)),
        ),
    ]
    for form in ("gpc-implicit", "gpc-explicit"):
        studies.append(
            _study(
                f"6.3-identification-{form}",
                f"6.3 identification disturbance ({form})",
                (light,),
                (RoadSpec("sine"),),
                grid.others,
                (
                    passive,
                    *(_v(f"ID sine {f:g} Hz", form, id_disturbance="sine", id_frequency_Hz=f) for f in id_sines),
                    _v("ID white noise", form, id_disturbance="white"),
                    _v(MULTISINE_LABEL, form, id_disturbance="multisine"),
                    *(
                        _v(f"{MULTISINE_LABEL} (cutoff {c:g})", form, id_disturbance="multisine", id_cutoff=c)
                        for c in MULTISINE_CUTOFFS
                    ),
                    _v(
                        f"{MULTISINE_LABEL} (order {MULTISINE_HIGH_ORDER})",
                        form,
                        id_disturbance="multisine",
                        arx_order=MULTISINE_HIGH_ORDER,
                    ),
                ),
            )
        )
    history_speed = min(grid.others, key=lambda v: abs(math.log(v / REIDENTIFY_HISTORY_SPEED_MPS)))
    studies += [
        _study(
            "6.3-reidentification",
            "6.3 closed-loop re-identification (figure 17)",
            (light,),
            (RoadSpec("sine"),),
            grid.others,
            (
                passive,
                _v("gpc-implicit", "gpc-implicit"),
                _v("gpc-implicit re-identified", "gpc-implicit", reidentify_at_s=REIDENTIFY_AT_S),
                _v("gpc-explicit", "gpc-explicit"),
                _v("lqr", "lqr"),
                _v("lqr-preview", "lqr-preview"),
            ),
            duration_s=REIDENTIFY_DURATION_S,
            score_from_s=REIDENTIFY_SCORE_FROM_S,
            keep=(("light", "sine", history_speed),),
        ),
        _study(
            "6.4-control-weights",
            "6.4 control weights",
            (light,),
            (RoadSpec("perryman3"),),
            grid.others,
            (passive, *(_v(f"{a} R={r:g}", a, r=r) for a in ALGORITHMS for r in weights)),
        ),
        _study(
            "ext-state-convention",
            "LQR state convention on the curb (beyond the report)",
            (light,) if quick else (light, heavy),
            (RoadSpec("curb"),),
            grid.others,
            (
                passive,
                *(
                    _v(f"{a} {c}", a, beyond=(c == "relative"), state_convention=c)
                    for a in ("lqr", "lqr-preview")
                    for c in ("absolute", "relative")
                ),
            ),
        ),
        _study(
            TIRE_SENSOR,
            "GPC implicit sensing tire deflection instead of tire height on the curb (beyond the report)",
            (light, heavy),
            (RoadSpec("curb"),),
            grid.others,
            (
                passive,
                _v("gpc-implicit", "gpc-implicit"),
                _v("gpc-implicit tire deflection", "gpc-implicit", beyond=True, gpc_tire_sensor="deflection"),
            ),
        ),
        _study(
            TIRE_CURB,
            "the curb as each tire passes it on: passive, idealized, rigid-wheel and enveloping tire "
            "(report section 5.2; beyond the report)",
            (light, heavy),
            (RoadSpec("curb"),),
            TIRE_CURB_SPEEDS_QUICK_MPS if quick else TIRE_CURB_SPEEDS_MPS,
            (passive,),
            reference=None,
            duration_s=TIRE_CURB_DURATION_S,
            tires=TIRE_CURB_TIRES,
            keep=tuple((v.name, "curb", s) for v in (light, heavy) for s in TIRE_CURB_HISTORY_MPS),
        ),
        _study(
            UNSATURATED,
            "diagnostics: the LQR forms with the actuator limit removed (beyond the report)",
            (
                replace(light, actuator_limit_N=UNSATURATED_LIMIT_N),
                replace(heavy, actuator_limit_N=UNSATURATED_LIMIT_N),
            ),
            ROADS,
            grid.algorithms,
            (passive, *(_v(a, a, beyond=True) for a in ("lqr", "lqr-preview"))),
        ),
    ]
    out = [_under(s, profile, ("state_convention",) if s.name == "ext-state-convention" else ()) for s in studies]
    if realize:
        extra = [_realized(s, realizations(quick)) for s in out if s.name in REALIZED_STUDIES]
        out += [s for s in extra if s is not None]
    return out
