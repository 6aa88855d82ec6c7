"""The filter's quaternion and dihedral-pair measurements against independent derivations.

The dihedral angles the filter predicts are checked against ``sensors.dihedral``'s own
measurement model (a mounted sensor, the Sun of the ephemeris), the Jacobians against finite
differences of that model, the updates against filterpy's ``KalmanFilter.update`` (Joseph
form) with the full measurement covariance, and the compiled loop against the numpy one.
"""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy.spatial.transform import Rotation

from reconstruct.attitude_filter import (
    REASON_REINIT,
    DihedralPairMeasurements,
    FilterSettings,
    QuaternionMeasurements,
    VectorMeasurements,
    _apply,
    run_mekf,
)
from reconstruct.attitude_smoother import rts_smooth
from reconstruct.filter_measurements import (
    dihedral_pair_model,
    pack,
    pair_planes,
    quaternion_model,
)
from sensors.dihedral import DihedralSensor
from sensors.dihedral_pair import DihedralPair
from sensors.orbit import KeplerJ2Orbit
from sensors.scene import Scene
from sensors.targets import SunTarget
from sensors.timescales import utc_ns_from_iso

T0 = utc_ns_from_iso('2026-03-20T00:00:00')


def _mounted_pair() -> DihedralPair:
    """A two-axis sun sensor mounted off the body axes (boresight tilted 30° about x)."""
    mount = Rotation.from_euler('xz', [30.0, 10.0], degrees=True)
    z = np.array([0.0, 0.0, 1.0])
    return DihedralPair(
        DihedralSensor('a', mount, sensitive=np.array([1.0, 0, 0]), zero_reference=z),
        DihedralSensor('b', mount, sensitive=np.array([0, 1.0, 0]), zero_reference=z),
    )


def _scene(n=5):
    orbit = KeplerJ2Orbit.from_elements(T0, 6_978e3, 0.001, np.radians(97.8), 0.0, 0.0, 0.0)
    return Scene.from_orbit(orbit, T0 + np.arange(n, dtype=np.int64) * 60 * 10**9)


def _attitudes_seeing_the_sun(pair, scene, seed):
    """Random attitudes that put the Sun 20° off the sensor's boresight."""
    sun = SunTarget().direction_gcrf(scene)
    bore = pair.first.mounting.apply([0.0, 0.0, 1.0])
    rng = np.random.default_rng(seed)
    out = []
    for u in sun:
        tilt = Rotation.from_rotvec(np.radians(20.0) * np.array([*rng.normal(size=2), 0.0]) / 1.4)
        # body_from_gcrf taking the Sun onto the tilted boresight
        target = tilt.apply(bore)
        align, _ = Rotation.align_vectors([target], [u])
        out.append((Rotation.from_rotvec(target * rng.uniform(-3, 3)) * align).as_quat())
    return Rotation.from_quat(np.array(out)), sun


def test_predicted_angles_are_the_sensor_model():
    pair = _mounted_pair()
    scene = _scene()
    att, sun = _attitudes_seeing_the_sun(pair, scene, 0)
    measured = pair.measure(scene, att)
    planes = pair_planes(pair)
    for k in range(len(sun)):
        # innovation against the sensor's own value is zero at the true attitude
        y, _ = dihedral_pair_model(att[k].as_quat(), sun[k], planes, measured[k])
        assert np.allclose(y, 0.0, atol=1e-12)
        # and equals the change of the angles when the measurement moves
        y, _ = dihedral_pair_model(att[k].as_quat(), sun[k], planes, measured[k] + [1e-3, -2e-3])
        assert np.allclose(y, [1e-3, -2e-3], atol=1e-12)


def test_dihedral_jacobian_matches_finite_differences_of_the_sensor_model():
    pair = _mounted_pair()
    scene = _scene(3)
    att, sun = _attitudes_seeing_the_sun(pair, scene, 1)
    planes, eps = pair_planes(pair), 1e-7
    for k in range(len(sun)):
        sk = scene.take(np.array([k]))
        q = att[k].as_quat()
        base = pair.measure(sk, att[k : k + 1])[0]
        _, hm = dihedral_pair_model(q, sun[k], planes, base)
        for j in range(3):
            d = np.zeros(3)
            d[j] = eps
            moved = Rotation.from_rotvec(-d) * att[k : k + 1]  # R = (I − [δθ]×) R̂
            col = (pair.measure(sk, moved)[0] - base) / eps
            assert np.allclose(col, hm[:, j], atol=1e-6)
        assert np.all(hm[:, 3:] == 0.0)


