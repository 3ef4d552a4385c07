"""Frequency response and random-road covariance (issue 22) against references written here.

References independent of the code under test: the passive quarter car's transmissibility
from its two equations of motion by hand; Hrovat's invariant points from the masses and
the tire rate; the MuJoCo runs themselves (stepped sines, Monte Carlo over seeds).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quartercar_mj import covariance as cv
from quartercar_mj import frequency_response as fr
from quartercar_mj.errors import InputError
from quartercar_mj.identification import run_identification
from quartercar_mj.params import vehicle
from quartercar_mj.plants.ideal import build_ideal
from quartercar_mj.registry import make_controller
from quartercar_mj.spec import ControllerSpec, RunSpec

DT = 0.01
LIGHT = vehicle("light")


def _ctrl(name: str, veh=LIGHT, **kw):
    cs = ControllerSpec(name=name, **kw)
    base = RunSpec(vehicle=veh, speed_mps=10.0, controller=cs)
    ctrl = make_controller(cs, veh, DT)
    if ctrl.identification_request is not None:
        run_identification(base, build_ideal(veh, base.physics_dt_s), ctrl, ctrl.identification_request)
    return base, ctrl


def _passive_by_hand(veh, f):
    """Road-to-output transmissibility of the passive car from its equations, by hand."""
    ms, mu = veh.sprung_mass_kg, veh.unsprung_mass_kg
    ks, cs, kt, ct = veh.k_s_Npm, veh.c_s_Nspm, veh.k_u_Npm, veh.c_u_Nspm
    s = 2j * np.pi * f
    susp = cs * s + ks
    tire = ct * s + kt
    # [ms s^2 + susp, -susp; -susp, mu s^2 + susp + tire] [Zs; Zu] = [0; tire]
    det = (ms * s**2 + susp) * (mu * s**2 + susp + tire) - susp**2
    zs = susp * tire / det
    zu = (ms * s**2 + susp) * tire / det
    return {"chassis_acc": s**2 * zs, "susp_travel": zs - zu, "tire_load": tire * (1 - zu)}


@pytest.mark.parametrize("veh", [LIGHT, vehicle("heavy", c_u_Nspm=2000.0)])
def test_passive_analytic_is_the_hand_derived_transmissibility(veh):
    f = np.geomspace(0.1, 50.0, 40)
    _, ctrl = _ctrl("passive", veh)
    got = fr.analytic(veh, fr.law_of(ctrl), DT, f).values
    ref = _passive_by_hand(veh, f)
    for k, v in ref.items():
        np.testing.assert_allclose(got[k], v, rtol=1e-9)


def test_invariant_points_analytic_hold_for_any_linear_law():
    inv = fr.invariant_points(LIGHT)
    assert inv["acc_at_f1"] == pytest.approx(155900.0 / (1155.6 / 4))
    assert inv["travel_at_f2"] == pytest.approx((1155.6 / 4 + 28.58) / (1155.6 / 4))
    for name, kw in (("passive", {}), ("lqr", {}), ("lqr", {"state_convention": "relative"}), ("lqr-preview", {})):
        _, ctrl = _ctrl(name, **kw)
        r = fr.analytic(LIGHT, fr.law_of(ctrl), DT, [inv["f1_Hz"], inv["f2_Hz"]])
        assert abs(r.values["chassis_acc"][0]) == pytest.approx(inv["acc_at_f1"], rel=1e-9)
        assert abs(r.values["susp_travel"][1]) == pytest.approx(inv["travel_at_f2"], rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "kw"),
    [
        ("passive", {}),
        ("lqr", {}),
        ("lqr", {"state_convention": "relative"}),
        ("lqr-preview", {}),
        ("gpc-implicit", {}),
    ],
)
def test_analytic_equals_measured_within_1_percent_and_2_degrees(name, kw):
    base, ctrl = _ctrl(name, **kw)
    freqs = [1.0, 3.5, 8.0, 11.75]
    an = fr.analytic(LIGHT, fr.law_of(ctrl), DT, freqs)
    for i, f in enumerate(freqs):
        m = fr.measured(base, f, controller=ctrl, settle_s=8.0)
        assert not m.saturated
        for k in fr.OUTPUTS:
            ratio = m.values[k] / an.values[k][i]
            assert abs(abs(ratio) - 1) < 0.01, (name, f, k, ratio)
            assert abs(math.degrees(np.angle(ratio))) < 2.0, (name, f, k, ratio)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "kw"), [("passive", {}), ("lqr", {}), ("lqr-preview", {})])
def test_invariant_points_hold_in_mujoco(name, kw):
    base, ctrl = _ctrl(name, **kw)
    inv = fr.invariant_points(LIGHT)
    m1 = fr.measured(base, inv["f1_Hz"], controller=ctrl, settle_s=6.0)
    m2 = fr.measured(base, inv["f2_Hz"], controller=ctrl, settle_s=6.0)
    assert abs(m1.values["chassis_acc"]) == pytest.approx(inv["acc_at_f1"], rel=0.01)
    assert abs(m2.values["susp_travel"]) == pytest.approx(inv["travel_at_f2"], rel=0.01)


def test_tire_damping_moves_the_invariant_points():
    veh = vehicle("heavy", c_u_Nspm=20000.0)
    inv = fr.invariant_points(veh)
    _, ctrl = _ctrl("passive", veh)
    _, lqr = _ctrl("lqr", veh)
    vals = [abs(fr.analytic(veh, fr.law_of(c), DT, [inv["f1_Hz"]]).values["chassis_acc"][0]) for c in (ctrl, lqr)]
    assert abs(vals[0] - vals[1]) / inv["acc_at_f1"] > 1e-3  # no longer invariant


def test_bad_input():
    with pytest.raises(InputError, match="beyond what"):
        fr.check_frequencies([30.0], DT, measured=True)
    with pytest.raises(InputError, match="beyond what"):
        fr.check_frequencies([60.0], DT, measured=False)
    ctrl = make_controller(ControllerSpec(name="gpc-implicit"), LIGHT, DT)  # not identified yet
    with pytest.raises(InputError, match="no linear law"):
        fr.law_of(ctrl)


def test_road_model_spectral_density():
    road = cv.RoadModel("D", 10.0)
    # One-sided PSD of zd_r = -alpha z_r + w at f: 2 W / (4 pi^2 f^2 + alpha^2) equals
    # G_d(n) / v with n = f / v for n >> n1.
    f = 5.0
    got = 2 * road.intensity / ((2 * np.pi * f) ** 2 + road.alpha_per_s**2)
    n = f / 10.0
    assert got == pytest.approx(1024e-6 * (n / 0.1) ** -2 / 10.0, rel=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "wk"), [("passive", True), ("lqr", True), ("lqr-preview", False)])
def test_covariance_rms_within_monte_carlo_interval(name, wk):
    base, ctrl = _ctrl(name)
    road = cv.RoadModel("C", 10.0)
    cov = cv.rms_by_covariance(LIGHT, fr.law_of(ctrl), DT, road)
    mc = cv.rms_by_monte_carlo(base, road, 6, controller=ctrl, duration_s=25.0)
    for q in cv.QUANTITIES:
        if q == "chassis_acc_wk" and not wk:
            continue  # continuous-time Wk vs the tick samples' Wk: see docs/bench.md
        assert mc.low[q] <= cov[q] <= mc.high[q], (q, cov[q], mc.rms[q], mc.low[q], mc.high[q])


USER_MODULE = """
class Bang:
    name = "bang"

    def __call__(self, obs):
        return 100.0 if obs.zd_s_mps > 0 else -100.0


