"""Slews against closed forms and against rates differentiated numerically with scipy alone."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.spatial.transform import Rotation

from replay.prediction.attitude_slews import BangCoastBang, EigenaxisSlew, SmoothSlew, left_jacobian


def _rates_by_differences(fn, t, h=1e-5):
    """ω from R(t + h) R(t − h)ᵀ = exp(−[ω]× 2h), scipy only (body_from_gcrf convention)."""
    qp, _ = fn(t + h)
    qm, _ = fn(t - h)
    d = Rotation.from_quat(qp) * Rotation.from_quat(qm).inv()
    return -d.as_rotvec() / (2 * h)


@given(
    st.floats(1e-3, 3.1), st.floats(1e-3, 0.1), st.floats(1e-4, 0.05),
)  # fmt: skip
def test_bang_coast_bang_equals_its_closed_form(angle, max_rate, max_accel):
    p = BangCoastBang(angle, max_rate, max_accel)
    T = p.duration
    if angle >= max_rate**2 / max_accel:  # the rate limit is reached
        assert pytest.approx(angle / max_rate + max_rate / max_accel, rel=1e-12) == T
    else:
        assert pytest.approx(2 * np.sqrt(angle / max_accel), rel=1e-12) == T
    t = np.linspace(0, T, 101)
    theta, rate, accel = p(t)
    assert theta[0] == 0 and abs(theta[-1] - angle) <= 1e-12 * max(angle, 1)
    assert rate[0] == 0 and abs(rate[-1]) <= 1e-12
    assert rate.max() <= max_rate * (1 + 1e-12) and np.abs(accel).max() <= max_accel
    # θ is the integral of θ̇ (quadrature of the piecewise-linear rate, split at its kinks)
    ta, tc = p.accel_time, p.coast_time
    for tk in t[1:-1:10]:
        kinks = [x for x in (ta, ta + tc) if 0 < x < tk]
        integral = quad(
            lambda s: float(p(np.array([s]))[1][0]), 0, tk, points=kinks or None, epsabs=1e-14
        )[0]
        assert abs(float(p(np.array([tk]))[0][0]) - integral) <= 1e-10 * max(angle, 1)


def test_no_faster_profile_meets_the_limits():
    p = BangCoastBang(1.0, 0.02, 0.001)
    # any rest-to-rest profile within |θ̈| ≤ α̂, |θ̇| ≤ ω̂ covers at most this in time T' < T
    for shorter in (0.99, 0.9):
        T = shorter * p.duration
        ta = min(p.max_rate / p.max_accel, T / 2)
        reach = p.max_accel * ta**2 + p.max_accel * ta * (T - 2 * ta)
        assert reach < 1.0


def test_eigenaxis_slew_goes_end_to_end_about_one_axis_at_its_rate():
    q0 = Rotation.from_euler('zyx', [10, -20, 30], degrees=True).as_quat()
    q1 = Rotation.from_euler('zyx', [80, 15, -40], degrees=True).as_quat()
    slew = EigenaxisSlew(q0, q1, np.radians(1.0), np.radians(0.05))
    t = np.linspace(0, slew.duration, 400)
    q, omega = slew(t)
    assert Rotation.from_quat(q[0]).approx_equal(Rotation.from_quat(q0), atol=1e-12)
    assert Rotation.from_quat(q[-1]).approx_equal(Rotation.from_quat(q1), atol=1e-12)
    assert np.abs(omega[[0, -1]]).max() <= 1e-12
    inner = t[1:-1]
    np.testing.assert_allclose(slew(inner)[1], _rates_by_differences(slew, inner), atol=1e-7)
    axes = omega[1:-1] / np.linalg.norm(omega[1:-1], axis=1, keepdims=True)
    assert np.abs(axes - axes[0]).max() <= 1e-12  # one axis all along
    assert np.linalg.norm(omega, axis=1).max() <= np.radians(1.0) * (1 + 1e-12)


def test_smooth_slew_matches_both_ends_attitude_and_rate():
    rng = np.random.default_rng(8)
    q0, q1 = Rotation.random(2, random_state=9).as_quat()
    w0, w1 = rng.normal(0, 2e-3, 3), rng.normal(0, 2e-3, 3)
    slew = SmoothSlew(q0, q1, w0, w1, 600.0)
    q, omega = slew(np.array([0.0, 600.0]))
    assert Rotation.from_quat(q[0]).approx_equal(Rotation.from_quat(q0), atol=1e-12)
    assert Rotation.from_quat(q[1]).approx_equal(Rotation.from_quat(q1), atol=1e-12)
    np.testing.assert_allclose(omega, [w0, w1], rtol=0, atol=1e-12)
    t = np.linspace(1.0, 599.0, 200)
    np.testing.assert_allclose(slew(t)[1], _rates_by_differences(slew, t, h=1e-3), atol=1e-9)


def test_left_jacobian_against_a_numerical_derivative_of_exp():
    rng = np.random.default_rng(10)
    for _ in range(20):
        r, rdot = rng.normal(0, 1.2, 3), rng.normal(0, 1.0, 3)
        h = 1e-6
        d = Rotation.from_rotvec(r + h * rdot) * Rotation.from_rotvec(r - h * rdot).inv()
        np.testing.assert_allclose(left_jacobian(r)[0] @ rdot, d.as_rotvec() / (2 * h), atol=1e-8)
    assert np.allclose(left_jacobian(np.zeros(3))[0], np.eye(3))
