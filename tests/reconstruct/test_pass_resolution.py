"""A whole simulated pass: Earth-pointing LEO with a yaw wobble, two sun-sensor angles and an
Earth-sensor roll, resolved epoch by epoch."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from reconstruct.pass_resolution import interpolate_values, resolve_pass
from reconstruct.status import SolutionStatus
from sensors.cones import Cone
from sensors.dihedral import DihedralSensor
from sensors.earth_sensor import EarthSensor
from sensors.frames import lvlh_ccsds_from_gcrf
from sensors.orbit import KeplerJ2Orbit
from sensors.scene import Scene
from sensors.targets import SunTarget
from sensors.timescales import utc_ns_from_iso

T0 = utc_ns_from_iso('2026-06-21T06:00:00')


def _pass(n: int = 120, dt_s: float = 1.0):
    # Sun-synchronous dawn–dusk orbit: the Sun stays near the orbit normal, never eclipsed.
    scene0 = Scene(np.array([T0]), np.zeros((1, 3)), np.zeros((1, 3)))
    sun = scene0.sun_gcrf[0]
    raan = np.arctan2(sun[1], sun[0]) - np.pi / 2
    orbit = KeplerJ2Orbit.from_elements(T0, 7_078e3, 0.001, np.radians(98.2), raan, 0.0, 0.0)
    t = T0 + np.round(np.arange(n) * dt_s * 1e9).astype(np.int64)
    scene = Scene.from_orbit(orbit, t)
    yaw = np.radians(3.0) * np.sin(2 * np.pi * (t - T0) * 1e-9 / 60.0)
    body_from_gcrf = Rotation.from_rotvec(np.outer(yaw, [0, 0, 1.0])) * lvlh_ccsds_from_gcrf(
        scene.r_gcrf, scene.v_gcrf
    )
    return scene, body_from_gcrf


def _sensors(scene: Scene, truth: Rotation):
    sun_body = truth[0].apply(SunTarget().direction_gcrf(scene)[0])
    wide = Cone(sun_body, np.radians(70))
    sun_yaw = DihedralSensor(
        'sun_yaw',
        sensitive=np.array([0, 0, 1.0]),
        zero_reference=np.array([0, 1.0, 0]),
        field_of_view=wide,
        precision=1e-9,
    )
    sun_pitch = DihedralSensor(
        'sun_pitch',
        sensitive=np.array([1.0, 0, 0]),
        zero_reference=np.array([0, 1.0, 0]),
        field_of_view=wide,
        precision=1e-9,
    )
    earth_roll = EarthSensor(
        'earth_roll',
        sensitive=np.array([1.0, 0, 0]),
        zero_reference=np.array([0, 0, 1.0]),
        field_of_view=Cone([0, 0, 1], np.radians(30)),
        precision=1e-9,
    )
    return [sun_yaw, sun_pitch, earth_roll]


def test_pass_is_resolved_at_every_epoch_without_branch_jumps():
    scene, truth = _pass()
    sensors = _sensors(scene, truth)
    values = np.column_stack([s.measure(scene, truth) for s in sensors])
    series = resolve_pass(sensors, values, scene, initial=truth[0])
    assert series.solved.all(), np.unique(series.status, return_counts=True)
    est = Rotation.from_quat(series.body_from_gcrf_xyzw)
    err = (est * truth.inv()).magnitude()
    print(
        f'pass of {len(series)} epochs: max error {err.max():.2e} rad; statuses {np.bincount(series.status)}'
    )
    assert err.max() < 1e-7
    q = series.body_from_gcrf_xyzw
    assert (np.einsum('ij,ij->i', q[1:], q[:-1]) > 0).all()  # one hemisphere
    # Rates between epochs: the LVLH rotation plus the yaw wobble, as finite differences say.
    omega_fd = (truth[:-1] * truth[1:].inv()).as_rotvec() / 1.0
    np.testing.assert_allclose(series.omega_body[1:], omega_fd, atol=1e-7)


def test_an_epoch_without_a_valid_reading_is_reported_not_guessed():
    scene, truth = _pass(20)
    sensors = _sensors(scene, truth)
    values = np.column_stack([s.measure(scene, truth) for s in sensors])
    values[7, 2] = np.nan
    series = resolve_pass(sensors, values, scene, initial=truth[0])
    assert series.status[7] == SolutionStatus.ILL_POSED
    assert np.isnan(series.body_from_gcrf_xyzw[7]).all()
    assert series.solved[8:].all()


def test_interpolation_of_angles_never_crosses_the_wrap():
    t_src = np.array([0, 10, 20], dtype=np.int64)
    got = interpolate_values(
        np.array([5, 15, 25], dtype=np.int64),
        t_src,
        np.radians([179.0, -179.0, -177.0]),
        angle=True,
    )
    assert abs(abs(np.degrees(got[0])) - 180.0) < 1e-9
    assert abs(np.degrees(got[1]) + 178.0) < 1e-9
    assert np.isnan(got[2])
