"""Measurement models against separate computations written with scipy's Rotation."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given
from scipy.spatial.transform import Rotation

from sensors.cardan import CardanAngle, CardanOrder, CardanSensor
from sensors.dihedral import DihedralSensor
from sensors.earth_sensor import EarthSensor
from sensors.frames import CardanBase
from sensors.gyros import IntegratingGyro, RateGyro
from sensors.orbit import KeplerJ2Orbit
from sensors.scene import Scene
from sensors.targets import DirectionTarget, SunTarget
from sensors.timescales import utc_ns_from_iso
from sensors.vector import VectorSensor
from tests.strategies import random_rotations, random_units, seeds

N = 200
T0 = utc_ns_from_iso('2026-09-01T00:00:00')
ORBIT = KeplerJ2Orbit.from_elements(T0, 7.1e6, 0.002, 1.2, 0.4, 0.1, 2.0)
SCENE = Scene.from_orbit(ORBIT, T0 + np.arange(N) * 30 * 10**9)


def _signed_angle_about(axis: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle from a to b about the unit axis, after projecting both on the plane normal to it."""
    ap = (
        a - np.outer(a @ axis if a.ndim == 1 else np.einsum('ij,j->i', a, axis), axis)
        if a.ndim > 1
        else a - (a @ axis) * axis
    )
    bp = b - np.einsum('ij,j->i', b, axis)[:, None] * axis
    return np.arctan2(
        np.einsum('ij,j->i', np.cross(np.broadcast_to(ap, bp.shape), bp), axis),
        np.einsum('ij,ij->i', np.broadcast_to(ap, bp.shape), bp),
    )


@given(seeds)
def test_dihedral_equals_a_scipy_plane_angle(seed: int):
    mount = random_rotations(seed, 1)[0]
    s, r0 = random_units(seed + 1, 2)
    sensor = DihedralSensor('d', mount, sensitive=s, zero_reference=r0, target=SunTarget())
    att = random_rotations(seed + 2, N)
    sensor_from_gcrf = mount.inv() * att
    v_sensor = sensor_from_gcrf.apply(SunTarget().direction_gcrf(SCENE))
    ref = _signed_angle_about(s, r0, v_sensor)
    np.testing.assert_allclose(
        np.angle(np.exp(1j * (sensor.measure(SCENE, att) - ref))), 0, atol=1e-12
    )


@given(seeds)
def test_earth_sensor_reads_the_dihedral_angle_of_the_earth_centre(seed: int):
    mount = random_rotations(seed, 1)[0]
    s, r0 = random_units(seed + 3, 2)
    att = random_rotations(seed + 4, N)
    earth_in_sensor = (mount.inv() * att).apply(
        -SCENE.r_gcrf / np.linalg.norm(SCENE.r_gcrf, axis=1, keepdims=True)
    )
    ref = _signed_angle_about(s, r0, earth_in_sensor)
    got = EarthSensor('e', mount, sensitive=s, zero_reference=r0).measure(SCENE, att)
    np.testing.assert_allclose(np.angle(np.exp(1j * (got - ref))), 0, atol=1e-12)


@given(seeds)
def test_vector_sensor_equals_a_scipy_angle(seed: int):
    mount = random_rotations(seed, 1)[0]
    ref_axis = random_units(seed + 5, 1)[0]
    star = DirectionTarget(random_units(seed + 6, 1)[0])
    att = random_rotations(seed + 7, N)
    v = (mount.inv() * att).apply(star.direction_gcrf(SCENE))
    expected = np.arccos(np.clip(v @ ref_axis, -1, 1))
    np.testing.assert_allclose(
        VectorSensor('v', mount, reference=ref_axis, target=star).measure(SCENE, att),
        expected,
        atol=1e-7,
    )


@pytest.mark.parametrize('order', list(CardanOrder))
def test_cardan_angles_equal_scipy_as_euler(order: CardanOrder):
    att = random_rotations(11, N)
    mount = random_rotations(12, 1)[0]
    sensors = [
        CardanSensor('c', mount, order=order, angle=a, base=CardanBase.GEOCENTRIC)
        for a in CardanAngle
    ]
    ours = sensors[0].angles(SCENE, att)
    base_from_sensor = sensors[0].sensor_from_base(SCENE, att).inv()
    ref = base_from_sensor.as_euler(order.scipy_sequence)
    np.testing.assert_allclose(np.angle(np.exp(1j * (ours - ref))), 0, atol=1e-12)
    for sensor in sensors:
        np.testing.assert_array_equal(sensor.measure(SCENE, att), ours[:, sensor.position])


