"""Reading profiles: named, frozen sets of the reconstruction choices, each classified by its support.

Every choice a profile can switch has a :class:`Reading` per value, marked by what
supports it: ``stated`` (the report's words, quoted whole), ``critique`` (the report's
own critique of, or remedy for, what it did) or ``convention`` (the text is silent; the
source is named). :data:`LITERAL` takes every stated choice and the project's
conventions elsewhere; :data:`CORRECTED` adds the report's own remedies (the
road-relative LQR state of its section 6.1 critique). The ablation switches one choice
of :data:`LITERAL` at a time. Profiles are chosen from the text, never per claim from
the verdicts (docs/reproduction.md#reading-profiles quotes them).

A profile acts on specs: :func:`apply_controller` and :func:`apply_road` give the
controller and road a run uses under it, and :meth:`Profile.controller_defaults` /
:meth:`Profile.road_defaults` the options it supplies to a user study (sweep TOML), where
options the file gives explicitly win.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from .errors import InputError
from .spec import ControllerSpec, IdFit, RoadSpec, RunSpec, StateConvention

# Army course profiles are reported detrended with a 60 ft high-pass (WES 6-W method).
ARMY_DETREND_M = 18.288
# The controllers' own GPC horizon [ticks] (ControllerSpec.horizon), the ablation's alternative.
PROJECT_GPC_HORIZON = 20

Reidentify = Literal["closed-loop", "operating-point"]
Basis = Literal["stated", "critique", "convention"]
BASES: tuple[Basis, ...] = ("stated", "critique", "convention")
ELLIPSES = ("...", "\u2026")
LQR_FORMS = ("lqr", "lqr-preview")
GPC_FORMS = ("gpc-implicit", "gpc-explicit", "gpc-preview")
# The report's GPC forms (section 4.3-4.4); gpc-preview is the project's extension (section 8's future work).
REPORT_GPC_FORMS = ("gpc-implicit", "gpc-explicit")


@dataclass(frozen=True)
class Reading:
    """One value of a reconstruction choice with what supports it.

    Attributes
    ----------
    value : Any
        The :class:`Profile` field's value.
    basis : {"stated", "critique", "convention"}
        ``stated``: the report's words say it; ``critique``: the report's own critique of,
        or remedy for, what it did; ``convention``: the text is silent and ``support``
        names the source.
    summary : str
        What the value does.
    support : str
        The report's words quoted whole (``stated``, ``critique``: no ellipsis, which could
        drop words bearing on the choice), or the source (``convention``).

    Raises
    ------
    ValueError
        An unknown basis, an empty support, or a quote with an ellipsis.
    """

    value: Any
    basis: Basis
    summary: str
    support: str

    def __post_init__(self) -> None:
        if self.basis not in BASES:
            raise ValueError(f"unknown basis {self.basis!r}; choose from {', '.join(BASES)}")
        if not self.support.strip():
            raise ValueError(f"reading {self.value!r} has no support")
        if self.basis != "convention" and any(e in self.support for e in ELLIPSES):
            raise ValueError(
                f"a {self.basis} reading quotes the report whole: {self.support[:60]!r}... has an ellipsis"
            )


@dataclass(frozen=True)
class Choice:
    """One reconstruction choice: :data:`LITERAL`'s reading and the ablation's alternative.

    Attributes
    ----------
    field : str
        The :class:`Profile` field.
    literal : Reading
        The value :data:`LITERAL` takes.
    other : Reading
        The value the ablation's ``literal+FIELD`` switches to.
    """

    field: str
    literal: Reading
    other: Reading

    @property
    def value(self) -> Any:
        """The ablation's value."""
        return self.other.value

    @property
    def summary(self) -> str:
        return self.other.summary

    def reading(self, value: Any) -> Reading:
        """The reading of ``value`` (one of the two)."""
        return self.literal if value == self.literal.value else self.other


