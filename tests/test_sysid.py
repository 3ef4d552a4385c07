"""ARX / observer-Markov identification (controllers.sysid).

Reference: the Markov parameters ``C A^(j-1) B`` of a known discrete system (the light
quarter car's exact ZOH model, outputs z_s, z_u, zd_s), Juang, *Applied System
Identification* (1994), ch. 6: an ARX model of sufficient order reproduces them exactly
from noise-free data. For the multi-sine road, the exact discretization of the car driven
by the continuous road (its sine components as states of one matrix exponential, scipy's
``expm``), written out here.
"""

import numpy as np
import pytest
import scipy.linalg

from quartercar_mj import linear
from quartercar_mj.controllers import DesignError
from quartercar_mj.controllers.sysid import (
    FIT_CONDITION_MAX,
    HOLDOUT_ERROR_MAX,
    PE_CONDITION_MAX,
    fit_arx,
    fit_condition,
    identify,
    regressor,
)
from quartercar_mj.params import vehicle

SYS = linear.discrete(vehicle("light"), 0.01)
A, B, C = np.asarray(SYS.A), np.asarray(SYS.B)[:, :1], np.asarray(SYS.C)[[0, 2, 1]]
E = np.asarray(SYS.B)[:, 1:2]
TRUE = np.array([C @ np.linalg.matrix_power(A, j - 1) @ B for j in range(1, 31)])


def simulate(l, rng, with_d=False):
    u = 1000.0 * rng.standard_normal(l)
    d = 0.01 * rng.standard_normal(l) if with_d else np.zeros(l)
    x, ys = np.zeros(4), []
    for k in range(l):
        ys.append(C @ x)
        x = A @ x + B[:, 0] * u[k] + E[:, 0] * d[k]
    return np.array(ys), u, d


def rel(h, ref):
    return np.max(np.abs(h - ref)) / np.max(np.abs(ref))


def test_noise_free_markov_parameters():
    y, u, _ = simulate(400, np.random.default_rng(0))
    model = fit_arx(y, u, None, order=6)
    h = model.markov(30)
    assert np.all(h[0] == 0)
    assert rel(h[1:], TRUE) < 1e-6


def test_noise_free_explicit_disturbance_markov_parameters():
    """With a measured disturbance d entering through E: d -> y Markov parameters C A^(j-1) E."""
    y, u, d = simulate(400, np.random.default_rng(1), with_d=True)
    model = fit_arx(y, u, d, order=6)
    true_d = np.array([C @ np.linalg.matrix_power(A, j - 1) @ E for j in range(1, 31)])
    assert rel(model.markov(30)[1:], TRUE) < 1e-6
    assert rel(model.disturbance_markov(30)[1:], true_d) < 1e-6
    assert np.max(np.abs(model.disturbance_markov(30)[0])) < 1e-6 * np.max(np.abs(true_d))


def test_error_shrinks_with_data_under_measurement_noise():
    errors = []
    for l in (400, 1600, 6400):
        e = []
        for seed in range(4):
            rng = np.random.default_rng(seed)
            y, u, _ = simulate(l, rng)
            y = y + 0.01 * y.std(axis=0) * rng.standard_normal(y.shape)
            e.append(rel(fit_arx(y, u, None, 6).markov(30)[1:], TRUE))
        errors.append(np.mean(e))
    assert errors[0] > errors[1] > errors[2]
    assert errors[0] > 1e-4  # the noise really matters


def test_regressor_layout():
    y = np.arange(10.0)[:, None] * np.array([1.0, 10.0])
    u = -np.arange(10.0)
    phi, target = regressor(y, u, u, 2)
    # Row for k = 2: y(1), y(0), u(1), u(0), d(2), d(1), d(0).
    assert np.array_equal(phi[0], [1, 10, 0, 0, -1, 0, -2, -1, 0])
    assert np.array_equal(target[0], y[2])


def test_identify_reports_quality():
    y, u, _ = simulate(400, np.random.default_rng(2))
    model, quality = identify(y, u, None, 6)
    assert quality.pe_condition < 2.0  # white noise is exciting of any order
    assert max(quality.holdout_error) < 1e-8
    assert quality.regressor_condition > 1e8  # rank deficient, as expected noise-free (p q > n)
    assert rel(model.markov(30)[1:], TRUE) < 1e-6