@pytest.mark.parametrize('order', list(CardanOrder))
@pytest.mark.parametrize('middle', [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-7, -np.pi / 2 + 1e-9])
def test_cardan_middle_angle_edges(order: CardanOrder, middle: float):
    rng = np.random.default_rng(5)
    a1, a3 = rng.uniform(-3, 3, (2, 20))
    base_from_sensor = Rotation.from_euler(
        order.scipy_sequence, np.column_stack([a1, np.full(20, middle), a3])
    )
    sensor = CardanSensor('c', order=order, base=CardanBase.INERTIAL)
    scene = Scene(SCENE.t_ns[:20], SCENE.r_gcrf[:20], SCENE.v_gcrf[:20])
    att = base_from_sensor.inv()  # inertial base: body_from_gcrf = sensor_from_base
    if abs(middle) == np.pi / 2:
        with pytest.warns(UserWarning, match='gimbal lock: last angle set to 0'):
            got = sensor.angles(scene, att)
    else:
        got = sensor.angles(scene, att)
    np.testing.assert_allclose(got[:, 1], middle, atol=1e-12)
    # At gimbal lock only a combination of the outer angles is defined: the rotation must be.
    back = Rotation.from_euler(order.scipy_sequence, got)
    # Near the lock the outer angles are ill-conditioned (terms of size cos a2): 1e-6 rad there.
    assert (back * base_from_sensor.inv()).magnitude().max() < 1e-6
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', UserWarning)
        ref = base_from_sensor.as_euler(order.scipy_sequence)
    np.testing.assert_allclose(got[:, 1], ref[:, 1], atol=1e-7)


def _known_motion(t_s: np.ndarray) -> tuple[Rotation, np.ndarray]:
    """Spin about a fixed body axis at ω(t) = a + b sin(c t), from a random initial attitude."""
    axis = np.array([0.36, -0.48, 0.8])
    a, b, c = 0.02, 0.01, 0.05
    angle = a * t_s + b / c * (1 - np.cos(c * t_s))
    r0 = Rotation.from_rotvec([0.3, -1.1, 0.4])
    gcrf_from_body = r0 * Rotation.from_rotvec(np.outer(angle, axis))
    rate = a + b * np.sin(c * t_s)
    return gcrf_from_body.inv(), rate[:, None] * axis


def test_rate_gyro_against_finite_differences_of_the_attitude():
    h = 0.01
    t = np.arange(0, 200, 1.0)
    att0, _ = _known_motion(t)
    att1, _ = _known_motion(t + h)
    # gcrf_from_body(t + h) = gcrf_from_body(t) * exp(Ω h): Ω in body axes from the two attitudes.
    omega_fd = (att0 * att1.inv()).as_rotvec() / h
    _, omega_mid = _known_motion(t + h / 2)
    gyro = RateGyro('g', axis=np.array([0.0, 0.6, 0.8]))
    np.testing.assert_allclose(gyro.measure_rate(omega_fd), gyro.measure_rate(omega_mid), atol=1e-9)


def test_integrating_gyro_against_the_analytic_integral_with_a_reset():
    t_s = np.arange(0, 600, 0.05)
    _, omega = _known_motion(t_s)
    t_ns = T0 + np.round(t_s * 1e9).astype(np.int64)
    axis = np.array([0.36, -0.48, 0.8])
    reset_ns = T0 + 300 * 10**9
    gyro = IntegratingGyro('ig', axis=axis, resets=((reset_ns, 0.1),))
    got = gyro.integrate(t_ns, omega)
    a, b, c = 0.02, 0.01, 0.05

    def integral(x):
        return a * x + b / c * (1 - np.cos(c * x))

    expected = np.where(t_s < 300, integral(t_s), 0.1 + integral(t_s) - integral(300.0))
    np.testing.assert_allclose(got, expected, atol=2e-7)
    sp = gyro.setpoint_from_readings(
        t_ns, got, Scene(t_ns, np.zeros((t_s.size, 3)), np.zeros((t_s.size, 3)))
    )
    mid = 0.5 * (omega[1:] + omega[:-1]) @ axis
    np.testing.assert_allclose(sp.rate[:-1][sp.valid[:-1]], mid[sp.valid[:-1]], atol=1e-12)
    assert not sp.valid[int(np.argmax(t_ns >= reset_ns)) - 1]
