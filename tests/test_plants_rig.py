"""The 2-DOF test rig (quartercar_mj.plants.rig) against independent references.

References: the exact zero-order-hold discretization of the quarter car
(python-control ``c2d``, quartercar_mj.linear); Newton's equations of the rig's three
masses written out by hand (``rig_state_space``) and discretized the same way; the ideal
MuJoCo model; Coulomb's law (break-away at the friction force, a quasi-static loop of
width twice the friction of the carriages that slide); Hooke's law for the static
deflections ``m g / k``; python-control's ``bandwidth`` of the servo's transfer function.
"""

from __future__ import annotations

import math

import control as ct
import mujoco
import numpy as np
import pytest

from quartercar_mj import linear, params
from quartercar_mj.errors import InputError
from quartercar_mj.params import GRAVITY_MPS2
from quartercar_mj.plants.rig import (
    RIG_STATES,
    bandwidth_factor,
    build_rig,
    rig_modes,
    rig_state_space,
    shaker_bandwidth_Hz,
    shaker_gain_deviation,
    shaker_gains,
    shaker_tracking_response,
)
from quartercar_mj.registry import controller_names
from quartercar_mj.rig_spec import RigSpec, mass_scale, represent
from quartercar_mj.sim import simulate
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec, represent_controller

LIGHT = params.vehicle("light")
RIG_LIGHT = represent(LIGHT, RigSpec())
# Friction off, every end stop and force limit out of reach; a 50 Hz servo (its fastest
# mode at w dt = 0.15 with the 1 ms step).
FREE = RigSpec(
    shaker_bandwidth_Hz=50.0,
    guide_friction_N=0.0,
    sprung_travel_m=10.0,
    unsprung_travel_m=10.0,
    suspension_stroke_m=10.0,
    shaker_stroke_m=10.0,
    actuator_peak_force_N=1e9,
    shaker_force_limit_N=1e12,
)
# ... and a platform so heavy that the tire's reaction does not move it (the servo's
# bandwidth, a ratio of gain to mass, is unchanged): the platform's compliance then adds
# about 1e-8 of the response, against RK4's 1e-6 at the 1 ms step.
STIFF = FREE.replace(shaker_moving_mass_kg=1e8)


def _step(plant, n: int, z_r: float = 0.0, zd_r: float = 0.0) -> None:
    for _ in range(n):
        plant.set_road(z_r, zd_r)
        mujoco.mj_step(plant.model, plant.data)


def test_representation_keeps_the_vehicle_dynamics():
    """Scaling masses, rates, dampings and forces by one factor leaves A = M^-1 K unchanged."""
    s = mass_scale(LIGHT, RigSpec())
    assert RIG_LIGHT.sprung_mass_kg == pytest.approx(250.0)
    assert s == pytest.approx(250.0 / (1155.6 / 4))
    assert RIG_LIGHT.actuator_limit_N == pytest.approx(s * LIGHT.actuator_limit_N)
    np.testing.assert_allclose(linear.matrices(RIG_LIGHT)[0], linear.matrices(LIGHT)[0], rtol=1e-12)
    assert represent(LIGHT, RigSpec(), "vehicle") is LIGHT
    heavy = represent(params.vehicle("heavy"), RigSpec())
    assert max(heavy.sprung_mass_kg, heavy.unsprung_mass_kg) == pytest.approx(250.0)
    with pytest.raises(InputError, match="representation 'half'"):
        represent(LIGHT, RigSpec(), "half")


def test_scaled_vehicle_moves_like_the_vehicle():
    """Similitude of the scaled representation, on the idealized car: the same road gives the
    same heights and accelerations, and forces times s (passive tire load; the LQR command
    with the force weight represent_controller gives, R / s^2)."""
    s = mass_scale(LIGHT, RigSpec())
    base = dict(road=RoadSpec("perryman3"), speed_mps=10.0, duration_s=3.0)
    full = simulate(RunSpec(vehicle=LIGHT, **base)).trajectory
    scaled = simulate(RunSpec(vehicle=RIG_LIGHT, **base)).trajectory
    for col in ("z_s_m", "z_u_m", "zdd_s_mps2"):
        np.testing.assert_allclose(scaled[col], full[col], rtol=1e-9, atol=1e-12 * np.max(np.abs(full[col])))
    np.testing.assert_allclose(scaled["tire_force_N"], s * full["tire_force_N"], rtol=1e-9)
    lqr = dict(base, controller=ControllerSpec("lqr", q=1e8))
    u_full = simulate(RunSpec(vehicle=LIGHT, **lqr)).trajectory["force_cmd_N"]
    lqr_scaled = dict(lqr, controller=represent_controller(lqr["controller"], LIGHT, RigSpec()))
    assert lqr_scaled["controller"].r == pytest.approx(1.0 / s**2)
    u_scaled = simulate(RunSpec(vehicle=RIG_LIGHT, **lqr_scaled)).trajectory["force_cmd_N"]
    np.testing.assert_allclose(u_scaled, s * u_full, rtol=1e-6, atol=1e-9 * np.max(np.abs(u_full)))


