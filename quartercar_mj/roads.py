"""Road profiles as functions of distance (report section 5).

Every road maps travelled distance ``x_m`` (array, [m]) to road height under the tire
[m]; a run samples it at ``x = v t``. Heights are relative to the road at the start
(``x = 0``), which is the static-equilibrium reference of the models.

* ``sine``  : half-amplitude 0.20 m, wavelength 1 m, so 1 m/s is a 1 Hz excitation.
* ``curb``  : flat lead-in to x = 1.0 m, 0.10 m step rise, 50 m level, 0.10 m drop.
* ``perryman3`` : a **synthetic stand-in** for the unpublished Aberdeen Proving Ground
  Perryman 3 course data: a seeded ISO 8608 random profile (see :class:`IsoRandomRoad`).
* ``csv``   : a measured profile from a file of ``distance_m,height_m`` rows.

Besides its heights, every road gives their running integral (:meth:`Road.integral_m2`), from
which a run takes the road's exact mean over each physics step, and its discontinuities
(:attr:`Road.jumps`: the curb's rise and drop), which a run places at their true times
(:mod:`quartercar_mj.loop`). Heights are right-continuous at a jump.
"""

from __future__ import annotations

import array
import csv
import functools
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, Literal, Protocol

import numpy as np

from .choices import ROAD_KINDS
from .errors import InputError
from .inputs import MAX_CSV_BYTES, open_text_input

RoadKind = Literal["sine", "curb", "perryman3", "csv"]

# ISO 8608 geometric-mean displacement PSD G_d(n0) [m^3] per class at n0 = 0.1 cycles/m.
ISO8608_CLASS_GD_M3 = {c: 16e-6 * 4**i for i, c in enumerate("ABCDEFGH")}
ISO8608_N0_CPM = 0.1
ISO8608_BAND_CPM = (0.011, 2.83)


class Road(Protocol):
    """A road profile: heights [m] as a function of distance [m]."""

    @property
    def name(self) -> str:
        """The road's kind, e.g. ``"sine"`` (read-only: the roads are frozen dataclasses)."""
        ...

    def height_m(self, x_m: np.ndarray) -> np.ndarray:
        """Road height [m] at distances ``x_m`` [m] (same shape)."""
        ...

    def integral_m2(self, x_m: np.ndarray) -> np.ndarray:
        """``int_0^x z_r(s) ds`` [m^2] at distances ``x_m`` [m] (same shape)."""
        ...

    @property
    def jumps(self) -> tuple[tuple[float, float], ...]:
        """Discontinuities as ``(distance_m, height change_m)``, by distance (empty if continuous)."""
        ...

    @property
    def length_m(self) -> float:
        """Distance up to which the profile is defined [m] (``inf`` if unbounded)."""
        ...

    def describe(self) -> dict:
        """Parameters for the run record (JSON-serializable)."""
        ...


@dataclass(frozen=True)
class SineRoad:
    """``z_r = A sin(2 pi x / lambda)``: the report's single-frequency road."""

    amplitude_m: float = 0.20
    wavelength_m: float = 1.0
    name: str = "sine"
    jumps: ClassVar[tuple[tuple[float, float], ...]] = ()

    def __post_init__(self) -> None:
        _require_positive("sine wavelength_m", self.wavelength_m)
        _require_finite("sine amplitude_m", self.amplitude_m)

    def height_m(self, x_m: np.ndarray) -> np.ndarray:
        return self.amplitude_m * np.sin(2 * np.pi * np.asarray(x_m, float) / self.wavelength_m)

    def integral_m2(self, x_m: np.ndarray) -> np.ndarray:
        k = 2 * np.pi / self.wavelength_m
        return (self.amplitude_m / k) * (1.0 - np.cos(k * np.asarray(x_m, float)))

    @property
    def length_m(self) -> float:
        return math.inf

    def describe(self) -> dict:
        return {"kind": "sine", "amplitude_m": self.amplitude_m, "wavelength_m": self.wavelength_m}


