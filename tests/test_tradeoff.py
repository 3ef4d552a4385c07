"""Trade-off carpets (issue 22 part 3) against references written here.

References independent of the code under test: the passive quarter car's suspension travel
variance under a white road velocity from its transfer function by hand, integrated with
``scipy.integrate.quad`` (a stationary process's tick samples have the continuous variance);
the passive car as the limit of an LQR whose force weight grows without bound; the
MuJoCo runs themselves (their 95 % interval over road seeds).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from quartercar_mj import covariance as cv
from quartercar_mj.errors import InputError
from quartercar_mj.frequency_response import controller_for
from quartercar_mj.params import vehicle
from quartercar_mj.spec import ControllerSpec, RunSpec
from quartercar_mj.tradeoff import TradeOff, WeightSweep, default_sweep

LIGHT = vehicle("light")


def _cov(cs: ControllerSpec, veh, road):
    law = controller_for(RunSpec(vehicle=veh, speed_mps=road.speed_mps, controller=cs)).linear_law()
    return cv.rms_by_covariance(veh, law, 0.01, road)


def _passive_travel_by_hand(veh, road) -> float:
    """RMS travel of the passive car: int |H_travel(jw)|^2 S(w) dw / 2 pi, S = W / (w^2 + alpha^2)."""
    ms, mu, ks, cs, kt = veh.sprung_mass_kg, veh.unsprung_mass_kg, veh.k_s_Npm, veh.c_s_Nspm, veh.k_u_Npm

    def integrand(w: float) -> float:
        s = 1j * w
        susp = cs * s + ks
        det = (ms * s**2 + susp) * (mu * s**2 + susp + kt) - susp**2
        travel = susp * kt / det - (ms * s**2 + susp) * kt / det
        return abs(travel) ** 2 * road.intensity / (w**2 + road.alpha_per_s**2)

    peaks = [math.sqrt(ks / ms), math.sqrt(kt / mu)]
    val = integrate.quad(integrand, 0.0, 2000.0, points=peaks, limit=400)[0]
    val += integrate.quad(integrand, 2000.0, np.inf, limit=200)[0]
    return math.sqrt(val / math.pi)  # two-sided: 2 x (1 / 2 pi) over w > 0


def test_passive_carpet_more_damping_less_travel_as_by_hand():
    road = cv.RoadModel("C", 20.0)
    trade = TradeOff(LIGHT, "C", 20.0, (default_sweep("passive", LIGHT),), points=5)
    travel = []
    for value, cs, veh in trade.point_specs(trade.sweeps[0]):
        assert veh.c_s_Nspm == value and cs.name == "passive"
        got = _cov(cs, veh, road)["susp_travel"]
        assert got == pytest.approx(_passive_travel_by_hand(veh, road), rel=1e-3)
        travel.append(got)
    assert all(a > b for a, b in zip(travel, travel[1:], strict=False)), travel


def test_lqr_tends_to_the_passive_car_as_its_force_weight_grows():
    road = cv.RoadModel("C", 20.0)
    passive = _cov(ControllerSpec(name="passive"), LIGHT, road)
    for name in ("lqr", "lqr-preview"):
        far = _cov(ControllerSpec(name=name, r=1e12), LIGHT, road)
        for q in cv.QUANTITIES:
            assert far[q] == pytest.approx(passive[q], rel=1e-4), (name, q)


def test_sweep_grid_and_parameters():
    s = WeightSweep("lqr", "r", 0.01, 100.0)
    assert s.values(5) == (0.01, 0.1, 1.0, 10.0, 100.0)
    cs, veh = s.apply(ControllerSpec(name="passive", q=3.0), LIGHT, 0.1)
    assert (cs.name, cs.r, cs.q, veh) == ("lqr", 0.1, 3.0, LIGHT)
    cs, _ = WeightSweep("skyhook_law:skyhook", "params.c_sky_Nspm", 1e3, 4e3).apply(ControllerSpec(), LIGHT, 2e3)
    assert dict(cs.params) == {"c_sky_Nspm": 2e3}
    p = default_sweep("passive", LIGHT)
    assert (p.low, p.high) == pytest.approx((0.25 * LIGHT.c_s_Nspm, 4 * LIGHT.c_s_Nspm))


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: WeightSweep("lqr", "r", -1.0, 1.0), "0 < low <= high"),
        (lambda: WeightSweep("lqr", "r", 10.0, 1.0), "0 < low <= high"),
        (lambda: WeightSweep("lqr", "state_convention", 1.0, 2.0), "no numeric controller option"),
        (lambda: WeightSweep("lqr", "vehicle.1x", 1.0, 2.0), "not a parameter name"),
        (lambda: default_sweep("skyhook_law:skyhook", LIGHT), "no default weight parameter"),
        (lambda: TradeOff(LIGHT, "Z", 20.0, (default_sweep("passive", LIGHT),)), "unknown ISO 8608 class"),
        (lambda: TradeOff(LIGHT, "C", 20.0, (default_sweep("passive", LIGHT),), seeds=(0,)), "interval"),
        (lambda: TradeOff(LIGHT, "C", 20.0, (default_sweep("passive", LIGHT),), duration_s=5.0), "settling"),
    ],
)
def test_bad_sweeps_are_refused(make, match):
    with pytest.raises(InputError, match=match):
        make()


USER_MODULE = """
class Bang:
    name = "bang"

    def __call__(self, obs):
        return 100.0 if obs.zd_s_mps > 0 else -100.0