def test_quaternion_jacobian_matches_finite_differences():
    q = Rotation.random(random_state=3).as_quat()
    measured = (Rotation.from_rotvec([2e-7, -1e-7, 3e-7]) * Rotation.from_quat(q)).as_quat()
    y0, hm = quaternion_model(q, measured)
    # y = −rotvec(q_m ⊗ q̂⁻¹): the measured rotation's error vector in body axes
    assert np.allclose(y0, [-2e-7, 1e-7, -3e-7], atol=1e-15)
    eps = 1e-7
    for j in range(3):
        d = np.zeros(3)
        d[j] = eps
        moved = (Rotation.from_rotvec(-d) * Rotation.from_quat(q)).as_quat()
        y, _ = quaternion_model(moved, measured)
        # h moves by H δθ, so y = z − h moves by −H δθ (H = I holds to first order in |y0|)
        assert np.allclose((y0 - y) / eps, hm[:, j], atol=1e-6)


def _random_state(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(6, 6)) * 0.01
    return Rotation.random(random_state=seed).as_quat(), rng.normal(size=3) * 1e-3, a @ a.T, rng


def test_quaternion_update_with_full_covariance_is_filterpys():
    q, b, p, rng = _random_state(4)
    measured = (Rotation.from_rotvec(rng.normal(size=3) * 0.01) * Rotation.from_quat(q)).as_quat()
    c = rng.normal(size=(3, 3)) * 1e-3
    rm = c @ c.T + np.diag([1e-6, 1e-6, 4e-5])  # anisotropic: weak about z
    y, hm = quaternion_model(q, measured)
    q1, b1, p1, nis, reason = _apply(q, b, p, y, hm, rm, np.inf)
    kf = KalmanFilter(dim_x=6, dim_z=3)
    kf.x, kf.P = np.zeros(6), p.copy()
    kf.update(y, R=rm, H=hm)
    assert reason == 0 and nis == pytest.approx(float(kf.y @ kf.SI @ kf.y), rel=1e-10)
    assert np.allclose(p1, kf.P, rtol=1e-10, atol=1e-16)
    assert np.allclose(b1, b + kf.x[3:], atol=1e-15)
    expected = Rotation.from_rotvec(-kf.x[:3]) * Rotation.from_quat(q)
    assert (Rotation.from_quat(q1) * expected.inv()).magnitude() < 1e-14


def test_dihedral_update_is_filterpys():
    pair = _mounted_pair()
    scene = _scene(1)
    att, sun = _attitudes_seeing_the_sun(pair, scene, 5)
    _, b, p, _ = _random_state(5)
    q = att[0].as_quat()
    z = pair.measure(scene, att)[0] + [2e-3, -1e-3]
    y, hm = dihedral_pair_model(q, sun[0], pair_planes(pair), z)
    rm = np.eye(2) * 1e-3**2
    _, _, p1, nis, _ = _apply(q, b, p, y, hm, rm, np.inf)
    kf = KalmanFilter(dim_x=6, dim_z=2)
    kf.x, kf.P = np.zeros(6), p.copy()
    kf.update(y, R=rm, H=hm)
    assert np.allclose(p1, kf.P, rtol=1e-10, atol=1e-16)
    assert nis == pytest.approx(float(kf.y @ kf.SI @ kf.y), rel=1e-10)