def test_refuses_input_that_is_not_exciting():
    y, _, _ = simulate(400, np.random.default_rng(3))
    u = np.sin(2 * np.pi * 10.0 * 0.01 * np.arange(400))  # one sine: exciting of order 2 only
    with pytest.raises(DesignError, match=f"exceeds {PE_CONDITION_MAX:g}"):
        identify(y, u, None, 6)


def test_refuses_unrelated_data():
    rng = np.random.default_rng(4)
    y = rng.standard_normal((400, 3))
    with pytest.raises(DesignError, match=f"exceeds {HOLDOUT_ERROR_MAX:g}"):
        identify(y, rng.standard_normal(400), None, 6)


def test_refuses_too_few_samples():
    y, u, _ = simulate(30, np.random.default_rng(5))
    with pytest.raises(DesignError, match="30 samples"):
        identify(y, u, None, 6)


def test_scaled_fit_is_an_exact_fit_with_the_same_markov_parameters():
    """The column-scaled minimum-norm fit picks another of the exact fits of rank-deficient
    noise-free data: the same system Markov parameters as the plain pseudo-inverse."""
    y, u, d = simulate(400, np.random.default_rng(1), with_d=True)
    plain, scaled = fit_arx(y, u, d, order=6), fit_arx(y, u, d, order=6, fit="scaled")
    assert rel(scaled.markov(30)[1:], TRUE) < 1e-6
    assert rel(scaled.markov(30)[1:], plain.markov(30)[1:]) < 1e-6
    assert not np.allclose(scaled.coefficients(), plain.coefficients())  # a different exact fit
    with pytest.raises(DesignError, match="unknown identification fit"):
        fit_arx(y, u, d, order=6, fit="ridge")


def test_cutoff_keeps_the_exact_fit_and_leaves_out_a_parasitic_direction():
    """A plant with a little more dynamics than the model (the force reaching the car through
    a fast lag with a share ``eps``, as a rig's servo and friction add to the vehicle) lifts
    an exact fit's null directions to about ``eps`` of the data. The plain pseudo-inverse
    fits them as data: its coefficients move by tens of % at any ``eps``, though the Markov
    parameters move by ``eps`` only. At a resolution (cutoff) above them the fit stays the
    clean data's to about ``eps``, and on the clean data (no direction between the cutoff
    and rounding) the cutoff changes nothing."""
    y, u, _ = simulate(400, np.random.default_rng(0))
    clean = fit_arx(y, u, None, order=6)
    assert rel(fit_arx(y, u, None, order=6, cutoff=1e-3).coefficients(), clean.coefficients()) < 1e-9
    phi_clean, _ = regressor(y, u, None, 6)
    assert fit_condition(phi_clean, 1e-3) == fit_condition(phi_clean)
    for eps in (1e-4, 1e-6):
        lagged = np.zeros_like(u)
        for k in range(1, len(u)):
            lagged[k] = 0.3 * lagged[k - 1] + 0.7 * u[k - 1]
        x, ys = np.zeros(4), []
        for k in range(len(u)):
            ys.append(C @ x)
            x = A @ x + B[:, 0] * (u[k] + eps * (lagged[k] - u[k]))
        y_p = np.array(ys)
        plain, cut = fit_arx(y_p, u, None, order=6), fit_arx(y_p, u, None, order=6, cutoff=1e-3)
        assert rel(plain.coefficients(), clean.coefficients()) > 0.1
        assert rel(cut.coefficients(), clean.coefficients()) < eps
        assert rel(plain.markov(30)[1:], TRUE) < 2 * eps and rel(cut.markov(30)[1:], TRUE) < 2 * eps
        phi, _ = regressor(y_p, u, None, 6)
        kappa, rank = fit_condition(phi)
        assert rank == fit_condition(phi_clean)[1] + 1 and kappa > 1e4
        assert fit_condition(phi, 1e-3) == pytest.approx(fit_condition(phi_clean), rel=1e-5)
        _, quality = identify(y_p, u, None, order=6, cutoff=1e-3)
        assert quality.fit_rank == rank - 1 and not quality.unsupported


MULTISINE_HZ = (1.0, 5.0, 7.0, 11.0, 17.0)  # the report's composite (section 6.3)


