"""The pieces of ``estimate_orientation`` against scipy and against synthetic motions written here.

The motions are built with scipy's ``Rotation`` (not with our strapdown), their rates by finite
differences of the truth, so each check compares two independent constructions.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reconstruct.attitude_filter import VectorMeasurements
from reconstruct.filter_measurements import pack
from reconstruct.gyro_rest import rest_bias, rest_epochs
from reconstruct.gyro_sampling import gyro_over_steps, rates_on_grid
from reconstruct.imu_orientation import estimate_orientation, orientation_run
from reconstruct.magnetic_disturbance import magnetic_disturbance
from reconstruct.quasi_inertial import gravity_direction, strapdown, strapdown_numpy
from reconstruct.sensor_lag import reading_lag

RATE = 200.0


def _motion(n: int, seed: int = 0):
    """A tumbling sensor: ``enu_from_imu`` (Rotation), and the mean rate over each interval
    [t_k, t_k+1) in IMU axes (rad/s), from the truth's own increments."""
    t = np.arange(n) / RATE
    rv = np.stack([0.8 * np.sin(0.7 * t), 0.6 * np.sin(0.5 * t + 1), 1.5 * t + 0.3 * np.cos(t)], 1)
    enu_from_imu = Rotation.from_rotvec(rv)
    step = (enu_from_imu[:-1].inv() * enu_from_imu[1:]).as_rotvec() * RATE
    rate = np.vstack([step, step[-1:]])
    return t, enu_from_imu, rate


def test_strapdown_matches_its_numpy_reference_and_the_truth():
    _, truth, rate = _motion(2000)
    q = strapdown(rate, 1 / RATE)
    assert np.allclose(q, strapdown_numpy(rate, 1 / RATE), atol=1e-12)
    # i_from_imu is the truth seen from the first epoch's axes
    expected = truth[0].inv() * truth
    err = (Rotation.from_quat(q) * expected.inv()).magnitude()
    assert err.max() < 1e-9


def test_gravity_is_kept_and_translation_averaged_out():
    n = 12000
    t, enu_from_imu, rate = _motion(n)
    # 3 m/s² of back-and-forth translation at 0.8 Hz on top of gravity
    lin = np.stack([3 * np.sin(2 * np.pi * 0.8 * t), 2 * np.cos(2 * np.pi * 0.5 * t), 0 * t], 1)
    f_enu = lin + np.array([0, 0, 9.81])
    acc = enu_from_imu.inv().apply(f_enu)
    up_true = enu_from_imu.inv().apply([0, 0, 1.0])
    for zero_phase in (False, True):
        g = gravity_direction(rate, acc, RATE, 1.5, zero_phase=zero_phase)
        g /= np.linalg.norm(g, axis=1, keepdims=True)
        raw = acc / np.linalg.norm(acc, axis=1, keepdims=True)
        later = t > 10
        angle = np.degrees(np.arccos(np.clip(np.sum(g * up_true, 1), -1, 1)))[later]
        raw_angle = np.degrees(np.arccos(np.clip(np.sum(raw * up_true, 1), -1, 1)))[later]
        # the raw reading is off by up to 17°; the low-pass in the strapdown frame by a
        # fraction of it (the second-order filter passes 6 % at 0.8 Hz with τ = 1.5 s)
        assert raw_angle.max() > 15
        assert np.sqrt(np.mean(angle**2)) < 0.1 * np.sqrt(np.mean(raw_angle**2))


def test_a_lagging_magnetometer_is_found():
    n = 6000
    _, enu_from_imu, rate = _motion(n)
    field = enu_from_imu.inv().apply([0, 20.0, -40.0])
    for lag in (0, 3, -2):
        late = np.roll(field, lag, axis=0)  # reading k shows the field of epoch k − lag
        assert reading_lag(rate, late, RATE) == lag
    # a still sensor shows no lag
    still = np.zeros((n, 3))
    assert reading_lag(still, np.tile([0, 20.0, -40.0], (n, 1)), RATE) == 0


def test_magnetic_disturbance_rejects_a_magnet_and_learns_a_new_room():
    n = int(200 * RATE)
    t = np.arange(n) / RATE
    norm = np.full(n, 44.0) + np.random.default_rng(1).normal(0, 0.5, n)
    dip = np.full(n, np.radians(-68.0))
    turn = np.full(n, 1.0)
    magnet = (t > 30) & (t < 40)
    norm[magnet] *= 1.3
    moved = t > 100  # a new, steady field: 10 % weaker, dip 15° shallower
    norm[moved] *= 0.85
    dip[moved] += np.radians(15)
    bad = magnetic_disturbance(norm, dip, turn, RATE, post_pass=False)
    # the test's own 0.05 s low-pass delays the first rejection by a few samples
    inside = (t > 30.1) & (t < 40)
    assert bad[inside].all()
    assert not bad[(t > 5) & (t < 29)].any()
    assert not bad[(t > 41) & (t < 99)].any()
    # adopted once steady for 20 s while turning (1 rad/s here)
    assert bad[(t > 101) & (t < 119)].all()
    assert not bad[t > 125].any()
    # a magnet on the sensor: norm steady but turning without the sensor?  no turning: kept out
    still = magnetic_disturbance(norm, dip, np.zeros(n), RATE, post_pass=False)
    assert still[t > 125].all()
    # post-pass: the backward pass rejects the settling that the forward pass accepted
    both = magnetic_disturbance(norm, dip, turn, RATE, post_pass=True)
    assert both[magnet].all() and bad.sum() <= both.sum()