def make(vehicle, dt):
    return Bang()
"""


@pytest.mark.parametrize(
    "argv",
    [
        ["--controller", "usr_bang_tradeoff:make"],  # no default weight parameter
        ["--controller", "passive", "--seeds", "1"],
        ["--controller", "passive", "--road-class", "Q"],
        ["--controller", "passive", "--weight", "lqr=r:1:10"],  # not in --controller
        ["--controller", "lqr", "--weight", "lqr=r:-1:10"],
        # A passive damping range that is negative or inverted.
        ["--controller", "passive", "--weight", "passive=vehicle.c_s_Nspm:-100:800"],
        ["--controller", "passive", "--weight", "passive=vehicle.c_s_Nspm:800:100"],
        ["--controller", "lqr", "--weight", "lqr=nope:1:10"],
        ["--controller", "lqr", "--weight", "lqr=r"],
        ["--controller", "nosuchcontroller"],
        ["--controller", "passive", "--speed", "-3"],
    ],
)
def test_cli_bad_input_one_line_exit_2(argv, tmp_path, monkeypatch, capsys):
    from quartercar_mj.app.cli import main

    (tmp_path / "usr_bang_tradeoff.py").write_text(USER_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        code = main(["trade-off", *argv, "--out", str(tmp_path / "out"), "--no-progress"])
    except SystemExit as exc:  # argparse's own errors (a malformed --weight)
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error:" in err[0], err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_carpet_covariance_within_the_monte_carlo_interval_and_the_store_resumes(tmp_path):
    from quartercar_mj.app.tradeoff import write_trade_off

    trade = TradeOff(
        LIGHT,
        "C",
        20.0,
        (default_sweep("passive", LIGHT), WeightSweep("lqr-preview", "r", 0.1, 100.0)),
        points=3,
        seeds=(0, 1, 2, 3),
        duration_s=15.0,
    )
    outcomes: list = []
    out, rows = write_trade_off(trade, tmp_path / "c", workers=1, progress=False, on_outcome=outcomes.append)
    n_runs = 6 * 4  # 3 points a sweep, 4 seeds each
    assert outcomes[0].runs_done == n_runs and outcomes[0].runs_failed == 0
    mj = [r for r in rows if r["source"] == "mujoco"]
    cov = {(r["controller"], r["value"]): r for r in rows if r["source"] == "covariance"}
    assert len(mj) == 6 and all(r["status"] == "ok" and r["n_runs"] == 4 and r["saturated"] == "no" for r in mj)
    for r in mj:
        c = cov[(r["controller"], r["value"])]
        for q in cv.QUANTITIES:
            if q == "chassis_acc_wk" and r["controller"] == "lqr-preview":
                continue  # continuous-time Wk vs the tick samples' Wk: docs/bench.md
            assert r[f"{q}_low_95"] <= c[f"{q}_rms"] <= r[f"{q}_high_95"], (r["controller"], r["value"], q)
    # More damping, less travel, in MuJoCo too (the same road seeds at every point).
    travel = [r["susp_travel_rms"] for r in mj if r["controller"] == "passive"]
    assert travel == sorted(travel, reverse=True) and len(set(travel)) == 3
    first = (out / "trade-off.csv").read_bytes()
    # Resumed: every run is in the store, nothing runs again, the same table.
    outcomes.clear()
    write_trade_off(trade, out, workers=1, progress=False, on_outcome=outcomes.append)
    assert outcomes[0].runs_done == 0 and outcomes[0].runs_skipped == n_runs
    assert (out / "trade-off.csv").read_bytes() == first
    assert {"trade-off.png", "SUMMARY.md", "SHA256SUMS", "store.sqlite"} <= {p.name for p in out.iterdir()}