def _mixed_pass(seed=6, n=600):
    """Gyro, a vector sensor, a two-axis sun sensor and an anisotropic star tracker."""
    rng = np.random.default_rng(seed)
    pair = _mounted_pair()
    t = np.arange(n, dtype=np.int64) * 10**8
    rate = np.array([0.002, -0.001, 0.0015])
    truth = Rotation.from_rotvec(-np.outer(t * 1e-9, rate)) * Rotation.from_euler(
        'xyz', [0.3, -0.2, 0.5]
    )
    sun = np.array([0.2, 0.3, 0.9])
    sun /= np.linalg.norm(sun)
    gyro = rate + 1e-4 + rng.normal(size=(n, 3)) * 1e-4
    mag = np.array([0.6, -0.7, 0.2])
    mag_body = truth.apply(mag / np.linalg.norm(mag)) + rng.normal(size=(n, 3)) * 5e-3
    mag_body[::3] = np.nan
    bore = pair.first.mounting.apply([0.0, 0.0, 1.0])
    u = truth.apply(sun)
    angles = np.column_stack(
        [np.arctan2(u @ pl[1], u @ pl[0]) for pl in pair_planes(pair).reshape(2, 2, 3)]
    )
    angles += rng.normal(size=angles.shape) * 1e-3
    angles[u @ bore < np.cos(np.radians(60))] = np.nan
    star_cov = np.diag([1e-4, 1e-4, 8e-4]) ** 2
    star = (
        Rotation.from_rotvec(rng.multivariate_normal(np.zeros(3), star_cov, n)) * truth
    ).as_quat()
    star[np.arange(n) % 5 != 0] = np.nan
    meas = [
        VectorMeasurements('mag', mag / np.linalg.norm(mag), mag_body, 5e-3),
        DihedralPairMeasurements('sun', pair, sun, angles, 1e-3),
        QuaternionMeasurements('star', star, star_cov),
    ]
    return t, gyro, meas, truth


def test_compiled_and_numpy_agree_on_every_kind_and_on_a_reinitialization():
    t, gyro, meas, truth = _mixed_pass()
    # a gap in every sensor, then a start 20° off: the filter re-initializes after it
    gap = slice(200, 330)
    star = meas[2].body_from_ref.copy()
    star[gap] = np.nan
    angles = meas[1].angles.copy()
    angles[gap] = np.nan
    mag = meas[0].body.copy()
    mag[gap] = np.nan
    meas = [
        VectorMeasurements('mag', meas[0].reference, mag, 5e-3),
        DihedralPairMeasurements('sun', meas[1].pair, meas[1].reference, angles, 1e-3),
        QuaternionMeasurements('star', star, meas[2].covariance),
    ]
    gyro = gyro.copy()
    gyro[gap] += 0.03  # an unmodelled rate error while nothing is seen
    s = FilterSettings(gyro_noise=1e-4, bias_walk=1e-6, reinit_after_s=10.0)
    q0 = (Rotation.from_rotvec([0.01, 0, 0]) * truth[0]).as_quat()
    a = run_mekf(t, gyro, meas, q0, settings=s, backend='numpy')
    b = run_mekf(t, gyro, meas, q0, settings=s)
    assert np.allclose(a.q, b.q, atol=1e-12) and np.allclose(a.p, b.p, atol=1e-15)
    for name in a.decision:
        assert np.array_equal(a.decision[name], b.decision[name])
        assert np.allclose(a.innovations[name], b.innovations[name], atol=1e-12, equal_nan=True)
    assert np.array_equal(a.reinitialized, b.reinitialized) and b.reinitialized.size == 1
    k = int(b.reinitialized[0])
    assert k == 330  # the first epoch after the gap: a star-tracker reading
    # the gap filtered again with the noise the jump asked for: the reading is a measurement
    assert b.decision['star'][k] == 0 and 2.0 < b.nis['star'][k] < 4.0
    assert not np.any(b.decision['star'] == REASON_REINIT)
    sa, sb = rts_smooth(a, backend='numpy'), rts_smooth(b)
    assert np.allclose(sa.q, sb.q, atol=1e-12)


def test_pack_refuses_wrong_shapes_by_name():
    with pytest.raises(ValueError, match=r'star: expected quaternions of shape \(10, 4\)'):
        pack([QuaternionMeasurements('star', np.zeros((9, 4)), np.eye(3))], 10)
    with pytest.raises(TypeError, match='expected Vector, Quaternion or DihedralPair'):
        pack([object()], 10)
