"""The idealized car converges to the continuous-time quarter car, not only to its own discretization.

Reference: an adaptive ODE solution (SciPy ``solve_ivp``, DOP853, rtol 1e-11) of the
report's quarter car written here from its equations of motion,

    m_s zdd_s = -k_s (z_s - z_u) - c_s (zd_s - zd_u) + u
    m_u zdd_u =  k_s (z_s - z_u) + c_s (zd_s - zd_u) - k_u (z_u - z_r) - c_u (zd_u - zd_r) - u,

driven by the road profile itself (``z_r(t) = road(v t)``, linear between a profile's
points) and, in closed loop, by the same controller sampling the reference's state at the
control ticks and holding its force over each tick. MuJoCo runs at the default settings
(``RunSpec`` defaults: RK4 at 5 ms where :func:`quartercar_mj.spec.ideal_physics_dt_s`
allows it, else 2.5 ms); chassis and hub height and chassis acceleration must agree within
1e-3 of their peaks. The curb's rise and drop are true discontinuities: the reference
integrates up to each one and restarts from the new road level (with ``c_u > 0`` the hub
takes the damper's impulse ``c_u dz / m_u``); the run places them at their true times.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from quartercar_mj import sim
from quartercar_mj.controllers import Observation
from quartercar_mj.params import Vehicle, vehicle
from quartercar_mj.registry import make_controller
from quartercar_mj.spec import ControllerSpec, RoadSpec, RunSpec

TOLERANCE = 1e-3  # of each signal's peak
RTOL, ATOL = 1e-11, 1e-13

# A vehicle of the user's own, with tire damping (the presets have none) so that the
# road rate drives the hub too.
USER = Vehicle(
    name="user",
    sprung_mass_kg=410.0,
    unsprung_mass_kg=46.0,
    k_s_Npm=31000.0,
    c_s_Nspm=2100.0,
    k_u_Npm=210000.0,
    c_u_Nspm=350.0,
    actuator_limit_N=8000.0,
    wheel_radius_m=0.33,
)
VEHICLES = {"light": vehicle("light"), "heavy": vehicle("heavy"), "user": USER}


def profile_csv(path) -> str:
    """A measured-looking profile: a 2 cm raised-cosine bump and a ramp on a rough base,
    every 5 cm (the run interpolates linearly between rows, so does the reference)."""
    x = np.arange(0.0, 40.0 + 1e-9, 0.05)
    rough = np.random.default_rng(7).normal(0.0, 0.002, x.size).cumsum() * 0.3
    bump = np.where((x > 3.0) & (x < 4.0), 0.01 * (1 - np.cos(2 * np.pi * (x - 3.0))), 0.0)
    ramp = np.clip((x - 8.0) * 0.02, 0.0, 0.03)
    z = rough - rough[0] + bump + ramp
    np.savetxt(path, np.column_stack([x, z]), delimiter=",", header="distance_m,height_m", comments="")
    return str(path)


def piecewise_linear(xs: np.ndarray, zs: np.ndarray):
    """Height and slope of the linear interpolant through ``(xs, zs)``."""
    slopes = np.diff(zs) / np.diff(xs)

    def height(x):
        return np.interp(x, xs, zs)

    def slope(x):
        return slopes[np.clip(np.searchsorted(xs, x, side="right") - 1, 0, slopes.size - 1)]

    return height, slope


def linear_piece(xs: np.ndarray, zs: np.ndarray, x_m: float):
    """The interpolant's straight piece through ``x_m``: ``(x0, z0, slope)``, so that
    ``z_r(x) = z0 + slope (x - x0)`` on the whole piece (beyond the ends: the end piece)."""
    i = int(np.clip(np.searchsorted(xs, x_m, side="right") - 1, 0, xs.size - 2))
    return float(xs[i]), float(zs[i]), float((zs[i + 1] - zs[i]) / (xs[i + 1] - xs[i]))


def road_functions(spec: RunSpec):
    """``z_r(x)``, ``dz_r/dx (x)``, the profile's kinks [m] and its jumps ``(x, dz)``.

    With kinks the road is a linear interpolant through them and ``xs`` are its points."""
    road = spec.road
    if road.kind == "sine":
        k, a = 2 * np.pi / road.sine_wavelength_m, road.sine_amplitude_m
        return (lambda x: a * np.sin(k * x)), (lambda x: a * k * np.cos(k * x)), (), ()
    if road.kind == "curb":
        built = road.build(spec.seed)
        return built.height_m, (lambda x: 0.0), (), ((built.rise_at_m, 0.1), (built.drop_at_m, -0.1))
    built = road.build(spec.seed)
    if road.kind == "csv":
        data = np.loadtxt(road.csv_path, delimiter=",", skiprows=1)
        xs, zs = data[:, 0], data[:, 1] - data[0, 1]
    else:  # perryman3: linear between its grid points
        xs = built.dx_m * np.arange(int(round(built.length_m / built.dx_m)) + 1)
        zs = built.height_m(xs)
    height, slope = piecewise_linear(xs, zs)
    return height, slope, xs, ()


def ode_reference(spec: RunSpec, controller=None):
    """Chassis height, hub height and chassis acceleration at the control ticks, and the force."""
    veh, v, dt = spec.vehicle, spec.speed_mps, spec.control_dt_s
    ms, mu, ks, cs, ku, cu = (
        veh.sprung_mass_kg,
        veh.unsprung_mass_kg,
        veh.k_s_Npm,
        veh.c_s_Nspm,
        veh.k_u_Npm,
        veh.c_u_Nspm,
    )
    z_r, slope, kinks_m, jumps_m = road_functions(spec)
    kinks_m = np.asarray(kinks_m, float)
    kinks_z = z_r(kinks_m)
    n = spec.n_ticks
    t_tick = dt * np.arange(n + 1)
    jump_times = {x / v: dz for x, dz in jumps_m if x / v < t_tick[-1]}
    n_prev = getattr(controller, "preview_samples", 0)
    z_tick = z_r(v * dt * np.arange(n + n_prev + 1))

    def rhs(t, x, u):
        zs, vs, zu, vu = x
        susp = ks * (zs - zu) + cs * (vs - vu)
        tire = ku * (zu - z_r(v * t)) + cu * (vu - v * slope(v * t))
        return [vs, (u - susp) / ms, vu, (susp - tire - u) / mu]

    def rhs_on_piece(t, x, u, x0, z0, s):
        """``rhs`` between two kinks, where the road is the straight piece ``z0 + s (x - x0)``:
        the same equations, without a table look-up per evaluation (Perryman 3 has a kink
        every centimetre, so most of the reference's time was those look-ups)."""
        zs, vs, zu, vu = x
        susp = ks * (zs - zu) + cs * (vs - vu)
        tire = ku * (zu - (z0 + s * (v * t - x0))) + cu * (vu - v * s)
        return [vs, (u - susp) / ms, vu, (susp - tire - u) / mu]

    def accel(x, u):
        return (u - ks * (x[0] - x[2]) - cs * (x[1] - x[3])) / ms

    def integrate(x, t0, t1, u):
        """From t0 to t1 with the force u, restarting at every kink and jump in between."""
        kinks_t = kinks_m / v
        cuts = sorted({t0, t1, *(t for t in jump_times if t0 < t < t1)} | set(kinks_t[(kinks_t > t0) & (kinks_t < t1)]))
        for a, b in zip(cuts[:-1], cuts[1:]):
            if a in jump_times:
                x = x.copy()
                x[3] += cu * jump_times[a] / mu  # the tire damper's impulse on the hub
            if kinks_m.size:
                # The piece is the one holding the interval's middle: a and b are its ends
                # (or inside it), whatever the rounding of v * a against the kink.
                piece = linear_piece(kinks_m, kinks_z, v * (a + b) / 2)
                fun, args = rhs_on_piece, (u, *piece)
            else:
                fun, args = rhs, (u,)
            x = solve_ivp(fun, (a, b), x, method="DOP853", rtol=RTOL, atol=ATOL, args=args).y[:, -1]
        return x

    x, u = np.zeros(4), 0.0
    out = np.empty((n, 4))
    if controller is not None:
        controller.reset()
    lim = veh.actuator_limit_N
    for k in range(n):
        acc = accel(x, u)  # the accelerometer still sees the previous tick's force
        if controller is not None:
            zd_road = 0.0 if k == 0 else (z_tick[k] - z_tick[k - 1]) / dt
            obs = Observation(
                t_tick[k], x[0], x[1], acc, x[2], x[3], z_tick[k], zd_road, z_tick[k + 1 : k + 1 + n_prev], v
            )
            u = float(np.clip(controller(obs), -lim, lim))
        out[k] = (x[0], x[2], acc, u)
        x = integrate(x, t_tick[k], t_tick[k + 1], u)
    return out


def rel_err(got, want):
    return float(np.max(np.abs(got - want)) / np.max(np.abs(want)))


def compare(spec: RunSpec, controller_name: str = "passive"):
    ref_ctrl = None if controller_name == "passive" else make_controller(spec.controller, spec.vehicle, 0.01)
    traj = sim.simulate(spec).trajectory
    ref = ode_reference(spec, ref_ctrl)
    errors = {
        "z_s": rel_err(traj["z_s_m"], ref[:, 0]),
        "z_u": rel_err(traj["z_u_m"], ref[:, 1]),
        "zdd_s": rel_err(traj["zdd_s_mps2"], ref[:, 2]),
    }
    if ref_ctrl is not None:
        assert np.max(np.abs(ref[:, 3])) > 0.05 * spec.vehicle.actuator_limit_N  # the loop is really closed
    return errors


@pytest.mark.parametrize("controller", ["passive", "lqr"])
@pytest.mark.parametrize("veh", ["light", "heavy", "user"])
@pytest.mark.parametrize(
    "road,speed",
    # 5 ms by default: the sine up to its 10 Hz edge, Perryman 3 up to 40 m/s; 2.5 ms: the
    # 20 m/s sine and the road CSV (spec.ideal_physics_dt_s).
    # The sines are the fast tier; the road CSV and Perryman 3 (about 3 s each on 2 cores, one
    # solve_ivp call per centimetre of Perryman 3) the full one.
    [("sine", 5.0), ("sine", 10.0), ("sine", 20.0)]
    + [
        pytest.param(road, speed, marks=pytest.mark.slow)
        for road, speed in (("csv", 5.0), ("perryman3", 10.0), ("perryman3", 40.0))
    ],
)
def test_matches_continuous_time_reference(veh, road, speed, controller, tmp_path):
    road_spec = RoadSpec(road, csv_path=profile_csv(tmp_path / "profile.csv")) if road == "csv" else RoadSpec(road)
    if road == "sine":
        road_spec = RoadSpec("sine", sine_amplitude_m=0.02)  # keeps LQR off its actuator limit
    spec = RunSpec(
        vehicle=VEHICLES[veh],
        road=road_spec,
        speed_mps=speed,
        duration_s=2.0,
        # The tables' weights cover the presets; the user's vehicle gets the light car's.
        controller=ControllerSpec(controller, q=1e8 if veh == "user" and controller == "lqr" else None),
    )
    assert spec.physics_dt_s == (2.5e-3 if road == "csv" or (road == "sine" and speed > 10.0) else 5e-3)
    errors = compare(spec, controller)
    assert max(errors.values()) < TOLERANCE, errors


@pytest.mark.parametrize("veh", ["light", "user"])
def test_curb_steps_at_their_true_times(veh):
    """Rise at x = 1 m and drop at 51 m, both between physics steps at 23.3 m/s
    (t = 0.04292 s and 2.18884 s): each acts at its own time, and the response agrees with
    the reference's; a rise rounded to the nearest physics step would not."""
    spec = RunSpec(vehicle=VEHICLES[veh], road=RoadSpec("curb"), speed_mps=23.3, duration_s=2.5)
    h = spec.physics_dt_s
    for x_jump in (1.0, 51.0):
        fraction = (x_jump / spec.speed_mps / h) % 1.0
        assert 0.1 < fraction < 0.9  # really between two physics steps
    errors = compare(spec)
    assert max(errors.values()) < TOLERANCE, errors
    # The same reference with the rise moved to the nearest step boundary is far off.
    t_rise = 1.0 / spec.speed_mps
    shifted = RunSpec(
        vehicle=spec.vehicle,
        road=spec.road,
        speed_mps=spec.speed_mps * t_rise / (round(t_rise / h) * h),
        duration_s=1.0,
    )
    off = ode_reference(shifted)
    traj = sim.simulate(RunSpec(vehicle=spec.vehicle, road=spec.road, speed_mps=23.3, duration_s=1.0)).trajectory
    assert rel_err(traj["z_u_m"], off[:, 1]) > 10 * TOLERANCE