def test_rest_gives_the_bias():
    n = int(60 * RATE)
    t = np.arange(n) / RATE
    bias = np.array([0.004, -0.002, 0.003])
    rate = np.tile(bias, (n, 1)) + np.random.default_rng(2).normal(0, 1e-3, (n, 3))
    moving = (t > 20) & (t < 40)
    rate[moving] += [0.5, 0.2, -0.4]
    acc = np.tile([0, 0, 9.81], (n, 1))
    rest = rest_epochs(rate, acc, RATE)
    assert rest[t < 18].all() and not rest[moving].any()
    for post in (False, True):
        b = rest_bias(rate, rest, post_pass=post)
        assert np.abs(b[t > 45] - bias).max() < 2e-4
    assert rest_bias(rate, np.zeros(n, bool), post_pass=True) is None


def test_gyro_sampling_conventions():
    g = np.arange(12.0).reshape(4, 3)
    assert np.array_equal(gyro_over_steps(g, 'interval_start'), g)
    assert np.array_equal(gyro_over_steps(g, 'interval_end')[:3], g[1:])
    assert np.allclose(gyro_over_steps(g, 'instant')[0], 0.5 * (g[0] + g[1]))
    with pytest.raises(ValueError, match='gyro sampling'):
        gyro_over_steps(g, 'middle')
    # on a grid twice as fine: both half-steps of the gyro interval [t_0, t_1) take its rate
    t = np.array([0, 10, 20, 30])
    grid = np.array([0, 5, 10, 15, 20])
    assert np.array_equal(rates_on_grid(t, g, grid, 'interval_start')[:, 0], [0, 0, 3, 3, 6])
    assert np.array_equal(rates_on_grid(t, g, grid, 'interval_end')[:, 0], [3, 3, 6, 6, 9])


def test_orientation_on_a_synthetic_tumble():
    """9D and 6D on a motion written here: inclination from gravity, heading from the field."""
    n = int(60 * RATE)
    t, enu_from_imu, rate = _motion(n)
    rng = np.random.default_rng(3)
    gyr = np.vstack([rate[:1], rate[:-1]]) + rng.normal(0, 2e-3, (n, 3)) + [0.01, -0.005, 0.0]
    acc = enu_from_imu.inv().apply([0, 0, 9.81]) + rng.normal(0, 0.05, (n, 3))
    mag = enu_from_imu.inv().apply([0, 20.0, -40.0]) + rng.normal(0, 0.3, (n, 3))
    run = orientation_run(gyr, acc, mag, RATE, smooth=True)
    err = (Rotation.from_quat(run.enu_from_imu) * enu_from_imu.inv()).magnitude()
    assert np.degrees(np.sqrt(np.mean(err[t > 10] ** 2))) < 1.0
    assert run.mag_lag_samples == 0 and not run.mag_disturbed.any()
    assert np.isclose(run.dip_rad, np.arctan2(-40, 20), atol=np.radians(1))
    six = estimate_orientation(gyr, acc, None, RATE)
    up = enu_from_imu.inv().apply([0, 0, 1.0])
    up6 = Rotation.from_quat(six).inv().apply([0, 0, 1.0])
    tilt = np.degrees(np.arccos(np.clip(np.sum(up * up6, 1), -1, 1)))
    assert np.sqrt(np.mean(tilt[t > 10] ** 2)) < 1.0


def test_bad_inputs_are_named():
    g = np.zeros((10, 3))
    with pytest.raises(ValueError, match=r'acc of shape \(10, 3\)'):
        estimate_orientation(g, np.zeros((9, 3)), None, 100.0)
    with pytest.raises(ValueError, match='positive sampling rate'):
        estimate_orientation(g, g, None, 0.0)


def test_per_reading_sigma_and_disturbed_mask_are_packed():
    n = 5
    body = np.tile([0, 0, 1.0], (n, 1))
    sigma = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    disturbed = np.array([False, True, False, False, False])
    m = VectorMeasurements('acc', np.array([0, 0, 1.0]), body, sigma, disturbed=disturbed)
    packed = pack([m], n)
    assert np.allclose(np.sqrt(packed.covariance[0, :, 0, 0]), sigma)
    assert list(packed.usable[0]) == [0, 2, 0, 0, 0]
