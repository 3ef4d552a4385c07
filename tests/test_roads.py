"""Road profiles (report section 5) and the ISO 8608 stand-in."""

import numpy as np
import pytest
from scipy import signal

from quartercar_mj import inputs, roads
from quartercar_mj.errors import InputError


def test_sine_amplitude_and_wavelength():
    r = roads.SineRoad()
    x = np.linspace(0, 3, 3001)
    z = r.height_m(x)
    assert z.max() == pytest.approx(0.20, rel=1e-6)
    assert r.height_m(np.array([0.25, 1.25]))[0] == pytest.approx(0.2)
    assert r.height_m(np.array([1.25]))[0] == pytest.approx(0.2)


def test_curb_geometry():
    r = roads.CurbRoad()
    z = r.height_m(np.array([0.0, 0.999, 1.0, 30.0, 50.999, 51.0, 60.0]))
    assert list(z) == [0.0, 0.0, 0.1, 0.1, 0.1, 0.0, 0.0]


def test_perryman3_stand_in_psd_within_factor_1p5():
    r = roads.make_road("perryman3", seed=3)
    assert "synthetic" in r.describe()["label"]
    z = r.height_m(np.arange(0, r.length_m, r.dx_m))
    f, p = signal.welch(z, fs=1 / r.dx_m, nperseg=2**16)
    lo, hi = roads.ISO8608_BAND_CPM
    edges = np.geomspace(lo, hi, 9)  # octave-wide bands across the ISO band
    for a, b in zip(edges[:-1], edges[1:]):
        band = (f >= a) & (f < b)
        ratio = p[band].mean() / r.target_psd_m3(f[band]).mean()
        assert 1 / 1.5 < ratio < 1.5, (a, b, ratio)
    # RMS against the analytic band integral sigma^2 = G_d(n0) n0^2 (1/n1 - 1/n2).
    sigma = np.sqrt(r.gd_n0_m3 * 0.1**2 * (1 / lo - 1 / hi))
    # The amplitudes are deterministic (random phases only): measured 1.0005 of sigma.
    assert r.rms_m() == pytest.approx(sigma, rel=2e-3)


def test_perryman3_is_seeded():
    a = roads.make_road("perryman3", seed=1).height_m(np.linspace(0, 100, 50))
    b = roads.make_road("perryman3", seed=1).height_m(np.linspace(0, 100, 50))
    c = roads.make_road("perryman3", seed=2).height_m(np.linspace(0, 100, 50))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert a[0] == 0.0


def test_perryman3_heights_interpolate_its_read_only_grid():
    """The stand-in's heights are np.interp of its grid, bit for bit; the grid its runs share
    stays read-only, and the arrays interp reads are that grid's own memory (no copy)."""
    r = roads.IsoRandomRoad(seed=5, profile_length_m=64.0)
    x = np.concatenate([np.linspace(0.0, r.length_m, 1001), r.dx_m * np.arange(0, 6400, 7), [-1.0, 1e6]])
    want = np.interp(x, r.dx_m * np.arange(r._grid.size), r._grid.copy())
    assert np.array_equal(r.height_m(x), want)
    for a in (r._grid, r._grid_x, r._integral):
        assert not a.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1.0
    assert np.shares_memory(r._interp_xz[0], r._grid_x) and np.shares_memory(r._interp_xz[1], r._grid)