def test_stiff_rig_matches_exact_zoh_discretization():
    """Friction 0, stops out of reach, a stiff shaker at rest: the carriages under a random
    ZOH force follow the exact discretization of the quarter car (linear.discrete)."""
    plant = build_rig(RIG_LIGHT, STIFF)
    dt_c, sub = 0.01, 10
    u = 2000.0 * np.random.default_rng(3).standard_normal(300)
    rec = np.empty((len(u), 4))
    for k, f in enumerate(u):
        mujoco.mj_forward(plant.model, plant.data)
        rec[k] = plant.measure()[[0, 1, 3, 4]]
        plant.set_force(f)
        _step(plant, sub)
    sysd = linear.discrete(RIG_LIGHT, dt_c)
    inputs = np.vstack([u, np.zeros_like(u), np.zeros_like(u)])
    ref = ct.forced_response(sysd, U=inputs).states.T
    scale = np.max(np.abs(ref), axis=0)
    assert np.max(np.abs(rec - ref) / scale) < 3e-6


def test_rig_matches_its_linear_model_with_the_servo():
    """Friction 0, stops out of reach: MuJoCo's rig (servo, tire, carriages) against the
    hand-written rig equations discretized with a ZOH at the physics step."""
    plant = build_rig(RIG_LIGHT, FREE)
    dt = plant.physics_dt_s
    t = dt * np.arange(3000)
    z = 0.01 * np.sin(2 * np.pi * 3.0 * t) + 0.005 * np.sin(2 * np.pi * 17.0 * t)
    zd = (
        np.diff(
            np.append(
                z, 0.01 * np.sin(2 * np.pi * 3.0 * (t[-1] + dt)) + 0.005 * np.sin(2 * np.pi * 17.0 * (t[-1] + dt))
            )
        )
        / dt
    )
    force = np.where(t < 1.5, 800.0, -500.0)
    rec = np.empty((len(t), 6))
    for i in range(len(t)):
        y = plant.measure()
        rec[i] = [y[7], y[8], y[3], y[4], y[0], y[1]]
        plant.set_force(force[i])
        plant.set_road(z[i], zd[i])
        mujoco.mj_step(plant.model, plant.data)
        mujoco.mj_forward(plant.model, plant.data)
    # The servo's acceleration feedforward: the change of the commanded rate over a step.
    zdd = np.diff(zd, prepend=0.0) / dt
    # The load feedforward is a force computed from each step's start state and held over
    # the step: the reference closes it in discrete time around the ZOH model without it.
    g = FREE.shaker_load_compensation
    open_loop = rig_state_space(RIG_LIGHT, FREE.replace(shaker_load_compensation=0.0))
    b = np.column_stack([open_loop.B, np.eye(6)[:, 1] / FREE.shaker_moving_mass_kg])
    sysd = ct.c2d(ct.ss(open_loop.A, b, np.eye(6), 0), dt, method="zoh")
    ku, cu = RIG_LIGHT.k_u_Npm, RIG_LIGHT.c_u_Nspm
    x, ref = np.zeros(6), np.empty((len(t), 6))
    for i in range(len(t)):
        ref[i] = x
        load = ku * (x[0] - x[2]) + cu * (x[1] - x[3])
        x = sysd.A @ x + sysd.B @ np.array([force[i], z[i], zd[i], zdd[i], g * load])
    scale = np.max(np.abs(ref), axis=0)
    assert g > 0 and FREE.shaker_acceleration_feedforward > 0
    assert np.max(np.abs(rec - ref) / scale) < 2e-5  # RK4 at w dt = 0.15 (the servo's mode)