CHOICES: tuple[Choice, ...] = (
    Choice(
        "lqr_state",
        Reading(
            "absolute",
            "stated",
            "LQR state of absolute heights [z_s, zd_s, z_u, zd_u] above the starting reference",
            'report section 3: "[d] is the disturbance vector comprised of: d , and \\dot{d} ,"; section 6.1: '
            '"The quarter-car model assumed that the internal states were available for feedback control. '
            "Several of these states are not good choices for optimal control or practical implementation. For "
            "instance, tire height above the starting reference point skews the objective function for a step "
            'input and chassis vertical velocity is difficult to measure." (the states the authors used)',
        ),
        Reading(
            "relative",
            "critique",
            "LQR state relative to the road: [z_s - z_u, zd_s, z_u - z_r, zd_u] instead of absolute heights",
            'report section 6.1, the critique of its own states: "Several of these states are not good choices '
            "for optimal control or practical implementation. For instance, tire height above the starting "
            "reference point skews the objective function for a step input and chassis vertical velocity is "
            'difficult to measure."',
        ),
    ),
    Choice(
        "gpc_horizon",
        Reading(
            None,
            "stated",
            "GPC prediction and control horizon equal to the ARX order p (tables 3-4: 6 ticks)",
            "report section 4.3: its predictor stacks the outputs y_{t+0} to y_{t+p} on the commands u_{t+0} "
            'to u_{t+p} (the equation, paraphrased); "Defining the following control law matrices, [the '
            "equations] yields control laws that calculate the next p commands, [the equation] where u_{t+p} "
            'corresponds to the control commands p steps into the future." and "However, only the next control '
            'commands are of interest, thus the rows of [u] corresponding to future data can be dropped."; '
            'tables 3-4: "ARX model size 6"',
        ),
        Reading(
            PROJECT_GPC_HORIZON,
            "convention",
            f"GPC horizon of {PROJECT_GPC_HORIZON} ticks (0.2 s) instead of the ARX order",
            "the project's earlier default (ControllerSpec.horizon), the length of the LQR preview of tables 3-4; "
            "not the report's GPC",
        ),
    ),
    Choice(
        "perryman3_highpass_m",
        Reading(
            None,
            "convention",
            "the Perryman 3 stand-in as generated (ISO 8608 class D, wavelengths to 90 m)",
            "ISO 8608's class D spectrum (the report gives no profile data nor any detrending)",
        ),
        Reading(
            ARMY_DETREND_M,
            "convention",
            "Perryman 3 stand-in detrended with a 60 ft (18.3 m) high-pass, as Army course profiles are reported",
            "the Army's convention for course roughness (RMS of the profile detrended with a 60 ft high-pass, WES "
            "6-W method); the stand-in's ISO band reaches 90 m wavelengths, which a measured course profile "
            "reported that way does not carry; not the report's words",
        ),
    ),
    Choice(
        "reidentify",
        Reading(
            "closed-loop",
            "stated",
            "re-identified GPC implicit re-fits in closed loop, in real time, repeatedly (identifications from "
            "t = 1 s and 6 s), each law taking over when its identification ends",
            'report section 6.3: "The weakness of GPC with Implicit Disturbances can be overcome by performing '
            "real-time system identification at new operating speed. A new system identification can be "
            "performed while the control system is already in closed-loop. This allows the algorithm to use a "
            'control law optimized over the current operating range."; figure 17: "Effects of multiple system '
            'identifications for GPC with implicit disturbance of closed loop system in real-time."',
        ),
        Reading(
            "operating-point",
            "convention",
            "re-identified GPC implicit identifies open loop, before the run, on a sine at the operating "
            "frequency (speed / wavelength) instead of re-fitting in closed loop",
            "the project's: the table's open-loop sine identification moved to the road frequency; the report "
            "identifies in closed loop (section 6.3, figure 17), so this is not its procedure",
        ),
    ),
    Choice(
        "id_fit",
        Reading(
            "pinv",
            "stated",
            "rank-deficient identification fitted by the plain pseudo-inverse",
            'report section 4.3: "Solve for \\bar{Y} by applying the psuedoinverse to V ."',
        ),
        Reading(
            "scaled",
            "convention",
            "rank-deficient identification fitted by the column-scaled minimum-norm solution instead of the plain "
            "pseudo-inverse",
            "numerical practice (equilibrated least squares), not the report's; shown in the ablation because "
            "the implicit law depends on it off the identification frequency",
        ),
    ),
)