@dataclass(frozen=True)
class CurbRoad:
    """A step up of ``height_m`` at ``rise_at_m`` and back down ``level_length_m`` later.

    The step is sharp: ``z_r(x) = h`` for ``rise_at_m <= x < rise_at_m + level_length_m``.
    """

    height_step_m: float = 0.10
    rise_at_m: float = 1.0
    level_length_m: float = 50.0
    name: str = "curb"

    def __post_init__(self) -> None:
        _require_finite("curb height_step_m", self.height_step_m)
        _require_positive("curb level_length_m", self.level_length_m)
        if not math.isfinite(self.rise_at_m) or self.rise_at_m < 0:
            raise InputError(f"curb rise_at_m={self.rise_at_m!r} must be >= 0")

    @property
    def drop_at_m(self) -> float:
        return self.rise_at_m + self.level_length_m

    def height_m(self, x_m: np.ndarray) -> np.ndarray:
        x = np.asarray(x_m, float)
        return np.where((x >= self.rise_at_m) & (x < self.drop_at_m), self.height_step_m, 0.0)

    def integral_m2(self, x_m: np.ndarray) -> np.ndarray:
        x = np.asarray(x_m, float)
        return self.height_step_m * np.clip(x - self.rise_at_m, 0.0, self.level_length_m)

    @property
    def jumps(self) -> tuple[tuple[float, float], ...]:
        return ((self.rise_at_m, self.height_step_m), (self.drop_at_m, -self.height_step_m))

    @property
    def length_m(self) -> float:
        return math.inf

    def describe(self) -> dict:
        return {
            "kind": "curb",
            "height_step_m": self.height_step_m,
            "rise_at_m": self.rise_at_m,
            "drop_at_m": self.drop_at_m,
        }