def test_stiff_rig_on_a_road_matches_the_ideal_model():
    """A 500 Hz shaker at a 0.1 ms step: on a 2 Hz road the passive rig's carriages move as
    the ideal model's masses. The two differ by the servo's tracking error, (w / w_n)^2 =
    7e-5 of the road, and by the ideal model holding the road over each physics step (a
    half-step lag, w dt / 2 = 6e-4 of the road's motion), which the servo's velocity
    feedforward does not; the bound is twice their sum."""
    rig = STIFF.replace(shaker_bandwidth_Hz=500.0)
    road = RoadSpec("sine", sine_wavelength_m=1.0, sine_amplitude_m=0.01)
    base = dict(vehicle=RIG_LIGHT, road=road, speed_mps=2.0, duration_s=3.0, physics_dt_s=1e-4)
    on_rig = simulate(RunSpec(**base, plant="rig", rig=rig)).trajectory
    ideal = simulate(RunSpec(**base)).trajectory
    w = 2 * np.pi * 2.0
    wn = 2 * np.pi * rig.shaker_bandwidth_Hz / bandwidth_factor(rig.shaker_damping_ratio)
    bound = 2 * ((w / wn) ** 2 + w * 1e-4 / 2)
    for col in ("z_s_m", "z_u_m", "zd_s_mps", "zd_u_mps"):
        scale = np.max(np.abs(ideal[col]))
        assert np.max(np.abs(on_rig[col] - ideal[col])) < bound * scale, col


def test_static_deflections_are_m_g_over_k():
    """Released with both springs at their free length, the rig (friction 0) settles with
    the suspension spring compressed by m_s g / k_s and the tire by (m_s + m_u) g / k_u."""
    plant = build_rig(RIG_LIGHT, FREE)
    m, d = plant.model, plant.data
    v = RIG_LIGHT
    susp0 = v.sprung_mass_kg * GRAVITY_MPS2 / v.k_s_Npm
    tire0 = v.static_tire_load_N / v.k_u_Npm
    # Free lengths relative to the equilibrium pose: lift the hub by the tire's static
    # compression, the chassis by both.
    d.qpos[m.joint("hub_z").qposadr[0]] = tire0
    d.qpos[m.joint("chassis_z").qposadr[0]] = tire0 + susp0
    mujoco.mj_forward(m, d)
    assert abs(d.sensor("tire_defl").data[0] - tire0) < 1e-12  # spring unstretched (springlength = tire0)
    _step(plant, 25000)
    mujoco.mj_forward(m, d)
    susp = float(m.tendon_lengthspring[m.tendon("suspension").id, 0] - d.sensor("susp_defl").data[0])
    tire = float(m.tendon_lengthspring[m.tendon("tire").id, 0] - d.sensor("tire_defl").data[0])
    # 25 s of decay (body mode: zeta w = 1.1 /s) leave about 1e-12 of the release.
    assert susp == pytest.approx(v.sprung_mass_kg * GRAVITY_MPS2 / v.k_s_Npm, rel=1e-9)
    assert tire == pytest.approx((v.sprung_mass_kg + v.unsprung_mass_kg) * GRAVITY_MPS2 / v.k_u_Npm, rel=1e-9)
    # The platform is back where the servo holds it, carrying the whole rig's weight.
    assert abs(d.sensor("z_p").data[0]) < 1e-6
    assert d.sensor("shaker_force").data[0] == pytest.approx(plant.static_shaker_force_N, rel=1e-9)


def test_guide_friction_breaks_away_at_frictionloss():
    """A slow force ramp (10 N/s) on the sprung carriage: it stays put (creep < 1e-5 m/s,
    the friction constraint's regularization) until the force reaches frictionloss."""
    rig = RigSpec(guide_friction_N=20.0)
    plant = build_rig(RIG_LIGHT, rig)
    m, d = plant.model, plant.data
    dof = m.joint("chassis_z").dofadr[0]
    dt = plant.physics_dt_s
    force, vel = [], []
    for i in range(4000):
        d.qfrc_applied[dof] = 10.0 * i * dt
        _step(plant, 1)
        force.append(10.0 * i * dt)
        vel.append(d.qvel[dof])
    moving = np.flatnonzero(np.abs(vel) > 1e-5)
    assert moving.size
    assert force[moving[0]] == pytest.approx(rig.guide_friction_N, abs=0.5)