def make(vehicle, dt):
    return Bang()


make.quartercar_controller_factory = True
"""


@pytest.mark.parametrize(
    "argv",
    [
        ["frequency-response", "--controller", "usr_bang_ctrl:make", "--source", "analytic"],
        ["random-road", "--controller", "usr_bang_ctrl:make", "--classes", "C"],
        ["frequency-response", "--controller", "passive", "--measured", "30"],
        ["frequency-response", "--controller", "passive", "--f-max", "60", "--source", "analytic"],
        # The default range's top (50 Hz) beyond a coarser step's Nyquist frequency.
        ["frequency-response", "--controller", "passive", "--control-dt", "0.1", "--id-frequency", "2"],
        ["frequency-response", "--controller", "passive", "--f-min", "20", "--f-max", "10"],
        # A GPC that re-identifies mid-run has no one linear law.
        ["frequency-response", "--controller", "passive,gpc-implicit", "--reidentify-at", "5"],
        ["random-road", "--controller", "passive", "--classes", "Z"],
        ["random-road", "--controller", "passive", "--monte-carlo", "1"],
        # Listed twice: the same rows twice in the table.
        ["random-road", "--controller", "passive", "--classes", "A,C,A"],
        ["frequency-response", "--controller", "passive,lqr,passive", "--source", "analytic"],
    ],
)
def test_cli_bad_input_one_line_exit_2(argv, tmp_path, monkeypatch, capsys):
    from quartercar_mj.app.cli import main

    (tmp_path / "usr_bang_ctrl.py").write_text(USER_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("quartercar: error:"), err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_cli_writes_the_table_and_figures(tmp_path):
    from quartercar_mj.app.cli import main

    out = tmp_path / "fr"
    args = ["frequency-response", "--controller", "passive", "--points", "20", "--measured", "3.5", "--out", str(out)]
    assert main(args) == 0
    import csv

    rows = list(csv.DictReader((out / "frequency-response.csv").open()))
    assert set(rows[0]) == {"controller", "output", "frequency_Hz", "magnitude", "phase_deg", "source"}
    assert {r["source"] for r in rows} == {"analytic", "measured"}
    assert len(list(out.glob("bode-*.png"))) == 4


def test_stationary_covariance_with_a_pole_near_minus_one():
    """Doubling against scipy's Kronecker-product solve (``method="direct"``) on a stable
    system with a pole at z = -0.999, where the bilinear method divides by ``Phi + I``."""
    from scipy import linalg

    rng = np.random.default_rng(3)
    n = 12
    v = rng.standard_normal((n, n))
    poles = np.r_[-0.999, 0.998, rng.uniform(-0.9, 0.9, n - 2)]
    phi = v @ np.diag(poles) @ np.linalg.inv(v)
    g = rng.standard_normal((n, 2))
    q = g @ g.T
    ref = linalg.solve_discrete_lyapunov(phi, q, method="direct")
    got = cv.stationary_covariance(phi, q)
    np.testing.assert_allclose(got, ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max())


def test_gpc_covariance_solves_its_lyapunov_equation():
    _, ctrl = _ctrl("gpc-implicit")
    captured = {}
    real = cv.stationary_covariance

    def spy(phi, q):
        captured["args"] = (phi, q)
        return real(phi, q)

    import unittest.mock

    with unittest.mock.patch.object(cv, "stationary_covariance", spy):
        cv.rms_by_covariance(LIGHT, fr.law_of(ctrl), DT, cv.RoadModel("A", 15.0))
    phi, q = captured["args"]
    p = real(phi, q)
    assert np.linalg.norm(p - phi @ p @ phi.T - q) / np.linalg.norm(q) < 1e-5