def multisine_drive(amplitude_m, l=400, interpolated=False):
    """The light car (z_s, z_u, zd_s) under white-noise force and the multi-sine road.

    ``interpolated=False``: the road is the continuous sum of sines, ``amplitude / 5`` each;
    the car's state and the 10 sine states step together through one exact matrix
    exponential (force held over the tick). ``interpolated=True``: the road moves along
    straight lines between its samples at the ticks, as the white-noise identification road
    does, so its path between samples is a function of two samples.
    """
    a_c, b_c = np.asarray(linear.continuous(vehicle("light")).A), np.asarray(linear.continuous(vehicle("light")).B)
    h, g = 0.01, amplitude_m / len(MULTISINE_HZ)
    u = 1000.0 * np.random.default_rng(7).standard_normal(l)
    w = 2 * np.pi * np.array(MULTISINE_HZ)
    t = h * np.arange(l + 1)
    d = g * np.sin(w[:, None] * t).sum(axis=0)
    if interpolated:  # state [x, road at the tick, road rate over the tick, force]
        m = np.zeros((7, 7))
        m[:4, :4], m[:4, 4], m[:4, 5], m[:4, 6], m[4, 5] = a_c, b_c[:, 1], b_c[:, 2], b_c[:, 0], 1.0
    else:  # state [x, sin(w_i t), cos(w_i t) ..., force]
        m = np.zeros((15, 15))
        m[:4, :4], m[:4, -1] = a_c, b_c[:, 0]
        for i, wi in enumerate(w):
            m[4 + 2 * i, 5 + 2 * i], m[5 + 2 * i, 4 + 2 * i] = wi, -wi
            m[:4, 4 + 2 * i] += g * b_c[:, 1]  # z_r
            m[:4, 5 + 2 * i] += g * wi * b_c[:, 2]  # zd_r
    step = scipy.linalg.expm(m * h)
    state = np.zeros(m.shape[0])
    if not interpolated:
        state[5:14:2] = 1.0  # cos = 1, sin = 0 at t = 0
    ys = []
    for k in range(l):
        ys.append(C @ state[:4])
        if interpolated:
            state[4:6] = d[k], (d[k + 1] - d[k]) / h
        state[-1] = u[k]
        state = step @ state
    return np.array(ys), u, d[:l]


@pytest.mark.parametrize("order", [6])
def test_refuses_a_multisine_the_model_cannot_resolve(order):
    """Why the report's order-6 explicit model cannot be identified from the continuous
    multi-sine: its 7 road samples do not determine the road between samples (10 modes),
    so the exact fit rebuilds it from the outputs' lags, at an effective condition number
    above 1e9; that fit is rounding and moves with the amplitude. It is flagged unsupported."""
    for amplitude in (0.002, 0.2):
        _, quality = identify(*multisine_drive(amplitude), order)
        assert quality.fit_condition > 1e9 and quality.fit_rank < 31
        assert f"above {FIT_CONDITION_MAX:g}" in quality.unsupported and not quality.as_dict()["supported"]
    small, large = (fit_arx(*multisine_drive(a), order) for a in (0.002, 0.2))
    assert rel(small.markov(30)[1:], large.markov(30)[1:]) > 1e-4  # what the refusal keeps out


def test_multisine_is_sound_when_the_road_is_a_function_of_its_samples_or_the_order_resolves_it():
    """The same multi-sine at order 6 with the road interpolated between its samples, and
    the continuous multi-sine at order 16: accepted, amplitude-invariant, the true Markov
    parameters."""
    for interpolated, order in ((True, 6), (False, 16)):
        fits = []
        for amplitude in (0.002, 0.2):
            model, quality = identify(*multisine_drive(amplitude, interpolated=interpolated), order)
            assert quality.fit_condition < FIT_CONDITION_MAX and quality.as_dict()["supported"]
            fits.append(model.markov(30)[1:])
            assert rel(fits[-1], TRUE) < 1e-6
        assert rel(fits[0], fits[1]) < 1e-6


def test_scaled_fit_is_the_scaled_pseudo_inverse_to_the_bit():
    """The scaled fit solves on its one factorization exactly as ``np.linalg.pinv`` of the
    column-scaled matrix at the rank tolerance would, and :func:`identify` returns that fit."""
    y, u, d = simulate(400, np.random.default_rng(1), with_d=True)
    phi, target = regressor(y, u, d, 6)
    scale = np.sqrt(np.mean(phi**2, axis=0))
    pinv = np.linalg.pinv(phi / scale, rcond=max(phi.shape) * np.finfo(float).eps)
    expected = ((pinv @ target) / scale[:, None]).T
    assert np.array_equal(fit_arx(y, u, d, order=6, fit="scaled").coefficients(), expected)
    model, quality = identify(y, u, d, 6, fit="scaled")
    assert np.array_equal(model.coefficients(), expected)
    assert quality.fit_rank < phi.shape[1] and quality.fit_condition < FIT_CONDITION_MAX