@pytest.mark.slow
def test_friction_hysteresis_loop_width():
    """Quasi-static shaker sine (0.02 Hz, 2 cm): with both carriages sliding, the tire load
    moving up exceeds that moving down by 2 (F_sprung + F_unsprung) (Coulomb)."""
    rig = RigSpec(guide_friction_N=20.0)
    plant = build_rig(RIG_LIGHT, rig)
    dt, f, a = plant.physics_dt_s, 0.02, 0.02
    n = int(round(1.5 / f / dt))
    zp, load, rate = (np.empty(n) for _ in range(3))
    for i in range(n):
        w = 2 * np.pi * f * i * dt
        _step(plant, 1, a * math.sin(w), a * 2 * np.pi * f * math.cos(w))
        y = plant.measure()
        zp[i], rate[i] = y[7], y[8]
        load[i] = -RIG_LIGHT.k_u_Npm * y[11]
    second = np.arange(n) > n // 3  # after the first quarter cycle
    mid = second & (np.abs(zp) < 2e-4)
    width = load[mid & (rate > 0)].mean() - load[mid & (rate < 0)].mean()
    assert width == pytest.approx(4 * rig.guide_friction_N, rel=0.01)


def test_end_stops_hold_the_strokes():
    """A constant actuator push at the rig's peak force would stretch the suspension by
    F / k_s = 0.29 m; the stroke's end stop holds it at 0.10 m (within 1 mm)."""
    rig = RigSpec()
    plant = build_rig(RIG_LIGHT, rig)
    plant.set_force(rig.actuator_peak_force_N)
    _step(plant, 3000)
    mujoco.mj_forward(plant.model, plant.data)
    free = rig.actuator_peak_force_N / RIG_LIGHT.k_s_Npm
    assert free > 2 * rig.suspension_stroke_m
    defl = plant.data.sensor("susp_defl").data[0]
    assert rig.suspension_stroke_m - 1e-4 < defl < rig.suspension_stroke_m + 1e-3


def test_shaker_end_stops_on_the_report_sine():
    """The report's sine (0.20 m) at 2 m/s asks the shaker for more than its 0.125 m
    stroke: the platform reaches the stops and stays within their deflection. The stops
    are stiff bumpers (MuJoCo's soft limit, time constant 4 ms: k/m = 1/(0.95 * 4 ms)^2,
    about 4 MN/m on the 60 kg platform), so the servo's 25 kN presses it at most ~5 mm in."""
    rig = RigSpec()
    traj = simulate(
        RunSpec(vehicle=RIG_LIGHT, road=RoadSpec("sine"), speed_mps=2.0, duration_s=3.0, plant="rig", rig=rig)
    ).trajectory
    assert np.max(np.abs(traj["road_m"])) > 0.19
    peak = np.max(np.abs(traj["shaker_z_m"]))
    k_stop = rig.shaker_moving_mass_kg / (0.95 * 0.004) ** 2
    assert rig.shaker_stroke_m - 1e-3 < peak < rig.shaker_stroke_m + rig.shaker_force_limit_N / k_stop


def _tracking_gain(plant, f_Hz: float) -> float:
    """|z_p / z_r| of a 1 mm sine held over each physics step (height and rate sampled at
    the step's start), fitted after 6 periods."""
    dt = plant.physics_dt_s
    plant.reset()
    n = int(round(12 / f_Hz / dt))
    t = dt * np.arange(n)
    z = 1e-3 * np.sin(2 * np.pi * f_Hz * t)
    zd = 1e-3 * 2 * np.pi * f_Hz * np.cos(2 * np.pi * f_Hz * t)
    out = np.empty(n)
    for i in range(n):
        plant.set_road(z[i], zd[i])
        mujoco.mj_step(plant.model, plant.data)
        out[i] = plant.data.sensor("z_p").data[0]
    tail = t > 6 / f_Hz  # transient gone; least-squares sine fit at the drive frequency
    basis = np.column_stack([np.sin(2 * np.pi * f_Hz * (t[tail] + dt)), np.cos(2 * np.pi * f_Hz * (t[tail] + dt))])
    coef = np.linalg.lstsq(basis, out[tail], rcond=None)[0]
    return float(np.hypot(*coef)) / 1e-3