@dataclass(frozen=True)
class IsoRandomRoad:
    """Seeded ISO 8608 random profile; the default is the Perryman 3 stand-in.

    **Synthetic stand-in, not Aberdeen Proving Ground data.** The Perryman 3 elevation
    data are not public; this profile only has the character of a rough off-road course.

    Construction (ISO 8608 Annex / Cebon's sinusoid superposition on an FFT grid):
    displacement PSD ``G_d(n) = G_d(n0) (n/n0)^-w``, ``n0 = 0.1`` cycles/m, ``w = 2``;
    class convention: **geometric mean** of the class (class D: ``G_d(n0) = 1024e-6 m^3``;
    some codes use the upper class limit, twice this). Spectral lines at ``n_k = k/L``
    inside the ISO band 0.011-2.83 cycles/m with amplitudes ``sqrt(2 G_d(n_k) dn)`` and
    phases uniform on ``[0, 2 pi)`` from ``numpy.random.default_rng(seed)``; evaluated by
    inverse real FFT on a ``dx_m`` grid of length ``L`` and interpolated linearly. The
    profile is shifted so that ``z_r(0) = 0``.

    Attributes
    ----------
    iso_class : str
        ISO 8608 class letter A-H.
    seed : int
    length_m : float
        Profile length [m]; runs longer than this are refused.
    dx_m : float
        Grid spacing [m] (shortest ISO wavelength is 0.35 m).
    """

    iso_class: str = "D"
    seed: int = 0
    profile_length_m: float = 2048.0
    dx_m: float = 0.01
    waviness: float = 2.0
    name: str = "perryman3"
    jumps: ClassVar[tuple[tuple[float, float], ...]] = ()
    highpass_m: float | None = None
    _grid: np.ndarray = field(init=False, repr=False, compare=False)
    _integral: np.ndarray = field(init=False, repr=False, compare=False)
    _grid_x: np.ndarray = field(init=False, repr=False, compare=False)
    # The writeable arrays behind the read-only _grid_x and _grid, read by np.interp only:
    # NumPy's interp asks for C-contiguous *writeable* inputs and copies a read-only array
    # at every call (3.3 MB for the 2 km grid, some 20 times the interpolation of a run's
    # few thousand points). Nothing writes them.
    _interp_xz: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.iso_class, str) or self.iso_class not in ISO8608_CLASS_GD_M3:
            raise InputError(f"unknown ISO 8608 class {self.iso_class!r}; choose from A-H")
        _require_positive("random road profile_length_m", self.profile_length_m)
        _require_positive("random road dx_m", self.dx_m)
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise InputError(f"road seed={self.seed!r} must be a non-negative integer")
        grid = self._synthesize()
        grid_x = np.arange(grid.size) * self.dx_m
        object.__setattr__(self, "_interp_xz", (grid_x, grid))
        object.__setattr__(self, "_grid", _read_only(grid))
        object.__setattr__(self, "_integral", _read_only(_segment_integrals(np.full(grid.size - 1, self.dx_m), grid)))
        object.__setattr__(self, "_grid_x", _read_only(grid_x))

    @property
    def gd_n0_m3(self) -> float:
        return ISO8608_CLASS_GD_M3[self.iso_class]

    def target_psd_m3(self, n_cpm: np.ndarray) -> np.ndarray:
        """One-sided displacement PSD ``G_d(n)`` [m^3] at spatial frequencies [cycles/m]."""
        return self.gd_n0_m3 * (np.asarray(n_cpm, float) / ISO8608_N0_CPM) ** (-self.waviness)

    def _synthesize(self) -> np.ndarray:
        npts = int(round(self.profile_length_m / self.dx_m))
        npts += npts % 2
        length = npts * self.dx_m
        dn = 1.0 / length
        n = np.arange(npts // 2 + 1) * dn
        lo, hi = ISO8608_BAND_CPM
        band = (n >= lo) & (n <= hi)
        amp = np.zeros_like(n)
        amp[band] = np.sqrt(2.0 * self.target_psd_m3(n[band]) * dn)
        if self.highpass_m is not None:
            # Zero-phase second-order Butterworth high-pass at 1/highpass_m cycles/m: the
            # filter's gain on every spectral line, phases untouched.
            ratio = n * self.highpass_m
            amp *= ratio**2 / np.sqrt(1.0 + ratio**4)
        rng = np.random.default_rng(self.seed)
        phase = rng.uniform(0.0, 2 * np.pi, size=n.size)
        # irfft of X gives (1/N) sum X_k e^{i 2 pi k j / N}; a cosine of amplitude a needs |X_k| = a N / 2.
        spectrum = amp * npts / 2.0 * np.exp(1j * phase)
        z = np.fft.irfft(spectrum, n=npts)
        z = np.append(z, z[0])  # closes the period so interpolation reaches the end
        return z - z[0]

    def height_m(self, x_m: np.ndarray) -> np.ndarray:
        return np.interp(np.asarray(x_m, float), *self._interp_xz)

    def integral_m2(self, x_m: np.ndarray) -> np.ndarray:
        return linear_integral(x_m, self._grid_x, self._grid, self._integral)

    @property
    def length_m(self) -> float:
        return (self._grid.size - 1) * self.dx_m

    def rms_m(self) -> float:
        """RMS height of the synthesized profile [m] (over the ISO band)."""
        return float(np.std(self._grid[:-1]))

    def describe(self) -> dict:
        return {
            "kind": "perryman3",
            "label": "synthetic ISO 8608 stand-in, not APG Perryman 3 data",
            "iso_class": self.iso_class,
            "class_convention": "geometric mean",
            "gd_n0_m3": self.gd_n0_m3,
            "n0_cpm": ISO8608_N0_CPM,
            "waviness": self.waviness,
            "band_cpm": list(ISO8608_BAND_CPM),
            "seed": self.seed,
            "length_m": self.length_m,
            "dx_m": self.dx_m,
            "rms_m": self.rms_m(),
        }


@dataclass(frozen=True)
class TabulatedRoad:
    """A measured profile: heights interpolated linearly between ``(distance, height)`` rows.

    Heights are shifted so that the profile starts at zero (the equilibrium reference).
    """

    distance_m: np.ndarray
    raw_height_m: np.ndarray
    source: str = ""
    name: str = "csv"
    jumps: ClassVar[tuple[tuple[float, float], ...]] = ()

    def height_m(self, x_m: np.ndarray) -> np.ndarray:
        return np.interp(np.asarray(x_m, float), self.distance_m, self.raw_height_m - self.raw_height_m[0])

    def integral_m2(self, x_m: np.ndarray) -> np.ndarray:
        return linear_integral(x_m, self.distance_m, self.raw_height_m - self.raw_height_m[0])

    @property
    def length_m(self) -> float:
        return float(self.distance_m[-1])

    def describe(self) -> dict:
        return {"kind": "csv", "path": self.source, "rows": int(self.distance_m.size), "length_m": self.length_m}


# Characters of text the fast reader parses at once (about 45 000 rows of a typical profile).
CSV_CHUNK_CHARS = 1 << 20


def load_csv(path: str | Path) -> TabulatedRoad:
    """Read a ``distance_m,height_m`` profile (a header row is optional).

    The file is streamed, never held whole: NumPy's C parser (:func:`numpy.loadtxt`) reads
    it in chunks of :data:`CSV_CHUNK_CHARS` characters, each checked (finite, distances increasing)
    as it comes. A file it does not take as it is (a comment or blank line among the rows,
    a quoted field, a bad value) is read again by the row-by-row :mod:`csv` reader, which
    accepts the same files and names the first bad line.

    Raises
    ------
    InputError
        Missing file, non-numeric or non-finite values, fewer than two rows, distances
        not strictly increasing or not starting at 0 or above.
    """
    p = Path(path)
    with open_text_input(p, "road CSV", MAX_CSV_BYTES) as fh:
        arr = _fast_rows(fh)
    if arr is None:
        with open_text_input(p, "road CSV", MAX_CSV_BYTES) as fh:
            arr = _checked_rows(p, fh)
    if arr.shape[0] < 2:
        raise InputError(f"road CSV {str(p)!r} has {arr.shape[0]} data rows; need at least 2")
    if arr[0, 0] > 0:
        raise InputError(f"road CSV {str(p)!r}: profile starts at {arr[0, 0]} m; it must start at 0 m")
    return TabulatedRoad(distance_m=arr[:, 0], raw_height_m=arr[:, 1], source=str(p))


def _blank_or_comment(cells: list[str]) -> bool:
    return not cells or all(not c.strip() for c in cells) or cells[0].lstrip().startswith("#")


def _fast_rows(fh) -> np.ndarray | None:
    """The ``(n, 2)`` rows of a plain profile (an optional header after blank and comment
    lines, then numeric rows), or ``None`` where :func:`_checked_rows` must decide."""
    first = None
    header_allowed = True
    for line in fh:
        # What csv would read otherwise (a quote), or refuse (a NUL, an overlong field).
        if '"' in line or "\0" in line or len(line) > csv.field_size_limit():
            return None
        cells = line.rstrip("\r\n").split(",")
        if _blank_or_comment(cells):
            continue
        if len(cells) != 2:
            return None
        try:
            float(cells[0]), float(cells[1])
        except ValueError:
            if header_allowed:
                header_allowed = False
                continue
            return None
        first = line
        break
    if first is None:
        return np.empty((0, 2))
    parts, last = [], -math.inf
    carry = first
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # a chunk of blank lines: "no data"
        while True:
            block = fh.read(CSV_CHUNK_CHARS)
            text = carry + block
            if block:  # whole lines only; the rest waits for the next chunk
                cut = text.rfind("\n") + 1
                text, carry = text[:cut], text[cut:]
            if "\r" in text:
                text = text.replace("\r\n", "\n")
                if "\r" in text:  # a line ended by a lone CR: csv's business
                    return None
            if text:
                try:
                    a = np.loadtxt(text.split("\n"), delimiter=",", comments=None, quotechar=None, dtype=float, ndmin=2)
                except ValueError:
                    return None
                if a.size:
                    x = a[:, 0]
                    if a.shape[1] != 2 or not np.isfinite(a).all() or x[0] <= last or x[0] < 0:
                        return None
                    if (np.diff(x) <= 0).any():
                        return None
                    last = x[-1]
                    parts.append(a)
            if not block:
                break
    return np.concatenate(parts) if parts else np.empty((0, 2))


def _checked_rows(p: Path, fh) -> np.ndarray:
    """The rows of ``fh`` read one by one with :mod:`csv`: the reference the fast reader
    agrees with, and the one that names a bad line."""
    # Two packed columns (8 bytes a value, not a tuple of floats a row: a 64 MiB file took
    # 3.3 GB as a list), and the first row out of order refused where it is read.
    xs_col, zs_col = array.array("d"), array.array("d")
    reader = csv.reader(fh)
    lineno = 0
    last = -math.inf
    try:
        header_allowed = True
        for lineno, row in enumerate(reader, start=1):
            if _blank_or_comment(row):
                continue
            if len(row) != 2:
                raise InputError(
                    f"road CSV {str(p)!r} line {lineno}: expected 2 columns distance_m,height_m, got {len(row)}"
                )
            try:
                xs, zs = float(row[0]), float(row[1])
            except ValueError:
                if header_allowed:  # the first row that is not blank or a comment
                    header_allowed = False
                    continue
                raise InputError(f"road CSV {str(p)!r} line {lineno}: non-numeric value {row!r:.80}") from None
            header_allowed = False
            if not (math.isfinite(xs) and math.isfinite(zs)):
                raise InputError(f"road CSV {str(p)!r} line {lineno}: non-finite value {row!r:.80}")
            if xs <= last or xs < 0:
                raise InputError(
                    f"road CSV {str(p)!r} line {lineno}: distance_m must start at >= 0 and increase strictly "
                    f"({xs!r} after {last!r})"
                )
            last = xs
            xs_col.append(xs)
            zs_col.append(zs)
    except csv.Error as exc:  # a field longer than csv.field_size_limit(), a NUL, a stray quote
        raise InputError(f"road CSV {str(p)!r} line {lineno + 1}: {exc}") from None
    return np.column_stack([np.frombuffer(xs_col, float), np.frombuffer(zs_col, float)])


def make_road(
    kind: str,
    *,
    seed: int = 0,
    csv_path: str | Path | None = None,
    iso_class: str = "D",
    sine_wavelength_m: float = 1.0,
    sine_amplitude_m: float = 0.20,
    highpass_m: float | None = None,
) -> Road:
    """Build a road by name.

    Parameters
    ----------
    kind : {"sine", "curb", "perryman3", "csv"}
    seed : int
        Seed of the random profile (``perryman3``).
    csv_path : path, optional
        Profile file for ``csv``.
    iso_class : str
        ISO 8608 class of the ``perryman3`` stand-in.
    sine_wavelength_m, sine_amplitude_m : float
        Wavelength [m] and half-amplitude [m] of ``sine``.
    highpass_m : float, optional
        Detrending high-pass wavelength [m] of the ``perryman3`` stand-in.
    """
    if kind == "sine":
        return SineRoad(amplitude_m=sine_amplitude_m, wavelength_m=sine_wavelength_m)
    if kind == "curb":
        return CurbRoad()
    if kind == "perryman3":
        try:
            return _iso_road(iso_class, seed, highpass_m)
        except TypeError:  # an unhashable argument: let the road's own checks name it
            return IsoRandomRoad(iso_class=iso_class, seed=seed, highpass_m=highpass_m)
    if kind == "csv":
        if csv_path is None:
            raise InputError("road 'csv' needs a profile file (--road-csv PATH)")
        return load_csv(csv_path)
    raise InputError(f"unknown road {kind!r}; choose from {', '.join(ROAD_KINDS)}")


# Perryman 3 stand-ins a process keeps (make_road): more than a study's distinct (class, seed,
# high-pass), which its bundles cycle through (the full reproduction's 21: seeds 0-19 of the
# realizations and seed 0 high-passed; with 4 kept, each realization's road was synthesized
# again at every grid point). A road holds 4.9 MB of arrays, so at most 118 MB a process.
ISO_ROADS_KEPT = 24


@functools.lru_cache(maxsize=ISO_ROADS_KEPT)
def _iso_road(iso_class: str, seed: int, highpass_m: float | None) -> IsoRandomRoad:
    # Synthesizing the 2 km profile (an FFT of 10^5 lines) costs about 10 ms and every run
    # on it, and its metrics, build it again: a study's few (class, seed) are built once.
    # The key is every argument of the road that make_road can vary; the rest are defaults.
    return IsoRandomRoad(iso_class=iso_class, seed=seed, highpass_m=highpass_m)


def _read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a``: a road's arrays are shared between runs (make_road's cache)."""
    view = a.view()
    view.flags.writeable = False
    return view


def _segment_integrals(dx_m: np.ndarray, z_m: np.ndarray) -> np.ndarray:
    """Running integral [m^2] of the linear interpolant of ``z_m`` at its own points
    (spacings ``dx_m``), 0 at the first; shape like ``z_m``."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (z_m[1:] + z_m[:-1]) * dx_m)])


