"""Reading profiles: named, frozen sets of the reconstruction choices the report leaves open.

The report can be read more than one way where it is silent or terse. A profile fixes
every such choice at once; :data:`LITERAL` is the project's defaults (the report's words
taken at face value), and each other profile takes only choices that the report's text,
or the documented conventions of its sources, support (docs/reproduction.md#reading-profiles
quotes them). Profiles are chosen from the text, never per claim from the verdicts.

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

Reidentify = Literal["closed-loop", "operating-point"]
LQR_FORMS = ("lqr", "lqr-preview")
GPC_FORMS = ("gpc-implicit", "gpc-explicit", "gpc-preview")


@dataclass(frozen=True)
class Choice:
    """One reconstruction choice a profile can switch, with the words that support the switch.

    Attributes
    ----------
    field : str
        The :class:`Profile` field.
    value : Any
        Its value when switched away from :data:`LITERAL`.
    summary : str
        What the switch does.
    support : str
        The report's words, or the source's documented convention, behind it.
    """

    field: str
    value: Any
    summary: str
    support: str


CHOICES: tuple[Choice, ...] = (
    Choice(
        "lqr_state",
        "relative",
        "LQR state relative to the road: [z_s - z_u, zd_s, z_u - z_r, zd_u] instead of absolute heights",
        'report section 6.1: "Several of these states are not good choices for optimal control ... tire height '
        'above the starting reference point skews the objective function for a step input"',
    ),
    Choice(
        "perryman3_highpass_m",
        ARMY_DETREND_M,
        "Perryman 3 stand-in detrended with a 60 ft (18.3 m) high-pass, as Army course profiles are reported",
        "the Army's convention for course roughness (RMS of the profile detrended with a 60 ft high-pass, WES "
        "6-W method); the stand-in's ISO band reaches 90 m wavelengths, which a measured course profile "
        "reported that way does not carry",
    ),
    Choice(
        "reidentify",
        "operating-point",
        "re-identified GPC implicit identifies on a sine at the operating frequency (speed / wavelength) "
        "instead of re-fitting in closed loop in real time (identifications from t = 1 s and 6 s)",
        'report section 6.3: "performing real-time system identification at new operating speed ... This '
        'allows the algorithm to use a control law optimized over the current operating range"',
    ),
    Choice(
        "id_fit",
        "scaled",
        "rank-deficient identification fitted by the column-scaled minimum-norm solution instead of the plain "
        "pseudo-inverse",
        "none in the report (it uses the pseudo-inverse); shown in the ablation because the implicit law "
        "depends on it off the identification frequency",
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
    perryman3_highpass_m: float | None = None
    reidentify: Reidentify = "closed-loop"
    id_fit: IdFit = "pinv"

    def switched(self) -> list[Choice]:
        """The choices this profile makes differently from :data:`LITERAL`."""
        return [c for c in CHOICES if getattr(self, c.field) != getattr(LITERAL, c.field)]

    def controller_defaults(self, name: str) -> dict[str, Any]:
        """The controller options this profile supplies to controller ``name``."""
        out: dict[str, Any] = {}
        if name in LQR_FORMS and self.lqr_state != LITERAL.lqr_state:
            out["state_convention"] = self.lqr_state
        if name in GPC_FORMS and self.id_fit != LITERAL.id_fit:
            out["id_fit"] = self.id_fit
        return out

    def road_defaults(self, kind: str) -> dict[str, Any]:
        """The road options this profile supplies to a road of ``kind``."""
        if kind == "perryman3" and self.perryman3_highpass_m is not None:
            return {"highpass_m": self.perryman3_highpass_m}
        return {}


LITERAL = Profile("literal", "the project's defaults: the report's words at face value, LQR on absolute heights")
READER = Profile(
    "reader",
    "every choice the report's text or its sources' conventions support: the relative LQR state, the Army's "
    "60 ft detrending of the course, GPC implicit re-identified at the operating speed; the report's "
    "pseudo-inverse",
    lqr_state="relative",
    perryman3_highpass_m=ARMY_DETREND_M,
    reidentify="operating-point",
)
PROFILES: dict[str, Profile] = {p.name: p for p in (LITERAL, READER)}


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


def apply_controller(ctrl: ControllerSpec, prof: Profile, keep: Sequence[str] = ()) -> ControllerSpec:
    """``ctrl`` under ``prof`` (the literal profile changes nothing).

    The profile's options replace the spec's, except those named in ``keep`` (options a
    study or a user's file sets on purpose). Under ``reidentify="operating-point"`` a GPC
    implicit that re-identifies in closed loop (``reidentify_at_s``) identifies on the
    run's own road frequency instead (``id_disturbance="operating"``).
    """
    options = {k: v for k, v in prof.controller_defaults(ctrl.name).items() if k not in keep}
    if prof.reidentify == "operating-point" and ctrl.name == "gpc-implicit" and ctrl.reidentify_at_s:
        options.update(reidentify_at_s=(), id_disturbance="operating")
    return dataclasses.replace(ctrl, **options) if options else ctrl


def apply_road(road: RoadSpec, prof: Profile, keep: Sequence[str] = ()) -> RoadSpec:
    """``road`` under ``prof``, but for the options named in ``keep``."""
    options = {k: v for k, v in prof.road_defaults(road.kind).items() if k not in keep}
    return dataclasses.replace(road, **options) if options else road


def apply(spec: RunSpec, prof: Profile | str) -> RunSpec:
    """A run spec under a profile: its controller and road as :func:`apply_controller` / :func:`apply_road` give."""
    p = profile(prof) if isinstance(prof, str) else prof
    return dataclasses.replace(spec, controller=apply_controller(spec.controller, p), road=apply_road(spec.road, p))


def default_profiles() -> list[Profile]:
    """What the full reproduction runs: every named profile, then the ablation's single switches."""
    return list(PROFILES.values()) + ablation()