def _minus_3dB_Hz(gain, lo: float, hi: float, steps: int = 9) -> float:
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gain(mid) > 1 / math.sqrt(2) else (lo, mid)
    return 0.5 * (lo + hi)


def test_shaker_bandwidth_as_designed():
    """Sine tracking of the loaded shaker measured in MuJoCo, its feedforward of
    acceleration and load off: the -3 dB frequency matches python-control's bandwidth of
    the loaded feedback loop (1 %) and the design value (5 %)."""
    # At the 50 Hz design (at the default 120 Hz the 1 ms hold and the force clamp lower it: the next test).
    rig = RigSpec(shaker_bandwidth_Hz=50.0, shaker_acceleration_feedforward=0.0, shaker_load_compensation=0.0)
    plant = build_rig(RIG_LIGHT, rig)
    measured = _minus_3dB_Hz(lambda f: _tracking_gain(plant, f), 0.5 * rig.shaker_bandwidth_Hz, 1.5 * 50.0)
    assert measured == pytest.approx(shaker_bandwidth_Hz(RIG_LIGHT, rig), rel=0.01)
    assert measured == pytest.approx(rig.shaker_bandwidth_Hz, rel=0.05)


def test_shaker_bandwidth_at_120_Hz_is_the_sampled_loop():
    """Why MuJoCo's -3 dB frequency of the default 120 Hz servo (feedforward of acceleration
    and load off) lies below python-control's 120.2 Hz of the continuous loop: (1) the
    servo holds its reference over each 1 ms physics step, as a digital servo holds its
    DAC output, and (2) the 1 mm test sine's platform inertia alone, ``m_p w^2 A``, asks
    more than the servo's 25 kN near 120 Hz, so the summed force clamps. Reference: the
    exact zero-order-hold discretization (scipy ``cont2discrete``) of the continuous
    loaded loop (Newton's equations of ``rig_state_space``, reference height and rate held
    over the step). With the force limit out of reach MuJoCo's -3 dB is the ZOH model's
    within 0.2 % (the hold: -2.2 % at 1 ms, ``|G(j w)| sinc(w h / 2) = 1/sqrt(2)`` there;
    within 0.3 % of the continuous value at 0.1 ms): not RK4 (its error at
    |lambda| h = 0.37 is about 1e-4), no actuator dynamics (the servo is a force on the
    platform). With the 25 kN clamp it measures lower still."""
    from scipy import signal

    clamped = RigSpec(shaker_acceleration_feedforward=0.0, shaker_load_compensation=0.0, guide_friction_N=0.0)
    rig = clamped.replace(shaker_force_limit_N=1e9)
    continuous = shaker_bandwidth_Hz(RIG_LIGHT, rig)
    sys = rig_state_space(RIG_LIGHT, rig, feedforward=False)
    i = RIG_STATES.index("z_p")
    lo, hi = 0.5 * rig.shaker_bandwidth_Hz, 1.5 * rig.shaker_bandwidth_Hz
    for dt in (1e-3, 1e-4):
        ad, bd, cd, _, _ = signal.cont2discrete(
            (np.asarray(sys.A), np.asarray(sys.B)[:, 1:3], np.asarray(sys.C)[i : i + 1], np.zeros((1, 2))), dt, "zoh"
        )

        def zoh_gain(f_Hz: float) -> float:
            w = 2 * np.pi * f_Hz
            x = np.linalg.solve(np.exp(1j * w * dt) * np.eye(6) - ad, bd @ np.array([1.0, 1j * w]))
            return float(abs((cd @ x)[0]))

        plant = build_rig(RIG_LIGHT, rig, physics_dt_s=dt)
        measured = _minus_3dB_Hz(lambda f: _tracking_gain(plant, f), lo, hi)
        sampled = _minus_3dB_Hz(zoh_gain, lo, hi, steps=40)
        assert measured == pytest.approx(sampled, rel=2e-3), dt
        if dt == 1e-3:
            assert measured / continuous - 1 == pytest.approx(-0.022, abs=0.003)
            hold = np.sinc(measured * dt)  # numpy's sinc(x) = sin(pi x) / (pi x): sinc(w h / 2) of the hold
            gain = abs(shaker_tracking_response(RIG_LIGHT, rig, np.array([measured]), feedforward=False)[0])
            assert gain * hold == pytest.approx(1 / math.sqrt(2), rel=5e-3)
            # The 25 kN clamp: the platform's inertia at 1 mm near 120 Hz is above it.
            assert rig.shaker_moving_mass_kg * (2 * np.pi * measured) ** 2 * 1e-3 > clamped.shaker_force_limit_N
            saturated = _minus_3dB_Hz(lambda f: _tracking_gain(build_rig(RIG_LIGHT, clamped, dt), f), lo, hi)
            assert saturated < 0.99 * measured
        else:
            assert measured == pytest.approx(continuous, rel=3e-3)