def test_a_study_synthesizes_each_perryman3_road_once_per_process():
    """make_road keeps the stand-ins a study cycles through at every grid point (the full
    reproduction's 20 realization seeds and seed 0 high-passed): three passes over them
    synthesize each once. A kept road is the road a fresh synthesis gives, bit for bit, and
    each (class, seed, high-pass) is its own."""
    roads._iso_road.cache_clear()
    keys = [("D", seed, None) for seed in range(20)] + [("D", 0, 18.288)]
    assert len(keys) <= roads.ISO_ROADS_KEPT
    for _ in range(3):
        for iso_class, seed, hp in keys:
            roads.make_road("perryman3", iso_class=iso_class, seed=seed, highpass_m=hp)
    info = roads._iso_road.cache_info()
    assert (info.misses, info.hits) == (len(keys), 2 * len(keys))
    x = np.linspace(0.0, 400.0, 4001)
    kept = roads.make_road("perryman3", seed=7).height_m(x)
    assert np.array_equal(kept, roads.IsoRandomRoad(seed=7).height_m(x))
    assert not np.array_equal(kept, roads.make_road("perryman3", seed=8).height_m(x))
    raw, hp = (roads.make_road("perryman3", seed=0, highpass_m=h).height_m(x) for h in (None, 18.288))
    assert not np.array_equal(raw, hp)
    assert not np.array_equal(kept, roads.make_road("perryman3", seed=7, iso_class="C").height_m(x))
    roads._iso_road.cache_clear()  # leave no 120 MB of roads to the next test


def test_csv_profile(tmp_path):
    p = tmp_path / "road.csv"
    p.write_text("distance_m,height_m\n0,0.05\n1,0.15\n2,0.05\n")
    r = roads.load_csv(p)
    assert r.height_m(np.array([0.0, 0.5, 1.0, 1.5])) == pytest.approx([0.0, 0.05, 0.1, 0.05])
    assert r.length_m == 2.0


@pytest.mark.parametrize(
    "text",
    ["", "distance_m,height_m\n0,0\n", "0,0\n1,abc\n", "0,0\n0,1\n", "0,0,0\n1,1,1\n", "0,0\n1,nan\n", "0.5,0\n1,0\n"],
)
def test_malformed_csv(tmp_path, text):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(InputError):
        roads.load_csv(p)


def test_unknown_and_missing():
    with pytest.raises(InputError, match="unknown road"):
        roads.make_road("gravel")
    with pytest.raises(InputError, match="does not exist"):
        roads.load_csv("/no/such/file.csv")
    with pytest.raises(InputError, match="ISO 8608 class"):
        roads.IsoRandomRoad(iso_class="Z")


def test_csv_header_after_comments(tmp_path):
    p = tmp_path / "road.csv"
    p.write_text("# measured on the proving ground\n\ndistance_m,height_m\n0,0\n1,0.1\n")
    assert roads.load_csv(p).length_m == 1.0
    p.write_text("distance_m,height_m\n0,0\nx,y\n1,0.1\n")
    with pytest.raises(InputError, match="line 3: non-numeric"):
        roads.load_csv(p)


def test_unreadable_csv_is_bad_input(tmp_path, monkeypatch):
    """A file that exists but cannot be read (permission denied, I/O error) is bad input."""
    p = tmp_path / "road.csv"
    p.write_text("0,0\n1,0\n")

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(inputs.os, "open", denied)
    with pytest.raises(InputError, match="cannot be read: Permission denied"):
        roads.load_csv(p)


def test_perryman3_highpass_gain_is_second_order_butterworth():
    """Detrended at 18.288 m (60 ft), each spectral line of the stand-in is scaled by the zero-phase
    second-order Butterworth gain (n L)^2 / sqrt(1 + (n L)^4); the raw profile is unchanged."""
    raw = roads.IsoRandomRoad(seed=3, profile_length_m=512.0)
    hp = roads.IsoRandomRoad(seed=3, profile_length_m=512.0, highpass_m=18.288)
    spec_raw, spec_hp = np.fft.rfft(raw._grid[:-1]), np.fft.rfft(hp._grid[:-1])
    n = np.fft.rfftfreq(raw._grid.size - 1, d=raw.dx_m)
    live = np.abs(spec_raw) > 1e-9 * np.abs(spec_raw).max()
    live[0] = False  # the mean: both profiles are shifted to z(0) = 0
    ratio = n[live] * 18.288
    np.testing.assert_allclose(
        np.abs(spec_hp[live]) / np.abs(spec_raw[live]), ratio**2 / np.sqrt(1 + ratio**4), rtol=1e-9
    )
    assert hp.rms_m() < raw.rms_m()
    with pytest.raises(InputError, match="only|option"):
        from quartercar_mj.spec import RoadSpec

        RoadSpec("sine", highpass_m=18.288)