@dataclass(frozen=True)
class Profile:
    """A named reading of the report.

    Attributes
    ----------
    name : str
    description : str
    lqr_state : {"absolute", "relative"}
        State of the LQR forms.
    gpc_horizon : int or None
        Horizon [control ticks] of the report's GPC forms (gpc-implicit, gpc-explicit); None: equal
        to the controller's ARX order (section 4.3).
    perryman3_highpass_m : float or None
        High-pass wavelength [m] applied to the Perryman 3 stand-in (None: the raw ISO profile).
    reidentify : {"closed-loop", "operating-point"}
        How the re-identification study's GPC implicit is re-identified.
    id_fit : {"pinv", "scaled"}
        Fit of the rank-deficient identification.
    """

    name: str
    description: str
    lqr_state: StateConvention = "absolute"
    gpc_horizon: int | None = None
    perryman3_highpass_m: float | None = None
    reidentify: Reidentify = "closed-loop"
    id_fit: IdFit = "pinv"

    def switched(self) -> list[Choice]:
        """The choices this profile makes differently from :data:`LITERAL`."""
        return [c for c in CHOICES if getattr(self, c.field) != getattr(LITERAL, c.field)]

    def readings(self) -> list[tuple[Choice, Reading]]:
        """Every choice with the reading this profile takes."""
        return [(c, c.reading(getattr(self, c.field))) for c in CHOICES]

    def controller_defaults(self, name: str, arx_order: int = 6) -> dict[str, Any]:
        """The controller options this profile supplies to controller ``name`` (``arx_order``: its ARX order)."""
        out: dict[str, Any] = {}
        if name in LQR_FORMS and self.lqr_state != "absolute":
            out["state_convention"] = self.lqr_state
        if name in REPORT_GPC_FORMS:
            out["horizon"] = arx_order if self.gpc_horizon is None else self.gpc_horizon
        if name in GPC_FORMS and self.id_fit != "pinv":
            out["id_fit"] = self.id_fit
        return out

    def road_defaults(self, kind: str) -> dict[str, Any]:
        """The road options this profile supplies to a road of ``kind``."""
        if kind == "perryman3" and self.perryman3_highpass_m is not None:
            return {"highpass_m": self.perryman3_highpass_m}
        return {}


LITERAL = Profile(
    "literal",
    "every choice the report states (absolute heights, GPC horizon = ARX order, closed-loop re-identification "
    "in real time, pseudo-inverse) and the project's conventions where it is silent",
)
CORRECTED = Profile(
    "corrected",
    "literal with the report's own remedy: the LQR state relative to the road its section 6.1 critique points to",
    lqr_state="relative",
)
PROFILES: dict[str, Profile] = {p.name: p for p in (LITERAL, CORRECTED)}


def profile(name: str) -> Profile:
    """The profile called ``name`` (one of :data:`PROFILES` or an ablation ``literal+FIELD``).

    Raises
    ------
    InputError
        Unknown name.
    """
    if name in PROFILES:
        return PROFILES[name]
    for p in ablation():
        if p.name == name:
            return p
    raise InputError(f"unknown profile {name!r}; choose from {', '.join(profile_names())}")


def ablation() -> list[Profile]:
    """:data:`LITERAL` with one choice switched, for each of :data:`CHOICES`."""
    return [
        dataclasses.replace(LITERAL, name=f"literal+{c.field}", description=c.summary, **{c.field: c.value})
        for c in CHOICES
    ]


def profile_names() -> list[str]:
    """Every name :func:`profile` accepts: the named profiles, then the ablation's."""
    return list(PROFILES) + [p.name for p in ablation()]


def apply_controller(ctrl: ControllerSpec, prof: Profile | None, keep: Sequence[str] = ()) -> ControllerSpec:
    """``ctrl`` under ``prof`` (None: unchanged, the controllers' own defaults).

    The profile's options replace the spec's, except those named in ``keep`` (options a
    study or a user's file sets on purpose): every profile sets the horizon of the
    report's GPC forms (:data:`LITERAL`: the ARX order). Under ``reidentify="operating-point"`` a GPC
    implicit that re-identifies in closed loop (``reidentify_at_s``) identifies on the
    run's own road frequency instead (``id_disturbance="operating"``).
    """
    if prof is None:
        return ctrl
    options = {k: v for k, v in prof.controller_defaults(ctrl.name, ctrl.arx_order).items() if k not in keep}
    if prof.reidentify == "operating-point" and ctrl.name == "gpc-implicit" and ctrl.reidentify_at_s:
        options.update(reidentify_at_s=(), id_disturbance="operating")
    return dataclasses.replace(ctrl, **options) if options else ctrl


def apply_road(road: RoadSpec, prof: Profile | None, keep: Sequence[str] = ()) -> RoadSpec:
    """``road`` under ``prof`` (None: unchanged), but for the options named in ``keep``."""
    if prof is None:
        return road
    options = {k: v for k, v in prof.road_defaults(road.kind).items() if k not in keep}
    return dataclasses.replace(road, **options) if options else road


def apply(spec: RunSpec, prof: Profile | str) -> RunSpec:
    """A run spec under a profile: its controller and road as :func:`apply_controller` / :func:`apply_road` give."""
    p = profile(prof) if isinstance(prof, str) else prof
    return dataclasses.replace(spec, controller=apply_controller(spec.controller, p), road=apply_road(spec.road, p))


def default_profiles() -> list[Profile]:
    """What the full reproduction runs: every named profile, then the ablation's single switches."""
    return list(PROFILES.values()) + ablation()