def test_bandwidth_factor_solves_the_half_power_equation():
    """|G(j x wn)|^2 = 1/2 for the velocity-feedforward servo on a free mass."""
    for zeta in (0.3, 0.7, 1.0):
        x = bandwidth_factor(zeta)
        g = ct.tf([2 * zeta, 1.0], [1.0, 2 * zeta, 1.0])
        assert abs(g(1j * x)) == pytest.approx(1 / math.sqrt(2), rel=1e-12)
    kp, kv = shaker_gains(RigSpec())
    assert kv / (2 * math.sqrt(kp * RigSpec().shaker_moving_mass_kg)) == pytest.approx(0.7)


def test_rig_modes_near_the_vehicle():
    """The rig's body and wheel-hop modes (servo-compliant platform under the tire) lie
    within the spec's 5 % of the vehicle's (light: 1.239 / 12.21 Hz)."""
    body, hop = rig_modes(RIG_LIGHT, RigSpec())[:2]
    (vb, _), (vh, _) = LIGHT.modes()
    assert body[0] == pytest.approx(vb, rel=0.05)
    assert hop[0] == pytest.approx(vh, rel=0.05)
    # A rigid platform gives the vehicle's modes exactly.
    body, hop = rig_modes(RIG_LIGHT, STIFF)[:2]
    assert body[0] == pytest.approx(vb, rel=1e-6) and hop[0] == pytest.approx(vh, rel=1e-6)


@pytest.mark.parametrize("name", controller_names())
def test_every_controller_drives_the_rig(name):
    """Each registered controller runs on the rig unchanged (same sensor names)."""
    result = simulate(
        RunSpec(
            vehicle=RIG_LIGHT,
            road=RoadSpec("curb"),
            speed_mps=10.0,
            duration_s=2.0,
            controller=ControllerSpec(name=name),
            plant="rig",
        )
    )
    traj = result.trajectory
    assert len(traj) == 200
    for col in ("shaker_z_m", "peak_shaker_zdd_mps2", "tire_force_N"):
        assert np.isfinite(traj[col]).all()
    # The curb reaches the platform: it rises by the curb height within the run.
    assert traj["shaker_z_m"][-1] == pytest.approx(0.10, abs=0.01)


def test_rig_spec_input_errors():
    with pytest.raises(InputError, match="guide_friction_N=-1"):
        RigSpec(guide_friction_N=-1.0)
    with pytest.raises(InputError, match="unknown rig parameter 'stroke'"):
        RigSpec().replace(stroke=1.0)
    with pytest.raises(InputError, match="tire='contact'"):
        RunSpec(vehicle=RIG_LIGHT, plant="rig", tire="contact")
    with pytest.raises(InputError, match="unknown plant"):
        RunSpec(vehicle=RIG_LIGHT, plant="bench")
    with pytest.raises(InputError, match="shaker force limit"):
        build_rig(params.vehicle("heavy"), RigSpec())
    with pytest.raises(InputError, match=r"fastest mode \(shaker_bandwidth_Hz=500, .* needs a physics step below"):
        build_rig(RIG_LIGHT, RigSpec(shaker_bandwidth_Hz=500.0), physics_dt_s=1e-3)
    # A light platform: the servo alone is slow enough (w_n dt = 0.15), but the tire
    # spring makes the loaded platform mode sqrt((kp + k_u) / m_p) too fast for RK4.
    with pytest.raises(InputError, match="fastest mode"):
        build_rig(RIG_LIGHT, RigSpec(shaker_moving_mass_kg=0.01), physics_dt_s=1e-3)
    with pytest.raises(InputError, match="physics_dt_s=0"):
        build_rig(RIG_LIGHT, RigSpec(), physics_dt_s=0.0)


