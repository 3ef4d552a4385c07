"""Shaker drive files: a test plan's road turned into a command the rig's shaker can play.

A real rig plays a shaker command (a drive file) that it can follow; the report's roads
ask more of any shaker than it has (its sine at 10 m/s: 12.6 m/s and 790 m/s^2; the
curb's true step: an infinite rate). :func:`build_drive` builds, for one road and speed,
the drive that fits the shaker's :class:`ShakerEnvelope` (stroke, velocity, acceleration,
and the force limit read as the acceleration it allows the moving masses), each road in
its own way:

* ``sine``: the amplitude reduced to the envelope's at the sine's frequency, faded in
  over :data:`FADE_S` (a shaker starts from rest);
* ``curb`` (any step): each step replaced by the fastest rise the envelope allows
  (velocity and acceleration limited, centred on the step, its corners rounded by a
  zero-phase low-pass at the band's upper edge), the height reduced if it exceeds the
  stroke;
* ``perryman3`` and ``csv`` (random profiles): zero-phase Butterworth high-pass (to the
  stroke) and low-pass (to the velocity and acceleration) outside the band the vehicle
  responds to, faded in, then the amplitude reduced if still needed.

The distortion against the road is one number: the relative change of the RMS height
over the band the vehicle responds to (:func:`response_band_Hz`), after the fade-in. A test plan states how
much it accepts; a drive is never distorted more than that, so a shaker too small for
the plan gets a drive that exceeds its envelope, and fails the matching check by a
margin, instead of a drive that says nothing about the plan.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ..errors import InputError
from ..params import GRAVITY_MPS2, Vehicle
from ..rig_spec import RigSpec
from ..spec import RoadSpec

DriveMethod = Literal["as-is", "amplitude", "rise-limited", "band-limited"]
DriveMode = Literal["envelope", "least-demanding"]
DRIVE_MODES: tuple[str, ...] = ("envelope", "least-demanding")
# Fade-in of a sine or random drive: raised cosine over this time [s].
FADE_S = 0.5
# Order of each zero-phase Butterworth pass of a random drive (doubled by filtfilt).
FILTER_ORDER = 2
# Bisection steps of the drive searches (cut-offs, rise speeds, amplitudes).
SEARCH_STEPS = 40
LIMITS = ("stroke", "velocity", "acceleration", "force")
LIMIT_UNITS = {"stroke": "m", "velocity": "m/s", "acceleration": "m/s^2", "force": "N"}  # SI unit of each limit
# A least demanding curb rise reaches its speed in this time [s] (any rig: the plan's drive).
LEAST_RISE_RAMP_S = 0.02


@dataclass(frozen=True)
class ShakerEnvelope:
    """What the shaker can play with a given payload.

    Attributes
    ----------
    stroke_m, velocity_mps, acceleration_mps2 : float
        Peak height, rate and acceleration of the platform [m], [m/s], [m/s^2].
    force_N : float
        Servo force limit, static load included [N].
    platform_kg : float
        Platform and ram mass [kg].
    carried : Vehicle
        The vehicle as the rig carries it: its passive response to the platform's motion
        is the tire load the shaker also pushes (:meth:`force_per_m`, :meth:`force_N_of`).
    """

    stroke_m: float
    velocity_mps: float
    acceleration_mps2: float
    force_N: float
    platform_kg: float
    carried: Vehicle

    @classmethod
    def of(cls, rig: RigSpec, carried: Vehicle) -> ShakerEnvelope:
        """The rig's shaker loaded by ``carried`` (the vehicle as the rig carries it)."""
        return cls(
            stroke_m=rig.shaker_stroke_m,
            velocity_mps=rig.shaker_velocity_limit_mps,
            acceleration_mps2=rig.shaker_acceleration_limit_mps2,
            force_N=rig.shaker_force_limit_N,
            platform_kg=rig.shaker_moving_mass_kg,
            carried=carried,
        )

    @property
    def static_load_N(self) -> float:
        """Weight of the platform and both carriages [N]."""
        return (self.platform_kg + self.carried.sprung_mass_kg + self.carried.unsprung_mass_kg) * GRAVITY_MPS2

    def scaled(self, usage: float, acceleration_usage: float | None = None) -> ShakerEnvelope:
        """The envelope a drive is built to: stroke and velocity times ``usage``, acceleration
        and the force's dynamic part times ``acceleration_usage`` (default ``usage``)."""
        acc = usage if acceleration_usage is None else acceleration_usage
        return dataclasses.replace(
            self,
            stroke_m=usage * self.stroke_m,
            velocity_mps=usage * self.velocity_mps,
            acceleration_mps2=acc * self.acceleration_mps2,
            force_N=self.static_load_N + acc * (self.force_N - self.static_load_N),
        )

    def _tire_load_ss(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return _tire_load_ss(self.carried)

    def force_per_m(self, f_Hz: np.ndarray | float) -> np.ndarray:
        """Dynamic shaker force per metre of platform sine at ``f_Hz`` [N/m]: the platform's
        inertia and the tire load of the passive vehicle, ``| -m_p w^2 + F_tire(j w) |``."""
        a, b, c, d = self._tire_load_ss()
        out = []
        for f in np.atleast_1d(np.asarray(f_Hz, float)):
            s = 2j * np.pi * f
            u = np.array([1.0, s])
            tire = (c @ np.linalg.solve(s * np.eye(a.shape[0]) - a, b @ u) + d @ u)[0]
            out.append(abs(self.platform_kg * s * s + tire))
        return np.array(out)

    def force_N_of(self, z_m: np.ndarray, dt_s: float) -> float:
        """Peak shaker force a command asks [N]: the static load, the platform's inertia and
        the passive vehicle's tire load (ZOH model at ``dt_s``, the rate held per step)."""
        from scipy import signal

        z = np.asarray(z_m, float)
        if z.size < 3:
            return self.static_load_N
        zd = np.diff(z) / dt_s
        acc = np.diff(zd) / dt_s
        tire = np.zeros(zd.size)
        for (num, den), u in zip(_tire_load_filters(self.carried, dt_s), (z[:-1], zd)):
            tire += signal.lfilter(num, den, u)
        dyn = self.platform_kg * acc + tire[1:]
        return self.static_load_N + float(np.max(np.abs(dyn)))

    def amplitude_m(self, f_Hz: np.ndarray | float) -> np.ndarray:
        """Largest sine amplitude the envelope plays at ``f_Hz`` [m]: stroke, ``v / w``,
        ``a / w^2`` and the force's dynamic part over :meth:`force_per_m`."""
        f = np.asarray(f_Hz, float)
        w = 2 * np.pi * f
        dyn = max(self.force_N - self.static_load_N, 0.0)
        with np.errstate(divide="ignore"):
            kinematic = np.minimum(self.stroke_m, np.minimum(self.velocity_mps / w, self.acceleration_mps2 / w**2))
            force = dyn / self.force_per_m(f).reshape(np.shape(f))
        return np.minimum(kinematic, force)


@dataclass(frozen=True)
class Demand:
    """Peaks a shaker command asks: height, rate and acceleration (finite differences at
    the command's step) and the force (:meth:`ShakerEnvelope.force_N_of`)."""

    stroke_m: float
    velocity_mps: float
    acceleration_mps2: float
    force_N: float

    @classmethod
    def of(cls, z_m: np.ndarray, dt_s: float, env: ShakerEnvelope) -> Demand:
        # The shaker rests before the command starts: a start at speed is a jump.
        z = np.asarray(z_m, float)
        z = np.concatenate([[z[0], z[0]], z]) if z.size else z
        v = np.diff(z) / dt_s
        a = np.diff(v) / dt_s
        return cls(
            stroke_m=float(np.max(np.abs(z))),
            velocity_mps=float(np.max(np.abs(v))) if v.size else 0.0,
            acceleration_mps2=float(np.max(np.abs(a))) if a.size else 0.0,
            force_N=env.force_N_of(z, dt_s),
        )

    def limits(self, env: ShakerEnvelope) -> dict[str, tuple[float, float]]:
        """``{limit name: (demand, limit)}`` in SI units, for :data:`LIMITS`."""
        return {
            "stroke": (self.stroke_m, env.stroke_m),
            "velocity": (self.velocity_mps, env.velocity_mps),
            "acceleration": (self.acceleration_mps2, env.acceleration_mps2),
            "force": (self.force_N, env.force_N),
        }

    def fits(self, env: ShakerEnvelope) -> bool:
        """Every demand within its limit (at the limit counts as within)."""
        return all(d <= lim for d, lim in self.limits(env).values())

    def worst_ratio(self, env: ShakerEnvelope) -> float:
        """Largest demand over limit (the force's dynamic part over the dynamic limit)."""
        r = [d / lim for name, (d, lim) in self.limits(env).items() if name != "force"]
        dyn = env.force_N - env.static_load_N
        r.append((self.force_N - env.static_load_N) / dyn if dyn > 0 else math.inf)
        return max(r)


@dataclass(frozen=True, eq=False)
class Drive:
    """A shaker command for one road at one speed.

    Attributes
    ----------
    road : str
        The road's label (e.g. ``"curb"``).
    speed_mps : float
    dt_s : float
        Sample period of the command (the physics step) [s].
    z_m : ndarray
        Platform height command from the static equilibrium, ``z_m[i]`` at ``i dt_s`` [m].
    method : {"as-is", "amplitude", "rise-limited", "band-limited"}
    detail : str
        How it was built, with its numbers.
    distortion : float
        ``| RMS_band(drive) / RMS_band(road) - 1 |`` over :attr:`band_Hz`, after the
        fade-in (:data:`FADE_S`) of a sine or random drive.
    band_Hz : tuple of float
        The band the distortion is measured over [Hz].
    road_demand, demand : Demand
        What the road itself and the drive ask of the shaker.
    road_z_m : ndarray
        The road under the tire on the same time grid [m].
    tolerance : float
        The distortion the plan accepts for this drive (what it was built to).
    amplitude_fraction : float
        The amplitude the road is played at: ``RMS_band(drive) / RMS_band(road)`` over
        :attr:`band_Hz` after the fade-in (a sine's amplitude factor; 1 for a flat road).
    """

    road: str
    speed_mps: float
    dt_s: float
    z_m: np.ndarray = field(repr=False)
    method: DriveMethod
    detail: str
    distortion: float
    band_Hz: tuple[float, float]
    road_demand: Demand
    demand: Demand
    road_z_m: np.ndarray = field(repr=False)
    tolerance: float = math.inf
    amplitude_fraction: float = 1.0

    @property
    def label(self) -> str:
        """``"curb @ 10 m/s"``."""
        return f"{self.road} @ {self.speed_mps:g} m/s"

    @property
    def file_name(self) -> str:
        """``"curb-10mps.csv"`` (spaces of the road's label as ``-``)."""
        return f"{self.road.replace(' ', '-')}-{self.speed_mps:g}mps.csv"

    def write_csv(self, path: str | Path) -> Path:
        """Write the drive as a road profile (``distance_m,height_m``, distance = speed x time).

        ``quartercar run --road csv --road-csv PATH --speed V`` replays it; the header
        comments say how it was built.
        """
        p = Path(path)
        x = self.speed_mps * self.dt_s * np.arange(self.z_m.size)
        lines = [
            f"# shaker drive: {self.label}, sampled every {self.dt_s:g} s (time = distance / {self.speed_mps:g} m/s)",
            f"# method {self.method}: {self.detail}",
            f"# distortion {self.distortion:.4g} (band RMS over {self.band_Hz[0]:.3g}-{self.band_Hz[1]:.3g} Hz)",
            "distance_m,height_m",
        ]
        lines += [f"{xi!r},{zi!r}" for xi, zi in zip(x.tolist(), self.z_m.tolist())]
        p.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return p


def _tire_load_ss(v: Vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Passive quarter car on the platform: states of :mod:`quartercar_mj.linear`, inputs
    ``(z_p, zd_p)``, output the dynamic tire load on the platform [N]."""
    from ..linear import STATES, matrices

    a, b, _, _ = matrices(v)
    iu, ivu = STATES.index("z_u"), STATES.index("zd_u")
    c = np.zeros((1, a.shape[0]))
    c[0, iu], c[0, ivu] = -v.k_u_Npm, -v.c_u_Nspm
    return a, b[:, 1:3], c, np.array([[v.k_u_Npm, v.c_u_Nspm]])


@functools.lru_cache(maxsize=32)
def _tire_load_filters(v: Vehicle, dt_s: float) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """``(num, den)`` of the ZOH-discretized tire load per input (height, rate held per step)."""
    from scipy import signal

    ad, bd, cd, dd, _ = signal.cont2discrete(_tire_load_ss(v), dt_s, method="zoh")
    out = []
    for j in range(bd.shape[1]):
        num, den = signal.ss2tf(ad, bd, cd, dd, input=j)
        out.append((num[0], den))
    return tuple(out)


def response_band_Hz(veh: Vehicle, rig: RigSpec) -> tuple[float, float]:
    """The band the vehicle responds to [Hz]: half its body mode to
    :attr:`RigSpec.bandwidth_ratio_min` times its wheel hop."""
    (body, _), (hop, _) = veh.modes()
    return 0.5 * body, rig.bandwidth_ratio_min * hop


def band_rms_m(z_m: np.ndarray, dt_s: float, band_Hz: tuple[float, float], skip_s: float = 0.0) -> float:
    """RMS of ``z_m`` over a frequency band (FFT mask of the zero-padded signal) [m], from
    ``skip_s`` on (a drive's fade-in is left out of its distortion)."""
    z = np.asarray(z_m, float)
    n = 2 * z.size
    spec = np.fft.rfft(z, n)
    f = np.fft.rfftfreq(n, dt_s)
    spec[(f < band_Hz[0]) | (f > band_Hz[1])] = 0.0
    start = min(int(round(skip_s / dt_s)), z.size - 1)
    return float(np.sqrt(np.mean(np.fft.irfft(spec, n)[start : z.size] ** 2)))


def band_amplitudes(z_m: np.ndarray, dt_s: float, f_lo_Hz: float = 0.1, f_hi_Hz: float = 200.0):
    """Equivalent sine amplitude of ``z_m`` per third-octave band (``sqrt(2)`` x band RMS).

    Returns
    -------
    (f_Hz, amplitude_m) : ndarray, ndarray
        Band centre frequencies [Hz] and amplitudes [m]; where a command's point lies above
        :meth:`ShakerEnvelope.amplitude_m`, that band alone asks more than the shaker has.
    """
    centres = f_lo_Hz * 2.0 ** (np.arange(0, math.ceil(3 * math.log2(f_hi_Hz / f_lo_Hz)) + 1) / 3)
    centres = centres[centres < 0.5 / dt_s / 2 ** (1 / 6)]
    z = np.asarray(z_m, float)
    n = 2 * z.size
    # Mirrored, not zero-padded: a command ending away from zero (a curb's level) would
    # otherwise show the padding's step as broadband demand.
    spec = np.fft.rfft(np.concatenate([z, z[::-1]]), n)
    f = np.fft.rfftfreq(n, dt_s)
    amp = np.empty(centres.size)
    for i, fc in enumerate(centres):
        band = spec.copy()
        band[(f < fc / 2 ** (1 / 6)) | (f >= fc * 2 ** (1 / 6))] = 0.0
        amp[i] = math.sqrt(2.0) * np.sqrt(np.mean(np.fft.irfft(band, n)[: z.size] ** 2))
    return centres, amp


def _fade(n: int, dt_s: float) -> np.ndarray:
    t = dt_s * np.arange(n)
    w = np.ones(n)
    on = t < FADE_S
    w[on] = 0.5 * (1.0 - np.cos(np.pi * t[on] / FADE_S))
    return w


def _bisect(ok, lo: float, hi: float, steps: int = SEARCH_STEPS, log: bool = False) -> tuple[float, float]:
    """The boundary between ``ok(lo) = True`` and ``ok(hi) = False``: the bracket ``(lo, hi)``."""
    for _ in range(steps):
        mid = math.sqrt(lo * hi) if log else 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


def rise_profile(t_s: np.ndarray, height_m: float, velocity_mps: float, acceleration_mps2: float) -> np.ndarray:
    """Fastest rise from 0 to ``height_m`` with ``|zd| <= velocity``, ``|zdd| <= acceleration``,
    starting at ``t = 0`` (bang-coast-bang; triangular when the velocity is never reached)."""
    h, vmax, amax = abs(height_m), velocity_mps, acceleration_mps2
    t = np.asarray(t_s, float)
    if h <= vmax * vmax / amax:
        ta, tc = math.sqrt(h / amax), 0.0
    else:
        ta, tc = vmax / amax, (h - vmax * vmax / amax) / vmax
    total = 2 * ta + tc
    vpk = amax * ta
    z = np.where(
        t <= 0,
        0.0,
        np.where(
            t <= ta,
            0.5 * amax * t**2,
            np.where(
                t <= ta + tc, 0.5 * amax * ta**2 + vpk * (t - ta), h - 0.5 * amax * np.clip(total - t, 0, None) ** 2
            ),
        ),
    )
    return math.copysign(1.0, height_m) * np.where(t >= total, h, z)


def rise_duration_s(height_m: float, velocity_mps: float, acceleration_mps2: float) -> float:
    """Duration of :func:`rise_profile` [s]."""
    h = abs(height_m)
    if h <= velocity_mps**2 / acceleration_mps2:
        return 2 * math.sqrt(h / acceleration_mps2)
    return velocity_mps / acceleration_mps2 + h / velocity_mps


def _rise_limited(z: np.ndarray, dt: float, vmax: float, amax: float) -> np.ndarray:
    """Each step of a piecewise-constant command replaced by :func:`rise_profile`, centred on it."""
    d = np.diff(z)
    scale = max(float(np.max(np.abs(z))), 1e-300)
    jumps = np.flatnonzero(np.abs(d) > 1e-12 * scale)
    t = dt * np.arange(z.size)
    out = np.full(z.size, z[0])
    for j in jumps:
        h = float(d[j])
        dur = rise_duration_s(h, vmax, amax)
        start = max(dt * (j + 0.5) - 0.5 * dur, 0.0)
        out += rise_profile(t - start, h, vmax, amax)
    return out


def _butter(z: np.ndarray, dt: float, f_hp: float | None, f_lp: float | None) -> np.ndarray:
    from scipy import signal

    out = np.asarray(z, float)
    nyq = 0.5 / dt
    if f_hp is not None and f_hp > 0:
        out = signal.sosfiltfilt(signal.butter(FILTER_ORDER, f_hp, "highpass", fs=1 / dt, output="sos"), out)
    if f_lp is not None and f_lp < 0.95 * nyq:
        out = signal.sosfiltfilt(signal.butter(FILTER_ORDER, f_lp, "lowpass", fs=1 / dt, output="sos"), out)
    return out


def build_drive(
    road: RoadSpec,
    label: str,
    speed_mps: float,
    length_s: float,
    dt_s: float,
    seed: int,
    env: ShakerEnvelope,
    band_Hz: tuple[float, float],
    tolerance: float,
    usage: float,
    mode: DriveMode = "envelope",
    acceleration_usage: float | None = None,
) -> Drive:
    """The drive for one road and speed (see the module docstring).

    Parameters
    ----------
    road : RoadSpec
    label : str
        Name of the road in reports and file names.
    speed_mps : float
    length_s : float
        Duration of the command (the run plus the controllers' preview) [s].
    dt_s : float
        Sample period (the physics step) [s].
    seed : int
        Seed of a random road.
    env : ShakerEnvelope
        The rig's envelope.
    band_Hz : (float, float)
        Band of the distortion measure (:func:`response_band_Hz`).
    tolerance : float
        Largest distortion the plan accepts.
    usage : float
        Fraction of the envelope a drive is built to (the rest is the room the rig's own
        response and tracking need).
    acceleration_usage : float, optional
        The fraction for the acceleration and the force's dynamic part (default ``usage``):
        the servo's tracking of a change in acceleration overshoots it.
    mode : {"envelope", "least-demanding"}
        ``envelope``: the least distorted drive within ``usage`` times the envelope (held at
        the tolerance if that needs more); ``least-demanding``: the envelope shrunk in
        its proportions until the drive's distortion reaches the tolerance (what the plan
        asks at least of a shaker of that shape; what ``quartercar size-rig`` sizes for).

    Raises
    ------
    InputError
        A road too short for the command.
    """
    profile = road.build(seed)
    n = int(math.ceil(length_s / dt_s)) + 1
    x = speed_mps * dt_s * np.arange(n)
    if x[-1] > profile.length_m:
        raise InputError(
            f"road {label!r} is {profile.length_m:g} m long; the drive at {speed_mps:g} m/s needs {x[-1]:g} m"
        )
    z_road = profile.height_m(x)
    road_demand = Demand.of(z_road, dt_s, env)
    # A faded-in drive's distortion is measured after the fade; a curb's rise is at its start.
    skip = 0.0 if road.kind == "curb" else FADE_S
    road_rms = band_rms_m(z_road, dt_s, band_Hz, skip)
    least = mode == "least-demanding"
    if mode not in DRIVE_MODES:
        raise InputError(f"unknown drive mode {mode!r}; choose from {', '.join(DRIVE_MODES)}")
    target = env.scaled(usage, acceleration_usage)
    shaping = _Shaping(
        road, label, speed_mps, dt_s, n, env, target, band_Hz, tolerance, least, z_road, road_demand, skip, road_rms
    )
    if not least and road_demand.fits(target):
        return shaping.finish(z_road, "as-is", "the road itself fits the envelope")
    if road.kind == "sine":
        return _sine_drive(shaping)
    if road.kind == "curb":
        return _curb_drive(shaping)
    return _profile_drive(shaping)


@dataclass(frozen=True, eq=False)
class _Shaping:
    """What every road's drive is shaped against (see :func:`build_drive`): the road's
    command ``z_road`` [m] at ``dt_s`` [s] (``n`` samples) and what it asks, the envelope and
    the ``target`` a drive is built to, the distortion band [Hz] and tolerance; ``skip_s``
    [s] and ``road_rms`` [m]: where the distortion is measured from and the road's band RMS."""

    road: RoadSpec
    label: str
    speed_mps: float
    dt_s: float
    n: int
    env: ShakerEnvelope
    target: ShakerEnvelope
    band_Hz: tuple[float, float]
    tolerance: float
    least: bool
    z_road: np.ndarray
    road_demand: Demand
    skip_s: float
    road_rms: float

    @property
    def held(self) -> str:
        return f"held at the plan's distortion tolerance {self.tolerance:g}"

    def distortion(self, z: np.ndarray) -> float:
        """Relative change of the band RMS height of ``z`` against the road's."""
        return abs(self.fraction(z) - 1.0)

    def fraction(self, z: np.ndarray) -> float:
        """The band RMS height of ``z`` as a fraction of the road's (1 for a flat road)."""
        if self.road_rms > 0:
            return band_rms_m(z, self.dt_s, self.band_Hz, self.skip_s) / self.road_rms
        return 1.0

    def finish(self, z: np.ndarray, method: DriveMethod, detail: str) -> Drive:
        """The drive of command ``z`` [m]."""
        z = z - z[0]  # from the static equilibrium (a zero-phase filter rings a little before a rise)
        return Drive(
            road=self.label,
            speed_mps=self.speed_mps,
            dt_s=self.dt_s,
            z_m=z,
            method=method,
            detail=detail,
            distortion=self.distortion(z),
            band_Hz=self.band_Hz,
            road_demand=self.road_demand,
            demand=Demand.of(z, self.dt_s, self.env),
            road_z_m=self.z_road,
            tolerance=self.tolerance,
            amplitude_fraction=self.fraction(z),
        )

    def amplitude(self, shape: np.ndarray) -> tuple[float, str]:
        """Largest factor on ``shape`` that fits the target, backed off to the tolerance
        (least demanding: the smallest factor within the tolerance)."""
        distortion, tolerance, held = self.distortion, self.tolerance, self.held
        if self.least:
            if distortion(shape) > tolerance:
                return 1.0, "the shaping alone reaches the tolerance"
            return _bisect(lambda k: distortion(k * shape) > tolerance, 0.0, 1.0)[1], held
        ratio = Demand.of(shape, self.dt_s, self.env).worst_ratio(self.target)
        k_env = min(1.0, 1.0 / ratio) if ratio > 0 else 1.0
        if distortion(k_env * shape) <= tolerance:
            return k_env, "within the envelope"
        k = _bisect(lambda k: distortion(k * shape) > tolerance, k_env, 1.0)[1]
        return k, f"{held} (the envelope needs {k_env:.3g})"


def _sine_drive(s: _Shaping) -> Drive:
    """A sine: its amplitude reduced to the envelope at its frequency, faded in."""
    road, speed_mps, dt_s, n, env, z_road = s.road, s.speed_mps, s.dt_s, s.n, s.env, s.z_road
    amplitude, finish = s.amplitude, s.finish
    f = speed_mps / road.sine_wavelength_m
    shape = z_road * _fade(n, dt_s)
    k, why = amplitude(shape)
    detail = (
        f"sine at {f:.4g} Hz: amplitude {k * road.sine_amplitude_m:.4g} m of {road.sine_amplitude_m:g} m "
        f"(x {k:.3g}, {why}; the envelope plays {float(env.amplitude_m(f)):.4g} m there), "
        f"faded in over {FADE_S:g} s"
    )
    return finish(k * shape, "amplitude", detail)


def _curb_drive(s: _Shaping) -> Drive:
    """A curb (any step): each step a rise the envelope allows, its height to the stroke."""
    dt_s, env, target, band_Hz, tolerance, least = s.dt_s, s.env, s.target, s.band_Hz, s.tolerance, s.least
    z_road, road_demand, distortion, finish, held = s.z_road, s.road_demand, s.distortion, s.finish, s.held
    # The rise's acceleration: the shaker's, or less where the force limit binds first;
    # least demanding: a rise of a fixed shape (its speed reached in LEAST_RISE_RAMP_S),
    # so that the drive is the plan's whatever the rig.
    v0 = 1.0 if least else target.velocity_mps
    acc_limit = v0 / LEAST_RISE_RAMP_S if least else target.acceleration_mps2

    def rise(q: float, k: float = 1.0) -> np.ndarray:
        # The rise's corners rounded by a zero-phase low-pass at the band's upper edge: a
        # servo overshoots a step in acceleration (about 2.5 x at the sharp corners).
        z = _rise_limited(k * z_road, dt_s, q * v0, q * acc_limit)
        z = _butter(z, dt_s, None, band_Hz[1])
        return z - z[0]

    def force_fits(a: float) -> bool:
        shape = _butter(_rise_limited(z_road, dt_s, target.velocity_mps, a), dt_s, None, band_Hz[1])
        return Demand.of(shape, dt_s, env).force_N <= target.force_N

    if not least and not force_fits(acc_limit):
        acc_limit = _bisect(force_fits, 1e-3 * acc_limit, acc_limit, log=True)[0]
    # Least demanding keeps the height (the stroke a curb needs is its height); else the
    # height is reduced to the stroke, with the rise at the envelope within the tolerance.
    k, why_k = 1.0, ""
    if not least and road_demand.stroke_m > target.stroke_m:
        k, why_k = target.stroke_m / road_demand.stroke_m, "to the stroke"
        if distortion(rise(1.0, k)) > tolerance:
            k_env = k
            k = _bisect(lambda k: distortion(rise(1.0, k)) > tolerance, k, 1.0)[1]
            why_k = f"{held} (the stroke needs {k_env:.3g})"
    q = 1.0
    if least:  # the slowest rise within the tolerance
        q = _bisect(lambda q: distortion(rise(q)) > tolerance, 1e-4, 1e4, log=True)[1]
    elif distortion(rise(1.0, k)) > tolerance:
        q = _bisect(lambda q: distortion(rise(q, k)) > tolerance, 1.0, 1e4, log=True)[1]
    else:  # the rounding overshoots the rise's velocity a little: back off to the target
        for _ in range(3):
            d = Demand.of(rise(q, k), dt_s, env)
            over = max(d.velocity_mps / target.velocity_mps, d.acceleration_mps2 / target.acceleration_mps2)
            if over <= 1.0 or distortion(rise(q / over, k)) > tolerance:
                break
            q /= over
    acc, vel = q * acc_limit, q * v0
    height = k * road_demand.stroke_m
    detail = (
        f"steps as rises limited to {vel:.4g} m/s and {acc:.4g} m/s^2 "
        f"({1e3 * rise_duration_s(height, vel, acc):.3g} ms for the {height:.4g} m step, corners rounded by "
        f"a zero-phase low-pass at {band_Hz[1]:.3g} Hz"
        + (f"; {held}" if least or q > 1 else "")
        + ")"
        + (f"; height x {k:.3g} ({why_k})" if k < 1 else "")
    )
    return finish(rise(q, k), "rise-limited", detail)


def _profile_drive(s: _Shaping) -> Drive:
    """A random or measured profile: band-limited to the stroke and rates, then its amplitude."""
    dt_s, n, env, target, band_Hz, tolerance, least = s.dt_s, s.n, s.env, s.target, s.band_Hz, s.tolerance, s.least
    z_road, distortion, amplitude, finish = s.z_road, s.distortion, s.amplitude, s.finish
    fade = _fade(n, dt_s)

    def band_limited(f_hp: float | None, f_lp: float | None) -> np.ndarray:
        return _butter(z_road, dt_s, f_hp, f_lp) * fade

    nyq = 0.5 / dt_s
    if least:  # filters at the band's edges, opened until the distortion is within the tolerance
        mu = 1.0
        if distortion(band_limited(*band_Hz)) > tolerance:
            mu = _bisect(
                lambda mu: distortion(band_limited(band_Hz[0] * mu, band_Hz[1] / mu)) <= tolerance, 1e-3, 1.0, log=True
            )[0]
        f_hp, f_lp = band_Hz[0] * mu, min(band_Hz[1] / mu, 0.95 * nyq)
    else:

        def stroke_too_big(f_hp: float | None) -> bool:
            return Demand.of(band_limited(f_hp, None), dt_s, env).stroke_m > target.stroke_m

        f_hp = None
        if stroke_too_big(None):  # the smallest cut-off up to the band's lower edge that fits
            f_hp = _bisect(stroke_too_big, 1e-3 * band_Hz[0], band_Hz[0], log=True)[1]

        def rates_fit(f_lp: float | None) -> bool:
            d = Demand.of(band_limited(f_hp, f_lp), dt_s, env)
            return (
                d.velocity_mps <= target.velocity_mps
                and d.acceleration_mps2 <= target.acceleration_mps2
                and d.force_N <= target.force_N
            )

        f_lp = None
        if not rates_fit(None):  # the largest cut-off down to the band's upper edge that fits
            f_lp = _bisect(rates_fit, band_Hz[1], 0.95 * nyq, log=True)[0]
    shape = band_limited(f_hp, f_lp)
    k, why = amplitude(shape)
    parts = []
    if f_hp is not None:
        parts.append(f"high-passed at {f_hp:.3g} Hz (to the stroke)")
    if f_lp is not None:
        parts.append(f"low-passed at {f_lp:.3g} Hz (to the velocity and acceleration)")
    parts.append(f"zero-phase Butterworth order {FILTER_ORDER} x 2, faded in over {FADE_S:g} s")
    if k < 1:
        parts.append(f"amplitude x {k:.3g} ({why})")
    return finish(k * shape, "band-limited", "; ".join(parts))


__all__ = [
    "DRIVE_MODES",
    "Demand",
    "Drive",
    "FADE_S",
    "LIMITS",
    "ShakerEnvelope",
    "band_amplitudes",
    "band_rms_m",
    "build_drive",
    "response_band_Hz",
    "rise_duration_s",
    "rise_profile",
]