def linear_integral(
    x_m: np.ndarray, xs_m: np.ndarray, zs_m: np.ndarray, integral_m2: np.ndarray | None = None
) -> np.ndarray:
    """``int_{xs[0]}^x`` of the linear interpolant of ``(xs_m, zs_m)``, held flat past both ends
    as :func:`numpy.interp` is.

    ``integral_m2`` is the running integral at the points themselves, computed here unless
    given (a long profile computes it once).
    """
    if integral_m2 is None:
        integral_m2 = _segment_integrals(np.diff(xs_m), zs_m)
    x = np.asarray(x_m, float)
    j = np.clip(np.searchsorted(xs_m, x, side="right") - 1, 0, xs_m.size - 2)
    s = np.clip(x, xs_m[0], xs_m[-1]) - xs_m[j]
    slope = (zs_m[j + 1] - zs_m[j]) / (xs_m[j + 1] - xs_m[j])
    inside = integral_m2[j] + s * (zs_m[j] + 0.5 * slope * s)
    return inside + zs_m[0] * np.minimum(x - xs_m[0], 0.0) + zs_m[-1] * np.maximum(x - xs_m[-1], 0.0)


def _require_positive(what: str, value: float) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise InputError(f"{what}={value!r} must be a finite number > 0")


def _require_finite(what: str, value: float) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{what}={value!r} must be a finite number")