def test_modes_are_named_by_their_mode_shape():
    """A soft shaker puts the platform mode below the wheel hop; the wheel hop is still the
    mode the unsprung carriage dominates (reference: the eigenvectors of the linear rig)."""
    soft = RigSpec(shaker_bandwidth_Hz=5.0)
    carried = represent(LIGHT, soft)
    (body, _), (hop, _), (platform, _) = rig_modes(carried, soft)
    assert platform < hop
    eig, vec = np.linalg.eig(rig_state_space(carried, soft).A)
    for f_Hz, state, _mass in ((hop, "z_u", carried.unsprung_mass_kg), (body, "z_s", carried.sprung_mass_kg)):
        k = int(np.argmin(np.abs(eig - eig[np.argmin(np.abs(eig.imag / (2 * np.pi) - f_Hz))])))
        amp = {n: abs(vec[RIG_STATES.index(n), k]) for n in ("z_s", "z_u", "z_p")}
        weighted = {
            n: amp[n] * np.sqrt(m)
            for n, m in (
                ("z_s", carried.sprung_mass_kg),
                ("z_u", carried.unsprung_mass_kg),
                ("z_p", soft.shaker_moving_mass_kg),
            )
        }
        assert max(weighted, key=weighted.get) == state
    # The default rig keeps the order body < wheel hop < platform.
    freqs = [f for f, _ in rig_modes(RIG_LIGHT, RigSpec())]
    assert freqs == sorted(freqs)


@pytest.mark.parametrize("mass_kg", [263.3, 251.7, 1999.9, 288.9])
def test_scaled_masses_never_exceed_the_carriage(mass_kg):
    """s = 250 / m can round s * m a few ulp above 250: the carried mass is clamped."""
    carried = represent(params.vehicle("light", sprung_mass_kg=mass_kg), RigSpec())
    assert carried.sprung_mass_kg <= RigSpec().max_carriage_mass_kg
    assert carried.sprung_mass_kg == pytest.approx(RigSpec().max_carriage_mass_kg, rel=1e-15)


def test_explicit_id_excitation_is_scaled_with_the_forces():
    s = mass_scale(LIGHT, RigSpec())
    ctrl = represent_controller(ControllerSpec("gpc-implicit", id_excitation_N=100.0), LIGHT, RigSpec())
    assert ctrl.id_excitation_N == pytest.approx(100.0 * s)
    assert represent_controller(ControllerSpec("gpc-implicit"), LIGHT, RigSpec()).id_excitation_N is None


def test_car_spec_key_unchanged_by_the_rig_fields():
    """A quarter-car spec's dict (and so its store key) carries no rig fields."""
    spec = RunSpec(vehicle=LIGHT)
    assert "plant" not in spec.to_dict() and "rig" not in spec.to_dict()
    assert RunSpec(vehicle=RIG_LIGHT, plant="rig").to_dict()["rig"]["max_carriage_mass_kg"] == 250.0


def test_shaker_gain_flatness_matches_the_servo_transfer_function():
    """With a feather-light load the loaded shaker is the bare servo with velocity feedforward
    and a fraction a of the acceleration feedforward,
    G = (a s^2 + 2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2) (reference: that formula on a
    fine grid)."""
    feather = params.vehicle(
        "light", sprung_mass_kg=1e-3, unsprung_mass_kg=1e-3, k_s_Npm=1e-3, k_u_Npm=1e-3, c_s_Nspm=0.0, c_u_Nspm=0.0
    )
    for a in (0.0, 0.5):
        rig = RigSpec(shaker_acceleration_feedforward=a)
        dev, f_at = shaker_gain_deviation(feather, rig, 30.0, n=3000)
        zeta = rig.shaker_damping_ratio
        wn = 2 * np.pi * rig.shaker_bandwidth_Hz / bandwidth_factor(zeta)
        f = np.linspace(0.01, 30.0, 3000)  # the same grid
        s = 2j * np.pi * f
        gain = np.abs((a * s**2 + 2 * zeta * wn * s + wn**2) / (s**2 + 2 * zeta * wn * s + wn**2))
        assert dev == pytest.approx(np.max(np.abs(gain - 1.0)), rel=1e-5)
        assert f_at == pytest.approx(f[np.argmax(np.abs(gain - 1.0))], abs=0.02)
